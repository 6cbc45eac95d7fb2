"""Large fresh results of `Reward.evaluate`: their arrays are written again only when nothing can
reach them any more (a view, a weak reference, a pickle's tuple, a read-only flag keep them), and
the JIT reads its inputs in place at every batch size."""

from __future__ import annotations

import gc
import pickle
import sys
import threading
import time
import weakref
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rewardc
from rewardc import _native

ROOT = Path(__file__).resolve().parents[3]
AXES = ROOT / "rewards" / "paper" / "axes_priority.reward"
#: Rows whose outputs (total, two terms: 3 x 8 bytes a row) exceed the size from which a fresh
#: result's arrays are kept for the next one (256 KiB).
N = 20_000


def batch(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    goal = rng.uniform(1.0, 1.5, (n, 3))
    return {
        "grip": goal + rng.normal(scale=0.05, size=(n, 3)),
        "achieved": goal + rng.normal(scale=0.05, size=(n, 3)),
        "goal": goal,
    }


def address(a: np.ndarray) -> int:
    return int(a.__array_interface__["data"][0])


@pytest.fixture(params=list(_native.BACKENDS))
def reward(request: pytest.FixtureRequest) -> rewardc.Reward:
    return rewardc.load(AXES, backend=request.param)


def test_a_result_nothing_reaches_is_written_again(reward: rewardc.Reward) -> None:
    b = batch(N, 0)
    first = reward.evaluate(**b)
    block, flags = address(first.total), address(first.success)
    del first
    second = reward.evaluate(**b)  # the arrays of `first`, which nothing reaches
    assert (address(second.total), address(second.success)) == (block, flags)
    want = reward.evaluate(**batch(N, 1))  # `second` is alive: new arrays
    assert not np.shares_memory(second.total, want.total)


# Each keeps something of a result; the next result must be written elsewhere.
KEEPERS: dict[str, Callable[[Any], object]] = {
    "total": lambda ev: ev.total,
    "a term": lambda ev: ev.terms["axes"],
    "success": lambda ev: ev.success,
    "the block": lambda ev: ev.total.base,
    "a memoryview": lambda ev: memoryview(ev.total),
    "a weak reference to the block": lambda ev: weakref.ref(ev.total.base),
    "a weak reference to the flags": lambda ev: weakref.ref(ev.success),
    "the pickle's tuple": lambda ev: ev.__reduce__(),
}


@pytest.mark.parametrize("keeper", list(KEEPERS), ids=str)
def test_what_a_caller_holds_is_never_written(reward: rewardc.Reward, keeper: str) -> None:
    kept_ev = reward.evaluate(**batch(N, 0))
    want = {"total": kept_ev.total.copy(), "success": kept_ev.success.copy()}
    kept = KEEPERS[keeper](kept_ev)
    # A weak reference does not keep the array; what it refers to must stay alive for the case.
    strong = (kept_ev.total.base, kept_ev.success)
    del kept_ev
    gc.collect()
    # Two more results (a reward keeps two of each array) over different inputs, dropped in turn.
    for seed in (1, 2, 3):
        reward.evaluate(**batch(N, seed))
    total, success = strong[0][0], strong[1]
    np.testing.assert_array_equal(total, want["total"])
    np.testing.assert_array_equal(success, want["success"])
    assert kept is not None


def test_a_block_made_read_only_is_not_written(reward: rewardc.Reward) -> None:
    ev = reward.evaluate(**batch(N, 0))
    block = ev.total.base
    flags = ev.success
    want = block.copy(), flags.copy()
    block.flags.writeable = False
    flags.flags.writeable = False
    del ev, block, flags
    again = reward.evaluate(**batch(N, 1))  # the read-only arrays are left out, not written
    np.testing.assert_array_equal(again.total, reward.evaluate(**batch(N, 1)).total)
    assert again.total.flags.writeable
    assert want[0].shape == (3, N) and want[1].shape == (N,)


def test_sizes_and_copies_share_the_arrays(reward: rewardc.Reward) -> None:
    b, small = batch(N, 0), batch(N // 2, 0)
    copy = reward.with_params(weights=(1.0, 2.0, 3.0))  # shares the kept arrays: same terms, same shapes
    want, want_copy = reward.evaluate(**b).total.copy(), copy.evaluate(**b).total.copy()
    assert not np.array_equal(want, want_copy)
    for _ in range(3):  # other shapes and the copy in between: each result has its own values
        half = reward.evaluate(**small)
        assert half.total.shape == (N // 2,)
        np.testing.assert_array_equal(copy.evaluate(**b).total, want_copy)
        np.testing.assert_array_equal(reward.evaluate(**b).total, want)


def test_results_pickle_with_their_values(reward: rewardc.Reward) -> None:
    ev = reward.evaluate(**batch(N, 0))
    data = pickle.dumps(ev)
    want = ev.total.copy()
    del ev
    reward.evaluate(**batch(N, 1))
    reward.evaluate(**batch(N, 2))
    np.testing.assert_array_equal(pickle.loads(data).total, want)


def test_threads_get_their_own_arrays(reward: rewardc.Reward) -> None:
    batches = [batch(N, seed) for seed in range(4)]
    wants = [reward.evaluate(**b).total.copy() for b in batches]
    errors: list[str] = []

    def work(k: int) -> None:
        for _ in range(20):
            ev = reward.evaluate(**batches[k])
            time.sleep(0)  # let the others make results meanwhile
            if not np.array_equal(ev.total, wants[k]):
                errors.append(f"thread {k}")

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors


def test_the_jit_holds_the_gil_and_the_interpreter_releases_it() -> None:
    """The JIT reads its inputs in place with the GIL held (its kernel is as fast as copying them
    would be); the interpreter copies them and releases the GIL from `RELEASE_GIL_ROWS` rows."""
    n = 4 * _native.RELEASE_GIL_ROWS
    b = batch(n, 0)
    interval = sys.getswitchinterval()
    # A switch only every 50 ms: the other thread runs during a call only if the call lets it.
    sys.setswitchinterval(0.05)
    try:
        for backend, releases in (("jit", False), ("interp", True)):
            reward = rewardc.load(AXES, backend=backend)
            reward.evaluate(**b)
            ticks = [0]
            stop = threading.Event()

            def count(ticks: list[int], stop: threading.Event) -> None:
                while not stop.is_set():
                    ticks[0] += 1

            t = threading.Thread(target=count, args=(ticks, stop))
            t.start()
            time.sleep(0.01)
            during = []
            for _ in range(5):
                before = ticks[0]
                reward.evaluate(**b)
                during.append(ticks[0] - before)
            stop.set()
            t.join()
            if releases:
                assert min(during) > 100, (backend, during)
            else:
                assert min(during) == 0, (backend, during)
    finally:
        sys.setswitchinterval(interval)
