"""One `.reward` that reads MuJoCo state by name, bound to both simulators: a Gymnasium MuJoCo
env's ``MjData`` (CPU, the interpreter) and an ``mjx.Data`` of the same model (the JAX backend,
jitted and vmapped)."""

from __future__ import annotations

import pathlib

import gymnasium as gym
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

import rewardc
from rewardc import jax as rjax
from rewardc import mujoco as rmujoco

from .conftest import ROOT

FILE = pathlib.Path(__file__).with_name("inverted_pendulum_named.reward")
DOUBLE = ROOT / "rewards" / "gymnasium" / "InvertedDoublePendulum-v5.reward"


def test_gymnasium_env_reward_from_named_state() -> None:
    reward = rewardc.load(FILE)
    env = gym.make("InvertedPendulum-v5")
    bound = rmujoco.bind(reward, env.unwrapped.model)
    assert bound.names == ("angle", "qpos", "qvel")
    env.reset(seed=0)
    seen = set()
    for t in range(300):
        _, r, terminated, truncated, _ = env.step(env.action_space.sample())
        values = bound.read(env.unwrapped.data)
        assert values["angle"] == env.unwrapped.data.qpos[1]
        ev = reward.evaluate(**values)
        assert float(ev.total[0]) == r, t
        seen.add(r)
        if terminated or truncated:
            env.reset(seed=t)
    assert seen == {0, 1}, "the rollout never terminated: the test would not tell 0 from 1"


@pytest.mark.extended  # 50 s of compiling; the shipped file's test below binds mjx.Data in jit and vmap too
def test_mjx_data_reward_from_named_state_in_jit() -> None:
    reward = rewardc.load(FILE)
    model = gym.make("InvertedPendulum-v5").unwrapped.model
    bound = rmujoco.bind(reward, model)
    f = rjax.compile(reward)
    mx = mjx.put_model(model, impl="jax")

    def run(qpos0: jax.Array) -> tuple[jax.Array, jax.Array]:
        d = mjx.make_data(mx).replace(qpos=qpos0)

        def body(d: mjx.Data, _: None) -> tuple[mjx.Data, tuple[jax.Array, jax.Array]]:
            d = mjx.step(mx, d.replace(ctrl=jnp.ones(mx.nu)))
            return d, (f(bound.read(d)).total, d.qpos[1])

        _, ys = jax.lax.scan(body, d, None, length=100)
        return ys

    qpos0 = jnp.array([[0.0, 0.05], [0.0, -0.1], [0.0, 0.19]])
    totals, angles = jax.jit(jax.vmap(run))(qpos0)
    expected = (np.abs(np.asarray(angles)) <= 0.2).astype(np.float32)
    np.testing.assert_array_equal(np.asarray(totals), expected)
    assert 0 < expected.mean() < 1, "the pole must both stay up and fall in these rollouts"
    # The reads keep the batch axis and the element's width.
    d = jax.jit(jax.vmap(lambda q: mjx.make_data(mx).replace(qpos=q)))(qpos0)
    values = bound.read(d)
    assert values["angle"].shape == (3,) and values["qpos"].shape == (3, 2)
    np.testing.assert_array_equal(np.asarray(values["angle"]), np.asarray(qpos0[:, 1]))


def test_a_shipped_file_binds_to_rewardc_wrap_and_to_mjx_data() -> None:
    # InvertedDoublePendulum-v5's reward from `site_xpos.tip`, `qvel.hinge`, `qvel.hinge2`:
    # through rewardc.wrap on the Gymnasium env (the interpreter, float64, equal to the env's
    # reward; python/tests/runtime/test_mujoco_wrap.py holds it to the bit), then the same file
    # on the env's states in an mjx.Data (the JAX backend, float32, jitted and vmapped).
    reward = rewardc.load(DOUBLE)
    env = rewardc.wrap(gym.make("InvertedDoublePendulum-v5"), reward)
    model, data = env.unwrapped.model, env.unwrapped.data  # type: ignore[attr-defined]
    env.reset(seed=0)
    site_xpos, qvel, theirs = [], [], []
    for t in range(200):
        _, r, terminated, truncated, info = env.step(env.action_space.sample())
        assert r == info["env_reward"], t
        site_xpos.append(data.site_xpos.copy())
        qvel.append(data.qvel.copy())
        theirs.append(r)
        if terminated or truncated:
            env.reset(seed=t)
    bound = rmujoco.bind(reward, model)
    f = rjax.compile(reward)
    d0 = mjx.put_data(model, data, impl="jax")

    def at(xpos: jax.Array, v: jax.Array) -> jax.Array:
        return f(bound.read(d0.replace(site_xpos=xpos, qvel=v))).total

    ours = np.asarray(jax.jit(jax.vmap(at))(jnp.asarray(np.stack(site_xpos)), jnp.asarray(np.stack(qvel))))
    assert ours.shape == (200,) and ours.dtype == np.float32
    # Both branches of `survive`: a terminating step pays no 10, and its penalty is at least 1.
    assert min(theirs) < 0 and max(theirs) > 5
    # float32: the state is rounded to float32 before the reward is computed from it.
    np.testing.assert_allclose(ours, np.asarray(theirs), rtol=2e-6, atol=2e-6)


def test_body_rows_read_from_both_data_layouts() -> None:
    # mjData keeps xmat as (nbody, 9), mjx.Data as (nbody, 3, 3): both read as one vec9.
    xml = """<mujoco><worldbody><body name="arm" pos="0.1 0.2 0.3" euler="0 0 30">
      <joint name="j" type="hinge"/><geom size=".1" mass="1"/><site name="tip" pos="0 0 .5"/></body>
      </worldbody><sensor><framepos name="tip_pos" objtype="site" objname="tip"/></sensor></mujoco>"""
    reward = rewardc.loads(
        "reward rows\ninput m: vec9 from xmat.arm\ninput p: vec3 from site_xpos.tip\n"
        "input s: vec3 from sensor.tip_pos\ninput q: vec4 from xquat.arm\nterm t = m[1] + p.z + s.z + q.x\n"
    )
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    data.qpos[0] = 0.4
    mujoco.mj_forward(model, data)
    bound = rmujoco.bind(reward, model)
    cpu = bound.read(data)
    np.testing.assert_array_equal(cpu["m"], data.xmat[1])
    np.testing.assert_array_equal(cpu["p"], data.site_xpos[0])
    np.testing.assert_array_equal(cpu["s"], data.sensordata[0:3])
    np.testing.assert_array_equal(cpu["q"], data.xquat[1])
    mx = mjx.put_model(model, impl="jax")
    # Jitted: run eagerly, mjx.forward dispatches op by op (25 s here, against 6 s jitted).
    d = jax.jit(lambda q: mjx.forward(mx, mjx.make_data(mx).replace(qpos=q)))(jnp.array([0.4]))
    gpu = bound.read(d)
    for k in cpu:
        np.testing.assert_allclose(np.asarray(gpu[k]), cpu[k], rtol=1e-5, atol=1e-6)


def test_an_unknown_name_names_the_nearest() -> None:
    reward = rewardc.loads("reward r\ninput a: scalar from qpos.hinj\nterm t = a\n")
    model = gym.make("InvertedPendulum-v5").unwrapped.model
    with pytest.raises(rmujoco.MujocoSourceError, match="no joint `hinj`; nearest: `hinge`"):
        rmujoco.bind(reward, model)


def test_a_width_other_than_the_declared_type_is_an_error_at_bind() -> None:
    reward = rewardc.loads("reward r\ninput a: vec3 from qpos.hinge\nterm t = a.x\n")
    model = gym.make("InvertedPendulum-v5").unwrapped.model
    with pytest.raises(rmujoco.MujocoSourceError, match="has 1 values, but input `a` is vec3"):
        rmujoco.bind(reward, model)
