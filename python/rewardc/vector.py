"""Compiled rewards in vector environments: one kernel call per step for every sub-environment.

`rewardc.wrap(envs, reward)` on a `gymnasium.vector.VectorEnv` returns a
`RewardVectorWrapper` (a `gymnasium.vector.VectorWrapper`), and
`VecRewardWrapper(venv, reward)` wraps a Stable-Baselines3 `VecEnv`. Both
read the inputs of all `num_envs` transitions of a step through the same
`InputBinding` as `rewardc.wrap` on one environment, evaluate them in one
`Reward.evaluate` call, and give what wrapping each sub-environment with
`rewardc.wrap` gives: the same rewards, and the same `reward_terms`,
`is_success`, `env_reward` and `rewardc_inputs` in the infos.

Episode boundaries. A vector environment resets a finished sub-environment
itself, so the observation it returns is not always the state the
transition reached, and the observation before the next step is not always
the state it left:

- Gymnasium, `AutoresetMode.NEXT_STEP` (the default): the step after a done
  returns the reset observation and the environment's reward for it (0) and
  steps nothing. That row keeps the environment's reward and gets no reward
  information, as with per-env wrapping; the next transition's previous
  observation is the reset one.
- Gymnasium, `AutoresetMode.SAME_STEP`: a done row returns the reset
  observation; the transition's reward is computed from
  `info["final_obs"]` and `info["final_info"]`, and its reward information
  goes in `info["final_info"]`, where per-env wrapping puts it.
- Gymnasium, `AutoresetMode.DISABLED`: the caller resets finished rows with
  `reset(options={"reset_mask": ...})`; every step row is a transition.
- Stable-Baselines3: a done row's reward is computed from
  `info["terminal_observation"]`.

In every mode the `prev.NAME` inputs of a `shaping` potential read the
observation that started the transition, never one of an earlier episode.

A reward with memory (`state`, a machine, `prev.action`, `episode.*`) is
kept per sub-environment (`rewardc.memory.EpisodeMemory`), and each row's
starts again where its episode does: at `reset()` (the rows of its
`reset_mask`), on a NEXT_STEP reset step (which is no transition, so it
does not advance the memory), and right after a SAME_STEP or SB3 done row's
transition.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper

from .binding import INPUTS_INFO_KEY, BoundInput, VectorBinding, VectorRewardMixin
from .protocols import EvaluationLike, RewardLike

__all__ = ["RewardVectorWrapper"]

_SUPPORTED_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED)


def _autoreset_mode(env: VectorEnv[Any, Any, Any]) -> AutoresetMode:
    mode = env.metadata.get("autoreset_mode")
    try:
        mode = AutoresetMode(mode)
    except ValueError:
        raise ValueError(
            f"rewardc.wrap: the vector environment {env} reports autoreset mode {mode!r} in "
            "`metadata['autoreset_mode']`, so rewardc cannot tell which observations start an episode; "
            f"set it to one of {', '.join(m.name for m in _SUPPORTED_MODES)} (gymnasium.vector.AutoresetMode)"
        ) from None
    if mode not in _SUPPORTED_MODES:  # pragma: no cover - every mode gymnasium 1.x has is supported
        raise ValueError(f"rewardc.wrap: autoreset mode {mode.name} is not supported")
    return mode


class _Rows:
    """The rows an info write covers: the `_KEY` mask to record (read-only, shared by the keys of one
    write, so that no caller can change one key's mask through another's) and the other rows' indices."""

    __slots__ = ("mask", "others", "others_2d")

    def __init__(self, rows: npt.NDArray[np.bool_]):
        self.mask = rows.copy()
        self.mask.flags.writeable = False
        others = ~rows
        self.others = others.nonzero()[0]
        #: The other rows as a `(N, 1)` mask, for `copyto(where=)` on `(N, K)` values (faster than indices).
        self.others_2d = others.reshape(-1, 1)


def _put(target: dict[str, Any], key: str, values: npt.NDArray[Any], rows: _Rows) -> None:
    """Sets `target[key]` to `values` on `rows` and marks them in `target["_" + key]`, as gymnasium's vector
    environments merge the sub-environments' infos (the other rows keep what they had, or are zero/None)."""
    mask_key = "_" + key
    old, old_mask = target.get(key), target.get(mask_key)
    if old is None and old_mask is None:  # the usual case: a key only the wrapper writes
        merged = values.copy()
        merged[rows.others] = None if merged.dtype == object else 0
        target[key], target[mask_key] = merged, rows.mask
        return
    merged = np.full(values.shape, None, dtype=object) if values.dtype == object else np.zeros_like(values)
    if isinstance(old, np.ndarray) and old.shape == values.shape:
        # The rows left out keep what the environment's own info had there, where it fits.
        with contextlib.suppress(TypeError, ValueError):
            merged[...] = old
    merged[rows.mask] = values[rows.mask]
    target[key] = merged
    target[mask_key] = rows.mask if old_mask is None else np.logical_or(old_mask, rows.mask)


def _put_dict(target: dict[str, Any], key: str, values: dict[str, npt.NDArray[Any]], rows: _Rows) -> None:
    """`_put` for a dict-valued key (`reward_terms`, `rewardc_inputs`): each entry, and the dict's own mask."""
    old = target.get(key)
    sub: dict[str, Any] = dict(old) if isinstance(old, Mapping) else {}
    for name, column in values.items():
        _put(sub, name, column, rows)
    target[key] = sub
    old_mask = target.get("_" + key)
    target["_" + key] = rows.mask if old_mask is None else np.logical_or(old_mask, rows.mask)


class RewardVectorWrapper(VectorRewardMixin, VectorWrapper):
    """A gymnasium vector environment whose rewards come from a compiled rewardc `Reward`.

    `step` returns float64 rewards and adds, in gymnasium's vector info
    layout (an array per key, with an `_KEY` mask of the rows that have it),
    `env_reward`, `reward_terms` (term name -> array), `is_success` (when the
    reward declares success) and `rewardc_inputs`, exactly as the infos of a
    vector environment of `rewardc.wrap`-ped sub-environments hold them. All
    rows are evaluated in one kernel call. Episode boundaries follow the
    environment's `metadata["autoreset_mode"]` (see `rewardc.vector`).
    """

    def __init__(self, env: VectorEnv[Any, Any, Any], reward: RewardLike, *, her: bool = False):
        super().__init__(env)
        self._mode = _autoreset_mode(env)
        self._batch = VectorBinding(reward, env.single_observation_space, env.single_action_space, env.num_envs, her)
        # NEXT_STEP: the rows whose next step is a reset, not a transition, and whether there is one.
        # `_no_rows` (read-only) stands for "none" on the steps without a done, so that they build no mask.
        self._no_rows = np.zeros(env.num_envs, dtype=np.bool_)
        self._no_rows.flags.writeable = False
        self._autoreset = self._no_rows
        self._pending = False
        # The `_KEY` mask of every key on a step where every row has every key: one array, read-only so
        # that no caller can change the masks of later steps through it; the masks of the entries of
        # `reward_terms` and `rewardc_inputs` on such a step, built once.
        self._every_row = np.ones(env.num_envs, dtype=np.bool_)
        self._every_row.flags.writeable = False
        self._term_masks = dict.fromkeys(("_" + name for name in self._batch.term_names), self._every_row)
        self._input_masks = dict.fromkeys(("_" + b.name for b in self._batch.beyond_goals), self._every_row)
        # Every key the wrapper writes into an info dict: a dict with none of them needs no merge.
        written = ("env_reward", "reward_terms", "is_success", INPUTS_INFO_KEY)
        self._written_keys = frozenset(written + tuple("_" + key for key in written))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        mask = None if options is None else options.get("reset_mask")
        obs, infos = self.env.reset(seed=seed, options=options)
        if mask is None:
            self._autoreset = self._no_rows
            self._batch.remember(obs)
        else:
            mask = np.asarray(mask, dtype=np.bool_)
            self._autoreset = self._autoreset & ~mask
            self._batch.remember(obs, mask)
        if self._batch.memory is not None:
            self._batch.memory.reset(mask)
        self._pending = bool(self._autoreset.any())
        return obs, infos

    def step(self, actions: Any) -> tuple[Any, npt.NDArray[np.float64], Any, Any, dict[str, Any]]:
        batch = self._batch
        obs, env_rewards, terminations, truncations, infos = self.env.step(actions)
        env_rewards = np.asarray(env_rewards, dtype=np.float64)
        # `steps`: the rows that are transitions (None: all); `finals`: those whose returned observation is
        # a reset one, the transition's own being in `final_obs` (None: none). `count_nonzero` tells a
        # step without a done in a fraction of what `ndarray.any` costs (a Python-level method).
        steps: npt.NDArray[np.bool_] | None = None
        finals: npt.NDArray[np.bool_] | None = None
        memory = batch.memory
        done = np.count_nonzero(terminations) or np.count_nonzero(truncations)
        if self._mode is AutoresetMode.NEXT_STEP:
            if self._pending:
                steps = ~self._autoreset
                # Reset rows: their previous observation is their own reset one, so no input of the
                # (discarded) evaluation spans two episodes; their memory starts the new episode, which
                # this step (no transition) does not advance.
                batch.remember(obs, self._autoreset)
                if memory is not None:
                    memory.reset(self._autoreset)
            self._pending = bool(done)
            self._autoreset = np.logical_or(terminations, truncations) if done else self._no_rows
        elif self._mode is AutoresetMode.SAME_STEP and done:
            finals = np.logical_or(terminations, truncations)

        if steps is None and finals is None:
            # Every row is a transition to the observation returned: the common step.
            info_values = self._info_values(infos, None, None) if batch.info_inputs else None
            inputs, ev = batch.evaluate(obs, actions, info_values, terminations, truncations)
            if memory is not None:
                memory.advance(ev, actions)
            self._add_every(infos, ev, env_rewards, inputs)
            batch.remember(obs)
            return obs, ev.total, terminations, truncations, infos

        next_obs = obs
        if finals is not None:
            rows = np.flatnonzero(finals)
            next_obs = batch.final_obs(obs, rows, [infos["final_obs"][i] for i in rows])
        info_values = self._info_values(infos, steps, finals) if batch.info_inputs else None
        inputs, ev = batch.evaluate(next_obs, actions, info_values, terminations, truncations)
        if memory is not None:
            # NEXT_STEP: only the transitions advance; SAME_STEP: the finished rows' new episodes start now.
            memory.advance(ev, actions, steps)
            if finals is not None:
                memory.reset(finals)
        rewards = ev.total
        if steps is not None:
            rewards = np.where(steps, rewards, env_rewards)
            self._add_results(infos, ev, env_rewards, inputs, steps)
        else:
            assert finals is not None
            self._add_results(infos, ev, env_rewards, inputs, ~finals)
            self._add_results(infos.setdefault("final_info", {}), ev, env_rewards, inputs, finals)
        batch.remember(obs)
        return obs, rewards, terminations, truncations, infos

    def _info_values(
        self, infos: dict[str, Any], steps: npt.NDArray[np.bool_] | None, finals: npt.NDArray[np.bool_] | None
    ) -> dict[str, Any]:
        """The `info.NAME` values of every row (`steps`: of those rows), each from its transition's info."""
        batch = self._batch
        values: dict[str, Any] = {}
        top_rows = steps if finals is None else ~finals
        for b in batch.info_inputs:
            key = b.source.key
            assert key is not None
            column = self._info_column(infos, key, top_rows, b)
            if finals is not None:
                from_final = self._info_column(infos.get("final_info", {}), key, finals, b)
                column = np.where(finals.reshape((-1,) + (1,) * (column.ndim - 1)), from_final, column)
            values[key] = column
        return values

    def _info_column(
        self, infos: Mapping[str, Any], key: str, rows: npt.NDArray[np.bool_] | None, b: BoundInput
    ) -> npt.NDArray[np.float64]:
        """`infos[key]`, which every row of `rows` (None: all) must have."""
        if rows is not None and not np.count_nonzero(rows):
            return np.zeros(self._batch.num_envs)
        mask = infos.get("_" + key)
        if mask is None or (
            np.count_nonzero(mask) != mask.size if rows is None else np.count_nonzero(np.greater(rows, mask))
        ):
            raise self._batch.missing_info(b, infos)
        return np.asarray(infos[key], dtype=np.float64)

    def _beyond_goals(self, inputs: dict[str, Any]) -> dict[str, npt.NDArray[Any]]:
        """The `rewardc_inputs` columns, fresh arrays as gymnasium merges one value per sub-environment (the
        float inputs were read as such); bool values are Python bools in an object array, as it merges them."""
        batch = self._batch
        columns = {name: inputs[name] for name in batch.fresh_beyond}
        for name in batch.bool_beyond:
            columns[name] = inputs[name].astype(object)
        return columns

    def _add_every(
        self, infos: dict[str, Any], ev: EvaluationLike, env_rewards: npt.NDArray[np.float64], inputs: dict[str, Any]
    ) -> None:
        """Writes the reward information of every row into `infos` (a vector info dict)."""
        batch = self._batch
        mask = self._every_row
        infos["env_reward"] = env_rewards
        infos["_env_reward"] = mask
        values = ev.terms
        terms: dict[str, Any] = {name: values[name] for name in batch.term_names}
        terms.update(self._term_masks)
        infos["reward_terms"] = terms
        infos["_reward_terms"] = mask
        success = ev.success
        if success is not None:
            infos["is_success"] = success.astype(np.float64)
            infos["_is_success"] = mask
        if batch.beyond_goals:
            columns: dict[str, Any] = self._beyond_goals(inputs)
            columns.update(self._input_masks)
            infos[INPUTS_INFO_KEY] = columns
            infos["_" + INPUTS_INFO_KEY] = mask

    def _add_results(
        self,
        target: dict[str, Any],
        ev: EvaluationLike,
        env_rewards: npt.NDArray[np.float64],
        inputs: dict[str, Any],
        rows: npt.NDArray[np.bool_],
    ) -> None:
        """Writes the reward information of `rows` into `target` (a vector info dict), keeping the other rows."""
        if not np.count_nonzero(rows):
            return
        batch = self._batch
        written = _Rows(rows)
        if target.keys().isdisjoint(self._written_keys):
            self._add_new(target, ev, env_rewards, inputs, written)
            return
        _put(target, "env_reward", env_rewards, written)
        _put_dict(target, "reward_terms", {name: ev.terms[name] for name in batch.term_names}, written)
        if ev.success is not None:
            _put(target, "is_success", ev.success.astype(np.float64), written)
        if batch.beyond_goals:
            _put_dict(target, INPUTS_INFO_KEY, self._beyond_goals(inputs), written)

    def _add_new(
        self,
        target: dict[str, Any],
        ev: EvaluationLike,
        env_rewards: npt.NDArray[np.float64],
        inputs: dict[str, Any],
        rows: _Rows,
    ) -> None:
        """`_add_results` into a `target` that has none of the keys (the usual case): `_put` on each
        key, with nothing to merge (the other rows are zero, or None in an object array)."""
        batch, mask, others = self._batch, rows.mask, rows.others
        merged = env_rewards.copy()
        merged[others] = 0
        target["env_reward"] = merged
        target["_env_reward"] = mask
        values = ev.terms
        terms: dict[str, Any] = {}
        for name in batch.term_names:
            terms[name] = merged = values[name].copy()
            merged[others] = 0
        terms.update(dict.fromkeys(self._term_masks, mask))
        target["reward_terms"] = terms
        target["_reward_terms"] = mask
        success = ev.success
        if success is not None:
            merged = success.astype(np.float64)
            merged[others] = 0
            target["is_success"] = merged
            target["_is_success"] = mask
        if batch.beyond_goals:
            columns: dict[str, Any] = {}
            for name, vector in zip(batch.fresh_beyond, batch.fresh_is_vector, strict=True):
                columns[name] = merged = inputs[name].copy()
                if vector:
                    np.copyto(merged, 0.0, where=rows.others_2d)
                else:
                    merged[others] = 0
            for name in batch.bool_beyond:
                columns[name] = merged = inputs[name].astype(object)
                merged[others] = None
            columns.update(dict.fromkeys(self._input_masks, mask))
            target[INPUTS_INFO_KEY] = columns
            target["_" + INPUTS_INFO_KEY] = mask
