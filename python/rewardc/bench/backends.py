"""The backends section of ``python -m rewardc.bench`` (``--sections backends``).

On the paper's four rewards, Ant-v5's and Playground's CartpoleBalance, at N = 4,096, 65,536 and
10^6, it times side by side in one process:

- ``rewardc.jax.compile(reward)`` under ``jax.jit`` against a hand-written ``jax.numpy`` reward
  under ``jax.jit``;
- ``rewardc.torch.compile(reward)`` against hand-written torch, both eager and both under
  ``torch.compile(fullgraph=True, dynamic=True)``;
- the CPU JIT through ``Reward.evaluate`` and ``evaluate_into`` (float64 numpy arrays).

The hand-written references (:mod:`rewardc.bench._references`) must compute what the compiled
reward computes: before anything is timed, at every N, each one's total, terms and success are
compared with the emitted function's on the same inputs (and, in float64, the emitted function's
with the CPU JIT's), and a contender that differs is left out and said so. It also measures what
compiling costs: ``rewardc.jax.compile`` itself, a jitted function's first call against its
steady state, and, apart, JAX's trace and lowering (``jax.jit(f).lower(x)``) and XLA's compile
(``.compile()``); ``torch.compile``'s first call against its steady state.

``device`` is ``"cpu"`` (the default) or ``"cuda"``: on ``cuda`` the JAX and torch rows run on the
first GPU of each framework, and a framework without one is skipped with the reason
(``bench/gpu.sh``); the CPU JIT rows stay on the host. Its section of the Markdown file has its own
markers (:data:`BEGIN`, :data:`END`), so a run of this section alone keeps the rest of the file,
the other sections' generated part included.
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import statistics
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rewardc.reward import Reward, load

from ._harness import FRESH_FROM_N, FRESH_POOL_BYTES, Machine, Stats, time_interleaved
from ._kernels import Outputs
from ._references import REFERENCES, Reference

__all__ = ["BEGIN", "END", "LABELS", "SIZES", "BackendsResults", "Compile", "render", "run_backends", "write_section"]

BEGIN = "<!-- BEGIN rewardc.bench.backends -->"
END = "<!-- END rewardc.bench.backends -->"
SIZES: tuple[int, ...] = (4096, 65_536, 1_000_000)
QUICK_SIZES: tuple[int, ...] = (64,)
#: The goal of the issue: the emitted code's throughput over the hand-written one's.
THROUGHPUT_GOAL = 0.95
#: The goal for tracing: first call minus steady state minus XLA's compile.
TRACE_GOAL_S = 0.050

LABELS = {
    "jax_rewardc": "rewardc-JAX (`rewardc.jax.compile`, `jax.jit`)",
    "jax_rewardc_ordered": "rewardc-JAX, `ordered_sums=True`",
    "jax_hand": "hand-written `jnp`, `jax.jit`",
    "torch_rewardc": "rewardc-torch (`rewardc.torch.compile`), eager",
    "torch_rewardc_ordered": "rewardc-torch, `ordered_sums=True`, eager",
    "torch_hand": "hand-written torch, eager",
    "torch_compile_rewardc": "rewardc-torch under `torch.compile`",
    "torch_compile_rewardc_ordered": "rewardc-torch, `ordered_sums=True`, under `torch.compile`",
    "torch_compile_hand": "hand-written torch under `torch.compile`",
    "cpu_evaluate": "rewardc CPU JIT `Reward.evaluate`",
    "cpu_into": "rewardc CPU JIT `evaluate_into` (preallocated)",
}
#: The pairs whose throughput is compared: (emitted, hand-written, what to call the pair).
PAIRS: tuple[tuple[str, str, str], ...] = (
    ("jax_rewardc", "jax_hand", "JAX, jitted"),
    ("torch_rewardc", "torch_hand", "torch, eager"),
    ("torch_compile_rewardc", "torch_compile_hand", "torch, `torch.compile`"),
    # Only the rewards with a vector wider than rewardc.emitted.WIDE (else the same code).
    ("jax_rewardc_ordered", "jax_hand", "JAX, jitted, `ordered_sums=True`"),
    ("torch_rewardc_ordered", "torch_hand", "torch, eager, `ordered_sums=True`"),
    ("torch_compile_rewardc_ordered", "torch_compile_hand", "torch, `torch.compile`, `ordered_sums=True`"),
)
STYLES = {
    "jax_rewardc": ("tab:green", "-", 2.0),
    "jax_hand": ("tab:green", ":", 1.4),
    "jax_rewardc_ordered": ("tab:green", "--", 1.6),
    "torch_rewardc_ordered": ("tab:olive", "--", 1.6),
    "torch_compile_rewardc_ordered": ("tab:cyan", "--", 1.6),
    "torch_rewardc": ("tab:olive", "-", 2.0),
    "torch_hand": ("tab:olive", ":", 1.4),
    "torch_compile_rewardc": ("tab:cyan", "-", 2.0),
    "torch_compile_hand": ("tab:cyan", ":", 1.4),
    "cpu_evaluate": ("tab:red", "-", 2.2),
    "cpu_into": ("tab:purple", "-", 1.6),
}


@dataclass
class Compile:
    """What making one function cost, in seconds (None: not separable for this framework)."""

    #: The first call (tracing, compiling, one run) minus the steady state's median call.
    first_minus_steady: float
    #: JAX: ``jax.jit(f).lower(x)``: tracing to a jaxpr and lowering it to StableHLO.
    trace_lower: float | None = None
    #: JAX: ``lowered.compile()``: XLA's own compile.
    xla: float | None = None


@dataclass
class BackendsResults:
    """Everything the section measured; its report is made from this alone."""

    machine: Machine
    device: str
    dtype: str
    sizes: tuple[int, ...]
    quick: bool
    rounds: int
    target_s: float
    #: reward -> contender -> n -> seconds per call
    table: dict[str, dict[str, dict[int, Stats]]] = field(default_factory=dict)
    #: reward -> contender -> what its compile cost at the smallest N
    compiles: dict[str, dict[str, Compile]] = field(default_factory=dict)
    #: reward -> seconds of ``rewardc.jax.compile`` / ``rewardc.torch.compile`` (emit and exec), median of 5
    emit_s: dict[str, dict[str, float]] = field(default_factory=dict)
    #: contender -> why it was not measured (for every reward)
    skipped: dict[str, str] = field(default_factory=dict)
    #: (reward, contender) -> why it was left out
    left_out: dict[str, str] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)


# ---- the frameworks --------------------------------------------------------------------------


def _jax(device: str) -> tuple[Any, Any, Any]:
    """``(jax, jax.numpy, the device)``, on one CPU thread like every contender (XLA's flags are
    read when it starts), with float64 enabled."""
    if "jax" not in sys.modules:
        flags = os.environ.get("XLA_FLAGS", "")
        if "xla_cpu_multi_thread_eigen" not in flags:
            os.environ["XLA_FLAGS"] = f"{flags} --xla_cpu_multi_thread_eigen=false".strip()
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)  # type: ignore[no-untyped-call]
    if device == "cpu":
        return jax, jnp, jax.devices("cpu")[0]
    try:
        gpus = jax.devices("gpu")
    except RuntimeError as e:
        raise _Skip(f"JAX has no GPU here ({str(e).splitlines()[0]})") from None
    return jax, jnp, gpus[0]


def _torch(device: str) -> tuple[Any, Any]:
    import torch

    torch.set_num_threads(1)
    if device == "cuda" and not torch.cuda.is_available():
        raise _Skip("torch sees no CUDA device (`torch.cuda.is_available()` is False)")
    return torch, torch.device(device)


class _Skip(Exception):
    """A framework that cannot run on the asked device: its rows are skipped with this reason."""


@dataclass
class _Contender:
    key: str
    #: ``call(i)``: one call on input set ``i``, waited for.
    call: Callable[[int], object]
    #: Its outputs on set 0, as numpy arrays.
    outputs: Callable[[], Outputs]
    #: JAX: ``(trace_lower, xla)`` of a fresh function on set 0.
    phases: Callable[[], tuple[float, float]] | None = None


def _numpy(x: Any) -> Any:
    if hasattr(x, "detach"):
        return x.detach().cpu().numpy()
    return np.asarray(x)


def _as_outputs(total: Any, terms: Sequence[Any], success: Any) -> Outputs:
    return _numpy(total), tuple(_numpy(t) for t in terms), None if success is None else _numpy(success)


def _emitted_outputs(out: Any, terms: Sequence[str]) -> Outputs:
    # By the reward's term order: a jitted function's dict comes back with its keys sorted.
    return _as_outputs(out.total, [out.terms[t] for t in terms], out.success)


def _params(reward: Reward, convert: Callable[[Any], Any]) -> dict[str, Any]:
    """The reward's param values: floats as they are, vectors through ``convert``."""
    return {k: convert(v) if isinstance(v, tuple) else v for k, v in reward.params.items()}


def _timed(call: Callable[[], object]) -> float:
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


@dataclass
class _Functions:
    """One framework's functions of a reward (emitted, hand-written, and the emitted one with
    ``ordered_sums=True`` for a reward with a wide vector), made once per reward and called at
    every N, and how to put a batch on its device and wait for a result."""

    keys: tuple[str, ...]
    #: The functions as timed (jitted, compiled or eager).
    steady: tuple[Callable[[Any], Any], ...]
    #: What each returns, as :data:`Outputs`.
    outputs: tuple[Callable[[Any], Outputs], ...]
    put: Callable[[dict[str, Any]], dict[str, Any]]
    wait: Callable[[Any], Any]
    #: JAX: a fresh function of each (the steady ones are traced already), for its first call and phases.
    fresh: tuple[Callable[[], Any], ...] | None = None
    #: torch.compile: whether the steady functions have had their first (compiling) call.
    compiled: bool = False
    first_done: bool = False


#: The IR ops that sum a vector's lanes (through the emitted module's ``_sum``).
_SUMS = {"sum", "norm", "norm1", "mean", "dot"}


def _wide(reward: Reward) -> bool:
    """Whether ``ordered_sums=True`` changes what the emitted code computes: a sum (or ``dot``,
    a norm, ``mean``) over a vector wider than :data:`rewardc.emitted.WIDE` lanes."""
    from rewardc.emitted import WIDE

    nodes = json.loads(reward.ir)["nodes"]

    def width(i: int) -> int:
        ty = str(nodes[i]["ty"])
        return int(ty[3:]) if ty.startswith("vec") else 1

    return any(
        n.get("op") in _SUMS and width(int(n["arg"] if "arg" in n else n["lhs"])) > WIDE
        for n in nodes
        if n["kind"] in ("unary", "binary")
    )


def _jax_functions(reward: Reward, ref: Reference, dtype: str, device: str) -> _Functions:
    jax, jnp, dev = _jax(device)
    import rewardc.jax

    emitted = rewardc.jax.compile(reward)
    ordered = rewardc.jax.compile(reward, ordered_sums=True) if _wide(reward) else None
    params = _params(reward, lambda v: jnp.asarray(v, dtype=dtype))

    def to_float(b: Any) -> Any:
        return b.astype(dtype)

    def hand(inputs: Mapping[str, Any]) -> Any:
        return ref.compute(jnp, to_float, inputs, params)

    def jitted(fn: Callable[[Any], Any]) -> Callable[[], Any]:
        # A new Python function each time: jax caches traces per function, so each is traced afresh.
        return lambda: jax.jit(lambda inputs: fn(inputs))

    fresh = (jitted(emitted), jitted(hand)) + ((jitted(ordered),) if ordered is not None else ())
    keys = ("jax_rewardc", "jax_hand") + (("jax_rewardc_ordered",) if ordered is not None else ())
    ours = lambda out: _emitted_outputs(out, reward.term_names)  # noqa: E731
    return _Functions(
        keys,
        tuple(f() for f in fresh),
        (ours, lambda out: _as_outputs(*out)) + ((ours,) if ordered is not None else ()),
        lambda s: {k: jax.device_put(v.astype(dtype), dev) for k, v in s.items()},
        jax.block_until_ready,
        fresh,
    )


def _torch_functions(reward: Reward, ref: Reference, dtype: str, device: str, compiled: bool) -> _Functions:
    torch, dev = _torch(device)
    import rewardc.torch

    tdtype = getattr(torch, dtype)
    emitted = rewardc.torch.compile(reward)
    ordered = rewardc.torch.compile(reward, ordered_sums=True) if _wide(reward) else None
    params = _params(reward, lambda v: torch.tensor(v, dtype=tdtype, device=dev))

    def to_float(b: Any) -> Any:
        return b.to(tdtype)

    def hand(inputs: Mapping[str, Any]) -> Any:
        return ref.compute(torch, to_float, inputs, params)

    sync: Callable[[], None] = torch.cuda.synchronize if dev.type == "cuda" else (lambda: None)

    def wait(x: Any) -> Any:
        sync()
        return x

    fns: tuple[Callable[[Any], Any], ...] = (emitted, hand) + ((ordered,) if ordered is not None else ())
    if compiled:
        torch._dynamo.reset()  # forget the graphs of earlier rewards: the first calls compile these
        fns = tuple(torch.compile(lambda inputs, f=f: f(inputs), fullgraph=True, dynamic=True) for f in fns)
    prefix = "torch_compile" if compiled else "torch"
    ours = lambda out: _emitted_outputs(out, reward.term_names)  # noqa: E731
    return _Functions(
        (f"{prefix}_rewardc", f"{prefix}_hand") + ((f"{prefix}_rewardc_ordered",) if ordered is not None else ()),
        fns,
        (ours, lambda out: _as_outputs(*out)) + ((ours,) if ordered is not None else ()),
        lambda s: {k: torch.from_numpy(v.astype(dtype, copy=False)).to(dev) for k, v in s.items()},
        wait,
        compiled=compiled,
    )


def _phases(fresh: Callable[[], Any], x: Any) -> Callable[[], tuple[float, float]]:
    """``phases()``: a fresh jitted function's ``lower(x)`` and ``compile()`` times."""

    def phases() -> tuple[float, float]:
        g = fresh()
        start = time.perf_counter()
        lowered = g.lower(x)
        lowered_at = time.perf_counter()
        lowered.compile()
        return lowered_at - start, time.perf_counter() - lowered_at

    return phases


def _one(
    key: str, f: Callable[[Any], Any], outputs: Callable[[Any], Outputs], wait: Callable[[Any], Any], arrays: list[Any]
) -> tuple[Callable[[int], object], Callable[[], Outputs]]:
    k = len(arrays)

    def call(i: int) -> object:
        return wait(f(arrays[i % k]))

    def result() -> Outputs:
        return outputs(wait(f(arrays[0])))

    return call, result


def _contenders(fw: _Functions, sets: list[dict[str, Any]], firsts: dict[str, float] | None) -> list[_Contender]:
    """``fw``'s two contenders on ``sets``; with ``firsts``, their first calls are timed into it
    (the compiling ones: a fresh jitted function, or torch.compile's first call)."""
    arrays = [fw.put(s) for s in sets]
    out = []
    for j, key in enumerate(fw.keys):
        call, result = _one(key, fw.steady[j], fw.outputs[j], fw.wait, arrays)
        phases = None
        if firsts is not None and fw.fresh is not None:
            first_call, _ = _one(key, fw.fresh[j](), fw.outputs[j], fw.wait, arrays)
            firsts[key] = _timed(lambda: first_call(0))  # noqa: B023 (called here, in this iteration)
            phases = _phases(fw.fresh[j], arrays[0])
        elif firsts is not None and fw.compiled and not fw.first_done:
            firsts[key] = _timed(lambda: call(0))  # noqa: B023 (called here, in this iteration)
        out.append(_Contender(key, call, result, phases))
    if firsts is not None and fw.compiled:
        fw.first_done = True
    return out


def _cpu_contenders(reward: Reward, sets: list[dict[str, Any]]) -> list[_Contender]:
    k, n = len(sets), len(next(iter(sets[0].values())))
    result = reward.new_result(n)
    evaluate, into = reward.evaluate, reward.evaluate_into

    def outputs() -> Outputs:
        ev = evaluate(**sets[0])
        return _as_outputs(ev.total, list(ev.terms.values()), ev.success)

    return [
        _Contender("cpu_evaluate", lambda i: evaluate(**sets[i % k]), outputs),
        _Contender("cpu_into", lambda i: into(result, **sets[i % k]), outputs),
    ]


# ---- checking, then timing -------------------------------------------------------------------


def _tolerance(dtype: str) -> tuple[float, float]:
    """``(rtol, atol)``: sums in another order than the left-to-right one rewardc emits, and libm
    calls of other libraries, differ in the last bits."""
    return (1e-12, 1e-12) if dtype == "float64" else (1e-5, 1e-6)


def _differs(got: Outputs, want: Outputs, dtype: str) -> str | None:
    rtol, atol = _tolerance(dtype)
    (gt, gterms, gs), (wt, wterms, ws) = got, want
    pairs = [("total", gt, wt), *((f"term {i}", g, w) for i, (g, w) in enumerate(zip(gterms, wterms, strict=False)))]
    if len(gterms) != len(wterms):
        return f"{len(gterms)} terms against {len(wterms)}"
    for what, g, w in pairs:
        g, w = np.asarray(g, dtype=np.float64), np.asarray(w, dtype=np.float64)
        if g.shape != w.shape:
            return f"{what}: shape {g.shape} against {w.shape}"
        bad = ~np.isclose(g, w, rtol=rtol, atol=atol, equal_nan=True)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            return (
                f"{what}: row {i} is {g.reshape(-1)[i]!r} against {w.reshape(-1)[i]!r} ({int(bad.sum())} rows differ)"
            )
    if (gs is None) != (ws is None):
        return "success: declared on one side only"
    if gs is not None and not np.array_equal(np.asarray(gs, dtype=bool), np.asarray(ws, dtype=bool)):
        return f"success: {int((np.asarray(gs, dtype=bool) != np.asarray(ws, dtype=bool)).sum())} rows differ"
    return None


def _check(res: BackendsResults, name: str, n: int, contenders: list[_Contender]) -> list[_Contender]:
    """The contenders whose outputs on set 0 equal the emitted function's of their framework (and,
    in float64, the CPU JIT's); the others are left out, with the difference said."""
    outputs = {c.key: c.outputs() for c in contenders}
    references = {
        "jax_hand": "jax_rewardc",
        "torch_hand": "torch_rewardc",
        "torch_compile_hand": "torch_compile_rewardc",
        # Every sum in the interpreter's order: held to the checks' tolerance against the default.
        "jax_rewardc_ordered": "jax_rewardc",
        "torch_rewardc_ordered": "torch_rewardc",
        "torch_compile_rewardc_ordered": "torch_compile_rewardc",
    }
    references |= {"torch_compile_rewardc": "torch_rewardc"}
    if res.dtype == "float64":
        references |= {"jax_rewardc": "cpu_evaluate", "torch_rewardc": "cpu_evaluate"}
    kept = []
    for c in contenders:
        against = references.get(c.key)
        why = (
            None if against is None or against not in outputs else _differs(outputs[c.key], outputs[against], res.dtype)
        )
        if against is None or why is None:
            kept.append(c)
        else:
            res.left_out[f"{name}: {c.key}"] = f"**left out at N = {n:,}: it differs from {LABELS[against]}: {why}**"
    return kept


def _functions(res: BackendsResults, reward: Reward, ref: Reference) -> list[_Functions]:
    """Each framework's functions of ``reward``; a framework that cannot run is skipped, and why said."""
    makers: list[tuple[tuple[str, ...], Callable[[], _Functions]]] = [
        (("jax_rewardc", "jax_hand"), lambda: _jax_functions(reward, ref, res.dtype, res.device)),
        (("torch_rewardc", "torch_hand"), lambda: _torch_functions(reward, ref, res.dtype, res.device, False)),
    ]
    if res.quick:
        res.skipped.setdefault("torch_compile_rewardc", "not measured: `--quick` (compiling takes tens of seconds)")
        res.skipped.setdefault("torch_compile_hand", "not measured: `--quick`")
    else:
        makers.append(
            (
                ("torch_compile_rewardc", "torch_compile_hand"),
                lambda: _torch_functions(reward, ref, res.dtype, res.device, True),
            )
        )
    out = []
    for keys, make in makers:
        if any(k in res.skipped for k in keys):
            continue
        try:
            out.append(make())
        except _Skip as e:
            res.skipped.update({k: str(e) for k in keys})
        except Exception as e:  # a framework missing or broken: said in the report, the rest measured
            traceback.print_exc()
            why = f"failed: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
            res.skipped.update(dict.fromkeys(keys, why))
    return out


def _warm_up(res: BackendsResults) -> None:
    """Starts each framework's compiler once on a trivial function, so that the first reward's
    compile does not pay the process's start-up (JAX's ``lower`` too: its first call in a process
    was measured at 423 ms on a reward whose later ones took 20-35 ms)."""
    try:
        jax, _, dev = _jax(res.device)
        x = jax.device_put(np.ones(8), dev)
        jax.block_until_ready(jax.jit(lambda x: x * 2.0 + 1.0)(x))
        jax.jit(lambda x: jax.numpy.where(x > 0.0, jax.numpy.sqrt(x), -x)).lower(x).compile()
    except Exception:  # the contenders say why JAX is missing
        pass
    if not res.quick:
        try:
            torch, dev = _torch(res.device)
            torch.compile(lambda x: x * 2.0 + 1.0, fullgraph=True, dynamic=True)(torch.ones(8, device=dev))
        except Exception:
            pass


def run_backends(
    root: Path,
    *,
    sizes: Sequence[int] | None = None,
    quick: bool = False,
    device: str = "cpu",
    dtype: str = "float64",
    rewards: Sequence[str] | None = None,
) -> BackendsResults:
    """Measures the section (see the module doc) and returns what it measured."""
    start = time.perf_counter()
    res = BackendsResults(
        machine=Machine.now(root),
        device=device,
        dtype=dtype,
        sizes=tuple(sizes) if sizes is not None else (QUICK_SIZES if quick else SIZES),
        quick=quick,
        rounds=3 if quick else 11,
        target_s=0.002 if quick else 0.02,
    )
    print(f"rewardc.bench backends: {device}, {dtype}, load {res.machine.load_start}", flush=True)
    _warm_up(res)
    for name in REFERENCES if rewards is None else rewards:
        ref = REFERENCES[name]
        reward = load(root / ref.path)
        res.emit_s[name] = _emit_times(reward)
        frameworks = _functions(res, reward, ref)
        for n in res.sizes:
            sets = ref.sets(n, n)
            firsts: dict[str, float] | None = {} if n == res.sizes[0] else None
            built: list[_Contender] = []
            for fw in frameworks:
                try:
                    built += _contenders(fw, sets, firsts)
                except Exception as e:  # e.g. torch.compile failing at its first call
                    traceback.print_exc()
                    why = f"failed at N = {n:,}: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
                    res.left_out.update({f"{name}: {k}": why for k in fw.keys})
            built += _cpu_contenders(
                reward, [{k: v.astype(np.float64, copy=False) for k, v in s.items()} for s in sets]
            )
            contenders = _check(res, name, n, built)
            stats = time_interleaved({c.key: c.call for c in contenders}, rounds=res.rounds, target=res.target_s)
            for key, s in stats.items():
                res.table.setdefault(name, {}).setdefault(key, {})[n] = s
            if firsts is not None:
                _compiles(res, name, contenders, firsts, stats)
            print(
                f"  {name:<16} N={n:<8} " + " ".join(f"{k}={s.median * 1e6:.1f}" for k, s in stats.items()), flush=True
            )
            del sets, contenders, built
    res.versions = _versions()
    res.machine.finish(time.perf_counter() - start)
    return res


def _emit_times(reward: Reward) -> dict[str, float]:
    times: dict[str, float] = {}
    for target in ("jax", "torch"):
        try:
            make = importlib.import_module(f"rewardc.{target}").compile
        except Exception:  # the contenders say why
            continue
        times[target] = statistics.median(_timed(functools.partial(make, reward)) for _ in range(5))
    return times


def _compiles(
    res: BackendsResults, name: str, contenders: list[_Contender], firsts: dict[str, float], stats: dict[str, Stats]
) -> None:
    """First calls against the steady state, at the smallest N (JAX compiles for every new shape;
    ``torch.compile(dynamic=True)`` once for all), and JAX's phases apart."""
    for c in contenders:
        if c.key in firsts and c.key in stats:
            trace_lower = xla = None
            if c.phases:
                # The median of three fresh functions' phases: one is at the mercy of a GC pause.
                runs = [c.phases() for _ in range(3)]
                trace_lower, xla = statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)
            res.compiles.setdefault(name, {})[c.key] = Compile(firsts[c.key] - stats[c.key].median, trace_lower, xla)


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    found = {}
    for name in ("jax", "jaxlib", "torch", "numpy"):
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    return found


# ---- the report ------------------------------------------------------------------------------


def _us(seconds: float) -> str:
    us = seconds * 1e6
    return f"{us:.2f}" if us < 10 else f"{us:.1f}" if us < 100 else f"{us:,.0f}"


def _ms(seconds: float | None) -> str:
    return "" if seconds is None else f"{seconds * 1e3:.1f}"


def _n(n: int) -> str:
    return "10^6" if n == 1_000_000 else f"{n:,}"


def _ratios(res: BackendsResults) -> dict[str, dict[str, dict[int, float]]]:
    """pair -> reward -> n -> hand-written time over emitted time (the emitted throughput over the hand-written)."""
    out: dict[str, dict[str, dict[int, float]]] = {}
    for emitted, hand, pair in PAIRS:
        for reward, rows in res.table.items():
            if emitted in rows and hand in rows:
                for n in res.sizes:
                    if n in rows[emitted] and n in rows[hand]:
                        ratio = rows[hand][n].median / rows[emitted][n].median
                        out.setdefault(pair, {}).setdefault(reward, {})[n] = ratio
    return out


def _goals(res: BackendsResults) -> list[str]:
    lines = []
    for pair, by_reward in _ratios(res).items():
        cells = [r for by_n in by_reward.values() for r in by_n.values()]
        met = sum(1 for r in cells if r >= THROUGHPUT_GOAL)
        worst = min(by_reward.items(), key=lambda kv: min(kv[1].values()))
        worst_n = min(worst[1], key=lambda n: worst[1][n])
        verdict = "**met**" if met == len(cells) else f"**not met** in {len(cells) - met} of {len(cells)}"
        lines.append(
            f"- {pair}: emitted / hand-written throughput ≥ {THROUGHPUT_GOAL}: {verdict} (reward x N); "
            f"median {statistics.median(cells):.2f}x, lowest {worst[1][worst_n]:.2f}x ({worst[0]}, N = {_n(worst_n)})."
        )

    def traced(key: str) -> dict[str, float]:
        out = {}
        for reward, by_key in res.compiles.items():
            t = by_key[key].trace_lower if key in by_key else None
            if t is not None:
                out[reward] = t
        return out

    ours, hand = traced("jax_rewardc"), traced("jax_hand")
    if ours:
        # What a first call costs beyond XLA's compile is JAX's tracing and lowering, timed on
        # their own (the difference of two noisy times, first call minus steady minus XLA, is
        # in the table below).
        met = sum(1 for t in ours.values() if t < TRACE_GOAL_S)
        verdict = "**met**" if met == len(ours) else f"**not met** for {len(ours) - met} of {len(ours)} rewards"
        also = f"; the hand-written `jnp`'s {_span(hand.values())} ms" if hand else ""
        lines.append(
            f"- rewardc-JAX's tracing and lowering (`jax.jit(f).lower(x)`, the first call's cost beyond XLA's "
            f"compile) < {TRACE_GOAL_S * 1e3:.0f} ms: {verdict}: {_span(ours.values())} ms at N = {_n(res.sizes[0])}"
            f"{also}."
        )
    return lines


def _span(seconds: Iterable[float]) -> str:
    values = sorted(seconds)
    return f"{values[0] * 1e3:.1f}-{values[-1] * 1e3:.1f}"


def _time_table(res: BackendsResults, reward: str) -> list[str]:
    rows = res.table.get(reward, {})
    lines = [
        "| contender | " + " | ".join(f"N = {_n(n)}" for n in res.sizes) + " |",
        "|---|" + "---:|" * len(res.sizes),
    ]
    for key in LABELS:
        if key in rows:
            by_n = rows[key]
            cells = [
                f"{_us(by_n[n].median)} ({_us(by_n[n].q1)}-{_us(by_n[n].q3)})" if n in by_n else "" for n in res.sizes
            ]
            lines.append(f"| {LABELS[key]} | " + " | ".join(cells) + " |")
    return lines


def _ratio_table(res: BackendsResults) -> list[str]:
    ratios = _ratios(res)
    if not ratios:
        return []
    cols = [(pair, n) for pair in ratios for n in res.sizes]
    lines = [
        "| reward | " + " | ".join(f"{pair}, N = {_n(n)}" for pair, n in cols) + " |",
        "|---|" + "---:|" * len(cols),
    ]
    for reward in res.table:
        cells = [f"{ratios[p][reward][n]:.2f}" if n in ratios[p].get(reward, {}) else "" for p, n in cols]
        lines.append(f"| {reward} | " + " | ".join(cells) + " |")
    return lines


def _compile_table(res: BackendsResults) -> list[str]:
    if not res.compiles:
        return []
    lines = [
        "| reward | contender | first call minus steady state, ms | trace + lower, ms | XLA compile, ms | "
        "first call minus steady minus XLA, ms |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for reward, by_key in res.compiles.items():
        for key, c in by_key.items():
            beyond = _ms(c.first_minus_steady - c.xla) if c.xla is not None else ""
            lines.append(
                f"| {reward} | {LABELS[key]} | {_ms(c.first_minus_steady)} | {_ms(c.trace_lower)} | {_ms(c.xla)} | {beyond} |"
            )
    emit = [(r, t) for r, t in res.emit_s.items() if t]
    if emit:
        lines += [
            "",
            "`rewardc.jax.compile` / `rewardc.torch.compile` themselves (emit the module, run it; median of 5): ",
        ]
        lines[-1] += (
            "; ".join(
                f"{r} " + " / ".join(f"{t[k] * 1e3:.1f}" for k in ("jax", "torch") if k in t) + " ms" for r, t in emit
            )
            + "."
        )
    return lines


def render(res: BackendsResults, plot_name: str | None, command: str) -> str:
    """The generated section, markers included."""
    m = res.machine
    load_start = " / ".join(f"{x:.2f}" for x in m.load_start)
    load_end = " / ".join(f"{x:.2f}" for x in m.load_end) if m.load_end else "?"
    versions = ", ".join(f"{k} {v}" for k, v in res.versions.items())
    lines = [
        BEGIN,
        "## Backends side by side: `python -m rewardc.bench --sections backends`",
        "",
        f"Generated by `{command}`; everything up to the end marker is rewritten by the next run of this section.",
        "",
        f"- Device: {res.device}; dtype {res.dtype}. Machine: {m.cpu}, {m.cores} cores; Python {m.python}; {versions}.",
        f"- Load average (1 / 5 / 15 min): {load_start} at the start, {load_end} at the end"
        + (
            " (**a busy machine**: figures are noisy upper bounds)"
            if max(m.load_start[0], (m.load_end or (0,))[0]) > m.cores / 2
            else ""
        )
        + ".",
        f"- Run: {m.started}, commit `{m.commit}`, {m.seconds:.0f} s"
        + (" (`--quick`: tiny batches, few samples, not figures to quote)" if res.quick else "")
        + ".",
        "",
        "### Goals (issue 18)",
        "",
        *_goals(res),
        "",
        "### Time per call, µs (median, interquartile range)",
        "",
        f"Each cell is the median over {res.rounds} samples of about {res.target_s * 1e3:.0f} ms each, the "
        "contenders taking their samples in turns. "
        f"From N = {_n(FRESH_FROM_N)} on, calls cycle through input sets spanning {FRESH_POOL_BYTES >> 20} MiB, "
        "so no call finds its inputs in the caches. Before timing, at every N, each hand-written reference's total, "
        "terms and success were compared with the emitted function's of its framework on the same inputs, and "
        + ("the emitted functions' with the CPU JIT's " if res.dtype == "float64" else "")
        + f"(relative tolerance {_tolerance(res.dtype)[0]:g}: the references sum with the framework's `.sum(-1)`, "
        "rewardc left to right up to 8 lanes). JAX and torch run on one thread (XLA's multi-threaded Eigen off, "
        "`torch.set_num_threads(1)`), JAX's inputs are device arrays made once and every call waits for its "
        "result; `torch.compile` is `fullgraph=True, dynamic=True` (one graph for every N). The CPU JIT reads "
        "float64 numpy arrays and splits a batch of 131,072 rows or more across the cores.",
        "",
    ]
    if plot_name:
        lines += [f"![time per call against N, log-log, by reward and contender]({plot_name})", ""]
    for reward in res.table:
        lines += [f"#### {reward} (`{REFERENCES[reward].path}`)", "", *_time_table(res, reward), ""]
    ratio_lines = _ratio_table(res)
    if ratio_lines:
        lines += ["### Emitted over hand-written throughput (hand-written time / emitted time)", "", *ratio_lines, ""]
    compile_lines = _compile_table(res)
    if compile_lines:
        lines += [
            f"### Compile and trace overhead, at N = {_n(res.sizes[0])}",
            "",
            "A fresh jitted function's first call, minus the median steady-state call; for JAX, apart, "
            "`jax.jit(f).lower(x)` (tracing and lowering) and `.compile()` (XLA), the median over three other fresh functions.",
            "",
            *compile_lines,
            "",
        ]
    gaps = {**{LABELS[k]: v for k, v in res.skipped.items()}, **res.left_out}
    if gaps:
        lines += ["### Not measured", "", *(f"- {k}: {v}" for k, v in gaps.items()), ""]
    lines.append(END)
    return "\n".join(lines) + "\n"


def plot(res: BackendsResults, path: Path) -> None:
    """Time per call against N, log-log, one panel per reward (a PNG)."""
    from ._report import log_log_panels

    log_log_panels(
        res.table,
        res.sizes,
        lambda key: STYLES.get(key, ("gray", "-", 1.2)),
        lambda key: LABELS.get(key, key),
        path,
        ncol=2,
        title=f"rewardc backends against hand-written code ({res.device}, {res.dtype})",
        dpi=100,
        metadata={"Software": None},
    )


def write_section(res: BackendsResults, out: Path, plot_path: Path | None, command: str) -> None:
    """Writes the plot and replaces this section of ``out`` (appending it the first time)."""
    from ._report import replace_section

    link = None
    if plot_path is not None and res.table:
        plot_path.parent.mkdir(parents=True, exist_ok=True)
        plot(res, plot_path)
        link = os.path.relpath(plot_path, out.parent)
    replace_section(out, BEGIN, END, render(res, link, command))
