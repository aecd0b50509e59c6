"""Bracket pose targets of the pitch study: from real pitches (Driveline joint centres) or the seed's man model.

Real pitches (5-DOF task): the beam passes through the glenohumeral centre of the throwing arm along the
thorax's antero-posterior axis; rotation about the beam is free. With the thorax landmarks of the recording,
up u = unit(thorax_prox - thorax_dist), anterior a = thorax_ap - mid(prox, dist) made perpendicular to u and
normalised, and lateral l = u x a, the target tool frame is R = [a, l, u] at the shoulder centre; the tool
(beam centre) is held ``arc_depth_m`` in front of the flange, beam along the tool x axis.

Man model (the seed's 6-DOF task): the target is T_man itself, held by the flange (tool = identity).

Pitch phases follow the six stages of Section 9.3 between the seven positions (windup, stride, arm cocking,
acceleration, arm deceleration, follow-through); for real pitches the boundaries are the recording's event
times (peak knee height, foot plant, max external rotation, release, max internal rotation).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..errors import InputError, MotionFormatError
from ..ik import Capsule
from ..params import PITCH_BRACKET
from .man_model import man_pitch

__all__ = ["PHASES", "PitchTargets", "from_man_model", "from_recording", "load_pitches"]

#: the six stages between the seven pitch positions (Section 9.3)
PHASES = ("windup", "stride", "arm_cocking", "acceleration", "arm_deceleration", "follow_through")
#: Driveline event columns that end each stage (the last stage runs to the end)
_EVENT_KEYS = (("pkh_time",), ("fp_100_time", "fp_10_time"), ("MER_time",), ("BR_time",), ("MIR_time",))


@dataclass
class PitchTargets:
    """One pitch as the tracker sees it (lab frame, z up)."""

    name: str
    time: np.ndarray  # (N,) s
    targets: list  # N pin.SE3 tool poses
    shoulder: np.ndarray  # (N, 3) glenohumeral centre
    phase: np.ndarray  # (N,) index into PHASES
    free_axis: int | None  # tool axis whose rotation is free (0 = x, the beam) or None (6-DOF)
    tool: pin.SE3  # tool placement in pa10_flange
    body: list  # N lists of Capsule: the subject's segments (clearance objective, lab frame)
    skeleton: np.ndarray  # (N, k, 2, 3) segments to draw
    mount: np.ndarray  # 3 x 3 rotation of the robot's model frame in the lab before the (x, y, z, yaw) placement
    default_base: tuple  # (x, y, z, yaw) placement used without optimisation
    source: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.targets)

    def decimated(self, every: int) -> PitchTargets:
        """Every ``every``-th sample (the last one always kept), for cheap placement searches."""
        idx = np.unique(np.r_[np.arange(0, len(self), max(1, int(every))), len(self) - 1])
        return PitchTargets(
            self.name,
            self.time[idx],
            [self.targets[i] for i in idx],
            self.shoulder[idx],
            self.phase[idx],
            self.free_axis,
            self.tool,
            [self.body[i] for i in idx],
            self.skeleton[idx],
            self.mount,
            self.default_base,
            dict(self.source, decimated=int(every)),
        )


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if not np.all(n > 1e-9):
        raise InputError(f"pitch targets: degenerate {what} (zero length)")
    return v / n


def _phases_from_events(t: np.ndarray, events: dict) -> np.ndarray:
    bounds = []
    for keys in _EVENT_KEYS:
        val = next((events[k] for k in keys if k in events), None)
        bounds.append(np.inf if val is None else float(val))
    bounds = np.maximum.accumulate(np.array(bounds))
    return np.searchsorted(bounds, t, side="right").astype(int)


def _default_base(shoulder: np.ndarray, side_dir: np.ndarray) -> tuple:
    """Beside the mean shoulder position, 0.85 m out along ``side_dir`` (horizontal), base 0.3 m above floor,
    j1 frame x axis facing the shoulder."""
    c = shoulder.mean(axis=0)
    d = np.array([side_dir[0], side_dir[1], 0.0])
    d /= max(np.linalg.norm(d), 1e-9)
    p = c + 0.85 * d
    yaw = float(np.arctan2(-d[1], -d[0]))
    return (float(p[0]), float(p[1]), 0.3, yaw)


def from_recording(
    rec, *, cutoff_hz: float | None = PITCH_BRACKET.landmark_cutoff_hz, arc_depth_m: float = PITCH_BRACKET.arc_depth_m
) -> PitchTargets:
    """Targets for a Driveline pitch (a :class:`tfs_kin.motion.Recording` from ``tk.motion.load``)."""
    from .. import motion

    side = rec.source.get("throwing_side", "right")
    other = "left" if side == "right" else "right"
    need = (f"shoulder_{side}", "thorax_ap", "thorax_prox", "thorax_dist")
    missing = [n for n in need if n not in rec.joints]
    if missing:
        raise MotionFormatError(
            f"pitch study needs landmarks {', '.join(missing)} (a Driveline pitch)", rec.source.get("path")
        )
    if rec.has_gaps:
        rec = rec.fill_gaps()
    if cutoff_hz is not None:
        rec = motion.lowpass(rec, cutoff_hz)
    J = rec.joints
    sh = np.asarray(J[f"shoulder_{side}"])
    prox, dist, ap = (np.asarray(J[k]) for k in ("thorax_prox", "thorax_dist", "thorax_ap"))
    up = _unit(prox - dist, "thorax long axis")
    ant = ap - 0.5 * (prox + dist)
    ant = _unit(ant - np.sum(ant * up, axis=1, keepdims=True) * up, "thorax antero-posterior axis")
    lat = np.cross(up, ant)
    R = np.stack((ant, lat, up), axis=2)  # columns a, l, u
    targets = [pin.SE3(R[k].copy(), sh[k].copy()) for k in range(len(sh))]
    br = PITCH_BRACKET
    body, skel = [], []
    for k in range(len(sh)):
        caps = [Capsule(dist[k], prox[k], br.thorax_radius_m)]
        segs = [(dist[k], prox[k])]
        for s_ in (side, other):
            if f"elbow_{s_}" in J and f"shoulder_{s_}" in J:
                caps.append(Capsule(J[f"shoulder_{s_}"][k], J[f"elbow_{s_}"][k], br.upper_arm_radius_m))
                segs.append((J[f"shoulder_{s_}"][k], J[f"elbow_{s_}"][k]))
                w = f"wrist_{s_}" if f"wrist_{s_}" in J else None
                if w:
                    caps.append(Capsule(J[f"elbow_{s_}"][k], J[w][k], br.forearm_radius_m))
                    segs.append((J[f"elbow_{s_}"][k], J[w][k]))
        for s_ in ("left", "right"):
            chain = [f"hip_{s_}", f"knee_{s_}", f"ankle_{s_}"]
            if all(c in J for c in chain):
                segs.append((J[chain[0]][k], J[chain[1]][k]))
                segs.append((J[chain[1]][k], J[chain[2]][k]))
        if "hip_left" in J and "hip_right" in J:
            segs.append((J["hip_left"][k], J["hip_right"][k]))
        body.append(caps)
        skel.append(np.array(segs))
    events = dict(rec.source.get("events_s", {}))
    t = np.asarray(rec.time, dtype=float)
    # the throwing-side direction (lateral of the thorax at the start) puts the default base beside that arm
    side_dir = lat[0] * (-1.0 if side == "right" else 1.0)
    tool = pin.SE3(np.eye(3), np.array([0.0, 0.0, arc_depth_m]))
    return PitchTargets(
        name=str(rec.name),
        time=t - t[0],
        targets=targets,
        shoulder=sh.copy(),
        phase=_phases_from_events(t, events),
        free_axis=0,
        tool=tool,
        body=body,
        skeleton=np.array(skel),
        mount=np.eye(3),
        default_base=_default_base(sh, side_dir),
        source={
            "kind": "driveline",
            "trial": rec.name,
            "throwing_side": side,
            "events_s": events,
            "cutoff_hz": cutoff_hz,
            "rate_hz": float(rec.rate_hz),
        },
    )


def from_man_model(rate_hz: float = 360.0) -> PitchTargets:
    """The seed's task: T_man of the interpolated keyframes (eq 116), 6-DOF, robot base at A_Offset."""
    mp = man_pitch(rate_hz=rate_hz)
    R = mp.base_lab.rotation
    p = mp.base_lab.translation
    skel = []
    caps = []
    br = PITCH_BRACKET
    for pts in mp.skeleton:
        ankle, knee, hip, top, shoulder, bracket = pts
        skel.append(np.array([(ankle, knee), (knee, hip), (hip, top), (top, shoulder), (shoulder, bracket)]))
        caps.append([Capsule(hip, top, br.thorax_radius_m), Capsule(ankle, knee, 0.06), Capsule(knee, hip, 0.08)])
    return PitchTargets(
        name="man-model",
        time=mp.time,
        targets=mp.targets,
        shoulder=mp.shoulder,
        phase=np.minimum(mp.phase, 5),
        free_axis=None,
        tool=pin.SE3.Identity(),
        body=caps,
        skeleton=np.array(skel),
        mount=R.copy(),
        default_base=(float(p[0]), float(p[1]), float(p[2]), 0.0),
        source={"kind": "man-model", "rate_hz": rate_hz, "keyframes": "tfs_kin.studies.man_model.KEYFRAMES"},
    )


def load_pitches(path=None, trial="0") -> list[PitchTargets]:
    """Targets from a Driveline CSV (``trial``: index, name or ``"all"``) or, with ``path=None``, the man model."""
    if path is None:
        if str(trial) not in ("0", "all", "man-model"):
            from ..errors import InputError

            raise InputError(f"trial {trial!r}: the man model has one pitch (trial 0); --trial picks a pitch of a "
                             "Driveline file given with --data")  # fmt: skip
        return [from_man_model()]
    from .. import motion

    if str(trial) == "all":
        return [from_recording(r) for r in motion.load_all(path)]
    key = int(trial) if str(trial).lstrip("-").isdigit() else str(trial)
    return [from_recording(motion.load(path, trial=key))]
