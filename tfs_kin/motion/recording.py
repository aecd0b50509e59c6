"""The :class:`Recording`: time-stamped joint positions of one trial, lab frame, metres.

Every reader returns one of these, :func:`tfs_kin.motion.preprocess` maps one to another and the synthetic
generator builds them, so the rest of the library sees a single shape of data whatever the source.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..errors import InputError
from ..validation import finite_scalar

#: Canonical joint names (SPEC section 11). A source may add more (e.g. ``head``, ``toe_left``).
SIDES = ("left", "right")
CANONICAL_JOINTS = (
    "pelvis",
    "chest",
    *(f"{j}_{s}" for j in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist") for s in SIDES),
)

#: Gaps up to this long are bridged by :meth:`Recording.fill_gaps` by default (s).
DEFAULT_MAX_GAP_S = 0.5


@dataclass(frozen=True)
class Recording:
    """One trial of human motion.

    Attributes:
        time: (N,) s, strictly increasing.
        joints: name -> (N, 3) positions in m, lab frame (x, y horizontal, z up, right-handed). Samples where
            the source had no value (marker gaps) are NaN; :attr:`gaps` says where, and
            :meth:`fill_gaps` bridges them explicitly. Nothing else in a recording is NaN.
        name: trial name (file stem, pitch id, activity ...).
        source: metadata: ``format``, ``path``, ``units`` (of the file), ``up_axis`` (of the file), notes on
            derived joints (``derived``), dropped frames and, for multi-trial files, ``trials``.
    """

    time: np.ndarray
    joints: Mapping[str, np.ndarray]
    name: str = ""
    source: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self):
        try:
            t = np.asarray(self.time, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"Recording {self.name!r}: time is not numeric ({exc})") from None
        if not isinstance(self.joints, Mapping):
            kind = type(self.joints).__name__
            raise InputError(f"Recording {self.name!r}: joints must be a mapping name -> (N, 3), got {kind}")
        if t.ndim != 1 or t.size < 2:
            raise InputError(f"Recording {self.name!r}: time must be 1-D with at least 2 samples, got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise InputError(f"Recording {self.name!r}: time contains NaN or infinite values")
        dt = np.diff(t)
        if not np.all(dt > 0.0):
            k = int(np.argmax(dt <= 0.0))
            raise InputError(
                f"Recording {self.name!r}: time not strictly increasing at sample {k + 1} ({t[k]} -> {t[k + 1]})"
            )
        if not self.joints:
            raise InputError(f"Recording {self.name!r}: no joints")
        joints = {}
        for key, val in self.joints.items():
            try:
                arr = np.asarray(val, dtype=float)
            except (TypeError, ValueError) as exc:
                raise InputError(f"Recording {self.name!r}: joint {key!r} is not numeric ({exc})") from None
            if arr.shape != (t.size, 3):
                raise InputError(f"Recording {self.name!r}: joint {key!r} has shape {arr.shape}, want ({t.size}, 3)")
            if np.any(np.isinf(arr)):
                raise InputError(f"Recording {self.name!r}: joint {key!r} has infinite values")
            arr = arr.copy()
            arr.setflags(write=False)
            joints[str(key)] = arr
        t = t.copy()
        t.setflags(write=False)
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "source", dict(self.source))

    # ------------------------------------------------------------------ basic properties
    @property
    def rate_hz(self) -> float:
        """Nominal sample rate: 1 / median sample interval (Hz)."""
        return float(1.0 / np.median(np.diff(self.time)))

    @property
    def n_frames(self) -> int:
        return int(self.time.size)

    @property
    def duration_s(self) -> float:
        return float(self.time[-1] - self.time[0])

    @property
    def names(self) -> list[str]:
        return list(self.joints)

    @property
    def gaps(self) -> dict[str, np.ndarray]:
        """name -> (N,) bool, True where the joint has no value; only joints with at least one gap."""
        out = {}
        for key, arr in self.joints.items():
            miss = np.any(np.isnan(arr), axis=1)
            if miss.any():
                out[key] = miss
        return out

    @property
    def has_gaps(self) -> bool:
        return any(np.isnan(a).any() for a in self.joints.values())

    def __getitem__(self, name: str) -> np.ndarray:
        return self.joint(name)

    def joint(self, name: str) -> np.ndarray:
        """(N, 3) positions of ``name`` (m); a clear error listing the available joints otherwise."""
        try:
            return self.joints[name]
        except KeyError:
            raise InputError(
                f"Recording {self.name!r} has no joint {name!r}; available: {', '.join(sorted(self.joints))}"
            ) from None

    # ------------------------------------------------------------------ derived recordings
    def replace(self, *, time=None, joints=None, name=None, source=None) -> Recording:
        """A copy with some fields replaced (source metadata is merged, not replaced)."""
        meta = dict(self.source)
        if source:
            meta.update(source)
        return Recording(
            time=self.time if time is None else time,
            joints=self.joints if joints is None else joints,
            name=self.name if name is None else name,
            source=meta,
        )

    def select(self, names: Iterable[str]) -> Recording:
        """Only the joints in ``names`` (each must exist)."""
        return self.replace(joints={n: self.joint(n) for n in names})

    def slice_time(self, t_start: float, t_end: float) -> Recording:
        """The samples with ``t_start <= time <= t_end`` (s); at least two must remain."""
        t0 = finite_scalar(t_start, "t_start")
        t1 = finite_scalar(t_end, "t_end")
        keep = (self.time >= t0) & (self.time <= t1)
        if keep.sum() < 2:
            raise InputError(f"slice_time({t0}, {t1}): fewer than 2 samples of {self.name!r} in range")
        return self.replace(time=self.time[keep], joints={k: v[keep] for k, v in self.joints.items()})

    def fill_gaps(self, max_gap_s: float = DEFAULT_MAX_GAP_S, *, drop_empty: bool = True) -> Recording:
        """Bridge missing samples explicitly.

        Interior gaps up to ``max_gap_s`` are filled per coordinate with a shape-preserving cubic (PCHIP,
        ``scipy.interpolate.PchipInterpolator``) through the valid samples, so no overshoot is invented.
        Missing samples at the start or end up to ``max_gap_s`` hold the nearest valid value. A joint with no
        valid sample at all is dropped (``drop_empty``) and named in ``source["dropped_joints"]``. A longer gap
        raises :class:`~tfs_kin.errors.InputError` naming the joint and the time: bridging it would invent motion.
        """
        max_gap = finite_scalar(max_gap_s, "max_gap_s", nonnegative=True)
        t = self.time
        out: dict[str, np.ndarray] = {}
        dropped = []
        filled = {}
        for key, arr in self.joints.items():
            miss = np.any(np.isnan(arr), axis=1)
            if not miss.any():
                out[key] = arr
                continue
            if miss.all():
                if drop_empty:
                    dropped.append(key)
                    continue
                raise InputError(f"{self.name}: joint {key!r} has no valid sample")
            _check_gap_lengths(t, miss, max_gap, f"{self.name}: joint {key!r}")
            ok = ~miss
            if ok.sum() >= 2:
                fitted = PchipInterpolator(t[ok], arr[ok], axis=0, extrapolate=False)(t)
            else:
                fitted = np.repeat(arr[ok], t.size, axis=0)
            first, last = np.flatnonzero(ok)[[0, -1]]
            fitted[:first] = arr[first]
            fitted[last + 1 :] = arr[last]
            new = arr.copy()
            new[miss] = fitted[miss]
            out[key] = new
            filled[key] = int(miss.sum())
        if not out:
            raise InputError(f"{self.name}: no joint has valid samples")
        meta = {"gaps_filled": {**self.source.get("gaps_filled", {}), **filled}}
        if dropped:
            meta["dropped_joints"] = [*self.source.get("dropped_joints", []), *dropped]
        return self.replace(joints=out, source=meta)

    def __repr__(self) -> str:
        return (
            f"Recording(name={self.name!r}, frames={self.n_frames}, rate_hz={self.rate_hz:.4g}, "
            f"duration_s={self.duration_s:.4g}, joints={len(self.joints)}, format={self.source.get('format')!r})"
        )


def _check_gap_lengths(t: np.ndarray, miss: np.ndarray, max_gap: float, what: str) -> None:
    """Raise if a run of missing samples spans more than ``max_gap`` seconds (between the valid neighbours)."""
    m = miss.astype(np.int8)
    edges = np.diff(np.concatenate(([0], m, [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)  # exclusive
    for s, e in zip(starts, ends, strict=True):
        lo = t[s - 1] if s > 0 else t[s]
        hi = t[e] if e < t.size else t[e - 1]
        if hi - lo > max_gap + 1e-12:
            raise InputError(
                f"{what}: gap of {hi - lo:.3f} s at t = {t[s]:.3f} s is longer than max_gap_s = {max_gap} s"
            )
