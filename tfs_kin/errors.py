"""Typed errors of tfs-kin.

Every error the library raises on bad input derives from :class:`TfsKinError`, so a caller (and the CLI, which
turns them into one line on stderr and exit status 2) can catch them all at once. Each also derives from the
closest builtin (``ValueError`` ...) so generic code keeps working.
"""

from __future__ import annotations


class TfsKinError(Exception):
    """Base class of every expected tfs-kin error."""


class InputError(TfsKinError, ValueError):
    """An argument has the wrong shape, is not finite, is out of its physical range, or is in the wrong units."""


class ModelError(TfsKinError, ValueError):
    """Unknown robot variant, joint or frame name, or a URDF that does not match its parameters."""


class MotionFormatError(TfsKinError, ValueError):
    """A motion file is malformed. The message names the file, the line (when known) and the reason."""

    def __init__(self, reason: str, path=None, line: int | None = None):
        self.reason = reason
        self.path = None if path is None else str(path)
        self.line = line
        where = ""
        if self.path is not None:
            where = self.path + (f":{line}" if line is not None else "") + ": "
        super().__init__(where + reason)


class TrajectoryError(TfsKinError, ValueError):
    """No trajectory can respect the given limits (e.g. the braking distance crosses a position limit)."""


class InfeasibleError(TfsKinError, RuntimeError):
    """An optimisation problem (QP/LP) has no solution that satisfies its hard constraints."""


class SafetyError(TfsKinError, RuntimeError):
    """A safety interlock refused an action (e.g. x-ray on while a loop is open)."""
