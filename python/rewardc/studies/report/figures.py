"""The report's figures (matplotlib, imported when the first one is drawn)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..epochs import Epoch
from .runs import Run
from .statistics import RewardStats, axis_frame_stats, learning_curve, rliable, seeded_bootstrap

__all__ = [
    "plot_aggregates",
    "plot_axis_frames",
    "plot_learning_curves",
    "plot_performance_profile",
    "plot_probability_of_improvement",
    "plot_trajectories_3d",
]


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
    epoch: Epoch | None = None,
    paper_epochs: Mapping[str, float] | None = None,
) -> None:
    """Success against timesteps, and against baselines' epochs of the runs' learner if it has them (`epoch`)."""
    plt = _plt()
    colors = _colors(names)
    panels: list[tuple[float, str, str]] = [(1.0, "environment timesteps", "against timesteps")]
    if epoch is not None:
        panels.append((1.0 / epoch.steps, f"baselines epochs (1 epoch = {epoch.describe()})", "against epochs"))
    width = 6.5 * len(panels) if len(panels) > 1 else 7.5
    fig, axes = plt.subplots(1, len(panels), figsize=(width, 5), sharey=True, squeeze=False)
    band_label = "min-max over seeds" if band == "minmax" else "95% bootstrap CI over seeds"
    for ax, (scale, xlabel, title) in zip(axes[0], panels, strict=True):
        for name in names:
            rs = [r for r in runs if r.reward == name]
            t, mean, lo, hi = learning_curve(rs, resamples, band)
            if not len(t):
                continue
            ax.plot(t * scale, mean, _style(name), color=colors[name], lw=2, label=f"{name} (n={len(rs)})")
            ax.fill_between(t * scale, lo, hi, color=colors[name], alpha=0.15, lw=0)
        ax.axhline(threshold, color="black", lw=0.8, ls="-.", label=f"threshold {threshold:g}")
        ax.set_xlabel(xlabel)
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
        ax.set_title(title)
    axes[0][0].set_ylabel("evaluation success rate (fraction of episodes)")
    if paper_epochs and epoch is not None:
        xmax = axes[0][1].get_xlim()[1]
        for name, epochs in paper_epochs.items():
            if epochs <= xmax and name in colors:
                axes[0][1].axvline(epochs, color=colors[name], lw=1, ls=":")
    handles, labels = axes[0][0].get_legend_handles_labels()
    columns = min(5 if epoch is not None else 3, len(labels))
    rows = math.ceil(len(labels) / max(columns, 1))
    fig.legend(handles, labels, loc="lower center", ncol=columns, frameon=False, bbox_to_anchor=(0.5, -0.01))
    sep = " " if len(panels) > 1 else "\n"
    fig.suptitle(f"{env}: evaluation success (deterministic policy),{sep}mean and {band_label}")
    fig.tight_layout(rect=(0, 0.04 + 0.05 * rows, 1, 0.95 if len(panels) > 1 else 0.92))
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
            m, ci, reached = axis_frame_stats(trajectories[name], tolerance)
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
    _, _, plot_utils = rliable()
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
    library, _, plot_utils = rliable()
    names = [r.reward for r in rows]
    scores = {r.reward: np.asarray(r.auc)[:, None] for r in rows}
    taus = np.linspace(0.0, 1.0, 101)
    with seeded_bootstrap():  # rliable draws the profile's bootstrap from numpy's global generator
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
    _, _, plot_utils = rliable()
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
