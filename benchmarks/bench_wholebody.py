"""Benchmark: one whole-body tracking tick of tfs_kin.wholebody against Pink's solve_ik on the same task.

Run:  .venv/bin/python benchmarks/bench_wholebody.py [--ticks N]

Scenario: the subject speeds up to 1.2 m/s walking straight, then turns into a curve (0.1 rad/s), the knee
swinging +-0.15 m along the walking direction and +-0.05 m vertically at 1 Hz. The states q_k and targets of one closed-loop rollout
(default tracker) are replayed for every contender, so all solve the same problems on the same model.

Our tick = inputs + kinematics + Jacobians + QP assembly + solve + wheels (SteeringLimiter) + output.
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


def time_ours(tfs, rows, solver: str):
    trk = WholeBodyTracker(tfs, dt=DT, solver=solver)
    wall, cpu = [], []
    for q, joint, torso, jvel, tvel, _v in rows:
        t0, c0 = time.perf_counter_ns(), time.process_time_ns()
        trk.step(q, joint, torso, jvel, tvel)
        wall.append(time.perf_counter_ns() - t0)
        cpu.append(time.process_time_ns() - c0)
    return np.median(wall) / 1e3, np.median(cpu) / 1e3


def time_pink(tfs, rows, solver: str, **solver_kwargs):
    import pink
    from pink.limits import AccelerationLimit, ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask, JointCouplingTask, JointVelocityTask, LinearHolonomicTask

    model = tfs.model
    trk = WholeBodyTracker(tfs, dt=DT)  # only for the task weights/gains and the station geometry
    conf = pink.Configuration(model, model.createData(), rows[0][0])
    wb, kb = trk.beam.weight, trk.beam.gain
    src = FrameTask("xray_source", position_cost=[wb, 0.0, wb], orientation_cost=0.0, gain=kb * DT)
    det = FrameTask("xray_detector", position_cost=[wb, 0.0, wb], orientation_cost=0.0, gain=kb * DT)
    wp = trk.platform.sqrt_w**2
    base = FrameTask(
        "base_link", position_cost=[wp[0], wp[1], 0.0], orientation_cost=[0.0, 0.0, wp[2]], gain=trk.platform.gain * DT
    )
    sel = np.zeros((2, model.nv))
    sel[0, tfs.v_index("rx")] = sel[1, tfs.v_index("lx")] = 1.0
    posture = LinearHolonomicTask(sel, np.zeros(2), tfs.neutral(), cost=math.sqrt(1e-3), gain=DT)
    smooth = JointVelocityTask(cost=math.sqrt(trk.smoothness.weight))
    cons = [
        JointCouplingTask(["rx", "lx"], [1.0, -1.0], 1.0, conf),
        JointCouplingTask(["rz", "lz"], [1.0, -1.0], 1.0, conf),
    ]
    acc = np.full(model.nv, 50.0)
    for a in ("rx", "lx"):
        acc[tfs.v_index(a)] = LIMITS.horizontal_accel_mps2
    for a in ("rz", "lz"):
        acc[tfs.v_index(a)] = LIMITS.vertical_accel_mps2
    acc[:3] = (LIMITS.platform_accel_mps2, LIMITS.platform_accel_mps2, LIMITS.platform_yaw_accel_rps2)
    acc_limit = AccelerationLimit(model, acc)
    limits = [ConfigurationLimit(model), VelocityLimit(model), acc_limit]
    tasks = [src, det, base, posture, smooth]
    wall, cpu = [], []
    v_prev = np.zeros(model.nv)
    for q, joint, torso, jvel, tvel, v_ours in rows:
        t0, c0 = time.perf_counter_ns(), time.process_time_ns()
        conf.update(q)
        rot = conf.get_transform_frame_to_world("base_link").rotation
        aim = joint + jvel * DT  # the predicted target at t + dt
        src.set_target(pin.SE3(rot, aim))
        det.set_target(pin.SE3(rot, aim))
        sx, sy, syaw = trk.platform.station(torso)
        base.set_target(pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, syaw), np.array([sx, sy, 0.0])))
        smooth.set_target(v_prev[3:], DT)
        acc_limit.set_last_integration(v_prev, DT)
        pink.solve_ik(conf, tasks, DT, solver=solver, limits=limits, constraints=cons, safety_break=False,
                      **solver_kwargs)
        wall.append(time.perf_counter_ns() - t0)
        cpu.append(time.process_time_ns() - c0)
        v_prev = v_ours
    return np.median(wall) / 1e3, np.median(cpu) / 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=4000)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    tfs = tk.load_tfs()
    rows, counts = scenario(tfs, args.ticks)
    print(f"whole-body tick, {args.ticks} ticks of a walk into a curve with a swinging knee (medians, us)")
    print(f"scenario ticks by tracker status: {counts}")
    res = {}
    for name in ("kkt", "daqp", "osqp"):
        res[f"ours/{name}"] = time_ours(tfs, rows, name)
    res["pink/daqp"] = time_pink(tfs, rows, "daqp")
    res["pink/osqp (default tol)"] = time_pink(tfs, rows, "osqp")
    res["pink/osqp (tol 1e-9)"] = time_pink(tfs, rows, "osqp", eps_abs=1e-9, eps_rel=1e-9)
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
