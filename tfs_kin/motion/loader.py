"""Format detection: :func:`load` and :func:`load_all` (SPEC section 11)."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError, MotionFormatError
from .readers import bvh, driveline, kinect_v1, trc, uiprmd
from .readers._common import read_text
from .recording import Recording

FORMATS = ("kinect-v1", "uiprmd-kinect", "uiprmd-vicon", "trc", "bvh", "driveline")


def detect_format(path, text: str | None = None) -> str:
    """The format name of ``path`` (one of :data:`FORMATS`), from its content first, then its extension."""
    path = Path(path)
    text = read_text(path) if text is None else text
    if trc.sniff(text):
        return "trc"
    if bvh.sniff(text):
        return "bvh"
    if driveline.sniff(text):
        return "driveline"
    n = uiprmd.sniff(text)
    if n == 66:
        return "uiprmd-kinect"
    if n == 117:
        return "uiprmd-vicon"
    if kinect_v1.sniff(text):
        return "kinect-v1"
    ext = path.suffix.lower()
    by_ext = {".trc": "trc", ".bvh": "bvh"}
    if ext in by_ext:
        return by_ext[ext]
    raise MotionFormatError(
        "unrecognised motion format (expected Kinect v1 text, UI-PRMD, TRC, BVH or Driveline CSV)", path, 1
    )


def load_all(path, *, format: str | None = None, **options) -> list[Recording]:
    """Every trial in ``path``: one recording for most formats, one per pitch for a Driveline CSV.

    ``format`` forces a reader (one of :data:`FORMATS`); ``options`` go to it (e.g. ``units=`` for BVH,
    ``floor=`` for Kinect v1, ``angles=`` / ``rate_hz=`` for UI-PRMD). Malformed input raises
    :class:`~tfs_kin.errors.MotionFormatError` naming the file, the line and the reason.
    """
    path = Path(path)
    if not path.is_file():
        raise MotionFormatError("no such file", path)
    text = read_text(path)
    fmt = detect_format(path, text) if format is None else format
    try:
        if fmt == "driveline":
            return driveline.read_all(path, text=text, **options)
        if fmt == "trc":
            return [trc.read(path, text=text, **options)]
        if fmt == "bvh":
            return [bvh.read(path, text=text, **options)]
        if fmt == "uiprmd-kinect":
            return [uiprmd.read_kinect(path, text=text, **options)]
        if fmt == "uiprmd-vicon":
            return [uiprmd.read_vicon(path, text=text, **options)]
        if fmt == "kinect-v1":
            return [kinect_v1.read(path, text=text, **options)]
    except TypeError as exc:  # unknown keyword option for this reader
        raise InputError(f"load({path.name}): {exc}") from None
    except InputError as exc:  # a recording-level check failed: report it as a file problem
        if isinstance(exc, MotionFormatError):
            raise
        raise MotionFormatError(str(exc), path) from None
    raise InputError(f"format {fmt!r} is not one of {', '.join(FORMATS)}")


def load(path, trial: int | str = 0, *, format: str | None = None, **options) -> Recording:
    """Read one recording from ``path`` (SPEC section 11).

    For files with several trials (a Driveline CSV holds several pitches) ``trial`` picks one by index or by
    name (``"1031_2"``); the names are in ``rec.source["trials"]`` and :func:`load_all` returns them all.
    """
    recs = load_all(path, format=format, **options)
    if isinstance(trial, str):
        for r in recs:
            if r.name == trial or r.source.get("trial") == trial:
                return r
        raise InputError(f"{Path(path).name}: no trial {trial!r}; available: {', '.join(r.name for r in recs)}")
    try:
        if isinstance(trial, bool) or int(trial) < 0:  # no Python negative indexing of trials
            raise IndexError(trial)
        return recs[int(trial)]
    except (IndexError, ValueError, TypeError):
        raise InputError(f"{Path(path).name}: trial index {trial!r} out of range 0..{len(recs) - 1}") from None
