"""`rewardc report DIR`: learning curves, convergence, rliable aggregates and trajectory plots for a sweep.

    rewardc report studies/fetchreach-v4-ddpg [--threshold 0.9] [--hold 3] [--allow-mixed]

Reads a `rewardc sweep` directory (`DIR/runs/REWARD/seed_S/{run.json,evaluations.csv}`,
`model.zip` or `trajectories.npz` for the trajectories) and, if there is one,
its study file `DIR/study.toml` (threshold, hold, baseline reward and the
study's own prose, `[report] text`), and writes `DIR/report/`:

| file | what |
| --- | --- |
| `learning_curves.png` | evaluation success rate, mean over seeds with a 95 % bootstrap band, against timesteps and, for a learner with one, baselines' epochs |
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
the mean paired difference with two 95 % intervals: Student's t-interval
over the per-seed differences and the percentile bootstrap). Over a handful
of seeds the bootstrap is too narrow, so the report's conclusions on a
paired difference rest on the t-interval, and it says so. With 5 seeds, no
two-sided paired test can reach p < 0.05 (5 of 5 wins has p = 0.0625 by a
sign test): an interval that excludes 0 is the strongest statement the
data allow, and one that includes it means "not detectable with this setup".
Every bootstrap is seeded, so a report recomputed from the same files
prints the same intervals.

Epochs. For a DDPG+HER learner that trains in cycles of episodes, the
learning curves are also drawn against OpenAI baselines' epochs of that
learner, derived from each run's `run.json` (`rewardc.studies.epochs`:
FetchReach with 2 episodes a cycle, 10 x 2 x 50 = 1,000 steps); a learner
without such epochs (SAC) gets the timestep axis only.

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
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..epochs import Epoch, StudyEpoch, baselines_epoch
from ..records import RecordError, SweepRecord, read_record
from .figures import (
    plot_aggregates,
    plot_axis_frames,
    plot_learning_curves,
    plot_performance_profile,
    plot_probability_of_improvement,
    plot_trajectories_3d,
)
from .runs import MixedRunsError, Run, check_consistency, load_runs
from .statistics import HOLD, RESAMPLES, RewardStats, aggregate, axis_frame_stats, steps_to_converge, success_auc
from .tables import axis_order, conclusions_md, fmt, paired_power, provenance_md, table_md, tables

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


def _study(sweep_dir: Path) -> Any:
    from ..study import STUDY_FILE, Study

    path = sweep_dir / STUDY_FILE
    if path.exists():
        return Study.load(path, check_rewards=False)
    # A sweep run with `--study FILE --out DIR` elsewhere: the study file sweep.json names.
    if (sweep_dir / "sweep.json").exists():
        recorded = (read_record(sweep_dir / "sweep.json", SweepRecord).study or {}).get("file")
        if recorded and Path(recorded).exists():
            return Study.load(recorded, check_rewards=False)
    return None


def _epoch_note(budget: int, epoch: Epoch | None, *, mixed: bool) -> str:
    if epoch is not None:
        return f" ({budget / epoch.steps:.2f} baselines epochs of {epoch.describe()})"
    if mixed:
        return " (no epoch axis: the runs' learners have different baselines epochs)"
    return " (no epoch axis: the learner does not train in baselines' cycles of episodes)"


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
    from .. import trajectories as traj_mod

    sweep_dir = Path(sweep_dir)
    study = _study(sweep_dir)
    if threshold is None:
        threshold = study.evaluation.threshold if study else 0.9
    if hold is None:
        hold = study.evaluation.hold if study else HOLD
    baseline = vanilla or (study.baseline if study else "vanilla")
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

    # The epoch axis: the study file's epoch if it sets one, else one baselines epoch for every run
    # (the learners' cycles are recorded per run).
    epochs = {baselines_epoch(r.record) for r in runs}
    epoch: Epoch | None = next(iter(epochs)) if len(epochs) == 1 else None
    if study and study.report.epoch_steps:
        epoch = StudyEpoch(study.report.epoch_steps)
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
        epoch=epoch,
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
        f"budget {budget:,} timesteps{_epoch_note(budget, epoch, mixed=epoch is None and len(epochs) > 1)}; "
        f"evaluation every {freq} steps on {episodes_per_eval} episodes (deterministic policy).",
        "",
        *provenance_md(runs),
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
        table_md(rows, threshold=threshold, hold=hold, baseline=baseline),
        "",
        f"A run converges at the first evaluation from which its success rate stays at or above {threshold:g} for "
        f"{hold} consecutive evaluations; a run that never does is censored at its budget (≥). Success AUC: the "
        "area under the success curve as a fraction of the evaluated span. Convergence score: 1 - steps / budget "
        "(0 when censored). IQM: interquartile mean over runs; intervals: 95% percentile stratified bootstrap "
        f"({resamples:,} resamples, rliable, seeded). P(> {baseline}): rliable's probability of improvement "
        f"(every run against every run). Paired by seed: every reward's seed S shares the network initialization, "
        f"the first actions and the evaluation goals with {baseline}'s seed S; Δ = reward - {baseline} per seed, "
        "averaged, with two 95% intervals over seeds: Student's t-interval (first) and the percentile bootstrap "
        "(second). Over this few seeds the bootstrap is too narrow; **the conclusions below rest on the "
        f"t-interval**. {paired_power(len(seeds))} Also in `convergence.csv` and `runs.csv`.",
        "",
    ]
    conclusions = conclusions_md(rows, baseline=baseline)
    if conclusions:
        md += [f"Paired by seed against {baseline}, read from the 95% t-intervals:", "", *conclusions, ""]
    md += [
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
            f"{margin * 100:g} cm from the gripper's start on x, y and z (`rewardc.studies.trajectories.far_goal_reset`).",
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
            m, _, reached = axis_frame_stats(recorded[name], tolerance)
            succ = np.concatenate([t.success for t in recorded[name]])
            md.append(
                f"| {name} | "
                + " | ".join(
                    f"{fmt(v, 1)}" + ("" if f == 1 else f" ({f:.0%} reach)") for v, f in zip(m, reached, strict=True)
                )
                + f" | {axis_order(m)} | {succ.mean():.0%} |"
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
    from ..study import StudyError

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
