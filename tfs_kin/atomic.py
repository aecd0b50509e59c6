"""Writing output files atomically: the one way every writer of the package puts a file on disk.

A result (JSON, HTML page, PNG plot, CSV plan, URDF) is first written to a temporary file in the target's folder
and then renamed over the target (``os.replace``, atomic on POSIX), so a reader or a killed run never sees half a
file, and a sweep's rerun can trust any file it finds.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from .errors import InputError


def atomic_write(path, write: Callable[[Path], object], *, suffix: str = ".tmp") -> Path:
    """Create or replace the regular file ``path`` with what ``write(tmp_path)`` writes into a temporary file.

    Parent folders are created. An existing ``path`` that is not a regular file (a folder, a device such as
    ``/dev/null``, a FIFO) is refused: renaming over it would replace it. ``suffix`` ends the temporary name
    (some writers, e.g. matplotlib, pick the format from it). Any ``OSError`` becomes an :class:`InputError`
    naming the path; the temporary file never survives a failure.
    """
    out = Path(path)
    if str(path) == "":
        raise InputError("cannot write an empty path")
    if out.exists() and not out.is_file():
        raise InputError(f"cannot write {out}: it exists and is not a regular file")
    try:  # an unwritable path (a file as folder, no permission) is a typed error
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=suffix, dir=out.parent)
        os.close(fd)
    except OSError as exc:
        raise InputError(f"cannot write {out}: {exc.strerror or exc}") from None
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.replace(tmp, out)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise InputError(f"cannot write {out}: {exc.strerror or exc}") from None
        raise
    return out
