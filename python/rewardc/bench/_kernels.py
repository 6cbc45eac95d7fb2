"""The paper's four rewards written by hand, as a user would write them without rewardc.

Each contender computes everything :meth:`rewardc.Reward.evaluate` returns
(the total, every term, the success flag), with the param values read from
the compiled reward, so the timings compare the same work. The four rewards
fall in three shapes:

- ``vanilla``: ``sparse = success ? 0 : -1`` with ``success = |achieved - goal| < threshold``;
- ``z_priority`` and ``axes_priority``: vanilla plus ``-sum(weights * abs(grip - goal))``;
- ``manhattan``: vanilla plus ``-sum(penalties * step(abs(grip - goal) - eps))``.

The numba kernels are plain Python loops here, compiled when the caller
passes ``numba.njit`` in, so this module imports no benchmark-only package.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["SHAPES", "Shape", "shape_of"]

F64 = npt.NDArray[np.float64]
#: What every contender returns: the total, the terms in declaration order, the success flags.
Outputs = tuple[Any, tuple[Any, ...], Any]


@dataclass(frozen=True)
class Shape:
    """One way of computing a reward, in each framework.

    ``inputs`` are the input names in the order the kernels take them;
    ``params`` the param names, passed after the inputs. ``numpy`` and
    ``array`` (jax.numpy or torch: ``array(xp, to_float, *inputs, *params)``)
    return :data:`Outputs`; ``loop(numba.njit)`` compiles the numba kernel,
    which returns ``(total, term, ..., success)`` in one tuple.
    """

    inputs: tuple[str, ...]
    params: tuple[str, ...]
    numpy: Callable[..., Outputs]
    array: Callable[..., Outputs]
    loop: Callable[[Callable[..., Any]], Callable[..., tuple[Any, ...]]]


# ---- numpy: as few passes over the batch and temporaries as numpy allows -------------------


def _np_sparse(achieved: F64, goal: F64, threshold: float) -> tuple[F64, npt.NDArray[np.bool_]]:
    diff = achieved - goal
    success = np.sqrt(np.einsum("ij,ij->i", diff, diff)) < threshold
    return success - 1.0, success


def _np_vanilla(achieved: F64, goal: F64, threshold: float) -> Outputs:
    sparse, success = _np_sparse(achieved, goal, threshold)
    return sparse, (sparse,), success


def _np_weighted(grip: F64, achieved: F64, goal: F64, threshold: float, weights: F64) -> Outputs:
    sparse, success = _np_sparse(achieved, goal, threshold)
    diff = grip - goal
    np.abs(diff, out=diff)
    term = diff @ weights
    np.negative(term, out=term)
    return sparse + term, (sparse, term), success


def _np_manhattan(grip: F64, achieved: F64, goal: F64, threshold: float, eps: float, penalties: F64) -> Outputs:
    sparse, success = _np_sparse(achieved, goal, threshold)
    diff = grip - goal
    np.abs(diff, out=diff)
    # `x - eps > 0` is `x > eps` exactly for finite floats (a difference is 0 only between equals).
    term = (diff > eps).astype(np.float64) @ penalties
    np.negative(term, out=term)
    return sparse + term, (sparse, term), success


# ---- jax.numpy and torch: the same array code in either ------------------------------------


def _xp_sparse(xp: Any, to_float: Callable[[Any], Any], achieved: Any, goal: Any, threshold: float) -> tuple[Any, Any]:
    diff = achieved - goal
    success = xp.sqrt((diff * diff).sum(-1)) < threshold
    return to_float(success) - 1.0, success


def _xp_vanilla(xp: Any, to_float: Callable[[Any], Any], achieved: Any, goal: Any, threshold: float) -> Outputs:
    sparse, success = _xp_sparse(xp, to_float, achieved, goal, threshold)
    return sparse, (sparse,), success


def _xp_weighted(
    xp: Any, to_float: Callable[[Any], Any], grip: Any, achieved: Any, goal: Any, threshold: float, weights: Any
) -> Outputs:
    sparse, success = _xp_sparse(xp, to_float, achieved, goal, threshold)
    term = -(abs(grip - goal) * weights).sum(-1)
    return sparse + term, (sparse, term), success


def _xp_manhattan(
    xp: Any,
    to_float: Callable[[Any], Any],
    grip: Any,
    achieved: Any,
    goal: Any,
    threshold: float,
    eps: float,
    penalties: Any,
) -> Outputs:
    sparse, success = _xp_sparse(xp, to_float, achieved, goal, threshold)
    term = -(to_float(abs(grip - goal) > eps) * penalties).sum(-1)
    return sparse + term, (sparse, term), success


# ---- numba: one loop over the rows, every output written in the same pass ------------------
# Each builder takes `numba.njit` and returns the compiled kernel, so that this module imports
# no numba; the row's success test is one function, inlined into every loop.


def _success_row(achieved: F64, goal: F64, i: int, threshold: float) -> bool:
    dx = achieved[i, 0] - goal[i, 0]
    dy = achieved[i, 1] - goal[i, 1]
    dz = achieved[i, 2] - goal[i, 2]
    return bool(math.sqrt(dx * dx + dy * dy + dz * dz) < threshold)


def _loop_vanilla(njit: Callable[..., Any]) -> Callable[..., tuple[Any, ...]]:
    success_row = njit(inline="always")(_success_row)

    def kernel(achieved: F64, goal: F64, threshold: float) -> tuple[Any, ...]:
        n = goal.shape[0]
        sparse = np.empty(n)
        success = np.empty(n, np.bool_)
        for i in range(n):
            ok = success_row(achieved, goal, i, threshold)
            success[i] = ok
            sparse[i] = 0.0 if ok else -1.0
        return sparse, sparse, success

    return njit(kernel)  # type: ignore[no-any-return]


def _loop_weighted(njit: Callable[..., Any]) -> Callable[..., tuple[Any, ...]]:
    success_row = njit(inline="always")(_success_row)

    def kernel(grip: F64, achieved: F64, goal: F64, threshold: float, weights: F64) -> tuple[Any, ...]:
        n = goal.shape[0]
        total, sparse, term = np.empty(n), np.empty(n), np.empty(n)
        success = np.empty(n, np.bool_)
        w0, w1, w2 = weights[0], weights[1], weights[2]
        for i in range(n):
            ok = success_row(achieved, goal, i, threshold)
            s = 0.0 if ok else -1.0
            t = -(
                w0 * abs(grip[i, 0] - goal[i, 0])
                + w1 * abs(grip[i, 1] - goal[i, 1])
                + w2 * abs(grip[i, 2] - goal[i, 2])
            )
            success[i], sparse[i], term[i], total[i] = ok, s, t, s + t
        return total, sparse, term, success

    return njit(kernel)  # type: ignore[no-any-return]


def _loop_manhattan(njit: Callable[..., Any]) -> Callable[..., tuple[Any, ...]]:
    success_row = njit(inline="always")(_success_row)

    def kernel(grip: F64, achieved: F64, goal: F64, threshold: float, eps: float, penalties: F64) -> tuple[Any, ...]:
        n = goal.shape[0]
        total, sparse, term = np.empty(n), np.empty(n), np.empty(n)
        success = np.empty(n, np.bool_)
        p0, p1, p2 = penalties[0], penalties[1], penalties[2]
        for i in range(n):
            ok = success_row(achieved, goal, i, threshold)
            s = 0.0 if ok else -1.0
            t = 0.0
            if abs(grip[i, 0] - goal[i, 0]) > eps:
                t += p0
            if abs(grip[i, 1] - goal[i, 1]) > eps:
                t += p1
            if abs(grip[i, 2] - goal[i, 2]) > eps:
                t += p2
            success[i], sparse[i], term[i], total[i] = ok, s, -t, s - t
        return total, sparse, term, success

    return njit(kernel)  # type: ignore[no-any-return]


_VANILLA = Shape(("achieved", "goal"), ("threshold",), _np_vanilla, _xp_vanilla, _loop_vanilla)
_WEIGHTED = Shape(("grip", "achieved", "goal"), ("threshold", "weights"), _np_weighted, _xp_weighted, _loop_weighted)
_MANHATTAN = Shape(
    ("grip", "achieved", "goal"), ("threshold", "eps", "penalties"), _np_manhattan, _xp_manhattan, _loop_manhattan
)

#: The hand-written version of each paper reward, by reward name.
SHAPES: dict[str, Shape] = {
    "vanilla": _VANILLA,
    "z_priority": _WEIGHTED,
    "axes_priority": _WEIGHTED,
    "manhattan": _MANHATTAN,
}


def shape_of(name: str) -> Shape:
    """The hand-written version of the paper reward called ``name``."""
    try:
        return SHAPES[name]
    except KeyError:
        raise ValueError(f"no hand-written version of reward `{name}`: the suite knows {sorted(SHAPES)}") from None
