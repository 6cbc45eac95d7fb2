"""`rewardc report DIR`: learning curves, convergence, rliable aggregates and trajectory plots for a sweep.

    rewardc report studies/fetchreach-v4-ddpg [--threshold 0.9] [--hold 3] [--allow-mixed]

Reads a `rewardc sweep` directory (`DIR/runs/REWARD/seed_S/{run.json,evaluations.csv}`,
`model.zip` or `trajectories.npz` for the trajectories) and, if there is one,
its study file `DIR/study.toml` (threshold, hold, baseline reward, epoch
length and the study's own prose, `[report] text`), and writes `DIR/report/`:

| file | what |
| --- | --- |
| `learning_curves.png` | evaluation success rate, mean over seeds with a 95 % bootstrap band, against timesteps and epochs |
| `convergence.csv`, `runs.csv` | per reward / per run: convergence, success AUC, convergence score, comparisons with the baseline |
| `aggregates.png` | IQM and mean of the success AUC and of the convergence score, 95 % stratified-bootstrap CIs (rliable) |
| `performance_profile.png` | the fraction of runs whose success AUC exceeds each tau, with CIs (rliable) |
| `probability_of_improvement.png` | P(reward > baseline) on success AUC, with CIs (rliable) |
| `trajectories_3d.png`, `axis_reach_frames.png`/`.csv` | the end-effector's far-goal paths (the paper's Fig. 6) and when each axis is reached (Fig. 7) |
| `report.md` | all of the above, embedded, with the study's text |

Metrics, per run:

- *Convergence*: the first evaluation from which the success rate stays at
  or above the threshold for `hold` consecutive evaluations (`--hold K`,
  default 3). A run that never holds is *censored* at its budget and marked
  so (its time is at least the budget).
- *Success AUC*: the area under the success curve as a fraction of the
  evaluated span (1 = solved from the first evaluation).
- *Convergence score*: `1 - steps / budget` (0 for a censored run): a
  normalized score in [0, 1] for rliable's aggregates.

Aggregates use rliable (Agarwal et al., 2021): interquartile mean (IQM) and
mean over runs with 95 % percentile stratified-bootstrap confidence
intervals, performance profiles, and the probability of improvement
P(X > Y) of each reward over the baseline. rliable's P(X > Y) compares every
run of X with every run of Y (a Mann-Whitney statistic). The runs are also
*paired by seed*: every reward's seed S shares the network initialization,
the first actions and the evaluation goals, so the report gives, per
reward, the seed-by-seed differences to the baseline (wins/ties/losses and
the mean paired difference with a bootstrap CI). With 5 seeds, no
two-sided paired test can reach p < 0.05 (5 of 5 wins has p = 0.0625 by a
sign test): an interval that excludes 0 is the strongest statement the
data allow, and one that includes it means "not detectable with this setup".

Consistency. The report refuses to aggregate runs that ran different code
(a different git commit in their `run.json`), a reward whose IR differs
between seeds, or runs with different reward normalization, unless
`--allow-mixed`; it prints what differs. Runs from a dirty tree are listed
in the report.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .records import RecordError, RunRecord, SweepRecord, read_evaluations, read_record

__all__ = [
    "MixedRunsError",
    "RewardStats",
    "Run",
    "aggregate",
    "check_consistency",
    "load_runs",
    "main",
    "report",
    "steps_to_converge",
    "success_auc",
]

#: Default epoch length for sweeps without a study file (the earlier studies' axis).
EPOCH_STEPS = 2500
RESAMPLES = 10_000
HOLD = 3


class MixedRunsError(ValueError):
    """The runs of a sweep did not all run the same code, rewards or normalization."""


@dataclass
class Run:
    """One training run: its evaluations and its record."""

    reward: str
    seed: int
    dir: Path
    timesteps: np.ndarray
    success: np.ndarray
    wall_time: np.ndarray
    record: RunRecord = field(default_factory=RunRecord)

    @property
    def budget(self) -> int:
        return int(self.record.timesteps or (self.timesteps[-1] if len(self.timesteps) else 0))

    @property
    def total_wall(self) -> float:
        wall = self.record.wall_time
        return float(wall) if wall is not None else (float(self.wall_time[-1]) if len(self.wall_time) else math.nan)


# -- loading ---------------------------------------------------------------------------------------


def _study(sweep_dir: Path) -> Any:
    from .study import STUDY_FILE, Study

    path = sweep_dir / STUDY_FILE
    if path.exists():
        return Study.load(path, check_rewards=False)
    # A sweep run with `--study FILE --out DIR` elsewhere: the study file sweep.json names.
    if (sweep_dir / "sweep.json").exists():
        recorded = (read_record(sweep_dir / "sweep.json", SweepRecord).study or {}).get("file")
        if recorded and Path(recorded).exists():
            return Study.load(recorded, check_rewards=False)
    return None


def load_runs(
    sweep_dir: str | os.PathLike[str], *, unfinished: bool = False, baseline: str = "vanilla"
) -> tuple[list[str], list[Run]]:
    """The rewards (in sweep order, the baseline first if there is one) and every run with evaluations.

    Runs whose `run.json` says they are not finished (still running, interrupted, failed) are
    left out unless `unfinished`: their curves stop early and would count as not converging.
    """
    sweep_dir = Path(sweep_dir)
    meta = read_record(sweep_dir / "sweep.json", SweepRecord) if (sweep_dir / "sweep.json").exists() else SweepRecord()
    runs: list[Run] = []
    for path in sorted((sweep_dir / "runs").glob("*/seed_*/evaluations.csv")):
        run_dir = path.parent
        frame = read_evaluations(path)
        if frame.empty:
            continue
        record = read_record(run_dir / "run.json", RunRecord) if (run_dir / "run.json").exists() else RunRecord()
        if not unfinished and (record.status or "finished") != "finished":
            continue
        wall = frame["wall_time"] if "wall_time" in frame else np.full(len(frame), np.nan)
        runs.append(
            Run(
                reward=run_dir.parent.name,
                seed=int(run_dir.name.split("_", 1)[1]),
                dir=run_dir,
                timesteps=frame["timesteps"].to_numpy(dtype=np.float64),
                success=frame["success_rate"].to_numpy(dtype=np.float64),
                wall_time=np.asarray(wall, dtype=np.float64),
                record=record,
            )
        )
    names = [n for n in meta.order if any(r.reward == n for r in runs)]
    names += sorted({r.reward for r in runs} - set(names))
    if baseline in names:
        names.remove(baseline)
        names.insert(0, baseline)
    runs.sort(key=lambda r: (names.index(r.reward), r.seed))
    return names, runs


def check_consistency(runs: Sequence[Run]) -> list[str]:
    """What differs between runs that should be one experiment (empty: nothing).

    The git commit (all runs), the reward's IR and params (the seeds of each reward), and whether
    the training reward was normalized (all runs). Runs that do not record a value (older records)
    are not compared on it.
    """
    problems = []

    def differing(label: str, groups: Mapping[Any, list[Run]]) -> None:
        if len(groups) > 1:
            parts = [
                f"{key} ({', '.join(f'{r.reward}/{r.seed}' for r in rs[:6])}{', ...' if len(rs) > 6 else ''})"
                for key, rs in groups.items()
            ]
            problems.append(f"{label} differ: " + "; ".join(parts))

    commits: dict[Any, list[Run]] = {}
    for r in runs:
        if r.record.commit is not None:
            commits.setdefault(r.record.commit[:12], []).append(r)
    differing("git commits", commits)
    for name in dict.fromkeys(r.reward for r in runs):
        irs: dict[Any, list[Run]] = {}
        for r in runs:
            if r.reward == name and r.record.reward.ir is not None:
                key = repr((r.record.reward.ir, sorted(r.record.reward.params.items())))
                irs.setdefault(key, []).append(r)
        if len(irs) > 1:
            problems.append(
                f"reward `{name}`: the IR or params differ between seeds "
                + ", ".join("[" + " ".join(str(r.seed) for r in rs) + "]" for rs in irs.values())
            )
    norm: dict[Any, list[Run]] = {}
    for r in runs:
        if r.record.reward_normalized is not None:
            norm.setdefault(f"norm_reward={r.record.reward_normalized}", []).append(r)
    differing("reward normalization settings", norm)
    return problems


# -- metrics ---------------------------------------------------------------------------------------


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


def _rliable() -> tuple[Any, Any, Any]:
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


def _interval(
    scores: Mapping[str, Any], func: Callable[..., np.ndarray], resamples: int, seed: int = 0
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    import warnings

    library, _, _ = _rliable()
    with warnings.catch_warnings():
        # arch 7 deprecates the `random_state` argument rliable passes; it still seeds the bootstrap.
        warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
        result: tuple[dict[str, np.ndarray], dict[str, np.ndarray]] = library.get_interval_estimates(
            scores, func, reps=resamples, random_state=np.random.RandomState(seed)
        )
    return result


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
    ci_paired_diff_auc: tuple[float, float] | None = None
    #: paired by seed, on steps to converge (negative: converges sooner); None if a pair is censored
    paired_diff_steps: float | None = None
    ci_paired_diff_steps: tuple[float, float] | None = None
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
    _, metrics, _ = _rliable()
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
    row.paired_censored = sum(1 for a, b in zip(i, j, strict=True) if row.censored[a] or base.censored[b])
    if row.paired_censored == 0:
        d_steps = np.asarray(row.steps)[i] - np.asarray(base.steps)[j]
        row.paired_diff_steps = float(d_steps.mean())
        row.ci_paired_diff_steps = _ci_mean(d_steps, resamples)


def _curve(runs: Sequence[Run], resamples: int, band: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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


# -- figures ---------------------------------------------------------------------------------------


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 9})
    return plt


def _base(name: str) -> str:
    """`axes_priority_code`, `axes_priority_shaped` -> `axes_priority`: variants share their reward's colour."""
    for suffix in ("_code", "_shaped"):
        if name.endswith(suffix):
            return name[: -len(suffix)]
    return name


def _colors(names: Sequence[str]) -> dict[str, Any]:
    plt = _plt()
    cmap = plt.get_cmap("tab10")
    bases = list(dict.fromkeys(_base(n) for n in names))
    return {n: cmap(bases.index(_base(n)) % 10) for n in names}


def _style(name: str) -> str:
    """The paper's rewards solid, their paper-code variants dashed, potential-based ones dotted."""
    if name.endswith("_code"):
        return "--"
    if "shaped" in name:
        return ":"
    return "-"


def plot_learning_curves(
    names: Sequence[str],
    runs: Sequence[Run],
    path: Path,
    *,
    env: str,
    threshold: float,
    band: str,
    resamples: int,
    epoch_steps: int = EPOCH_STEPS,
    paper_epochs: Mapping[str, float] | None = None,
) -> None:
    plt = _plt()
    colors = _colors(names)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), sharey=True)
    band_label = "min-max over seeds" if band == "minmax" else "95% bootstrap CI over seeds"
    for ax, scale, xlabel in (
        (axes[0], 1.0, "environment timesteps"),
        (axes[1], 1.0 / epoch_steps, f"paper epochs (1 epoch = {epoch_steps:,} steps)"),
    ):
        for name in names:
            rs = [r for r in runs if r.reward == name]
            t, mean, lo, hi = _curve(rs, resamples, band)
            if not len(t):
                continue
            ax.plot(t * scale, mean, _style(name), color=colors[name], lw=2, label=f"{name} (n={len(rs)})")
            ax.fill_between(t * scale, lo, hi, color=colors[name], alpha=0.15, lw=0)
        ax.axhline(threshold, color="black", lw=0.8, ls="-.", label=f"threshold {threshold:g}")
        ax.set_xlabel(xlabel)
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("evaluation success rate (fraction of episodes)")
    axes[0].set_title("against timesteps")
    axes[1].set_title("against the paper's epochs")
    if paper_epochs:
        xmax = axes[1].get_xlim()[1]
        for name, epochs in paper_epochs.items():
            if epochs <= xmax and name in colors:
                axes[1].axvline(epochs, color=colors[name], lw=1, ls=":")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="lower center", ncol=min(5, len(labels)), frameon=False, bbox_to_anchor=(0.5, -0.01)
    )
    fig.suptitle(f"{env}: evaluation success (deterministic policy), mean and {band_label}")
    fig.tight_layout(rect=(0, 0.08 + 0.04 * (len(labels) > 5), 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_trajectories_3d(
    names: Sequence[str], trajectories: Mapping[str, Sequence[Any]], path: Path, *, env: str, show: int = 3
) -> None:
    """One 3-D panel per reward: the first `show` far-goal episodes of its first seed's policy."""
    plt = _plt()
    names = [n for n in names if trajectories.get(n)]
    if not names:
        return
    cols = min(4, len(names))
    rows = math.ceil(len(names) / cols)
    fig = plt.figure(figsize=(4.2 * cols, 4.6 * rows + 0.8))
    episode_colors = plt.get_cmap("Set1")
    shown = [p for n in names for t in trajectories[n][:1] for p in (*t.grip[:show], t.goal[:show])]
    pts = np.concatenate([np.asarray(p).reshape(-1, 3) for p in shown])
    lo, hi = pts.min(axis=0) - 0.01, pts.max(axis=0) + 0.01
    for k, name in enumerate(names):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        traj = trajectories[name][0]
        for e in range(min(show, len(traj.goal))):
            c = episode_colors(e % 9)
            p = traj.grip[e]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=c, lw=1.6, label=f"episode {e}" if k == 0 else None)
            ax.scatter(*p[0], color=c, marker="o", s=25)
            ax.scatter(*p[-1], color=c, marker="x", s=40)
            ax.scatter(*traj.goal[e], color=c, marker="*", s=110, edgecolor="black", linewidth=0.5)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(tuple(hi - lo))  # metres look like metres on every axis
        ax.set_xlabel("x [m]", labelpad=2)
        ax.set_ylabel("y [m]", labelpad=2)
        ax.set_zlabel("z [m]", labelpad=2)
        ax.tick_params(labelsize=7, pad=0)
        ax.set_title(name)
    handles, _labels = fig.axes[0].get_legend_handles_labels()
    from matplotlib.lines import Line2D

    handles += [
        Line2D([], [], color="black", marker="o", ls="", label="start (gripper at reset)"),
        Line2D([], [], color="black", marker="x", ls="", label="end of the episode (50 steps)"),
        Line2D([], [], color="black", marker="*", ls="", markersize=11, label="goal"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False)
    fig.suptitle(f"{env}: end-effector trajectories of the trained policy (seed 0), far-goal episodes")
    # tight_layout does not know 3-D axes' labels: leave room between rows by hand
    fig.subplots_adjust(left=0.02, right=0.96, bottom=0.08 + 0.02 / rows, top=0.9, wspace=0.12, hspace=0.28)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _frames_stats(trajectories: Sequence[Any], tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def plot_axis_frames(
    names: Sequence[str], trajectories: Mapping[str, Sequence[Any]], path: Path, *, env: str, tolerance: float
) -> None:
    plt = _plt()
    names = [n for n in names if trajectories.get(n)]
    if not names:
        return
    fig, ax = plt.subplots(figsize=(max(7, 1.3 * len(names) + 2), 5))
    width = 0.26
    axis_colors = ("tab:red", "tab:green", "tab:blue")
    x = np.arange(len(names))
    top = 0.0
    for a, label in enumerate("xyz"):
        means, errs, fracs = [], [], []
        for name in names:
            m, ci, reached = _frames_stats(trajectories[name], tolerance)
            means.append(m[a])
            errs.append([m[a] - ci[a][0], ci[a][1] - m[a]] if not math.isnan(m[a]) else [0, 0])
            fracs.append(reached[a])
        means_arr = np.nan_to_num(np.array(means), nan=0.0)
        bars = ax.bar(
            x + (a - 1) * width,
            means_arr,
            width,
            yerr=np.array(errs).T,
            capsize=3,
            color=axis_colors[a],
            label=f"{label} coordinate",
        )
        err_top = np.array(errs)[:, 1]
        for bar, frac, m, up in zip(bars, fracs, means, err_top, strict=True):
            text = "never" if math.isnan(m) else (f"{frac:.0%}" if frac < 1 else "")
            if text:
                ax.text(
                    bar.get_x() + bar.get_width() / 2,
                    bar.get_height() + up + 0.3,
                    text,
                    ha="center",
                    va="bottom",
                    fontsize=8,
                )
        top = max(top, float(np.nanmax(np.array(means_arr) + err_top)))
    ax.set_xticks(x, names, rotation=20, ha="right")
    ax.set_xlabel("reward")
    ax.set_ylabel("frame at which the coordinate is reached\n(steps after reset; 1 frame = 0.04 s)")
    ax.set_ylim(0, top * 1.25 + 1)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left")
    ax.set_title(
        f"{env}: when is each goal coordinate reached (within {tolerance * 100:g} cm)?\n"
        "mean over far-goal episodes and seeds; error bars: 95% bootstrap CI;\n"
        "a percentage over a bar: share of episodes that reach it at all (the mean is over those)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_aggregates(rows: Sequence[RewardStats], path: Path, *, title: str) -> None:
    """rliable's interval-estimate plot: IQM and mean success AUC, IQM convergence score."""
    plt = _plt()
    _, _, plot_utils = _rliable()
    names = [r.reward for r in rows]
    colors = _colors(names)
    point = {r.reward: np.array([r.iqm_auc, r.mean_auc, r.iqm_score]) for r in rows}
    interval = {
        r.reward: np.array(
            [
                [r.ci_iqm_auc[0], r.ci_mean_auc[0], r.ci_iqm_score[0]],
                [r.ci_iqm_auc[1], r.ci_mean_auc[1], r.ci_iqm_score[1]],
            ]
        )
        for r in rows
    }
    fig, _ = plot_utils.plot_interval_estimates(
        point,
        interval,
        metric_names=["IQM success AUC", "mean success AUC", "IQM convergence score"],
        algorithms=names,
        colors=colors,
        xlabel="",
        subfigure_width=3.6,
        row_height=max(0.5, 3.2 / len(names)),
    )
    fig.suptitle(title, y=1.04, fontsize=10)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def plot_performance_profile(rows: Sequence[RewardStats], path: Path, *, title: str, resamples: int) -> None:
    plt = _plt()
    library, _, plot_utils = _rliable()
    names = [r.reward for r in rows]
    scores = {r.reward: np.asarray(r.auc)[:, None] for r in rows}
    taus = np.linspace(0.0, 1.0, 101)
    profiles, cis = library.create_performance_profile(scores, taus, reps=min(resamples, 2000))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    plot_utils.plot_performance_profiles(
        profiles,
        taus,
        performance_profile_cis=cis,
        colors=_colors(names),
        ax=ax,
        xlabel=r"success AUC ($\tau$)",
        ylabel=r"fraction of runs with success AUC $> \tau$",
        linestyles={n: _style(n) for n in names},
    )
    from matplotlib.lines import Line2D

    colors = _colors(names)
    ax.legend(
        handles=[Line2D([], [], color=colors[n], ls=_style(n), lw=2, label=n) for n in names],
        loc="upper right",
        fontsize=8,
    )
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_probability_of_improvement(rows: Sequence[RewardStats], path: Path, *, baseline: str, title: str) -> None:
    plt = _plt()
    _, _, plot_utils = _rliable()
    compared = [r for r in rows if r.poi_auc is not None and r.ci_poi_auc is not None]
    if not compared:
        return
    estimates = {f"{r.reward},{baseline}": r.poi_auc for r in compared}
    intervals = {f"{r.reward},{baseline}": np.array(r.ci_poi_auc) for r in compared}
    fig, ax = plt.subplots(figsize=(6.5, 0.6 * len(compared) + 2.4))
    plot_utils.plot_probability_of_improvement(estimates, intervals, ax=ax, xlabel=f"P(X > {baseline}) on success AUC")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.9))
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- the report ------------------------------------------------------------------------------------


def _fmt(x: float | None, digits: int = 0) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if math.isinf(x):
        return "inf"
    return f"{x:,.{digits}f}"


def _ci(ci: tuple[float, float] | None, digits: int) -> str:
    return "n/a" if ci is None else f"{_fmt(ci[0], digits)} to {_fmt(ci[1], digits)}"


def _steps_cell(r: RewardStats) -> str:
    per_seed = " ".join(("≥" if c else "") + f"{s:,.0f}" for s, c in zip(r.steps, r.censored, strict=True))
    return per_seed


def tables(rows: Sequence[RewardStats], *, baseline: str) -> tuple[Any, Any]:
    """The per-reward table and the per-run table, as DataFrames."""
    import pandas as pd

    per_reward = pd.DataFrame(
        [
            {
                "reward": r.reward,
                "runs": len(r.seeds),
                "converged": r.converged,
                "median_steps": r.median_steps,
                "steps_per_seed": " ".join(
                    f"{s:g}{'+' if c else ''}" for s, c in zip(r.steps, r.censored, strict=True)
                ),
                "iqm_auc": r.iqm_auc,
                "iqm_auc_low": r.ci_iqm_auc[0],
                "iqm_auc_high": r.ci_iqm_auc[1],
                "mean_auc": r.mean_auc,
                "mean_auc_low": r.ci_mean_auc[0],
                "mean_auc_high": r.ci_mean_auc[1],
                "iqm_score": r.iqm_score,
                "iqm_score_low": r.ci_iqm_score[0],
                "iqm_score_high": r.ci_iqm_score[1],
                "baseline": baseline,
                "poi_auc": r.poi_auc,
                "poi_auc_low": None if r.ci_poi_auc is None else r.ci_poi_auc[0],
                "poi_auc_high": None if r.ci_poi_auc is None else r.ci_poi_auc[1],
                "paired_wins": None if r.paired_wins is None else r.paired_wins[0],
                "paired_ties": None if r.paired_wins is None else r.paired_wins[1],
                "paired_losses": None if r.paired_wins is None else r.paired_wins[2],
                "paired_diff_auc": r.paired_diff_auc,
                "paired_diff_auc_low": None if r.ci_paired_diff_auc is None else r.ci_paired_diff_auc[0],
                "paired_diff_auc_high": None if r.ci_paired_diff_auc is None else r.ci_paired_diff_auc[1],
                "paired_diff_steps": r.paired_diff_steps,
                "paired_diff_steps_low": None if r.ci_paired_diff_steps is None else r.ci_paired_diff_steps[0],
                "paired_diff_steps_high": None if r.ci_paired_diff_steps is None else r.ci_paired_diff_steps[1],
                "paired_censored": r.paired_censored,
                "final_success_mean": float(np.mean(r.final_success)) if r.final_success else math.nan,
                "wall_per_run": float(np.mean(r.wall_total)) if r.wall_total else math.nan,
            }
            for r in rows
        ]
    )
    per_run = pd.DataFrame(
        [
            {
                "reward": r.reward,
                "seed": s,
                "steps_to_converge": st,
                "censored": c,
                "success_auc": a,
                "convergence_score": sc,
                "final_success": f,
                "wall_time": w,
            }
            for r in rows
            for s, st, c, a, sc, f, w in zip(
                r.seeds, r.steps, r.censored, r.auc, r.score, r.final_success, r.wall_total, strict=True
            )
        ]
    )
    return per_reward, per_run


def _table_md(rows: Sequence[RewardStats], *, threshold: float, hold: int, baseline: str) -> str:
    out = [
        f"| reward | runs holding {threshold:g} for {hold} evals | steps to converge, per seed (≥: censored) | "
        f"IQM success AUC (95% CI) | IQM convergence score (95% CI) | P(> {baseline}) on AUC (95% CI) | "
        f"paired by seed vs {baseline}: AUC wins/ties/losses, mean Δ AUC (95% CI) | mean Δ steps (95% CI) | final success |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        poi = "n/a" if r.poi_auc is None else f"{r.poi_auc:.2f} ({_ci(r.ci_poi_auc, 2)})"
        if r.paired_wins is None:
            paired, dsteps = "n/a", "n/a"
        else:
            w, t, lo = r.paired_wins
            paired = f"{w}/{t}/{lo}, {r.paired_diff_auc:+.3f} ({_ci(r.ci_paired_diff_auc, 3)})"
            dsteps = (
                f"{r.paired_diff_steps:+,.0f} ({_ci(r.ci_paired_diff_steps, 0)})"
                if r.paired_diff_steps is not None
                else f"n/a ({r.paired_censored} pair(s) censored)"
            )
        out.append(
            f"| {r.reward} | {r.converged}/{len(r.seeds)} | {_steps_cell(r)} | {r.iqm_auc:.3f} ({_ci(r.ci_iqm_auc, 3)}) | "
            f"{r.iqm_score:.3f} ({_ci(r.ci_iqm_score, 3)}) | {poi} | {paired} | {dsteps} | "
            f"{np.mean(r.final_success):.2f} |"
        )
    return "\n".join(out)


def _axis_order(means: np.ndarray) -> str:
    order = [("xyz"[i], m) for i, m in enumerate(means) if not math.isnan(m)]
    order.sort(key=lambda p: p[1])
    return " < ".join(a for a, _ in order) if order else "n/a"


def _paired_power(seeds: int) -> str:
    """What `seeds` paired seeds can show at best: the smallest two-sided sign-test p-value (all seeds agree)."""
    p_min = 2 * 0.5**seeds if seeds else 1.0
    if p_min >= 0.05:
        return (
            f"With {seeds} paired seeds no two-sided paired test can reach p < 0.05 (a sign test gives at best "
            f"p = {p_min:.4g}, when every seed agrees), so an interval that excludes 0 is the strongest evidence "
            "these data can give, and one that includes 0 means the difference is not detectable with this setup."
        )
    return (
        f"With {seeds} paired seeds a sign test reaches at best p = {p_min:.4g} (every seed agrees); an interval "
        "that includes 0 means the difference is not detectable with this setup."
    )


def _provenance_md(runs: Sequence[Run]) -> list[str]:
    commits = sorted({r.record.commit for r in runs if r.record.commit})
    dirty = [f"{r.reward}/{r.seed}" for r in runs if r.record.dirty]
    unknown = [f"{r.reward}/{r.seed}" for r in runs if r.record.commit is None]
    lines = []
    if commits:
        lines.append(
            f"Code: git commit {', '.join(f'`{c}`' for c in commits)}"
            + (f"; **from a dirty tree**: {', '.join(dirty)}" if dirty else "; clean tree (every run)")
            + "."
        )
    if unknown:
        lines.append(f"No commit recorded for {len(unknown)} run(s) (written before provenance was recorded).")
    versions = next((r.record.provenance.versions for r in runs if r.record.provenance), None)
    if versions:
        lines.append("Versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()) + ".")
    cpus = sorted({r.record.provenance.machine.cpu or "?" for r in runs if r.record.provenance})
    if cpus:
        lines.append(f"CPU: {', '.join(cpus)}.")
    norm = {r.record.reward_normalized for r in runs}
    unrecorded = sum(r.record.reward_normalized is None for r in runs)
    if unrecorded:
        lines.append(f"Whether the training reward was normalized is not recorded for {unrecorded} run(s).")
    if norm == {False}:
        lines.append("Training reward not normalized (observations normalized as `run.json` `normalization` says).")
    elif True in norm:
        lines.append("**The training reward was normalized** (`VecNormalize(norm_reward=True)`) in some or all runs.")
    return lines


def report(
    sweep_dir: str | os.PathLike[str],
    *,
    threshold: float | None = None,
    hold: int | None = None,
    band: str = "ci",
    trajectories: bool = True,
    episodes: int = 10,
    margin: float = 0.05,
    tolerance: float = 0.02,
    vanilla: str | None = None,
    resamples: int = RESAMPLES,
    unfinished: bool = False,
    allow_mixed: bool = False,
    verbose: bool = True,
) -> Path:
    """Writes `DIR/report/` (see the module doc) and returns the path of `report.md`.

    `threshold`, `hold` and `vanilla` (the baseline) default to the study file's, else 0.9, 3, `vanilla`.
    """
    from . import trajectories as traj_mod

    sweep_dir = Path(sweep_dir)
    study = _study(sweep_dir)
    if threshold is None:
        threshold = study.evaluation.threshold if study else 0.9
    if hold is None:
        hold = study.evaluation.hold if study else HOLD
    baseline = vanilla or (study.baseline if study else "vanilla")
    epoch_steps = study.report.epoch_steps if study else EPOCH_STEPS
    paper_epochs = dict(study.report.paper_epochs) if study else {}
    names, runs = load_runs(sweep_dir, unfinished=unfinished, baseline=baseline)
    if not runs:
        raise FileNotFoundError(f"no runs with evaluations under {sweep_dir / 'runs'}")
    problems = check_consistency(runs)
    if problems and not allow_mixed:
        raise MixedRunsError(
            "the runs are not one experiment: "
            + " | ".join(problems)
            + " (rerun them with one commit and reward, or pass --allow-mixed to aggregate anyway)"
        )
    out = sweep_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    meta = read_record(sweep_dir / "sweep.json", SweepRecord) if (sweep_dir / "sweep.json").exists() else SweepRecord()
    env = str(meta.env or runs[0].record.env or "?")
    algo = str(meta.algo or runs[0].record.algo or "?")

    rows = aggregate(names, runs, threshold=threshold, hold=hold, baseline=baseline, resamples=resamples)
    per_reward, per_run = tables(rows, baseline=baseline)
    per_reward.to_csv(out / "convergence.csv", index=False)
    per_run.to_csv(out / "runs.csv", index=False)
    label = f"{env}, {algo.upper()}: {len(runs)} runs"
    plot_learning_curves(
        names,
        runs,
        out / "learning_curves.png",
        env=env,
        threshold=threshold,
        band=band,
        resamples=resamples,
        epoch_steps=epoch_steps,
        paper_epochs=paper_epochs,
    )
    plot_aggregates(rows, out / "aggregates.png", title=f"{label}; 95% stratified-bootstrap CIs (rliable)")
    plot_performance_profile(
        rows, out / "performance_profile.png", title=f"{label}: performance profile", resamples=resamples
    )
    plot_probability_of_improvement(
        rows, out / "probability_of_improvement.png", baseline=baseline, title=f"{label}: probability of improvement"
    )

    recorded: dict[str, list[Any]] = {}
    skipped: list[str] = []
    if trajectories:
        for r in runs:
            if not (r.dir / "model.zip").exists() and not (r.dir / traj_mod.CACHE).exists():
                skipped.append(f"{r.reward} seed {r.seed}")
                continue
            if verbose:
                print(f"  trajectories: {r.reward} seed {r.seed}", flush=True)
            try:
                recorded.setdefault(r.reward, []).append(traj_mod.record_run(r.dir, episodes=episodes, margin=margin))
            except FileNotFoundError:  # a recorded cache for other episodes, and no model to record these
                skipped.append(f"{r.reward} seed {r.seed}")
        if recorded:
            import pandas as pd

            plot_trajectories_3d(names, recorded, out / "trajectories_3d.png", env=env)
            plot_axis_frames(names, recorded, out / "axis_reach_frames.png", env=env, tolerance=tolerance)
            pd.DataFrame(
                [
                    {
                        "reward": name,
                        "seed_index": i,
                        "episode": e,
                        **{f"frame_{a}": (None if math.isnan(v) else int(v)) for a, v in zip("xyz", fr, strict=True)},
                        "success": int(t.success[e]),
                    }
                    for name, ts in recorded.items()
                    for i, t in enumerate(ts)
                    for e, fr in enumerate(t.reach_frames(tolerance))
                ]
            ).astype({"frame_x": "Int64", "frame_y": "Int64", "frame_z": "Int64"}).to_csv(
                out / "axis_reach_frames.csv", index=False
            )

    title = (
        study.title
        if study and study.title
        else f"{env}: reward study ({algo.upper()}{'+HER' if runs[0].record.her in (True, None) else ''})"
    )
    seeds = sorted({r.seed for r in runs})
    budget = max(r.budget for r in runs)
    freq = meta.eval_freq or runs[0].record.evaluation.get("freq")
    episodes_per_eval = meta.eval_episodes or runs[0].record.evaluation.get("episodes")
    md = [f"# {title}", ""]
    md += [
        f"Rewards: {', '.join(f'`{n}`' for n in names)}; seeds: {', '.join(map(str, seeds))}; {len(runs)} runs; "
        f"budget {budget:,} timesteps ({budget / epoch_steps:.2f} epochs of {epoch_steps:,} steps); "
        f"evaluation every {freq} steps on {episodes_per_eval} episodes (deterministic policy).",
        "",
        *_provenance_md(runs),
        "",
    ]
    if problems:
        md += ["**Mixed runs (aggregated with `--allow-mixed`)**: " + " | ".join(problems), ""]
    md += [
        "## Learning curves",
        "",
        "![learning curves](learning_curves.png)",
        "",
        "## Convergence and comparisons",
        "",
        _table_md(rows, threshold=threshold, hold=hold, baseline=baseline),
        "",
        f"A run converges at the first evaluation from which its success rate stays at or above {threshold:g} for "
        f"{hold} consecutive evaluations; a run that never does is censored at its budget (≥). Success AUC: the "
        "area under the success curve as a fraction of the evaluated span. Convergence score: 1 - steps / budget "
        "(0 when censored). IQM: interquartile mean over runs; intervals: 95% percentile stratified bootstrap "
        f"({resamples:,} resamples, rliable). P(> {baseline}): rliable's probability of improvement (every run "
        f"against every run). Paired by seed: every reward's seed S shares the network initialization, the first "
        f"actions and the evaluation goals with {baseline}'s seed S; Δ = reward - {baseline} per seed, averaged, "
        f"with a bootstrap CI over seeds. {_paired_power(len(seeds))} Also in `convergence.csv` and `runs.csv`.",
        "",
        "![aggregates](aggregates.png)",
        "",
        "![performance profile](performance_profile.png)",
        "",
    ]
    if (out / "probability_of_improvement.png").exists() and any(r.poi_auc is not None for r in rows):
        md += ["![probability of improvement](probability_of_improvement.png)", ""]
    if recorded:
        md += [
            "## Trajectories (paper Fig. 6 and 7)",
            "",
            f"{episodes} evaluation episodes per policy, the same for every policy, each with a goal more than "
            f"{margin * 100:g} cm from the gripper's start on x, y and z (`rewardc.trajectories.far_goal_reset`).",
            "",
            "![3-D trajectories](trajectories_3d.png)",
            "",
            "![frame at which each coordinate is reached](axis_reach_frames.png)",
            "",
            "| reward | mean frame x | mean frame y | mean frame z | order | episodes that succeed |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for name in names:
            if name not in recorded:
                continue
            m, _, reached = _frames_stats(recorded[name], tolerance)
            succ = np.concatenate([t.success for t in recorded[name]])
            md.append(
                f"| {name} | "
                + " | ".join(
                    f"{_fmt(v, 1)}" + ("" if f == 1 else f" ({f:.0%} reach)") for v, f in zip(m, reached, strict=True)
                )
                + f" | {_axis_order(m)} | {succ.mean():.0%} |"
            )
        md.append("")
        if skipped:
            md += [f"No model for: {', '.join(skipped)}.", ""]
    text = study.text_file() if study else None
    if text is not None and text.exists():
        md += ["## Notes", "", text.read_text().strip(), ""]
    (out / "report.md").write_text("\n".join(md))
    if verbose:
        print(f"report: {out / 'report.md'}")
    return out / "report.md"


def build_parser(prog: str = "rewardc report") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog, description="Learning curves, convergence, rliable aggregates and trajectory plots of a sweep."
    )
    p.add_argument("dir", help="the sweep directory (`rewardc sweep --out DIR`, or a study's directory)")
    p.add_argument("--threshold", type=float, help="success rate to reach and hold (default: the study's, else 0.9)")
    p.add_argument("--hold", type=int, help=f"consecutive evaluations to hold it (default: the study's, else {HOLD})")
    p.add_argument("--band", choices=("ci", "minmax"), default="ci", help="spread of the curves (default: %(default)s)")
    p.add_argument("--no-trajectories", dest="trajectories", action="store_false", help="skip the trajectory figures")
    p.add_argument("--episodes", type=int, default=10, help="far-goal episodes per policy (default: %(default)s)")
    p.add_argument("--margin", type=float, default=0.05, help="min |goal - grip| per axis, m (default: %(default)s)")
    p.add_argument(
        "--tolerance", type=float, default=0.02, help="a coordinate is reached within this, m (default: %(default)s)"
    )
    p.add_argument("--vanilla", help="the baseline reward (default: the study's, else `vanilla`)")
    p.add_argument("--resamples", type=int, default=RESAMPLES, help="bootstrap resamples (default: %(default)s)")
    p.add_argument(
        "--include-unfinished",
        dest="unfinished",
        action="store_true",
        help="also show runs that have not finished (their curves stop early)",
    )
    p.add_argument(
        "--allow-mixed",
        action="store_true",
        help="aggregate runs of different commits, reward IRs or reward normalization (listed in the report)",
    )
    p.add_argument("-q", "--quiet", action="store_true")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """`rewardc report DIR`; `argv` excludes the program and subcommand names."""
    from .study import StudyError

    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        report(
            args.dir,
            threshold=args.threshold,
            hold=args.hold,
            band=args.band,
            trajectories=args.trajectories,
            episodes=args.episodes,
            margin=args.margin,
            tolerance=args.tolerance,
            vanilla=args.vanilla,
            resamples=args.resamples,
            unfinished=args.unfinished,
            allow_mixed=args.allow_mixed,
            verbose=not args.quiet,
        )
    except MixedRunsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (FileNotFoundError, ValueError, RecordError, StudyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
