"""The report's statistics: per-run metrics, rliable aggregates with bootstrap intervals, paired comparisons.

Every bootstrap here is seeded (`BOOTSTRAP_SEED`), so a report recomputed from the same raw files prints
the same intervals. rliable 1.2 takes a `random_state` but draws its resamples from numpy's global
generator (`np.random.choice` in `StratifiedBootstrap.update_indices` and
`StratifiedIndependentBootstrap._get_indices`; arch's own generator, which `random_state` seeds, is
never asked), so `seeded_bootstrap` seeds that generator for the block and gives the caller's state
back after it.

Paired differences (reward - baseline, seed by seed) get two intervals: the percentile bootstrap and
Student's t-interval over the per-seed differences (`t_interval`). Over a handful of seeds the bootstrap is
too narrow: the spread of its resampled means is the standard error shrunk by sqrt((n - 1) / n), and its
percentiles sit near the normal quantiles rather than t's with n - 1 degrees of freedom (over 5 seeds it
is about 0.63 times as wide as the t-interval). Conclusions about a paired difference rest on the
t-interval.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .runs import Run

__all__ = [
    "BOOTSTRAP_SEED",
    "CONFIDENCE",
    "HOLD",
    "RESAMPLES",
    "RewardStats",
    "aggregate",
    "axis_frame_stats",
    "learning_curve",
    "rliable",
    "seeded_bootstrap",
    "steps_to_converge",
    "success_auc",
    "t_interval",
]


RESAMPLES = 10_000

#: The seed of every bootstrap of the report (`seeded_bootstrap`).
BOOTSTRAP_SEED = 0

#: The coverage of every interval of the report.
CONFIDENCE = 0.95


HOLD = 3


def steps_to_converge(timesteps: Any, success: Any, threshold: float, hold: int = HOLD) -> float:
    """The first evaluation timestep from which success stays >= `threshold` for `hold` consecutive evaluations; inf if none."""
    t = np.asarray(timesteps, dtype=np.float64)
    ok = np.asarray(success, dtype=np.float64) >= threshold
    hold = max(1, int(hold))
    for i in range(len(t) - hold + 1):
        if ok[i : i + hold].all():
            return float(t[i])
    return math.inf


def success_auc(timesteps: Any, success: Any) -> float:
    """The area under the success curve over the evaluated span, as a fraction of it (0: never, 1: from the start)."""
    t = np.asarray(timesteps, dtype=np.float64)
    s = np.asarray(success, dtype=np.float64)
    if len(t) < 2 or t[-1] <= t[0]:
        return float(s[-1]) if len(s) else math.nan
    return float(np.sum((s[1:] + s[:-1]) / 2 * np.diff(t)) / (t[-1] - t[0]))


def rliable() -> tuple[Any, Any, Any]:
    """rliable's `library`, `metrics` and `plot_utils` modules.

    rliable 1.2.0 needs arch < 8, and arch 7.2 calls pandas' private `deprecate_kwarg` with the
    signature pandas had before 3.0 (pandas 3 added the warning class as the first argument);
    arch 8 changed the bootstrap API rliable calls. So, while arch is imported, pandas'
    decorator accepts the old call too; nothing else sees the change.
    """
    import inspect

    import pandas.util._decorators as decorators

    original: Any = getattr(decorators, "deprecate_kwarg")  # noqa: B009 - private, untyped
    if next(iter(inspect.signature(original).parameters)) == "klass":

        def compatible(old_arg_name: str, new_arg_name: str | None = None, *args: Any, **kwargs: Any) -> Any:
            return original(FutureWarning, old_arg_name, new_arg_name, *args, **kwargs)

        setattr(decorators, "deprecate_kwarg", compatible)  # noqa: B010 - private, untyped
    try:
        from rliable import library, metrics, plot_utils
    finally:
        setattr(decorators, "deprecate_kwarg", original)  # noqa: B010
    return library, metrics, plot_utils


@contextlib.contextmanager
def seeded_bootstrap(seed: int = BOOTSTRAP_SEED) -> Iterator[None]:
    """Seeds what rliable 1.2's bootstraps draw from, numpy's global generator, for the block.

    The caller's global state is saved before and restored after, so seeding here neither depends
    on nor changes what the rest of the process draws.
    """
    # The legacy global generator is what rliable reads; a `Generator` would not reach it.
    saved = np.random.get_state()  # noqa: NPY002
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(saved)  # noqa: NPY002


def _interval(
    scores: Mapping[str, Any], func: Callable[..., np.ndarray], resamples: int, seed: int = BOOTSTRAP_SEED
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    library, _, _ = rliable()
    with seeded_bootstrap(seed):
        result: tuple[dict[str, np.ndarray], dict[str, np.ndarray]] = library.get_interval_estimates(
            scores, func, reps=resamples, confidence_interval_size=CONFIDENCE
        )
    return result


def t_interval(values: Any, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Student's t-interval of the mean: mean +- t(1 - alpha/2, n - 1) * sd / sqrt(n) (sd with n - 1).

    NaNs are left out. Fewer than 2 values: (nan, nan), there is no spread to scale; values that
    are all equal: (value, value).
    """
    from scipy import stats  # type: ignore[import-untyped]  # scipy ships no types; scipy-stubs is not pinned

    x = np.asarray([v for v in values if not math.isnan(v)], dtype=np.float64)
    if len(x) < 2:
        return (math.nan, math.nan)
    if np.all(x == x[0]):
        return (float(x[0]), float(x[0]))
    mean = float(x.mean())
    half = float(stats.t.ppf(0.5 + confidence / 2, df=len(x) - 1)) * float(x.std(ddof=1)) / math.sqrt(len(x))
    return (mean - half, mean + half)


def _ci_mean(values: Any, resamples: int = 2000) -> tuple[float, float]:
    """The 95 % percentile-bootstrap CI of the mean (rliable's bootstrap); the value itself for fewer than 2."""
    x = np.asarray([v for v in values if not math.isnan(v)], dtype=np.float64)
    if len(x) == 0:
        return (math.nan, math.nan)
    if len(x) == 1 or np.all(x == x[0]):
        return (float(x[0]), float(x[0]))
    _, ci = _interval({"x": x[:, None]}, lambda s: np.array([np.mean(s)]), resamples)
    return float(ci["x"][0, 0]), float(ci["x"][1, 0])


@dataclass
class RewardStats:
    """One reward's row of the convergence table."""

    reward: str
    seeds: list[int]
    #: per seed: timesteps to converge, the budget for censored runs
    steps: list[float]
    censored: list[bool]
    auc: list[float]
    score: list[float]
    final_success: list[float]
    wall_total: list[float]
    iqm_auc: float = math.nan
    ci_iqm_auc: tuple[float, float] = (math.nan, math.nan)
    mean_auc: float = math.nan
    ci_mean_auc: tuple[float, float] = (math.nan, math.nan)
    iqm_score: float = math.nan
    ci_iqm_score: tuple[float, float] = (math.nan, math.nan)
    median_steps: float = math.nan
    #: rliable's P(this reward > baseline) on success AUC, with its CI (None for the baseline)
    poi_auc: float | None = None
    ci_poi_auc: tuple[float, float] | None = None
    #: paired by seed, on success AUC: seeds where this reward is better / equal / worse than the baseline
    paired_wins: tuple[int, int, int] | None = None
    paired_diff_auc: float | None = None
    #: the mean paired difference's percentile-bootstrap CI, and its t-interval (`t_interval`)
    ci_paired_diff_auc: tuple[float, float] | None = None
    t_paired_diff_auc: tuple[float, float] | None = None
    #: paired by seed, on steps to converge (negative: converges sooner); None if a pair is censored
    paired_diff_steps: float | None = None
    ci_paired_diff_steps: tuple[float, float] | None = None
    t_paired_diff_steps: tuple[float, float] | None = None
    paired_censored: int = 0

    @property
    def converged(self) -> int:
        return sum(not c for c in self.censored)


def aggregate(
    names: Sequence[str],
    runs: Sequence[Run],
    *,
    threshold: float = 0.9,
    hold: int = HOLD,
    baseline: str = "vanilla",
    resamples: int = RESAMPLES,
) -> list[RewardStats]:
    """Per reward: convergence, success AUC and convergence score per run; rliable aggregates; comparisons with `baseline`."""
    _, metrics, _ = rliable()
    rows: list[RewardStats] = []
    for name in names:
        rs = [r for r in runs if r.reward == name]
        steps, censored, score = [], [], []
        for r in rs:
            t = steps_to_converge(r.timesteps, r.success, threshold, hold)
            censored.append(math.isinf(t))
            steps.append(float(r.budget) if math.isinf(t) else t)
            score.append(0.0 if math.isinf(t) else 1.0 - t / max(r.budget, 1))
        rows.append(
            RewardStats(
                reward=name,
                seeds=[r.seed for r in rs],
                steps=steps,
                censored=censored,
                auc=[success_auc(r.timesteps, r.success) for r in rs],
                score=score,
                final_success=[float(r.success[-1]) for r in rs],
                wall_total=[r.total_wall for r in rs],
                median_steps=float(np.median(steps)) if steps else math.nan,
            )
        )
    if not rows:
        return rows
    auc = {r.reward: np.asarray(r.auc)[:, None] for r in rows if r.auc}
    convergence = {r.reward: np.asarray(r.score)[:, None] for r in rows if r.score}
    iqm = lambda s: np.array([metrics.aggregate_iqm(s)])  # noqa: E731
    mean = lambda s: np.array([metrics.aggregate_mean(s)])  # noqa: E731
    iqm_auc, ci_iqm_auc = _interval(auc, iqm, resamples)
    mean_auc, ci_mean_auc = _interval(auc, mean, resamples)
    iqm_score, ci_iqm_score = _interval(convergence, iqm, resamples)
    for row in rows:
        if row.reward not in auc:
            continue
        row.iqm_auc, row.ci_iqm_auc = float(iqm_auc[row.reward][0]), _pair(ci_iqm_auc[row.reward])
        row.mean_auc, row.ci_mean_auc = float(mean_auc[row.reward][0]), _pair(ci_mean_auc[row.reward])
        row.iqm_score, row.ci_iqm_score = float(iqm_score[row.reward][0]), _pair(ci_iqm_score[row.reward])
    base = next((r for r in rows if r.reward == baseline), None)
    if base is None:
        return rows
    pairs = {f"{r.reward},{baseline}": (auc[r.reward], auc[baseline]) for r in rows if r is not base}
    if pairs:
        poi, ci_poi = _interval(pairs, lambda x, y: np.array([metrics.probability_of_improvement(x, y)]), resamples)
        for row in rows:
            key = f"{row.reward},{baseline}"
            if key in poi:
                row.poi_auc, row.ci_poi_auc = float(poi[key][0]), _pair(ci_poi[key])
    for row in rows:
        if row is base:
            continue
        _paired(row, base, resamples)
    return rows


def _pair(ci: np.ndarray) -> tuple[float, float]:
    return float(ci[0, 0]) if ci.ndim == 2 else float(ci[0]), float(ci[1, 0]) if ci.ndim == 2 else float(ci[1])


def _paired(row: RewardStats, base: RewardStats, resamples: int) -> None:
    """Seed-by-seed differences to the baseline, over the seeds both have."""
    common = [s for s in row.seeds if s in base.seeds]
    if not common:
        return
    i = [row.seeds.index(s) for s in common]
    j = [base.seeds.index(s) for s in common]
    d_auc = np.asarray(row.auc)[i] - np.asarray(base.auc)[j]
    row.paired_wins = (int((d_auc > 1e-12).sum()), int((np.abs(d_auc) <= 1e-12).sum()), int((d_auc < -1e-12).sum()))
    row.paired_diff_auc = float(d_auc.mean())
    row.ci_paired_diff_auc = _ci_mean(d_auc, resamples)
    row.t_paired_diff_auc = t_interval(d_auc)
    row.paired_censored = sum(1 for a, b in zip(i, j, strict=True) if row.censored[a] or base.censored[b])
    if row.paired_censored == 0:
        d_steps = np.asarray(row.steps)[i] - np.asarray(base.steps)[j]
        row.paired_diff_steps = float(d_steps.mean())
        row.ci_paired_diff_steps = _ci_mean(d_steps, resamples)
        row.t_paired_diff_steps = t_interval(d_steps)


def learning_curve(
    runs: Sequence[Run], resamples: int, band: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mean success over seeds at each evaluation timestep all seeds have, with its band."""
    common = sorted(set.intersection(*(set(r.timesteps.tolist()) for r in runs))) if runs else []
    t = np.asarray(common, dtype=np.float64)
    values = np.array([[r.success[np.flatnonzero(r.timesteps == x)[0]] for x in common] for r in runs])
    mean = values.mean(axis=0) if len(runs) else np.array([])
    if band == "minmax":
        lo, hi = values.min(axis=0), values.max(axis=0)
    else:
        cis = np.array([_ci_mean(values[:, j], resamples=min(resamples, 2000)) for j in range(values.shape[1])])
        lo, hi = (cis[:, 0], cis[:, 1]) if len(cis) else (np.array([]), np.array([]))
    return t, mean, lo, hi


def axis_frame_stats(trajectories: Sequence[Any], tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per axis: mean frame over reached episodes (all seeds), its bootstrap CI, and the fraction reached."""
    frames = np.concatenate([t.reach_frames(tolerance) for t in trajectories])  # (E_total, 3)
    means, cis, reached = [], [], []
    for a in range(3):
        col = frames[:, a]
        ok = col[~np.isnan(col)]
        means.append(float(ok.mean()) if len(ok) else math.nan)
        cis.append(_ci_mean(ok, resamples=2000) if len(ok) else (math.nan, math.nan))
        reached.append(len(ok) / len(col) if len(col) else math.nan)
    return np.array(means), np.array(cis), np.array(reached)
