#!/usr/bin/env python3
"""A longer run of the backend differential test on freshly generated programs.

Generates programs in chunks with the fuzz generator's example
(`crates/rewardc-fuzzgen/examples/programs.rs`), each chunk from its own seed,
and runs `python/tests/runtime/test_backends_generated.py` on every chunk
(`REWARDC_BACKENDS_CORPUS`), so the programs are held to the same bounds as
the committed corpus in `make test`. Stops after `--programs` programs or
`--seconds` of wall time, whichever comes first. Each failing chunk is kept
under `--out` with pytest's summary of its failures; `--out/summary.json`
holds the figures (programs, rows, seeds, wall and CPU time, failures).

    python3 scripts/fuzz_backends.py --seconds 1800 --out runs/fuzz-backends

`make fuzz-backends` runs it at `nice -n 19` (mk/fuzz-backends.mk). The seed
of a chunk regenerates it: `cargo run --release -p rewardc-fuzzgen --example
programs -- --seed SEED --count N --out DIR`.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import secrets
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TEST = REPO / "python" / "tests" / "runtime" / "test_backends_generated.py"
EXAMPLE = REPO / "target" / "release" / "examples" / "programs"
FAILED = re.compile(r"^(FAILED|ERROR) \S+::(\w+)\[?([^\]\s]*)\]?(?: - (.*))?$")


def cpu_seconds() -> float:
    """CPU time of this process and its finished children (user + system)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--programs", type=int, default=100_000, help="stop after this many programs")
    parser.add_argument("--seconds", type=float, default=1800.0, help="stop after this much wall time")
    parser.add_argument("--chunk", type=int, default=64, help="programs per generated directory")
    parser.add_argument("--rows", type=int, default=32, help="rows per program")
    parser.add_argument("--seed", type=int, default=None, help="the first chunk's seed (default: a random one)")
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "fuzz-backends")
    parser.add_argument("--no-build", action="store_true", help="use the example as built (it must exist)")
    args = parser.parse_args()

    if not args.no_build:
        subprocess.run(
            [
                os.environ.get("CARGO", "cargo"),
                "build",
                "--release",
                "-q",
                "-p",
                "rewardc-fuzzgen",
                "--example",
                "programs",
            ],
            cwd=REPO,
            check=True,
        )
    args.out.mkdir(parents=True, exist_ok=True)
    # Chunk k's programs come from seeds seed + k * 2^32 + i: no two chunks share one.
    seed = secrets.randbits(48) if args.seed is None else args.seed
    start, cpu_start = time.monotonic(), cpu_seconds()
    chunks: list[dict[str, object]] = []
    programs = failed = 0
    while programs < args.programs and time.monotonic() - start < args.seconds:
        chunk_seed = seed + len(chunks) * 2**32
        count = min(args.chunk, args.programs - programs)
        with tempfile.TemporaryDirectory(prefix="rewardc-fuzz-backends-") as tmp:
            corpus = Path(tmp) / "programs"
            subprocess.run(
                [EXAMPLE, "--seed", str(chunk_seed), "--count", str(count), "--rows", str(args.rows), "--out", corpus],
                check=True,
                stderr=subprocess.DEVNULL,
            )
            run = subprocess.run(
                [sys.executable, "-m", "pytest", TEST, "-q", "-p", "no:cacheprovider", "--tb=short", "-rfE"],
                cwd=REPO,
                env={**os.environ, "REWARDC_BACKENDS_CORPUS": str(corpus)},
                capture_output=True,
                text=True,
            )
            failures = [
                {"test": m[2], "case": m[3], "message": m[4] or ""}
                for line in run.stdout.splitlines()
                if (m := FAILED.match(line))
            ]
            if run.returncode not in (0, 1):
                failures.append({"test": "pytest", "case": "", "message": run.stdout[-2000:] + run.stderr[-2000:]})
            if failures:
                kept = args.out / f"seed-{chunk_seed}"
                shutil.copytree(corpus, kept, dirs_exist_ok=True)
                (kept / "pytest.txt").write_text(run.stdout)
        programs += count
        failed += len(failures)
        chunks.append({"seed": chunk_seed, "programs": count, "failures": failures})
        print(f"seed {chunk_seed}: {count} programs, {len(failures)} failures ({programs} in all)", flush=True)
    summary = {
        "programs": programs,
        "rows_per_program": args.rows,
        "first_seed": seed,
        "wall_seconds": round(time.monotonic() - start, 1),
        "cpu_seconds": round(cpu_seconds() - cpu_start, 1),
        "failures": failed,
        "chunks": chunks,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "chunks"}))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
