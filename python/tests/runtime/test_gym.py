"""`rewardc.wrap` on real Fetch environments: step reward, compute_reward, info, errors, env checkers."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import rewardc
from conftest import PAPER_REWARDS, REFERENCE, register_fetch
from rewardc.wrappers import INPUTS_INFO_KEY, RelabelError, RewardWrapper, SourceError

register_fetch()

ENVS = ("FetchReach-v4", "FetchPickAndPlace-v4")


def rollout(env: gym.Env, steps: int, seed: int = 0):
    """`steps` random transitions (resetting at episode ends) as (next_obs, reward, info) triples."""
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    out = []
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append((obs, reward, info))
        if terminated or truncated:
            obs, _ = env.reset()
    return out


def stack(transitions, key):
    return np.stack([t[0][key] for t in transitions])


@pytest.mark.parametrize("env_id", ENVS)
@pytest.mark.parametrize("name", PAPER_REWARDS)
def test_step_reward_matches_numpy_and_compute_reward(paper, env_id, name):
    env = rewardc.wrap(gym.make(env_id), paper[name])
    transitions = rollout(env, 120)
    grip = stack(transitions, "observation")[:, 0:3]
    achieved, goal = stack(transitions, "achieved_goal"), stack(transitions, "desired_goal")
    total, terms, success = REFERENCE[name](grip, achieved, goal)

    rewards = np.array([t[1] for t in transitions])
    assert all(type(t[1]) is float for t in transitions)
    np.testing.assert_array_equal(rewards, total)
    for term, values in terms.items():
        np.testing.assert_array_equal([t[2]["reward_terms"][term] for t in transitions], values)
    assert [t[2]["is_success"] for t in transitions] == success.astype(float).tolist()
    assert all(type(t[2]["is_success"]) is float for t in transitions)

    # compute_reward with the step infos gives back exactly the step reward, one by one and batched.
    infos = [t[2] for t in transitions]
    for obs, reward, info in transitions[:10]:
        assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward
    batched = env.compute_reward(achieved, goal, infos)
    assert batched.shape == (len(transitions),) and batched.dtype == np.float64
    np.testing.assert_array_equal(batched, total)

    # ... and for other goals, what step would have returned had the goal been that one.
    rng = np.random.default_rng(1)
    other = goal[rng.permutation(len(goal))]
    np.testing.assert_array_equal(env.compute_reward(achieved, other, infos), REFERENCE[name](grip, achieved, other)[0])
    np.testing.assert_array_equal(
        env.compute_reward(achieved, other, np.array(infos, dtype=object)), REFERENCE[name](grip, achieved, other)[0]
    )


def test_success_and_vanilla_agree_with_fetch(paper):
    """vanilla.reward is Gymnasium-Robotics' sparse reward: same rewards, same is_success."""
    env = rewardc.wrap(gym.make("FetchPickAndPlace-v4"), paper["vanilla"])
    transitions = rollout(env, 150, seed=3)
    for _obs, reward, info in transitions:
        assert reward == info["env_reward"]
    fetch = env.unwrapped
    rng = np.random.default_rng(0)
    lo, hi = np.array([1.0, 0.3, 0.35]), np.array([1.6, 1.2, 0.9])
    achieved = rng.uniform(lo, hi, size=(2000, 3))
    # Half the goals within a few cm of the achieved goal, so both outcomes occur often.
    goal = np.where(
        rng.random((2000, 1)) < 0.5, achieved + rng.normal(0, 0.03, (2000, 3)), rng.uniform(lo, hi, (2000, 3))
    )
    ours = env.compute_reward(achieved, goal, None)
    theirs = fetch.compute_reward(achieved, goal, None)
    np.testing.assert_array_equal(ours, theirs)
    assert 200 < np.count_nonzero(ours == 0) < 1800
    np.testing.assert_array_equal(
        fetch._is_success(achieved, goal),
        np.asarray(paper["vanilla"].evaluate(achieved=achieved, goal=goal).success, dtype=np.float32),
    )


def test_compute_reward_shapes(paper):
    env = rewardc.wrap(gym.make("FetchReach-v4"), paper["vanilla"])
    obs, _ = env.reset(seed=0)
    single = env.compute_reward(obs["achieved_goal"], obs["desired_goal"], {})
    assert isinstance(single, float)
    batch = env.compute_reward(
        obs["achieved_goal"][None].repeat(4, 0), obs["desired_goal"][None].repeat(4, 0), [{}] * 4
    )
    assert batch.shape == (4,)
    assert env.compute_reward(np.zeros((0, 3)), np.zeros((0, 3)), []).shape == (0,)
    with pytest.raises(ValueError, match="shape"):
        env.compute_reward(np.zeros((4, 3)), np.zeros((3, 3)), None)


def test_info_records_non_goal_inputs(paper):
    env = rewardc.wrap(gym.make("FetchReach-v4"), paper["axes_priority"])
    ((obs, _, info),) = rollout(env, 1)
    assert set(info[INPUTS_INFO_KEY]) == {"grip"}
    np.testing.assert_array_equal(info[INPUTS_INFO_KEY]["grip"], obs["observation"][0:3])
    assert "is_success" in info and "env_reward" in info
    vanilla = rewardc.wrap(gym.make("FetchReach-v4"), paper["vanilla"])
    ((_, _, info),) = rollout(vanilla, 1)
    assert INPUTS_INFO_KEY not in info


def test_compute_reward_without_inputs_raises(paper):
    """SB3's HerReplayBuffer passes empty infos: a reward reading the gripper must refuse, not guess."""
    env = rewardc.wrap(gym.make("FetchReach-v4"), paper["axes_priority"])
    ((obs, _, _),) = rollout(env, 1)
    for info in ([{}], [{"is_success": 0.0}], None):
        with pytest.raises(RelabelError, match=r"`grip`.*observation\[0:3\].*RewardHerReplayBuffer"):
            env.compute_reward(obs["achieved_goal"][None], obs["desired_goal"][None], info)


def test_action_inputs(rewardc_reward_with_action):
    env = rewardc.wrap(gym.make("FetchReach-v4"), rewardc_reward_with_action)
    env.reset(seed=0)
    action = np.array([0.5, -0.25, 1.0, 0.0], dtype=np.float32)
    obs, reward, *_, info = env.step(action)
    effort = -(0.25 + 0.0625 + 1.0)
    assert info["reward_terms"]["effort"] == effort
    np.testing.assert_array_equal(info[INPUTS_INFO_KEY]["act"], action[:3].astype(np.float64))
    assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward


@pytest.fixture
def rewardc_reward_with_action():
    return rewardc.loads(
        """
reward effortful
input act: vec3 from action[0:3]
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
success dist(achieved, goal) < 0.05
term sparse = if success then 0 else -1
term effort = -sum(act * act)
"""
    )


def test_wrap_time_errors():
    env = gym.make("FetchReach-v4")
    no_source = rewardc.loads("reward r\ninput goal: vec3\nterm t = -norm(goal)\n")
    with pytest.raises(SourceError, match=r"`goal`.*no `from` clause"):
        rewardc.wrap(env, no_source)
    too_far = rewardc.loads("reward r\ninput p: vec3 from observation[8:11]\nterm t = -norm(p)\n")
    with pytest.raises(SourceError, match=r"observation\[8:11\].*only 10 values"):
        rewardc.wrap(env, too_far)
    with_info = rewardc.loads("reward r\ninput f: scalar from info.contact_force\nterm t = -f\n")
    wrapped = rewardc.wrap(env, with_info)  # fine without HER ...
    with pytest.raises(RelabelError, match=r"info\.contact_force"):
        rewardc.wrap(env, with_info, her=True)  # ... not with it
    wrapped.reset(seed=0)
    with pytest.raises(SourceError, match=r"info\.contact_force"):
        wrapped.step(wrapped.action_space.sample())  # Fetch's info has no such key
    with pytest.raises(RelabelError, match=r"info\.contact_force"):
        wrapped.compute_reward(np.zeros(3), np.zeros(3), {"contact_force": 1.0})
    flat = gym.make("Pendulum-v1")
    goal_reward = rewardc.loads("reward r\ninput g: vec3 from desired_goal\nterm t = -norm(g)\n")
    with pytest.raises(SourceError, match="not goal-conditioned"):
        rewardc.wrap(flat, goal_reward)


def test_flat_observation_env():
    """`observation[A:B]` reads a flat Box observation too (Pendulum: cos, sin, velocity)."""
    reward = rewardc.loads("reward upright\ninput c: scalar from observation[0:1]\nterm up = c\n")
    env = rewardc.wrap(gym.make("Pendulum-v1"), reward)
    env.reset(seed=0)
    obs, r, *_ = env.step(env.action_space.sample())
    assert r == float(obs[0])


@pytest.mark.parametrize("env_id", ENVS)
def test_env_checkers(paper, env_id):
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # infinite Box bounds, "not the unwrapped env", GoalEnv detected
        for name in ("vanilla", "axes_priority"):
            env = rewardc.wrap(gym.make(env_id), paper[name])
            gym_check_env(env, skip_render_check=True)
            sb3_check_env(env, warn=True)
            gym_check_env(env.spec.make(), skip_render_check=True)  # the spec rebuilds the wrapper


def test_spec_rebuilds_wrapper(paper):
    env = rewardc.wrap(gym.make("FetchReach-v4"), paper["axes_priority"])
    again = env.spec.make()
    assert isinstance(again, RewardWrapper) and again.reward is paper["axes_priority"]
