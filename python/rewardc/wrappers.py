"""Compiled rewards in gymnasium environments.

`wrap(env, reward)` puts a compiled `Reward` in charge of a goal-conditioned
environment's reward: `step` evaluates it on the transition, reading every
input from its declared `from` source (MuJoCo state by name from a
Gymnasium MuJoCo env's `env.unwrapped.data`), and `compute_reward` evaluates it for
other goals (what HER needs). Both go through one `InputBinding`
(`rewardc.binding`, which says where each source is read), which the HER
replay buffer (`rewardc.her`) and the vector wrappers share, so the step
reward, the relabeled reward, the success flag and the per-term values all
come from one spec.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any, overload

import gymnasium as gym
import numpy as np

from .binding import INPUTS_INFO_KEY, BoundInput, InputBinding, RelabelError, SourceError
from .memory import EpisodeMemory, goal_dependent_states
from .protocols import RewardLike

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv

    from .vector import RewardVectorWrapper
    from .vector_sb3 import VecRewardWrapper

__all__ = [
    "INPUTS_INFO_KEY",
    "InputBinding",
    "RelabelError",
    "RewardWrapper",
    "SourceError",
    "wrap",
]


def _as_info_list(info: Any, n: int) -> list[Mapping[str, Any]] | None:
    """The per-row info dicts of a `compute_reward` call, or None when there are none."""
    if info is None:
        return None
    if isinstance(info, Mapping):
        return [info] * n
    if isinstance(info, np.ndarray):
        info = info.reshape(-1).tolist()
    if isinstance(info, Iterable):
        infos = list(info)
        if len(infos) == n and all(isinstance(i, Mapping) for i in infos):
            return infos
    raise ValueError(f"compute_reward: info must be a dict or one dict per goal ({n}), got {type(info).__name__}")


def _add_batch_axis(obs: Any) -> Any:
    if isinstance(obs, Mapping):
        return {k: np.asarray(v)[None] for k, v in obs.items()}
    return np.asarray(obs)[None]


class RewardWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A goal-conditioned environment whose reward is a compiled rewardc `Reward`.

    `step` returns the reward's total as a Python float and adds to the info:
    `reward_terms` (term name -> float), `is_success` (0.0 or 1.0, as Fetch
    reports it) when the reward declares `success`, `env_reward` (what the
    environment itself returned), and `rewardc_inputs` (the values of the
    inputs that `compute_reward` cannot get from its goal arguments).

    `compute_reward(achieved_goal, desired_goal, info)` is vectorized and
    returns exactly what `step` would have returned had the goal been
    `desired_goal`. Inputs beyond the goals (e.g. the gripper position) are
    taken from `info["rewardc_inputs"]`; if the info lacks them, as it does
    in SB3's `HerReplayBuffer` by default, it raises `RelabelError` rather
    than compute a wrong reward. `rewardc.her.RewardHerReplayBuffer` needs no
    info: it reads them from the transitions it stores.

    A reward with memory (`state`, a reward machine, `prev.action[A:B]`,
    `episode.*`) is kept here (`self.memory`, a `rewardc.memory.EpisodeMemory`):
    `reset()` starts it again (each state at its `init`, the previous action
    at its `init` or zeros, `episode.step` at 0) and each `step` advances it.
    `rewardc_inputs` then also holds each state's value before the step, the
    previous action and the `episode.*` values, under their input names.
    `compute_reward` recomputes from them only when no state depends on the
    goal; otherwise it raises `RelabelError` (a relabeled goal changes the
    state along the whole episode): use `rewardc.her.RewardHerReplayBuffer`.

    Apply this wrapper last (only `Monitor` and the VecEnv outside it): the
    reward reads observations as this wrapper sees them, and a HER replay
    buffer as it stores them, so a wrapper that changes observations or
    actions must sit inside.
    """

    def __init__(self, env: gym.Env[Any, Any], reward: RewardLike, *, her: bool = False):
        # Recorded in `env.spec`, so that `env.spec.make()` (which gymnasium's check_env calls)
        # rebuilds the wrapped environment.
        gym.utils.RecordConstructorArgs.__init__(self, reward=reward, her=her, _disable_deepcopy=True)
        gym.Wrapper.__init__(self, env)
        self._reward = reward
        # A Gymnasium MuJoCo env's model, for the inputs that read MuJoCo state by name.
        self.binding = InputBinding(
            reward,
            env.observation_space,
            env.action_space,
            mujoco_model=getattr(env.unwrapped, "model", None),
            memory=True,
        )
        #: What the reward remembers of the episode (None for a reward that reads nothing of the past).
        self.memory = EpisodeMemory(reward, 1) if self.binding.reads_memory else None
        if her:
            self.binding.require_relabelable("rewardc.wrap(..., her=True)")
        self._term_names = tuple(reward.term_names)
        self._beyond_goals = self.binding.beyond_goals
        self._last_obs: Any = None

    @property
    def reward(self) -> RewardLike:
        """The compiled reward."""
        return self._reward

    @property
    def rewardc_reward(self) -> RewardLike:
        """The compiled reward, under a name no other wrapper uses (found by `get_wrapper_attr`)."""
        return self._reward

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = obs
        if self.memory is not None:
            self.memory.reset()
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        prev_obs = self._last_obs
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        self._last_obs = obs
        transition = {
            "next_obs": _add_batch_axis(obs),
            "obs": None if prev_obs is None else _add_batch_axis(prev_obs),
            "action": np.asarray(action, dtype=np.float64).reshape(1, -1),
            "info": info,
            "mujoco_data": None if self.binding.mujoco is None else getattr(self.env.unwrapped, "data", None),
        }
        try:
            inputs = self.binding.gather(**transition)
        except KeyError as missing:
            raise SourceError(
                f"reward `{self._reward.name}` reads `info.{missing.args[0]}`, which the step's info "
                f"does not have (its keys: {sorted(info)})"
            ) from None
        memory = self.memory
        if memory is not None:
            inputs.update(memory.inputs(terminated, truncated))
        ev = self._reward.evaluate(**inputs)
        if memory is not None:
            memory.advance(ev, transition["action"])
        info = dict(info)
        info["env_reward"] = float(env_reward)
        info["reward_terms"] = {name: float(ev.terms[name][0]) for name in self._term_names}
        if ev.success is not None:
            info["is_success"] = float(bool(ev.success[0]))
        if self._beyond_goals:
            info[INPUTS_INFO_KEY] = {b.name: inputs[b.name][0].copy() for b in self._beyond_goals}
        return obs, float(ev.total[0]), terminated, truncated, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """The reward for `(achieved_goal, desired_goal)`: `(N,)` float64 for `(N, G)` goals, a float for `(G,)`."""
        if not self.binding.goal_conditioned:
            raise RelabelError(f"compute_reward: {self.env} is not goal-conditioned")
        self.binding.require_relabelable("compute_reward")
        goal_states = () if self.memory is None else goal_dependent_states(self._reward)
        if goal_states:
            names = ", ".join(f"`{name}`" for name in goal_states)
            raise RelabelError(
                f"compute_reward: reward `{self._reward.name}` keeps state ({names}) that may depend on the "
                "goal, so a relabeled goal changes it along the whole episode, and one stored transition is "
                "not enough to recompute the reward; use rewardc.her.RewardHerReplayBuffer, which replays "
                "the stored episode for the new goal"
            )
        achieved = np.asarray(achieved_goal, dtype=np.float64)
        desired = np.asarray(desired_goal, dtype=np.float64)
        single = achieved.ndim == 1
        achieved, desired = np.atleast_2d(achieved), np.atleast_2d(desired)
        if achieved.shape != desired.shape:
            raise ValueError(
                f"compute_reward: achieved_goal {achieved.shape} and desired_goal {desired.shape} differ in shape"
            )
        n = achieved.shape[0]
        infos = _as_info_list(info, n) if self._beyond_goals else None
        values = {}
        for b in self.binding.inputs:
            if b.from_goals:
                values[b.name] = self.binding.read(b, next_obs={"achieved_goal": achieved}, desired_goal=desired)
            else:
                values[b.name] = self._from_infos(b, infos, n)
        total = np.asarray(self._reward.evaluate(**values).total, dtype=np.float64)
        return float(total[0]) if single else total

    def _from_infos(self, bound: BoundInput, infos: list[Mapping[str, Any]] | None, n: int) -> np.ndarray:
        """An input beyond the goals, from the `rewardc_inputs` that `step` stored in each info."""
        try:
            if infos is None:
                raise KeyError(INPUTS_INFO_KEY)
            rows = [i[INPUTS_INFO_KEY][bound.name] for i in infos]
        except (KeyError, TypeError):
            raise RelabelError(
                f"compute_reward: reward `{self._reward.name}` reads input `{bound.name}` from "
                f"{bound.where}, which is not part of the goals, and the info it was given has no "
                f"`{INPUTS_INFO_KEY}` entry (SB3's HerReplayBuffer passes empty infos unless "
                "copy_info_dict=True); train with rewardc.her.RewardHerReplayBuffer, which recomputes every "
                "reward from the stored transitions"
            ) from None
        shape = (n, bound.width) if bound.is_vector else (n,)
        if bound.type == "bool":
            return np.asarray(rows, dtype=bool).reshape(shape)
        return np.ascontiguousarray(np.asarray(rows, dtype=np.float64).reshape(shape))


@overload
def wrap(env: gym.vector.VectorEnv[Any, Any, Any], reward: RewardLike, *, her: bool = False) -> RewardVectorWrapper: ...
@overload
def wrap(env: VecEnv, reward: RewardLike, *, her: bool = False) -> VecRewardWrapper: ...
@overload
def wrap(env: gym.Env[Any, Any], reward: RewardLike, *, her: bool = False) -> RewardWrapper: ...
def wrap(
    env: gym.Env[Any, Any] | gym.vector.VectorEnv[Any, Any, Any] | VecEnv, reward: RewardLike, *, her: bool = False
) -> RewardWrapper | RewardVectorWrapper | VecRewardWrapper:
    """Wraps `env` so that `reward` (a `rewardc.Reward`) gives its rewards; see `RewardWrapper`.

    A `gymnasium.vector.VectorEnv` gets a `rewardc.vector.RewardVectorWrapper`
    and a Stable-Baselines3 `VecEnv` a `rewardc.VecRewardWrapper`: one kernel
    call per step for all sub-environments (see `rewardc.vector`).

    Every input must have a `from` source that `env` has, else `SourceError`
    is raised here. With `her=True`, a reward that cannot be recomputed for a
    relabeled goal (one reading `info.NAME`) is rejected here too, with
    `RelabelError`.
    """
    if isinstance(env, gym.vector.VectorEnv):
        from .vector import RewardVectorWrapper

        return RewardVectorWrapper(env, reward, her=her)
    # An SB3 VecEnv can only exist once SB3 is imported: do not import it (and torch) for plain envs.
    sb3 = sys.modules.get("stable_baselines3.common.vec_env")
    if sb3 is not None and isinstance(env, sb3.VecEnv):
        from .vector_sb3 import VecRewardWrapper

        return VecRewardWrapper(env, reward, her=her)
    assert isinstance(env, gym.Env), type(env)
    return RewardWrapper(env, reward, her=her)
