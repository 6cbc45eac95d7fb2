"""The JIT measured from Rust: ``rewardc bench --format json`` in fresh processes."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["THREADS_ENV", "RustRun", "rust_bench", "threads_knob"]

#: The environment variable that sets the facade's thread count (1: single-threaded).
THREADS_ENV = "REWARDC_THREADS"


@dataclass(frozen=True)
class RustRun:
    """One process's ``rewardc bench`` report: ns per transition by (backend, n)."""

    compile_ms: float
    ns: dict[tuple[str, int], float]


def rust_bench(binary: Path, reward: Path, sizes: Sequence[int], env: Mapping[str, str] | None = None) -> RustRun:
    """Runs ``rewardc bench REWARD --n ... --format json`` once, in a fresh process."""
    args = [str(binary), "bench", str(reward), "--format", "json"]
    for n in sizes:
        args += ["--n", str(n)]
    full_env = dict(os.environ)
    if env is not None:
        full_env.update(env)
    out = subprocess.run(args, capture_output=True, text=True, env=full_env, timeout=600)
    if out.returncode != 0:
        raise RuntimeError(f"`{' '.join(args)}` exited with {out.returncode}: {out.stderr.strip()}")
    report = json.loads(out.stdout)
    ns = {(r["backend"], int(r["n"])): float(r["ns_per_transition"]) for r in report["runs"]}
    return RustRun(float(report["compile_ms"]), ns)


def threads_knob(binary: Path) -> bool:
    """Whether the binary reads :data:`THREADS_ENV` (its name is in the executable if it does)."""
    try:
        return THREADS_ENV.encode() in binary.read_bytes()
    except OSError:
        return False
