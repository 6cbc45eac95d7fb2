"""Study files: one committed file that says everything a reward study runs and reports.

    rewardc sweep --study studies/fetchreach-v4-ddpg/study.toml     # runs it (into that directory)
    rewardc report studies/fetchreach-v4-ddpg                       # reads DIR/study.toml too

A study file is TOML (`studies/NAME/study.toml`):

```toml
name = "fetchreach-v4-ddpg"
title = "FetchReach-v4, DDPG+HER"
env = "FetchReach-v4"
algo = "ddpg"
rewards = ["../../rewards/paper/vanilla.reward", "../../rewards/paper/axes_priority.reward"]
baseline = "vanilla"          # the reward the others are compared with
seeds = [0, 1, 2, 3, 4]
timesteps = 10000
norm_reward = false           # reward normalization (off: it rescales the reward studied)
params = ["gamma=0.98"]       # reward param overrides, for each reward that declares the param

[evaluation]
freq = 250                    # evaluate every N steps (and at 0 and at the end)
episodes = 50                 # episodes per evaluation
threshold = 0.9               # success rate that counts as solved
hold = 3                      # ... for this many consecutive evaluations

[budget]                      # what the study costs, measured before it ran
steps_per_second = 40.0
jobs = 1
estimate_minutes = 80
measured = "how and where steps_per_second was measured"

[hyperparameters]             # SB3 keys over the zoo defaults (as --hyperparams FILE.yaml)
batch_size = 256

[report]
text = "report.md"            # prose for the report (a file next to this one), optional
```

The report's epoch axis is not set here: it is derived from the learner each run recorded
(`rewardc.studies.epochs`), and left out for a learner that has no baselines epoch (SAC).

Paths are relative to the study file. `Study.load` checks the file
(unknown keys are errors, so a typo does not silently fall back to a default).
"""

from __future__ import annotations

import hashlib
import os
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

__all__ = ["STUDY_FILE", "Budget", "Evaluation", "ReportSettings", "Study", "StudyError"]

STUDY_FILE = "study.toml"


class StudyError(ValueError):
    """A study file that cannot be read or does not describe a study."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Evaluation(_Strict):
    freq: int = Field(500, ge=0)
    episodes: int = Field(10, ge=1)
    threshold: float = Field(0.9, ge=0.0, le=1.0)
    hold: int = Field(3, ge=1)


class Budget(_Strict):
    steps_per_second: float | None = Field(None, gt=0)
    jobs: int = Field(1, ge=1)
    estimate_minutes: float | None = Field(None, gt=0)
    measured: str = ""


class ReportSettings(_Strict):
    text: str | None = None
    #: the paper's epochs to convergence by reward, if the study compares with it (drawn on the
    #: epoch axis, which only a learner with a baselines epoch has)
    paper_epochs: dict[str, float] = Field(default_factory=dict)
    #: the steps of one epoch on that axis, when the runs' recorded learner does not give it (the
    #: paper's MPI workers are not recorded); unset, the epoch is derived from each run's learner
    epoch_steps: int | None = Field(None, gt=0)


class Study(_Strict):
    name: str
    title: str = ""
    env: str
    algo: Literal["sac", "td3", "ddpg", "tqc"]
    rewards: list[str] = Field(min_length=1)
    baseline: str = "vanilla"
    seeds: list[int] = Field(min_length=1)
    timesteps: int = Field(gt=0)
    norm_reward: bool = False
    her: bool | None = None
    params: list[str] = Field(default_factory=list)
    checkpoint_freq: int | None = Field(None, ge=0)
    evaluation: Evaluation = Field(default_factory=Evaluation)
    budget: Budget = Field(default_factory=Budget)
    hyperparameters: dict[str, Any] = Field(default_factory=dict)
    report: ReportSettings = Field(default_factory=ReportSettings)
    #: the file this study was read from (not in the file)
    path: Path | None = Field(None, exclude=True)

    @model_validator(mode="after")
    def _distinct_seeds(self) -> Study:
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"`seeds` lists a seed twice: {self.seeds}")
        return self

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, check_rewards: bool = True) -> Study:
        """Reads and checks a study file (a directory means its `study.toml`).

        `check_rewards`: that the reward files exist (to run the study; a report reads the copies
        the sweep made, so it does not need them).
        """
        path = Path(path)
        if path.is_dir():
            path = path / STUDY_FILE
        try:
            data = tomllib.loads(path.read_text())
        except OSError as e:
            raise StudyError(f"cannot read study file {path}: {e.strerror or e}") from e
        except tomllib.TOMLDecodeError as e:
            raise StudyError(f"{path} is not valid TOML: {e}") from e
        try:
            study = cls.model_validate({**data, "path": path.resolve()})
        except ValidationError as e:
            problems = "; ".join(f"`{'.'.join(map(str, err['loc']))}`: {err['msg']}" for err in e.errors())
            raise StudyError(f"{path}: {problems}") from e
        for reward in study.reward_files() if check_rewards else ():
            if not reward.exists():
                raise StudyError(f"{path}: reward file `{reward}` does not exist")
        return study

    @property
    def dir(self) -> Path:
        """The study's directory (where its results go by default)."""
        return self.path.parent if self.path is not None else Path.cwd()

    def reward_files(self) -> list[Path]:
        return [(self.dir / r).resolve() for r in self.rewards]

    def text_file(self) -> Path | None:
        return (self.dir / self.report.text).resolve() if self.report.text else None

    def hyperparams_yaml(self) -> str:
        """The `[hyperparameters]` table as the YAML `--hyperparams` reads (stable text: sorted keys)."""
        import yaml

        return yaml.safe_dump(dict(self.hyperparameters), sort_keys=True)

    def sha256(self) -> str | None:
        if self.path is None or not self.path.exists():
            return None
        return hashlib.sha256(self.path.read_bytes()).hexdigest()[:16]

    def estimate_seconds(self) -> float | None:
        """Wall-clock estimate of the whole study from the measured steps/s (per run) and jobs."""
        sps = self.budget.steps_per_second
        if not sps:
            return None
        runs = len(self.rewards) * len(self.seeds)
        return runs * self.timesteps / sps / self.budget.jobs
