"""Benchmark: one whole-body tracking tick of tfs_kin.wholebody against Pink's solve_ik on the same task.

Run:  .venv/bin/python benchmarks/bench_wholebody.py [--ticks N]

Scenario: the subject speeds up to 1.2 m/s walking straight, then turns into a curve (0.1 rad/s), the knee
swinging +-0.15 m along the walking direction and +-0.05 m vertically at 1 Hz. The states q_k and targets
of one closed-loop rollout (default tracker) are replayed for every contender, so all solve the same problems
on the same model. Each contender replays the rows in a block; the blocks repeat twice, in turn.

Our tick = inputs + kinematics + Jacobians + QP assembly + solve + wheels (SteeringLimiter) + output; the
tracker without its wheel limiter is timed too, and the limiter's own median inside the full tick, to show the
wheels' share. A per-stage breakdown of the compiled tick (inputs, assembly kernel, solver, limiter, finish
kernel, bookkeeping) replays each stage on copies of the tracker's workspace before every tick; the generic
(task-object, Pinocchio) path is timed as well, as the "before" of the compiled one.
Pink's tick = Configuration.update(q) (kinematics, Jacobians) + set_target + solve_ik, with the same frames
(xray_source, xray_detector: x and z position costs; base_link: x, y position and yaw costs), the same gains
(fraction of the error per tick = gain * dt), the same alignment equalities (JointCouplingTask constraints
rx - lx = 0, rz - lz = 0), configuration/velocity/acceleration limits, and a joint-velocity smoothness task.
Pink decides all 11 velocities (its wheels are plain joints), we decide 7 and run the wheels' limiter.

Prints medians (wall clock per call; on a shared machine the CPU-time median is shown too) and ratios; every
contender runs ``--rounds`` blocks (default 3) and the table shows the median over all its ticks and the range
of the per-round medians.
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
from tfs_kin.wholebody import kernels as K
from tfs_kin.wholebody.tracker import _F64_DTYPE, _SHAPE3, _STRIDE, _vec3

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
    """Our tracker replaying the scenario (its own wheel limiter state, so wheels are part of the tick).

    ``shortcut=False``: the solver runs every tick (None: the back-end's default); ``generic=True``: the
    task-object / Pinocchio path. The limiter's own time inside each tick is recorded in ``limiter_ns``."""

    def __init__(self, tfs, solver: str, steering: bool = True, shortcut: bool | None = None, generic: bool = False):
        self.trk = WholeBodyTracker(tfs, dt=DT, solver=solver, steering=steering)
        if shortcut is not None:
            self.trk.unconstrained_shortcut = shortcut
        if generic:
            self.trk.fast_path = False
        self.limiter_ns = []
        if steering:
            lim = self.trk.steering.limiter
            inner = lim.step

            def timed(twist):
                t0 = time.perf_counter_ns()
                out = inner(twist)
                self.limiter_ns.append(time.perf_counter_ns() - t0)
                return out

            lim.step = timed

    def tick(self, row):
        q, joint, torso, jvel, tvel, _v = row
        self.trk.step(q, joint, torso, jvel, tvel)


def breakdown(tfs, rows) -> dict:
    """Median ns per stage of the compiled tick. Before each real tick, each stage is replayed on copies of the
    tracker's workspace (so the real tick is unaffected): inputs (shape checks, packing), assemble (kinematics,
    task rows, H, g, boxes, shortcut check), solver (DAQP on that H, g -- what a tick whose unconstrained
    minimiser is infeasible adds), expand, finish (output, steer rates, status); the limiter is timed inside
    the real tick; bookkeeping = real tick - everything else. Pinocchio: the two frame Jacobians the closed
    form replaced."""
    trk = WholeBodyTracker(tfs, dt=DT)
    ours = Ours.__new__(Ours)
    ours.trk, ours.limiter_ns = trk, []
    lim = trk.steering.limiter
    inner = lim.step

    def timed(twist):
        t0 = time.perf_counter_ns()
        out = inner(twist)
        ours.limiter_ns.append(time.perf_counter_ns() - t0)
        return out

    lim.step = timed
    P, ints, m = trk._P, trk._I, trk._m
    st = K.w_state(m)
    inp = np.zeros((4, 3))
    res = {k: [] for k in ("inputs", "assemble", "solver", "expand", "finish", "tick", "pinocchio")}
    fids = (tfs.frame_id("xray_source"), tfs.frame_id("xray_detector"))
    data = tfs.model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    zero3, none = np.zeros(3), np.zeros(0)
    states = None
    shortcut = 0
    for row in rows:
        q, joint, torso, jvel, tvel, _v = row
        t0 = time.perf_counter_ns()
        qq = np.ascontiguousarray(q, dtype=np.float64)
        if qq.shape != trk._q_shape:
            raise SystemExit("bad q")
        # the checks WholeBodyTracker.step makes, written the same way (inline)
        jt, tor, jv, tv = joint, torso, jvel, tvel
        arr, f64, s3, s8 = np.ndarray, _F64_DTYPE, _SHAPE3, _STRIDE
        if not (type(jt) is arr and jt.dtype is f64 and jt.shape == s3 and jt.strides == s8):
            jt = _vec3(jt, inp[0])
        if not (type(tor) is arr and tor.dtype is f64 and tor.shape == s3 and tor.strides == s8):
            tor = _vec3(tor, inp[1])
        if not (type(jv) is arr and jv.dtype is f64 and jv.shape == s3 and jv.strides == s8):
            jv = _vec3(jv, inp[2])
        if not (type(tv) is arr and tv.dtype is f64 and tv.shape == s3 and tv.strides == s8):
            tv = _vec3(tv, inp[3])
        t1 = time.perf_counter_ns()
        W = trk._W.copy()
        t2 = time.perf_counter_ns()
        code = K.assemble(qq, jt, tor, jv, tv, P, ints, W)
        t3 = time.perf_counter_ns()
        shortcut += bool(code & K.SOLVED)
        H, g = W[K.W_H : K.W_H + 25].reshape(5, 5), W[K.W_G : K.W_G + 5]
        bl, bu = W[K.W_BL : K.W_BL + 5 + m], W[K.W_BL + 5 + m : K.W_BL + 10 + 2 * m]
        t4 = time.perf_counter_ns()
        z, _ok = trk.backend.solve_packed(H, g, bl, bu)
        t5 = time.perf_counter_ns()
        K.expand(z, W, m)
        t6 = time.perf_counter_ns()
        v = np.zeros(trk.layout.nv)
        if states is None:
            K.finish(qq, W, P, ints, zero3, none, none, False, True, v)
        else:
            K.finish(qq, W, P, ints, W[st : st + 3].copy(), states.angles, states.speeds, True, True, v)
        t7 = time.perf_counter_ns()
        for fid in fids:
            pin.computeFrameJacobian(tfs.model, data, q, fid, lwa)
        t8 = time.perf_counter_ns()
        trk.step(q, joint, torso, jvel, tvel)
        t9 = time.perf_counter_ns()
        states = trk.last_wheels
        for k, dt_ns in (("inputs", t1 - t0), ("assemble", t3 - t2), ("solver", t5 - t4), ("expand", t6 - t5),
                         ("finish", t7 - t6), ("pinocchio", t8 - t7), ("tick", t9 - t8)):
            res[k].append(dt_ns)
    out = {k: float(np.median(v)) for k, v in res.items()}
    out["limiter"] = float(np.median(ours.limiter_ns))
    out["shortcut_ticks"] = shortcut
    return out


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


def run_blocks(contenders: dict, rows, rounds: int = 3) -> tuple[dict, dict, dict]:
    """Medians (wall us, cpu us) per contender, the (min, max) of its per-round wall medians, and the median
    limiter time (us) of the contenders that run one. Each contender replays all rows in one block (warm
    caches, as in a control loop); the blocks are repeated ``rounds`` times in turn, so a load that drifts on a
    shared machine hits every contender alike."""
    wall = {k: [] for k in contenders}
    cpu = {k: [] for k in contenders}
    per_round = {k: [] for k in contenders}
    limiter = {}
    for _ in range(rounds):
        for name, make in contenders.items():
            c = make()
            w0 = len(wall[name])
            for row in rows:
                t0, c0 = time.perf_counter_ns(), time.process_time_ns()
                c.tick(row)
                wall[name].append(time.perf_counter_ns() - t0)
                cpu[name].append(time.process_time_ns() - c0)
            per_round[name].append(np.median(wall[name][w0:]) / 1e3)
            if getattr(c, "limiter_ns", None):
                limiter.setdefault(name, []).extend(c.limiter_ns)
    med = {k: (np.median(wall[k]) / 1e3, np.median(cpu[k]) / 1e3) for k in contenders}
    spread = {k: (min(v), max(v)) for k, v in per_round.items()}
    return med, spread, {k: float(np.median(v)) / 1e3 for k, v in limiter.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=4000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    tfs = tk.load_tfs()
    rows, counts = scenario(tfs, args.ticks)
    print(f"whole-body tick, {args.ticks} ticks of a walk into a curve with a swinging knee (medians, us)")
    print(f"scenario ticks by tracker status: {counts}")
    default = WholeBodyTracker(tfs, dt=DT)
    print(f"compiled tick: {default.fast_path} {default.fast_path_reason}")
    q0 = rows[0][0]
    contenders = {
        "ours/daqp": lambda: Ours(tfs, "daqp"),
        "ours/daqp, solver every tick": lambda: Ours(tfs, "daqp", shortcut=False),
        "ours/daqp, no wheels": lambda: Ours(tfs, "daqp", steering=False),
        "ours/osqp": lambda: Ours(tfs, "osqp"),
        "ours/daqp, generic path": lambda: Ours(tfs, "daqp", generic=True),
        "pink/daqp": lambda: Pink(tfs, q0, "daqp"),
        "pink/osqp (default tol)": lambda: Pink(tfs, q0, "osqp"),
        "pink/osqp (tol 1e-9)": lambda: Pink(tfs, q0, "osqp", eps_abs=1e-9, eps_rel=1e-9),
    }
    res, spread, limiter = run_blocks(contenders, rows, args.rounds)
    print(f"load average while measuring: {os.getloadavg()[0]:.1f} (cores: {os.cpu_count()}); {args.rounds} rounds")
    print(f"{'contender':30s} {'wall':>9s} {'cpu':>9s}   per-round wall medians   limiter   tick - limiter")
    for k, (w, c) in res.items():
        lo, hi = spread[k]
        lim = f"{limiter[k]:9.1f} {w - limiter[k]:16.1f}" if k in limiter else ""
        print(f"{k:30s} {w:9.1f} {c:9.1f}   {lo:9.1f} .. {hi:9.1f}   {lim}")
    name = default.solver_name
    w_def, c_def = res[f"ours/{name}"]
    print(f"default solver: {name}; one tick median {w_def:.1f} us wall, {c_def:.1f} us cpu (goal <= 50); "
          f"without the limiter {w_def - limiter[f'ours/{name}']:.1f} us (limiter median {limiter[f'ours/{name}']:.1f}"
          f" us); no-wheels tracker {res['ours/daqp, no wheels'][0]:.1f} us")
    gw = res["ours/daqp, generic path"][0]
    print(f"compiled vs generic path (same tracker, same limiter): {gw / w_def:4.1f}x; without the limiter "
          f"{(gw - limiter['ours/daqp, generic path']) / (w_def - limiter[f'ours/{name}']):4.1f}x")
    pd_w, pd_c = res["pink/daqp"]
    print(f"ratio pink/daqp        / ours/{name}: {pd_w / w_def:5.1f}x wall, {pd_c / c_def:5.1f}x cpu (goal >= 3)")
    ew, ec = res["ours/daqp, solver every tick"]
    print(f"ratio pink/daqp        / ours/daqp, solver every tick: {pd_w / ew:5.1f}x wall, {pd_c / ec:5.1f}x cpu")
    ow, oc = res["ours/osqp"]
    for k in ("pink/osqp (default tol)", "pink/osqp (tol 1e-9)"):
        pw, pc = res[k]
        print(f"ratio {k:23s} / ours/osqp: {pw / ow:5.1f}x wall, {pc / oc:5.1f}x cpu (goal >= 8)")
    print("breakdown of the compiled tick (median ns per stage, stages replayed on copies before each tick):")
    b = breakdown(tfs, rows)
    parts = ("inputs", "assemble", "limiter", "finish")
    for k in parts:
        print(f"  {k:10s} {b[k]:9.0f}")
    print(f"  {'tick':10s} {b['tick']:9.0f}   bookkeeping (tick - the stages above): "
          f"{b['tick'] - sum(b[k] for k in parts):.0f}")
    print(f"  ticks whose unconstrained minimiser was feasible (no solver call): {b['shortcut_ticks']} of {len(rows)}")
    print(f"  a tick that needs the solver adds: solver {b['solver']:.0f} + expand {b['expand']:.0f}")
    print(f"  the Pinocchio frame Jacobians the closed form replaced (2 calls): {b['pinocchio']:.0f}")


if __name__ == "__main__":
    main()
