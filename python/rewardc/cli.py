"""The ``rewardc`` command: Python subcommands, and the Rust compiler's for the rest.

The compiler's subcommands (``check``, ``eval``, ``fmt``, ``lsp``, ...) are the
Rust ``rewardc`` binary's, shipped inside this package (``rewardc/bin/``; built
by ``crates/rewardc-py/build.rs``), so ``rewardc`` is one command whether a
subcommand is written in Rust or in Python, and the extension module does not
carry a second copy of the command line. A Python subcommand is a function
taking the arguments after its name and returning an exit code; register it in
:data:`SUBCOMMANDS` (use :func:`lazy` so that ``rewardc check`` does not import
torch).
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

#: A Python subcommand: the arguments after its name in, an exit code out.
Subcommand = Callable[[list[str]], int | None]

#: The Rust command line, inside the installed package.
BINARY = Path(__file__).with_name("bin") / ("rewardc.exe" if os.name == "nt" else "rewardc")


def lazy(module: str, function: str = "main") -> Subcommand:
    """A subcommand that imports ``module`` only when it runs."""

    def run(args: list[str]) -> int | None:
        command: Subcommand = getattr(importlib.import_module(module), function)
        return command(args)

    return run


#: Subcommands implemented in Python, by name; everything else goes to the Rust command line.
SUBCOMMANDS: dict[str, Subcommand] = {
    "train": lazy("rewardc.studies.train"),
    "sweep": lazy("rewardc.studies.sweep"),
    "report": lazy("rewardc.studies.report"),
}


def binary() -> Path:
    """The Rust ``rewardc`` binary; exits with status 2 and says why when it is missing."""
    if not os.access(BINARY, os.X_OK):
        print(
            f"error: the compiler's command line is not installed: `{BINARY}` is missing or not executable\n"
            "  = help: reinstall the package (`pip install rewardc-*.whl`), or in a checkout run `make venv`",
            file=sys.stderr,
        )
        sys.exit(2)
    return BINARY


def _exit_code(returncode: int) -> int:
    # A child killed by signal N reports -N; a shell reports 128 + N.
    return 128 - returncode if returncode < 0 else returncode


def _more_commands(code: int) -> None:
    # The Rust help lists the compiler's commands only; it goes to stderr when it is a usage error.
    print(
        f"\nMore commands: {', '.join(SUBCOMMANDS)} (`rewardc COMMAND --help`)", file=sys.stderr if code else sys.stdout
    )


def run(argv: Sequence[str] | None = None) -> int:
    """Runs the command line on ``argv`` (default ``sys.argv[1:]``) and returns the exit code.

    A compiler subcommand runs the binary as a child process that shares this
    process's standard streams (flushed first, so the output interleaves).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in SUBCOMMANDS:
        return int(SUBCOMMANDS[args[0]](args[1:]) or 0)
    command = binary()
    sys.stdout.flush()
    sys.stderr.flush()
    code = _exit_code(subprocess.run([str(command), *args], check=False).returncode)
    if args[:1] in ([], ["-h"], ["--help"]) and SUBCOMMANDS:
        _more_commands(code)
    return code


def main(argv: Sequence[str] | None = None) -> NoReturn:
    """The ``rewardc`` console script: runs the command line and exits with its code.

    A compiler subcommand replaces this process by the binary (on POSIX), so
    signals, exit codes and ``rewardc lsp``'s standard streams are the
    binary's own, with no Python process in between.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if os.name == "posix" and args and args[0] not in (*SUBCOMMANDS, "-h", "--help"):
        command = binary()
        sys.stdout.flush()
        sys.stderr.flush()
        os.execv(command, ["rewardc", *args])
    sys.exit(run(args))
