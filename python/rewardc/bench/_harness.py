"""Timing, input pools and the machine description for ``rewardc.bench``."""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

__all__ = ["Machine", "Pool", "Stats", "make_pool", "time_interleaved"]

#: At and above this batch size every call reads inputs no earlier call left in the caches.
FRESH_FROM_N = 65_536
#: The bytes a pool of fresh inputs spans (measured: a 72 MB buffer read twice in a row is no
#: faster the second time, a 24 MB one is twice as fast, so the last-level cache is below 72 MB).
FRESH_POOL_BYTES = 256 << 20


@dataclass(frozen=True)
class Stats:
    """Seconds per call over the samples of one contender (each sample times many calls)."""

    median: float
    q1: float
    q3: float
    #: Every sample's seconds per call, in the order they were taken.
    times: tuple[float, ...]
    #: The median over the samples of the calling thread's CPU seconds per call (None: not taken).
    #: On a busy machine the wall time also counts waiting for a core; this does not (nor does it
    #: count work on other threads).
    cpu_median: float | None = None

    @staticmethod
    def of(times: Sequence[float], cpu: Sequence[float] | None = None) -> Stats:
        ordered = sorted(times)
        if len(ordered) >= 2:
            q1, _, q3 = statistics.quantiles(ordered, n=4, method="inclusive")
        else:
            q1 = q3 = ordered[0]
        return Stats(statistics.median(ordered), q1, q3, tuple(times), statistics.median(cpu) if cpu else None)


@dataclass
class Pool:
    """Input sets for one batch size: several at large N, so that cache flatters no one.

    ``sets[k]`` maps each input name to a float64 C-order array; calls take
    the sets in turn. ``bytes_per_set`` is the input bytes one call reads.
    """

    n: int
    sets: list[dict[str, npt.NDArray[np.float64]]]
    bytes_per_set: int


def make_pool(
    n: int, names: Sequence[str], lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64], seed: int
) -> Pool:
    """Inputs of ``n`` rows for vec3 inputs ``names``, uniform in ``[lo, hi]`` per axis.

    ``achieved`` is put near ``goal`` in half the rows (Gaussian, 4 cm per
    axis) so that success and failure both occur; elsewhere it is uniform.
    Batches of at least :data:`FRESH_FROM_N` rows get enough sets to span
    :data:`FRESH_POOL_BYTES`.
    """
    rng = np.random.default_rng(seed)
    per_set = n * 3 * 8 * len(names)
    count = max(1, -(-FRESH_POOL_BYTES // per_set)) if n >= FRESH_FROM_N else 1
    sets = []
    for _ in range(count):
        arrays = {name: rng.uniform(lo, hi, (n, 3)) for name in names}
        if "achieved" in arrays and "goal" in arrays:
            near = rng.random(n) < 0.5
            noisy = arrays["goal"][near] + rng.normal(0.0, 0.04, (int(near.sum()), 3))
            arrays["achieved"][near] = np.clip(noisy, lo, hi)
        sets.append(arrays)
    return Pool(n, sets, per_set)


def _calls_for(call: Callable[[int], object], target: float, limit: int) -> int:
    """How many calls make a sample of about ``target`` seconds (at most ``limit``).

    The time per call is the least of three tries, so that being descheduled during the
    calibration (a loaded machine) does not shrink every later sample below the target.
    """
    calls = 1
    while calls < limit:
        start = time.perf_counter()
        for i in range(calls):
            call(i)
        if time.perf_counter() - start >= target / 4:
            break
        calls *= 4
    per = []
    for _ in range(3):
        start = time.perf_counter()
        for i in range(calls):
            call(i)
        per.append((time.perf_counter() - start) / calls)
    return max(1, min(limit, round(target / max(min(per), 1e-9))))


def time_interleaved(
    contenders: dict[str, Callable[[int], object]], *, rounds: int, target: float, limit: int = 20_000
) -> dict[str, Stats]:
    """Times every contender in the same rounds, one sample each per round, in a rotating order.

    ``call(i)`` is the ``i``-th call of a sample (a pool of fresh inputs
    uses ``i`` to pick its set). A sample times as many calls as take about
    ``target`` seconds, so that reading the clock does not count; the
    result is seconds per call. Interleaving makes a change of load during
    the run fall on every contender alike.
    """
    names = list(contenders)
    calls = {name: _calls_for(contenders[name], target, limit) for name in names}
    times: dict[str, list[float]] = {name: [] for name in names}
    cpu: dict[str, list[float]] = {name: [] for name in names}
    for r in range(rounds):
        for k in range(len(names)):
            name = names[(r + k) % len(names)]
            call, count = contenders[name], calls[name]
            cpu_start = time.thread_time()
            start = time.perf_counter()
            for i in range(count):
                call(i)
            times[name].append((time.perf_counter() - start) / count)
            cpu[name].append((time.thread_time() - cpu_start) / count)
    return {name: Stats.of(times[name], cpu[name]) for name in names}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gib() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) / (1 << 20)
    except OSError:
        pass
    return None


def _commit(root: Path) -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty"], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


@dataclass
class Machine:
    """What the figures were measured on, and how busy it was."""

    cpu: str
    cores: int
    memory_gib: float | None
    python: str
    commit: str
    load_start: tuple[float, float, float]
    load_end: tuple[float, float, float] | None = None
    started: str = ""
    seconds: float = 0.0
    versions: dict[str, str] = field(default_factory=dict)

    @staticmethod
    def now(root: Path) -> Machine:
        return Machine(
            cpu=_cpu_model(),
            cores=os.cpu_count() or 1,
            memory_gib=_memory_gib(),
            python=platform.python_version(),
            commit=_commit(root),
            load_start=os.getloadavg(),
            started=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        )

    def finish(self, seconds: float) -> None:
        self.load_end = os.getloadavg()
        self.seconds = seconds
