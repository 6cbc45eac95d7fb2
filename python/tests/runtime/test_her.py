"""HER correctness on real Fetch replay buffers.

The buffers are filled the way training fills them: an SB3 SAC model collects
random-action episodes through `learn()` (with `learning_starts` beyond the
run, so it never trains), which stores SB3's rescaled actions, the terminal
observations of finished episodes, and the timeouts. Then every reward in a
sampled batch, real or relabeled, is checked against an independent numpy
implementation evaluated on what the batch itself holds: the next
observation (gripper position `observation[0:3]`, achieved goal) and the
goal of the sample (relabeled or not).
"""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.her import HerReplayBuffer

import rewardc
from conftest import REFERENCE, register_fetch
from rewardc.her import RewardHerReplayBuffer
from rewardc.wrappers import RelabelError

register_fetch()

STEPS = 600  # 12 episodes of 50 steps per env
BATCH = 1024


def collect(
    reward, *, env_id="FetchPickAndPlace-v4", n_envs=1, buffer_class=RewardHerReplayBuffer, steps=STEPS, **buffer_kwargs
):
    """An SB3 model whose replay buffer holds `steps` random-action transitions per env."""
    venv = DummyVecEnv([lambda: rewardc.wrap(gym.make(env_id), reward)] * n_envs)
    model = SAC(
        "MultiInputPolicy",
        venv,
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future", **buffer_kwargs),
        learning_starts=10**9,
        buffer_size=4 * steps,
        seed=0,
        device="cpu",
    )
    model.learn(steps * n_envs)
    return model


def as_numpy(samples):
    obs = {k: v.cpu().numpy() for k, v in samples.observations.items()}
    next_obs = {k: v.cpu().numpy() for k, v in samples.next_observations.items()}
    return obs, next_obs, samples.rewards.cpu().numpy()[:, 0]


def check_batch(buffer, name, batch=BATCH):
    """Samples `batch` transitions and checks each reward against numpy; returns (obs, next_obs, rewards)."""
    np.random.seed(1)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
    obs, next_obs, rewards = as_numpy(buffer.sample(batch))
    goal = obs["desired_goal"]
    np.testing.assert_array_equal(goal, next_obs["desired_goal"])
    total, _, success = REFERENCE[name](next_obs["observation"][:, 0:3], next_obs["achieved_goal"], goal)
    assert rewards.dtype == np.float32
    np.testing.assert_array_equal(rewards, total.astype(np.float32))
    return obs, next_obs, rewards, success


def split(buffer, batch=BATCH):
    """SB3 puts the real samples first, then the relabeled ones."""
    return batch - int(buffer.her_ratio * batch)


def stored_rows(buffer, key, which="next_observations"):
    arrays = getattr(buffer, which)[key]
    n = buffer.buffer_size if buffer.full else buffer.pos
    return {row.tobytes() for row in arrays[:n].reshape(-1, arrays.shape[-1])}


@pytest.mark.parametrize("name", ["axes_priority", "manhattan", "vanilla"])
def test_every_sampled_reward_is_the_reward_of_the_sample(paper, name):
    model = collect(paper[name])
    buffer = model.replay_buffer
    assert isinstance(buffer, RewardHerReplayBuffer)
    obs, _next_obs, _rewards, success = check_batch(buffer, name)

    # The batch really mixes both kinds: real rows keep the episode's goal, relabeled rows get an
    # achieved goal of the same episode as their goal (so some of them succeed).
    n_real = split(buffer)
    desired, achieved = stored_rows(buffer, "desired_goal"), stored_rows(buffer, "achieved_goal")
    assert all(g.tobytes() in desired for g in obs["desired_goal"][:n_real])
    assert all(g.tobytes() in achieved for g in obs["desired_goal"][n_real:])
    assert success[n_real:].mean() > 0.2


def test_vanilla_matches_fetch_compute_reward(paper):
    model = collect(paper["vanilla"])
    np.random.seed(2)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
    obs, next_obs, rewards = as_numpy(model.replay_buffer.sample(BATCH))
    fetch = model.env.envs[0].unwrapped
    theirs = fetch.compute_reward(next_obs["achieved_goal"], obs["desired_goal"], None)
    np.testing.assert_array_equal(rewards, theirs)


def test_real_samples_equal_step_rewards(paper):
    """For samples that are not relabeled, the recomputed reward is the one `step` returned."""
    model = collect(paper["axes_priority"])
    buffer = model.replay_buffer
    idx = np.arange(buffer.pos)
    recomputed = buffer.compute_rewards(idx, np.zeros_like(idx), buffer.next_observations["desired_goal"][idx, 0])
    np.testing.assert_array_equal(recomputed, buffer.rewards[idx, 0])


def test_several_envs(paper):
    model = collect(paper["axes_priority"], n_envs=2, steps=300)
    assert model.replay_buffer.n_envs == 2
    check_batch(model.replay_buffer, "axes_priority")


def test_action_inputs_read_what_the_env_received():
    """`action[A:B]` reads the stored (rescaled) action mapped back exactly as SB3 maps it for the env."""
    reward = rewardc.loads(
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
    # check_inputs (on by default) compares, at every add(), the action rewardc.wrap saw with the
    # stored one mapped back: collecting at all proves they are equal.
    model = collect(reward, env_id="FetchReach-v4", steps=200)
    buffer = model.replay_buffer
    idx = np.arange(buffer.pos)
    recomputed = buffer.compute_rewards(idx, np.zeros_like(idx), buffer.next_observations["desired_goal"][idx, 0])
    np.testing.assert_array_equal(recomputed, buffer.rewards[idx, 0])


def test_plain_her_buffer_refuses_rewards_beyond_goals(paper):
    """SB3's own buffer hands compute_reward empty infos: a reward reading the gripper must raise."""
    model = collect(paper["axes_priority"], buffer_class=HerReplayBuffer, steps=150)
    with pytest.raises(RelabelError, match=r"`grip`.*RewardHerReplayBuffer"):
        model.replay_buffer.sample(64)


def test_plain_her_buffer_with_copied_infos_is_correct(paper):
    """With copy_info_dict=True, compute_reward finds the gripper position in the stored infos."""
    model = collect(paper["axes_priority"], buffer_class=HerReplayBuffer, steps=300, copy_info_dict=True)
    check_batch(model.replay_buffer, "axes_priority", batch=256)


def test_plain_her_buffer_with_goal_only_reward(paper):
    model = collect(paper["vanilla"], buffer_class=HerReplayBuffer, steps=300)
    check_batch(model.replay_buffer, "vanilla", batch=256)


def test_info_rewards_are_rejected_for_her():
    reward = rewardc.loads(
        """
reward touchy
input force: scalar from info.contact_force
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
term sparse = if dist(achieved, goal) < 0.05 then 0 else -1
term touch = -force
"""
    )
    env = gym.make("FetchReach-v4")
    with pytest.raises(RelabelError, match=r"`force` \(from info.contact_force\)"):
        RewardHerReplayBuffer(100, env.observation_space, env.action_space, reward=reward)
    with pytest.raises(RelabelError, match=r"info\.contact_force"):
        rewardc.wrap(env, reward, her=True)


def test_reward_is_required():
    env = gym.make("FetchReach-v4")
    venv = DummyVecEnv([lambda: gym.make("FetchReach-v4")])
    with pytest.raises(RelabelError, match=r"rewardc\.wrap"):
        RewardHerReplayBuffer(100, env.observation_space, env.action_space, env=venv)


def test_wrapper_between_changes_observation_is_caught(paper):
    """A wrapper outside rewardc.wrap that changes the observation would make stored and seen inputs differ."""

    class Shift(gym.ObservationWrapper):
        def observation(self, obs):
            return {**obs, "observation": obs["observation"] + 1.0}

    venv = DummyVecEnv([lambda: Shift(rewardc.wrap(gym.make("FetchReach-v4"), paper["axes_priority"]))])
    model = SAC(
        "MultiInputPolicy", venv, replay_buffer_class=RewardHerReplayBuffer, learning_starts=10**9, buffer_size=500
    )
    with pytest.raises(RelabelError, match=r"apply rewardc\.wrap last"):
        model.learn(10)


def test_save_and_load_replay_buffer(paper, tmp_path):
    model = collect(paper["axes_priority"], steps=520)  # ends mid-episode
    buffer = model.replay_buffer
    path = tmp_path / "buffer.pkl"
    model.save_replay_buffer(path)
    # Only the rows written are pickled, not the whole preallocated buffer (4 * 520 rows).
    preallocated = sum(a.nbytes for d in (buffer.observations, buffer.next_observations) for a in d.values())
    assert path.stat().st_size < 0.4 * preallocated

    fresh = SAC(
        "MultiInputPolicy",
        DummyVecEnv([lambda: rewardc.wrap(gym.make("FetchPickAndPlace-v4"), paper["axes_priority"])]),
        replay_buffer_class=RewardHerReplayBuffer,
        learning_starts=10**9,
        buffer_size=10,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "the last trajectory will be truncated": it ends mid-episode
        fresh.load_replay_buffer(path)
    loaded = fresh.replay_buffer
    assert type(loaded) is RewardHerReplayBuffer and loaded.env is fresh.env
    assert loaded.buffer_size == buffer.buffer_size and loaded.pos == buffer.pos
    for key in buffer.observations:
        np.testing.assert_array_equal(loaded.observations[key], buffer.observations[key])
        np.testing.assert_array_equal(loaded.next_observations[key], buffer.next_observations[key])
    for name in ("actions", "rewards", "ep_start"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(buffer, name))
    # SB3 closes the unfinished episode on load (a timeout at the last row), so it can be sampled.
    last = buffer.pos - 1
    np.testing.assert_array_equal(np.delete(loaded.timeouts, last, 0), np.delete(buffer.timeouts, last, 0))
    assert loaded.timeouts[last, 0] and loaded.dones[last, 0] and loaded.ep_length[last, 0] == 20
    assert buffer.ep_length[last, 0] == 0
    assert loaded.infos.shape == buffer.infos.shape
    assert loaded.reward.ir == buffer.reward.ir and loaded.reward.params == buffer.reward.params
    check_batch(loaded, "axes_priority")

    # A full buffer round-trips too.
    full = collect(paper["axes_priority"], steps=200)
    small = RewardHerReplayBuffer(
        150, full.observation_space, full.action_space, env=full.env, reward=paper["axes_priority"]
    )
    src = full.replay_buffer
    for b in range(200):
        small.add(
            {k: v[b] for k, v in src.observations.items()},
            {k: v[b] for k, v in src.next_observations.items()},
            src.actions[b],
            src.rewards[b],
            src.dones[b],
            [{}],
        )
    assert small.full
    again = pickle.loads(pickle.dumps(small))
    again.set_env(full.env)
    for key in small.observations:
        np.testing.assert_array_equal(again.next_observations[key], small.next_observations[key])
    np.testing.assert_array_equal(again.ep_length, small.ep_length)
    check_batch(again, "axes_priority", batch=256)


def test_params_follow_the_reward(paper):
    """A reward with overridden params recomputes with those params, also after pickling."""
    heavy = paper["axes_priority"].with_params(weights=(1.0, 1.0, 10.0))
    model = collect(heavy, steps=150)
    np.random.seed(3)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
    obs, next_obs, rewards = as_numpy(model.replay_buffer.sample(256))
    np.testing.assert_array_equal(
        rewards,
        REFERENCE["z_priority"](next_obs["observation"][:, 0:3], next_obs["achieved_goal"], obs["desired_goal"])[
            0
        ].astype(np.float32),
    )
    again = pickle.loads(pickle.dumps(model.replay_buffer))
    assert again.reward.params["weights"] == (1.0, 1.0, 10.0)


class CountingReward:
    """A reward that records the batch size of every call it gets (evaluate or evaluate_into)."""

    def __init__(self, reward):
        self._reward = reward
        self.rows: list[int] = []

    def __getattr__(self, name):
        return getattr(self._reward, name)

    def evaluate(self, /, **inputs):
        self.rows.append(len(next(iter(inputs.values()))))
        return self._reward.evaluate(**inputs)

    def evaluate_into(self, out, /, **inputs):
        self.rows.append(len(next(iter(inputs.values()))))
        return self._reward.evaluate_into(out, **inputs)


def test_a_sample_is_one_batched_reward_call(paper):
    """No per-sample Python: `sample` and `compute_rewards` evaluate the reward once, on every row.

    (Its speed is a benchmark's business: `python -m rewardc.bench.her`, not a timed test.)
    """
    model = collect(paper["axes_priority"], steps=300)
    buffer = model.replay_buffer
    counting = CountingReward(buffer.reward)
    buffer.reward = counting
    buffer.sample(256)
    assert counting.rows == [256]
    idx = np.random.default_rng(0).integers(0, buffer.pos, 256)
    goals = buffer.next_observations["achieved_goal"][idx, 0]
    buffer.compute_rewards(idx, np.zeros_like(idx), goals)
    assert counting.rows == [256, 256]


class StaleHerReplayBuffer(RewardHerReplayBuffer):
    """A broken buffer that keeps the step rewards for relabeled samples: what the checks must catch."""

    def _get_virtual_samples(self, batch_indices, env_indices, env=None):
        samples = super()._get_virtual_samples(batch_indices, env_indices, env)
        stale = self.rewards[batch_indices, env_indices].reshape(-1, 1)
        return samples._replace(rewards=self.to_torch(stale))


def test_the_check_catches_stale_rewards(paper):
    """Negative control: check_batch fails on a buffer that does not recompute relabeled rewards."""
    model = collect(paper["axes_priority"], buffer_class=StaleHerReplayBuffer, steps=300)
    with pytest.raises(AssertionError):
        check_batch(model.replay_buffer, "axes_priority")


SHAPED = """
reward shaped
input grip: vec3 from observation[0:3]
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
param gamma = 0.95
success dist(achieved, goal) < 0.05
term sparse = if success then 0 else -1
shaping closer = -dist(grip, goal) - dist(achieved, goal)
"""


def test_shaping_reads_the_previous_state():
    """A `shaping` potential's `prev.NAME` inputs come from the observation before the action."""
    reward = rewardc.loads(SHAPED)  # a compile error fails the test: `shaping` is part of the language
    assert {i.name for i in reward.inputs} >= {"prev.grip", "prev.achieved"}
    env = rewardc.wrap(gym.make("FetchPickAndPlace-v4"), reward)
    prev, _ = env.reset(seed=0)

    def dist(a, b):
        return float(np.linalg.norm(a - b))

    def phi(o):
        return -dist(o["observation"][0:3], o["desired_goal"]) - dist(o["achieved_goal"], o["desired_goal"])

    for _ in range(60):
        obs, _r, _terminated, truncated, info = env.step(env.action_space.sample())
        assert info["reward_terms"]["closer"] == pytest.approx(0.95 * phi(obs) - phi(prev), abs=1e-12)
        prev = obs
        if truncated:
            prev, _ = env.reset()
    model = collect(reward, steps=300)
    buffer = model.replay_buffer
    idx = np.arange(buffer.pos)
    recomputed = buffer.compute_rewards(idx, np.zeros_like(idx), buffer.next_observations["desired_goal"][idx, 0])
    np.testing.assert_array_equal(recomputed, buffer.rewards[idx, 0])
