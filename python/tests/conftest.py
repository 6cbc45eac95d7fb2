"""Shared fixtures of the runtime and studies tests: the paper's rewards, and Fetch environments for the modules that make them.

`reference` holds independent numpy implementations of the paper's rewards,
written from the `.reward` files (not from rewardc), in the same operation
order as the reference interpreter (`dist` is `sqrt((x*x + y*y) + z*z)`, sums
go left to right, the total adds terms in declaration order), so that they
agree to the bit.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "rewards" / "paper"
PAPER_REWARDS = ("vanilla", "z_priority", "axes_priority", "manhattan")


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
