"""Helpers shared by the readers: text access, fast numeric tables with exact error locations, unit and
axis conversion to the lab frame (x, y horizontal, z up, metres)."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from ...errors import MotionFormatError

#: metres per file unit. ``cmu`` is the CMU ASF length unit (1/0.45 inch), used by the cgspeed BVH files.
UNIT_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "cmu": 0.0254 / 0.45}

# Y-up sources are turned to z-up by a +90 deg rotation about x: (x, y, z) -> (x, -z, y). It is a proper
# rotation, so left stays left; the activity frame of preprocess() then picks the horizontal heading.
_Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def read_text(path: Path) -> str:
    """The whole file as text (UTF-8, undecodable bytes replaced); MotionFormatError if unreadable/empty."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise MotionFormatError(f"cannot read file ({exc.strerror or exc})", path) from None
    if not raw.strip():
        raise MotionFormatError("file is empty", path)
    if b"\x00" in raw[:4096]:
        raise MotionFormatError("binary file, not a text motion format", path)
    return raw.decode("utf-8", errors="replace")


def to_lab(points: np.ndarray, up_axis: str, units: str) -> np.ndarray:
    """(..., 3) file coordinates -> lab frame metres. ``up_axis`` is ``"z"`` (kept) or ``"y"`` (x, -z, y)."""
    scale = UNIT_M[units]
    if up_axis == "z":
        return points * scale
    if up_axis == "y":
        return (points @ _Y_UP_TO_Z_UP.T) * scale
    raise ValueError(f"unknown up axis {up_axis!r}")


_EMPTY_FIELD = re.compile(r"(?<=\t)(?=\t|\n|$)|^(?=\t)", re.MULTILINE)


def numeric_table(
    lines: list[str],
    path: Path,
    first_line_no: int,
    ncols: int,
    delimiter: str | None,
    *,
    allow_nan: bool = True,
    min_rows: int = 2,
) -> np.ndarray:
    """Parse data lines into an (rows, ncols) float array.

    ``lines`` are the data lines (no trailing newline), ``first_line_no`` the 1-based file line of the first.
    Empty fields (tab-delimited files) and ``nan`` tokens become NaN when ``allow_nan``; anything else that is
    not a number, a row with another number of fields, or infinities raise MotionFormatError with the line.
    The fast path is ``numpy.loadtxt`` (C parser); only when it fails is the file scanned row by row to find
    the exact line and reason.
    """
    if len(lines) < min_rows:
        raise MotionFormatError(
            f"only {len(lines)} data row(s); need at least {min_rows}", path, first_line_no + len(lines)
        )
    text = "\n".join(lines)
    data = _loadtxt(text, delimiter, len(lines), ncols)
    if data is None and delimiter == "\t":  # optimistic first pass failed: empty cells are gaps, retry
        data = _loadtxt(_EMPTY_FIELD.sub("nan", text), delimiter, len(lines), ncols)
    if data is None:
        _locate_error(lines, path, first_line_no, ncols, delimiter)
        raise MotionFormatError("unreadable numeric table", path, first_line_no)  # pragma: no cover
    bad = ~np.isfinite(data)
    if bad.any():
        if not allow_nan or np.isinf(data).any():
            r = int(np.argmax(bad.any(axis=1)))
            kind = "infinite value" if np.isinf(data[r]).any() else "NaN value"
            raise MotionFormatError(f"{kind} in column {int(np.argmax(bad[r])) + 1}", path, first_line_no + r)
    return data


def _loadtxt(text: str, delimiter: str | None, nrows: int, ncols: int) -> np.ndarray | None:
    """``numpy.loadtxt`` or None when it fails or the shape is not (nrows, ncols) (it skips blank lines)."""
    try:
        data = np.loadtxt(io.StringIO(text), delimiter=delimiter, dtype=float, ndmin=2, comments=None)
    except ValueError:
        return None
    return data if data.shape == (nrows, ncols) else None


def _locate_error(lines, path, first_line_no, ncols, delimiter) -> None:
    for k, line in enumerate(lines):
        if not line.strip():
            raise MotionFormatError("empty data line", path, first_line_no + k)
        fields = line.split(delimiter) if delimiter is not None else line.split()
        if delimiter == "\t" and len(fields) > ncols and not any(f.strip() for f in fields[ncols:]):
            fields = fields[:ncols]
        if len(fields) != ncols:
            raise MotionFormatError(f"expected {ncols} fields, found {len(fields)}", path, first_line_no + k)
        for j, f in enumerate(fields):
            tok = f.strip()
            if tok == "" and delimiter == "\t":
                continue
            try:
                float(tok)
            except ValueError:
                raise MotionFormatError(
                    f"field {j + 1} is not a number: {tok[:20]!r}", path, first_line_no + k
                ) from None


def check_time(time: np.ndarray, path: Path, first_line_no: int, line_step: int = 1) -> None:
    """MotionFormatError unless ``time`` is finite and strictly increasing (names the offending line)."""
    bad = ~np.isfinite(time)
    if bad.any():
        k = int(np.argmax(bad))
        raise MotionFormatError("time is not a finite number", path, first_line_no + k * line_step)
    dt = np.diff(time)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0)) + 1
        raise MotionFormatError(
            f"time not strictly increasing ({time[k - 1]:g} -> {time[k]:g})", path, first_line_no + k * line_step
        )


def split_lines(text: str) -> list[str]:
    """Lines without terminators (handles CRLF / LF / CR)."""
    return text.splitlines()


def joints_from_columns(points: np.ndarray, names: list[str]) -> dict[str, np.ndarray]:
    """(N, J, 3) -> {name: (N, 3)}."""
    return {n: np.ascontiguousarray(points[:, j, :]) for j, n in enumerate(names)}


def midpoint(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return 0.5 * (a + b)


def file_recording(path: Path, fmt: str, time, joints: dict, units: str, up_axis: str, *, name: str | None = None,
                   **source):  # fmt: skip
    """The :class:`~tfs_kin.motion.recording.Recording` of a file reader: the source record every reader writes
    (``format``, ``path``, ``units``, ``unit_m`` = metres per file unit, ``up_axis``) plus the reader's own
    ``source`` entries. ``name`` defaults to the file's stem."""
    from ..recording import Recording

    meta = {"format": fmt, "path": str(path), "units": units, "unit_m": UNIT_M[units], "up_axis": up_axis, **source}
    return Recording(time=time, joints=joints, name=path.stem if name is None else name, source=meta)
