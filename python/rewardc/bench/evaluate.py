"""The cost of one :meth:`rewardc.Reward.evaluate` call from Python, as ``rewardc.bench`` reports it.

``python -m rewardc.bench.evaluate [REWARD ...]`` prints, for each reward
(default: the four paper rewards) and N in {1, 256}, the median time per
call of 7 runs of 3,000 calls of ``evaluate`` (a fresh result per call) and
of ``evaluate_into`` (into a result preallocated by ``Reward.new_result``),
all measured in one process, side by side, as wall time and as this
thread's CPU time (which a loaded machine inflates less). :func:`bench_evaluate` returns
the same figures as records for other reports.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rewardc.reward import Evaluation, Reward, load, vector_width

__all__ = ["PAPER_REWARDS", "Timing", "bench_evaluate", "main"]

#: The paper's rewards, relative to the repository root.
PAPER_REWARDS: tuple[str, ...] = (
    "rewards/paper/vanilla.reward",
    "rewards/paper/z_priority.reward",
    "rewards/paper/axes_priority.reward",
    "rewards/paper/manhattan.reward",
)


@dataclass(frozen=True, slots=True)
class Timing:
    """The median time of one call (``form`` is ``"evaluate"`` or ``"evaluate_into"``)."""

    reward: str
    backend: str
    n: int
    form: str
    median_us: float
    #: Every run's wall time per call, in µs, in the order they ran.
    runs_us: tuple[float, ...]
    #: The median of the runs' CPU time per call of this thread (``time.thread_time``), in µs:
    #: on a loaded machine the wall time also counts the time the process waited for a core.
    cpu_median_us: float


def _per_call_us(call: Callable[[], object], runs: int, calls: int) -> tuple[list[float], list[float]]:
    """Wall and thread CPU time per call, in µs, of each of ``runs`` runs of ``calls`` calls."""
    wall, cpu = [], []
    for _ in range(runs):
        start, start_cpu = time.perf_counter(), time.thread_time()
        for _ in range(calls):
            call()
        cpu.append((time.thread_time() - start_cpu) / calls * 1e6)
        wall.append((time.perf_counter() - start) / calls * 1e6)
    return wall, cpu


def batch_for(reward: Reward, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """A float64 C-order batch of ``n`` rows for every input (booleans for a bool input)."""
    rng = np.random.default_rng(seed)
    batch: dict[str, np.ndarray] = {}
    for inp in reward.inputs:
        if inp.type == "bool":
            batch[inp.name] = rng.random(n) < 0.5
        elif inp.type == "scalar":
            batch[inp.name] = rng.uniform(-1.0, 1.0, n)
        else:
            width = vector_width(inp.type)
            assert width is not None, inp.type
            batch[inp.name] = rng.uniform(1.0, 1.5, (n, width))
    return batch


def _forms(reward: Reward, batch: dict[str, np.ndarray], result: Evaluation) -> dict[str, Callable[[], object]]:
    def evaluate() -> object:
        return reward.evaluate(**batch)

    def evaluate_into() -> object:
        return reward.evaluate_into(result, **batch)

    return {"evaluate": evaluate, "evaluate_into": evaluate_into}


def bench_evaluate(
    rewards: Iterable[Reward | str | Path] | None = None,
    sizes: Sequence[int] = (1, 256),
    *,
    runs: int = 7,
    calls: int = 3000,
    root: Path | None = None,
) -> list[Timing]:
    """Times ``evaluate`` and ``evaluate_into`` for each reward and batch size; see the module doc.

    ``rewards`` are compiled rewards or paths (relative paths against ``root``,
    by default the repository this file is in); the default is
    :data:`PAPER_REWARDS`.
    """
    base = Path(__file__).resolve().parents[3] if root is None else root
    compiled = [r if isinstance(r, Reward) else load(base / r) for r in (PAPER_REWARDS if rewards is None else rewards)]
    timings: list[Timing] = []
    for reward in compiled:
        for n in sizes:
            batch = batch_for(reward, n)
            forms = _forms(reward, batch, reward.new_result(n))
            for form, call in forms.items():
                call()  # warm up
                wall, cpu = _per_call_us(call, runs, calls)
                timings.append(
                    Timing(
                        reward.name,
                        reward.backend,
                        n,
                        form,
                        statistics.median(wall),
                        tuple(wall),
                        statistics.median(cpu),
                    )
                )
    return timings


def _load() -> str:
    try:
        return "average " + ", ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m rewardc.bench.evaluate", description=__doc__)
    parser.add_argument("rewards", nargs="*", help="reward files (default: the paper's four)")
    parser.add_argument("--sizes", default="1,256", help="comma-separated batch sizes (default: 1,256)")
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--backend", default=None, help="backend to load the rewards with")
    args = parser.parse_args(argv)
    base = Path(__file__).resolve().parents[3]
    paths = args.rewards or [str(base / p) for p in PAPER_REWARDS]
    rewards = [load(p, backend=args.backend) for p in paths]
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"median of {args.runs} x {args.calls} calls, µs per call: wall time (thread CPU time); load {_load()}")
    print(f"{'reward':<16} {'backend':<7} {'N':>7} {'evaluate':>16} {'evaluate_into':>16}")
    by_key = {(t.reward, t.n, t.form): t for t in bench_evaluate(rewards, sizes, runs=args.runs, calls=args.calls)}
    for r in rewards:
        for n in sizes:
            ev, into = by_key[(r.name, n, "evaluate")], by_key[(r.name, n, "evaluate_into")]
            cells = [f"{t.median_us:.2f} ({t.cpu_median_us:.2f})" for t in (ev, into)]
            print(f"{r.name:<16} {r.backend:<7} {n:>7} {cells[0]:>16} {cells[1]:>16}")


if __name__ == "__main__":
    main()
