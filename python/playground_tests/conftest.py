"""Tests of rewardc.mujoco and rewardc.playground on MuJoCo Playground's MJX envs (CPU JAX).

``make test-playground`` installs python/requirements-jax.txt and runs them.
"""

from __future__ import annotations

import os
import pathlib

import pytest

# The CPU has two cores: XLA's compile threads are the cost, keep it on one device.
os.environ.setdefault("JAX_PLATFORMS", "cpu")
# Compiling is nearly all these tests' time, and LLVM's optimization most of XLA's: without it,
# FingerSpin's rollout compiled in 37 s of CPU instead of 64 s and ran in 5.8 s instead of 0.8 s.
if "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()

ROOT = pathlib.Path(__file__).resolve().parents[2]
REWARDS = ROOT / "rewards" / "playground"


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "extended: left out of `make test-playground` (so of `make test`) for time, run by "
        "`make test-playground-all`: each compiles another MJX step, about a minute of CPU",
    )
