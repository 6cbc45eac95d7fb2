"""The contenders of the side-by-side table: each paper reward computed by every framework.

A :class:`Contender` binds to a :class:`~rewardc.bench._harness.Pool` (one
batch size) and returns ``call(i)``, the ``i``-th call of a sample, plus
``outputs(k)``, its results on set ``k`` as numpy arrays for the check
against rewardc. numba, JAX and PyTorch are imported here, when the suite
asks for them, never by ``import rewardc``.
"""

from __future__ import annotations

import importlib
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rewardc.reward import Reward

from ._harness import Pool
from ._kernels import Outputs, Shape

__all__ = ["LABELS", "Bound", "Contender", "build_contenders"]

#: The row label of each contender, by key; the sections of the report use the keys too.
LABELS = {
    "gym": "Gymnasium-Robotics `compute_reward` (total only)",
    "numpy": "numpy, by hand",
    "numba": "numba `@njit`",
    "jax": "JAX `jit` (CPU)",
    "torch": "PyTorch eager",
    "torch_compile": "PyTorch `torch.compile`",
    "rewardc_interp": "rewardc interpreter `evaluate`",
    "rewardc_jit": "rewardc JIT `evaluate`",
    "rewardc_into": "rewardc JIT `evaluate_into` (preallocated)",
    "floor": "memory floor: numpy `sum` of the inputs",
    "evaluate": "`rewardc.bench.evaluate`",
    "rust": "`rewardc bench` (Rust)",
    "threads": "threads at N = 10^6",
    "her": "HER sampling",
    "vector": "vector environments",
}


@dataclass
class Bound:
    """A contender bound to one batch size."""

    call: Callable[[int], object]
    #: Its results on input set ``k`` of the pool (None: it computes nothing to compare, like the floor).
    outputs: Callable[[int], Outputs] | None
    #: The first call's time in seconds (for a JIT compiler: tracing and compiling for this shape).
    first_call: float = 0.0


@dataclass
class Contender:
    """One row of the table: ``bind(pool)`` prepares it for a batch size."""

    key: str
    label: str
    bind: Callable[[Pool], Bound]
    #: Compares only the total (what Gymnasium-Robotics' compute_reward returns).
    total_only: bool = False
    #: First-call seconds by batch size (compile and recompiles are kept out of the timings).
    first_calls: dict[int, float] = field(default_factory=dict)


def _first(call: Callable[[int], object]) -> float:
    start = time.perf_counter()
    call(0)
    return time.perf_counter() - start


def _pick(pool: Pool, names: tuple[str, ...]) -> list[tuple[np.ndarray, ...]]:
    return [tuple(s[name] for name in names) for s in pool.sets]


def _params(reward: Reward, shape: Shape) -> tuple[Any, ...]:
    values = reward.params
    return tuple(
        np.asarray(values[p], dtype=np.float64) if isinstance(values[p], tuple) else values[p] for p in shape.params
    )


def _loop_outputs(out: tuple[Any, ...]) -> Outputs:
    return out[0], tuple(out[1:-1]), out[-1]


def _gym(shape: Shape) -> Contender:
    import gymnasium as gym
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    env = gym.make("FetchPickAndPlace-v4")
    compute = env.unwrapped.compute_reward  # type: ignore[attr-defined]

    def bind(pool: Pool) -> Bound:
        sets = _pick(pool, ("achieved", "goal"))
        k = len(sets)

        def call(i: int) -> object:
            achieved, goal = sets[i % k]
            return compute(achieved, goal, {})

        def outputs(j: int) -> Outputs:
            return np.asarray(call(j), dtype=np.float64), (), None

        return Bound(call, outputs)

    return Contender("gym", LABELS["gym"], bind, total_only=True)


def _numpy(reward: Reward, shape: Shape) -> Contender:
    params = _params(reward, shape)
    kernel = shape.numpy

    def bind(pool: Pool) -> Bound:
        sets = _pick(pool, shape.inputs)
        k = len(sets)
        return Bound(lambda i: kernel(*sets[i % k], *params), lambda j: kernel(*sets[j], *params))

    return Contender("numpy", LABELS["numpy"], bind)


def _numba(reward: Reward, shape: Shape) -> Contender:
    numba = importlib.import_module("numba")
    kernel = shape.loop(numba.njit)
    params = _params(reward, shape)

    def bind(pool: Pool) -> Bound:
        sets = _pick(pool, shape.inputs)
        k = len(sets)
        return Bound(lambda i: kernel(*sets[i % k], *params), lambda j: _loop_outputs(kernel(*sets[j], *params)))

    return Contender("numba", LABELS["numba"], bind)


def _jax(reward: Reward, shape: Shape) -> Contender:
    if "jax" not in sys.modules:  # one thread, like the other contenders (read when XLA starts)
        flags = os.environ.get("XLA_FLAGS", "")
        if "xla_cpu_multi_thread_eigen" not in flags:
            os.environ["XLA_FLAGS"] = f"{flags} --xla_cpu_multi_thread_eigen=false".strip()
    jax = importlib.import_module("jax")
    jax.config.update("jax_enable_x64", True)
    jnp = importlib.import_module("jax.numpy")
    array = shape.array

    def to_float(b: Any) -> Any:
        return b.astype(jnp.float64)

    kernel = jax.jit(lambda *a: array(jnp, to_float, *a))
    params = tuple(jnp.asarray(p) if isinstance(p, np.ndarray) else p for p in _params(reward, shape))
    block = jax.block_until_ready

    def bind(pool: Pool) -> Bound:
        # Device arrays made once, as a JAX program keeps its data; the call is the jitted function.
        sets = [tuple(jax.device_put(a) for a in s) for s in _pick(pool, shape.inputs)]
        k = len(sets)

        def outputs(j: int) -> Outputs:
            total, terms, success = block(kernel(*sets[j], *params))
            return np.asarray(total), tuple(np.asarray(t) for t in terms), np.asarray(success)

        return Bound(lambda i: block(kernel(*sets[i % k], *params)), outputs)

    return Contender("jax", LABELS["jax"], bind)


def _torch_kernel(shape: Shape, torch: Any) -> Callable[..., Outputs]:
    array = shape.array

    def to_float(b: Any) -> Any:
        return b.to(torch.float64)

    def kernel(*a: Any) -> Outputs:
        return array(torch, to_float, *a)

    return kernel


def _torch(reward: Reward, shape: Shape, compiled: bool) -> Contender:
    torch = importlib.import_module("torch")
    torch.set_num_threads(1)  # one thread, like the other contenders
    kernel = _torch_kernel(shape, torch)
    if compiled:
        # Forget the graphs of earlier rewards (two rewards of one shape share the kernel's code, and
        # dynamo would reuse the first one's graph), so the first call shows this reward's compile.
        torch._dynamo.reset()
        # One graph for every batch size (a batch of 1 is still specialized by torch).
        kernel = torch.compile(kernel, dynamic=True)
    params = tuple(torch.from_numpy(p) if isinstance(p, np.ndarray) else p for p in _params(reward, shape))

    def bind(pool: Pool) -> Bound:
        sets = [tuple(torch.from_numpy(a) for a in s) for s in _pick(pool, shape.inputs)]
        k = len(sets)

        def outputs(j: int) -> Outputs:
            total, terms, success = kernel(*sets[j], *params)
            return total.numpy(), tuple(t.numpy() for t in terms), success.numpy()

        return Bound(lambda i: kernel(*sets[i % k], *params), outputs)

    if compiled:
        return Contender("torch_compile", LABELS["torch_compile"], bind)
    return Contender("torch", LABELS["torch"], bind)


def _evaluation_outputs(ev: Any) -> Outputs:
    return np.asarray(ev.total), tuple(np.asarray(t) for t in ev.terms.values()), ev.success


def _rewardc(reward: Reward, key: str) -> Contender:
    names = tuple(i.name for i in reward.inputs)

    def bind(pool: Pool) -> Bound:
        sets = [dict(zip(names, s, strict=True)) for s in _pick(pool, names)]
        k = len(sets)
        evaluate = reward.evaluate
        return Bound(lambda i: evaluate(**sets[i % k]), lambda j: _evaluation_outputs(evaluate(**sets[j])))

    return Contender(key, LABELS[key], bind)


def has_evaluate_into(reward: Reward) -> bool:
    """Whether the Python facade has the allocation-free form (``new_result`` + ``evaluate_into``)."""
    return callable(getattr(reward, "evaluate_into", None)) and callable(getattr(reward, "new_result", None))


def _rewardc_into(reward: Reward) -> Contender:
    names = tuple(i.name for i in reward.inputs)
    # Read through Any: the form is detected at run time, not required of the facade.
    facade: Any = reward
    into, new_result = facade.evaluate_into, facade.new_result

    def bind(pool: Pool) -> Bound:
        sets = [dict(zip(names, s, strict=True)) for s in _pick(pool, names)]
        k = len(sets)
        result = new_result(pool.n)

        def outputs(j: int) -> Outputs:
            into(result, **sets[j])
            return _evaluation_outputs(result)

        return Bound(lambda i: into(result, **sets[i % k]), outputs)

    return Contender("rewardc_into", LABELS["rewardc_into"], bind)


def _floor(shape: Shape) -> Contender:
    def bind(pool: Pool) -> Bound:
        sets = _pick(pool, shape.inputs)
        k = len(sets)

        def call(i: int) -> object:
            total = 0.0
            for a in sets[i % k]:
                total += a.sum()
            return total

        return Bound(call, None)

    return Contender("floor", LABELS["floor"], bind)


def build_contenders(
    name: str,
    shape: Shape,
    rewards: dict[str, Reward],
    *,
    torch_compile: bool,
    failures: dict[str, str],
) -> list[Contender]:
    """Every contender for the paper reward ``name`` (``rewards`` by backend: ``jit``, ``interp``).

    A framework that cannot be imported or set up is left out and its error
    recorded in ``failures`` (by contender key), for the report.
    """
    jit = rewards["jit"]
    makers: list[tuple[str, Callable[[], Contender]]] = []
    if name == "vanilla":
        makers.append(("gym", lambda: _gym(shape)))
    makers += [
        ("numpy", lambda: _numpy(jit, shape)),
        ("numba", lambda: _numba(jit, shape)),
        ("jax", lambda: _jax(jit, shape)),
        ("torch", lambda: _torch(jit, shape, compiled=False)),
    ]
    if torch_compile:
        makers.append(("torch_compile", lambda: _torch(jit, shape, compiled=True)))
    makers += [
        ("rewardc_interp", lambda: _rewardc(rewards["interp"], "rewardc_interp")),
        ("rewardc_jit", lambda: _rewardc(jit, "rewardc_jit")),
    ]
    if has_evaluate_into(jit):
        makers.append(("rewardc_into", lambda: _rewardc_into(jit)))
    else:
        failures.setdefault("rewardc_into", "not available: `Reward` has no `new_result`/`evaluate_into` yet")
    makers.append(("floor", lambda: _floor(shape)))
    contenders = []
    for key, make in makers:
        try:
            contenders.append(make())
        except Exception as e:  # an optional framework missing or broken: report it, time the rest
            failures[key] = f"not available: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
    return contenders


def first_call(bound: Bound) -> float:
    """Times the first call of a freshly bound contender (compiles, traces, fills caches)."""
    bound.first_call = _first(bound.call)
    return bound.first_call
