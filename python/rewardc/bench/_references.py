"""Hand-written versions of the backends section's rewards, in ``jax.numpy`` or ``torch``, and their inputs.

Each reference is what a careful person writes for the reward without rewardc: the framework's
own reductions (``.sum(-1)``), Python floats for constants, dm_control's ``tolerance`` written
out for the bounds and sigmoids the reward uses. It takes ``(xp, to_float, inputs, params)``:
``xp`` is ``jax.numpy`` or ``torch``, ``to_float`` casts a bool array to the inputs' dtype,
``inputs`` maps the reward's input names to arrays and ``params`` its param names to values (a
float, or an array for a vector param). It returns ``(total, terms, success)`` with the terms in
the reward's declaration order. The paper's rewards are the array code of
:mod:`rewardc.bench._kernels`, which the contenders section times too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ._harness import FRESH_FROM_N, FRESH_POOL_BYTES, make_pool
from ._kernels import Outputs, shape_of

__all__ = ["REFERENCES", "Reference"]

Inputs = Mapping[str, Any]
F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Reference:
    """One reward of the section: its file, its hand-written version and how to make its inputs."""

    #: The reward file, relative to the repository root.
    path: str
    #: ``compute(xp, to_float, inputs, params) -> (total, terms, success)``.
    compute: Callable[[Any, Callable[[Any], Any], Inputs, Mapping[str, Any]], Outputs]
    #: ``sets(n, seed)``: input sets of ``n`` rows, float64, by input name (several at large ``n``).
    sets: Callable[[int, int], list[dict[str, F64]]]


def _paper(name: str) -> Reference:
    shape = shape_of(name)

    def compute(xp: Any, to_float: Callable[[Any], Any], inputs: Inputs, params: Mapping[str, Any]) -> Outputs:
        return shape.array(xp, to_float, *(inputs[i] for i in shape.inputs), *(params[p] for p in shape.params))

    def sets(n: int, seed: int) -> list[dict[str, F64]]:
        lo, hi = np.array([1.0, 0.3, 0.35]), np.array([1.6, 1.2, 0.9])
        return make_pool(n, shape.inputs, lo, hi, seed=seed).sets

    return Reference(f"rewards/paper/{name}.reward", compute, sets)


def _fresh_sets(n: int, seed: int, one: Callable[[np.random.Generator, int], dict[str, F64]]) -> list[dict[str, F64]]:
    """Input sets as :func:`rewardc.bench._harness.make_pool` makes them: enough at large ``n``
    to span :data:`FRESH_POOL_BYTES`, so that no call finds its inputs in the caches."""
    rng = np.random.default_rng(seed)
    first = one(rng, n)
    per_set = sum(a.nbytes for a in first.values())
    count = max(1, -(-FRESH_POOL_BYTES // per_set)) if n >= FRESH_FROM_N else 1
    return [first, *(one(rng, n) for _ in range(count - 1))]


# ---- Ant-v5 (rewards/gymnasium/Ant-v5.reward) -----------------------------------------------


def _ant(xp: Any, to_float: Callable[[Any], Any], inputs: Inputs, params: Mapping[str, Any]) -> Outputs:
    obs, contact, a = inputs["obs"], inputs["contact_forces"], inputs["a"]
    z = obs[..., 0]
    healthy = xp.isfinite(obs).all(-1) & (z >= 0.2) & (z <= 1.0)
    forward = inputs["x_velocity"] * params["forward_reward_weight"]
    survive = to_float(healthy) * params["healthy_reward"]
    ctrl = -(params["ctrl_cost_weight"] * (a * a).sum(-1))
    contact_cost = -(params["contact_cost_weight"] * (contact * contact).sum(-1))
    total = forward + survive + ctrl + contact_cost
    return total, (forward, survive, ctrl, contact_cost), None


def _ant_inputs(rng: np.random.Generator, n: int) -> dict[str, F64]:
    obs = rng.normal(0.0, 1.0, (n, 27))
    obs[:, 0] = rng.uniform(0.1, 1.1, n)  # the torso's height: healthy and not
    return {
        "obs": obs,
        "contact_forces": rng.uniform(-1.0, 1.0, (n, 78)),
        "x_velocity": rng.normal(0.0, 1.0, n),
        "a": rng.uniform(-1.0, 1.0, (n, 8)),
    }


# ---- Playground's CartpoleBalance (rewards/playground/CartpoleBalance.reward) ---------------
# dm_control's rewards.tolerance with bounds (0, 0): 1 at 0, the sigmoid of |x| / margin elsewhere.


def _gaussian_at_zero(xp: Any, x: Any, margin: float, value_at_margin: float = 0.1) -> Any:
    scale = math.sqrt(-2.0 * math.log(value_at_margin))
    d = abs(x) / margin * scale
    return xp.where(x == 0, 1.0, xp.exp(-0.5 * (d * d)))


def _quadratic_at_zero(xp: Any, x: Any, margin: float, value_at_margin: float) -> Any:
    d = abs(x) / margin * math.sqrt(1.0 - value_at_margin)
    return xp.where(x == 0, 1.0, xp.where(abs(d) < 1.0, 1.0 - d * d, 0.0))


def _cartpole_balance(xp: Any, to_float: Callable[[Any], Any], inputs: Inputs, params: Mapping[str, Any]) -> Outputs:
    upright = (inputs["pole_xmat"][..., 8] + 1.0) / 2.0
    centered = (1.0 + _gaussian_at_zero(xp, inputs["cart"], 2.0)) / 2.0
    small_control = (4.0 + _quadratic_at_zero(xp, inputs["u"], 1.0, 0.0)) / 5.0
    small_velocity = (1.0 + _gaussian_at_zero(xp, inputs["pole_velocity"], 5.0)) / 2.0
    balance = upright * centered * small_control * small_velocity
    return balance, (balance,), None


def _cartpole_inputs(rng: np.random.Generator, n: int) -> dict[str, F64]:
    return {
        "pole_xmat": rng.uniform(-1.0, 1.0, (n, 9)),
        "cart": rng.uniform(-3.0, 3.0, n),
        "pole_velocity": rng.uniform(-10.0, 10.0, n),
        "u": rng.uniform(-1.5, 1.5, n),
    }


#: The section's rewards by the name its tables use.
REFERENCES: dict[str, Reference] = {
    **{name: _paper(name) for name in ("vanilla", "z_priority", "axes_priority", "manhattan")},
    "Ant-v5": Reference("rewards/gymnasium/Ant-v5.reward", _ant, lambda n, seed: _fresh_sets(n, seed, _ant_inputs)),
    "CartpoleBalance": Reference(
        "rewards/playground/CartpoleBalance.reward",
        _cartpole_balance,
        lambda n, seed: _fresh_sets(n, seed, _cartpole_inputs),
    ),
}
