"""Each rewards/playground/ENV.reward equals the env's own reward over rollouts, to float32.

The rollout is of ``rewardc.playground.with_reward(env, reward)`` itself: its jitted step runs
the env's step and computes the ``.reward`` with the JAX backend (``rewardc.jax.compile``) in the
same trace; the env's own reward of each step is kept in ``state.metrics`` and compared with
``state.reward``. Random actions from the envs' own initial states rarely reach the sparse
rewards (a pendulum within 8 degrees of upright, a spinner at 15 rad/s, a finger on its target),
so each rollout starts from a state moved to where the reward varies (``START``), and every test
asserts that the reward took both low and high values: a file that computed a constant would fail.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco_playground import registry

import rewardc
from rewardc import playground

from .conftest import REWARDS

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
#: The env `make test` rolls out (the cheapest to compile); the others are marked `extended`,
#: which `make test-playground-all` runs (each compiles another MJX step: about a minute).
#: `make test` holds all eight files to their envs' reward functions without a step:
#: test_playground_reward_states.py.
QUICK = ("PendulumSwingup",)
N_ENVS, STEPS = 16, 60
ENV_REWARD = "env_reward"
# float32 precision, relative to max(1, |reward|): the env and the emitted module compute the
# same float32 operations from the same state (measured: equal bit for bit, docs/playground.md).
TOL = 4 * float(np.finfo(np.float32).eps)
#: Moves an env's state after its reset: ``start(env, key, data) -> data``.
Start = Callable[[Any, jax.Array, Any], Any]


def load_env(name: str) -> Any:
    return registry.load(name, config_overrides={"impl": "jax"})


def _joint_qpos(env: Any, joint: str) -> int:
    return int(env.mj_model.jnt_qposadr[env.mj_model.joint(joint).id])


def _joint_dof(env: Any, joint: str) -> int:
    return int(env.mj_model.jnt_dofadr[env.mj_model.joint(joint).id])


def _uniform(key: jax.Array, low: float, high: float) -> jax.Array:
    return jax.random.uniform(key, (), minval=low, maxval=high)


def _pendulum_up(env: Any, key: jax.Array, d: Any) -> Any:
    # Upright is hinge = 0: start within 0.4 rad of it, at rest; the pole falls past 8 degrees.
    return d.replace(qpos=d.qpos.at[_joint_qpos(env, "hinge")].set(_uniform(key, -0.4, 0.4)), qvel=d.qvel * 0)


def _pole_anywhere(env: Any, key: jax.Array, d: Any) -> Any:
    # The swing-up starts hanging down, where the product of factors is near 0: start anywhere.
    return d.replace(qpos=d.qpos.at[_joint_qpos(env, "hinge_1")].set(_uniform(key, -np.pi, np.pi)))


def _spinning(env: Any, key: jax.Array, d: Any) -> Any:
    # Spin the spinner both ways, past the -15 rad/s the reward asks for and short of it.
    return d.replace(qvel=d.qvel.at[_joint_dof(env, "hinge")].set(_uniform(key, -30.0, 10.0)))


def _on_target(env: Any, key: jax.Array, d: Any) -> Any:
    # Put the target beside the finger, at 0 to 0.12 from it (the radii sum to 0.06).
    k1, k2 = jax.random.split(key)
    finger = d.geom_xpos[env.mj_model.geom("finger").id]
    angle, radius = _uniform(k1, 0.0, 2 * np.pi), _uniform(k2, 0.0, 0.12)
    xy = finger[:2] + radius * jnp.array([jnp.cos(angle), jnp.sin(angle)])
    mocap = int(env.mj_model.body("target").mocapid[0])
    return d.replace(mocap_pos=d.mocap_pos.at[mocap, :2].set(xy))


def _forward(joint: str, low: float, high: float, stand: bool) -> Start:
    # A forward speed across the reward's ramp; `stand` starts from the model's standing pose.
    def start(env: Any, key: jax.Array, d: Any) -> Any:
        qpos = d.qpos * 0 if stand else d.qpos
        return d.replace(qpos=qpos, qvel=d.qvel.at[_joint_dof(env, joint)].set(_uniform(key, low, high)))

    return start


START: dict[str, Start] = {
    "CartpoleSwingup": _pole_anywhere,
    "PendulumSwingup": _pendulum_up,
    "FingerSpin": _spinning,
    "ReacherEasy": _on_target,
    "CheetahRun": _forward("rootx", 0.0, 14.0, stand=False),
    "WalkerWalk": _forward("rootx", 0.0, 2.0, stand=True),
    "HopperHop": _forward("rootx", 0.0, 3.0, stand=True),
}


def rollout(
    env: Any, wrapped: playground.RewardWrapper, start: Start | None, seed: int
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The env's own rewards, ``state.reward`` and the term metrics over N_ENVS x STEPS steps of
    ``wrapped`` (``env`` with the reward), each env's state moved by ``start`` after its reset."""
    terms = [playground.metric_name(t) for t in wrapped.reward.term_names]

    def one(key: jax.Array) -> Any:
        k0, k1, k2 = jax.random.split(key, 3)
        state = wrapped.reset(k0)
        if start is not None:
            state = state.replace(data=start(env, k2, state.data))

        def body(state: Any, k: jax.Array) -> Any:
            action = jax.random.uniform(k, (env.action_size,), minval=-1.0, maxval=1.0)
            new = wrapped.step(state, action)
            return new, (new.metrics[ENV_REWARD], new.reward, {t: new.metrics[t] for t in terms})

        _, ys = jax.lax.scan(body, state, jax.random.split(k1, STEPS))
        return ys

    theirs, ours, metrics = jax.jit(jax.vmap(one))(jax.random.split(jax.random.PRNGKey(seed), N_ENVS))
    return np.asarray(theirs), np.asarray(ours), {k: np.asarray(v) for k, v in metrics.items()}


def test_every_shipped_file_is_rolled_out() -> None:
    assert sorted(ENVS) == sorted(p.stem for p in REWARDS.glob("*.reward"))
    assert set(QUICK) <= set(ENVS)


@pytest.mark.parametrize("name", [pytest.param(e, marks=() if e in QUICK else pytest.mark.extended) for e in ENVS])
def test_reward_file_matches_the_env(name: str) -> None:
    env = load_env(name)
    reward = rewardc.load(REWARDS / f"{name}.reward")
    wrapped = playground.with_reward(env, reward, env_reward_metric=ENV_REWARD)
    theirs, ours, terms = rollout(env, wrapped, START.get(name), seed=len(name))
    assert theirs.shape == ours.shape == (N_ENVS, STEPS)
    assert theirs.dtype == ours.dtype == np.float32
    np.testing.assert_allclose(ours, theirs, rtol=TOL, atol=TOL)
    # Each term is in the metrics under Playground's naming, and they add up to state.reward.
    assert set(terms) == {playground.metric_name(t) for t in reward.term_names}
    np.testing.assert_allclose(sum(terms.values()), ours, rtol=TOL, atol=TOL)
    # The rollout reaches both low and high rewards: a constant file would not pass.
    assert float(np.ptp(theirs)) > 0.1, (name, float(np.ptp(theirs)))


def test_reacher_radii_param_is_the_models() -> None:
    env = load_env("ReacherEasy")
    reward = rewardc.load(REWARDS / "ReacherEasy.reward")
    assert reward.params["radii"] == pytest.approx(float(env._radii), abs=1e-7)
