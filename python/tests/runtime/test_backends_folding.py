"""What the emitted modules fold when they are written, and the sums they may reorder.

- Folding: a node of constants (a constant, `log(0.1)` inside a `tolerance`, a select on a
  constant condition) is computed by the interpreter's own evaluation when the module is
  written, so no call of the module computes it, and its value is the interpreter's bit for bit.
- torch makes the folded constants it needs as tensors once per dtype and device; an output that
  is a folded constant is a fresh tensor on every call.
- Sums: by default a sum over more than `rewardc.emitted.WIDE` lanes is the library's own,
  within the bound docs/backends.md states of the interpreter's left-to-right sum, and a narrower
  one keeps the interpreter's order; `ordered_sums=True` keeps it for every sum (bit for bit in
  float64).
"""

from __future__ import annotations

import math
import re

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
from rewardc.emitted import WIDE, load_module  # noqa: E402

CARTPOLE = REPO / "rewards" / "playground" / "CartpoleBalance.reward"


def _body(text: str) -> str:
    return text[text.index("\ndef reward(") :]


def _numpy(source: str) -> tuple[rewardc.Reward, str]:
    """The reward of ``source`` and its numpy module's ``reward``."""
    reward = rewardc.loads(source, backend="interp")
    return reward, _body(reward.emit("numpy"))


@pytest.mark.parametrize("target", ["jax", "torch", "numpy"])
def test_constants_fold_when_the_module_is_written(target: str) -> None:
    reward = rewardc.load(CARTPOLE, backend="interp")
    body = _body(reward.emit(target))
    # The gaussian tolerance's scale sqrt(-2 log(0.1)) is a number in the module, not two calls.
    assert "log(" not in body and "sqrt(" not in body, body
    assert "2.145966026289347" in body
    assert float("2.145966026289347") == math.sqrt(-2.0 * math.log(0.1))
    # `x - 0.0`, `x / 1.0` and `x * 1.0` are the identity for every x (signed zeros and NaN
    # included): not written.
    assert not re.search(r" - 0\.0\b| / 1\.0\b| \* 1\.0\b", body), body
    # No constant made as an array on each call where a Python number does.
    assert "const(" not in body
    # Bounds (0, 0) are known equal: the distance is `abs(x)`, not `0.0 <= x & x <= 0.0` and a
    # select, and with a positive margin every sigmoid is exactly 1 at distance 0, so the select
    # of 1 where `x == 0.0` is not written either (test_backends holds every tolerance program,
    # tests/ui/valid/tolerance_equal_bounds.reward's edge rows at the bounds included, to the
    # interpreter). The quadratic's `abs(d)` of `d = abs(x)` is `d` itself.
    assert not re.search(r"0\.0 <= v\d+", body) and not re.search(r"v\d+ == 0\.0", body), body
    xp = {"jax": "jnp", "torch": "torch", "numpy": "np"}[target]
    assert body.count(f"{xp}.abs(") == 3 and body.count(f"{xp}.where(") == 1, body


def test_a_select_on_a_constant_condition_is_its_arm() -> None:
    reward, body = _numpy(
        "reward r\ninput x: scalar from observation[0:1]\nparam on = 1.0\n"
        "let gate = 2.0 > 1.0\nterm t = if gate then x * 3.0 else x * 4.0\nterm u = on * x\n"
    )
    assert "np.where" not in body and "4.0" not in body, body
    # A param is never folded: an override replaces it per call.
    module = load_module(reward, "numpy")
    out = module.reward({"x": np.array([1.0, -2.0])}, {"on": np.array(0.5)})
    assert out.terms["t"].tolist() == [3.0, -6.0] and out.terms["u"].tolist() == [0.5, -1.0]


def test_torch_makes_its_constants_once_per_dtype_and_device() -> None:
    reward = rewardc.loads(
        "reward r\ninput v: vec3 from observation[0:3]\n"
        "term far = if norm(v) > 0.5 then vec3(1, 2, 3)[1] * norm(v - vec3(0.1, 0.2, 0.3)) else 0.0\n"
        "term alive = 2.0\n",
        backend="interp",
    )
    module = load_module(reward, "torch")
    assert len(module.CONSTANTS) > 0
    x = np.array([[1.0, 2.0, 3.0], [0.1, 0.1, 0.1]])
    want = reward.evaluate(v=x)
    for dtype in (torch.float64, torch.float32, torch.float64):
        out = module.reward({"v": torch.as_tensor(x, dtype=dtype)})
        assert out.total.dtype == dtype
        np.testing.assert_allclose(out.total.numpy(), want.total, rtol=1e-6)
    assert set(module._MADE) == {(torch.float64, torch.device("cpu")), (torch.float32, torch.device("cpu"))}
    # An output that is a folded constant is the caller's to change.
    first = module.reward({"v": torch.as_tensor(x)})
    first.terms["alive"].add_(1.0)
    assert module.reward({"v": torch.as_tensor(x)}).terms["alive"].tolist() == [2.0, 2.0]


WIDE_SUM = (
    "reward wide\ninput c: vec78 from observation[0:78]\ninput a: vec3 from action[0:3]\n"
    "term s = sum(c)\nterm d = -0.5 * dot(c, c)\nterm n = norm(c) + mean(c)\nterm narrow = sum(a)\n"
)


def _gamma(n: int, u: float) -> float:
    return n * u / (1 - n * u)


@pytest.mark.parametrize("target", ["jax", "torch"])
def test_the_default_reorders_only_wide_sums_within_the_bound(target: str) -> None:
    reward = rewardc.loads(WIDE_SUM, backend="interp")
    rng = np.random.default_rng(3)
    inputs = {"c": rng.normal(0.0, 10.0, (512, 78)), "a": rng.normal(0.0, 1.0, (512, 3))}
    want = reward.evaluate(**inputs)
    as_array = jnp.asarray if target == "jax" else torch.as_tensor
    compile = rewardc.jax.compile if target == "jax" else rewardc.torch.compile
    args = {k: as_array(v) for k, v in inputs.items()}

    def terms(out: object) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in out.terms.items()}  # type: ignore[attr-defined]

    ordered = terms(compile(reward, ordered_sums=True)(args))
    # (`n` is held to a bound: jax divides by `mean`'s width through its reciprocal, torch's
    # float64 sqrt may be an ulp off; docs/backends.md, known deviations.)
    for name in ("s", "d", "narrow"):
        assert np.array_equal(ordered[name], want.terms[name]), name
    reordered = terms(compile(reward)(args))
    assert terms(compile(reward, ordered_sums=False)(args)).keys() == reordered.keys()
    # The narrow sum keeps the interpreter's order; the wide ones are the library's.
    assert WIDE < 78 and np.array_equal(reordered["narrow"], want.terms["narrow"])
    assert not np.array_equal(reordered["s"], want.terms["s"])
    # Two orders of one sum of n lanes differ by at most 2 gamma(n - 1) sum |c_k|.
    c = inputs["c"]
    bound = 2 * _gamma(77, 2.0**-53) * np.abs(c).sum(-1)
    assert np.all(np.abs(reordered["s"] - want.terms["s"]) <= bound)
    bound_sq = 0.5 * 2 * _gamma(77, 2.0**-53) * (c * c).sum(-1)
    assert np.all(np.abs(reordered["d"] - want.terms["d"]) <= bound_sq)
    np.testing.assert_allclose(reordered["n"], want.terms["n"], rtol=1e-14, atol=1e-13)


def test_a_vendored_module_may_set_its_sum_width() -> None:
    reward = rewardc.loads(WIDE_SUM, backend="interp")
    text = reward.emit("numpy")
    assert f"ORDERED_SUM_LANES: float = {WIDE}\n" in text
    module = load_module(reward, "numpy")
    c = np.random.default_rng(4).normal(0.0, 10.0, (256, 78))
    inputs = {"c": c, "a": np.zeros((256, 3))}
    assert np.array_equal(module.reward(inputs).terms["s"], np.sum(c, axis=-1))
    module.ORDERED_SUM_LANES = float("inf")
    assert np.array_equal(module.reward(inputs).terms["s"], reward.evaluate(**inputs).terms["s"])
    assert math.isinf(load_module(reward, "numpy", ordered_sums=True).ORDERED_SUM_LANES)


def test_a_scalar_without_the_batch_shape_broadcasts_over_lanes_as_it_is() -> None:
    # A param (or what only params and constants make) has no batch axis, so it broadcasts over a
    # vector's lanes without one; a scalar of the batch (an input's) gets its lane axis.
    reward, body = _numpy(
        "reward r\ninput x: vec3 from observation[0:3]\ninput s: scalar from observation[3:4]\n"
        "param w = 2.0\nlet wide = x * (w + 1.0)\nterm a = sum(wide)\nterm b = sum(x * s)\n"
    )
    assert re.search(r"= v\d+ \* v\d+\n", body) and re.search(r"\* v\d+\[\.\.\., None\]", body), body
    module = load_module(reward, "numpy")
    x, s = np.arange(6.0).reshape(2, 3), np.array([2.0, -1.0])
    ev = reward.evaluate(x=x, s=s)
    out = module.reward({"x": x, "s": s}, {"w": np.float64(2.0)})
    assert np.array_equal(out.terms["a"], ev.terms["a"]) and np.array_equal(out.terms["b"], ev.terms["b"])
