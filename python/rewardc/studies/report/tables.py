"""The report's tables (`convergence.csv`, `runs.csv`) and the Markdown pieces of `report.md`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .runs import Run
from .statistics import RewardStats

__all__ = ["axis_order", "conclusions_md", "fmt", "paired_power", "provenance_md", "table_md", "tables"]


def fmt(x: float | None, digits: int = 0) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if math.isinf(x):
        return "inf"
    return f"{x:,.{digits}f}"


def _ci(ci: tuple[float, float] | None, digits: int) -> str:
    return "n/a" if ci is None else f"{fmt(ci[0], digits)} to {fmt(ci[1], digits)}"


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
                "paired_diff_auc_t_low": None if r.t_paired_diff_auc is None else r.t_paired_diff_auc[0],
                "paired_diff_auc_t_high": None if r.t_paired_diff_auc is None else r.t_paired_diff_auc[1],
                "paired_diff_steps": r.paired_diff_steps,
                "paired_diff_steps_low": None if r.ci_paired_diff_steps is None else r.ci_paired_diff_steps[0],
                "paired_diff_steps_high": None if r.ci_paired_diff_steps is None else r.ci_paired_diff_steps[1],
                "paired_diff_steps_t_low": None if r.t_paired_diff_steps is None else r.t_paired_diff_steps[0],
                "paired_diff_steps_t_high": None if r.t_paired_diff_steps is None else r.t_paired_diff_steps[1],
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


def table_md(rows: Sequence[RewardStats], *, threshold: float, hold: int, baseline: str) -> str:
    out = [
        f"| reward | runs holding {threshold:g} for {hold} evals | steps to converge, per seed (≥: censored) | "
        f"IQM success AUC (95% CI) | IQM convergence score (95% CI) | P(> {baseline}) on AUC (95% CI) | "
        f"paired by seed vs {baseline}: AUC wins/ties/losses, mean Δ AUC (95% t-interval; bootstrap) | "
        "mean Δ steps (95% t-interval; bootstrap) | final success |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        poi = "n/a" if r.poi_auc is None else f"{r.poi_auc:.2f} ({_ci(r.ci_poi_auc, 2)})"
        if r.paired_wins is None:
            paired, dsteps = "n/a", "n/a"
        else:
            w, t, lo = r.paired_wins
            paired = (
                f"{w}/{t}/{lo}, {r.paired_diff_auc:+.3f} "
                f"({_ci(r.t_paired_diff_auc, 3)}; {_ci(r.ci_paired_diff_auc, 3)})"
            )
            dsteps = (
                f"{r.paired_diff_steps:+,.0f} ({_ci(r.t_paired_diff_steps, 0)}; {_ci(r.ci_paired_diff_steps, 0)})"
                if r.paired_diff_steps is not None
                else f"n/a ({r.paired_censored} pair(s) censored)"
            )
        out.append(
            f"| {r.reward} | {r.converged}/{len(r.seeds)} | {_steps_cell(r)} | {r.iqm_auc:.3f} ({_ci(r.ci_iqm_auc, 3)}) | "
            f"{r.iqm_score:.3f} ({_ci(r.ci_iqm_score, 3)}) | {poi} | {paired} | {dsteps} | "
            f"{np.mean(r.final_success):.2f} |"
        )
    return "\n".join(out)


def _verdict(diff: float | None, ci: tuple[float, float] | None, lower: str, higher: str) -> str:
    """What a paired difference's interval says: `higher`, `lower`, or not detectable."""
    if diff is None or ci is None or math.isnan(ci[0]) or math.isnan(ci[1]):
        return "no interval (fewer than 2 paired seeds)"
    if ci[0] > 0:
        return higher
    if ci[1] < 0:
        return lower
    return "not detectable with this setup (the interval includes 0)"


def conclusions_md(rows: Sequence[RewardStats], *, baseline: str) -> list[str]:
    """One line per reward: what its paired differences to `baseline` show, read from their t-intervals."""
    lines = []
    for r in rows:
        if r.paired_wins is None:
            continue
        auc = _verdict(
            r.paired_diff_auc,
            r.t_paired_diff_auc,
            f"lower success AUC than {baseline}",
            f"higher success AUC than {baseline}",
        )
        line = f"- `{r.reward}`: Δ AUC {r.paired_diff_auc:+.3f}, t-interval {_ci(r.t_paired_diff_auc, 3)}: {auc}"
        if r.paired_diff_steps is None:
            line += f"; Δ steps: none ({r.paired_censored} pair(s) censored)."
        else:
            steps = _verdict(
                r.paired_diff_steps,
                r.t_paired_diff_steps,
                f"converges sooner than {baseline}",
                f"converges later than {baseline}",
            )
            line += f"; Δ steps {r.paired_diff_steps:+,.0f}, t-interval {_ci(r.t_paired_diff_steps, 0)}: {steps}."
        lines.append(line)
    return lines


def axis_order(means: np.ndarray) -> str:
    order = [("xyz"[i], m) for i, m in enumerate(means) if not math.isnan(m)]
    order.sort(key=lambda p: p[1])
    return " < ".join(a for a, _ in order) if order else "n/a"


def paired_power(seeds: int) -> str:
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


def provenance_md(runs: Sequence[Run]) -> list[str]:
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
