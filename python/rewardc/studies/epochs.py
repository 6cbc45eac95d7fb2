"""The epoch of OpenAI baselines' HER, derived from the learner a run recorded: the report's epoch axis.

Baselines' DDPG+HER (the paper's learner, `baselines/her/experiment/config.py`) trains in cycles:
each MPI worker collects `rollout_batch_size` episodes of `T` steps, then takes `n_batches`
gradient steps; `n_cycles` cycles are an epoch. An epoch is therefore

    n_cycles x rollout_batch_size x T x workers environment steps

with `n_cycles` 50 (`DEFAULT_PARAMS`) except FetchReach's 10 (`DEFAULT_ENV_PARAMS`). FetchReach with
one worker and the default 2 episodes a cycle: 10 x 2 x 50 = 1,000 steps.

`rewardc train`'s DDPG expresses a cycle as `train_freq = [K, "episode"]` (K episodes, counted over
all of its environments as SB3 counts them, i.e. `rollout_batch_size x workers`) followed by
`gradient_steps`, so the epoch of a recorded run is `n_cycles x K x T`, `T` the environment's time
limit. A learner that does not train in episode cycles (SAC, TQC, TD3, or DDPG trained every N steps)
has no such epoch: `baselines_epoch` returns None and the report draws no epoch axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .records import RunRecord

__all__ = [
    "BASELINES_CYCLES",
    "BASELINES_ENV_CYCLES",
    "BaselinesEpoch",
    "Epoch",
    "StudyEpoch",
    "baselines_epoch",
    "episode_steps",
]

#: `n_cycles` of baselines' `DEFAULT_PARAMS`: cycles per epoch.
BASELINES_CYCLES = 50
#: `DEFAULT_ENV_PARAMS`' `n_cycles` by environment family (baselines keys `FetchReach-v1`; the family
#: is the id before its `-vN`).
BASELINES_ENV_CYCLES = {"FetchReach": 10}


@dataclass(frozen=True)
class BaselinesEpoch:
    """One epoch of baselines' HER for a learner: `cycles` x `episodes` (a cycle) x `episode_steps`."""

    cycles: int
    episodes: int
    episode_steps: int

    @property
    def steps(self) -> int:
        return self.cycles * self.episodes * self.episode_steps

    def describe(self) -> str:
        """`1,000 steps: 10 cycles x 2 episodes x 50 steps`."""
        return f"{self.steps:,} steps: {self.cycles} cycles x {self.episodes} episodes x {self.episode_steps} steps"


@dataclass(frozen=True)
class StudyEpoch:
    """An epoch a study file sets (`[report] epoch_steps`), for a learner whose recorded configuration
    does not give the paper's (its MPI workers, say): the study's word replaces the derived epoch."""

    steps: int

    def describe(self) -> str:
        """`2,500 steps, as the study file sets it`."""
        return f"{self.steps:,} steps, as the study file sets it"


#: What the report's epoch axis is drawn in.
Epoch = BaselinesEpoch | StudyEpoch


def episode_steps(env_id: str) -> int | None:
    """The time limit of `env_id` as Gymnasium registers it (Fetch: 50); None if it has none."""
    import gymnasium as gym

    from .train.sb3 import ensure_registered

    ensure_registered(env_id)
    limit = gym.spec(env_id).max_episode_steps
    return int(limit) if limit else None


def _episodes_per_cycle(train_freq: Any) -> int | None:
    """K of SB3's `train_freq = [K, "episode"]` (or `(K, "episode")`); None for a frequency in steps."""
    if isinstance(train_freq, (list, tuple)) and len(train_freq) == 2 and str(train_freq[1]) == "episode":
        return int(train_freq[0])
    return None


def baselines_epoch(record: RunRecord) -> BaselinesEpoch | None:
    """The epoch of baselines' HER for the learner `record` ran, or None where it has none.

    The learner must be DDPG with HER training in episode cycles; `train_freq` is read from the
    keyword arguments the model was built with (`model_kwargs`), else from the hyperparameters.
    """
    if record.algo != "ddpg" or record.her is False or not record.env:
        return None
    train_freq = (record.model_kwargs or {}).get("train_freq", record.hyperparams.get("train_freq"))
    episodes = _episodes_per_cycle(train_freq)
    if episodes is None or episodes < 1:
        return None
    steps = episode_steps(record.env)
    if steps is None:
        return None
    family = record.env.rsplit("-v", 1)[0]
    return BaselinesEpoch(BASELINES_ENV_CYCLES.get(family, BASELINES_CYCLES), episodes, steps)
