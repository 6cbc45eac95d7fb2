"""A ``.reward`` in a MuJoCo Playground env's jitted step: ``rewardc.playground.with_reward``.

::

    from mujoco_playground import registry
    import rewardc, rewardc.playground
    env = registry.load("CartpoleBalance", config_overrides={"impl": "jax"})
    env = rewardc.playground.with_reward(env, rewardc.load("rewards/playground/CartpoleBalance.reward"))
    state = jax.jit(env.reset)(key)
    state = jax.jit(env.step)(state, action)   # state.reward: the .reward's total (float32)

The returned env is a Playground ``Wrapper``: Brax's trainers and Playground's
``wrap_for_brax_training`` take it as they take the env. Its ``step`` runs the env's step (its
physics, observation and termination are unchanged), then computes the reward from the new
state with :func:`rewardc.jax.compile`, traced into the same step: ``state.reward`` becomes the
reward's total as a float32 scalar per env, and each term is put into ``state.metrics`` under
the env's naming, ``"reward/TERM"`` (``reset`` adds those keys, so the state's structure is the
same before and after a step). The env's own metrics stay; with ``env_reward_metric=KEY`` the
env's own reward of the step is kept too, in ``state.metrics[KEY]`` (to judge a variant reward on
the env's scale, or to check that a ``.reward`` equals it).

Inputs are read by their ``from`` clause: MuJoCo state (``qpos.NAME``, ``sensor.NAME``,
``xmat.NAME``, ...) from the new ``mjx.Data`` through :mod:`rewardc.mujoco`, resolved against
the env's ``mj_model`` when ``with_reward`` is called; ``action[A:B]`` from the step's action;
``observation[A:B]`` from the new observation (an array, or the ``"state"`` entry of a dict
observation) and ``prev.observation[A:B]`` from the one before the step; ``info.KEY`` from the
new state's info. Goal sources have no meaning in a Playground env and are an error.

A reward with memory (``state``, ``prev.action[A:B]``, ``episode.*``, a ``machine``) keeps it in
``state.info["rewardc"]``, a pytree that ``reset`` fills with the initial values (each state's
``init``, each previous action's ``init`` or zeros, step 0) and ``step`` replaces with the kernel's
new values: traced, per env under ``vmap``, no host round trip. An episode starts at ``reset``
and, under Brax's and Playground's training wrappers (``wrap_for_brax_training``: an
``EpisodeWrapper`` and an auto-reset wrapper outside this one), wherever the step counter those
wrappers keep in ``state.info["steps"]`` is 0: the auto-reset wrapper zeroes it before the step
that follows a done, so the memory of an env that was reset starts again, in the same step, while
the others go on. ``episode.step`` is that counter (this wrapper's own when the env is stepped
bare), ``episode.terminated`` the env's ``done``, and ``episode.truncated`` whether the step
reaches ``episode_length`` (the ``EpisodeWrapper``'s rule) without terminating: a reward that
reads it needs ``with_reward(..., episode_length=N)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import jax
import jax.numpy as jnp
from mujoco_playground import State, wrapper

from . import mujoco as rmujoco
from .reward import Reward

__all__ = ["MEMORY_KEY", "RewardWrapper", "metric_name", "with_reward"]

#: The ``state.info`` key under which a reward with memory keeps it.
MEMORY_KEY = "rewardc"

#: ``compile(reward) -> f(inputs, params=None)``, as :func:`rewardc.jax.compile`.
Compiler = Callable[[Reward], Callable[..., Any]]


def metric_name(term: str) -> str:
    """The ``state.metrics`` key of a term: Playground's ``reward/NAME``."""
    return f"reward/{term}"


def _state_obs(obs: Any) -> Any:
    if isinstance(obs, Mapping):
        if "state" not in obs:
            raise rmujoco.MujocoSourceError(
                f"the env's observation is a dict without a `state` entry ({sorted(obs)}); "
                "read MuJoCo state by name instead"
            )
        return obs["state"]
    return obs


class _Memory:
    """What a reward remembers between steps, as a pytree for ``state.info[MEMORY_KEY]``:
    ``{"inputs": {NAME: value}, "step": int32}``, one value per remembered input (a state, named
    like it, or a ``prev.action`` input), float32 or bool, in the env's batch shape."""

    def __init__(self, reward: Reward) -> None:
        # Each remembered input's value at an episode's start, for one env: arrays (1, ...).
        initial = reward.initial_memory(1)
        self.initial = {
            name: jnp.asarray(v[0], jnp.bool_ if v.dtype == bool else jnp.float32) for name, v in initial.items()
        }
        # The `prev.action` inputs: name -> (start, end, scalar).
        self.actions = {
            i.name: (int(i.source.start or 0), int(i.source.end or 0), i.type == "scalar")
            for i in reward.inputs
            if i.source is not None and i.source.kind == "action" and i.source.prev
        }
        self.empty = (
            not self.initial
            and not self.actions
            and not any(i.source is not None and i.source.kind == "episode" for i in reward.inputs)
        )

    def reset(self, batch: tuple[int, ...]) -> dict[str, Any]:
        values = {name: jnp.broadcast_to(v, batch + v.shape) for name, v in self.initial.items()}
        return {"inputs": values, "step": jnp.zeros(batch, jnp.int32)}

    def before(self, memory: Mapping[str, Any], fresh: jax.Array) -> dict[str, Any]:
        """The remembered inputs' values before the step: the initial ones where ``fresh``."""
        out = {}
        for name, value in memory["inputs"].items():
            init = self.initial[name]
            where = jnp.reshape(fresh, jnp.shape(fresh) + (1,) * init.ndim)
            out[name] = jnp.where(where, init, value)
        return out

    def after(self, state: Mapping[str, Any], action: jax.Array, step: jax.Array) -> dict[str, Any]:
        """The memory after the step: the kernel's new state values and this step's action."""
        values = {}
        for name, init in self.initial.items():
            if name in self.actions:
                start, end, scalar = self.actions[name]
                new = action[..., start] if scalar else action[..., start:end]
            else:
                new = state[name]
            values[name] = jnp.asarray(new, init.dtype)
        return {"inputs": values, "step": jnp.asarray(step, jnp.int32)}


class RewardWrapper(wrapper.Wrapper):  # type: ignore[misc]
    """A Playground env whose step computes a ``.reward``: see :func:`with_reward`."""

    def __init__(
        self,
        env: Any,
        reward: Reward,
        fn: Callable[..., Any],
        env_reward_metric: str | None = None,
        episode_length: int | None = None,
    ) -> None:
        super().__init__(env)
        self.reward = reward
        self._fn = fn
        self._env_reward_metric = env_reward_metric
        self._mujoco = rmujoco.bind(reward, env.mj_model)
        self._terms = tuple(reward.term_names)
        clash = [t for t in self._terms if metric_name(t) == env_reward_metric]
        if clash:
            raise ValueError(f"env_reward_metric `{env_reward_metric}` is the metric of term `{clash[0]}`")
        self._readers: list[tuple[str, Callable[[State, State, jax.Array], Any]]] = []
        self._episode: list[tuple[str, str]] = []
        self._episode_length = episode_length
        self._memory = _Memory(reward)
        for inp in reward.inputs:
            src = inp.source
            if src is None:
                raise rmujoco.MujocoSourceError(
                    f"input `{inp.name}` has no `from` clause: a Playground env cannot fill it"
                )
            if rmujoco.is_mujoco(src):
                continue
            scalar = inp.type == "scalar"
            if src.kind == "action" and src.prev:
                continue
            if src.kind == "action" or src.kind == "observation":
                start, end = int(src.start or 0), int(src.end or 0)
                self._readers.append((inp.name, _slice_reader(src.kind, src.prev, start, end, scalar)))
            elif src.kind == "info":
                self._readers.append((inp.name, _info_reader(str(src.key))))
            elif src.kind == "episode":
                if src.field == "truncated" and episode_length is None:
                    raise ValueError(
                        f"input `{inp.name}` reads `episode.truncated`: give `with_reward(..., episode_length=N)`, "
                        "the episode length the training wrapper truncates at"
                    )
                self._episode.append((inp.name, str(src.field)))
            elif src.kind == "state":
                continue
            else:
                raise rmujoco.MujocoSourceError(
                    f"input `{inp.name}` reads `{src}`, which a Playground env does not have"
                )

    def inputs(self, prev: State, new: State, action: jax.Array) -> dict[str, Any]:
        """The reward's inputs for the step from ``prev`` to ``new`` under ``action``.

        For a reward with memory, the values it remembers are those of ``prev.info["rewardc"]``
        (the initial ones where ``prev`` starts an episode), and ``episode.*`` those of this step.
        """
        values = dict(self._mujoco.read(new.data))
        for name, read in self._readers:
            values[name] = read(prev, new, action)
        if self._memory.empty:
            return values
        fresh, step = self._episode_start(prev)
        values.update(self._memory.before(prev.info[MEMORY_KEY], fresh))
        for name, field in self._episode:
            values[name] = self._episode_value(field, step, new)
        return values

    def _episode_start(self, prev: State) -> tuple[jax.Array, jax.Array]:
        """Whether ``prev`` starts an episode, and the index of the step from it in its episode."""
        own = prev.info[MEMORY_KEY]["step"]
        steps = prev.info.get("steps")
        if steps is None:
            return own == 0, own
        # The training wrappers' counter, zeroed by the auto-reset wrapper before this step
        # where the step before ended its episode.
        return steps == 0, jnp.asarray(steps, jnp.int32)

    def _episode_value(self, field: str, step: jax.Array, new: State) -> jax.Array:
        terminated = jnp.asarray(new.done, jnp.float32) != 0
        if field == "step":
            return jnp.asarray(step, jnp.float32)
        if field == "terminated":
            return terminated
        assert self._episode_length is not None  # checked when the wrapper was built
        return (step + 1 >= self._episode_length) & ~terminated

    def reset(self, rng: jax.Array) -> State:
        state = self.env.reset(rng)
        if not self._memory.empty:
            info = dict(state.info)
            info[MEMORY_KEY] = self._memory.reset(jnp.shape(state.reward))
            state = state.replace(info=info)
        metrics = dict(state.metrics)
        zero = jnp.zeros(jnp.shape(state.reward), jnp.float32)
        for t in self._terms:
            metrics[metric_name(t)] = zero
        if self._env_reward_metric is not None:
            metrics[self._env_reward_metric] = zero
        return state.replace(reward=zero, metrics=metrics)

    def step(self, state: State, action: jax.Array) -> State:
        new = self.env.step(state, action)
        out = self._fn(self.inputs(state, new, action))
        if not self._memory.empty:
            info = dict(new.info)
            _, step = self._episode_start(state)
            info[MEMORY_KEY] = self._memory.after(out.state, action, step + 1)
            new = new.replace(info=info)
        metrics = dict(new.metrics)
        for t in self._terms:
            metrics[metric_name(t)] = jnp.asarray(out.terms[t], jnp.float32)
        if self._env_reward_metric is not None:
            metrics[self._env_reward_metric] = jnp.asarray(new.reward, jnp.float32)
        return new.replace(reward=jnp.asarray(out.total, jnp.float32), metrics=metrics)


def _info_reader(key: str) -> Callable[[State, State, jax.Array], Any]:
    def read(before: State, new: State, action: jax.Array) -> Any:
        return new.info[key]

    return read


def _slice_reader(
    kind: str, prev: bool, start: int, end: int, scalar: bool
) -> Callable[[State, State, jax.Array], Any]:
    def read(before: State, new: State, action: jax.Array) -> Any:
        arr = action if kind == "action" else _state_obs(before.obs if prev else new.obs)
        return arr[..., start] if scalar else arr[..., start:end]

    return read


def with_reward(
    env: Any,
    reward: Reward,
    *,
    compile: Compiler | None = None,
    env_reward_metric: str | None = None,
    episode_length: int | None = None,
) -> RewardWrapper:
    """``env`` (a Playground ``MjxEnv``) with ``reward`` in place of its own reward.

    ``compile`` turns the reward into ``f(inputs, params=None)``; it is :func:`rewardc.jax.compile`
    unless given. ``env_reward_metric``, when given, is the ``state.metrics`` key under which the
    env's own reward of each step is kept (float32, as ``state.reward``). ``episode_length`` is
    the length at which the training wrapper truncates episodes, needed by a reward that reads
    ``episode.truncated`` (the module's docstring says how memory is kept). Raises :class:`rewardc.mujoco.MujocoSourceError` when a source names what the
    env's model does not have, or reads what a Playground env has not.
    """
    if compile is None:
        from . import jax as rjax

        compile = rjax.compile
    return RewardWrapper(env, reward, compile(reward), env_reward_metric, episode_length)
