"""Compiled rewards in Stable-Baselines3 vector environments: `VecRewardWrapper`.

The Stable-Baselines3 counterpart of `rewardc.vector.RewardVectorWrapper`,
kept in its own module so that gymnasium's vector environments need neither
SB3 nor torch. SB3's VecEnvs reset a done sub-environment in the same step
and hand back its last observation as `info["terminal_observation"]`: that
is the observation a done row's reward is computed from, and the reset
observation the one the next transition starts from. A reward's memory
(`rewardc.memory`) is kept per sub-environment and starts again right after
a done row's transition; `episode.truncated` is a done row with
`info["TimeLimit.truncated"]`, `episode.terminated` any other done row.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from .binding import INPUTS_INFO_KEY, RelabelError, VectorBinding, VectorRewardMixin
from .protocols import RewardLike

__all__ = ["VecRewardWrapper"]


def _keyed(names: tuple[str, ...]) -> Callable[[tuple[Any, ...]], dict[str, Any]]:
    """`lambda values: dict(zip(names, values))`, as a dict display for up to three names (a third of the
    time: the SB3 wrapper builds two such dicts per sub-environment and step)."""
    if len(names) == 1:
        (a,) = names
        return lambda v: {a: v[0]}
    if len(names) == 2:
        a, b = names
        return lambda v: {a: v[0], b: v[1]}
    if len(names) == 3:
        a, b, c = names
        return lambda v: {a: v[0], b: v[1], c: v[2]}
    return lambda v: dict(zip(names, v, strict=True))


class VecRewardWrapper(VectorRewardMixin, VecEnvWrapper):
    """A Stable-Baselines3 `VecEnv` whose rewards come from a compiled rewardc `Reward`.

    `step_wait` returns rewards as per-env wrapping does (float32 from a
    DummyVecEnv, which stores them so, float64 from a SubprocVecEnv or any
    other) and adds to each sub-environment's info what `rewardc.wrap`
    adds: `reward_terms`, `is_success` (when the reward declares success),
    `env_reward` and `rewardc_inputs`. All rows are evaluated in one kernel
    call; a done row's reward is computed from
    `info["terminal_observation"]`, and the next transition starts from the
    reset observation.

    `env_reward` is the VecEnv's reward: DummyVecEnv rounds it to float32
    (per-env wrapping records the environment's own float).
    `RewardHerReplayBuffer` finds the reward on this wrapper; a plain
    `HerReplayBuffer` would call the sub-environments' own `compute_reward`,
    so that call raises `RelabelError` instead. Put VecEnv wrappers that
    change observations or rewards (`VecNormalize`) outside this one, so
    that the reward reads the environment's observations.
    """

    def __init__(self, venv: VecEnv, reward: RewardLike, *, her: bool = False):
        super().__init__(venv)
        self._batch = VectorBinding(reward, venv.observation_space, venv.action_space, venv.num_envs, her)
        self._actions: Any = None
        # What the VecEnv makes of the Python floats `rewardc.wrap`-ped sub-environments return: DummyVecEnv
        # stores them in a float32 buffer, SubprocVecEnv (and others) stack them as float64.
        self._reward_dtype = np.float32 if isinstance(venv.unwrapped, DummyVecEnv) else np.float64
        self._beyond = tuple(b.name for b in self._batch.beyond_goals)
        self._term_dict, self._input_dict = _keyed(self._batch.term_names), _keyed(self._beyond)

    def reset(self) -> VecEnvObs:
        obs = self.venv.reset()
        self._batch.remember(obs)
        if self._batch.memory is not None:
            self._batch.memory.reset()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions
        self.venv.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        batch = self._batch
        obs, env_rewards, dones, infos = self.venv.step_wait()
        next_obs = obs
        if np.count_nonzero(dones):
            rows = np.flatnonzero(dones)
            next_obs = batch.final_obs(obs, rows, [infos[i]["terminal_observation"] for i in rows])
        info_values: dict[str, Any] = {}
        for b in batch.info_inputs:
            try:
                info_values[str(b.source.key)] = np.asarray([i[b.source.key] for i in infos], dtype=np.float64)
            except KeyError:
                missing = next(i for i in infos if b.source.key not in i)
                raise batch.missing_info(b, missing) from None
        memory = batch.memory
        terminated: np.ndarray | None = None
        truncated: np.ndarray | None = None
        if memory is not None:
            # SB3 reports one `done`; a time limit says in the info that it cut the episode.
            cut = np.array([bool(i.get("TimeLimit.truncated", False)) for i in infos], dtype=np.bool_)
            terminated = np.logical_and(dones, ~cut)
            truncated = np.logical_and(dones, cut)
        inputs, ev = batch.evaluate(next_obs, self._actions, info_values, terminated, truncated)
        if memory is not None:
            memory.advance(ev, self._actions)
            if np.count_nonzero(dones):
                # The done rows have been reset: their next step starts a new episode.
                memory.reset(np.asarray(dones, dtype=np.bool_))

        # Per sub-environment, what `rewardc.wrap` puts in its info: Python floats for the terms and
        # success, a row or a numpy scalar per input beyond the goals (views of the fresh array each was
        # read into). One loop over the infos, the values of each column listed once.
        names, terms, beyond, success = batch.term_names, ev.terms, self._beyond, ev.success
        rewards = env_rewards.tolist()
        nones = [None] * batch.num_envs
        term_rows = zip(*[terms[name].tolist() for name in names], strict=True) if names else [()] * batch.num_envs
        per_env = map(self._term_dict, term_rows)
        if success is None and not beyond:
            for info, r, t in zip(infos, rewards, per_env, strict=True):
                info["env_reward"] = r
                info["reward_terms"] = t
        else:
            # An absent column is Nones, so that one loop fills every info.
            flags = nones if success is None else success.astype(np.float64).tolist()
            values: Any = (
                map(self._input_dict, zip(*[list(inputs[name]) for name in beyond], strict=True)) if beyond else nones
            )
            for info, r, t, s, row in zip(infos, rewards, per_env, flags, values, strict=True):
                info["env_reward"] = r
                info["reward_terms"] = t
                if s is not None:
                    info["is_success"] = s
                if row is not None:
                    info[INPUTS_INFO_KEY] = row
        batch.remember(obs)
        return obs, np.asarray(ev.total, dtype=self._reward_dtype), dones, infos

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "rewardc_reward":
            return [self._batch.reward for _ in self._get_indices(indices)]
        if attr_name == "compute_reward":
            raise self._no_compute_reward()
        return self.venv.get_attr(attr_name, indices)

    def env_method(self, method_name: str, *args: Any, indices: VecEnvIndices = None, **kwargs: Any) -> list[Any]:
        if method_name == "compute_reward":
            raise self._no_compute_reward()
        return self.venv.env_method(method_name, *args, indices=indices, **kwargs)

    def _no_compute_reward(self) -> RelabelError:
        return RelabelError(
            f"compute_reward: the sub-environments of this VecRewardWrapper compute their own reward, not "
            f"`{self._batch.reward.name}`; train HER with rewardc.RewardHerReplayBuffer, which recomputes every "
            "reward with the compiled kernel, or wrap each sub-environment with rewardc.wrap"
        )
