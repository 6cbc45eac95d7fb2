"""`rewardc report DIR`: learning curves, a convergence table and trajectory plots for a sweep.

    rewardc report studies/fetchreach-v4 [--threshold 0.9] [--episodes 10]

Reads a `rewardc sweep` directory (`DIR/runs/REWARD/seed_S/evaluations.csv`,
and `model.zip` for the trajectories) and writes `DIR/report/`:

| file | what |
| --- | --- |
| `learning_curves.png` | evaluation success rate, mean over seeds with a 95 % bootstrap band, against timesteps and against the paper's epochs (2,500 steps) |
| `convergence.csv`, `convergence.json` | per reward: timesteps (and epochs, wall-clock seconds) to reach and keep the threshold, bootstrap CIs over seeds, ratio to vanilla |
| `trajectories_3d.png` | the end-effector's 3-D path in the far-goal episodes, per reward (the paper's Fig. 6) |
| `axis_reach_frames.png` | per reward and axis, the frame at which the goal's coordinate is reached (the paper's Fig. 7) |
| `axis_reach_frames.csv` | the numbers behind it, per run and episode |
| `report.md` | all of the above, embedded |

Statistics. A run *converges* at the first evaluation at which its success
rate is at least the threshold and stays so at every later evaluation. Runs
that never do are censored at their budget: their time is at least the
budget, so a mean that includes one is a lower bound and is written `>= X`.
Intervals are 95 % percentile-bootstrap confidence intervals over seeds
(resampling seeds with replacement, 10,000 resamples, as the rliable
guidelines recommend for few runs: report an interval, not a bare mean).
With 3 seeds a bootstrap interval is wide and only roughly calibrated; read
it as "the spread these seeds allow", and run more seeds to narrow it. The
ratio to vanilla resamples both rewards' seeds independently and takes the
ratio of the means.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "Convergence",
    "Run",
    "bootstrap_ci",
    "convergence_table",
    "load_runs",
    "main",
    "report",
    "steps_to_converge",
]

EPOCH_STEPS = 2500
#: The paper's epochs to convergence on FetchPickAndPlace (DDPG+HER, 1000 epochs), by reward.
PAPER_EPOCHS = {"vanilla": 650, "z_priority": 500, "axes_priority": 400, "manhattan": 700}
BOOTSTRAP = 10_000


@dataclass
class Run:
    """One training run: its evaluations and where it is."""

    reward: str
    seed: int
    dir: Path
    timesteps: np.ndarray
    success: np.ndarray
    wall_time: np.ndarray
    record: dict[str, Any] = field(default_factory=dict)

    @property
    def budget(self) -> int:
        return int(self.record.get("timesteps") or (self.timesteps[-1] if len(self.timesteps) else 0))

    @property
    def total_wall(self) -> float:
        wall = self.record.get("wall_time")
        return float(wall) if wall is not None else (float(self.wall_time[-1]) if len(self.wall_time) else math.nan)


# -- loading ---------------------------------------------------------------------------------------


def _read_evaluations(path: Path) -> dict[str, np.ndarray]:
    cols: dict[str, list[float]] = {}
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            try:
                values = {k: float(v) for k, v in row.items() if k is not None}
            except (TypeError, ValueError):
                continue
            for k, v in values.items():
                cols.setdefault(k, []).append(v)
    return {k: np.asarray(v, dtype=np.float64) for k, v in cols.items()}


def load_runs(sweep_dir: str | os.PathLike[str], *, unfinished: bool = False) -> tuple[list[str], list[Run]]:
    """The rewards (in sweep order, vanilla first if there is one) and every run with evaluations.

    Runs whose `run.json` says they are not finished (still running, interrupted, failed) are
    left out unless `unfinished`: their curves stop early and would count as not converging.
    """
    sweep_dir = Path(sweep_dir)
    meta: dict[str, Any] = {}
    if (sweep_dir / "sweep.json").exists():
        meta = json.loads((sweep_dir / "sweep.json").read_text())
    runs: list[Run] = []
    for path in sorted((sweep_dir / "runs").glob("*/seed_*/evaluations.csv")):
        run_dir = path.parent
        cols = _read_evaluations(path)
        if "timesteps" not in cols or "success_rate" not in cols or not len(cols["timesteps"]):
            continue
        order = np.argsort(cols["timesteps"], kind="stable")
        record = {}
        if (run_dir / "run.json").exists():
            try:
                record = json.loads((run_dir / "run.json").read_text())
            except ValueError:
                record = {}
        if not unfinished and record.get("status", "finished") != "finished":
            continue
        runs.append(
            Run(
                reward=run_dir.parent.name,
                seed=int(run_dir.name.split("_", 1)[1]),
                dir=run_dir,
                timesteps=cols["timesteps"][order],
                success=cols["success_rate"][order],
                wall_time=cols.get("wall_time", np.full(len(order), np.nan))[order],
                record=record,
            )
        )
    names = [n for n in meta.get("order", []) if any(r.reward == n for r in runs)]
    names += sorted({r.reward for r in runs} - set(names))
    if "vanilla" in names:
        names.remove("vanilla")
        names.insert(0, "vanilla")
    runs.sort(key=lambda r: (names.index(r.reward), r.seed))
    return names, runs


# -- statistics ------------------------------------------------------------------------------------


def steps_to_converge(timesteps: Sequence[float], success: Sequence[float], threshold: float) -> float:
    """The first evaluation timestep from which success stays >= `threshold` to the end; inf if none."""
    t = np.asarray(timesteps, dtype=np.float64)
    s = np.asarray(success, dtype=np.float64)
    if not len(t):
        return math.inf
    ok = s >= threshold
    if not ok[-1]:
        return math.inf
    # the last index that fails, then the next evaluation is the start of the final streak
    fails = np.flatnonzero(~ok)
    start = fails[-1] + 1 if len(fails) else 0
    return float(t[start])


def success_auc(timesteps: Sequence[float], success: Sequence[float]) -> float:
    """The area under the success curve over the evaluated span, as a fraction of it (0: never, 1: from the start)."""
    t = np.asarray(timesteps, dtype=np.float64)
    s = np.asarray(success, dtype=np.float64)
    if len(t) < 2 or t[-1] <= t[0]:
        return float(s[-1]) if len(s) else math.nan
    return float(np.sum((s[1:] + s[:-1]) / 2 * np.diff(t)) / (t[-1] - t[0]))


def bootstrap_ci(
    values: Sequence[float], *, resamples: int = BOOTSTRAP, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """The percentile-bootstrap CI of the mean of `values` (resampling with replacement)."""
    x = np.asarray(values, dtype=np.float64)
    if len(x) == 0:
        return (math.nan, math.nan)
    if len(x) == 1 or np.all(x == x[0]):
        return (float(x[0]), float(x[0]))
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(resamples, len(x)))].mean(axis=1)
    lo, hi = np.percentile(means, [100 * (1 - level) / 2, 100 * (1 + level) / 2])
    return float(lo), float(hi)


def bootstrap_ratio_ci(
    num: Sequence[float], den: Sequence[float], *, resamples: int = BOOTSTRAP, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """The percentile-bootstrap CI of mean(num) / mean(den), resampling each independently."""
    a, b = np.asarray(num, dtype=np.float64), np.asarray(den, dtype=np.float64)
    if not len(a) or not len(b):
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    ma = a[rng.integers(0, len(a), size=(resamples, len(a)))].mean(axis=1)
    mb = b[rng.integers(0, len(b), size=(resamples, len(b)))].mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = ma / mb
    lo, hi = np.percentile(ratios, [100 * (1 - level) / 2, 100 * (1 + level) / 2])
    return float(lo), float(hi)


@dataclass
class Convergence:
    """One row of the convergence table."""

    reward: str
    seeds: int
    converged: int
    #: per seed: timesteps to reach and keep the threshold (the budget for runs that never do)
    steps: list[float]
    mean_steps: float
    ci_steps: tuple[float, float]
    #: whether the mean is a lower bound (some seeds never converged)
    censored: bool
    ratio_to_vanilla: float | None
    ci_ratio: tuple[float, float] | None
    #: per seed: wall-clock seconds to the converging evaluation (the run's total for the others)
    wall_to_converge: list[float]
    mean_wall_to_converge: float
    mean_wall_total: float
    final_success: float
    ci_final_success: tuple[float, float]
    steps_per_second: float
    #: mean over seeds of the area under the success curve (trapezoid, as a fraction of the budget)
    auc: float = math.nan
    ci_auc: tuple[float, float] = (math.nan, math.nan)
    #: `">="`/`"<="` when the ratio is only a bound (this reward's / vanilla's runs did not all converge)
    ratio_bound: str = ""

    @property
    def mean_epochs(self) -> float:
        return self.mean_steps / EPOCH_STEPS

    def as_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["mean_epochs"] = self.mean_epochs
        return d


def convergence_table(
    names: Sequence[str],
    runs: Sequence[Run],
    *,
    threshold: float = 0.9,
    vanilla: str = "vanilla",
    resamples: int = BOOTSTRAP,
) -> list[Convergence]:
    """The convergence table (see the module doc), one row per reward in `names` order."""
    per: dict[str, list[Run]] = {n: [r for r in runs if r.reward == n] for n in names}
    steps: dict[str, list[float]] = {}
    rows = []
    for name in names:
        rs = per[name]
        s, wall = [], []
        for r in rs:
            t = steps_to_converge(r.timesteps, r.success, threshold)
            if math.isinf(t):
                s.append(float(r.budget))
                wall.append(r.total_wall)
            else:
                s.append(t)
                idx = int(np.flatnonzero(r.timesteps == t)[0])
                wall.append(float(r.wall_time[idx]))
        steps[name] = s
        converged = sum(
            1 for r in rs if not math.isinf(steps_to_converge(r.timesteps, r.success, threshold))
        )
        finals = [float(r.success[-1]) for r in rs]
        aucs = [success_auc(r.timesteps, r.success) for r in rs]
        total_steps = sum(float(r.timesteps[-1]) for r in rs)
        total_wall = sum(r.total_wall for r in rs)
        rows.append(
            Convergence(
                reward=name,
                seeds=len(rs),
                converged=converged,
                steps=s,
                mean_steps=float(np.mean(s)) if s else math.nan,
                ci_steps=bootstrap_ci(s, resamples=resamples),
                censored=converged < len(rs),
                ratio_to_vanilla=None,
                ci_ratio=None,
                wall_to_converge=wall,
                mean_wall_to_converge=float(np.mean(wall)) if wall else math.nan,
                mean_wall_total=float(np.mean([r.total_wall for r in rs])) if rs else math.nan,
                final_success=float(np.mean(finals)) if finals else math.nan,
                ci_final_success=bootstrap_ci(finals, resamples=resamples),
                steps_per_second=total_steps / total_wall if total_wall else math.nan,
                auc=float(np.mean(aucs)) if aucs else math.nan,
                ci_auc=bootstrap_ci(aucs, resamples=resamples),
            )
        )
    if vanilla in steps and steps[vanilla]:
        base = steps[vanilla]
        base_censored = next(r for r in rows if r.reward == vanilla).censored
        for row in rows:
            if row.censored and base_censored and row.reward != vanilla:
                continue  # both only bounded below: the ratio is not even bounded
            row.ratio_to_vanilla = float(np.mean(row.steps) / np.mean(base))
            row.ci_ratio = bootstrap_ratio_ci(row.steps, base, resamples=resamples)
            if row.reward != vanilla:
                row.ratio_bound = ">=" if row.censored else ("<=" if base_censored else "")
    return rows


def _curve(runs: Sequence[Run], resamples: int, band: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mean success over seeds at each evaluation timestep all seeds have, with its band."""
    common = sorted(set.intersection(*(set(r.timesteps.tolist()) for r in runs))) if runs else []
    t = np.asarray(common, dtype=np.float64)
    values = np.array([[r.success[np.flatnonzero(r.timesteps == x)[0]] for x in common] for r in runs])
    mean = values.mean(axis=0) if len(runs) else np.array([])
    if band == "minmax":
        lo, hi = values.min(axis=0), values.max(axis=0)
    else:
        cis = np.array([bootstrap_ci(values[:, j], resamples=resamples) for j in range(values.shape[1])])
        lo, hi = (cis[:, 0], cis[:, 1]) if len(cis) else (np.array([]), np.array([]))
    return t, mean, lo, hi


# -- figures ---------------------------------------------------------------------------------------


def _plt():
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
    names: Sequence[str], runs: Sequence[Run], path: Path, *, env: str, threshold: float, band: str, resamples: int
) -> None:
    plt = _plt()
    colors = _colors(names)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), sharey=True)
    band_label = "min-max over seeds" if band == "minmax" else "95% bootstrap CI over seeds"
    for ax, scale, xlabel in (
        (axes[0], 1.0, "environment timesteps"),
        (axes[1], 1.0 / EPOCH_STEPS, f"paper epochs (1 epoch = {EPOCH_STEPS:,} steps)"),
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
    if env.startswith("FetchPickAndPlace"):
        xmax = axes[1].get_xlim()[1]
        for name, epochs in PAPER_EPOCHS.items():
            if epochs <= xmax and name in colors:
                axes[1].axvline(epochs, color=colors[name], lw=1, ls=":")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(5, len(labels)), frameon=False, bbox_to_anchor=(0.5, -0.01))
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
    handles, labels = fig.axes[0].get_legend_handles_labels()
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
        cis.append(bootstrap_ci(ok, resamples=2000) if len(ok) else (math.nan, math.nan))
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
        bars = ax.bar(x + (a - 1) * width, means_arr, width, yerr=np.array(errs).T, capsize=3,
                      color=axis_colors[a], label=f"{label} coordinate")
        err_top = np.array(errs)[:, 1]
        for bar, frac, m, up in zip(bars, fracs, means, err_top):
            text = "never" if math.isnan(m) else (f"{frac:.0%}" if frac < 1 else "")
            if text:
                ax.text(bar.get_x() + bar.get_width() / 2, bar.get_height() + up + 0.3, text, ha="center",
                        va="bottom", fontsize=8)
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


# -- the report ------------------------------------------------------------------------------------


def _fmt(x: float | None, digits: int = 0) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if math.isinf(x):
        return "inf"
    return f"{x:,.{digits}f}"


def _table_md(rows: Sequence[Convergence], threshold: float) -> str:
    out = [
        f"| reward | seeds reaching {threshold:g} | timesteps to reach and keep {threshold:g} (95% CI) | paper epochs | "
        "ratio to vanilla (95% CI) | final success (95% CI) | success AUC (95% CI) | wall s to converge | wall s per run | steps/s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        ge = ">= " if r.censored else ""
        ratio = "n/a" if r.ratio_to_vanilla is None else (
            f"{r.ratio_bound + ' ' if r.ratio_bound else ''}{r.ratio_to_vanilla:.2f} ({r.ci_ratio[0]:.2f}-{r.ci_ratio[1]:.2f})"
        )
        out.append(
            f"| {r.reward} | {r.converged}/{r.seeds} | {ge}{_fmt(r.mean_steps)} ({_fmt(r.ci_steps[0])}-{_fmt(r.ci_steps[1])}) | "
            f"{ge}{r.mean_epochs:.2f} | {ratio} | {r.final_success:.2f} ({r.ci_final_success[0]:.2f}-{r.ci_final_success[1]:.2f}) | "
            f"{r.auc:.3f} ({r.ci_auc[0]:.3f}-{r.ci_auc[1]:.3f}) | "
            f"{ge}{_fmt(r.mean_wall_to_converge)} | {_fmt(r.mean_wall_total)} | {_fmt(r.steps_per_second, 1)} |"
        )
    return "\n".join(out)


def _write_table(rows: Sequence[Convergence], out: Path, threshold: float) -> None:
    (out / "convergence.json").write_text(json.dumps({"threshold": threshold, "rows": [r.as_dict() for r in rows]}, indent=2) + "\n")
    with (out / "convergence.csv").open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["reward", "seeds", "converged", "mean_steps", "ci_low", "ci_high", "censored", "mean_epochs",
                    "ratio_to_vanilla", "ratio_ci_low", "ratio_ci_high", "final_success", "final_ci_low",
                    "final_ci_high", "auc", "auc_ci_low", "auc_ci_high", "mean_wall_to_converge", "mean_wall_total",
                    "steps_per_second", "steps_per_seed"])
        for r in rows:
            w.writerow([r.reward, r.seeds, r.converged, r.mean_steps, r.ci_steps[0], r.ci_steps[1], r.censored,
                        r.mean_epochs, r.ratio_to_vanilla, *(r.ci_ratio or (None, None)), r.final_success,
                        *r.ci_final_success, r.auc, *r.ci_auc, r.mean_wall_to_converge, r.mean_wall_total,
                        r.steps_per_second,
                        " ".join(f"{s:g}" for s in r.steps)])


def _axis_order(means: np.ndarray) -> str:
    order = [("xyz"[i], m) for i, m in enumerate(means) if not math.isnan(m)]
    order.sort(key=lambda p: p[1])
    return " < ".join(a for a, _ in order) if order else "n/a"


def report(
    sweep_dir: str | os.PathLike[str],
    *,
    threshold: float = 0.9,
    band: str = "ci",
    trajectories: bool = True,
    episodes: int = 10,
    margin: float = 0.05,
    tolerance: float = 0.02,
    vanilla: str = "vanilla",
    resamples: int = BOOTSTRAP,
    unfinished: bool = False,
    verbose: bool = True,
) -> Path:
    """Writes `DIR/report/` (see the module doc) and returns the path of `report.md`."""
    from . import trajectories as traj_mod

    sweep_dir = Path(sweep_dir)
    out = sweep_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    names, runs = load_runs(sweep_dir, unfinished=unfinished)
    if not runs:
        raise FileNotFoundError(f"no runs with evaluations under {sweep_dir / 'runs'}")
    meta = json.loads((sweep_dir / "sweep.json").read_text()) if (sweep_dir / "sweep.json").exists() else {}
    env = str(meta.get("env") or runs[0].record.get("env") or "?")
    algo = str(meta.get("algo") or runs[0].record.get("algo") or "?")

    rows = convergence_table(names, runs, threshold=threshold, vanilla=vanilla, resamples=resamples)
    _write_table(rows, out, threshold)
    plot_learning_curves(names, runs, out / "learning_curves.png", env=env, threshold=threshold, band=band, resamples=resamples)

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
            plot_trajectories_3d(names, recorded, out / "trajectories_3d.png", env=env)
            plot_axis_frames(names, recorded, out / "axis_reach_frames.png", env=env, tolerance=tolerance)
            with (out / "axis_reach_frames.csv").open("w", newline="") as f:
                w = csv.writer(f, lineterminator="\n")
                w.writerow(["reward", "seed_index", "episode", "frame_x", "frame_y", "frame_z", "success"])
                for name, ts in recorded.items():
                    for i, t in enumerate(ts):
                        for e, fr in enumerate(t.reach_frames(tolerance)):
                            w.writerow([name, i, e, *("" if math.isnan(v) else int(v) for v in fr), int(t.success[e])])

    md = [f"# {env}: reward study ({algo.upper()}{'+HER' if runs[0].record.get('her', True) else ''})", ""]
    seeds = sorted({r.seed for r in runs})
    md += [
        f"Rewards: {', '.join(f'`{n}`' for n in names)}; seeds: {', '.join(map(str, seeds))}; "
        f"{len(runs)} runs, budget {max(r.budget for r in runs):,} timesteps "
        f"({max(r.budget for r in runs) / EPOCH_STEPS:.2f} paper epochs of {EPOCH_STEPS:,} steps).",
        "",
        "## Learning curves",
        "",
        "![learning curves](learning_curves.png)",
        "",
        "## Convergence",
        "",
        _table_md(rows, threshold),
        "",
        f"A run converges at the first evaluation from which its success rate stays at or above {threshold:g}. "
        "`>=`: some seeds never converged and count with their full budget, so the mean is a lower bound "
        "(and a ratio to vanilla is a bound too; `n/a` when neither converged). "
        "Success AUC: the area under the success curve as a fraction of the budget (1 = solved from the first "
        "evaluation), more sensitive than the convergence time when rewards converge within an evaluation "
        "interval of each other. Intervals: 95% percentile bootstrap over seeds. Wall-clock seconds are per "
        "run, on the machine the sweep ran on (they include waiting for other processes on shared cores). "
        "Also in `convergence.csv` / `convergence.json`.",
        "",
    ]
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
            f"| reward | mean frame x | mean frame y | mean frame z | order | episodes that succeed |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for name in names:
            if name not in recorded:
                continue
            m, _, reached = _frames_stats(recorded[name], tolerance)
            succ = np.concatenate([t.success for t in recorded[name]])
            md.append(
                f"| {name} | " + " | ".join(f"{_fmt(v, 1)}" + ("" if f == 1 else f" ({f:.0%} reach)") for v, f in zip(m, reached))
                + f" | {_axis_order(m)} | {succ.mean():.0%} |"
            )
        md.append("")
        if skipped:
            md += [f"No model for: {', '.join(skipped)}.", ""]
    (out / "report.md").write_text("\n".join(md))
    if verbose:
        print(f"report: {out / 'report.md'}")
    return out / "report.md"


def build_parser(prog: str = "rewardc report") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Learning curves, convergence table and trajectory plots of a sweep.")
    p.add_argument("dir", help="the sweep directory (`rewardc sweep --out DIR`)")
    p.add_argument("--threshold", type=float, default=0.9, help="success rate to reach and keep (default: %(default)s)")
    p.add_argument("--band", choices=("ci", "minmax"), default="ci", help="spread of the curves (default: %(default)s)")
    p.add_argument("--no-trajectories", dest="trajectories", action="store_false", help="skip the trajectory figures")
    p.add_argument("--episodes", type=int, default=10, help="far-goal episodes per policy (default: %(default)s)")
    p.add_argument("--margin", type=float, default=0.05, help="min |goal - grip| per axis, m (default: %(default)s)")
    p.add_argument("--tolerance", type=float, default=0.02, help="a coordinate is reached within this, m (default: %(default)s)")
    p.add_argument("--vanilla", default="vanilla", help="the reward ratios are taken against (default: %(default)s)")
    p.add_argument("--resamples", type=int, default=BOOTSTRAP, help="bootstrap resamples (default: %(default)s)")
    p.add_argument("--include-unfinished", dest="unfinished", action="store_true",
                   help="also show runs that have not finished (their curves stop early)")
    p.add_argument("-q", "--quiet", action="store_true")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """`rewardc report DIR`; `argv` excludes the program and subcommand names."""
    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        report(
            args.dir, threshold=args.threshold, band=args.band, trajectories=args.trajectories,
            episodes=args.episodes, margin=args.margin, tolerance=args.tolerance, vanilla=args.vanilla,
            resamples=args.resamples, unfinished=args.unfinished, verbose=not args.quiet,
        )
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
