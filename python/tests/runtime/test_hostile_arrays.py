"""Hostile inputs to `Reward.evaluate` from Python.

Every input name the language accepts is passable (Python keywords,
`self`, the method's own parameter names); wrong dtypes and shapes,
non-finite values, empty batches, strided, Fortran-ordered, byte-swapped,
unaligned and read-only arrays, arrays resized or freed by another thread
while the kernel runs, and eight threads sharing one `Reward` each get a
correct result or a clear exception naming the input; memory stays flat
over 10^5 evaluations.

The cases that hand the native layer unusual memory run in a fresh
interpreter (`isolated`), so that a crash fails the test instead of killing
pytest. Correct results are checked against independent numpy
implementations written in the reference interpreter's operation order
(see conftest.py), to the bit.
"""

from __future__ import annotations

import array
import inspect
import itertools
import json
import keyword
import os
import re
import resource
import signal
import subprocess
import sys
import threading
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rewardc
from rewardc import _native

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
AXES = ROOT / "rewards" / "paper" / "axes_priority.reward"
BACKENDS: list[str] = list(_native.BACKENDS)
#: Batches of at least this many rows run without the GIL, on copies of the inputs.
RELEASE_GIL_ROWS: int = _native.RELEASE_GIL_ROWS

# One input of each type, a param, two terms and a success.
MIXED = """
reward mixed
input x: scalar
input done: bool
input v: vec3
param k = 2
term lin = k * x + v.x - v.y * v.z
term gated = if done then x else -x
success done and x > 0
"""


def mixed_reference(x: np.ndarray, done: np.ndarray, v: np.ndarray, k: float = 2.0) -> dict[str, np.ndarray]:
    """MIXED in numpy; `done` is true where non-zero."""
    x, v = np.asarray(x, dtype=np.float64), np.asarray(v, dtype=np.float64)
    on = np.asarray(done).view(np.uint8) != 0 if np.asarray(done).dtype == np.bool_ else np.asarray(done) != 0
    lin = (k * x + v[..., 0]) - v[..., 1] * v[..., 2]
    gated = np.where(on, x, -x)
    return {"total": lin + gated, "lin": lin, "gated": gated, "success": on & (x > 0)}


def axes_reference(grip: np.ndarray, achieved: np.ndarray, goal: np.ndarray) -> dict[str, np.ndarray]:
    """rewards/paper/axes_priority.reward in numpy."""
    grip, achieved, goal = (np.asarray(a, dtype=np.float64) for a in (grip, achieved, goal))
    d = achieved - goal
    dist = np.sqrt((d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) + d[..., 2] * d[..., 2])
    success = dist < 0.05
    sparse = np.where(success, 0.0, -1.0)
    off = np.abs(grip - goal)
    axes = -((10.0 * off[..., 0] + 5.0 * off[..., 1]) + 1.0 * off[..., 2])
    return {"total": sparse + axes, "sparse": sparse, "axes": axes, "success": success}


def assert_same_bits(got: np.ndarray, want: np.ndarray, what: str) -> None:
    """Equal to the bit, except that any NaN matches any NaN."""
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape, f"{what}: shape {got.shape} != {want.shape}"
    if got.dtype == np.bool_ or want.dtype == np.bool_:
        np.testing.assert_array_equal(got, want, err_msg=what)
        return
    nan = np.isnan(want)
    np.testing.assert_array_equal(np.isnan(got), nan, err_msg=f"{what}: NaN positions")
    np.testing.assert_array_equal(got[~nan].view(np.uint64), want[~nan].view(np.uint64), err_msg=what)


def assert_evaluation(ev: rewardc.Evaluation, want: dict[str, np.ndarray], what: str) -> None:
    assert ev.total.dtype == np.float64 and ev.total.flags.c_contiguous, what
    assert_same_bits(ev.total, want["total"], f"{what}: total")
    for name, values in ev.terms.items():
        assert_same_bits(values, want[name], f"{what}: term `{name}`")
    assert ev.success is not None and ev.success.dtype == np.bool_, what
    assert_same_bits(ev.success, want["success"], f"{what}: success")


def raises_naming(name: str, what: str, call: Callable[..., object], /, *args: Any, **kwargs: Any) -> str:
    """`call(*args, **kwargs)` raises ValueError whose one-line message names input `name` in backticks.

    Positional-only, so that `kwargs` may hold inputs of any name."""
    try:
        call(*args, **kwargs)
    except ValueError as e:
        message = str(e)
        assert f"`{name}`" in message and "\n" not in message, f"{what}: {message!r}"
        return message
    except BaseException as e:  # any other exception is the failure being reported
        raise AssertionError(f"{what}: expected ValueError naming `{name}`, got {type(e).__name__}: {e}") from e
    raise AssertionError(f"{what}: no error")


def isolated(case: Callable[[], object], timeout: float = 600) -> str:
    """Runs `case`, a module-level function of this file, in a fresh interpreter; returns its stdout.

    A crash (death by a signal) or an exception fails the calling test with the child's stderr,
    which has faulthandler's traceback of every thread.
    """
    code = f"import {Path(__file__).stem} as m; m.{case.__name__}()"
    proc = subprocess.run(
        [sys.executable, "-X", "faulthandler", "-c", code],
        cwd=HERE,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if proc.returncode < 0:
        pytest.fail(
            f"{case.__name__} crashed the interpreter with {signal.Signals(-proc.returncode).name}:\n{proc.stderr}"
        )
    if proc.returncode != 0:
        pytest.fail(f"{case.__name__} failed (exit {proc.returncode}):\n{proc.stderr}")
    return proc.stdout


def mixed_batch(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"x": rng.normal(size=n), "done": rng.random(n) < 0.5, "v": rng.normal(size=(n, 3))}


def axes_batch(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    goal = rng.uniform(1.0, 1.6, size=(n, 3))
    achieved = goal + rng.normal(scale=0.04, size=(n, 3))
    grip = goal + rng.normal(scale=0.05, size=(n, 3))
    return {"grip": grip, "achieved": achieved, "goal": goal}


# -- Names ----------------------------------------------------------------------------------------


def language_keywords() -> set[str]:
    """The language's keywords, read from the grammar's `keyword` rule (declared names may not be one)."""
    grammar = (ROOT / "crates" / "rewardc-syntax" / "src" / "reward.pest").read_text()
    rule = re.search(r"^keyword\s*=\s*@\{(.*?)\}", grammar, re.S | re.M)
    assert rule is not None, "crates/rewardc-syntax/src/reward.pest has no `keyword` rule"
    return set(re.findall(r'"(\w+)"', rule.group(1)))


KEYWORDS = language_keywords()


def own_parameters() -> set[str]:
    """Every parameter name of the methods that take user-chosen names as keywords."""
    names: set[str] = set()
    for method in (rewardc.Reward.evaluate, rewardc.Reward.evaluate_into, rewardc.Reward.with_params):
        names |= set(inspect.signature(method).parameters)
    return names | {"columns", "n", "out", "backend", "params", "name", "inputs", "overrides", "cls", "kwargs", "slf"}


# Python's keywords and soft keywords (`lambda`, `class`, `None`, `match`, ...), `self`, and the
# parameter names of `evaluate` and `with_params`: each must be usable as an input or param name.
PYTHON_NAMES = sorted((set(keyword.kwlist) | set(keyword.softkwlist) | own_parameters() | {"self"}) - KEYWORDS)


def test_the_name_lists_cover_what_they_claim() -> None:
    assert {"reward", "input", "in", "from", "if", "not", "true"} <= KEYWORDS
    assert {"self", "lambda", "class", "None", "True", "def", "return", "match", "_", "inputs"} <= set(PYTHON_NAMES)
    # `from`, `in`, `if`, `else`, `and`, `or` and `not` are keywords of both languages: not names here.
    assert set(keyword.kwlist) & KEYWORDS == {"from", "in", "if", "else", "and", "or", "not"}


@pytest.mark.parametrize("name", sorted(KEYWORDS))
def test_language_keywords_are_rejected_as_input_names(name: str) -> None:
    with pytest.raises(rewardc.CompileError):
        rewardc.loads(f"reward r\ninput {name}: scalar\nterm t = 1\n")


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", PYTHON_NAMES)
def test_every_valid_input_name_is_passable(name: str, backend: str) -> None:
    reward = rewardc.loads(
        f"reward r\ninput {name}: scalar\ninput other: vec3\nterm t = {name} * 2 + other.x\n", backend=backend
    )
    x, other = np.array([1.0, -2.5, 3.0]), np.arange(9.0).reshape(3, 3)
    want = x * 2 + other[:, 0]
    np.testing.assert_array_equal(reward.evaluate(**{name: x, "other": other}).total, want)
    np.testing.assert_array_equal(rewardc.Reward.evaluate(reward, **{"other": other, name: x}).total, want)
    result = reward.new_result(3)
    assert reward.evaluate_into(result, **{name: x, "other": other}) is result
    np.testing.assert_array_equal(result.total, want)
    # a name the reward does not declare is an unknown input, whatever it collides with
    plain = rewardc.loads("reward p\ninput other: vec3\nterm t = other.x\n", backend=backend)
    raises_naming(name, f"unknown input `{name}`", plain.evaluate, other=other, **{name: x})
    raises_naming(name, f"missing input `{name}`", reward.evaluate, other=other)


@pytest.mark.parametrize("name", PYTHON_NAMES)
def test_every_valid_param_name_is_overridable(name: str) -> None:
    source = f"reward r\ninput x: scalar\nparam {name} = 1\nterm t = {name} * x\n"
    reward = rewardc.loads(source)
    x = np.array([1.0, 2.0])
    np.testing.assert_array_equal(reward.with_params(**{name: 3.0}).evaluate(x=x).total, [3.0, 6.0])
    np.testing.assert_array_equal(rewardc.loads(source, params={name: 4.0}).evaluate(x=x).total, [4.0, 8.0])
    assert reward.with_params(**{name: 3.0}).params == {name: 3.0}
    with pytest.raises(rewardc.CompileError, match=f"`{name}_`"):
        reward.with_params(**{name + "_": 3.0})


def test_an_input_named_self_by_keyword() -> None:
    """The reported case, spelled as a user would."""
    reward = rewardc.loads("reward r\ninput self: vec3\ninput goal: vec3\nterm t = -dist(self, goal)\n")
    ev = reward.evaluate(self=np.zeros((2, 3)), goal=np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1.0]]))
    np.testing.assert_array_equal(ev.total, [-5.0, -1.0])
    assert reward.evaluate(goal=np.zeros(3), self=np.ones(3)).total.shape == (1,)


# -- Dtypes, shapes and values ----------------------------------------------------------------------


class Weird:
    """Array-likes that misbehave."""

    class Raises:
        def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
            raise RuntimeError("no array for you")

    class NotAnArray:
        def __array__(self, dtype: Any = None, copy: Any = None) -> object:
            return "not an array"


def case_dtypes() -> None:
    n = 6
    good = mixed_batch(n)
    x, done, v = good["x"], good["done"], good["v"]
    rejected: list[tuple[str, object]] = [
        ("x", x.astype(object)),
        ("x", np.array([1.0, None, 2.0, 3.0, 4.0, 5.0], dtype=object)),
        ("x", x.astype(np.complex128)),
        ("x", np.zeros(n, dtype=np.complex64)),  # zero imaginary parts are still complex
        ("x", x.astype(str)),
        ("x", x.astype(bytes)),
        ("x", np.array(["1.5"] * n)),
        ("x", np.zeros(n, dtype="datetime64[s]")),
        ("x", np.zeros(n, dtype="timedelta64[s]")),
        ("x", np.zeros(n, dtype=[("a", "f8")])),
        ("x", np.zeros(n, dtype="V8")),
        ("x", [10**400] * n),
        ("x", np.ma.masked_array(x, mask=[True] + [False] * (n - 1))),
        ("x", None),
        ("x", "1.0"),
        ("x", {"a": 1.0}),
        ("x", (i for i in range(n))),
        ("x", Weird.Raises()),
        ("x", Weird.NotAnArray()),
        ("v", v.astype(object)),
        ("v", v.astype(np.complex128)),
        ("v", v.astype(str)),
        ("v", np.ma.masked_array(v, mask=np.zeros_like(v, dtype=bool))),
        ("v", [[1.0, 2.0, "3"]] * n),
        ("done", done.astype(np.float64)),
        ("done", done.astype(np.uint8)),
        ("done", done.astype(object)),
        ("done", np.array(["True"] * n)),
        ("done", done.astype(np.complex64)),
    ]
    for backend in BACKENDS:
        reward = rewardc.loads(MIXED, backend=backend)
        for name, value in rejected:
            what = f"{backend}: `{name}` as {type(value).__name__} {getattr(value, 'dtype', '')}"
            raises_naming(name, what, reward.evaluate, **{**good, name: value})
        # Every real and integer dtype converts to float64 exactly as numpy does.
        for dtype in (
            np.float16,
            np.float32,
            np.float64,
            np.longdouble,
            np.int8,
            np.int16,
            np.int32,
            np.int64,
            np.uint8,
            np.uint16,
            np.uint32,
            np.uint64,
        ):
            xs = (x * 50).astype(dtype) if np.dtype(dtype).kind != "u" else np.abs(x * 50).astype(dtype)
            vs = (v * 50).astype(dtype) if np.dtype(dtype).kind != "u" else np.abs(v * 50).astype(dtype)
            ev = reward.evaluate(x=xs, done=done, v=vs)
            assert_evaluation(
                ev, mixed_reference(xs.astype(np.float64), done, vs.astype(np.float64)), f"{backend}: {dtype}"
            )
        # Booleans for a scalar or vector input are 0 and 1, as numpy converts them (MultiBinary observations).
        xb, vb = x > 0, v > 0
        assert_evaluation(
            reward.evaluate(x=xb, done=done, v=vb),
            mixed_reference(xb.astype(np.float64), done, vb.astype(np.float64)),
            f"{backend}: bool arrays for `x` and `v`",
        )
        big = np.array([2**64 - 1, 2**63 + 1, 0, 1, 2**53 + 1, 7], dtype=np.uint64)
        assert_evaluation(
            reward.evaluate(x=big, done=done, v=v),
            mixed_reference(big.astype(np.float64), done, v),
            f"{backend}: big uint64",
        )
        # A bool array whose bytes are not 0 or 1 (a view of uint8) is true where non-zero, as numpy reads it.
        raw = np.array([0, 1, 2, 127, 128, 255], dtype=np.uint8)
        ev = reward.evaluate(x=x, done=raw.view(np.bool_), v=v)
        assert_evaluation(ev, mixed_reference(x, raw != 0, v), f"{backend}: bool bytes {raw.tolist()}")
        # Python sequences and buffers.
        for value in (
            x.tolist(),
            tuple(x.tolist()),
            array.array("d", x.tolist()),
            memoryview(array.array("d", x.tolist())),
        ):
            assert_evaluation(
                reward.evaluate(x=value, done=done, v=v), mixed_reference(x, done, v), f"{backend}: {type(value)}"
            )
    print("ok")


def case_shapes() -> None:
    n = 5
    good = mixed_batch(n)
    rejected: list[tuple[str, object]] = [
        ("v", np.zeros((n, 2))),
        ("v", np.zeros((n, 4))),
        ("v", np.zeros((3, n))),
        ("v", np.zeros((n, 3, 1))),
        ("v", np.zeros((1, n, 3))),
        ("v", np.zeros(())),
        ("v", np.zeros(2)),
        ("v", np.zeros(0)),
        ("v", np.zeros((3, 0))),
        ("v", np.zeros((n + 1, 3))),
        ("v", np.zeros((0, 3))),
        ("x", np.zeros((n, 1))),
        ("x", np.zeros((1, n))),
        ("x", np.zeros((n, 3))),
        ("x", np.zeros((0, 0))),
        ("x", np.zeros(n - 1)),
        ("x", [[1.0, 2.0], [3.0]]),
        ("done", np.zeros((n, 1), dtype=bool)),
        ("done", np.zeros(n + 2, dtype=bool)),
    ]
    for backend in BACKENDS:
        reward = rewardc.loads(MIXED, backend=backend)
        for name, value in rejected:
            shape = "ragged" if isinstance(value, list) else np.shape(value)
            raises_naming(name, f"{backend}: `{name}` of shape {shape}", reward.evaluate, **{**good, name: value})
        # Zero-length batches, alone or with single rows broadcast to them.
        empty = {"x": np.zeros(0), "done": np.zeros(0, dtype=bool), "v": np.zeros((0, 3))}
        for inputs in (empty, {**empty, "v": np.ones(3)}, {**empty, "done": True, "x": np.zeros(0, dtype=np.float32)}):
            ev = reward.evaluate(**inputs)
            assert ev.total.shape == (0,) and ev.total.dtype == np.float64
            assert all(t.shape == (0,) for t in ev.terms.values())
            assert ev.success is not None and ev.success.shape == (0,) and ev.success.dtype == np.bool_
        # Single rows only: N is 1.
        ev = reward.evaluate(x=2.0, done=True, v=[1.0, 2.0, 3.0])
        assert_evaluation(
            ev,
            mixed_reference(np.array([2.0]), np.array([True]), np.array([[1.0, 2.0, 3.0]])),
            f"{backend}: single rows",
        )
        # A reward with no inputs evaluates one row; it takes no inputs.
        constant = rewardc.loads("reward c\nparam k = 2\nterm t = k * 3\n", backend=backend)
        np.testing.assert_array_equal(constant.evaluate().total, [6.0])
        raises_naming("x", f"{backend}: input to a reward without inputs", constant.evaluate, x=np.zeros(3))
    print("ok")


EDGES = np.array(
    [
        np.nan,
        np.inf,
        -np.inf,
        0.0,
        -0.0,
        5e-324,
        -5e-324,
        2.2250738585072014e-308,
        1e308,
        -1e308,
        np.finfo(np.float64).max,
        1.0,
        -1.0,
        1e-300,
    ]
)


def case_nonfinite_and_edge_values() -> None:
    """NaN, infinities, signed zeros, subnormals and huge values in every position, on every backend."""
    rng = np.random.default_rng(7)
    n = 4096
    pick = lambda *shape: rng.choice(EDGES, size=shape)  # noqa: E731
    mixed = {"x": pick(n), "done": rng.random(n) < 0.5, "v": pick(n, 3)}
    axes = {"grip": pick(n, 3), "achieved": pick(n, 3), "goal": pick(n, 3)}
    # Mostly ordinary rows with edge values sprinkled in, so that both sides of `success` occur.
    sprinkled = axes_batch(n, seed=3)
    for a in sprinkled.values():
        mask = rng.random(a.shape) < 0.05
        a[mask] = rng.choice(EDGES, size=int(mask.sum()))
    for backend in BACKENDS:
        ev = rewardc.loads(MIXED, backend=backend).evaluate(**mixed)
        assert_evaluation(ev, mixed_reference(**mixed), f"{backend}: mixed edge values")
        ax = rewardc.load(AXES, backend=backend)
        for batch in (axes, sprinkled):
            assert_evaluation(ax.evaluate(**batch), axes_reference(**batch), f"{backend}: axes edge values")
        # Params take edge values too.
        for k in (np.nan, np.inf, -0.0, 5e-324):
            ev = rewardc.loads(MIXED, backend=backend).with_params(k=k).evaluate(**mixed)
            assert_evaluation(ev, mixed_reference(**mixed, k=k), f"{backend}: k = {k}")
    assert np.count_nonzero(axes_reference(**sprinkled)["success"]) > 0
    print("ok")


_FILES = itertools.count()


def layouts_of(a: np.ndarray, tmp: Path) -> dict[str, np.ndarray]:
    """The same values as `a` ((N,) or (N, 3) float64) in every memory layout numpy can make."""
    n = a.shape[0]
    row = a.shape[1:]
    spread = np.zeros((2 * n, *row))
    spread[::2] = a
    wide = np.zeros((n, 7)) if row else np.zeros((n, 4))
    if row:
        wide[:, 2:5] = a
    else:
        wide[:, 1] = a
    every_other = np.zeros((n, 6))
    if row:
        every_other[:, ::2] = a
    raw = bytearray(a.nbytes + 1)
    unaligned = np.frombuffer(raw, dtype=np.float64, offset=1, count=a.size).reshape(a.shape)
    unaligned[...] = a
    assert not unaligned.flags.aligned
    read_only = a.copy()
    read_only.setflags(write=False)
    path = tmp / f"memmap-{next(_FILES)}.f64"  # never rewrite a file an earlier memmap still maps
    a.tofile(path)
    out = {
        "strided rows": spread[::2],
        "reversed": a[::-1].copy()[::-1],
        "fortran": np.asfortranarray(a),
        "byte-swapped": a.astype(a.dtype.newbyteorder(">")),
        "unaligned": unaligned,
        "read-only": read_only,
        "memmap read-only": np.memmap(path, dtype=np.float64, mode="r", shape=a.shape),
        "columns of a wider array": wide[:, 2:5] if row else wide[:, 1],
        "float32 strided": spread.astype(np.float32)[::2],
        "broadcast of one row": np.broadcast_to(a[0], a.shape),
    }
    if row:
        out["strided components"] = every_other[:, ::2]
        out["transposed"] = a.T.copy().T
    return out


def case_layouts() -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        for backend in BACKENDS:
            axes = rewardc.load(AXES, backend=backend)
            mixed = rewardc.loads(MIXED, backend=backend)
            for reward, batch, reference in (
                (axes, axes_batch(64), axes_reference),
                (mixed, mixed_batch(64), mixed_reference),
            ):
                for name, value in batch.items():
                    if value.dtype == np.bool_:
                        frozen = value.copy()
                        frozen.setflags(write=False)
                        views = {
                            "strided": np.repeat(value, 2)[::2],
                            "reversed": value[::-1].copy()[::-1],
                            "read-only": frozen,
                            "broadcast of one row": np.broadcast_to(value[:1], value.shape),
                        }
                    else:
                        views = layouts_of(value, Path(tmp))
                    for layout, view in views.items():
                        before = np.array(view, copy=True)
                        flags = (view.flags.writeable, view.flags.c_contiguous)
                        canonical = np.array(view, dtype=value.dtype, order="C")
                        inputs = {**batch, name: view}
                        want = reference(**{**batch, name: canonical})
                        assert_evaluation(reward.evaluate(**inputs), want, f"{backend}: `{name}` {layout}")
                        np.testing.assert_array_equal(view, before, err_msg=f"{backend}: `{name}` {layout} was written")
                        assert (view.flags.writeable, view.flags.c_contiguous) == flags
                # Reversed rows of every input at once (negative strides) give the reversed result.
                reversed_inputs = {k: a[::-1] for k, a in batch.items()}
                want = {k: w[::-1] for k, w in reference(**batch).items()}
                assert_evaluation(reward.evaluate(**reversed_inputs), want, f"{backend}: all reversed")
    print("ok")


def case_native_layer() -> None:
    """`NativeReward.evaluate` takes only the kernel's exact layout and says which input does not fit."""
    n = 8
    b = axes_batch(n)
    for backend in BACKENDS:
        native = rewardc.load(AXES, backend=backend)._native
        good = [b["grip"], b["achieved"], b["goal"]]
        want = axes_reference(**b)
        ev = native.evaluate(good, n)
        assert_evaluation(ev, want, f"{backend}: native")
        raw = bytearray(8 * 3 * n + 1)
        unaligned = np.frombuffer(raw, dtype=np.float64, offset=1, count=3 * n).reshape(n, 3)
        square = np.asfortranarray(np.arange(9.0).reshape(3, 3))
        for columns, rows, name in [
            ([unaligned, good[1], good[2]], n, "grip"),
            ([good[0], good[1].astype(">f8"), good[2]], n, "achieved"),
            ([good[0], good[1], np.zeros(8 * 3)[::3].reshape(n, 1)], n, "goal"),
            ([good[0], good[1], None], n, "goal"),
            ([good[0], good[1], good[2].tolist()], n, "goal"),
            ([good[0][: n // 2], good[1][: n // 2], good[2][::2]], n // 2, "goal"),
            ([square, square, square], 3, "grip"),  # Fortran order passes a shape check, not the layout check
            ([good[0], good[1], good[2][:, :2]], n, "goal"),
            ([good[0], good[1], good[2]], n + 1, "grip"),
            ([good[0], good[1], good[2]], 10**18, "grip"),
        ]:
            raises_naming(name, f"{backend}: native `{name}`", native.evaluate, columns, rows)
        for columns, rows, error in [
            (good, -1, OverflowError),
            (good, 2.5, TypeError),
            ("abc", 3, TypeError),
            (good[:2], n, ValueError),
            (good + good[:1], n, ValueError),
        ]:
            try:
                native.evaluate(columns, rows)  # type: ignore[arg-type]
            except error:
                pass
            else:
                raise AssertionError(
                    f"{backend}: native.evaluate({columns!r:.40}, {rows!r}) did not raise {error.__name__}"
                )
        # One row is C- and F-contiguous at once, whatever its row stride: read as one row.
        tall = np.zeros((1, 3))
        odd = np.lib.stride_tricks.as_strided(np.arange(6.0), shape=(1, 3), strides=(48, 8))
        assert odd.flags.c_contiguous
        ev = native.evaluate([odd, tall, odd], 1)
        assert_same_bits(ev.total, axes_reference(odd, tall, odd)["total"], f"{backend}: one odd-strided row")
        # The same array for every input, and read-only arrays.
        frozen = b["goal"].copy()
        frozen.setflags(write=False)
        ev = native.evaluate([frozen, frozen, frozen], n)
        assert_same_bits(ev.total, axes_reference(frozen, frozen, frozen)["total"], f"{backend}: aliased read-only")
        # Zero rows.
        ev = native.evaluate([np.zeros((0, 3))] * 3, 0)
        assert ev.total.shape == (0,) and ev.success is not None and ev.success.shape == (0,)
        assert [t.shape for t in ev.terms.values()] == [(0,), (0,)]
    print("ok")


@pytest.mark.parametrize(
    "case",
    [case_dtypes, case_shapes, case_nonfinite_and_edge_values, case_layouts, case_native_layer],
    ids=lambda c: c.__name__,
)
def test_hostile_arrays(case: Callable[[], None]) -> None:
    assert isolated(case).strip().endswith("ok")


# -- Params -------------------------------------------------------------------------------------------


def test_unknown_and_ill_typed_params_are_clear_errors() -> None:
    reward = rewardc.loads(MIXED + "param flag = true\nparam w = vec3(1, 2, 3)\n")
    for overrides, name in [
        ({"kk": 1.0}, "kk"),
        ({"k": "2"}, "k"),
        ({"k": None}, "k"),
        ({"k": 1 + 2j}, "k"),
        ({"k": np.array([1.0, 2.0])}, "k"),
        ({"k": [1.0, 2.0, 3.0]}, "k"),
        ({"w": [1.0, 2.0]}, "w"),
        ({"w": np.zeros((3, 1))}, "w"),
        ({"w": ["a", "b", "c"]}, "w"),
        ({"w": 1.0}, "w"),
        ({"flag": "yes"}, "flag"),
        ({"k": object()}, "k"),
    ]:
        with pytest.raises(rewardc.CompileError) as e:
            reward.with_params(**overrides)
        assert f"`{name}`" in str(e.value).splitlines()[0], (overrides, str(e.value))
        with pytest.raises(rewardc.CompileError):
            rewardc.loads(MIXED + "param flag = true\nparam w = vec3(1, 2, 3)\n", params=overrides)
    # numpy scalars and (3,) arrays are values like any other
    tuned = reward.with_params(k=np.float32(0.5), w=np.array([3, 2, 1]), flag=np.bool_(False))
    assert tuned.params["k"] == 0.5 and tuned.params["w"] == (3.0, 2.0, 1.0) and tuned.params["flag"] is False


# -- Threads ------------------------------------------------------------------------------------------


def threads_share_one_reward(backend: str) -> None:
    reward = rewardc.loads(MIXED, backend=backend)
    jobs: list[tuple[dict[str, Any], dict[str, np.ndarray] | str, float]] = []
    # Sizes on both sides of the one from which the GIL is released.
    for k, n in enumerate([1, 2, 997, 4096, 6000, 9000, RELEASE_GIL_ROWS, RELEASE_GIL_ROWS + 7]):
        b = mixed_batch(n, seed=k)
        kk = float(k)
        jobs.append((b, mixed_reference(**b, k=kk), kk))
        strided = {"x": np.repeat(b["x"], 2)[::2], "done": b["done"], "v": np.asfortranarray(b["v"])}
        jobs.append((strided, mixed_reference(**b, k=kk), kk))
        ones = mixed_reference(np.full(n, 1.5), np.ones(n, bool), b["v"], k=kk)
        jobs.append(({"x": 1.5, "done": True, "v": b["v"]}, ones, kk))
        jobs.append(({**b, "v": b["v"][:, :2]}, "v", kk))
        jobs.append(({"x": b["x"], "v": b["v"]}, "done", kk))
    errors: list[str] = []
    start = threading.Barrier(8)

    def work(t: int) -> None:
        try:
            start.wait()
            for round_ in range(len(jobs)):
                inputs, want, k = jobs[(t * 7 + round_) % len(jobs)]
                tuned = reward.with_params(k=k)
                if isinstance(want, str):
                    raises_naming(want, f"thread {t}", tuned.evaluate, **inputs)
                else:
                    assert_evaluation(tuned.evaluate(**inputs), want, f"{backend}: thread {t} round {round_}")
        except BaseException as e:  # reported below
            errors.append(f"thread {t}: {type(e).__name__}: {e}")

    threads = [threading.Thread(target=work, args=(t,)) for t in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, "\n".join(errors)


def case_threads_share_one_reward() -> None:
    """8 threads share one `Reward` per backend; each mixes sizes, layouts, single rows, bad inputs and params."""
    for backend in BACKENDS:
        threads_share_one_reward(backend)
    print("ok")


def arrays_resized_and_freed_while_evaluating(backend: str) -> None:
    n = 400_000
    assert n >= RELEASE_GIL_ROWS, "the case is the kernel running without the GIL"
    rows = np.array([[1.2, 0.7, 0.5], [0.0, 0.0, 0.0]])  # what a row holds: its values, or zeros after a regrow
    one_row = rows[:1].copy().__reduce__()[2]
    reward = rewardc.load(AXES, backend=backend)
    # Every value a row of the result may take: each input's row is either state.
    combos = np.array([[rows[i >> 2], rows[(i >> 1) & 1], rows[i & 1]] for i in range(8)])
    allowed = reward.evaluate(grip=combos[:, 0], achieved=combos[:, 1], goal=combos[:, 2]).total
    arrays = {k: np.empty((n, 3)) for k in ("grip", "achieved", "goal")}
    for a in arrays.values():
        a[:] = rows[0]
    stop = threading.Event()
    changes = [0]
    failures: list[BaseException] = []

    def meddle() -> None:
        try:
            while not stop.is_set():
                for a in arrays.values():
                    a.resize((1, 3), refcheck=False)  # frees the rows beyond the first
                    a.resize((n, 3), refcheck=False)  # regrows them as zeros
                    a.__setstate__(one_row)  # frees the whole buffer for a new one of one row
                    a.resize((n, 3), refcheck=False)
                    changes[0] += 1
        except BaseException as e:  # reported below
            failures.append(e)

    thread = threading.Thread(target=meddle)
    thread.start()
    done = 0
    refused: list[str] = []
    deadline = time.monotonic() + 4
    try:
        while time.monotonic() < deadline:
            try:
                ev = reward.evaluate(**arrays)
            except ValueError as e:  # an array changed shape between two reads of it
                refused.append(str(e))
                continue
            done += 1
            bad = ~np.isin(ev.total, allowed)
            assert not bad.any(), f"{backend}: rows {np.flatnonzero(bad)[:5]} read freed memory: {ev.total[bad][:5]}"
    finally:
        stop.set()
        thread.join()
    assert not failures, failures
    assert all("shape" in m or "rows" in m for m in refused), refused
    assert done > 0 and changes[0] > 0, (done, refused, changes)
    print(backend, "evaluations", done, "refused", len(refused), "changes", changes[0])


def case_arrays_resized_and_freed_while_evaluating() -> None:
    """Another thread resizes (`refcheck=False`) and replaces (`__setstate__`) the input arrays while
    the kernel runs without the GIL: the kernel must never read the freed memory.

    The meddling thread only uses operations numpy runs with the GIL held (a plain `a[:] = ...`
    may release it mid-copy, and a reader then sees a half-written array: a race in the caller's
    program, not a memory error), so every row of every result is one of the states it leaves.
    """
    for backend in BACKENDS:
        arrays_resized_and_freed_while_evaluating(backend)
    print("ok")


@pytest.mark.parametrize(
    "case", [case_threads_share_one_reward, case_arrays_resized_and_freed_while_evaluating], ids=lambda c: c.__name__
)
def test_threads(case: Callable[[], None]) -> None:
    assert isolated(case).strip().endswith("ok")


# -- Memory -------------------------------------------------------------------------------------------

EVALUATIONS = 100_000
#: Growth allowed after warm-up, far above what was measured (docs/reliability.md) and far below a
#: leak of anything per call (one leaked 24-byte input copy per call is 2.4 MB over 10^5 calls).
TRACED_BOUND = 256 * 1024
RSS_BOUND = 2 * 1024 * 1024


def rss_bytes() -> int:
    """The resident set size, from /proc on Linux, else the peak from getrusage."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak if sys.platform == "darwin" else peak * 1024


def case_memory_is_flat() -> None:
    """Prints, as JSON, how much traced and resident memory 10^5 evaluations add after a warm-up."""
    axes = rewardc.load(AXES, backend=BACKENDS[-1])
    interp = rewardc.load(AXES, backend="interp")
    mixed = rewardc.loads(MIXED)
    b256, b1, big = axes_batch(256), axes_batch(1), axes_batch(RELEASE_GIL_ROWS)
    m64 = mixed_batch(64)
    strided = {k: np.asfortranarray(a) for k, a in b256.items()}
    calls: list[Callable[[], object]] = [
        lambda: axes.evaluate(**b256),
        lambda: axes.evaluate(**b1),
        lambda: interp.evaluate(**b256),
        lambda: axes.evaluate(**strided),
        lambda: mixed.evaluate(**m64),
        lambda: mixed.evaluate(x=1.0, done=True, v=m64["v"]),
        lambda: mixed.with_params(k=3.0).evaluate(**m64),
        lambda: axes.evaluate(**big),  # copied, and run without the GIL
    ]
    failing: list[Callable[[], object]] = [
        lambda: axes.evaluate(grip=b256["grip"], achieved=b256["achieved"]),
        lambda: axes.evaluate(**{**b256, "goal": b256["goal"][:, :2]}),
        lambda: mixed.evaluate(**{**m64, "x": m64["x"].astype(str)}),
        lambda: axes._native.evaluate([b256["grip"]] * 3, 255),
    ]

    def run(count: int) -> None:
        for i in range(count):
            if i % 10 == 9:
                try:
                    failing[(i // 10) % len(failing)]()
                except ValueError:
                    pass
                else:
                    raise AssertionError("a failing call did not raise")
            else:
                calls[i % len(calls)]()

    tracemalloc.start()
    run(20_000)
    traced_before, rss_before = tracemalloc.get_traced_memory()[0], rss_bytes()
    start = time.perf_counter()
    run(EVALUATIONS)
    seconds = time.perf_counter() - start
    traced_after, rss_after = tracemalloc.get_traced_memory()[0], rss_bytes()
    tracemalloc.stop()
    print(
        json.dumps(
            {
                "evaluations": EVALUATIONS,
                "seconds": round(seconds, 2),
                "traced_before": traced_before,
                "traced_growth": traced_after - traced_before,
                "rss_before": rss_before,
                "rss_growth": rss_after - rss_before,
            }
        )
    )


def test_memory_stays_flat_over_many_evaluations() -> None:
    figures = json.loads(isolated(case_memory_is_flat).splitlines()[-1])
    print(figures)  # `pytest -s` shows the figures quoted in docs/reliability.md
    assert figures["traced_growth"] < TRACED_BOUND, figures
    assert figures["rss_growth"] < RSS_BOUND, figures
