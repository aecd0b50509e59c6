"""Assertions shared by the hardening and CLI tests: typed errors only, one stderr line, exit status 2."""

from __future__ import annotations

import pytest

from tfs_kin.cli.main import main
from tfs_kin.errors import TfsKinError

NAN = float("nan")
INF = float("inf")


def assert_typed_error(fn):
    """``fn()`` must raise a tfs-kin error with a message (never a raw library exception, never return)."""
    try:
        result = fn()
    except TfsKinError as exc:
        assert str(exc), "a typed error needs a message"
        return exc
    except Exception as exc:  # noqa: BLE001 - the point of the test
        pytest.fail(f"raw {type(exc).__module__}.{type(exc).__name__} instead of a TfsKinError: {exc}")
    pytest.fail(f"accepted bad input, returned {result!r:.300}")


def run_cli(argv, capsys):
    """(exit status, non-empty stderr lines) of ``tfs-kin argv``; a raw exception or a traceback fails the test."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    except Exception as exc:  # noqa: BLE001 - the point of the test
        pytest.fail(f"tfs-kin {' '.join(map(str, argv))}: raw {type(exc).__name__} escaped: {exc}")
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return code, [ln for ln in err.splitlines() if ln.strip()]


def assert_one_line_error(argv, capsys, *, contains=None, prefix=None):
    """Exit status 2 and exactly one stderr line starting with ``prefix`` (default ``tfs-kin CMD: error: ``)."""
    code, lines = run_cli(argv, capsys)
    assert code == 2, f"exit status {code}, stderr {lines}"
    assert len(lines) == 1, f"expected one stderr line, got {len(lines)}: {lines}"
    prefix = f"tfs-kin {argv[0]}: error: " if prefix is None else prefix
    assert lines[0].startswith(prefix), lines[0]
    if contains is not None:
        assert contains.lower() in lines[0].lower(), lines[0]
    return lines[0]
