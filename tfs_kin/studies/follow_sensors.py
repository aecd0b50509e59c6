"""Closed-loop sensor sampling for the follow study: camera (joint in the image plane) and laser (chest).

The measurements depend on where the platform and axes are, so they are taken inside the loop at each
sensor's capture instants; all random effects (noise, dropped frames, occlusion intervals) are drawn up front
from one seeded generator, vectorised, so a run is bit-reproducible and the per-sample cost is an index.

* camera (eqs 5-6): image-plane offset of the joint from the beam centre, (x along base x, z up), every
  1/camera_hz s, available ``camera_latency_s`` later; a dropped frame or an occluded joint gives NaN;
* laser (eqs 2-4): chest standoff along the laser line, lateral offset of the chest and torso angle relative
  to the platform, every 1/laser_hz s, available ``laser_latency_s`` later.

Default noise/latency/dropout figures are assumptions (the seed gives the rates only): see
:class:`SensorConfig`.

Relation to :mod:`tfs_kin.motion.sensors` (the sensor models of the motion module): the measurement
equations are the same as that module's ``camera_offsets_eq``, ``standoff_eq`` and ``heading_eq``
(``tests/test_follow_fast.py`` checks the noise-free captures against them), written inline here because
those functions validate and broadcast every argument (~50 us a call; 160 captures per simulated second cost a
third of the compiled loop's budget when they were called, measured). What else differs, and why:
its :class:`~tfs_kin.motion.sensors.Camera` draws a whole stream for a platform trajectory known in advance
(open loop), while here every capture is taken against the platform state the loop has just produced (closed
loop: the trajectory does not exist before the capture); its :class:`~tfs_kin.motion.sensors.LaserScanner`
ray-traces a chest ellipse and fits a line per scan (~0.1-1 ms of Python per scan, 50 per simulated second:
more than the whole compiled loop's budget), where this laser adds Gaussian noise and stray returns to the exact
equations. The noise figures are this module's :class:`SensorConfig` (kept so that the study's recorded results
stay reproducible).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import RATES


@dataclass(frozen=True)
class SensorConfig:
    """Sensor models. Rates from the seed (camera 60 Hz) / params (laser 50 Hz, assumption); the rest are
    assumptions: a 1-frame camera latency plus processing, ~1 mm image noise at the joint, a few % dropped
    frames and occasional 0.1-0.3 s occlusions; a laser line fit good to ~2 mm and ~1 deg."""

    camera_hz: float = RATES.camera_hz
    camera_latency_s: float = 0.025
    camera_noise_m: float = 1.0e-3
    camera_dropout: float = 0.02
    occlusions_per_s: float = 0.1
    occlusion_s: tuple[float, float] = (0.1, 0.3)
    laser_hz: float = RATES.laser_hz
    laser_latency_s: float = 0.010
    laser_noise_m: float = 2.0e-3
    laser_heading_noise_rad: float = math.radians(1.0)
    laser_spike_prob: float = 0.005


class SensorStreams:
    """Pre-drawn random streams and capture schedules of both sensors over ``duration_s``."""

    def __init__(self, cfg: SensorConfig, duration_s: float, seed: int = 0):
        self.cfg = cfg
        rng = np.random.default_rng(seed)
        self.cam_t = np.arange(0.0, duration_s + 1e-9, 1.0 / cfg.camera_hz)
        n = self.cam_t.size
        self.cam_noise = rng.normal(0.0, cfg.camera_noise_m, (n, 2))
        ok = rng.random(n) >= cfg.camera_dropout
        n_occ = rng.poisson(cfg.occlusions_per_s * duration_s)
        starts = rng.uniform(0.5, max(0.5, duration_s), n_occ)
        lengths = rng.uniform(cfg.occlusion_s[0], cfg.occlusion_s[1], n_occ)
        self.occlusions = [(float(s), float(s + d)) for s, d in zip(starts, lengths, strict=True)]
        for s, e in self.occlusions:
            ok &= ~((self.cam_t >= s) & (self.cam_t < e))
        self.cam_ok = ok
        self.las_t = np.arange(0.0, duration_s + 1e-9, 1.0 / cfg.laser_hz)
        m = self.las_t.size
        sig = [cfg.laser_noise_m, cfg.laser_noise_m, cfg.laser_heading_noise_rad]
        self.las_noise = rng.normal(0.0, 1.0, (m, 3)) * sig
        spikes = rng.random(m) < cfg.laser_spike_prob
        self.las_noise[spikes, 0] += rng.choice([-1.0, 1.0], spikes.sum()) * 0.3  # a stray scan return (300 mm)

    def camera(self, k: int, joint_world, pose, beam_center_world) -> tuple[float, np.ndarray]:
        """Capture ``k``: world-frame joint measurement (3,) rebuilt from the image offset, or NaN when lost.

        The camera sees the offset d = (x, z) of the joint from the beam centre in the image plane (eqs 5-6);
        the estimator turns it back into a world point with the encoder pose at the capture instant.
        """
        t = float(self.cam_t[k])
        if not self.cam_ok[k]:
            return t, np.full(3, np.nan)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        rel = joint_world - beam_center_world  # eqs 5-6 (tfs_kin.motion.sensors.camera_offsets_eq; module doc)
        dx = c * rel[0] + s * rel[1] + self.cam_noise[k, 0]
        dz = rel[2] + self.cam_noise[k, 1]
        return t, np.array([beam_center_world[0] + c * dx, beam_center_world[1] + s * dx, beam_center_world[2] + dz])

    def laser(self, k: int, chest_xy, torso_yaw: float, pose, laser_xy) -> tuple[float, np.ndarray]:
        """Capture ``k``: world torso pose (x, y, yaw) rebuilt from standoff, lateral offset and torso angle
        (``laser_xy``: the laser's world position)."""
        t = float(self.las_t[k])
        c, s = math.cos(pose[2]), math.sin(pose[2])
        rx, ry = chest_xy[0] - laser_xy[0], chest_xy[1] - laser_xy[1]
        # eqs 2-4 (tfs_kin.motion.sensors.standoff_eq / heading_eq; module doc): standoff along the laser line
        # (-x of base) from the laser, torso angle relative to the platform; the lateral offset across the line
        # completes the chest position
        standoff = -(c * rx + s * ry) + self.las_noise[k, 0]
        lateral = -s * rx + c * ry + self.las_noise[k, 1]
        rel_yaw = (torso_yaw - pose[2] + math.pi) % (2.0 * math.pi) - math.pi + self.las_noise[k, 2]
        x = laser_xy[0] - c * standoff - s * lateral
        y = laser_xy[1] - s * standoff + c * lateral
        return t, np.array([x, y, pose[2] + rel_yaw])


class SensorFeed:
    """The sensor queues of the follow loop, advanced at the controller ticks only.

    A capture at tick ``k`` measures the platform state at the start of that tick (the recorded state after
    tick ``k - 1``) and is fused when ``t_capture + latency <= t``. Because the estimate is read only at the
    controller ticks, fusing the samples that arrived since the last controller tick then, in arrival order,
    gives the estimator exactly the sequence of the tick-by-tick loop. The filters' ``t_last`` after each
    fused sample is logged with its arrival tick, so :meth:`predicting_series` rebuilds the per-tick
    "predicting" flags afterwards (vectorised).
    """

    def __init__(self, streams: SensorStreams, mot, geo, dt: float, n_ticks: int, estimators, q0, iq_axes):
        cfg = streams.cfg
        self.streams, self.mot, self.geo, self.est = streams, mot, geo, estimators
        self.dt, self.K = dt, n_ticks
        tg = np.arange(n_ticks) * dt + 1e-12  # the loop's test: sample time <= t + 1e-12
        self.cam_cap = np.searchsorted(tg, streams.cam_t, side="left")
        self.cam_arr = np.searchsorted(tg, streams.cam_t + cfg.camera_latency_s, side="left")
        self.las_cap = np.searchsorted(tg, streams.las_t, side="left")
        self.las_arr = np.searchsorted(tg, streams.las_t + cfg.laser_latency_s, side="left")
        self.ic = self.il = 0  # next capture
        self.jc = self.jl = 0  # next fusion
        self.cam_z: list = []
        self.las_z: list = []
        self.q0 = (float(q0[0]), float(q0[1]), math.atan2(q0[3], q0[2]))
        self.ax0 = np.asarray(q0, dtype=float)[iq_axes].copy()
        self.log = {"joint": [], "torso_xy": [], "heading": []}

    def _state(self, k, S_pose, S_axes):
        if k == 0:
            return self.q0, self.ax0
        p = S_pose[k - 1]
        return (float(p[0]), float(p[1]), float(p[2])), S_axes[k - 1]

    def advance(self, k: int, S_pose, S_axes) -> None:
        """Capture every sample due by tick ``k`` and fuse every sample arrived by then."""
        st, geo, mot = self.streams, self.geo, self.mot
        n_cam, n_las = st.cam_t.size, st.las_t.size
        while self.ic < n_cam and self.cam_cap[self.ic] <= k:
            kc = int(self.cam_cap[self.ic])
            pose, ax = self._state(kc, S_pose, S_axes)
            c, s = math.cos(pose[2]), math.sin(pose[2])
            bxx = geo.bc_x0 + ax[1]
            bc = np.array([pose[0] + c * bxx - s * geo.bc_y, pose[1] + s * bxx + c * geo.bc_y, ax[3]])
            self.cam_z.append(st.camera(self.ic, mot.joint[kc], pose, bc))
            self.ic += 1
        while self.il < n_las and self.las_cap[self.il] <= k:
            kc = int(self.las_cap[self.il])
            pose, _ = self._state(kc, S_pose, S_axes)
            c, s = math.cos(pose[2]), math.sin(pose[2])
            lx, ly = geo.laser_xy
            lxy = (pose[0] + c * lx - s * ly, pose[1] + s * lx + c * ly)
            self.las_z.append(st.laser(self.il, mot.chest[kc, :2], mot.torso[kc, 2], pose, lxy))
            self.il += 1
        est, log = self.est, self.log
        while self.jc < self.ic and self.cam_arr[self.jc] <= k:
            tc, z = self.cam_z[self.jc]
            est.joint.update(tc, z)
            log["joint"].append((int(self.cam_arr[self.jc]), _t_last(est.joint)))
            self.jc += 1
        while self.jl < self.il and self.las_arr[self.jl] <= k:
            tl, z = self.las_z[self.jl]
            est.torso.update(tl, z)
            a = int(self.las_arr[self.jl])
            log["torso_xy"].append((a, _t_last(est.torso_xy)))
            log["heading"].append((a, _t_last(est.heading)))
            self.jl += 1

    def predicting_series(self) -> np.ndarray:
        """(K, 2) bool: [camera, laser] estimate resting on prediction on each tick (True before the filters
        are initialised), as :meth:`tfs_kin.estimation.KinematicFilter.predicting` said on that tick."""
        ticks = np.arange(self.K)
        t = ticks * self.dt

        def state(name):
            lg = self.log[name]
            if not lg:
                return np.full(self.K, np.nan)
            at = np.array([a for a, _ in lg])
            tl = np.array([b for _, b in lg])
            i = np.searchsorted(at, ticks, side="right") - 1
            return np.where(i >= 0, tl[np.maximum(i, 0)], np.nan)

        est = self.est
        out = np.ones((self.K, 2), dtype=bool)
        tj, tx, th = state("joint"), state("torso_xy"), state("heading")
        ready = ~(np.isnan(tj) | np.isnan(tx) | np.isnan(th))
        with np.errstate(invalid="ignore"):
            pj = (t - tj) > est.joint.stale_s
            pt = ((t - tx) > est.torso_xy.stale_s) | ((t - th) > est.heading.stale_s)
        out[ready, 0] = pj[ready]
        out[ready, 1] = pt[ready]
        return out


def _t_last(f) -> float:
    return math.nan if f.t_last is None else float(f.t_last)
