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
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import jax
import jax.numpy as jnp
from mujoco_playground import State, wrapper

from . import mujoco as rmujoco
from .reward import Reward

__all__ = ["RewardWrapper", "metric_name", "with_reward"]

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


class RewardWrapper(wrapper.Wrapper):  # type: ignore[misc]
    """A Playground env whose step computes a ``.reward``: see :func:`with_reward`."""

    def __init__(self, env: Any, reward: Reward, fn: Callable[..., Any], env_reward_metric: str | None = None) -> None:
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
        for inp in reward.inputs:
            src = inp.source
            if src is None:
                raise rmujoco.MujocoSourceError(
                    f"input `{inp.name}` has no `from` clause: a Playground env cannot fill it"
                )
            if rmujoco.is_mujoco(src):
                continue
            scalar = inp.type == "scalar"
            if src.kind == "action" or src.kind == "observation":
                start, end = int(src.start or 0), int(src.end or 0)
                self._readers.append((inp.name, _slice_reader(src.kind, src.prev, start, end, scalar)))
            elif src.kind == "info":
                self._readers.append((inp.name, _info_reader(str(src.key))))
            else:
                raise rmujoco.MujocoSourceError(
                    f"input `{inp.name}` reads `{src}`, which a Playground env does not have"
                )

    def inputs(self, prev: State, new: State, action: jax.Array) -> dict[str, Any]:
        """The reward's inputs for the step from ``prev`` to ``new`` under ``action``."""
        values = dict(self._mujoco.read(new.data))
        for name, read in self._readers:
            values[name] = read(prev, new, action)
        return values

    def reset(self, rng: jax.Array) -> State:
        state = self.env.reset(rng)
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
    env: Any, reward: Reward, *, compile: Compiler | None = None, env_reward_metric: str | None = None
) -> RewardWrapper:
    """``env`` (a Playground ``MjxEnv``) with ``reward`` in place of its own reward.

    ``compile`` turns the reward into ``f(inputs, params=None)``; it is :func:`rewardc.jax.compile`
    unless given. ``env_reward_metric``, when given, is the ``state.metrics`` key under which the
    env's own reward of each step is kept (float32, as ``state.reward``). Raises :class:`rewardc.mujoco.MujocoSourceError` when a source names what the
    env's model does not have, or reads what a Playground env has not.
    """
    if compile is None:
        from . import jax as rjax

        compile = rjax.compile
    return RewardWrapper(env, reward, compile(reward), env_reward_metric)
