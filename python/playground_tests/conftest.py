"""Tests of rewardc.mujoco and rewardc.playground on MuJoCo Playground's MJX envs (CPU JAX).

``make test-playground`` installs python/requirements-jax.txt and runs them.
"""

from __future__ import annotations

import os
import pathlib

# The CPU has two cores: XLA's compile threads are the cost, keep it on one device.
os.environ.setdefault("JAX_PLATFORMS", "cpu")

ROOT = pathlib.Path(__file__).resolve().parents[2]
REWARDS = ROOT / "rewards" / "playground"
