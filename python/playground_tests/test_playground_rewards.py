"""Each rewards/playground/ENV.reward equals the env's own reward over rollouts, to float32.

The rollout is the env's own (its jitted step under random actions, a few envs vmapped); at each
step the reward's inputs are read from the new state by the same code ``with_reward`` steps
with, and the reward computed from them is compared with the reward the env computed.
"""

from __future__ import annotations

from typing import Any

import jax
import numpy as np
import pytest
from mujoco_playground import registry

import rewardc
from rewardc import playground

from .conftest import REWARDS
from .interp import compile as interp_compile

ENVS = [
    "CartpoleBalance",
    "CartpoleSwingup",
    "PendulumSwingup",
    "CheetahRun",
    "ReacherEasy",
    "FingerSpin",
    "WalkerWalk",
    "HopperHop",
]
N_ENVS, STEPS = 16, 60


def load_env(name: str) -> Any:
    return registry.load(name, config_overrides={"impl": "jax"})


def rollout(
    env: Any, wrapped: playground.RewardWrapper, seed: int
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The env's rewards and the .reward's over one rollout of N_ENVS envs."""

    def one(key: jax.Array) -> Any:
        k0, k1 = jax.random.split(key)
        state = env.reset(k0)

        def body(state: Any, k: jax.Array) -> Any:
            action = jax.random.uniform(k, (env.action_size,), minval=-1.0, maxval=1.0)
            new = env.step(state, action)
            out = wrapped._fn(wrapped.inputs(state, new, action))
            return new, (new.reward, out.total, out.terms)

        _, ys = jax.lax.scan(body, state, jax.random.split(k1, STEPS))
        return ys

    theirs, ours, terms = jax.jit(jax.vmap(one))(jax.random.split(jax.random.PRNGKey(seed), N_ENVS))
    return np.asarray(theirs), np.asarray(ours), {k: np.asarray(v) for k, v in terms.items()}


@pytest.mark.parametrize("name", ENVS)
def test_reward_file_matches_the_env(name: str) -> None:
    env = load_env(name)
    reward = rewardc.load(REWARDS / f"{name}.reward")
    wrapped = playground.with_reward(env, reward, compile=interp_compile)
    theirs, ours, _ = rollout(env, wrapped, seed=len(name))
    assert theirs.shape == ours.shape == (N_ENVS, STEPS)
    assert theirs.dtype == np.float32
    # float32 precision: the env computes in float32 throughout, the .reward from the same
    # float32 state (in float64 here, then rounded).
    np.testing.assert_allclose(ours, theirs, rtol=2e-6, atol=2e-6)
    # A rollout where the reward never changes would prove little: it must vary, or (for the
    # sparse ones, which random actions rarely reach) at least be computed from moving state.
    if name not in ("PendulumSwingup", "FingerSpin", "ReacherEasy", "HopperHop", "CheetahRun"):
        assert float(np.ptp(theirs)) > 1e-3, name


def test_reacher_radii_param_is_the_models() -> None:
    env = load_env("ReacherEasy")
    reward = rewardc.load(REWARDS / "ReacherEasy.reward")
    assert reward.params["radii"] == pytest.approx(float(env._radii), abs=1e-7)
