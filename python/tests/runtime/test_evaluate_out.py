"""`Reward.evaluate`'s result type, `out=` / `evaluate_into` / `new_result`, and the conversions of the
native fast path: results (not speed), errors, independence of results, and one `Reward` shared by 8
threads."""

from __future__ import annotations

import pickle
import threading
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rewardc
from rewardc import _native
from test_hostile_arrays import MIXED  # one input of each type; the bool one is converted in Python

ROOT = Path(__file__).resolve().parents[3]
PAPER = [
    ROOT / "rewards" / "paper" / f"{name}.reward" for name in ("vanilla", "z_priority", "axes_priority", "manhattan")
]
BACKENDS: list[str] = list(_native.BACKENDS)


def batch(reward: rewardc.Reward, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    out: dict[str, np.ndarray] = {}
    for inp in reward.inputs:
        if inp.type == "bool":
            out[inp.name] = rng.random(n) < 0.5
        elif inp.type == "scalar":
            out[inp.name] = rng.normal(size=n)
        else:
            goal = rng.uniform(1.0, 1.5, size=(n, 3))
            out[inp.name] = goal + rng.normal(scale=0.03, size=(n, 3))
    return out


def snapshot(ev: Any) -> dict[str, np.ndarray | None]:
    """Copies of every array of a result."""
    got: dict[str, np.ndarray | None] = {"total": ev.total.copy(), "success": None}
    if ev.success is not None:
        got["success"] = ev.success.copy()
    for name, values in ev.terms.items():
        got[f"term {name}"] = values.copy()
    return got


def assert_same(ev: Any, want: dict[str, np.ndarray | None], what: str) -> None:
    got = snapshot(ev)
    assert got.keys() == want.keys(), what
    for key, values in want.items():
        if values is None:
            assert got[key] is None, f"{what}: {key}"
        else:
            np.testing.assert_array_equal(got[key], values, err_msg=f"{what}: {key}")
            assert got[key].dtype == values.dtype, f"{what}: {key}"  # type: ignore[union-attr]


def rewards() -> list[rewardc.Reward]:
    return [rewardc.load(p, backend=b) for p in PAPER for b in BACKENDS] + [
        rewardc.loads(MIXED, backend=b) for b in BACKENDS
    ]


@pytest.mark.parametrize("n", [0, 1, 7, 256, _native.RELEASE_GIL_ROWS + 3])
def test_out_gives_what_evaluate_gives(n: int) -> None:
    for reward in rewards():
        what = f"{reward.name} ({reward.backend}) N = {n}"
        first, second = batch(reward, n, seed=1), batch(reward, n, seed=2)
        want_first, want_second = snapshot(reward.evaluate(**first)), snapshot(reward.evaluate(**second))
        result = reward.new_result(n)
        assert result.total.shape == (n,) and not result.total.any(), what
        # Views taken before a write see it: the arrays are written in place.
        total, terms, success = result.total, result.terms, result.success
        assert reward.evaluate(out=result, **first) is result, what
        assert_same(result, want_first, f"{what}: out=")
        assert result.total is total and result.terms is terms and result.success is success, what
        assert reward.evaluate_into(result, **second) is result, what
        assert_same(result, want_second, f"{what}: evaluate_into")
        np.testing.assert_array_equal(total, want_second["total"], err_msg=what)
        # A fresh result written into again, and `out=None` (a fresh result).
        ev = reward.evaluate(**first)
        assert reward.evaluate(out=ev, **second) is ev
        assert_same(ev, want_second, f"{what}: out= a result of evaluate")
        assert reward.evaluate(out=None, **first) is not ev
        # Converted inputs (lists, float32) take the same results.
        converted = {k: v if v.dtype == np.bool_ else v.astype(np.float32) for k, v in first.items()}
        want = snapshot(reward.evaluate(**converted))
        assert reward.evaluate(out=result, **converted) is result
        assert_same(result, want, f"{what}: out= with converted inputs")


def test_results_are_independent() -> None:
    for reward in rewards():
        first, second = batch(reward, 64, seed=1), batch(reward, 64, seed=2)
        a = reward.evaluate(**first)
        want = snapshot(a)
        b = reward.evaluate(**second)
        assert_same(a, want, f"{reward.name}: a second evaluate")
        assert a.total is not b.total and not np.shares_memory(a.total, b.total)
        for name in reward.term_names:
            assert not np.shares_memory(a.terms[name], b.terms[name])
        if a.success is not None:
            assert b.success is not None and not np.shares_memory(a.success, b.success)
        # Writing into one result's arrays leaves the other's alone.
        b.total[:] = 7.0
        assert_same(a, want, f"{reward.name}: a write into another result")


def test_the_result_type() -> None:
    reward = rewardc.load(PAPER[2])
    ev = reward.evaluate(**batch(reward, 5))
    assert isinstance(ev, rewardc.Evaluation)
    assert list(ev.terms) == reward.term_names
    assert ev.total.dtype == np.float64 and ev.total.flags.c_contiguous and ev.total.shape == (5,)
    assert ev.success is not None and ev.success.dtype == np.bool_ and ev.success.shape == (5,)
    # The total and the terms are rows of one block.
    assert all(np.shares_memory(ev.total.base, t) for t in ev.terms.values())
    with pytest.raises(AttributeError):
        ev.total = np.zeros(5)  # type: ignore[misc]
    assert "axes_priority" in repr(ev) and "5 rows" in repr(ev)
    plain = rewardc.loads("reward p\ninput x: scalar\nterm t = x\n")
    assert plain.evaluate(x=np.zeros(3)).success is None and plain.new_result(3).success is None


def test_integer_and_bool_inputs_are_converted() -> None:
    """Integer and bool arrays (e.g. MultiBinary observations) for scalar and vector inputs."""
    source = "reward bits\ninput bits: vec4\ninput count: scalar\nterm t = sum(bits) + count\n"
    for backend in BACKENDS:
        reward = rewardc.loads(source, backend=backend)
        bits = np.random.default_rng(0).integers(0, 2, size=(9, 4)).astype(np.int8)
        count = np.arange(9, dtype=np.uint16)
        want = bits.sum(axis=1) + count
        np.testing.assert_array_equal(reward.evaluate(bits=bits, count=count).total, want)
        np.testing.assert_array_equal(
            reward.evaluate(bits=bits.astype(bool), count=count > 4).total, bits.sum(axis=1) + (count > 4)
        )
        result = reward.new_result(9)
        np.testing.assert_array_equal(reward.evaluate(out=result, bits=bits, count=count).total, want)
        np.testing.assert_array_equal(reward.evaluate(bits=[1, 0, 1, 1], count=True).total, [4.0])


def test_out_errors_name_out() -> None:
    axes, vanilla = rewardc.load(PAPER[2]), rewardc.load(PAPER[0])
    b = batch(axes, 4)
    for out, match in [
        (3, "`out` must be a result of `evaluate` or `new_result`, got `int`"),
        (np.zeros(4), "`out` must be a result.*`ndarray`"),
        (axes.new_result(5), r"`out` holds 5 rows but the inputs have 4: make it with `new_result\(4\)`"),
        (vanilla.new_result(4), "`out` is a result of reward `vanilla`"),
    ]:
        with pytest.raises(ValueError, match=match):
            axes.evaluate(out=out, **b)
        with pytest.raises(ValueError, match=match):
            axes.evaluate(out=out, **{k: v.tolist() for k, v in b.items()})  # the converting path
        with pytest.raises(ValueError, match=match):
            axes.evaluate_into(out, **b)
    with pytest.raises(ValueError, match=r"`out` must be a result.*`NoneType`"):
        axes.evaluate_into(None, **b)  # type: ignore[arg-type]
    # A result of another reward with the same terms fits; one of a `with_params` copy too.
    assert axes.evaluate_into(rewardc.load(PAPER[2]).new_result(4), **b).total.shape == (4,)
    assert axes.with_params(threshold=0.1).evaluate_into(axes.new_result(4), **b).total.shape == (4,)
    # Reading an input from the result being written is refused, not a race.
    mixed = rewardc.loads(MIXED)
    ev = mixed.evaluate(**batch(mixed, 4))
    with pytest.raises(ValueError, match="`out` is also read as an input"):
        mixed.evaluate(out=ev, x=ev.total, done=np.ones(4, bool), v=np.zeros((4, 3)))
    with pytest.raises(ValueError, match="`out` is also read as an input"):
        mixed.evaluate(out=ev, x=ev.terms["gated"], done=np.ones(4, bool), v=np.zeros((4, 3)))
    # A result whose block was resized under it (one of `new_result`: the block of a small fresh
    # `evaluate` result does not own its memory, so numpy refuses to resize it).
    ev = mixed.new_result(4)
    block = ev.total.base
    assert isinstance(block, np.ndarray)
    block.resize((3, 2), refcheck=False)
    with pytest.raises(ValueError, match="`out` were resized or replaced"):
        mixed.evaluate(out=ev, **batch(mixed, 4))


def test_an_input_named_out() -> None:
    reward = rewardc.loads("reward r\ninput out: vec3\ninput result: scalar\nterm t = out.x + result\n")
    out, res = np.ones((2, 3)), np.array([1.0, 2.0])
    np.testing.assert_array_equal(reward.evaluate(out=out, result=res).total, [2.0, 3.0])
    result = reward.new_result(2)
    assert reward.evaluate_into(result, out=out, result=res) is result
    np.testing.assert_array_equal(result.total, [2.0, 3.0])
    np.testing.assert_array_equal(reward.evaluate(out=out.tolist(), result=res).total, [2.0, 3.0])


def test_out_allocates_no_result() -> None:
    """Evaluating into a result allocates no arrays: traced memory does not rise by a result's size."""
    reward = rewardc.load(PAPER[2])
    n = 4096
    b = batch(reward, n)
    result = reward.new_result(n)
    size = 3 * n * 8 + n
    for _ in range(10):
        reward.evaluate(out=result, **b)
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        for _ in range(100):
            reward.evaluate(out=result, **b)
            reward.evaluate_into(result, **b)
        into_peak = tracemalloc.get_traced_memory()[1] - base
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        # A result made of numpy arrays (a fresh `evaluate` result of a small batch is made in
        # memory numpy takes over from Rust, which tracemalloc does not see).
        reward.new_result(n)
        fresh_peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert fresh_peak >= size, fresh_peak  # the measure sees a result's arrays
    assert into_peak < 2048, into_peak


@pytest.mark.parametrize("backend", BACKENDS)
def test_one_reward_shared_by_8_threads(backend: str) -> None:
    """8 threads evaluate one `Reward` at once (fresh results and `out=`, either side of the GIL
    threshold): every result equals the single-threaded one."""
    reward = rewardc.load(PAPER[2], backend=backend)
    sizes = [1, 3, 256, 1000, _native.RELEASE_GIL_ROWS + 1]
    jobs = [(batch(reward, n, seed=k), n) for k, n in enumerate(sizes * 2)]
    want = [snapshot(reward.evaluate(**b)) for b, _ in jobs]
    errors: list[str] = []
    start = threading.Barrier(8)

    def work(t: int) -> None:
        try:
            results = {n: reward.new_result(n) for n in sizes}
            start.wait()
            for round_ in range(3 * len(jobs)):
                j = (t * 5 + round_) % len(jobs)
                b, n = jobs[j]
                ev = reward.evaluate(out=results[n], **b) if round_ % 2 else reward.evaluate(**b)
                assert_same(ev, want[j], f"{backend}: thread {t} round {round_}")
        except BaseException as e:  # reported below
            errors.append(f"thread {t}: {type(e).__name__}: {e}")

    threads = [threading.Thread(target=work, args=(t,)) for t in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors, "\n".join(errors)


def test_a_result_pickles() -> None:
    for reward in rewards():
        ev = reward.evaluate(**batch(reward, 6))
        again = pickle.loads(pickle.dumps(ev))
        assert_same(again, snapshot(ev), f"{reward.name}: unpickled")
        assert list(again.terms) == reward.term_names
        # An unpickled result is a result of the same reward for `out=`.
        assert reward.evaluate(out=again, **batch(reward, 6, seed=3)) is again


@pytest.mark.parametrize("backend", BACKENDS)
def test_success_of_a_fresh_result_is_made_when_read(backend: str) -> None:
    """A small fresh result keeps its success flags in Rust memory until `success` is read: read at any
    point (before or after the result is written into, pickled, or never), they are the flags of the
    batch last written, and every read is the same array."""
    reward = rewardc.load(PAPER[2], backend=backend)
    b1, b2 = batch(reward, 64, seed=1), batch(reward, 64, seed=2)
    want1, want2 = snapshot(reward.evaluate(**b1)), snapshot(reward.evaluate(**b2))
    assert want1["success"] is not None and want2["success"] is not None
    assert want1["success"].any() and not want1["success"].all()  # both outcomes occur
    assert not np.array_equal(want1["success"], want2["success"])
    # Read, then written into: the array read sees the new flags.
    ev = reward.evaluate(**b1)
    seen = ev.success
    assert seen is ev.success
    reward.evaluate(out=ev, **b2)
    np.testing.assert_array_equal(seen, want2["success"])
    # Written into before it was ever read.
    ev = reward.evaluate(**b1)
    reward.evaluate_into(ev, **b2)
    assert_same(ev, want2, "written into unread")
    # Pickled before it was read.
    assert_same(pickle.loads(pickle.dumps(reward.evaluate(**b1))), want1, "pickled unread")
    # A reward without success has none.
    vanilla_like = rewardc.loads("reward r\ninput x: scalar\nterm t = x\n", backend=backend)
    assert vanilla_like.evaluate(x=np.ones(3)).success is None
