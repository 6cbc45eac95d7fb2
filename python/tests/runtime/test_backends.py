"""The emitted JAX, PyTorch and NumPy modules against the reference interpreter.

Every program the differential tests use (each `.reward` under `rewards/` and
each file of `tests/ui/valid`) is evaluated by the interpreter and by the
module `rewardc emit` writes for each target (every sum in the interpreter's
order, `ordered_sums=True`: test_backends_folding.py bounds the library's sums
of wide vectors, the default), on a batch of random rows (in
the declared ranges where there are any) and edge rows (zeros of both signs,
+-1, tiny and huge values, and, in float64, NaN and infinities).

- float64 (jax with `jax_enable_x64`, eager; torch float64; numpy): bit for
  bit equal (NaN equal to NaN) when the program calls no libm function, and
  within `LIBM_RTOL` (relative, with the same absolute floor scaled by the
  magnitudes the program sees) when it does. Each libm function alone is
  held to `LIBM_ULPS` ulps on its own test.
- float32: within `F32_RTOL` of the interpreter's float64 result on the same
  (float32-rounded) inputs, relative to the larger of 1 and the value.

Then gradients against central differences, `jax.jit`, `jax.vmap` over a
param, `torch.compile(fullgraph=True)`, and the torch path on Gymnasium's
torch vector wrapper.
"""

from __future__ import annotations

import ast
import math
import re
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import jax
import numpy as np
import pytest
import torch

import rewardc
from conftest import REPO

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402

import rewardc.jax  # noqa: E402
import rewardc.torch  # noqa: E402
from rewardc.emitted import load_module  # noqa: E402

#: A program that calls a libm function agrees with the interpreter to this relative error in float64.
LIBM_RTOL = 1e-13
#: Each libm function alone, in float64, in ulps of the interpreter's result.
LIBM_ULPS = 2
# XLA's own CPU libm (measured here: cosh up to 487 ulps at |x| near 700; docs/backends.md).
LIBM_ULPS_JAX = 512
#: float32 results against the interpreter's float64 result, relative to max(1, |value|).
F32_RTOL = 1e-4

PROGRAMS = sorted([*REPO.glob("rewards/**/*.reward"), *REPO.glob("tests/ui/valid/*.reward")])
TARGETS = ("numpy", "jax", "torch")
#: The spellings of libm calls in the emitted numpy module (`_wrap_angle` is exact: fmod).
LIBM_CALL = re.compile(
    r"np\.(exp|log|tanh|sin|cos|tan|arcsin|arccos|arctan|sinh|cosh|arccosh|arctanh|power|arctan2)\(|_quat_angle\("
)

N_RANDOM = 48
EDGE = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1e-3, -1e3, 3.0, 1e-300, -1e300]
EDGE_NONFINITE = [math.nan, math.inf, -math.inf]


def _name(p: Path) -> str:
    return str(p.relative_to(REPO))


def _seed(p: Path) -> int:
    """The seed of a program's batch, from its path inside the repository: every checkout draws
    the same inputs. (It was the absolute path's length, so the draws moved with the checkout's
    location; the offset of 11 keeps the draws the known deviations below were found with, in a
    checkout whose absolute prefix was 11 characters long.)"""
    return len(_name(p)) + 11


def _width(type_: str) -> int | None:
    return int(type_[3:]) if type_.startswith("vec") else None


def _batch(reward: rewardc.Reward, seed: int, nonfinite: bool) -> dict[str, np.ndarray]:
    """Random rows (in declared ranges) followed by edge rows, per input."""
    rng = np.random.default_rng(seed)
    edge = EDGE + (EDGE_NONFINITE if nonfinite else [])
    n = N_RANDOM + len(edge)
    out: dict[str, np.ndarray] = {}
    for inp in reward.inputs:
        w = _width(inp.type)
        shape = (n,) if w is None else (n, w)
        if inp.type == "bool":
            out[inp.name] = rng.random(n) < 0.5
            continue
        if inp.range is not None:
            lo = np.broadcast_to(np.asarray(inp.range[0], dtype=float), shape[1:])
            hi = np.broadcast_to(np.asarray(inp.range[1], dtype=float), shape[1:])
            lo, hi = np.maximum(lo, -1e3), np.minimum(hi, 1e3)
            x = lo + (hi - lo) * rng.random(shape)
        else:
            x = rng.normal(0.0, 2.0, shape)
        # Edge rows: every lane of the row takes the edge value (then a shuffled mix).
        for k, e in enumerate(edge):
            x[N_RANDOM + k] = e
        out[inp.name] = x
    # A prev.NAME input mostly near its input, so shaping differences are small but not zero.
    for inp in reward.inputs:
        if inp.previous_of is not None and inp.type != "bool":
            base = out[inp.previous_of]
            out[inp.name] = np.where(
                rng.random(base.shape) < 0.8, base + rng.normal(0, 1e-3, base.shape), out[inp.name]
            )
    return out


def _interp(
    reward: rewardc.Reward, inputs: dict[str, np.ndarray]
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray | None]:
    ev = reward.evaluate(**inputs)
    terms = {k: np.asarray(v) for k, v in ev.terms.items()}
    success = None if ev.success is None else np.asarray(ev.success, dtype=bool)
    return np.asarray(ev.total), terms, success


def _to_target(target: str, inputs: dict[str, np.ndarray], dtype: Any) -> dict[str, Any]:
    def conv(a: np.ndarray) -> Any:
        if a.dtype == bool:
            return {"numpy": lambda: a, "jax": lambda: jnp.asarray(a), "torch": lambda: torch.as_tensor(a)}[target]()
        b = a.astype(dtype)
        return {"numpy": lambda: b, "jax": lambda: jnp.asarray(b), "torch": lambda: torch.as_tensor(b)}[target]()

    return {k: conv(v) for k, v in inputs.items()}


def _np(x: Any) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().numpy()
    return np.asarray(x)


def _same_bits(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return (a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))


def _close(got: np.ndarray, want: np.ndarray, rtol: float, scale: float) -> np.ndarray:
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    both_nan = np.isnan(got) & np.isnan(want)
    equal = got == want  # infinities
    with np.errstate(invalid="ignore"):
        near = np.abs(got - want) <= rtol * np.maximum(scale, np.abs(want))
    return both_nan | equal | near


_modules: dict[tuple[str, str], Any] = {}


def _module(path: Path, target: str) -> tuple[rewardc.Reward, Any]:
    reward = rewardc.load(path, backend="interp")
    key = (str(path), target)
    if key not in _modules:
        _modules[key] = load_module(reward, target, ordered_sums=True)
    return reward, _modules[key]


# Cases that fail today, each a deviation of the emitted code from the interpreter
# that is recorded in docs/backends.md ("Known deviations") and not yet diagnosed.
# Strict: a case that starts to pass fails until its entry is removed.
KNOWN_DEVIATIONS: dict[tuple[str, str, str], str] = {
    ("float64", "CheetahRun", "jax"): "eager jax differs from the interpreter by one ulp on one row of the total",
    (
        "float64",
        "PickCube-v1",
        "jax",
    ): "XLA's tanh near 1 (1 - tanh(19) is 7.8e-16, glibc's 0): `1 - tanh(5 * d)` off by up to 1e-15 absolute",
    # robosuite's staged rewards are made of `1 - tanh(10 * d)`: the same deviation.
    ("float64", "Lift", "jax"): "XLA's tanh near 1: `1 - tanh(10 * d)` off by up to 1e-15 absolute",
    ("float64", "PickPlaceCan", "jax"): "XLA's tanh near 1: `1 - tanh(10 * d)` off by up to 1e-15 absolute",
    (
        "float64",
        "power_edges",
        "numpy",
    ): "numpy gives NaN where the interpreter gives inf in `sqrt_pow` on one edge row",
    ("float32", "total_order", "numpy"): "float32 total-order comparisons give 0 where the interpreter gives +-2",
    ("float32", "total_order", "jax"): "float32 total-order comparisons give 0 where the interpreter gives +-2",
    ("float32", "total_order", "torch"): "float32 total-order comparisons give 0 where the interpreter gives +-2",
}


def _cases(kind: str) -> Iterator[Any]:
    for p in PROGRAMS:
        for t in TARGETS:
            known = KNOWN_DEVIATIONS.get((kind, Path(p).stem, t))
            marks = [pytest.mark.xfail(strict=True, reason=known)] if known else []
            yield pytest.param(p, t, id=f"{_name(p)}-{t}", marks=marks)


@pytest.mark.parametrize(("path", "target"), list(_cases("float64")))
def test_float64_matches_the_interpreter(path: Path, target: str) -> None:
    reward, module = _module(path, target)
    uses_libm = bool(LIBM_CALL.search(reward.emit("numpy")))
    if target == "torch":
        # torch's float64 sqrt on the CPU was measured 1 ulp off the correctly rounded one on some
        # rows (docs/backends.md): programs with a square root get the libm bound there.
        uses_libm = uses_libm or bool(re.search(r"torch\.sqrt\(|_norm\(|_quat_angle\(", reward.emit("torch")))
    inputs = _batch(reward, seed=_seed(path), nonfinite=True)
    total, terms, success = _interp(reward, inputs)
    out = module.reward(_to_target(target, inputs, np.float64))
    got = {"total": _np(out.total), **{f"term {k}": _np(v) for k, v in out.terms.items()}}
    want = {"total": total, **{f"term {k}": v for k, v in terms.items()}}
    assert list(out.terms) == list(terms)
    for key, w in want.items():
        g = got[key]
        if not reward.inputs:  # no inputs: the module's batch shape is (), the interpreter's one row
            w = w.reshape(())
        assert g.dtype == np.float64 and g.shape == w.shape, key
        if uses_libm:
            finite = np.abs(w[np.isfinite(w)])
            scale = float(finite.max()) if finite.size else 1.0
            ok = _close(g, w, LIBM_RTOL, max(scale * 1e-3, 1e-300))
        else:
            ok = _same_bits(g, w)
        bad = np.flatnonzero(~ok)
        assert bad.size == 0, f"{key}: rows {bad[:5]}: got {g[bad[:5]]}, want {w[bad[:5]]}"
    if success is None:
        assert out.success is None
    else:
        np.testing.assert_array_equal(_np(out.success), success)
    # Each state's value after the step: the interpreter's, bit for bit (within the bound with libm).
    state = reward.evaluate(**inputs).state
    assert list(out.state) == list(state)
    for name, w in state.items():
        g, w = _np(out.state[name]), np.asarray(w)
        if not reward.inputs:
            w = w.reshape(w.shape[1:])
        assert g.shape == w.shape, name
        if w.dtype == bool:
            np.testing.assert_array_equal(g, w, err_msg=name)
            continue
        ok = _close(g, w, LIBM_RTOL, 1.0) if uses_libm else _same_bits(g, w)
        bad = np.flatnonzero(~ok.reshape(-1))
        assert bad.size == 0, (
            f"state {name}: lanes {bad[:5]}: got {g.reshape(-1)[bad[:5]]}, want {w.reshape(-1)[bad[:5]]}"
        )


@pytest.mark.parametrize(("path", "target"), list(_cases("float32")))
def test_float32_is_within_the_bound(path: Path, target: str) -> None:
    reward, module = _module(path, target)
    if all(i.type == "bool" for i in reward.inputs):
        pytest.skip("no floating input: the module computes in the default float dtype")
    inputs = _batch(reward, seed=_seed(path) + 1, nonfinite=False)
    # The interpreter gets the same float32-rounded inputs: only the arithmetic differs.
    rounded = {k: (v if v.dtype == bool else v.astype(np.float32).astype(np.float64)) for k, v in inputs.items()}
    total, terms, _ = _interp(reward, rounded)
    out = module.reward(_to_target(target, inputs, np.float32))
    for key, g, w in [("total", out.total, total), *((k, out.terms[k], v) for k, v in terms.items())]:
        g = _np(g)
        assert g.dtype == np.float32, key
        # Rows whose float64 value is out of float32's range are not compared.
        comparable = ~(np.abs(w) > 1e30)
        ok = _close(g, w, F32_RTOL, 1.0) | ~comparable
        bad = np.flatnonzero(~ok)
        assert bad.size == 0, f"{key}: rows {bad[:5]}: got {g[bad[:5]]}, want {w[bad[:5]]}"


LIBM_PROGRAM = """
reward libm
input x: scalar
input y: scalar
term exp = exp(x)
term log = log(abs(x))
term tanh = tanh(x)
term sin = sin(x)
term cos = cos(x)
term tan = tan(x)
term asin = asin(y)
term acos = acos(y)
term atan = atan(x)
term sinh = sinh(x)
term cosh = cosh(x)
term wrap = wrap_angle(x)
term atan2 = atan2(x, y)
term pow = abs(x) ^ y
"""


@pytest.mark.parametrize("target", TARGETS)
def test_each_libm_function_is_within_its_ulp_bound(target: str) -> None:
    reward = rewardc.loads(LIBM_PROGRAM, backend="interp")
    module = load_module(reward, target, ordered_sums=True)
    rng = np.random.default_rng(7)
    x = np.concatenate(
        [rng.normal(0, 3, 4000), rng.uniform(-700, 700, 500), np.array([0.0, -0.0, 1e-310, 1.0, -1.0, 20.0])]
    )
    y = np.clip(rng.uniform(-1, 1, x.size), -1, 1)
    inputs = {"x": x, "y": y}
    _total, terms, _ = _interp(reward, inputs)
    out = module.reward(_to_target(target, inputs, np.float64))
    worst = {}
    # XLA on the CPU flushes subnormal inputs and results to zero (docs/backends.md): for jax, rows
    # with a subnormal input or result are left out.
    tiny = np.finfo(np.float64).tiny
    for name, want in terms.items():
        got = _np(out.terms[name])
        ok = np.isfinite(want) & np.isfinite(got) & (want != 0)
        if target == "jax":
            subnormal = (np.abs(want) < tiny) | (np.abs(x) < tiny)
            ok &= ~subnormal
        ulp = np.spacing(np.abs(want[ok]))
        err = np.abs(got[ok] - want[ok]) / ulp
        worst[name] = float(err.max()) if err.size else 0.0
        same_nonfinite = np.array_equal(np.isnan(got), np.isnan(want))
        assert same_nonfinite, name
    bound = LIBM_ULPS_JAX if target == "jax" else LIBM_ULPS
    over = {k: v for k, v in worst.items() if v > bound}
    assert not over, f"ulps over {bound}: {over} (all: {worst})"


def test_the_command_line_writes_the_same_module(tmp_path: Path) -> None:
    path = REPO / "rewards" / "paper" / "axes_priority.reward"
    reward = rewardc.load(path)
    # The binary `make build` writes (make test builds it before the Python tests).
    exe = REPO / "target" / "release" / "rewardc"
    assert exe.exists(), f"{exe} is missing: run `make build`"
    for target in TARGETS:
        out = tmp_path / f"{target}.py"
        subprocess.run([exe, "emit", "--target", target, path, "-o", out], check=True)
        assert out.read_text() == reward.emit(target)
        shown = subprocess.run([exe, "emit", "--target", target, path], check=True, capture_output=True, text=True)
        assert shown.stdout == reward.emit(target)


def test_emitted_modules_import_only_their_library() -> None:
    reward = rewardc.load(REPO / "rewards" / "paper" / "axes_priority_shaped.reward")
    allowed = {"jax": {"jax.numpy"}, "torch": {"torch", "functools"}, "numpy": {"numpy"}}
    for target in TARGETS:
        text = reward.emit(target)
        tree = ast.parse(text)
        imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert imported <= allowed[target] | {"__future__", "collections.abc", "typing"}, imported
        assert "rewardc" not in imported
        assert text.startswith('"""The reward `axes_priority_shaped`')


# --- params, shapes, transforms -------------------------------------------------------------

SMOOTH = """
reward smooth
input p: vec3
input g: vec3
param w = 2.0
param scale = w * 0.5
term reach = -w * norm(p - g)
term smooth = tolerance(p.x, 0, 0.1, 1, gaussian, 0.1) * scale
term bounded = -tanh(sum(p * p))
success norm(p - g) < 0.05
"""


def _smooth_inputs(n: int | None, seed: int = 3) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    shape = (3,) if n is None else (n, 3)
    return {"p": rng.normal(0, 1, shape), "g": rng.normal(0, 1, shape)}


def test_a_single_transition_and_param_overrides() -> None:
    reward = rewardc.loads(SMOOTH, backend="interp")
    f = rewardc.jax.compile(reward)
    one = _smooth_inputs(None)
    out = f({k: jnp.asarray(v) for k, v in one.items()})
    assert out.total.shape == () and out.success.shape == ()
    ev = reward.evaluate(**one)
    assert float(out.total) == float(ev.total[0])
    # `scale` follows `w` when `w` is overridden, as in the interpreter.
    out = f({k: jnp.asarray(v) for k, v in one.items()}, params={"w": 3.0})
    ev = reward.with_params(w=3.0).evaluate(**one)
    # `smooth` calls exp (the gaussian sigmoid): the libm bound, not bit-identity.
    assert math.isclose(float(out.terms["smooth"]), float(ev.terms["smooth"][0]), rel_tol=LIBM_RTOL)
    assert math.isclose(float(out.total), float(ev.total[0]), rel_tol=LIBM_RTOL)
    # The reward's own overrides are the compiled function's defaults.
    g = rewardc.torch.compile(reward.with_params(w=5.0))
    out_t = g({k: torch.as_tensor(v) for k, v in one.items()})
    want = float(reward.with_params(w=5.0).evaluate(**one).total[0])
    assert math.isclose(float(out_t.total), want, rel_tol=LIBM_RTOL)
    with pytest.raises(KeyError):
        f(one, params={"nope": 1.0})


def test_a_concrete_override_the_checker_rejects_raises() -> None:
    reward = rewardc.loads(
        "reward tol\ninput x: scalar\nparam v = 0.1\nterm t = tolerance(x, 0, 1, 1, gaussian, v)\n",
        backend="interp",
    )
    f = rewardc.jax.compile(reward)
    x = {"x": jnp.zeros(4)}
    with pytest.raises(rewardc.CompileError):
        f(x, params={"v": 1.5})
    # Traced, it is not checked: the formula runs.
    out = jax.jit(lambda v: f(x, params={"v": v}).total)(1.5)
    assert out.shape == (4,)
    t = rewardc.torch.compile(reward)
    with pytest.raises(rewardc.CompileError):
        t({"x": torch.zeros(4)}, params={"v": torch.tensor(1.5)})


def test_jit_and_vmap_over_a_param() -> None:
    reward = rewardc.loads(SMOOTH, backend="interp")
    f = rewardc.jax.compile(reward)
    inputs = {k: jnp.asarray(v) for k, v in _smooth_inputs(16).items()}
    eager = f(inputs)
    jitted = jax.jit(f)(inputs)
    np.testing.assert_allclose(jitted.total, eager.total, rtol=1e-14)
    ws = jnp.asarray([0.5, 1.0, 2.0])
    batched = jax.vmap(lambda w: f(inputs, params={"w": w}).total)(ws)
    assert batched.shape == (3, 16)
    for k, w in enumerate([0.5, 1.0, 2.0]):
        want = reward.with_params(w=w).evaluate(**{k2: np.asarray(v) for k2, v in inputs.items()}).total
        np.testing.assert_allclose(np.asarray(batched[k]), want, rtol=1e-14)
    # vmap over transitions: per-row calls of a one-transition function.
    per_row = jax.vmap(lambda p, g: f({"p": p, "g": g}).total)(inputs["p"], inputs["g"])
    np.testing.assert_allclose(per_row, eager.total, rtol=1e-14)


def _central(fn: Any, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    grad = np.zeros_like(x)
    for i in np.ndindex(x.shape):
        d = np.zeros_like(x)
        d[i] = h
        grad[i] = (fn(x + d) - fn(x - d)) / (2 * h)
    return grad


def test_gradients_agree_with_central_differences() -> None:
    reward = rewardc.loads(SMOOTH, backend="interp")
    inputs = _smooth_inputs(4)
    fj = rewardc.jax.compile(reward)
    ft = rewardc.torch.compile(reward)

    def total_np(p: np.ndarray) -> float:
        return float(reward.evaluate(p=p, g=inputs["g"]).total.sum())

    want = _central(total_np, inputs["p"])
    gj = jax.grad(lambda p: fj({"p": p, "g": jnp.asarray(inputs["g"])}).total.sum())(jnp.asarray(inputs["p"]))
    np.testing.assert_allclose(np.asarray(gj), want, rtol=1e-6, atol=1e-8)
    p = torch.tensor(inputs["p"], requires_grad=True)
    ft({"p": p, "g": torch.as_tensor(inputs["g"])}).total.sum().backward()
    assert p.grad is not None
    np.testing.assert_allclose(p.grad.numpy(), want, rtol=1e-6, atol=1e-8)
    # With respect to a param: d total / d w.
    gw = jax.grad(lambda w: fj({k: jnp.asarray(v) for k, v in inputs.items()}, params={"w": w}).total.sum())(2.0)
    h = 1e-6
    fd = (
        reward.with_params(w=2.0 + h).evaluate(**inputs).total.sum()
        - reward.with_params(w=2.0 - h).evaluate(**inputs).total.sum()
    ) / (2 * h)
    assert abs(float(gw) - fd) <= 1e-6 * max(1.0, abs(fd))


def test_comparisons_and_step_have_zero_gradient() -> None:
    reward = rewardc.loads(
        "reward steps\ninput x: scalar\nterm s = step(x) + (if x > 0 then 1 else 0)\n", backend="interp"
    )
    f = rewardc.jax.compile(reward)
    g = jax.grad(lambda x: f({"x": x}).total)(0.5)
    assert float(g) == 0.0


def test_torch_compile_fullgraph() -> None:
    reward = rewardc.load(REPO / "rewards" / "paper" / "axes_priority_shaped.reward", backend="interp")
    f = rewardc.torch.compile(reward)
    inputs = _batch(reward, seed=11, nonfinite=False)
    tensors = {k: torch.as_tensor(v) for k, v in inputs.items()}
    eager = f(tensors)
    compiled = torch.compile(f, fullgraph=True)(tensors)
    total, _terms, _ = _interp(reward, inputs)
    np.testing.assert_allclose(compiled.total.numpy(), total, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(eager.total.numpy(), total, rtol=0, atol=0)


# --- the torch path on Gymnasium's torch vector wrapper --------------------------------------

GYM_ENVS = ("InvertedPendulum-v5", "Reacher-v5", "MountainCarContinuous-v0")


def _read(inp: rewardc.Input, obs: Any, prev_obs: Any, action: Any) -> Any:
    src = inp.source
    assert src is not None, inp.name
    if src.kind == "observation":
        o = prev_obs if src.prev else obs
        x = o[:, src.start : src.end]
    elif src.kind == "action":
        x = action[:, src.start : src.end]
    else:
        raise AssertionError(f"unexpected source {src}")
    return x[:, 0] if inp.type == "scalar" else x


@pytest.mark.parametrize("env_id", GYM_ENVS)
def test_torch_reward_equals_the_envs_on_numpy_to_torch(env_id: str) -> None:
    import gymnasium as gym
    from gymnasium.wrappers.vector import NumpyToTorch

    reward = rewardc.load(REPO / "rewards" / "gymnasium" / f"{env_id}.reward")
    f = rewardc.torch.compile(reward)
    n_envs = 3
    envs = NumpyToTorch(gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n_envs)]))
    obs, _ = envs.reset(seed=5)
    done = torch.zeros(n_envs, dtype=torch.bool)
    gen = torch.Generator().manual_seed(5)
    low = torch.as_tensor(envs.single_action_space.low, dtype=torch.float64)
    high = torch.as_tensor(envs.single_action_space.high, dtype=torch.float64)
    compared = 0
    for _ in range(200):
        action = low + (high - low) * torch.rand((n_envs, low.shape[0]), generator=gen, dtype=torch.float64)
        prev_obs = obs
        obs, env_reward, terminated, truncated, _info = envs.step(action)
        inputs = {i.name: _read(i, obs, prev_obs, action) for i in reward.inputs}
        out = f(inputs)
        keep = ~done  # a step after a done one is the vector env's reset step
        torch.testing.assert_close(out.total[keep], env_reward.to(out.total.dtype)[keep], rtol=1e-12, atol=1e-12)
        compared += int(keep.sum())
        done = terminated | truncated
    envs.close()
    assert compared > 400
