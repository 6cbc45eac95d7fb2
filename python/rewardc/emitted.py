"""Running the Python modules ``rewardc emit`` writes: what :mod:`rewardc.jax` and
:mod:`rewardc.torch` share.

:func:`load_module` executes the emitted source of a reward (the text ``rewardc emit --target
TARGET`` prints) as a fresh module; :func:`bind` wraps that module's ``reward(inputs, params)``
so that it starts from the reward's current param values and checks a concrete param override
as :meth:`rewardc.Reward.with_params` does.
"""

from __future__ import annotations

import linecache
import types
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple, Protocol

from rewardc.reward import Reward

__all__ = ["WIDE", "Output", "RewardFunction", "bind", "load_module"]


class Output(NamedTuple):
    """What a compiled reward returns (the emitted module's ``Output`` has these fields)."""

    #: The sum of the terms, shape ``...`` (the inputs' batch shape).
    total: Any
    #: Each term by name, shape ``...``.
    terms: dict[str, Any]
    #: A bool array of shape ``...``, or None when the reward declares no success.
    success: Any
    #: Each state's value after the step by name (empty for a reward without state).
    state: dict[str, Any]


class RewardFunction(Protocol):
    """``f(inputs, params=None)``: the reward of the transitions in ``inputs``."""

    def __call__(self, inputs: Mapping[str, Any], params: Mapping[str, Any] | None = None) -> Any: ...


#: Sums over more lanes than this use the library's own reduction (the emitted module's
#: ``ORDERED_SUM_LANES``), unless ``ordered_sums=True``.
#: Measured at N = 65,536 rows in float64 on one CPU thread, the sum of ``v * v`` as the
#: left-to-right chain against the library's sum: under ``jax.jit`` the chain was faster up to 12
#: lanes (0.9 against 2.1 ms at 8), 2x slower at 16 and 12x at 78. In eager torch, over the lanes
#: as views (``unbind``), the chain was faster up to 5 lanes and slower from 6 (3.4 against 2.2 ms
#: at 8; at N = 4,096, 99 against 77 us).
WIDE = 8


def load_module(reward: Reward, target: str, *, ordered_sums: bool = False) -> types.ModuleType:
    """The module ``rewardc emit --target TARGET`` writes for ``reward``, executed.

    Its source is registered with :mod:`linecache`, so tracebacks and ``inspect.getsource`` show
    the emitted lines. ``ordered_sums=True`` sets the module's ``ORDERED_SUM_LANES`` (:data:`WIDE`
    as written) to infinity: every sum then adds its lanes left to right (see
    :func:`rewardc.jax.compile`).
    """
    source = reward.emit(target)
    filename = f"<rewardc emit --target {target} {reward.name}>"
    module = types.ModuleType(f"rewardc_emitted_{target}_{reward.name}")
    module.__file__ = filename
    linecache.cache[filename] = (len(source), None, source.splitlines(keepends=True), filename)
    exec(compile(source, filename, "exec"), module.__dict__)
    if ordered_sums:
        setattr(module, "ORDERED_SUM_LANES", float("inf"))  # noqa: B010 (a module attribute mypy cannot see)
    return module


def bind(
    reward: Reward,
    module: types.ModuleType,
    is_concrete: Callable[[Any], bool],
    to_python: Callable[[Any], Any],
) -> RewardFunction:
    """``module.reward`` with the reward's param overrides as defaults, and concrete overrides checked.

    ``is_concrete(value)`` says whether a param value is known now (not a tracer); such a value,
    turned into a Python value by ``to_python``, is checked through ``reward.with_params``, which
    raises :class:`rewardc.CompileError` for an override the checker would reject (an unknown
    name, a wrong type, or a ``tolerance`` argument outside its domain). A traced value is not
    checked: out of its domain, ``tolerance`` computes whatever its formula gives.
    """
    emitted: Callable[..., Any] = module.reward
    names = set(module.PARAMS)
    types_ = reward.param_types
    # The reward's own overrides (from `with_params`) are the defaults of the compiled function.
    base = {name: value for name, value in reward.params.items() if name in names}
    file_defaults = dict(module.PARAMS)
    defaults = {k: v for k, v in base.items() if _differs(v, file_defaults.get(k))}

    def reward_fn(inputs: Mapping[str, Any], params: Mapping[str, Any] | None = None) -> Any:
        if not params:
            # The common call, with nothing to check: under torch.compile every closure variable
            # read here is a guard checked on each call (16 us a call on CartpoleBalance).
            return emitted(inputs, defaults)
        given = dict(params)
        unknown = [name for name in given if name not in names]
        if unknown:
            raise KeyError(f"unknown param {unknown[0]!r}; the reward's params are {sorted(names)}")
        concrete = {
            name: to_python(value) for name, value in given.items() if is_concrete(value) and _fits(types_[name], value)
        }
        if concrete:
            reward.with_params(**concrete)
        return emitted(inputs, {**defaults, **given})

    reward_fn.__doc__ = module.__doc__
    reward_fn.__name__ = reward.name
    return reward_fn


def _differs(a: Any, b: Any) -> bool:
    return bool(a != b)


def _fits(type_: str, value: Any) -> bool:
    """Whether ``value`` has the shape of one param value (not a batch of them)."""
    shape = tuple(getattr(value, "shape", ()))
    width = int(type_[3:]) if type_.startswith("vec") else None
    if width is None:
        return shape == ()
    return shape == (width,) or (shape == () and isinstance(value, (tuple, list)))
