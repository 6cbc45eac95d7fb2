"""The ``rewardc`` command: Python subcommands, and the Rust compiler's for the rest.

The compiler's subcommands (``check``, ``eval``, ``ir``, ``explain``) run
in-process in the native extension, so ``rewardc`` is one command whether a
subcommand is written in Rust or in Python. A Python subcommand is a
function taking the arguments after its name and returning an exit code;
register it in :data:`SUBCOMMANDS` (use :func:`lazy` so that ``rewardc check``
does not import torch).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from rewardc import _native

#: A Python subcommand: the arguments after its name in, an exit code out.
Subcommand = Callable[[list[str]], int | None]


def lazy(module: str, function: str = "main") -> Subcommand:
    """A subcommand that imports ``module`` only when it runs."""

    def run(args: list[str]) -> int | None:
        command: Subcommand = getattr(importlib.import_module(module), function)
        return command(args)

    return run


#: Subcommands implemented in Python, by name; everything else goes to the Rust command line.
SUBCOMMANDS: dict[str, Subcommand] = {
    "train": lazy("rewardc.train"),
    "sweep": lazy("rewardc.sweep"),
    "report": lazy("rewardc.report"),
}


def run(argv: Sequence[str] | None = None) -> int:
    """Runs the command line on ``argv`` (default ``sys.argv[1:]``) and returns the exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in SUBCOMMANDS:
        return int(SUBCOMMANDS[args[0]](args[1:]) or 0)
    # Rust writes to the file descriptors directly: flush what Python buffered first.
    sys.stdout.flush()
    sys.stderr.flush()
    code = _native.cli_main(["rewardc", *args])
    if args[:1] in (["-h"], ["--help"]) and SUBCOMMANDS:
        # The Rust help lists the compiler's commands only.
        print(f"\nMore commands: {', '.join(SUBCOMMANDS)} (`rewardc COMMAND --help`)")
    return code


def main(argv: Sequence[str] | None = None) -> NoReturn:
    """The ``rewardc`` console script: runs the command line and exits with its code."""
    sys.exit(run(argv))
