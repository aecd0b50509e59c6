"""Standalone MeshCat HTML: a robot at one configuration, or an animation of a motion with extra objects.

Both files open in a browser with no server running: the viewer JavaScript and every scene command are
inlined (see :class:`~tfs_kin.viz.scene.RecordingWindow`). Typical use from a study::

    from tfs_kin.viz import Points, Segments, polyline, write_animation_html
    write_animation_html("follow.html", tfs, t, qs, extras=[
        Points("subject/joints", joints_txn3),                 # (T, n, 3): animated
        Segments("subject/bones", joints_txn3[:, a], joints_txn3[:, b]),
        Segments("beam", src_t3[:, None], det_t3[:, None], color=(1, 0.2, 0.2)),
        Points("target", [[1.0, 0.0, 0.5]]),                     # (n, 3): static
    ])

The animation is sampled at a uniform ``fps`` (configurations interpolated with ``pin.interpolate``, extras
linearly), because MeshCat animation tracks are indexed by frame number.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import meshcat.animation as manim
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from ..atomic import atomic_write
from ..errors import InputError
from ..validation import finite_array, finite_scalar, increasing_time
from .scene import add_points, add_robot, add_segments, set_camera, static_visualizer

#: default camera of the scenes: behind-left of the TFS, above knee height (world, m)
DEFAULT_CAMERA = (-3.8, 2.8, 2.2)
DEFAULT_CAMERA_TARGET = (-0.6, 0.0, 0.5)


@dataclass
class Points:
    """Spheres at ``positions``: (n, 3) m (static) or (T, n, 3) (one row per animation sample)."""

    name: str
    positions: object
    color: Sequence[float] = (1.0, 0.8, 0.0)
    radius: float = 0.025


@dataclass
class Segments:
    """Line segments ``starts[i] -> ends[i]``: (k, 3) m each (static) or (T, k, 3) (animated)."""

    name: str
    starts: object
    ends: object
    color: Sequence[float] = (0.9, 0.9, 0.2)
    radius: float = 0.008


def polyline(name: str, points, color=(0.9, 0.9, 0.2), radius: float = 0.008, closed: bool = False) -> Segments:
    """A :class:`Segments` through consecutive ``points`` ((m, 3) or (T, m, 3)); ``closed`` joins last to first."""
    pts = finite_array(points, f"{name} points")
    if pts.ndim not in (2, 3) or pts.shape[-1] != 3 or pts.shape[-2] < 2:
        raise InputError(f"{name}: a polyline needs (m, 3) or (T, m, 3) points with m >= 2, got {pts.shape}")
    ends = np.roll(pts, -1, axis=-2) if closed else pts[..., 1:, :]
    starts = pts if closed else pts[..., :-1, :]
    return Segments(name, starts, ends, color, radius)


def _write(path, html: str) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_text(html, encoding="utf-8"))


def _placement_matrix(placement) -> np.ndarray | None:
    if placement is None:
        return None
    if isinstance(placement, pin.SE3):
        return placement.homogeneous
    return finite_array(placement, "robot_placement", (4, 4))


def write_scene_html(
    path,
    robot,
    q=None,
    extras: Sequence[Points | Segments] = (),
    robot_placement=None,
    camera=DEFAULT_CAMERA,
    camera_target=DEFAULT_CAMERA_TARGET,
    title: str | None = None,
) -> Path:
    """Write a standalone HTML page showing ``robot`` at ``q`` (default ``robot.neutral()``) plus static extras.

    ``robot`` may be None for a page of extras only.
    ``robot_placement`` (pin.SE3 or 4x4) places the robot's root in the scene (default identity). Returns the
    path written.
    """
    vis = static_visualizer(title or (robot.name if robot is not None else "tfs-kin"))
    if robot is not None:
        add_robot(vis, robot, q=q)
        T = _placement_matrix(robot_placement)
        if T is not None:
            vis[robot.name].set_transform(T)
    for extra in extras:
        if isinstance(extra, Points):
            add_points(vis, extra.name, extra.positions, extra.color, extra.radius)
        elif isinstance(extra, Segments):
            add_segments(vis, extra.name, extra.starts, extra.ends, extra.color, extra.radius)
        else:
            raise InputError(f"extras must be Points or Segments, got {type(extra).__name__}")
    set_camera(vis, camera, camera_target)
    return _write(path, vis.static_html())


def _sample_indices(times: np.ndarray, frame_times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each frame time: index i of the sample at or before it and the fraction towards sample i + 1."""
    i = np.clip(np.searchsorted(times, frame_times, side="right") - 1, 0, max(len(times) - 2, 0))
    if len(times) < 2:
        return i, np.zeros_like(frame_times)
    alpha = np.clip((frame_times - times[i]) / (times[i + 1] - times[i]), 0.0, 1.0)
    return i, alpha


def _interp_rows(values: np.ndarray, i: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``values`` (T, ...) at (i, alpha)."""
    if values.shape[0] < 2:
        return np.repeat(values[:1], len(i), axis=0)
    a = alpha.reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - a) * values[i] + a * values[i + 1]


def write_animation_html(
    path,
    robot,
    times,
    qs,
    extras: Sequence[Points | Segments] = (),
    fps: float = 30.0,
    max_frames: int = 3000,
    robot_placement=None,
    camera=DEFAULT_CAMERA,
    camera_target=DEFAULT_CAMERA_TARGET,
    loop: bool = True,
    title: str | None = None,
) -> Path:
    """Write a standalone HTML animation of ``robot`` following configurations ``qs`` (T, nq) at ``times`` (T,) s.

    ``robot`` may be None (extras only; ``qs`` is then ignored). ``extras``: :class:`Points` / :class:`Segments`
    whose arrays are either static ((n, 3)) or carry one row per
    sample ((T, n, 3)). Frames are sampled at ``fps`` (lowered so the file holds at most ``max_frames`` frames)
    from t[0] to t[-1]; configurations between samples come from ``pin.interpolate``. Use the viewer's
    "Animations" panel to replay or scrub. Returns the path written; InputError for bad shapes, NaN or
    non-increasing times.
    """
    t = increasing_time(times, "times")
    if t.size < 1:
        raise InputError("times: need at least one sample")
    fps = finite_scalar(fps, "fps", positive=True)
    if int(max_frames) < 2:
        raise InputError(f"max_frames must be >= 2, got {max_frames}")
    duration = float(t[-1] - t[0])
    n_frames = max(1, min(int(max_frames), int(np.floor(duration * fps)) + 1))
    if duration > 0.0 and (n_frames - 1) / fps < duration - 1e-9:
        fps = (n_frames - 1) / duration  # fewer frames over the whole duration
    frame_times = t[0] + np.arange(n_frames) / fps
    idx, alpha = _sample_indices(t, frame_times)

    vis = static_visualizer(title or (robot.name if robot is not None else "tfs-kin"))
    tracks = _Tracks(vis, fps)
    if robot is not None:
        model = robot.model
        q_arr = finite_array(qs, "qs", (t.size, model.nq))
        nxt = np.minimum(idx + 1, t.size - 1)
        frames_q = [
            pin.interpolate(model, q_arr[i], q_arr[j], float(a)) for i, j, a in zip(idx, nxt, alpha, strict=True)
        ]
        scene = add_robot(vis, robot, q=frames_q[0])
        T = _placement_matrix(robot_placement)
        if T is not None:
            vis[robot.name].set_transform(T)
        per_frame = [scene.joint_transforms(qk) for qk in frames_q]
        for jid, name in scene.joint_nodes.items():
            if jid == 0:
                continue  # geometry on the fixed root ("universe") never moves
            node = f"{scene.prefix}/{name}"
            tracks.transforms(node, np.array([frame[node] for frame in per_frame]))

    for extra in extras:
        if isinstance(extra, Points):
            _animate_points(vis, tracks, extra, t.size, idx, alpha)
        elif isinstance(extra, Segments):
            _animate_segments(vis, tracks, extra, t.size, idx, alpha)
        else:
            raise InputError(f"extras must be Points or Segments, got {type(extra).__name__}")
    set_camera(vis, camera, camera_target)
    if tracks.anim.clips:
        vis.set_animation(tracks.anim, play=True, repetitions=1_000_000 if loop else 1)
    return _write(path, vis.static_html())


class _Tracks:
    """Animation tracks built from whole arrays (one key per frame), instead of meshcat's frame-by-frame
    ``at_frame`` API, which converts every matrix to a quaternion one at a time (100x slower for long runs)."""

    def __init__(self, vis, fps: float):
        self.vis = vis
        self.anim = manim.Animation(default_framerate=fps)
        self.fps = fps

    def _clip(self, node: str):
        path = self.vis[node].path
        clip = self.anim.clips.get(path)
        if clip is None:
            clip = self.anim.clips[path] = manim.AnimationClip(fps=self.fps)
        return clip

    def add(self, node: str, prop: str, jstype: str, values: np.ndarray) -> None:
        frames = list(range(values.shape[0]))
        self._clip(node).tracks[prop] = manim.AnimationTrack(prop, jstype, frames, values.tolist())

    def positions(self, node: str, xyz: np.ndarray) -> None:
        self.add(node, "position", "vector3", xyz)

    def transforms(self, node: str, T: np.ndarray) -> None:
        """(F, 4, 4) homogeneous transforms -> position and quaternion (x, y, z, w as three.js) tracks."""
        self.positions(node, T[:, :3, 3])
        self.add(node, "quaternion", "quaternion", Rotation.from_matrix(T[:, :3, :3]).as_quat())


def _as_track(values, name: str, n_samples: int) -> tuple[np.ndarray, bool]:
    """(array, animated): (n, 3) static or (T, n, 3) animated."""
    arr = finite_array(values, name)
    if arr.ndim == 2 and arr.shape[1] == 3:
        return arr, False
    if arr.ndim == 3 and arr.shape[0] == n_samples and arr.shape[2] == 3:
        return arr, True
    raise InputError(f"{name}: expected (n, 3) or ({n_samples}, n, 3), got {arr.shape}")


def _animate_points(vis, tracks: _Tracks, extra: Points, n_samples: int, idx, alpha) -> None:
    pos, animated = _as_track(extra.positions, f"{extra.name} positions", n_samples)
    first = pos[0] if animated else pos
    paths = add_points(vis, extra.name, first, extra.color, extra.radius)
    if not animated:
        return
    frames = _interp_rows(pos, idx, alpha)  # (F, n, 3)
    for k, p in enumerate(paths):
        tracks.positions(p, frames[:, k, :])


def _segment_transforms(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised :func:`~tfs_kin.viz.scene._segment_transform`: (F, 3) ends -> midpoints (F, 3),
    quaternions (F, 4, x y z w) turning +y onto b - a, and scales (F, 3) = (1, |b - a|, 1)."""
    d = b - a
    length = np.linalg.norm(d, axis=1)
    u = np.where(length[:, None] > 1e-12, d / np.maximum(length, 1e-300)[:, None], [0.0, 1.0, 0.0])
    # half-way quaternion between +y and u: q = (y x u, 1 + y.u) normalised; antiparallel -> 180 deg about x
    w = 1.0 + u[:, 1]
    xyz = np.stack([u[:, 2], np.zeros_like(w), -u[:, 0]], axis=1)  # (0, 1, 0) x u
    quat = np.concatenate([xyz, w[:, None]], axis=1)
    flip = w < 1e-9
    quat[flip] = [1.0, 0.0, 0.0, 0.0]
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    scale = np.stack([np.ones_like(length), np.maximum(length, 1e-9), np.ones_like(length)], axis=1)
    return 0.5 * (a + b), quat, scale


def _animate_segments(vis, tracks: _Tracks, extra: Segments, n_samples: int, idx, alpha) -> None:
    a, anim_a = _as_track(extra.starts, f"{extra.name} starts", n_samples)
    b, anim_b = _as_track(extra.ends, f"{extra.name} ends", n_samples)
    if a.shape[-2] != b.shape[-2]:
        raise InputError(f"{extra.name}: {a.shape[-2]} starts but {b.shape[-2]} ends")
    animated = anim_a or anim_b
    if animated:
        a = a if anim_a else np.broadcast_to(a, (n_samples, *a.shape))
        b = b if anim_b else np.broadcast_to(b, (n_samples, *b.shape))
    paths = add_segments(vis, extra.name, a[0] if animated else a, b[0] if animated else b, extra.color, extra.radius)
    if not animated:
        return
    fa, fb = _interp_rows(np.asarray(a), idx, alpha), _interp_rows(np.asarray(b), idx, alpha)
    for k, p in enumerate(paths):
        mid, quat, scale = _segment_transforms(fa[:, k, :], fb[:, k, :])
        tracks.positions(p, mid)
        tracks.add(p, "quaternion", "quaternion", quat)
        tracks.add(p, "scale", "vector3", scale)
