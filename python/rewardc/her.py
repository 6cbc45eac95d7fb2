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

`sample` draws exactly what SB3's `HerReplayBuffer.sample` draws (the same
calls on numpy's global generator, in the same order) and returns the same
batch, but gathers each stored array once for the whole batch (SB3 gathers
the real and the relabeled part apart and concatenates them), evaluates the
reward once for both parts, and keeps the valid rows between calls instead
of scanning `ep_length` on every call (they change only when an episode ends
or is overwritten).

The reward is found on the environment (`rewardc.wrap` exposes it) or given
as `replay_buffer_kwargs=dict(reward=...)`. It pickles with the buffer, so
`save_replay_buffer`/`load_replay_buffer` work; pickles hold only the rows
written so far, not the whole preallocated buffer.

A reward with memory (`state`, a reward machine, `prev.action[A:B]`,
`episode.*`) reads inputs that no observation holds: `rewardc.wrap` puts
them in each step's `info["rewardc_inputs"]` (a state's value before the
step under the state's name), and `add` stores them beside the transition.
A real sample is evaluated on them as stored. A relabeled sample's states
that depend on the goal (`Reward.goal_dependent_states`) have other values
for the new goal: they are recomputed along the stored episode, from its
start (each at its `init`) up to the sampled transition, for the new goal,
with every other input (the goal-independent states too) as stored, and
the reward is that of the last step. The episode's start and the step
index of each transition are SB3's own bookkeeping (`ep_start`). The
relabeled samples of one batch are one `Reward.evaluate_sequences` call:
the loop over the steps runs in Rust, one kernel call per step on the
samples still running, so a sample at step index `t` costs `t + 1` kernel
rows (`rewardc check` says so: `goal-dependent-state`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecEnv, VecNormalize
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from .binding import INPUTS_INFO_KEY, BoundInput, InputBinding, RelabelError
from .protocols import EvaluationLike, RewardLike
from .reward import Reward

__all__ = ["RewardHerReplayBuffer"]

# The per-row arrays of a (Her)DictReplayBuffer, which a pickle may cut to the rows written.
_ROW_ARRAYS = ("actions", "rewards", "dones", "timeouts", "ep_start", "ep_length")
_ROW_DICTS = ("observations", "next_observations", "memory")
# Caches rebuilt from the rest of the state, never pickled.
_DERIVED = ("_binding", "_valid_rows", "_result", "_memory_inputs", "_goal_states")
# SB3's per-part sampling steps: a subclass that overrides one gets SB3's `sample`, which calls them.
_HOOKS = ("_get_real_samples", "_get_virtual_samples", "_sample_goals")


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
        binding = InputBinding(reward, observation_space, action_space, memory=True)
        binding.require_relabelable("RewardHerReplayBuffer")
        if binding.reads_memory and not isinstance(reward, Reward):
            raise RelabelError(
                f"RewardHerReplayBuffer: reward `{reward.name}` remembers the episode, which the buffer replays "
                "with `Reward.evaluate_sequences`: give it a compiled `rewardc.Reward`"
            )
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
        #: Per input that the episode's memory supplies (a state's value before the step, the previous
        #: action, `episode.*`), its value at every stored transition, `(buffer_size, n_envs, ...)`.
        self.memory: dict[str, np.ndarray] = {
            b.name: np.zeros(
                (self.buffer_size, self.n_envs, *((b.width,) if b.is_vector else ())),
                dtype=np.bool_ if b.type == "bool" else np.float64,
            )
            for b in binding.inputs
            if b.from_memory
        }
        self._bind()

    def _bind(self) -> None:
        self._binding = InputBinding(self.reward, self.observation_space, self.action_space, memory=True)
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
        # The observation's columns up to the last an input reads.
        ends = [b.source.end for b in self._binding.inputs if b.source.kind == "observation" and b.source.end]
        self._observation_end: int | None = max(ends) if ends else None
        self._needs_action = any(b.source.kind == "action" and not b.from_memory for b in self._binding.inputs)
        #: The inputs the episode's memory supplies, stored by `add` from the infos.
        self._memory_inputs: tuple[BoundInput, ...] = tuple(b for b in self._binding.inputs if b.from_memory)
        #: The states a relabeled goal changes, recomputed along the stored episode (see the module doc).
        self._goal_states: tuple[str, ...] = (
            self.reward.goal_dependent_states if isinstance(self.reward, Reward) else ()
        )
        # The flat indices (row * n_envs + env) of the transitions that can be sampled, or None
        # until `sample` needs them; see `_valid_indices`.
        self._valid_rows: np.ndarray | None = None
        # The result the reward writes into, reused while the batch size stays the same, for a
        # reward that can write into one (`Reward.evaluate_into`); None until the first batch.
        self._result: Any = None
        self._on_cpu = self.device.type == "cpu"
        cls = type(self)
        self._own_sampling = all(getattr(cls, h) is getattr(RewardHerReplayBuffer, h) for h in _HOOKS)

    # -- rewards --------------------------------------------------------------------------------

    def _env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Stored actions as the environment received them (SB3's `BasePolicy.unscale_action`)."""
        if self._action_bounds is None:
            return actions
        low, high = self._action_bounds
        unscaled: np.ndarray = low + (0.5 * (actions + 1.0) * (high - low))
        return unscaled

    def _rewards(
        self,
        next_obs: dict[str, np.ndarray],
        obs: dict[str, np.ndarray],
        actions: np.ndarray | None,
        desired_goals: np.ndarray,
        rows: np.ndarray,
        n_real: int,
    ) -> np.ndarray:
        """The reward of gathered transitions (stored arrays, batch first) for `desired_goals`, float32 `(N,)`.

        `rows` are their flat indices; the first `n_real` have their stored
        goal, the others a relabeled one. Relabeled rows of a reward whose
        state depends on the goal are replayed along their episodes
        (`_replayed`); every other row is one call into the kernel.
        """
        n = len(desired_goals)
        replay = n - n_real if self._goal_states else 0
        kept = n - replay
        total = np.empty(n, dtype=np.float32)
        if kept:
            head = {k: v[:kept] for k, v in next_obs.items()}
            before = {k: v[:kept] for k, v in obs.items()}
            acts = None if actions is None else actions[:kept]
            inputs = self._stored_inputs(head, before, acts, desired_goals[:kept], rows[:kept])
            # One call into the kernel; the float32 copy leaves the result free for the next.
            total[:kept] = self._evaluate(inputs, kept).total
        if replay:
            total[kept:] = self._replayed(rows[kept:], desired_goals[kept:])
        return total

    def _stored_inputs(
        self,
        next_obs: dict[str, np.ndarray],
        obs: dict[str, np.ndarray],
        actions: np.ndarray | None,
        desired_goals: np.ndarray,
        rows: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """Every input of the transitions at flat indices `rows` (their arrays gathered), for `desired_goals`."""
        actions = self._env_actions(actions) if self._needs_action and actions is not None else None
        inputs = self._binding.gather(next_obs=next_obs, obs=obs, action=actions, desired_goal=desired_goals)
        for b in self._memory_inputs:
            inputs[b.name] = _take(self.memory[b.name], rows)
        return inputs

    def _gather(self, stored: dict[str, np.ndarray], keys: list[str], rows: np.ndarray) -> dict[str, np.ndarray]:
        """`stored[key]` at the flat indices `rows` for each of `keys`; of the observation only its first
        columns, up to the last one an input reads (an episode's replay gathers many rows)."""
        out = {}
        for key in keys:
            array = stored[key]
            view = array.reshape(-1, *array.shape[2:])
            if key == "observation" and self._observation_end is not None:
                view = view[:, : self._observation_end]
            out[key] = view.take(rows, axis=0)
        return out

    def _replayed(self, rows: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """The reward of the transitions at flat indices `rows` for the new `goals`, float64 `(N,)`: each
        episode replayed from its start to the transition, the goal-dependent states carried from step to
        step (from their `init`), every other input as stored; one `evaluate_sequences` call for all."""
        size, n_envs = self.buffer_size, self.n_envs
        ep_start = _take(self.ep_start, rows)
        # SB3 keeps every row of an episode that can be sampled: it cuts an episode whole when it
        # starts overwriting it, so the rows from `ep_start` to the transition are all the episode's.
        lengths = (rows // n_envs - ep_start) % size + 1
        order = np.argsort(-lengths, kind="stable")
        lengths, rows, ep_start = lengths[order], rows[order], ep_start[order]
        steps, count = int(lengths[0]), len(rows)
        # The flat index of step t of each sample's episode, (T, B); past the sample's own step, the
        # sample itself (never read).
        t = np.arange(steps).reshape(-1, 1)
        at = (ep_start + np.minimum(t, lengths - 1)) % size
        flat = (at * n_envs + rows % n_envs).reshape(-1)
        next_obs = self._gather(self.next_observations, self._next_keys, flat)
        obs = self._gather(self.observations, self._prev_keys, flat)
        actions = _take(self.actions, flat) if self._needs_action else None
        # The new goals at every step, float64 as the kernel reads them (one copy).
        desired = np.repeat(goals[order].astype(np.float64)[None], steps, axis=0).reshape(steps * count, -1)
        if self._needs_action and actions is not None:
            actions = self._env_actions(actions)
        gathered = self._binding.gather(next_obs=next_obs, obs=obs, action=actions, desired_goal=desired)
        for b in self._memory_inputs:
            if b.name not in self._goal_states:
                gathered[b.name] = _take(self.memory[b.name], flat)
        inputs = {name: v.reshape(steps, count, *v.shape[1:]) for name, v in gathered.items()}
        # The carried states are read before the first step only: their `init` there, zeros after.
        assert isinstance(self.reward, Reward)
        for name, value in self.reward.initial_state(count).items():
            if name in self._goal_states:
                column = np.zeros((steps, *value.shape), dtype=value.dtype)
                column[0] = value
                inputs[name] = column
        evaluation = self.reward.evaluate_sequences(inputs, lengths, self._goal_states)
        total = np.empty(count)
        total[order] = evaluation.total
        return total

    def _evaluate(self, inputs: dict[str, np.ndarray], n: int) -> EvaluationLike:
        """`reward.evaluate(**inputs)`, into a result kept for the next batch of `n` rows when the reward can."""
        into = getattr(self.reward, "evaluate_into", None)
        new_result = getattr(self.reward, "new_result", None)
        if into is None or new_result is None:
            return self.reward.evaluate(**inputs)
        result = self._result
        if result is None or len(result.total) != n:
            result = self._result = new_result(n)
        evaluation: EvaluationLike = into(result, **inputs)
        return evaluation

    def compute_rewards(
        self, batch_indices: np.ndarray, env_indices: np.ndarray, desired_goals: np.ndarray
    ) -> np.ndarray:
        """The reward of the stored transitions `[batch_indices, env_indices]` for `desired_goals`, float32 `(N,)`.

        What `sample` computes for its batches (from the arrays it gathered
        anyway, so it does not call this).
        """
        next_obs = {k: self.next_observations[k][batch_indices, env_indices] for k in self._next_keys}
        obs = {k: self.observations[k][batch_indices, env_indices] for k in self._prev_keys}
        actions = self.actions[batch_indices, env_indices] if self._needs_action else None
        rows = np.asarray(batch_indices) * self.n_envs + np.asarray(env_indices)
        # Any goal may be given: a reward whose state depends on it replays every row's episode.
        return self._rewards(next_obs, obs, actions, desired_goals, rows, 0)

    # -- sampling -------------------------------------------------------------------------------

    def _valid_indices(self) -> np.ndarray:
        """The flat indices of the transitions of complete episodes: what SB3 scans `ep_length` for on every call.

        Kept until `add` changes `ep_length` (an episode ends, or an old one
        is overwritten), which SB3 does nowhere else (`truncate_last_trajectory`,
        which `load_replay_buffer` calls, ends episodes through
        `_compute_episode_length`). Code that writes `ep_length` itself must
        set `_valid_rows` to None.
        """
        valid = self._valid_rows
        if valid is None:
            valid = np.flatnonzero(self.ep_length > 0)
            if valid.size == 0:
                raise RuntimeError(
                    "Unable to sample before the end of the first episode. We recommend choosing a value "
                    "for learning_starts that is greater than the maximum number of timesteps in the environment."
                )
            self._valid_rows = valid
        return valid

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:  # type: ignore[override]
        """`HerReplayBuffer.sample`: the same draws and the same batch, real samples first."""
        if not self._own_sampling:
            return super().sample(batch_size, env)
        # `np.random.choice(valid, batch_size)`, as SB3 draws it, without choice's argument checks: the
        # legacy generator's streams are frozen, and choice draws exactly this randint.
        valid = self._valid_indices()
        sampled = valid.take(np.random.randint(0, len(valid), size=batch_size))  # noqa: NPY002 (SB3's generator)
        # SB3 relabels the first `n_virtual` draws and returns the others first.
        n_virtual = int(self.her_ratio * batch_size)
        rows = np.concatenate((sampled[n_virtual:], sampled[:n_virtual]))
        goal_rows = self._goal_rows(sampled[:n_virtual])
        goals = _take(self.next_observations["achieved_goal"], goal_rows)
        return self._samples(rows, batch_size - n_virtual, goals, env)

    def _goal_rows(self, rows: np.ndarray) -> np.ndarray:
        """`HerReplayBuffer._sample_goals` on flat indices: the flat index of each row's new goal."""
        n_envs, size = self.n_envs, self.buffer_size
        ep_start = _take(self.ep_start, rows)
        ep_length = _take(self.ep_length, rows)
        strategy = self.goal_selection_strategy
        if strategy == GoalSelectionStrategy.FINAL:
            in_episode = ep_length - 1
        elif strategy == GoalSelectionStrategy.FUTURE:
            current = (rows // n_envs - ep_start) % size
            in_episode = np.random.randint(current, ep_length)  # noqa: NPY002 (SB3's generator)
        elif strategy == GoalSelectionStrategy.EPISODE:
            in_episode = np.random.randint(0, ep_length)  # noqa: NPY002 (SB3's generator)
        else:
            raise ValueError(f"Strategy {strategy} for sampling goals not supported!")
        transition: np.ndarray = (in_episode + ep_start) % size
        if n_envs == 1:
            return transition
        goal_rows: np.ndarray = transition * n_envs + rows % n_envs
        return goal_rows

    def _samples(
        self, rows: np.ndarray, n_real: int, goals: np.ndarray, env: VecNormalize | None
    ) -> DictReplayBufferSamples:
        """The batch of the flat indices `rows`: the first `n_real` with their own goal, the rest with `goals`.

        Each stored array is gathered once, into a fresh array that becomes
        the returned tensor; the reward is evaluated once, on the stored
        (not normalized) values.
        """
        n = len(rows)
        real = rows[:n_real]
        obs: dict[str, np.ndarray] = {}
        next_obs: dict[str, np.ndarray] = {}
        for out, stored in ((obs, self.observations), (next_obs, self.next_observations)):
            for key, array in stored.items():
                if key == "desired_goal":
                    part = np.empty((n, *array.shape[2:]), dtype=array.dtype)
                    _take(array, real, out=part[:n_real])
                    part[n_real:] = goals
                    out[key] = part
                else:
                    out[key] = _take(array, rows)
        actions = _take(self.actions, rows)
        dones = _take(self.dones, rows) * (1 - _take(self.timeouts, rows))
        rewards = self._rewards(next_obs, obs, actions, next_obs["desired_goal"], rows, n_real).reshape(-1, 1)
        # Every array here was made for this batch alone, so on the CPU a tensor can take it over (no
        # copy); what VecNormalize returns is copied, as SB3 copies it.
        tensor: Callable[[np.ndarray], th.Tensor] = th.from_numpy if self._on_cpu else self.to_torch
        normalized = tensor
        if env is not None:
            obs = self._normalize_obs(obs, env)  # type: ignore[assignment]
            next_obs = self._normalize_obs(next_obs, env)  # type: ignore[assignment]
            rewards = self._normalize_reward(rewards, env)
            normalized = self.to_torch
        return DictReplayBufferSamples(
            observations={key: normalized(o) for key, o in obs.items()},
            actions=tensor(actions),
            next_observations={key: normalized(o) for key, o in next_obs.items()},
            dones=tensor(dones).reshape(-1, 1),
            rewards=normalized(rewards),
        )

    def _get_real_samples(
        self, batch_indices: np.ndarray, env_indices: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        rows = batch_indices * self.n_envs + env_indices
        goals = np.empty((0, *self.observations["desired_goal"].shape[2:]), self.observations["desired_goal"].dtype)
        return self._samples(rows, len(rows), goals, env)

    def _get_virtual_samples(
        self, batch_indices: np.ndarray, env_indices: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        # HerReplayBuffer._get_virtual_samples, with the reward computed here instead of by
        # `env.compute_reward` on empty infos.
        rows = batch_indices * self.n_envs + env_indices
        return self._samples(rows, 0, self._sample_goals(batch_indices, env_indices), env)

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
        if self._memory_inputs:
            self._store_memory(infos)
        if self.ep_length[self.pos].any():
            self._valid_rows = None  # SB3 is about to cut the old episode stored here
        super().add(obs, next_obs, action, reward, done, infos)

    def _store_memory(self, infos: list[dict[str, Any]]) -> None:
        """Stores, at the row `add` is about to write, the inputs the episode's memory supplied at step time."""
        for b in self._memory_inputs:
            column = self.memory[b.name]
            for env, info in enumerate(infos):
                try:
                    column[self.pos, env] = info[INPUTS_INFO_KEY][b.name]
                except (KeyError, TypeError):
                    raise RelabelError(
                        f"RewardHerReplayBuffer: reward `{self.reward.name}` reads `{b.name}` ({b.where}), which "
                        f"the episode's memory supplies, and the info of environment {env} has no "
                        f"`{INPUTS_INFO_KEY}[{b.name!r}]`: wrap the environment with rewardc.wrap(env, reward), "
                        "which records it at every step"
                    ) from None

    def _compute_episode_length(self, env_idx: int) -> None:
        self._valid_rows = None  # an episode ends: its rows become valid
        super()._compute_episode_length(env_idx)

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
            if b.from_memory:
                continue  # stored from the infos themselves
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
        for name in _DERIVED:
            del state[name]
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
                if name in state:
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
                if name in state:
                    state[name] = {k: grow(v) for k, v in state[name].items()}
            if "infos" in state:
                infos = np.array([[{} for _ in range(n_envs)] for _ in range(size)])
                infos[:rows] = state["infos"]
                state["infos"] = infos
        if "infos" not in state:
            state["infos"] = np.array([[{} for _ in range(n_envs)] for _ in range(size)])
        state.setdefault("memory", {})  # pickled before the buffer stored memory (no reward had any)
        super().__setstate__(state)
        self._bind()


def _take(array: np.ndarray, rows: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """`array[b, e]` for the flat indices `rows = b * n_envs + e` of a `(buffer_size, n_envs, ...)` array.

    `take` on the flattened rows: for 2048 rows of a `(10000, 1, 10)`
    float64 array, 6 µs, against 40 µs for `array.reshape(-1, 10)[rows]`
    and 56 µs for SB3's `array[b, e]` (numpy 2.4, loaded machine).
    """
    taken: np.ndarray = array.reshape(-1, *array.shape[2:]).take(rows, axis=0, out=out)
    return taken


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
