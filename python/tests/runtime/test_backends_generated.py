"""The emitted JAX, PyTorch and NumPy modules against the interpreter, on generated programs.

The programs and their input batches are the fuzz generator's (`tests/backends/generated/`,
written by `crates/rewardc-fuzzgen/examples/programs.rs`; `REWARDC_BACKENDS_CORPUS` names
another directory of them, as `scripts/fuzz_backends.py` does): `.reward` sources and IR built
node by node, which reaches every op of the table, on rows of edge values (signed zeros,
infinities, NaNs, the extremes, denormals, any bit pattern). Each is held to the bounds of
docs/backends.md:

- float64, numpy and eager torch: bit for bit equal to the interpreter (NaN equal to NaN, the
  sign of zero compared), with every libm call (and torch's `sqrt`) checked on its own
  operands: within `LIBM_ULPS` of the interpreter's result of the same call, which is then what
  the module goes on computing with, so one ulp of a libm function cannot hide or excuse a
  difference anywhere else.
- float64, eager jax: the same, but XLA on the CPU treats subnormal operands and results of
  every operation as zero, so jax is held bit for bit to the torch module run with
  `torch.set_flush_denormal(True)` (the same flushing in hardware, on the ops torch's eager
  run, which is the interpreter's operations, performs), its libm calls within `LIBM_ULPS_JAX`
  ulps of the interpreter's on flushed operands, away from subnormals.
- `jax.jit`, on every `JIT_EVERY`th program: bit for bit equal to eager jax where the emitted
  code has no product and no libm call, and within `JIT_RTOL` of it (relative to
  `max(1, |value|)`) where it has: XLA contracts `a * b + c` into a fused multiply-add
  (docs/backends.md, "FMA contraction") and folds a libm call of constants at compile time
  with its own implementation (measured on a generated program: `tanh` of the constant 7, one
  ulp off the eager result).
- float32, every target: within `F32_RTOL` of the interpreter's float64 result on the same
  float32-rounded inputs, relative to `max(1, |value|)`, on the programs whose constants are
  float32 numbers and the rows where the float64 result is in float32's range and moves by less
  than a tenth of the bound when the inputs move by one float32 rounding (elsewhere the reward's
  conditioning, not the backend, decides a float32 result).
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import numpy as np
import pytest
import torch

import rewardc
from conftest import REPO
from test_backends import F32_RTOL, LIBM_ULPS, LIBM_ULPS_JAX

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402

from rewardc.emitted import load_module  # noqa: E402

CORPUS = Path(os.environ.get("REWARDC_BACKENDS_CORPUS", REPO / "tests" / "backends" / "generated"))
TARGETS = ("numpy", "jax", "torch")
#: One program in this many also runs under `jax.jit` (compiling is the expensive part).
JIT_EVERY = 8

#: The libm calls of each target's emitted code (the op table's spellings), by the IR op each is.
NUMPY_LIBM = {name: name for name in ("exp", "log", "tanh", "sin", "cos", "tan", "sinh", "cosh")}
NUMPY_LIBM |= {"arcsin": "asin", "arccos": "acos", "arctan": "atan", "arccosh": "acosh", "arctanh": "atanh"}
NUMPY_LIBM |= {"power": "pow", "arctan2": "atan2"}
LIBM = {
    "numpy": NUMPY_LIBM,
    "jax": NUMPY_LIBM,
    # torch's float64 sqrt was measured 1 ulp off on some rows (docs/backends.md): a libm call there.
    "torch": {op: op for op in NUMPY_LIBM.values()} | {"sqrt": "sqrt"},
}
BINARY = {"pow", "atan2"}
TINY = np.finfo(np.float64).tiny


@dataclass
class Case:
    name: str
    reward: rewardc.Reward
    rows: int
    inputs: dict[str, np.ndarray]


def _names() -> list[str]:
    return sorted(p.name.removesuffix(".inputs.json") for p in CORPUS.glob("*.inputs.json"))


@functools.cache
def _case(name: str) -> Case:
    source = CORPUS / f"{name}.reward"
    if source.exists():
        reward = rewardc.load(source, backend="interp")
    else:
        reward = rewardc.from_ir((CORPUS / f"{name}.ir.json").read_text(), backend="interp")
    batch = json.loads((CORPUS / f"{name}.inputs.json").read_text())
    rows = batch["rows"]
    inputs: dict[str, np.ndarray] = {}
    for inp in reward.inputs:
        lanes = batch["inputs"][inp.name]
        if inp.type == "bool":
            inputs[inp.name] = np.array(lanes, dtype=np.uint8) != 0
            continue
        x = np.array([int(h, 16) for h in lanes], dtype=np.uint64).view(np.float64)
        inputs[inp.name] = x if inp.type == "scalar" else x.reshape(rows, -1)
    return Case(name, reward, rows if reward.inputs else 1, inputs)


@dataclass
class Result:
    total: np.ndarray
    terms: dict[str, np.ndarray]
    success: np.ndarray | None


def _np(x: Any) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().numpy()
    return np.asarray(x)


def _interp(case: Case, inputs: dict[str, np.ndarray]) -> Result:
    ev = case.reward.evaluate(**inputs)
    success = None if ev.success is None else np.asarray(ev.success, dtype=bool)
    return Result(np.asarray(ev.total), {k: np.asarray(v) for k, v in ev.terms.items()}, success)


def _convert(target: str, a: np.ndarray) -> Any:
    if target == "jax":
        return jnp.asarray(a)
    if target == "torch":
        return torch.as_tensor(a)
    return a


def _run(
    case: Case, module: Any, target: str, dtype: Any, inputs: dict[str, np.ndarray] | None = None, flush: bool = False
) -> Result:
    given = case.inputs if inputs is None else inputs
    arrays = {k: _convert(target, v if v.dtype == bool else v.astype(dtype)) for k, v in given.items()}
    with np.errstate(all="ignore"), torch_flush(flush):
        out = module.reward(arrays)
    shape = (case.rows,)
    total = _np(out.total).reshape(shape)
    terms = {k: _np(v).reshape(shape) for k, v in out.terms.items()}
    success = None if out.success is None else _np(out.success).reshape(shape)
    return Result(total, terms, success)


def _flush(x: np.ndarray) -> np.ndarray:
    """Subnormals to zero of the same sign, as XLA on the CPU treats them."""
    return np.where(np.abs(x) < TINY, np.copysign(0.0, x), x)


def _acosh(x: float) -> float:
    # Rust's f64::acosh, which the interpreter calls (sqrt and glibc's log, as math's).
    return math.nan if x < 1.0 else math.log(x + math.sqrt(x - 1.0) * math.sqrt(x + 1.0))


def _atanh(x: float) -> float:
    # Rust's f64::atanh: 0.5 * ln_1p(2x / (1 - x)), with IEEE division (math's raises on 1).
    d = 1.0 - x
    q = 2.0 * x / d if d != 0 else math.copysign(math.inf, 2.0 * x) if x != 0 else math.nan
    if math.isnan(q) or q < -1.0:
        return math.nan
    return 0.5 * (-math.inf if q == -1.0 else math.inf if q == math.inf else math.log1p(q))


#: Libm functions no IR op calls directly (the tolerance sigmoids' scales do), so no one-op
#: program can give the interpreter's result: the same formulas, in Python.
RUST_ONLY: dict[str, Callable[[float], float]] = {"acosh": _acosh, "atanh": _atanh}


def _subnormal(x: np.ndarray) -> np.ndarray:
    return (x != 0) & (np.abs(x) < TINY)


@functools.cache
def _reference(op: str) -> rewardc.Reward:
    """The interpreter's `op` of inputs `a` (and `b`), as IR: not every libm op is a built-in."""
    call = {"kind": "binary", "op": op, "lhs": 0, "rhs": 1} if op in BINARY else {"kind": "unary", "op": op, "arg": 0}
    ir = {
        "version": 1,
        "name": "libm",
        "inputs": [{"name": "a", "ty": "scalar"}, {"name": "b", "ty": "scalar"}],
        "params": [],
        "lets": [],
        "success": None,
        "terms": [{"name": "y", "value": 2}],
        "nodes": [
            {"ty": "scalar", "kind": "input", "index": 0},
            {"ty": "scalar", "kind": "input", "index": 1},
            {"ty": "scalar", **call},
        ],
    }
    return rewardc.from_ir(json.dumps(ir), backend="interp")


def _same_bits(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    return (got.view(np.int64) == want.view(np.int64)) | (np.isnan(got) & np.isnan(want))


#: What makes a tensor from a value: XLA keeps a subnormal constant, while torch's conversion
#: under `set_flush_denormal` flushes it.
CREATIONS = {"tensor", "as_tensor"}


def _unflushed(f: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    with torch_flush(False):
        return f(*args, **kwargs)


class Libm:
    """A stand-in for a module's array library whose libm calls return the interpreter's result.

    Each call is checked first: the library's own result must be within `ulps` of the
    interpreter's on the same operands (both flushed when `flush`), or the failure is recorded.
    """

    def __init__(self, library: Any, target: str, ulps: int, flush: bool, failures: list[str]) -> None:
        self._library = library
        self._target = target
        self._ulps = ulps
        self._flush = flush
        self._failures = failures

    def __getattr__(self, name: str) -> Any:
        real = getattr(self._library, name)
        if name in CREATIONS and self._target == "torch":
            return functools.partial(_unflushed, real)
        op = LIBM[self._target].get(name)
        if op is None:
            return real
        return functools.partial(self._call, name, real, op)

    def _call(self, name: str, real: Callable[..., Any], op: str, *args: Any) -> Any:
        result = real(*args)
        # The check runs without the flush mode, which would flush its own arithmetic (and repr).
        with torch_flush(False):
            return self._check(name, result, op, *args)

    def _check(self, name: str, result: Any, op: str, *args: Any) -> Any:
        got = _np(result).astype(np.float64)
        operands = np.broadcast_arrays(*(_np(a).astype(np.float64) for a in args))
        flat = [o.reshape(-1) for o in operands]
        shape = operands[0].shape
        want = self._interp(op, flat, shape)
        got = np.broadcast_to(got, shape)
        ok = self._near(got, want)
        if self._flush:
            # Away from subnormals (docs/backends.md): an operand or result that is one may be
            # flushed to zero or not.
            want = _flush(want)
            ok |= self._near(got, _flush(self._interp(op, [_flush(o) for o in flat], shape)))
            ok |= self._near(got, want) | _subnormal(want)
            for o in flat:
                ok |= _subnormal(o).reshape(shape)
        if not ok.all():
            i = np.flatnonzero(~ok.reshape(-1))[0]
            at = ", ".join(repr(float(o.reshape(-1)[i])) for o in operands)
            self._failures.append(
                f"{self._target} {name}({at}) = {float(got.reshape(-1)[i])!r}, "
                f"the interpreter's {float(want.reshape(-1)[i])!r} (bound {self._ulps} ulps)"
            )
        if self._flush:
            want = _flush(self._interp(op, [_flush(o) for o in flat], shape))
        if self._target == "torch":
            return torch.as_tensor(want.copy())
        return _convert(self._target, want)

    @staticmethod
    def _interp(op: str, operands: list[np.ndarray], shape: tuple[int, ...]) -> np.ndarray:
        if op in RUST_ONLY:
            return np.array([RUST_ONLY[op](x) for x in operands[0].tolist()], dtype=np.float64).reshape(shape)
        a = operands[0]
        b = operands[1] if len(operands) > 1 else np.zeros_like(a)
        with torch_flush(False):
            y = _reference(op).evaluate(a=a, b=b).terms["y"]
        return np.asarray(y).reshape(shape)

    def _near(self, got: np.ndarray, want: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            err = np.abs(got - want) / np.spacing(np.abs(want))
        return _same_bits(got, want) | (np.isfinite(want) & (want != 0) & (err <= self._ulps))


_flushing = [False]


@contextlib.contextmanager
def torch_flush(on: bool) -> Iterator[None]:
    """`torch.set_flush_denormal(on)` for the block, and the mode before it after it."""
    before = _flushing[0]
    assert torch.set_flush_denormal(on) or not on, "no flush-to-zero mode on this CPU"
    _flushing[0] = on
    try:
        yield
    finally:
        torch.set_flush_denormal(before)
        _flushing[0] = before


_LIBRARY_NAME = {"numpy": "np", "jax": "jnp", "torch": "torch"}


def _module(case: Case, target: str, ulps: int = 0, flush: bool = False, failures: list[str] | None = None) -> Any:
    """The emitted module; with `failures`, its libm calls go through `Libm`."""
    module = load_module(case.reward, target, ordered_sums=True)
    if failures is not None:
        name = _LIBRARY_NAME[target]
        module.__dict__[name] = Libm(module.__dict__[name], target, ulps, flush, failures)
    return module


def _differences(got: Result, want: Result, same: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> list[str]:
    found = []
    if list(got.terms) != list(want.terms):
        found.append(f"terms {list(got.terms)}, want {list(want.terms)}")
        if set(got.terms) != set(want.terms):
            return found
    for key, g, w in [
        ("total", got.total, want.total),
        *((f"term {k}", got.terms[k], v) for k, v in want.terms.items()),
    ]:
        bad = np.flatnonzero(~same(g, w))
        if bad.size:
            found.append(f"{key}: rows {bad[:4].tolist()}: got {g[bad[:4]].tolist()}, want {w[bad[:4]].tolist()}")
    if (got.success is None) != (want.success is None):
        found.append("success declared by one and not the other")
    elif got.success is not None and want.success is not None:
        bad = np.flatnonzero(got.success != want.success)
        if bad.size:
            found.append(f"success: rows {bad[:4].tolist()}")
    return found


def _float64(case: Case, target: str) -> list[str]:
    failures: list[str] = []
    if target == "jax":
        want = _run(case, _module(case, "torch", LIBM_ULPS, True, failures), "torch", np.float64, flush=True)
        got = _run(case, _module(case, "jax", LIBM_ULPS_JAX, True, failures), "jax", np.float64)
    else:
        want = _interp(case, case.inputs)
        got = _run(case, _module(case, target, LIBM_ULPS, False, failures), target, np.float64)
    return failures + _differences(got, want, _same_bits)


# Programs that fail today, each a deviation recorded in docs/backends.md ("Known
# deviations"); strict, so a case that starts to pass fails until its entry is removed.
KNOWN_DEVIATIONS: dict[tuple[str, str, str], str] = {}


def _params(kind: str) -> list[Any]:
    out = []
    for name in _names():
        for t in TARGETS:
            known = KNOWN_DEVIATIONS.get((kind, name, t))
            marks = [pytest.mark.xfail(strict=True, reason=known)] if known else []
            out.append(pytest.param(name, t, id=f"{name}-{t}", marks=marks))
    return out


def test_the_corpus_is_there() -> None:
    names = _names()
    assert len(names) >= 100 or "REWARDC_BACKENDS_CORPUS" in os.environ, f"{CORPUS}: {len(names)} programs"
    kinds = {(CORPUS / f"{n}.reward").exists() for n in names}
    assert kinds == {True, False}, "both sources and IR programs"


@pytest.mark.parametrize(("name", "target"), _params("float64"))
def test_float64_is_the_interpreters(name: str, target: str) -> None:
    found = _float64(_case(name), target)
    assert not found, "\n".join(found[:8])


def _jit_names() -> list[str]:
    return _names()[::JIT_EVERY]


@pytest.mark.parametrize("name", _jit_names())
def test_jax_jit_is_eager_jax(name: str) -> None:
    case = _case(name)
    module = _module(case, "jax")
    eager = _run(case, module, "jax", np.float64)
    module.reward = jax.jit(module.reward)
    jitted = _run(case, module, "jax", np.float64)
    # A jitted function's dict comes back in key order (jax flattens a dict sorted by key).
    jitted.terms = {k: jitted.terms[k] for k in eager.terms}
    exact = not FUSABLE.search(case.reward.emit("jax"))
    found = _differences(jitted, eager, _same_bits if exact else _near_jit)
    assert not found, "\n".join(found[:8])


#: What XLA may compute otherwise under `jax.jit`: a product it can contract into a fused
#: multiply-add, and a libm call it can fold at compile time with another implementation.
FUSABLE = re.compile(r" \* |_dot\(|_norm|_quat|_tolerance|_sigmoid|jnp\.(" + "|".join(NUMPY_LIBM) + r")\(")
#: Jitted against eager jax where `FUSABLE` allows a difference, relative to max(1, |eager|).
JIT_RTOL = 1e-12


def _near_jit(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", over="ignore"):
        near = np.abs(got - want) <= JIT_RTOL * np.maximum(1.0, np.abs(want))
    return _same_bits(got, want) | (np.isfinite(want) & near)


#: float32 is compared where the float64 value is within float32's range and moves by less than
#: `F32_RTOL / 10` when every input lane moves by one float32 rounding (`2**-24`, relative):
#: elsewhere the reward's own conditioning, not the backend, decides the float32 result.
F32_RANGE = 1e30
F32_STEP = 2.0**-24


def _float32_rows(case: Case, rounded: dict[str, np.ndarray], want: Result) -> np.ndarray:
    keep = np.ones(case.rows, dtype=bool)
    for scale in (1 + F32_STEP, 1 - F32_STEP):
        moved = _interp(case, {k: v if v.dtype == bool else v * scale for k, v in rounded.items()})
        for w, m in [(want.total, moved.total), *((want.terms[k], moved.terms[k]) for k in want.terms)]:
            with np.errstate(invalid="ignore", over="ignore"):
                keep &= np.abs(m - w) <= F32_RTOL / 10 * np.maximum(1.0, np.abs(w))
    for w in [want.total, *want.terms.values()]:
        keep &= np.abs(w) <= F32_RANGE
    return keep


def _constants(case: Case) -> np.ndarray:
    """Every number the program's IR holds: its constants and its params' defaults."""
    ir = json.loads(case.reward.ir)
    values = [n["value"] for n in ir["nodes"] if n["kind"] == "const"] + [p["default"] for p in ir["params"]]
    lanes = [x for v in values for lane in v.values() for x in (lane if isinstance(lane, list) else [lane])]
    return np.array([float(x) for x in lanes if not isinstance(x, bool)], dtype=np.float64)


def _float32_program(case: Case) -> bool:
    """Its constants are float32 numbers (or 0, inf, NaN): float32 does not make them 0 or inf."""
    c = np.abs(_constants(case))
    return bool(np.all((c == 0) | ~np.isfinite(c) | ((c >= 1 / F32_RANGE) & (c <= F32_RANGE))))


@pytest.mark.parametrize(("name", "target"), _params("float32"))
def test_float32_is_within_the_bound(name: str, target: str) -> None:
    case = _case(name)
    if not _float32_program(case):
        pytest.skip("a constant outside float32's range")
    rounded = {k: v if v.dtype == bool else v.astype(np.float32).astype(np.float64) for k, v in case.inputs.items()}
    want = _interp(case, rounded)
    keep = _float32_rows(case, rounded, want)
    got = _run(case, _module(case, target), target, np.float32, rounded)

    def near(g: np.ndarray, w: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore", over="ignore"):
            return ~keep | (np.abs(g - w) <= F32_RTOL * np.maximum(1.0, np.abs(w)))

    got.success = want.success = None  # a comparison at its threshold may go either way
    found = _differences(got, want, near)
    assert not found, "\n".join(found[:8])


DIVISION = """
reward division
input x: scalar
input v: vec3
param d = 3
term by_param = x / d
term mean = mean(v)
term by_constant = v.x / 7
"""


@pytest.mark.parametrize(
    "target",
    [
        "numpy",
        "torch",
        pytest.param(
            "jax",
            marks=pytest.mark.xfail(
                strict=True,
                raises=AssertionError,
                reason="XLA on the CPU divides by a divisor broadcast over the batch as a multiplication by its "
                "reciprocal (docs/backends.md, known deviations)",
            ),
        ),
    ],
)
def test_division_by_a_broadcast_divisor_is_correctly_rounded(target: str) -> None:
    # Found on generated programs: `mean` (a sum divided by the width) one ulp off in eager jax.
    reward = rewardc.loads(DIVISION, backend="interp")
    rng = np.random.default_rng(18)
    inputs = {"x": rng.normal(0, 3, 1000), "v": rng.normal(0, 3, (1000, 3))}
    case = Case("division", reward, 1000, inputs)
    found = _differences(
        _run(case, load_module(reward, target, ordered_sums=True), target, np.float64),
        _interp(case, inputs),
        _same_bits,
    )
    assert not found, "\n".join(found)
