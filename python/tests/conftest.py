"""Shared fixtures of the runtime and studies tests: the paper's rewards, and Fetch environments for the modules that make them.

`reference` holds independent numpy implementations of the paper's rewards,
written from the `.reward` files (not from rewardc), in the same operation
order as the reference interpreter (`dist` is `sqrt((x*x + y*y) + z*z)`, sums
go left to right, the total adds terms in declaration order), so that they
agree to the bit.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "rewards" / "paper"
PAPER_REWARDS = ("vanilla", "z_priority", "axes_priority", "manhattan")


def processes_mentioning(text: str) -> list[int]:
    """The processes whose command line mentions `text` (a test's own directories), this one excepted."""
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in cmdline:
            pids.append(int(proc.name))
    return pids


def kill_processes_mentioning(texts: list[str]) -> None:
    """SIGKILL to every process whose command line mentions one of `texts`.

    A sweep's runs are in process groups of their own, so killing the sweep's group leaves them:
    their command lines name the run directories, which a test's directories contain.
    """
    for _ in range(3):
        pids = {pid for text in texts for pid in processes_mentioning(text)}
        if not pids:
            return
        for pid in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        time.sleep(1)


def register_fetch() -> None:
    """Registers Gymnasium-Robotics' environments (Fetch), for the test modules that make them.

    gymnasium-robotics prints an unrelated warning about Adroit rewards when it registers its envs.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import gymnasium as gym
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)


try:  # the training tests run on 2 shared cores: more torch threads only spin-wait
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass


def _dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = a - b
    return np.sqrt((d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) + d[..., 2] * d[..., 2])


def _weighted_sum(w: tuple[float, float, float], v: np.ndarray) -> np.ndarray:
    return (w[0] * v[..., 0] + w[1] * v[..., 1]) + w[2] * v[..., 2]


def _sparse(achieved: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    success = _dist(achieved, goal) < 0.05
    return np.where(success, 0.0, -1.0), success


def vanilla(grip: np.ndarray, achieved: np.ndarray, goal: np.ndarray):
    sparse, success = _sparse(achieved, goal)
    return sparse, {"sparse": sparse}, success


def z_priority(grip: np.ndarray, achieved: np.ndarray, goal: np.ndarray):
    sparse, success = _sparse(achieved, goal)
    z_first = -_weighted_sum((1.0, 1.0, 10.0), np.abs(grip - goal))
    return sparse + z_first, {"sparse": sparse, "z_first": z_first}, success


def axes_priority(grip: np.ndarray, achieved: np.ndarray, goal: np.ndarray):
    sparse, success = _sparse(achieved, goal)
    axes = -_weighted_sum((10.0, 5.0, 1.0), np.abs(grip - goal))
    return sparse + axes, {"sparse": sparse, "axes": axes}, success


def manhattan(grip: np.ndarray, achieved: np.ndarray, goal: np.ndarray):
    sparse, success = _sparse(achieved, goal)
    off = (np.abs(grip - goal) - 0.01 > 0).astype(np.float64)
    penalty = -_weighted_sum((5.0, 2.5, 1.0), off)
    return sparse + penalty, {"sparse": sparse, "manhattan": penalty}, success


#: name -> f(grip, achieved, goal) -> (total, terms, success), all batched over the leading axis.
REFERENCE = {"vanilla": vanilla, "z_priority": z_priority, "axes_priority": axes_priority, "manhattan": manhattan}


@pytest.fixture(scope="session")
def paper():
    """name -> the compiled paper reward."""
    import rewardc

    return {name: rewardc.load(PAPER / f"{name}.reward") for name in PAPER_REWARDS}


@pytest.fixture
def reference():
    return REFERENCE


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Files holding a test marked `slow` run first, the studies' before the runtime's.

    `make test` runs the suite on two workers, a file's tests on one (`--dist loadfile`), handed out
    in this order (`--no-loadscope-reorder`: xdist would otherwise sort the files by their number of
    tests, which put the slow ones last). The studies' slow tests mostly wait on a training subprocess (one core) for
    minutes: begun last, as in the files' own order, they left one core idle for the last five
    minutes of the suite; begun first, the short files fill the cores around them.
    """
    slow_files = {item.path for item in items if item.get_closest_marker("slow") is not None}

    def key(numbered: tuple[int, pytest.Item]) -> tuple[bool, bool, int]:
        index, item = numbered
        slow = item.path in slow_files
        return not slow, not (slow and item.path.parent.name == "studies"), index

    items[:] = [item for _, item in sorted(enumerate(items), key=key)]
