"""A reward as a pure JAX function: ``rewardc.jax.compile(reward)``.

::

    import rewardc, rewardc.jax
    reward = rewardc.load("rewards/paper/axes_priority.reward")
    f = rewardc.jax.compile(reward)                 # jax.jit / vmap / grad compose with it
    out = f({"grip": g, "achieved": a, "goal": x})  # arrays (..., K) / (...,)
    out.total, out.terms["axes"], out.success       # a NamedTuple: a pytree
    out = f(inputs, params={"w": w})                # params may be traced arrays

The function runs the module ``rewardc emit --target jax`` writes; see ``docs/backends.md`` for
what it guarantees (dtype, the per-op bounds against the interpreter, gradients).
"""

from __future__ import annotations

from typing import Any

import jax
import numpy as np

from rewardc.emitted import RewardFunction, bind, load_module
from rewardc.reward import Reward

__all__ = ["compile"]


def _is_concrete(value: Any) -> bool:
    return not isinstance(value, jax.core.Tracer)


def _to_python(value: Any) -> Any:
    return np.asarray(value).tolist()


def compile(reward: Reward, *, ordered_sums: bool = False) -> RewardFunction:
    """``f(inputs, params=None)`` computing ``reward`` with ``jax.numpy``.

    ``inputs`` maps every declared input name (``prev.NAME`` included) to an array with one
    leading batch shape (possibly none); ``params`` maps param names to arrays that replace the
    reward's values. The result's fields are ``total``, ``terms`` (a dict by term name) and
    ``success`` (None when the reward declares none), in the inputs' floating dtype. A concrete
    param override is checked as :meth:`rewardc.Reward.with_params` checks it; a traced one is
    not.

    Every ``sum`` (and ``dot``, ``norm``, ``norm1``, ``mean``) over at most
    :data:`rewardc.emitted.WIDE` lanes adds them left to right, as the interpreter does, so float64
    results are its bits; a wider one is ``jnp.sum``, whose order XLA chooses, within the bound of
    ``docs/backends.md`` (XLA on the CPU runs the ordered chain of 78 lanes ~10x slower).
    ``ordered_sums=True`` adds every sum's lanes left to right.
    """
    return bind(reward, load_module(reward, "jax", ordered_sums=ordered_sums), _is_concrete, _to_python)
