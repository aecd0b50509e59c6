"""Compiled 1 kHz part of the follow loop: platform twist, servos, steering-impulse limit and the plant step.

:func:`tfs_kin.studies.follow.run_follow` keeps Python at the controller rate (100 Hz) and below: sensors,
estimator, controller, the Ruckig blend and the safety supervisor's verdicts are prepared there, and
:func:`run_ticks` then runs the ticks up to the next controller tick in one compiled call (steps 5-7 and 9 of
the loop in :mod:`.follow`; the equations are documented there and in :mod:`.follow_axes` and
:mod:`tfs_kin.plant.kernels`). Every expression is the one the Python loop evaluated before it was compiled, so
the results are the same to round-off (``tests/test_follow_fast.py`` compares them with figures recorded from
the Python loop).

Why hand-written and compiled: the tick's arithmetic is a few hundred flops on 3..7-sized arrays; through
NumPy it cost ~300 us of call overhead per tick (realtime factor ~3), compiled it takes a few us.
"""

from __future__ import annotations

import math

import numpy as np

from ..plant import kernels as PK
from ..plant.kernels import jit, wrap
from .follow_axes import axis_voltages

# indices of the loop's float parameters ``lp`` (see :func:`loop_params` in :mod:`.follow`)
(LP_DT, LP_KP_POSE, LP_VLIN, LP_WMAX, LP_DRIVE, LP_KP_PL, LP_KV_PL, LP_C_PL, LP_PD_KP, LP_PD_KD, LP_FF,
 LP_BIAS_COMP, LP_POSE_SAT_M, LP_POSE_SAT_RAD, LP_STEER_STEP, LP_JUMP_MAX, LP_HOLD_JUMP, LP_HOLD_MAX,
 LP_PREVIEW, LP_PD_SX, LP_PD_SY, LP_PD_SZ, LP_AXIS_FF, LP_TICK_STEER, LP_HOLD_SPEED) = range(25)
N_LP = 25
# counters ``cnt``: steer steps shortened, held back, the present run of held ticks
CNT_SLOWED, CNT_HELD, CNT_RUN, CNT_SHAPED, CNT_STEER_HOLD = range(5)
#: then the steering shaper's state (``lp[LP_TICK_STEER]``): shaped command (n), its rate (n), last goal (n)
N_CNT = 5
#: hysteresis of the branch choice against the wheel's heading (rad)
FLIP_HYST_RAD = math.radians(10.0)


def n_counters(n_wheels: int) -> int:
    """Length of the counter/state array ``cnt`` for ``n_wheels`` MIWDs."""
    return N_CNT + 3 * n_wheels


@jit
def twist_command(q, ref_p, ref_v, lp, wheels):
    """Platform twist (3, base frame) the steering is set for: reference velocity + pose feedback with the pose
    errors saturated, within the platform speed and yaw-rate limits and every wheel's drive-speed limit
    (uniform scaling, the ICR's wheel speeds ``|(vx - wz y_i, vy + wz x_i)|``). Also returns the saturated
    base-frame errors ``e3`` (3,) and the reference velocity in the base frame ``(vxr, vyr)``."""
    yaw = math.atan2(q[3], q[2])
    c, s = math.cos(yaw), math.sin(yaw)
    ex, ey = ref_p[0] - q[0], ref_p[1] - q[1]
    eth = wrap(ref_p[2] - yaw)
    vxr = c * ref_v[0] + s * ref_v[1]
    vyr = -s * ref_v[0] + c * ref_v[1]
    ebx, eby = c * ex + s * ey, -s * ex + c * ey
    ebn = math.hypot(ebx, eby)
    sat_m, sat_r = lp[LP_POSE_SAT_M], lp[LP_POSE_SAT_RAD]
    if ebn > sat_m:
        ebx, eby = ebx * sat_m / ebn, eby * sat_m / ebn
    eths = min(max(eth, -sat_r), sat_r)
    kp = lp[LP_KP_POSE]
    twx, twy = vxr + kp * ebx, vyr + kp * eby
    wmax = lp[LP_WMAX]
    twz = min(max(ref_v[2] + kp * eths, -wmax), wmax)
    sp = math.hypot(twx, twy)
    vlin = lp[LP_VLIN]
    if sp > vlin:
        twx, twy = twx * vlin / sp, twy * vlin / sp
    top = 0.0
    for i in range(wheels.shape[0]):
        top = max(top, math.hypot(twx - twz * wheels[i, 1], twy + twz * wheels[i, 0]))
    if top > lp[LP_DRIVE]:
        f = lp[LP_DRIVE] / top
        twx, twy, twz = twx * f, twy * f, twz * f
    return np.array([twx, twy, twz]), np.array([ebx, eby, eths]), vxr, vyr


@jit
def tick_steering(tw, k, presteer, steer, last, lp, wheels, cmd, was_held):
    """Steer commands (n,) of one tick from the ICR inverse of the twist ``tw`` (3, base frame; eq 1:
    ``u_i = (vx - wz y_i, vy + wz x_i)``, angle ``atan2(u_y, u_x)``), each wheel on the branch (``+- pi``) nearer
    its previous command ``last`` so that the command is continuous, unless the other branch is nearer the
    wheel's present heading ``steer`` by more than ``2 FLIP_HYST_RAD``: then the drive reverses instead of the
    wheel chasing a direction that sweeps round (a twist that passes near zero, e.g. a plan that steps back
    before it walks off: measured, the wheels turned 150 degrees and the platform fell 300 mm behind).
    Below the hold speed (``lp[LP_HOLD_SPEED]``, every wheel's ``|u_i|``) the twist's direction is noise (a
    standing subject's sway, a small step): the wheels turn to ``presteer[k]`` (the headings of the plan's next
    motion, NaN: none known) or keep their commands; once held (``was_held``) they are released above twice
    the hold speed (hysteresis). Writes ``cmd`` and returns True where the steering was held or pre-set."""
    n = steer.shape[0]
    top = 0.0
    for i in range(n):
        top = max(top, math.hypot(tw[0] - tw[2] * wheels[i, 1], tw[1] + tw[2] * wheels[i, 0]))
    held = top < lp[LP_HOLD_SPEED] * (2.0 if was_held else 1.0)
    for i in range(n):
        if held:
            a = presteer[k, i]
            if math.isnan(a):
                cmd[i] = last[i]
                continue
        else:
            a = math.atan2(tw[1] + tw[2] * wheels[i, 0], tw[0] - tw[2] * wheels[i, 1])
        d = wrap(a - last[i])
        if d > 0.5 * math.pi:
            d -= math.pi
        elif d < -0.5 * math.pi:
            d += math.pi
        g = last[i] + d
        e = wrap(g - steer[i])
        if abs(e) > 0.5 * math.pi + FLIP_HYST_RAD:  # the other branch is nearer the wheel: drive reversed instead
            g -= math.pi if e > 0.0 else -math.pi
        cmd[i] = g
    return held


@jit
def run_ticks(k0, k1, plan_p, plan_v, t_plan, pre_P, pre_V, pre_A, BP, BV, BA, angles, drives, brakes, lp, M_p,
              couple, axp, cnt, S_pose, S_axes, S_nu, S_ud, S_ua, S_steer, S_speed, S_ref, S_blend, S_slip,
              S_twist, st, pf, pa, wheels, iq, q, nu, steer, rolled, cmd_prev, M, P, G, N, A, W, h, ud_out, ua_out,
              hit, bm, bc, bS, bizz, qa_ref, armature, presteer):
    """Ticks ``k0 .. k1-1`` of the follow loop (module doc), writing the per-tick records ``S_*`` and updating
    the plant state (the arrays of :meth:`tfs_kin.plant.PlanarPlant.state_arrays`) in place.

    ``plan_p``/``plan_v`` (7,) and ``t_plan``: the causal controllers' plan, extrapolated linearly; with
    ``lp[LP_PREVIEW]`` the preview tables ``pre_P/V/A`` (K, 7) are read instead. ``BP/BV/BA`` (k1-k0, 7): the
    Ruckig blend of these ticks. ``angles`` (k1-k0, n): the steering command of each tick (one row repeated
    for the ICR inverse at the controller rate; the SteeringLimiter's 1 kHz commands with ``steering="limiter"``).
    ``drives`` / ``brakes`` (k1-k0,): the supervisor's verdicts (drives off -> zero voltages; brakes: the hold).
    ``M_p`` (3, 7): the platform's rows of the mass matrix (feed-forward masses; with ``lp[LP_AXIS_FF]`` the
    axes' planned accelerations are fed forward through its last four columns). With ``lp[LP_TICK_STEER]`` the
    steering is computed here on every tick instead (:func:`tick_steering` of the tick's twist command, pre-set
    headings ``presteer`` (K, n)) and ``angles`` is not read.
    """
    dt = lp[LP_DT]
    n = steer.shape[0]
    Klast = pre_P.shape[0] - 1
    ff = lp[LP_FF] != 0.0
    cw, bw = pf[PK.PF_CW], pf[PK.PF_BW]
    steer_step = lp[LP_STEER_STEP]
    jump_max, hold_jump, hold_max = lp[LP_JUMP_MAX], lp[LP_HOLD_JUMP], lp[LP_HOLD_MAX]
    ref_p = np.empty(7)
    ref_v = np.empty(7)
    ref_a = np.empty(7)
    ax = np.empty(4)
    tick_steer = lp[LP_TICK_STEER] != 0.0
    goal = np.empty(n)
    # the shaper's state lives in ``cnt`` so that a re-run of the period from a snapshot restores it too
    sh_s = cnt[N_CNT : N_CNT + n]
    sh_w = cnt[N_CNT + n : N_CNT + 2 * n]
    last_cmd = cnt[N_CNT + 2 * n : N_CNT + 3 * n]
    if tick_steer and cnt[CNT_SHAPED] == 0.0:
        sh_s[:] = steer
        sh_w[:] = 0.0
        if st[PK.ST_CMD_VALID] != 0.0:
            sh_w[:] = cmd_prev[1]
        last_cmd[:] = steer
        cnt[CNT_SHAPED] = 1.0
    sh_servo = np.empty((2, n))
    sh_prev = np.empty(n)
    w_max, a_max = pf[PK.PF_STEER_STEP] / dt, pf[PK.PF_STEER_ACC]
    for k in range(k0, k1):
        j = k - k0
        t = k * dt
        if lp[LP_PREVIEW] != 0.0:  # preview: the plan on every tick (end of the tick), acceleration fed forward
            kk = min(k + 1, Klast)
            for i in range(7):
                ref_p[i] = pre_P[kk, i] + BP[j, i]
                ref_v[i] = pre_V[kk, i] + BV[j, i]
                ref_a[i] = pre_A[kk, i] + BA[j, i]
        else:
            tau = t - t_plan
            for i in range(7):
                ref_p[i] = plan_p[i] + plan_v[i] * (tau + dt) + BP[j, i]
                ref_v[i] = plan_v[i] + BV[j, i]
                ref_a[i] = BA[j, i]
        yaw = math.atan2(q[3], q[2])
        c, s = math.cos(yaw), math.sin(yaw)
        for i in range(4):
            ax[i] = q[iq[i]]
        # 6. platform twist and its admissible part for the present steer angles
        tw, e3, vxr, vyr = twist_command(q, ref_p, ref_v, lp, wheels)
        kb = int(st[PK.ST_K])
        Nb = N[:, :kb].copy()
        achieved = PK.mv(Nb, PK.mtv(Nb, tw))
        speeds = PK.mv(W, achieved)
        top = 0.0
        for i in range(n):
            top = max(top, abs(speeds[i]))
        if top > lp[LP_DRIVE]:
            achieved *= lp[LP_DRIVE] / top
            speeds *= lp[LP_DRIVE] / top
        # 7. platform servo in twist space, pushed along the admissible direction(s) with the least wheel force
        ev3 = np.array([vxr - nu[0], vyr - nu[1], ref_v[2] - nu[2]])
        a3 = np.array([c * ref_a[0] + s * ref_a[1], -s * ref_a[0] + c * ref_a[1], ref_a[2]])
        if ff:
            acc3 = a3 + lp[LP_KV_PL] * ev3 + lp[LP_KP_PL] * e3
            F3 = bw * PK.mtv(W, PK.mv(W, nu[:3]))
            for r in range(3):
                for i in range(3):
                    F3[r] += M_p[r, i] * acc3[i]
                if lp[LP_AXIS_FF] != 0.0:  # decoupling: the reaction of the axes' planned accelerations
                    for i in range(4):
                        F3[r] += M_p[r, 3 + i] * ref_a[3 + i]
        else:
            F3 = lp[LP_C_PL] * (lp[LP_PD_KD] * ev3 + lp[LP_PD_KP] * e3) * lp[LP_PD_SX : LP_PD_SZ + 1]
        WN = PK.mm(W, Nb)
        Gk = PK.mtm(WN, WN)
        if kb > 1:
            rhs = np.empty((kb, 1))
            rhs[:, 0] = PK.mtv(Nb, F3)
            fw = PK.mv(WN, PK.spd_solve(Gk, rhs)[:, 0])
        else:
            fw = WN[:, 0] * ((Nb[0, 0] * F3[0] + Nb[1, 0] * F3[1] + Nb[2, 0] * F3[2]) / Gk[0, 0])
        ud = fw / cw
        # axes: the beam stays where the plan put it although the platform is off its own reference
        ebx_u = c * (ref_p[0] - q[0]) + s * (ref_p[1] - q[1])
        ax_ref = ref_p[3:].copy()
        ax_v = ref_v[3:].copy()
        ax_ref[0] += ebx_u
        ax_ref[1] += ebx_u
        ax_v[0] += vxr - nu[0]
        ax_v[1] += vxr - nu[0]
        ua = axis_voltages(ax_ref, ax_v, ref_a[3:].copy(), a3, ax, nu[3:].copy(), ff, lp[LP_BIAS_COMP] != 0.0,
                           h[3:].copy(), couple, axp)
        # 8. the supervisor's verdict for this tick (evaluated in Python on the same encoder readings)
        if not drives[j]:
            ud = ud * 0.0
            ua = ua * 0.0
            st[PK.ST_BRAKE] = 1.0 if brakes[j] else 0.0
        # steering slowed where its lateral tyre impulse would kick the axis pairs apart (docs/follow.md)
        if tick_steer:
            held = tick_steering(tw, k, presteer, sh_s, last_cmd, lp, wheels, goal, cnt[CNT_STEER_HOLD] != 0.0)
            cnt[CNT_STEER_HOLD] = 1.0 if held else 0.0
            last_cmd[:] = goal
            # shaped toward the goal along the servo's own braking law without feed-forward of the goal's rate:
            # a feasible command (rate, acceleration) that never runs past the present goal
            sh_prev[:] = sh_s
            sh_servo[0, :] = goal
            sh_servo[1, :] = sh_w
            PK.steer_servo(goal, sh_s, sh_servo, dt, w_max, a_max)
            if jump_max < math.inf:  # the step's tyre impulse on the axis pairs (docs/follow.md)
                jmp = PK.reprojection_jump(sh_s, st, pf, nu, M, wheels)
                dvd = max(abs(jmp[3] - jmp[4]), abs(jmp[5] - jmp[6]))
                # and ahead: the servos need t_stop = |w| / a to stop, so the step is also judged where the present
                # rate would carry it by then (its impulse spread over the t_stop / dt ticks): near the 2-MIWD
                # singular steering the impulse per step grows faster than a servo with inertia can brake
                wtop = 0.0
                for i in range(n):
                    wtop = max(wtop, abs(sh_servo[1, i]))
                t_stop = wtop / a_max if a_max < math.inf else 0.0
                m_stop = t_stop / dt
                if m_stop > 1.0:
                    probe = sh_prev + sh_servo[1] * t_stop
                    jp = PK.reprojection_jump(probe, st, pf, nu, M, wheels)
                    dvp = max(abs(jp[3] - jp[4]), abs(jp[5] - jp[6])) / m_stop
                    dvd = max(dvd, dvp)
                if dvd > jump_max:  # slowed as far as the servo's acceleration allows this tick
                    cnt[CNT_SLOWED] += 1
                    r = jump_max / dvd
                    for i in range(n):
                        lo, hi = max(-w_max, sh_w[i] - a_max * dt), min(w_max, sh_w[i] + a_max * dt)
                        w = min(max((sh_s[i] - sh_prev[i]) * r / dt, lo), hi)
                        sh_s[i] = sh_prev[i] + w * dt
                        sh_servo[1, i] = w
            sh_w[:] = sh_servo[1]
            goal[:] = sh_s
        else:
            goal[:] = angles[j]
        cmd = goal.copy()
        dst = np.empty(n)
        moving = False
        for i in range(n):
            dst[i] = min(max(wrap(goal[i] - steer[i]), -steer_step), steer_step)
            moving = moving or dst[i] != 0.0
        if moving and not tick_steer:
            cand = steer + dst
            jmp = PK.reprojection_jump(cand, st, pf, nu, M, wheels)
            dvd = max(abs(jmp[3] - jmp[4]), abs(jmp[5] - jmp[6]))
            if dvd > jump_max:
                cnt[CNT_SLOWED] += 1
                cand = steer + dst * (jump_max / dvd)
                jmp = PK.reprojection_jump(cand, st, pf, nu, M, wheels)
                if max(abs(jmp[3] - jmp[4]), abs(jmp[5] - jmp[6])) > hold_jump and cnt[CNT_RUN] < hold_max:
                    cand = steer.copy()
                    cnt[CNT_RUN] += 1
                    cnt[CNT_HELD] += 1
                else:
                    cnt[CNT_RUN] = 0
                cmd = cand
            else:
                cnt[CNT_RUN] = 0
        PK.plant_step(ud, ua, cmd, st, pf, pa, wheels, iq, q, nu, steer, rolled, cmd_prev, M, P, G, N, A, W, h,
                      ud_out, ua_out, hit, bm, bc, bS, bizz, qa_ref, armature)
        # 9. record
        S_pose[k, 0], S_pose[k, 1], S_pose[k, 2] = q[0], q[1], math.atan2(q[3], q[2])
        for i in range(4):
            S_axes[k, i] = q[iq[i]]
            S_ua[k, i] = ua_out[i]
        for i in range(7):
            S_nu[k, i] = nu[i]
            S_ref[k, i] = ref_p[i]
            S_blend[k, i] = BP[j, i]
        for i in range(n):
            S_ud[k, i] = ud_out[i]
            S_steer[k, i] = steer[i]
            S_speed[k, i] = speeds[i]
        S_slip[k] = st[PK.ST_SLIP]
        S_twist[k] = abs(achieved[0] - tw[0]) + abs(achieved[1] - tw[1]) + abs(achieved[2] - tw[2])
