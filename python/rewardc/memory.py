"""Episode memory: what a reward with memory needs kept between the steps of each environment.

A reward's kernel is a pure function of one transition. Whatever it reads of
the past is an input the host supplies, and `EpisodeMemory` is what supplies
it, for `num_envs` environments at once (one for `rewardc.wrap`, one per
sub-environment for the vector wrappers):

| input source            | what is kept per environment     | at an episode's start          |
| ----------------------- | -------------------------------- | ------------------------------ |
| a `state` (and a reward machine's stage, a scalar under the machine's name) | its value after the last step (`Evaluation.state`) | its `init` |
| `prev.action[A:B]`      | `action[A:B]` of the last step   | its `init`, else zeros         |
| `episode.step`          | the transitions since the reset  | 0                              |
| `episode.terminated`, `episode.truncated` | nothing: the step's own flags | -                  |

A host calls `reset(rows)` when rows start an episode, `inputs(terminated,
truncated)` for the columns of a step's evaluation, and `advance(evaluation,
actions, rows)` after it, for the rows whose step was a transition. The
arrays `inputs` returns are never written again (every change builds new
ones), so a host may put them in the step's infos as they are.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from .protocols import EvaluationLike, RewardLike
from .reward import Source

__all__ = ["EpisodeMemory", "goal_dependent_states", "is_memory"]

_EPISODE_FIELDS = ("step", "terminated", "truncated")


def is_memory(source: Source) -> bool:
    """Whether an input from `source` is supplied by the host's memory of the episode, not read in the
    transition: a state's old value, the previous action, or the episode's time and end."""
    return source.kind in ("state", "episode") or (source.kind == "action" and source.prev)


def goal_dependent_states(reward: RewardLike) -> tuple[str, ...]:
    """The states whose values depend on the goal, so that a relabeled goal changes them along the
    episode: `compute_reward` cannot recompute a reward that reads one from one stored transition.

    The one place that decides it: a `rewardc.Reward`'s `goal_dependent_states`, the analysis crate's
    answer (a state whose update reads an input `from desired_goal`, through lets, guards or other
    states); a reward that does not say is taken to have every state depend on the goal.
    """
    names = getattr(reward, "goal_dependent_states", None)
    if names is None:
        return tuple(s.name for s in reward.states)
    return tuple(names)


def _rows_like(rows: npt.NDArray[np.bool_], values: npt.NDArray[Any]) -> npt.NDArray[np.bool_]:
    """`rows` shaped to select whole rows of `values` (`(N,)` or `(N, K)`)."""
    return rows.reshape((-1,) + (1,) * (values.ndim - 1))


class EpisodeMemory:
    """What `reward` remembers of each of `num_envs` environments' episodes (see the module's doc).

    Every environment starts at its episode's start (as after `reset()`).
    """

    def __init__(self, reward: RewardLike, num_envs: int):
        self.reward = reward
        self.num_envs = num_envs
        #: `(name, start, end, scalar)` per `prev.action[A:B]` input.
        self.prev_actions: tuple[tuple[str, int, int, bool], ...] = ()
        #: `(name, field)` per `episode.FIELD` input.
        self.episode: tuple[tuple[str, str], ...] = ()
        names = []
        for inp in reward.inputs:
            src = inp.source
            if src is None or not is_memory(src):
                continue
            names.append(inp.name)
            if src.kind == "action":
                assert src.start is not None and src.end is not None, src
                self.prev_actions += ((inp.name, src.start, src.end, not inp.type.startswith("vec")),)
            elif src.kind == "episode":
                assert src.field in _EPISODE_FIELDS, src
                self.episode += ((inp.name, str(src.field)),)
        #: Every input the memory supplies, in declaration order.
        self.names: tuple[str, ...] = tuple(names)
        self.state_names: tuple[str, ...] = tuple(s.name for s in reward.states)
        #: One environment's values at an episode's start (states and previous actions), `(1, ...)`.
        self._initial = {k: np.asarray(v) for k, v in reward.initial_memory(1).items()}
        self._values: dict[str, npt.NDArray[Any]] = {}
        self._step = np.zeros(num_envs, dtype=np.float64)
        self.reset()

    @property
    def empty(self) -> bool:
        """Whether the reward reads nothing of the past (the hosts then keep no memory)."""
        return not self.names

    def reset(self, rows: npt.NDArray[np.bool_] | None = None) -> None:
        """Starts a new episode in every environment, or in those of `rows` (a `(num_envs,)` mask)."""
        n = self.num_envs
        for name, first in self._initial.items():
            fresh = np.repeat(first, n, axis=0)
            if rows is not None and name in self._values:
                old = self._values[name]
                fresh = np.where(_rows_like(rows, old), fresh, old)
            self._values[name] = fresh
        self._step = np.zeros(n) if rows is None else np.where(rows, 0.0, self._step)

    def inputs(self, terminated: Any, truncated: Any) -> dict[str, npt.NDArray[Any]]:
        """The columns this memory supplies for the environments' next transitions, by input name:
        `terminated` and `truncated` are the step's flags (`(num_envs,)`, or one for one environment)."""
        out = dict(self._values)
        for name, field in self.episode:
            if field == "step":
                out[name] = self._step
            else:
                flags = terminated if field == "terminated" else truncated
                out[name] = np.array(flags, dtype=np.bool_).reshape(self.num_envs)
        return out

    def advance(self, evaluation: EvaluationLike, actions: Any, rows: npt.NDArray[np.bool_] | None = None) -> None:
        """Records the step just evaluated: each state's new value, the action, one more step; in every
        environment, or in those of `rows` (the others keep what they had)."""
        new: dict[str, npt.NDArray[Any]] = {}
        state: Mapping[str, npt.NDArray[Any]] = evaluation.state
        for name in self.state_names:
            new[name] = state[name]
        if self.prev_actions:
            acts = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
            for name, start, end, scalar in self.prev_actions:
                new[name] = np.array(acts[:, start] if scalar else acts[:, start:end])
        for name, value in new.items():
            self._values[name] = value if rows is None else np.where(_rows_like(rows, value), value, self._values[name])
        self._step = self._step + 1.0 if rows is None else np.where(rows, self._step + 1.0, self._step)
