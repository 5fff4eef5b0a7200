"""The ``unicyclist`` command line: a thin layer that parses, calls the public API, prints.

Each subcommand lives in its own module of this package with two functions,
``register(subparsers)`` and ``run(args) -> int``. Errors in the input are printed as
one line on standard error, with exit status 2 and no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# Before numpy loads: the matrices here are small, and a multi-threaded BLAS makes each
# Riccati solve many times slower on a busy machine. A user's own setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
from collections.abc import Sequence
from typing import NoReturn

__all__ = ["main"]

# subcommand modules, in the order `unicyclist --help` lists them
COMMANDS: tuple[str, ...] = (
    "reproduce",
    "design",
    "model",
    "schedule",
    "simulate",
    "export",
    "animate",
    "identify",
    "campaign",
    "hil",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"unicyclist: error: {message} (see '{self.prog} --help')\n")


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; with ``argv`` naming a command, only that command is set up in full
    (the others are listed but import nothing)."""
    from unicyclist import __version__

    words = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")]
    chosen = words[0] if words and words[0] in COMMANDS else None

    parser = _Parser(
        prog="unicyclist",
        description="Model, design, simulate and verify the controllers of a turntable unicycle.",
    )
    parser.add_argument("--version", action="version", version=f"unicyclist {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        if chosen is not None and name != chosen:
            sub.add_parser(name)  # listed for "invalid choice" messages only
            continue
        try:
            module = importlib.import_module(f"unicyclist.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"unicyclist.cli.{name}":
                raise
            continue  # command not built yet in this checkout
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (see :mod:`unicyclist.cli.exits`)."""
    from unicyclist.cli.exits import guarded

    def call() -> int:
        parser = build_parser(argv)
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)

    return guarded(call)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
