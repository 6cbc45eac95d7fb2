"""`rewardc.wrap` on a Gymnasium MuJoCo env, with a reward that reads MuJoCo state by name.

`rewards/gymnasium/InvertedDoublePendulum-v5.reward` reads the tip site's position and the two
hinges' velocities (`site_xpos.tip`, `qvel.hinge`, `qvel.hinge2`), which the observation does not
hold; the wrapper resolves the names against `env.unwrapped.model` when it is built and reads
`env.unwrapped.data` after each step. The same file is bound to an MJX Data of the same model in
`python/playground_tests/test_mujoco_sources.py`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import rewardc
from conftest import REPO
from rewardc.binding import INPUTS_INFO_KEY

ENV_ID = "InvertedDoublePendulum-v5"
FILE = REPO / "rewards" / "gymnasium" / f"{ENV_ID}.reward"
# The env's info key of each term.
COMPONENTS = {
    "survive": "reward_survive",
    "distance_penalty": "distance_penalty",
    "velocity_penalty": "velocity_penalty",
}


def actions(env: gym.Env[Any, Any], rng: np.random.Generator) -> np.ndarray:
    """Uniform over the action space and half its range beyond either bound (the env clips nothing)."""
    space = env.action_space
    assert isinstance(space, gym.spaces.Box)
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    pad = (high - low) / 2
    return rng.uniform(low - pad, high + pad)


def test_wrap_reads_named_state_and_equals_the_envs_reward() -> None:
    reward = rewardc.load(FILE)
    env = rewardc.wrap(gym.make(ENV_ID), reward)
    assert env.binding.mujoco is not None and env.binding.mujoco.names == ("tip", "v1", "v2")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    survived = set()
    for t in range(1_500):
        _, r, terminated, truncated, info = env.step(actions(env, rng))
        data = env.unwrapped.data  # type: ignore[attr-defined]
        # Read after the step, by name: the tip is site 0, the hinges are qvel[1] and qvel[2].
        seen = info[INPUTS_INFO_KEY]
        np.testing.assert_array_equal(seen["tip"], data.site_xpos[0])
        assert (seen["v1"], seen["v2"]) == (data.qvel[1], data.qvel[2])
        # The env's own reward and each of its components, to the bit.
        assert r == info["env_reward"], t
        for term, key in COMPONENTS.items():
            assert info["reward_terms"][term] == info[key], (t, term)
        survived.add(info["reward_terms"]["survive"])
        if terminated or truncated:
            env.reset(seed=t)
    assert survived == {0.0, 10.0}, "the rollout never terminated: the test would not tell the branches apart"


def test_sub_environments_of_a_vector_env_are_wrapped_one_by_one() -> None:
    reward = rewardc.load(FILE)
    envs = gym.vector.SyncVectorEnv([lambda: rewardc.wrap(gym.make(ENV_ID), reward) for _ in range(3)])
    envs.reset(seed=1)
    for _ in range(50):
        _, r, _, _, info = envs.step(envs.action_space.sample())
        live = info["_env_reward"]
        np.testing.assert_array_equal(r[live], info["env_reward"][live])
    envs.close()


def test_an_unknown_name_names_the_models_nearest() -> None:
    reward = rewardc.loads("reward r\ninput a: scalar from qvel.hinge3\nterm t = a\n")
    with pytest.raises(rewardc.SourceError, match=r"no joint `hinge3`; nearest: `hinge`, `hinge2`"):
        rewardc.wrap(gym.make(ENV_ID), reward)
    reward = rewardc.loads("reward r\ninput a: vec3 from site_xpos.tap\nterm t = a.x\n")
    with pytest.raises(rewardc.SourceError, match=r"no site `tap`; nearest: `tip`"):
        rewardc.wrap(gym.make(ENV_ID), reward)


def test_a_width_other_than_the_declared_type_is_an_error_at_wrap() -> None:
    reward = rewardc.loads("reward r\ninput a: vec2 from qpos.hinge\nterm t = a.x\n")
    with pytest.raises(rewardc.SourceError, match=r"which has 1 values, but input `a` is vec2"):
        rewardc.wrap(gym.make(ENV_ID), reward)


def test_an_env_without_a_mujoco_model_is_an_error_at_wrap() -> None:
    reward = rewardc.load(FILE)
    with pytest.raises(
        rewardc.SourceError, match=r"reads `site_xpos.tip`, MuJoCo state, but this environment has no MuJoCo model"
    ):
        rewardc.wrap(gym.make("Pendulum-v1"), reward)
    # A vector env's wrapper sees only the batched observations.
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(ENV_ID)] * 2)
    with pytest.raises(rewardc.SourceError, match=r"wrap each sub-environment of a vector env instead"):
        rewardc.wrap(envs, reward)
    envs.close()
