"""Provenance: what a result needs to be traced (the code's git commit and dirty flag, versions, command, machine)."""

from __future__ import annotations

import contextlib
import os
import platform
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["git_state", "provenance", "versions"]


def _git(args: Sequence[str], cwd: Path) -> str | None:
    import subprocess

    try:
        done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def git_state(where: Path) -> dict[str, Any]:
    """The commit of the checkout `where` is in, and whether its tracked files differ from it.

    Untracked files do not make a tree dirty (run outputs are untracked); a modified or
    staged tracked file does, and `changed` lists the first of them.
    """
    root = _git(["rev-parse", "--show-toplevel"], where)
    if root is None:
        return {"commit": None, "dirty": None, "root": None}
    commit = (_git(["rev-parse", "HEAD"], where) or "").strip() or None
    status = _git(["status", "--porcelain", "--untracked-files=no"], where)
    changed = [line[3:] for line in (status or "").splitlines() if line.strip()]
    return {
        "commit": commit,
        "dirty": None if status is None else bool(changed),
        "changed": changed[:20],
        "root": root.strip(),
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def provenance() -> dict[str, Any]:
    """What a result needs to be traced: the code (git commit, dirty flag), the versions, the command, the machine."""
    return {
        "git": git_state(Path(__file__).resolve().parent),
        "versions": versions(),
        "command": [sys.executable, *sys.argv],
        "cwd": os.getcwd(),
        "machine": {
            "cpu": _cpu_model(),
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "hostname": platform.node(),
        },
    }


def versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in (
        "rewardc",
        "numpy",
        "torch",
        "gymnasium",
        "gymnasium-robotics",
        "mujoco",
        "stable-baselines3",
        "sb3-contrib",
    ):
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[dist] = metadata.version(dist)
    try:
        import rewardc

        out.setdefault("rewardc", str(getattr(rewardc, "__version__", "unknown")))
    except ImportError:  # pragma: no cover
        pass
    return out
