"""Each rewards/playground/ENV.reward equals its env's own reward function on CPU MuJoCo states.

The cheap counterpart of test_playground_rewards.py, for all eight envs in ``make test``: no MJX
physics is compiled. The env's own ``reset`` runs eagerly with its physics (``mjx.forward`` and
Playground's ``mjx_env.step``) done by CPU MuJoCo; its state is moved to where the reward varies
(the rollout test's ``START``) and stepped by ``mujoco.mj_step`` under uniform random actions, the
action as ``ctrl`` for the env's ``n_substeps``, as the env's step applies it. Each step's state
becomes an ``mjx.Data`` of the env's impl (``mjx.put_data``: float32, as the env's own states), and
on that batch two functions are jitted, neither of which steps physics: the env's ``_get_reward``
(what its ``step`` calls, with the info its reset made), vmapped, and the ``.reward``'s terms and
total from ``RewardWrapper.inputs`` (what ``with_reward``'s step reads) through
``rewardc.jax.compile``. Besides the total spanning more than 0.1, each factor the env's reward
writes into its metrics must take more than one value over the states."""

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
from .test_playground_rewards import ENVS, START, TOL, Start, _joint_dof, _joint_qpos, _uniform, load_env

#: Resets and steps per env: 64 states. Each put_data costs about 25 ms of CPU, each env's first
#: eager reset a second or two (its small ops compile one by one).
N_ENVS, STEPS = 8, 8


def _hop_tilted(env: Any, key: jax.Array, d: Any) -> Any:
    # The standing pose tilted by 0.7 to 1.1 rad about rooty (a torso-to-foot height of 0.77 to
    # 0.48, across the 0.6 bound of `standing`), moving forward at 0 to 3 m/s.
    k1, k2 = jax.random.split(key)
    qpos = (d.qpos * 0).at[_joint_qpos(env, "rooty")].set(_uniform(k1, 0.7, 1.1))
    return d.replace(qpos=qpos, qvel=d.qvel.at[_joint_dof(env, "rootx")].set(_uniform(k2, 0.0, 3.0)))


#: Where every other reset of an env is moved instead of START. HopperHop's START stands the
#: hopper up, where its sparse `standing` factor is 1 at every state.
OTHER_START: dict[str, Start] = {"HopperHop": _hop_tilted}


@contextmanager
def cpu_physics(env: Any) -> Iterator[None]:
    """The env's ``mjx.forward`` and ``mjx_env.step`` done by CPU MuJoCo, for an eager ``reset``."""
    m = env.mj_model

    def forward(model: mjx.Model, d: mjx.Data) -> mjx.Data:
        assert model is env.mjx_model
        md = mjx.get_data(m, d)
        mujoco.mj_forward(m, md)
        return mjx.put_data(m, md, impl=d.impl)

    def step(model: mjx.Model, d: mjx.Data, action: jax.Array, n_substeps: int = 1) -> mjx.Data:
        assert model is env.mjx_model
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
    reached each, and the info of the reset each started from, one per state."""
    m = env.mj_model
    rng = np.random.default_rng(seed)
    datas, actions, infos = [], [], []
    for i, key in enumerate(jax.random.split(jax.random.PRNGKey(seed), N_ENVS)):
        k0, k1 = jax.random.split(key)
        with cpu_physics(env):
            state = env.reset(k0)
        start = OTHER_START[name] if i % 2 and name in OTHER_START else START.get(name)
        d = start(env, k1, state.data) if start is not None else state.data
        md = mjx.get_data(m, d)
        for _ in range(STEPS):
            action = rng.uniform(-1.0, 1.0, env.action_size).astype(np.float32)
            md.ctrl[:] = action
            for _ in range(env.n_substeps):
                mujoco.mj_step(m, md)
            datas.append(mjx.put_data(m, md, impl=env.mjx_model.impl))
            actions.append(action)
            infos.append(state.info)
    return jax.tree.map(_stack, *datas), np.stack(actions), jax.tree.map(_stack, *infos)


@pytest.mark.parametrize("name", ENVS)
def test_reward_file_matches_the_env_reward_function(name: str) -> None:
    env = load_env(name)
    # The env's step computes its reward by `_get_reward` (bound per task in its __init__, e.g.
    # hopper's `_hop_reward`): the function compared here.
    assert "self._get_reward(data, action, state.info, state.metrics)" in inspect.getsource(type(env).step)
    reward = rewardc.load(REWARDS / f"{name}.reward")
    wrapped = playground.with_reward(env, reward)
    data, actions, infos = cpu_states(env, name, seed=len(name))
    assert data.impl == env.mjx_model.impl == mjx.Impl.JAX
    assert data.qpos.shape == (N_ENVS * STEPS, env.mj_model.nq) and data.qpos.dtype == np.float32

    def env_reward(d: mjx.Data, action: jax.Array, info: dict[str, Any]) -> tuple[jax.Array, dict[str, jax.Array]]:
        factors: dict[str, jax.Array] = {}  # what the reward writes into the step's metrics
        return env._get_reward(d, action, info, factors), factors

    theirs, factors = jax.jit(jax.vmap(env_reward))(data, actions, infos)
    theirs = np.asarray(theirs)
    f = rjax.compile(reward)

    def file_reward(d: mjx.Data, action: jax.Array) -> Any:
        # No shipped file reads the observation, the info or the state before the step (`prev.`):
        # a file that did would fail here (obs=None, info={}), not pass.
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
    # Each factor the env's reward reports (cartpole's four, walker's and hopper's) takes more
    # than one value, so the file's version of each is compared: a sparse factor that was 1 at
    # every state would let a file with a wrong bound, or without the factor, pass.
    for k, v in factors.items():
        assert float(np.ptp(np.asarray(v))) > 0, (name, k)
