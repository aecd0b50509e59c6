"""Entry point of the ``tfs-kin`` console script.

Each subcommand lives in its own module ``tfs_kin.cli.<name>`` exposing ``register(subparsers)`` (adds its
parser and sets ``func``). Expected errors (:class:`~tfs_kin.errors.TfsKinError`) become one line on stderr and
exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import TfsKinError

#: subcommand modules, in the order ``--help`` lists them
SUBCOMMANDS = ("demo", "follow", "linear", "pitch", "view", "sweep", "envelope")


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (``prog: error: message``) and exit 2.

    Subparsers are created with the same class, so every subcommand behaves alike; ``--help`` is unchanged.
    """

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="tfs-kin",
        description="Plan and check how the Tracking Fluoroscope System follows a person.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f".{name}", __package__)
        except ModuleNotFoundError as exc:
            if exc.name == f"{__package__}.{name}":
                continue  # subcommand not installed in this build
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        code = args.func(args)
    except TfsKinError as exc:
        print(f"tfs-kin {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"tfs-kin {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(code or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
