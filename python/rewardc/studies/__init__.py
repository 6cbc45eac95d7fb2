"""What runs reward studies: `rewardc train`, `rewardc sweep` and `rewardc report`, and the files they share.

| module | what |
| --- | --- |
| `train` | one training run (Stable-Baselines3, HER) into a run directory |
| `sweep` | every reward x seed of a study, locally or on Ray, resumable |
| `report` | statistics (rliable), figures and the Markdown report of a sweep |
| `study` | study files (`study.toml`) |
| `budget` | a study's budget planned from probe runs (`python -m rewardc.studies.budget`) |
| `epochs` | OpenAI baselines' HER epoch of a run's learner, for the report's epoch axis |
| `records` | the schema, writer and reader of each file: `run.json`, `evaluations.csv`, `sweep.json`, `summary.*` |
| `checkpoint` | resumable checkpoints, the run lock, stopping on a signal |
| `runfiles` | atomic writes and checked reads of run files (`RunFileError`) |
| `hyperparams` | the zoo's hyperparameters and their overrides |
| `algos` | DDPG as the baselines run it |
| `trajectories` | far-goal evaluation episodes for the report's trajectory figures |

Installed with the `[train]` extra (`train`) or `[studies]` (all of it). The study tools import the
runtime (`rewardc`); nothing in the runtime imports them.
"""

from .checkpoint import TrainingInterrupted
from .runfiles import RunFileError

__all__ = ["RunFileError", "TrainingInterrupted"]
