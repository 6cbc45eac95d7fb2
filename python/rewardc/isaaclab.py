"""A ``.reward``'s terms as Isaac Lab reward terms: ``rewardc.isaaclab.reward_terms``.

::

    from isaaclab.managers import RewardTermCfg
    import rewardc, rewardc.isaaclab as ril

    reward = rewardc.load("reach.reward")
    inputs = {
        "ee": lambda env: env.scene["robot"].data.body_pos_w[:, 7],   # (num_envs, 3)
        "goal": ril.observation_term("policy", "target_pos"),         # an observation term by name
    }
    env_cfg.rewards = ril.reward_term_cfgs(reward, inputs, RewardTermCfg)

A manager-based Isaac Lab env computes its reward in its ``RewardManager``: for every term of
its config it calls ``func(env, **params)``, which returns a tensor of shape ``(num_envs,)``,
multiplies it by ``weight`` and by the env's step ``dt``, and adds the products
(``RewardManager.compute(dt)``); a term whose weight is 0 is not called. :func:`reward_terms`
gives one entry per term of the reward, in the file's order, with those three fields:

- ``func(env, **params)`` reads every input of the reward from the env through ``inputs``
  (input name → ``callable(env)`` returning a tensor ``(num_envs, ...)``), computes the reward
  with :func:`rewardc.torch.compile` and returns the term's value. The inputs are read and the
  reward computed once per env step for all the terms: the result is kept until the env's
  ``common_step_counter`` (which Isaac Lab advances before it computes the reward) or the params
  change. An env without that counter gets the reward computed at every call.
- ``weight``: a term of a ``.reward`` carries its coefficients in its expression (``term
  effort = -0.01 * dot(a, a)``), so every entry's weight is ``weight`` (1.0 unless given) and the
  manager's reward of a step is ``weight * dt * total``. Pass ``weight=1 / env_cfg.sim.dt /
  env_cfg.decimation`` (one over the step ``dt``) for it to be the file's ``total``.
- ``params``: the reward's params to override, by name (``{"threshold": 0.02}``), passed to
  ``func`` as keywords. ``func``'s signature names every param of the reward with the file's
  value as default, so Isaac Lab's check that a term's params match its function's arguments
  rejects an unknown name; a concrete value is checked as :meth:`rewardc.Reward.with_params`
  does.

The terms compute in the inputs' dtype (Isaac Lab's state is float32); bool inputs are true
where non-zero. ``prev.NAME`` inputs (``shaping`` terms, ``prev.`` sources) are read like any
other and need a reader for their name. :func:`reward_term_cfgs` builds the entries as a given
config class (Isaac Lab's ``RewardTermCfg``), in a dict that ``RewardManager`` takes as its
config.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

import torch

from rewardc import torch as rtorch
from rewardc.emitted import RewardFunction
from rewardc.reward import Reward

__all__ = ["InputReader", "RewardTerm", "observation_term", "reward_term_cfgs", "reward_terms"]

#: Reads one input of the reward from an Isaac Lab env: ``(num_envs, ...)`` as a tensor.
InputReader = Callable[[Any], Any]

Cfg = TypeVar("Cfg")


@dataclass(frozen=True)
class RewardTerm:
    """One term of a reward in Isaac Lab's ``RewardTermCfg`` shape: ``func``, ``weight``, ``params``."""

    #: ``func(env, **params) -> torch.Tensor`` of shape ``(num_envs,)``: the term's value.
    func: TermFunction
    #: What Isaac Lab's ``RewardManager`` multiplies the value by (and by ``dt``).
    weight: float
    #: The reward's params to override, passed to ``func`` as keywords.
    params: dict[str, Any] = field(default_factory=dict)


class _Evaluator:
    """Reads the inputs from an env and computes the reward, once per env step for every term."""

    def __init__(self, reward: Reward, inputs: Mapping[str, InputReader]) -> None:
        declared = [inp.name for inp in reward.inputs]
        missing = [name for name in declared if name not in inputs]
        if missing:
            raise KeyError(
                f"reward `{reward.name}` reads input `{missing[0]}`, which `inputs` does not map to a reader "
                f"(the reward's inputs: {', '.join(declared)})"
            )
        unknown = sorted(set(inputs) - set(declared))
        if unknown:
            raise KeyError(f"reward `{reward.name}` has no input `{unknown[0]}` (its inputs: {', '.join(declared)})")
        self.reward = reward
        self._readers = {name: inputs[name] for name in declared}
        self._fn: RewardFunction = rtorch.compile(reward)
        self._key: tuple[Any, ...] | None = None
        self._out: Any = None

    def __call__(self, env: Any, params: Mapping[str, Any]) -> Any:
        step = getattr(env, "common_step_counter", None)
        key = None if step is None else (id(env), int(step), _params_key(params))
        if key is not None and key == self._key:
            return self._out
        values = {name: read(env) for name, read in self._readers.items()}
        out = self._fn(values, params or None)
        self._key, self._out = key, out
        return out


def _params_key(params: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    # Numbers by value; anything else (a tensor, a tuple of tensors) by identity.
    return tuple(
        (name, value if isinstance(value, (bool, int, float)) else ("id", id(value)))
        for name, value in sorted(params.items())
    )


class TermFunction:
    """A reward term as Isaac Lab calls it: ``term(env, **params) -> torch.Tensor (num_envs,)``.

    Its signature (``inspect.signature``) is ``(env, *, PARAM=DEFAULT, ...)`` over the reward's
    params, which is what Isaac Lab's manager checks a term's ``params`` against.
    """

    def __init__(self, evaluator: _Evaluator, term: str) -> None:
        self._evaluator = evaluator
        self.term = term
        self.__name__ = f"{evaluator.reward.name}.{term}"
        self.__qualname__ = self.__name__
        env = inspect.Parameter("env", inspect.Parameter.POSITIONAL_OR_KEYWORD)
        params = [
            inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=value)
            for name, value in evaluator.reward.params.items()
        ]
        self.__signature__ = inspect.Signature([env, *params], return_annotation=torch.Tensor)

    def __call__(self, env: Any, **params: Any) -> torch.Tensor:
        unknown = [name for name in params if name not in self._evaluator.reward.params]
        if unknown:
            raise TypeError(
                f"reward term `{self.__name__}` got an unknown param `{unknown[0]}` "
                f"(the reward's params: {', '.join(self._evaluator.reward.params) or 'none'})"
            )
        value: torch.Tensor = self._evaluator(env, params).terms[self.term]
        return value

    def __repr__(self) -> str:
        return f"<rewardc term {self.__name__}>"


def reward_terms(
    reward: Reward,
    inputs: Mapping[str, InputReader],
    *,
    weight: float = 1.0,
    params: Mapping[str, Any] | None = None,
) -> dict[str, RewardTerm]:
    """Every term of ``reward`` as a :class:`RewardTerm` (``func``, ``weight``, ``params``), by name.

    ``inputs`` maps each input the reward declares (``prev.NAME`` included) to a reader
    ``callable(env) -> tensor (num_envs, ...)``: a lambda over the env's scene, or
    :func:`observation_term`. A declared input without a reader, or a reader for no declared
    input, is a ``KeyError``. ``weight`` is every entry's weight (see the module's doc for the
    manager's ``dt``); ``params`` the reward's params to override, in every entry (checked now,
    as :meth:`rewardc.Reward.with_params` does: ``rewardc.CompileError`` when the checker would
    reject them).
    """
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not math.isfinite(weight):
        raise ValueError(f"`weight` must be a finite number, not {weight!r}")
    given = dict(params or {})
    if given:
        reward.with_params(**{k: _to_python(v) for k, v in given.items()})
    evaluator = _Evaluator(reward, inputs)
    return {
        term: RewardTerm(func=TermFunction(evaluator, term), weight=float(weight), params=dict(given))
        for term in reward.term_names
    }


def reward_term_cfgs(
    reward: Reward,
    inputs: Mapping[str, InputReader],
    cfg: Callable[..., Cfg],
    *,
    weight: float = 1.0,
    params: Mapping[str, Any] | None = None,
) -> dict[str, Cfg]:
    """:func:`reward_terms` as ``cfg(func=..., weight=..., params=...)`` each (Isaac Lab's ``RewardTermCfg``).

    The dict is a config that Isaac Lab's ``RewardManager`` takes as it is (``env_cfg.rewards =
    ...``); add other terms to it by name.
    """
    terms = reward_terms(reward, inputs, weight=weight, params=params)
    return {name: cfg(func=t.func, weight=t.weight, params=dict(t.params)) for name, t in terms.items()}


def observation_term(group: str, term: str) -> InputReader:
    """A reader of observation term ``term`` of group ``group`` of the env's observation manager.

    It calls the term's function with the params the manager resolved (``func(env, **params)``),
    on the env's state when the reward is computed: the value before the term's noise, modifiers,
    clipping and scaling, and not the last observation the agent received (Isaac Lab computes the
    reward after the physics step and the observations after it). The term's config is read from
    the manager's resolved term configs (``ObservationManager._group_obs_term_cfgs``, which has no
    public accessor); an unknown group or term raises a ``KeyError`` naming the ones it has.
    """

    def read(env: Any) -> Any:
        manager = env.observation_manager
        groups: Mapping[str, list[str]] = manager.active_terms
        if group not in groups:
            raise KeyError(f"the observation manager has no group `{group}` (its groups: {', '.join(groups)})")
        names = list(groups[group])
        if term not in names:
            raise KeyError(f"observation group `{group}` has no term `{term}` (its terms: {', '.join(names)})")
        cfg = manager._group_obs_term_cfgs[group][names.index(term)]
        return cfg.func(env, **cfg.params)

    read.__name__ = f"observation_term({group!r}, {term!r})"
    return read


def _to_python(value: Any) -> Any:
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().tolist()
    return value
