"""A sweep's runs as the report reads them: `load_runs`, and `check_consistency` of what they ran."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..records import RunRecord, SweepRecord, evaluations_frame, read_record

__all__ = ["MixedRunsError", "Run", "check_consistency", "load_runs"]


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
        frame = evaluations_frame(path)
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
