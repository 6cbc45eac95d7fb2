"""Inputs read in the observation before the step (`prev.observation[A:B]`, `prev.achieved_goal`).

`rewardc.wrap` reads them from the observation it returned before the step,
`RewardHerReplayBuffer` from each stored transition's observation, for real
and relabeled samples alike. Every value here is checked against numpy on
the environment's own observations, in rewardc's operation order (`dist` is
`sqrt((x*x + y*y) + z*z)`), so the comparisons are exact.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.her import HerReplayBuffer

import rewardc
from conftest import _dist, register_fetch
from rewardc.her import RewardHerReplayBuffer
from rewardc.reward import Source
from rewardc.wrappers import RelabelError

register_fetch()

PROGRESS = """
reward progress
input grip_before: vec3 from prev.observation[0:3]
input grip: vec3 from observation[0:3]
input achieved_before: vec3 from prev.achieved_goal
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
term progress = dist(achieved_before, goal) - dist(achieved, goal)
term reach = -dist(grip_before, goal)
term moved = -dist(grip, grip_before)
"""


def expected(obs: dict[str, np.ndarray], next_obs: dict[str, np.ndarray], goal: np.ndarray) -> np.ndarray:
    """The reward of `obs --> next_obs` for `goal`, each with a leading batch axis."""
    progress = _dist(obs["achieved_goal"], goal) - _dist(next_obs["achieved_goal"], goal)
    reach = -_dist(obs["observation"][:, 0:3], goal)
    moved = -_dist(next_obs["observation"][:, 0:3], obs["observation"][:, 0:3])
    return (progress + reach) + moved


def test_the_inputs_say_they_are_read_before_the_step() -> None:
    reward = rewardc.loads(PROGRESS)
    sources = {i.name: i.source for i in reward.inputs}
    assert sources["grip_before"] == Source("observation", 0, 3, prev=True)
    assert str(sources["grip_before"]) == "prev.observation[0:3]"
    assert str(sources["achieved_before"]) == "prev.achieved_goal"
    assert sources["grip"] == Source("observation", 0, 3)
    assert all(i.previous_of is None for i in reward.inputs)


def test_the_wrapper_reads_the_observation_before_the_step() -> None:
    env = rewardc.wrap(gym.make("FetchPickAndPlace-v4"), rewardc.loads(PROGRESS))
    prev, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(120):  # across a reset: FetchPickAndPlace truncates after 50 steps
        obs, reward, _terminated, truncated, info = env.step(rng.uniform(-1, 1, size=4))
        batch = {k: np.asarray(v)[None] for k, v in prev.items()}, {k: np.asarray(v)[None] for k, v in obs.items()}
        assert reward == expected(*batch, obs["desired_goal"][None])[0]
        # The inputs compute_reward cannot get from the goals, for HER.
        stored = info[rewardc.wrappers.INPUTS_INFO_KEY]
        np.testing.assert_array_equal(stored["grip_before"], prev["observation"][0:3])
        np.testing.assert_array_equal(stored["achieved_before"], prev["achieved_goal"])
        prev = obs
        if truncated:
            prev, _ = env.reset()


def collect(buffer_class: type, steps: int = 300) -> SAC:
    venv = DummyVecEnv([lambda: rewardc.wrap(gym.make("FetchPickAndPlace-v4"), rewardc.loads(PROGRESS))])
    model = SAC(
        "MultiInputPolicy",
        venv,
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        learning_starts=10**9,
        buffer_size=4 * steps,
        seed=0,
        device="cpu",
    )
    model.learn(steps)
    return model


def test_her_relabels_with_the_observation_before_the_step() -> None:
    buffer = collect(RewardHerReplayBuffer).replay_buffer
    np.random.seed(3)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
    samples = buffer.sample(1024)
    obs = {k: v.cpu().numpy() for k, v in samples.observations.items()}
    next_obs = {k: v.cpu().numpy() for k, v in samples.next_observations.items()}
    rewards = samples.rewards.cpu().numpy()[:, 0]
    goal = next_obs["desired_goal"]
    np.testing.assert_array_equal(obs["desired_goal"], goal)
    np.testing.assert_array_equal(rewards, expected(obs, next_obs, goal).astype(np.float32))
    # The relabeled samples (after the real ones) really got other goals, and the `prev.` inputs
    # are not constant: a reward that read the next observation instead would differ.
    n_real = 1024 - int(buffer.her_ratio * 1024)
    stored_goals = {g.tobytes() for g in buffer.observations["desired_goal"][: buffer.pos, 0]}
    assert any(g.tobytes() not in stored_goals for g in goal[n_real:])
    assert not np.array_equal(obs["observation"][:, 0:3], next_obs["observation"][:, 0:3])


def test_plain_her_buffer_cannot_relabel_without_them() -> None:
    # SB3's own buffer calls compute_reward with empty infos: the inputs before the step are not
    # in the goals, so the wrapper refuses rather than compute a wrong reward.
    with pytest.raises(RelabelError, match="grip_before"):
        collect(HerReplayBuffer, steps=120).replay_buffer.sample(64)
