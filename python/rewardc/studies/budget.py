"""Planning a study's budget from probe runs: enough timesteps that the slowest reward can show it converged.

    python -m rewardc.studies.budget --study studies/NAME/study.toml PROBE_RUN_DIR...

A probe is a short run of each reward (one seed) before the study. A run converges at the first
evaluation from which its success rate holds the threshold for `hold` consecutive evaluations
(`rewardc report`'s definition), so a budget that ends exactly when the slowest probe's hold
completes leaves any slower seed censored. The plan leaves at least `SPARE` (3) evaluations after
the slowest reward's probe convergence, and never fewer than `hold`, so that the hold completes
before the last evaluation:

    timesteps = ceil(slowest / freq) * freq + max(SPARE, hold) * freq

(the slowest probe's convergence moved onto the study's evaluation grid, then the evaluations
after it). A probe that never holds the threshold gives no plan: run it longer.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .records import RecordError, RunRecord, evaluations_frame, read_record
from .report.statistics import HOLD, steps_to_converge

__all__ = ["SPARE", "BudgetError", "BudgetPlan", "main", "plan_budget", "probe_convergence"]

#: Evaluations the budget leaves after the slowest reward's probe convergence.
SPARE = 3


class BudgetError(ValueError):
    """Probes that cannot give a budget (one never held the threshold, or there are none)."""


@dataclass(frozen=True)
class BudgetPlan:
    """The smallest budget on the evaluation grid that leaves `spare` evaluations after the slowest probe's convergence."""

    #: per reward: the timestep at which its probe converged
    probes: dict[str, float]
    freq: int
    hold: int
    spare: int

    @property
    def slowest(self) -> str:
        return max(self.probes, key=lambda name: self.probes[name])

    @property
    def converged_at(self) -> int:
        """The slowest probe's convergence, on the study's evaluation grid (the first evaluation at or after it)."""
        return math.ceil(self.probes[self.slowest] / self.freq) * self.freq

    @property
    def timesteps(self) -> int:
        return self.converged_at + max(self.spare, self.hold) * self.freq

    def check(self, timesteps: int) -> str | None:
        """Why `timesteps` is too small a budget for these probes, or None if it is enough."""
        if timesteps >= self.timesteps:
            return None
        after = max(0, (timesteps - self.converged_at) // self.freq)
        return (
            f"a budget of {timesteps:,} steps leaves {after} evaluation(s) after `{self.slowest}`'s probe "
            f"convergence at {self.converged_at:,} steps (every {self.freq:,} steps); at least "
            f"{max(self.spare, self.hold)} need {self.timesteps:,} steps"
        )


def plan_budget(probes: Mapping[str, float], *, freq: int, hold: int = HOLD, spare: int = SPARE) -> BudgetPlan:
    """The plan for probes that converged at `probes[reward]` timesteps, for a study evaluating every `freq` steps."""
    if freq <= 0:
        raise BudgetError("a budget plan needs evaluations: `freq` must be positive")
    if not probes:
        raise BudgetError("no probes to plan from")
    never = sorted(name for name, steps in probes.items() if math.isinf(steps) or math.isnan(steps))
    if never:
        raise BudgetError(
            f"the probe of {', '.join(f'`{n}`' for n in never)} never held the threshold for {hold} evaluations: "
            "run it longer before planning the budget"
        )
    return BudgetPlan(dict(probes), freq=freq, hold=hold, spare=spare)


def probe_convergence(run_dir: str | os.PathLike[str], *, threshold: float, hold: int = HOLD) -> tuple[str, float]:
    """A probe run's reward and the timestep at which it converged (inf if it never held the threshold)."""
    run_dir = Path(run_dir)
    frame = evaluations_frame(run_dir / "evaluations.csv")
    record = read_record(run_dir / "run.json", RunRecord) if (run_dir / "run.json").exists() else RunRecord()
    name = record.reward.name or run_dir.parent.name
    return name, steps_to_converge(frame["timesteps"], frame["success_rate"], threshold, hold)


def main(argv: Sequence[str] | None = None) -> int:
    """Prints the plan of the probe runs given; exit status 1 if the study's budget is smaller."""
    from .study import Study, StudyError

    p = argparse.ArgumentParser(prog="python -m rewardc.studies.budget", description=__doc__.split("\n")[0])
    p.add_argument("probes", nargs="+", help="probe run directories (`rewardc train --out DIR`), one per reward")
    p.add_argument("--study", help="the study file: its evaluation grid, threshold and hold, and the budget to check")
    p.add_argument("--freq", type=int, help="evaluate every N steps (default: the study's)")
    p.add_argument("--threshold", type=float, help="success rate to hold (default: the study's, else 0.9)")
    p.add_argument("--hold", type=int, help=f"evaluations to hold it (default: the study's, else {HOLD})")
    args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        study = Study.load(args.study, check_rewards=False) if args.study else None
        freq = args.freq or (study.evaluation.freq if study else None)
        if not freq:
            raise BudgetError("give --freq or --study")
        threshold = args.threshold if args.threshold is not None else (study.evaluation.threshold if study else 0.9)
        hold = args.hold or (study.evaluation.hold if study else HOLD)
        probes: dict[str, float] = {}
        for d in args.probes:
            name, steps = probe_convergence(d, threshold=threshold, hold=hold)
            probes[name] = max(steps, probes.get(name, 0.0))
        for name, steps in probes.items():
            print(f"{name}: converged at {'never' if math.isinf(steps) else f'{steps:,.0f}'} steps")
        plan = plan_budget(probes, freq=freq, hold=hold)
    except (BudgetError, RecordError, StudyError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(
        f"budget: at least {plan.timesteps:,} steps ({max(plan.spare, plan.hold)} evaluations every {freq:,} "
        f"steps after `{plan.slowest}`'s convergence at {plan.converged_at:,})"
    )
    if study is not None:
        problem = plan.check(study.timesteps)
        if problem:
            print(f"{study.path}: {problem}", file=sys.stderr)
            return 1
        print(f"{study.path}: {study.timesteps:,} steps is enough")
    return 0


if __name__ == "__main__":
    sys.exit(main())
