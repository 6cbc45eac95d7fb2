"""The study machinery's files: each one's schema, its writer and its reader, in one place.

| file | schema | written by | write / read |
| --- | --- | --- | --- |
| `runs/REWARD/seed_S/run.json` | `RunRecord` | `rewardc train` | `write_run` / `read_run`, `read_record` |
| `runs/REWARD/seed_S/evaluations.csv` | `EVALUATION_COLUMNS` | `rewardc train` | `write_evaluations` / `read_evaluations` (rows), `evaluations_frame` (a `pandas.DataFrame`) |
| `sweep.json` | `SweepRecord` | `rewardc sweep` | `write_sweep` / `read_sweep`, `read_record` |
| `summary.json`, `summary.csv` | `SweepSummary` (rows: `SummaryRow`), `SUMMARY_COLUMNS` | `rewardc sweep` | `write_summary` / `read_record` |

The writers take the plain data the tools build and pass it through the
model it is read with, so a key of the wrong type fails when it is written,
not when a report reads it. The models accept the keys they do not name
(`extra="allow"`), so records written by older versions still load; the
keys they name are checked. A file that is not valid JSON, or whose named
keys have the wrong type, is a `RecordError` naming the file (`read_record`,
what reports use); the tools that continue a run or a sweep read with
`read_run` and `read_sweep`, for which a damaged file is a `RunFileError`
with help on restoring it.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from . import runfiles
from .runfiles import RunFileError

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "EVALUATION_COLUMNS",
    "SUMMARY_COLUMNS",
    "GitState",
    "Provenance",
    "RecordError",
    "RewardRecord",
    "RunRecord",
    "SummaryRow",
    "SweepRecord",
    "SweepSummary",
    "evaluations_frame",
    "jsonable",
    "read_evaluations",
    "read_record",
    "read_run",
    "read_sweep",
    "write_evaluations",
    "write_run",
    "write_summary",
    "write_sweep",
]

#: The columns of `evaluations.csv`, in order.
EVALUATION_COLUMNS = ("timesteps", "success_rate", "mean_reward", "std_reward", "mean_ep_length", "wall_time")
#: The columns of `summary.csv` (and the keys of each run in `summary.json`).
SUMMARY_COLUMNS = (
    "reward",
    "seed",
    "status",
    "timesteps",
    "timesteps_done",
    "final_success",
    "best_success",
    "wall_time",
    "steps_per_second",
    "dir",
)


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
    """`run.json`. Runs written before provenance was recorded have `provenance` None.

    `rewardc train` writes it when the model is built, again once the wrappers are known, and when the
    run ends (`status` `finished`, `interrupted` or `failed`).
    """

    reward: RewardRecord = Field(default_factory=RewardRecord)
    env: str | None = None
    algo: str | None = None
    seed: int | None = None
    timesteps: int | None = None
    her: bool | None = None
    hyperparams: dict[str, Any] = Field(default_factory=dict)
    #: where each hyperparameter came from (the zoo, a file, `--hp`)
    hyperparam_sources: dict[str, str] = Field(default_factory=dict)
    norm_reward: bool | None = None
    normalization: Normalization | None = None
    evaluation: dict[str, Any] = Field(default_factory=dict)
    checkpoint_freq: int | None = None
    versions: dict[str, str] = Field(default_factory=dict)
    command: list[str] = Field(default_factory=list)
    provenance: Provenance | None = None
    started: str | None = None
    #: when each `--resume` started, and from which checkpoint
    resumed: list[str] = Field(default_factory=list)
    resumed_from: list[dict[str, Any]] = Field(default_factory=list)
    model_kwargs: dict[str, Any] | None = None
    #: the training and evaluation wrapper chains, outermost first
    wrappers: dict[str, list[str]] = Field(default_factory=dict)
    status: str | None = None
    finished: str | None = None
    timesteps_done: int | None = None
    wall_time: float | None = None
    #: the last row of `evaluations.csv`
    final_evaluation: dict[str, Any] | None = None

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

    format: int | None = None
    env: str | None = None
    algo: str | None = None
    timesteps: int | None = None
    seeds: list[int] = Field(default_factory=list)
    eval_freq: int | None = None
    eval_episodes: int | None = None
    checkpoint_freq: int | None = None
    #: the sweep's copy of `--hyperparams`, and its `--hp` overrides
    hyperparams: str | None = None
    hp: list[str] = Field(default_factory=list)
    norm_reward: bool | None = None
    rewards: dict[str, SweepReward] = Field(default_factory=dict)
    order: list[str] = Field(default_factory=list)
    created: str | None = None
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
    skipped: bool | None = None
    exit_code: int | None = None
    #: the run's `train.log`, for a run that failed
    log: str | None = None
    error: str | None = None


class SweepSummary(_Record):
    """`summary.json`."""

    sweep: dict[str, Any] = Field(default_factory=dict)
    rewards: list[str] = Field(default_factory=list)
    counts: dict[str, int] = Field(default_factory=dict)
    updated: str | None = None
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


def jsonable(value: Any) -> Any:
    """`value` as JSON data: numpy scalars and arrays as numbers and lists, anything else unknown as its repr."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)


def _write(path: str | os.PathLike[str], model: type[M], data: Mapping[str, Any] | M) -> M:
    """Writes `data` as `model` (checked: a key of the wrong type is a `ValidationError` here) atomically.

    Only the keys `data` holds are written, in the order it holds them, so that a file reads as the tool
    built it, and the model reads it back as the same record.
    """
    plain = jsonable(data.model_dump(exclude_unset=True) if isinstance(data, BaseModel) else data)
    record = model.model_validate(plain)
    checked = jsonable(record.model_dump(exclude_unset=True))
    runfiles.write_json(path, {key: checked[key] for key in plain})
    return record


def write_run(path: str | os.PathLike[str], record: Mapping[str, Any] | RunRecord) -> RunRecord:
    """Writes `run.json` (see `RunRecord`) atomically."""
    return _write(path, RunRecord, record)


def read_run(path: str | os.PathLike[str]) -> RunRecord:
    """`run.json` for a tool that continues the run: a damaged file is a `RunFileError`, with help."""
    return _read_resumable(path, RunRecord, "the run's record")


def write_sweep(path: str | os.PathLike[str], record: Mapping[str, Any] | SweepRecord) -> SweepRecord:
    """Writes `sweep.json` (see `SweepRecord`) atomically."""
    return _write(path, SweepRecord, record)


def read_sweep(path: str | os.PathLike[str]) -> SweepRecord:
    """`sweep.json` for a tool that extends the sweep: a damaged file is a `RunFileError`, with help."""
    return _read_resumable(path, SweepRecord, "the sweep's record")


def _read_resumable(path: str | os.PathLike[str], model: type[M], what: str) -> M:
    data = runfiles.read_json(path, what)
    try:
        return model.model_validate(data)
    except ValidationError as e:
        problems = "; ".join(f"`{'.'.join(map(str, err['loc']))}`: {err['msg']}" for err in e.errors())
        raise RunFileError(
            Path(path), f"is not a {model.__name__} ({problems}): it is corrupt", f"{what} is damaged"
        ) from None


def write_summary(directory: str | os.PathLike[str], summary: Mapping[str, Any] | SweepSummary) -> SweepSummary:
    """Writes `summary.json` (see `SweepSummary`) and `summary.csv` (one row per run, `SUMMARY_COLUMNS`) atomically."""
    directory = Path(directory)
    record = _write(directory / "summary.json", SweepSummary, summary)
    runs = [row.model_dump(exclude_unset=True) for row in record.runs]
    with runfiles.atomic_path(directory / "summary.csv") as tmp, tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=SUMMARY_COLUMNS, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        writer.writerows(runs)
    return record


def write_evaluations(path: str | os.PathLike[str], rows: Sequence[Mapping[str, float]]) -> None:
    """Writes `evaluations.csv` (the `EVALUATION_COLUMNS` of each row) atomically: a kill never leaves half a row."""
    with runfiles.atomic_path(path) as tmp, tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=EVALUATION_COLUMNS, lineterminator="\n", extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def read_evaluations(path: str | os.PathLike[str]) -> list[dict[str, float]]:
    """The rows of `evaluations.csv` in file order, `timesteps` an int; [] when there is no file.

    A row that does not parse (cut short by a kill) is skipped. A file without the `timesteps` and
    `success_rate` columns is a `RecordError`.
    """
    path = Path(path)
    if not path.exists():
        return []
    rows: list[dict[str, float]] = []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = {"timesteps", "success_rate"} - set(reader.fieldnames or ())
        if missing:
            raise RecordError(f"`{path}` has no column {', '.join(sorted(missing))}")
        for row in reader:
            try:
                rows.append({k: int(float(v)) if k == "timesteps" else float(v) for k, v in row.items()})
            except (TypeError, ValueError):
                continue
    return rows


def evaluations_frame(path: str | os.PathLike[str]) -> pd.DataFrame:
    """`evaluations.csv` as a DataFrame sorted by timesteps, the rows with a success rate (see `read_evaluations`)."""
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise RecordError(f"cannot read `{path}`: no such file")
    rows = read_evaluations(path)
    with path.open(newline="") as f:
        columns = next(csv.reader(f), [])
    frame = pd.DataFrame(rows, columns=columns).dropna(subset=["timesteps", "success_rate"])
    return frame.sort_values("timesteps", kind="stable").reset_index(drop=True)
