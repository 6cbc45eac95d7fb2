"""The study machinery's files as typed records, read in one place.

| file | record | written by |
| --- | --- | --- |
| `runs/REWARD/seed_S/run.json` | `RunRecord` | `rewardc train` |
| `runs/REWARD/seed_S/evaluations.csv` | a `pandas.DataFrame` (`read_evaluations`) | `rewardc train` |
| `sweep.json` | `SweepRecord` | `rewardc sweep` |
| `summary.json` | `SweepSummary` (rows: `SummaryRow`) | `rewardc sweep` |

The models accept the keys they do not name (`extra="allow"`), so records
written by older versions still load; the keys they name are checked.
A file that is not valid JSON, or whose named keys have the wrong type, is
a `RecordError` naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError

__all__ = [
    "EVALUATION_COLUMNS",
    "GitState",
    "Provenance",
    "RecordError",
    "RewardRecord",
    "RunRecord",
    "SummaryRow",
    "SweepRecord",
    "SweepSummary",
    "read_evaluations",
    "read_record",
]

EVALUATION_COLUMNS = ("timesteps", "success_rate", "mean_reward", "std_reward", "mean_ep_length", "wall_time")


class RecordError(ValueError):
    """A record file that cannot be read as what it should be."""


class _Record(BaseModel):
    model_config = ConfigDict(extra="allow")


class GitState(_Record):
    commit: str | None = None
    dirty: bool | None = None
    changed: list[str] = Field(default_factory=list)
    root: str | None = None


class Machine(_Record):
    cpu: str | None = None
    cpus: int | None = None
    platform: str | None = None
    hostname: str | None = None


class Provenance(_Record):
    git: GitState = Field(default_factory=GitState)
    versions: dict[str, str] = Field(default_factory=dict)
    command: list[str] = Field(default_factory=list)
    cwd: str | None = None
    machine: Machine = Field(default_factory=Machine)


class RewardRecord(_Record):
    name: str | None = None
    path: str | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    ir: Any = None


class Normalization(_Record):
    observations: bool = False
    reward: bool = False


class RunRecord(_Record):
    """`run.json`. Runs written before provenance was recorded have `provenance` None."""

    reward: RewardRecord = Field(default_factory=RewardRecord)
    env: str | None = None
    algo: str | None = None
    seed: int | None = None
    timesteps: int | None = None
    her: bool | None = None
    hyperparams: dict[str, Any] = Field(default_factory=dict)
    norm_reward: bool | None = None
    normalization: Normalization | None = None
    evaluation: dict[str, Any] = Field(default_factory=dict)
    status: str | None = None
    timesteps_done: int | None = None
    wall_time: float | None = None
    provenance: Provenance | None = None

    @property
    def commit(self) -> str | None:
        return self.provenance.git.commit if self.provenance else None

    @property
    def dirty(self) -> bool | None:
        return self.provenance.git.dirty if self.provenance else None

    @property
    def reward_normalized(self) -> bool | None:
        """Whether the training reward was normalized; None when the record does not say (old runs)."""
        if self.normalization is not None:
            return self.normalization.reward
        return self.norm_reward


class SweepReward(_Record):
    source: str | None = None
    file: str | None = None
    sha256: str | None = None
    params: list[str] = Field(default_factory=list)


class SweepRecord(_Record):
    """`sweep.json`."""

    env: str | None = None
    algo: str | None = None
    timesteps: int | None = None
    seeds: list[int] = Field(default_factory=list)
    eval_freq: int | None = None
    eval_episodes: int | None = None
    norm_reward: bool | None = None
    rewards: dict[str, SweepReward] = Field(default_factory=dict)
    order: list[str] = Field(default_factory=list)
    study: dict[str, Any] | None = None


class SummaryRow(_Record):
    reward: str
    seed: int
    status: str
    timesteps: int | None = None
    timesteps_done: int | None = None
    final_success: float | None = None
    best_success: float | None = None
    wall_time: float | None = None
    steps_per_second: float | None = None
    dir: str | None = None


class SweepSummary(_Record):
    """`summary.json`."""

    sweep: dict[str, Any] = Field(default_factory=dict)
    rewards: list[str] = Field(default_factory=list)
    counts: dict[str, int] = Field(default_factory=dict)
    runs: list[SummaryRow] = Field(default_factory=list)


M = TypeVar("M", bound=BaseModel)


def read_record(path: str | Path, model: type[M]) -> M:
    """Reads a JSON record file as `model`; a `RecordError` names the file and what is wrong."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as e:
        raise RecordError(f"cannot read `{path}`: {e.strerror or e}") from e
    except ValueError as e:
        raise RecordError(f"`{path}` is not valid JSON ({e}); rerun the step that writes it") from e
    try:
        return model.model_validate(data)
    except ValidationError as e:
        problems = "; ".join(f"`{'.'.join(map(str, err['loc']))}`: {err['msg']}" for err in e.errors())
        raise RecordError(f"`{path}` is not a {model.__name__}: {problems}") from e


def read_evaluations(path: str | Path) -> Any:
    """`evaluations.csv` as a DataFrame sorted by timesteps; rows cut short by a kill are dropped."""
    import pandas as pd

    frame = pd.read_csv(path)
    missing = {"timesteps", "success_rate"} - set(frame.columns)
    if missing:
        raise RecordError(f"`{path}` has no column {', '.join(sorted(missing))}")
    frame = frame.apply(pd.to_numeric, errors="coerce").dropna(subset=["timesteps", "success_rate"])
    return frame.sort_values("timesteps", kind="stable").reset_index(drop=True)
