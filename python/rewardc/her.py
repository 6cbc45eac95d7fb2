"""Hindsight Experience Replay that recomputes every reward with the compiled kernel.

Stable-Baselines3's `HerReplayBuffer` trains on two kinds of samples: real
ones, whose reward is the one stored at step time, and virtual ones, whose
goal is relabeled and whose reward comes from
`env.compute_reward(next_achieved_goal, new_goal, infos)` — with `infos` a
list of empty dicts unless `copy_info_dict=True`. A reward that reads
anything besides the goals (the paper's `axes_priority` reads the gripper
position, `observation[0:3]`) cannot be recomputed from that call.

`RewardHerReplayBuffer` is a drop-in subclass that evaluates the reward
itself, on the whole sampled batch at once, for real and virtual samples
alike: goals come from the (relabeled) sample, `observation[A:B]` from the
stored next observation (the stored observation for the `prev.NAME` inputs
of a `shaping` potential), `action[A:B]` from the stored action. So every
reward the learner sees is the compiled reward of the transition it is
shown, with no `env_method` round trip and no per-sample Python.

    model = SAC("MultiInputPolicy", rewardc.wrap(env, reward),
                replay_buffer_class=RewardHerReplayBuffer,
                replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"))

The reward is found on the environment (`rewardc.wrap` exposes it) or given
as `replay_buffer_kwargs=dict(reward=...)`. It pickles with the buffer, so
`save_replay_buffer`/`load_replay_buffer` work; pickles hold only the rows
written so far, not the whole preallocated buffer.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecEnv, VecNormalize
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from .protocols import RewardLike
from .wrappers import INPUTS_INFO_KEY, InputBinding, RelabelError

__all__ = ["RewardHerReplayBuffer"]

# The per-row arrays of a (Her)DictReplayBuffer, which a pickle may cut to the rows written.
_ROW_ARRAYS = ("actions", "rewards", "dones", "timeouts", "ep_start", "ep_length")
_ROW_DICTS = ("observations", "next_observations")


class RewardHerReplayBuffer(HerReplayBuffer):
    """A `HerReplayBuffer` whose rewards, real and relabeled, all come from a compiled `Reward`.

    :param reward: the `rewardc.Reward` to evaluate. Default: the one of the
        training environment, as `rewardc.wrap` exposes it.
    :param actions_are_scaled: whether stored actions are SB3's actions
        rescaled to [-1, 1] (what off-policy algorithms store for a Box
        action space). If so, `action[A:B]` inputs read them mapped back to
        the action space with SB3's own formula, i.e. exactly the action
        the environment received.
    :param check_inputs: when a transition is added whose info carries the
        inputs `rewardc.wrap` saw at step time, check that reading them from
        the stored arrays gives the same values (it does not if a wrapper
        outside `rewardc.wrap` changes the observation).

    The other parameters are `HerReplayBuffer`'s. A reward reading
    `info.NAME` cannot be recomputed for a relabeled goal, so it is
    rejected here with `RelabelError`.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space[Any],
        env: VecEnv | None = None,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        n_sampled_goal: int = 4,
        goal_selection_strategy: GoalSelectionStrategy | str = "future",
        copy_info_dict: bool = False,
        reward: RewardLike | None = None,
        actions_are_scaled: bool = True,
        check_inputs: bool = True,
    ):
        if reward is None:
            reward = _reward_of(env)
        # Check the reward before allocating the buffer: a reward that does not fit fails fast.
        binding = InputBinding(reward, observation_space, action_space)
        binding.require_relabelable("RewardHerReplayBuffer")
        if not binding.goal_conditioned:
            raise RelabelError(
                "RewardHerReplayBuffer: the observation space has no `achieved_goal`/`desired_goal`, so there is "
                "no goal to relabel"
            )
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            env,  # type: ignore[arg-type]
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
            n_sampled_goal=n_sampled_goal,
            goal_selection_strategy=goal_selection_strategy,
            copy_info_dict=copy_info_dict,
        )
        self.reward: RewardLike = reward
        self.actions_are_scaled = actions_are_scaled
        self.check_inputs = check_inputs
        self._bind()

    def _bind(self) -> None:
        self._binding = InputBinding(self.reward, self.observation_space, self.action_space)
        space = self.action_space
        # The action space's bounds, when stored actions are rescaled from them.
        self._action_bounds: tuple[np.ndarray, np.ndarray] | None = None
        if (
            self.actions_are_scaled
            and isinstance(space, spaces.Box)
            and bool(np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)))
        ):
            self._action_bounds = (space.low, space.high)
        # The observation keys the inputs read, which are named as their sources, in the next
        # observations (and, for the `prev.NAME` inputs of a `shaping` potential, the observations).
        # The desired goal is the sample's, relabeled or not.
        stored = [b for b in self._binding.inputs if b.source.kind in ("observation", "achieved_goal")]
        self._next_keys = sorted({b.source.kind for b in stored if not b.prev})
        self._prev_keys = sorted({b.source.kind for b in stored if b.prev})
        self._needs_action = any(b.source.kind == "action" for b in self._binding.inputs)

    # -- rewards --------------------------------------------------------------------------------

    def _env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Stored actions as the environment received them (SB3's `BasePolicy.unscale_action`)."""
        if self._action_bounds is None:
            return actions
        low, high = self._action_bounds
        unscaled: np.ndarray = low + (0.5 * (actions + 1.0) * (high - low))
        return unscaled

    def compute_rewards(
        self, batch_indices: np.ndarray, env_indices: np.ndarray, desired_goals: np.ndarray
    ) -> np.ndarray:
        """The reward of the stored transitions `[batch_indices, env_indices]` for `desired_goals`, float32 `(N,)`."""
        next_obs = {k: self.next_observations[k][batch_indices, env_indices] for k in self._next_keys}
        obs = {k: self.observations[k][batch_indices, env_indices] for k in self._prev_keys}
        actions = self._env_actions(self.actions[batch_indices, env_indices]) if self._needs_action else None
        ev = self._binding.evaluate(next_obs=next_obs, obs=obs, action=actions, desired_goal=desired_goals)
        return np.asarray(ev.total, dtype=np.float32)

    def _get_real_samples(
        self, batch_indices: np.ndarray, env_indices: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        samples = super()._get_real_samples(batch_indices, env_indices, env)
        goals = self.next_observations["desired_goal"][batch_indices, env_indices]
        rewards = self.compute_rewards(batch_indices, env_indices, goals)
        return samples._replace(rewards=self.to_torch(self._normalize_reward(rewards.reshape(-1, 1), env)))

    def _get_virtual_samples(
        self, batch_indices: np.ndarray, env_indices: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        # HerReplayBuffer._get_virtual_samples, with the reward computed here instead of by
        # `env.compute_reward` on empty infos.
        obs = {key: obs[batch_indices, env_indices, :] for key, obs in self.observations.items()}
        next_obs = {key: obs[batch_indices, env_indices, :] for key, obs in self.next_observations.items()}
        new_goals = self._sample_goals(batch_indices, env_indices)
        obs["desired_goal"] = new_goals
        next_obs["desired_goal"] = new_goals
        rewards = self.compute_rewards(batch_indices, env_indices, new_goals)

        obs = self._normalize_obs(obs, env)  # type: ignore[assignment]
        next_obs = self._normalize_obs(next_obs, env)  # type: ignore[assignment]
        dones = self.dones[batch_indices, env_indices] * (1 - self.timeouts[batch_indices, env_indices])
        return DictReplayBufferSamples(
            observations={key: self.to_torch(o) for key, o in obs.items()},
            actions=self.to_torch(self.actions[batch_indices, env_indices]),
            next_observations={key: self.to_torch(o) for key, o in next_obs.items()},
            dones=self.to_torch(dones).reshape(-1, 1),
            rewards=self.to_torch(self._normalize_reward(rewards.reshape(-1, 1), env)),
        )

    # -- storing --------------------------------------------------------------------------------

    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        if self.check_inputs and self._binding.beyond_goals:
            self._check_step_inputs(obs, next_obs, action, done, infos)
        super().add(obs, next_obs, action, reward, done, infos)

    def _check_step_inputs(
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """Checks that the stored arrays give the inputs `rewardc.wrap` saw at step time.

        Rows that end an episode are skipped: with VecNormalize, SB3 stores
        their next observation normalized and back, which is not bit-exact.
        """
        rows = [i for i, info in enumerate(infos) if INPUTS_INFO_KEY in info and not done[i]]
        if not rows:
            return
        actions = self._env_actions(np.asarray(action, dtype=self.actions.dtype).reshape(len(infos), -1)[rows])
        stored_next = {k: np.asarray(next_obs[k])[rows] for k in self._next_keys}
        stored_prev = {k: np.asarray(obs[k])[rows] for k in self._prev_keys}
        for b in self._binding.beyond_goals:
            stored = self._binding.read(b, next_obs=stored_next, obs=stored_prev, action=actions)
            seen = np.asarray([infos[i][INPUTS_INFO_KEY][b.name] for i in rows]).reshape(stored.shape)
            if not np.array_equal(stored, seen):
                raise RelabelError(
                    f"RewardHerReplayBuffer: input `{b.name}` ({b.where}) read from the stored transition is "
                    f"{stored.tolist()}, but rewardc.wrap saw {seen.tolist()} at step time; a wrapper between "
                    "rewardc.wrap and the agent changes the observation or the action: apply rewardc.wrap last"
                )

    # -- pickling -------------------------------------------------------------------------------

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        del state["_binding"]
        if not self.copy_info_dict:
            # A buffer_size array of empty dicts: rebuilt on load.
            del state["infos"]
        if not self.full:
            # Only rows [0, pos) were ever written; the rest are the zeros np.zeros made.
            pos = self.pos
            state["_rows_stored"] = pos
            for name in _ROW_ARRAYS:
                state[name] = state[name][:pos].copy()
            for name in _ROW_DICTS:
                state[name] = {k: v[:pos].copy() for k, v in state[name].items()}
            if "infos" in state:
                state["infos"] = state["infos"][:pos].copy()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        rows = state.pop("_rows_stored", None)
        size, n_envs = state["buffer_size"], state["n_envs"]
        if rows is not None:

            def grow(a: np.ndarray) -> np.ndarray:
                full = np.zeros((size, *a.shape[1:]), dtype=a.dtype)
                full[:rows] = a
                return full

            for name in _ROW_ARRAYS:
                state[name] = grow(state[name])
            for name in _ROW_DICTS:
                state[name] = {k: grow(v) for k, v in state[name].items()}
            if "infos" in state:
                infos = np.array([[{} for _ in range(n_envs)] for _ in range(size)])
                infos[:rows] = state["infos"]
                state["infos"] = infos
        if "infos" not in state:
            state["infos"] = np.array([[{} for _ in range(n_envs)] for _ in range(size)])
        super().__setstate__(state)
        self._bind()


def _reward_of(env: VecEnv | None) -> RewardLike:
    """The reward `rewardc.wrap` installed in `env` (a VecEnv), for a buffer built without `reward=`."""
    if env is not None:
        try:
            reward: RewardLike = env.get_attr("rewardc_reward", indices=[0])[0]
            return reward
        except AttributeError:
            pass
    raise RelabelError(
        "RewardHerReplayBuffer needs the reward: wrap the environment with rewardc.wrap(env, reward), or pass "
        "replay_buffer_kwargs=dict(reward=reward)"
    )
