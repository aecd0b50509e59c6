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
        rel = joint_world - beam_center_world
        dx = c * rel[0] + s * rel[1] + self.cam_noise[k, 0]
        dz = rel[2] + self.cam_noise[k, 1]
        return t, np.array([beam_center_world[0] + c * dx, beam_center_world[1] + s * dx, beam_center_world[2] + dz])

    def laser(self, k: int, chest_xy, torso_yaw: float, pose, laser_xy) -> tuple[float, np.ndarray]:
        """Capture ``k``: world torso pose (x, y, yaw) rebuilt from standoff, lateral offset and torso angle."""
        t = float(self.las_t[k])
        c, s = math.cos(pose[2]), math.sin(pose[2])
        rx, ry = chest_xy[0] - laser_xy[0], chest_xy[1] - laser_xy[1]
        standoff = -(c * rx + s * ry) + self.las_noise[k, 0]  # along the laser line (-x of base)
        lateral = -s * rx + c * ry + self.las_noise[k, 1]
        rel_yaw = (torso_yaw - pose[2] + math.pi) % (2.0 * math.pi) - math.pi + self.las_noise[k, 2]
        x = laser_xy[0] - c * standoff - s * lateral
        y = laser_xy[1] - s * standoff + c * lateral
        return t, np.array([x, y, pose[2] + rel_yaw])
