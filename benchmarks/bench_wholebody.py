"""Benchmark: one whole-body tracking tick of tfs_kin.wholebody against Pink's solve_ik on the same task.

Run:  .venv/bin/python benchmarks/bench_wholebody.py [--ticks N]

Scenario: the subject speeds up to 1.2 m/s walking straight, then turns into a curve (0.1 rad/s), the knee
swinging +-0.15 m along the walking direction and +-0.05 m vertically at 1 Hz. The states q_k and targets
of one closed-loop rollout (default tracker) are replayed for every contender, so all solve the same problems
on the same model. Each contender replays the rows in a block; the blocks repeat twice, in turn.

Our tick = inputs + kinematics + Jacobians + QP assembly + solve + wheels (SteeringLimiter) + output; the
tracker without its wheel limiter is timed too, to show the wheels' share.
Pink's tick = Configuration.update(q) (kinematics, Jacobians) + set_target + solve_ik, with the same frames
(xray_source, xray_detector: x and z position costs; base_link: x, y position and yaw costs), the same gains
(fraction of the error per tick = gain * dt), the same alignment equalities (JointCouplingTask constraints
rx - lx = 0, rz - lz = 0), configuration/velocity/acceleration limits, and a joint-velocity smoothness task.
Pink decides all 11 velocities (its wheels are plain joints), we decide 7 and run the wheels' limiter.

Prints medians (wall clock per call; on a shared machine the CPU-time median is shown too) and ratios.
"""

from __future__ import annotations

import argparse
import math
import os
import time
import warnings

import numpy as np
import pinocchio as pin

import tfs_kin as tk
from tfs_kin.params import LIMITS
from tfs_kin.wholebody import WholeBodyTracker

DT = 0.001


def scenario(tfs, ticks: int):
    """Closed-loop rollout with the default tracker: states, targets and feed-forward of every tick."""
    trk = WholeBodyTracker(tfs, dt=DT)
    q = tfs.neutral()
    torso = np.array(trk.nominal_torso(q))
    pin.framesForwardKinematics(tfs.model, tfs.data, q)
    offset = tfs.data.oMf[tfs.frame_id("beam_center")].translation - np.r_[torso[:2], 0.0]
    speed, yaw_rate, t_ramp, t_turn = 1.2, 0.1, 1.5, 2.0
    omega = 2.0 * math.pi  # 1 Hz knee swing
    rows = []
    for k in range(ticks):
        t = k * DT
        v_along = speed * min(t / t_ramp, 1.0)  # speeds up over 1.5 s walking straight,
        w = yaw_rate * min(max(t - t_turn, 0.0), 1.0)  # then turns into a curve (rate ramps in over 1 s)
        c, s = math.cos(torso[2]), math.sin(torso[2])
        tvel = np.array([v_along * c, v_along * s, w])
        # knee in the torso frame: offset + swing along the walking direction, vertical bob
        # (the swing grows with the walking speed, as in gait; its rate of growth is neglected below)
        amp = v_along / speed
        lx, ly = offset[0] + amp * 0.15 * math.sin(omega * t), offset[1]
        dlx = amp * 0.15 * omega * math.cos(omega * t)
        bob, dbob = amp * 0.05 * math.sin(omega * t), amp * 0.05 * omega * math.cos(omega * t)
        joint = np.array([torso[0] + c * lx - s * ly, torso[1] + s * lx + c * ly, offset[2] + bob])
        jvel = np.array([tvel[0] + c * dlx - w * (s * lx + c * ly), tvel[1] + s * dlx + w * (c * lx - s * ly), dbob])
        v = trk.step(q, joint, torso, jvel, tvel)
        rows.append((q.copy(), joint, torso.copy(), jvel, tvel, v.copy()))
        q = pin.integrate(tfs.model, q, v * DT)
        torso = torso + tvel * DT
    return rows, trk.report()


class Ours:
    """Our tracker replaying the scenario (its own wheel limiter state, so wheels are part of the tick)."""

    def __init__(self, tfs, solver: str, steering: bool = True):
        self.trk = WholeBodyTracker(tfs, dt=DT, solver=solver, steering=steering)

    def tick(self, row):
        q, joint, torso, jvel, tvel, _v = row
        self.trk.step(q, joint, torso, jvel, tvel)


class Pink:
    """Pink's solve_ik on the same task (see the module docstring)."""

    def __init__(self, tfs, first_q, solver: str, **solver_kwargs):
        import pink
        from pink.limits import AccelerationLimit, ConfigurationLimit, VelocityLimit
        from pink.tasks import FrameTask, JointCouplingTask, JointVelocityTask, LinearHolonomicTask

        self.pink, self.solver, self.kwargs = pink, solver, solver_kwargs
        model = tfs.model
        trk = WholeBodyTracker(tfs, dt=DT)  # for the task weights/gains and the station geometry only
        self.platform = trk.platform
        self.conf = pink.Configuration(model, model.createData(), first_q)
        wb, kb = trk.beam.weight, trk.beam.gain
        self.src = FrameTask("xray_source", position_cost=[wb, 0.0, wb], orientation_cost=0.0, gain=kb * DT)
        self.det = FrameTask("xray_detector", position_cost=[wb, 0.0, wb], orientation_cost=0.0, gain=kb * DT)
        wp = trk.platform.sqrt_w**2
        self.base = FrameTask(
            "base_link",
            position_cost=[wp[0], wp[1], 0.0],
            orientation_cost=[0.0, 0.0, wp[2]],
            gain=trk.platform.gain * DT,
        )
        sel = np.zeros((2, model.nv))
        sel[0, tfs.v_index("rx")] = sel[1, tfs.v_index("lx")] = 1.0
        posture = LinearHolonomicTask(sel, np.zeros(2), tfs.neutral(), cost=math.sqrt(1e-3), gain=DT)
        self.smooth = JointVelocityTask(cost=math.sqrt(trk.smoothness.weight))
        self.cons = [
            JointCouplingTask(["rx", "lx"], [1.0, -1.0], 1.0, self.conf),
            JointCouplingTask(["rz", "lz"], [1.0, -1.0], 1.0, self.conf),
        ]
        acc = np.full(model.nv, 50.0)
        for a in ("rx", "lx"):
            acc[tfs.v_index(a)] = LIMITS.horizontal_accel_mps2
        for a in ("rz", "lz"):
            acc[tfs.v_index(a)] = LIMITS.vertical_accel_mps2
        acc[:3] = (LIMITS.platform_accel_mps2, LIMITS.platform_accel_mps2, LIMITS.platform_yaw_accel_rps2)
        self.acc_limit = AccelerationLimit(model, acc)
        self.limits = [ConfigurationLimit(model), VelocityLimit(model), self.acc_limit]
        self.tasks = [self.src, self.det, self.base, posture, self.smooth]
        self.v_prev = np.zeros(model.nv)

    def tick(self, row):
        q, joint, torso, jvel, _tvel, v_ours = row
        self.conf.update(q)
        rot = self.conf.get_transform_frame_to_world("base_link").rotation
        aim = joint + jvel * DT  # the predicted target at t + dt
        self.src.set_target(pin.SE3(rot, aim))
        self.det.set_target(pin.SE3(rot, aim))
        sx, sy, syaw = self.platform.station(torso)
        self.base.set_target(pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, syaw), np.array([sx, sy, 0.0])))
        self.smooth.set_target(self.v_prev[3:], DT)
        self.acc_limit.set_last_integration(self.v_prev, DT)
        self.pink.solve_ik(self.conf, self.tasks, DT, solver=self.solver, limits=self.limits,
                           constraints=self.cons, safety_break=False, **self.kwargs)
        self.v_prev = v_ours


def run_blocks(contenders: dict, rows, rounds: int = 2) -> dict:
    """Medians (wall us, cpu us) per contender. Each contender replays all rows in one block (warm caches, as
    in a control loop); the blocks are repeated ``rounds`` times in turn, so a load that drifts on a shared
    machine hits every contender alike."""
    wall = {k: [] for k in contenders}
    cpu = {k: [] for k in contenders}
    for _ in range(rounds):
        for name, make in contenders.items():
            c = make()
            for row in rows:
                t0, c0 = time.perf_counter_ns(), time.process_time_ns()
                c.tick(row)
                wall[name].append(time.perf_counter_ns() - t0)
                cpu[name].append(time.process_time_ns() - c0)
    return {k: (np.median(wall[k]) / 1e3, np.median(cpu[k]) / 1e3) for k in contenders}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=4000)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    tfs = tk.load_tfs()
    rows, counts = scenario(tfs, args.ticks)
    print(f"whole-body tick, {args.ticks} ticks of a walk into a curve with a swinging knee (medians, us)")
    print(f"scenario ticks by tracker status: {counts}")
    q0 = rows[0][0]
    contenders = {
        "ours/daqp": lambda: Ours(tfs, "daqp"),
        "ours/kkt": lambda: Ours(tfs, "kkt"),
        "ours/osqp": lambda: Ours(tfs, "osqp"),
        "ours/daqp, no wheels": lambda: Ours(tfs, "daqp", steering=False),
        "pink/daqp": lambda: Pink(tfs, q0, "daqp"),
        "pink/osqp (default tol)": lambda: Pink(tfs, q0, "osqp"),
        "pink/osqp (tol 1e-9)": lambda: Pink(tfs, q0, "osqp", eps_abs=1e-9, eps_rel=1e-9),
    }
    res = run_blocks(contenders, rows)
    print(f"load average while measuring: {os.getloadavg()[0]:.1f} (cores: {os.cpu_count()})")
    print(f"{'contender':28s} {'wall':>9s} {'cpu':>9s}")
    for k, (w, c) in res.items():
        print(f"{k:28s} {w:9.1f} {c:9.1f}")
    default = WholeBodyTracker(tfs, dt=DT).solver_name
    w_def, c_def = res[f"ours/{default}"]
    print(f"default solver: {default}; one tick median {w_def:.1f} us wall, {c_def:.1f} us cpu (goal <= 50)")
    pd_w, pd_c = res["pink/daqp"]
    print(f"ratio pink/daqp        / ours/{default}: {pd_w / w_def:5.1f}x wall, {pd_c / c_def:5.1f}x cpu (goal >= 3)")
    ow, oc = res["ours/osqp"]
    for k in ("pink/osqp (default tol)", "pink/osqp (tol 1e-9)"):
        pw, pc = res[k]
        print(f"ratio {k:23s} / ours/osqp: {pw / ow:5.1f}x wall, {pc / oc:5.1f}x cpu (goal >= 8)")


if __name__ == "__main__":
    main()
