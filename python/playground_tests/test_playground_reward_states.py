"""Each rewards/playground/ENV.reward equals its env's own reward function on CPU MuJoCo states.

The cheap counterpart of test_playground_rewards.py, for all eight envs in ``make test``: no MJX
physics is compiled. The env's own ``reset`` runs eagerly with its physics (``mjx.forward`` and
Playground's ``mjx_env.step``) done by CPU MuJoCo; its state is moved to where the reward varies
(the rollout test's ``START``) and stepped by ``mujoco.mj_step`` under uniform random actions, the
action as ``ctrl`` for the env's ``n_substeps``, as the env's step applies it. Each step's state
becomes an ``mjx.Data`` of the env's impl (``mjx.put_data``: float32, as the env's own states), and
on that batch two functions are jitted, neither of which steps physics: the env's ``_get_reward``
(what its ``step`` calls, with the info and metrics its reset made), vmapped, and the ``.reward``'s
terms and total from ``RewardWrapper.inputs`` (what ``with_reward``'s step reads) through
``rewardc.jax.compile``.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import jax
import mujoco
import numpy as np
import pytest
from mujoco import mjx
from mujoco_playground import State
from mujoco_playground._src import mjx_env

import rewardc
from rewardc import jax as rjax
from rewardc import playground

from .conftest import REWARDS
from .test_playground_rewards import ENVS, START, TOL, load_env

#: Resets and steps per env: 64 states. Each put_data costs about 25 ms of CPU, each env's first
#: eager reset a second or two (its small ops compile one by one).
N_ENVS, STEPS = 8, 8


@contextmanager
def cpu_physics(env: Any) -> Iterator[None]:
    """The env's ``mjx.forward`` and ``mjx_env.step`` done by CPU MuJoCo, for an eager ``reset``."""
    m = env.mj_model

    def forward(model: mjx.Model, d: mjx.Data) -> mjx.Data:
        md = mjx.get_data(m, d)
        mujoco.mj_forward(m, md)
        return mjx.put_data(m, md, impl=d.impl)

    def step(model: mjx.Model, d: mjx.Data, action: jax.Array, n_substeps: int = 1) -> mjx.Data:
        md = mjx.get_data(m, d)
        md.ctrl[:] = np.asarray(action)
        for _ in range(n_substeps):
            mujoco.mj_step(m, md)
        return mjx.put_data(m, md, impl=d.impl)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(mjx, "forward", forward)
        patch.setattr(mjx_env, "step", step)
        yield


def _stack(*leaves: Any) -> np.ndarray:
    return np.stack([np.asarray(x) for x in leaves])


def cpu_states(env: Any, name: str, seed: int) -> tuple[mjx.Data, np.ndarray, Any]:
    """N_ENVS x STEPS states of CPU MuJoCo as one mjx.Data batch, the action of the step that
    reached each, and the info and metrics of the reset each started from, one per state."""
    m = env.mj_model
    rng = np.random.default_rng(seed)
    datas, actions, resets = [], [], []
    for key in jax.random.split(jax.random.PRNGKey(seed), N_ENVS):
        k0, k1 = jax.random.split(key)
        with cpu_physics(env):
            state = env.reset(k0)
        d = START[name](env, k1, state.data) if name in START else state.data
        md = mjx.get_data(m, d)
        for _ in range(STEPS):
            action = rng.uniform(-1.0, 1.0, env.action_size).astype(np.float32)
            md.ctrl[:] = action
            for _ in range(env.n_substeps):
                mujoco.mj_step(m, md)
            datas.append(mjx.put_data(m, md, impl=env.mjx_model.impl))
            actions.append(action)
            resets.append((state.info, state.metrics))
    return jax.tree.map(_stack, *datas), np.stack(actions), jax.tree.map(_stack, *resets)


@pytest.mark.parametrize("name", ENVS)
def test_reward_file_matches_the_env_reward_function(name: str) -> None:
    env = load_env(name)
    # The env's step computes its reward by `_get_reward` (bound per task in its __init__, e.g.
    # hopper's `_hop_reward`): the function compared here.
    assert "self._get_reward(data, action, state.info, state.metrics)" in inspect.getsource(type(env).step)
    reward = rewardc.load(REWARDS / f"{name}.reward")
    wrapped = playground.with_reward(env, reward)
    data, actions, reset = cpu_states(env, name, seed=len(name))
    assert data.impl == env.mjx_model.impl == mjx.Impl.JAX
    assert data.qpos.shape == (N_ENVS * STEPS, env.mj_model.nq) and data.qpos.dtype == np.float32

    def env_reward(d: mjx.Data, action: jax.Array, reset: tuple[dict[str, Any], dict[str, Any]]) -> jax.Array:
        info, metrics = reset
        return env._get_reward(d, action, info, dict(metrics))

    theirs = np.asarray(jax.jit(jax.vmap(env_reward))(data, actions, reset))
    f = rjax.compile(reward)

    def file_reward(d: mjx.Data, action: jax.Array) -> Any:
        # No shipped file reads the observation or the state before the step (`prev.`): a file
        # that did would fail here on obs=None, not pass.
        new = State(data=d, obs=None, reward=None, done=None, metrics={}, info={})
        return f(wrapped.inputs(new, new, action))

    out = jax.jit(file_reward)(data, actions)
    ours = np.asarray(out.total)
    assert theirs.shape == ours.shape == (N_ENVS * STEPS,)
    assert theirs.dtype == ours.dtype == np.float32
    np.testing.assert_allclose(ours, theirs, rtol=TOL, atol=TOL)
    assert set(out.terms) == set(reward.term_names)
    np.testing.assert_allclose(sum(np.asarray(v) for v in out.terms.values()), ours, rtol=TOL, atol=TOL)
    # The states reach both low and high rewards: a constant file would not pass.
    assert float(np.ptp(theirs)) > 0.1, (name, float(np.ptp(theirs)))
