"""`RewardHerReplayBuffer.sample` gives exactly SB3's batches.

Its own sampling path (one gather per key, cached valid rows) must draw the
same transitions and goals from numpy's global generator as SB3's
`HerReplayBuffer.sample`, and return the same tensors. The reference is SB3's
buffer with `copy_info_dict=True` on the wrapped environment: its relabeled
rewards come from `env.compute_reward` on the stored infos, which is correct
for rewards that read beyond the goals, so every tensor, rewards included,
must be equal to the bit.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import rewardc
from conftest import register_fetch
from rewardc.bench.her import collect, copy_contents
from rewardc.her import RewardHerReplayBuffer
from test_her import SHAPED

register_fetch()


def filled(reward, *, env_id, n_envs, steps, buffer_size, strategy="future", subprocesses=False):
    """SB3's info-route buffer from a real run, and a RewardHerReplayBuffer holding the same contents."""
    theirs = collect(
        reward,
        env_id=env_id,
        n_envs=n_envs,
        steps=steps,
        buffer_size=buffer_size,
        goal_selection_strategy=strategy,
        subprocesses=subprocesses,
    )
    ours = RewardHerReplayBuffer(
        buffer_size,
        theirs.observation_space,
        theirs.action_space,
        theirs.env,
        device="cpu",
        n_envs=n_envs,
        reward=reward,
        goal_selection_strategy=strategy,
    )
    copy_contents(theirs, ours)
    return theirs, ours


def assert_same(a, b):
    assert a.observations.keys() == b.observations.keys()
    for key in a.observations:
        for x, y in ((a.observations[key], b.observations[key]), (a.next_observations[key], b.next_observations[key])):
            assert x.dtype == y.dtype and x.shape == y.shape, key
            assert th.equal(x, y), key
    for name in ("actions", "dones", "rewards"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert th.equal(x, y), name


def sample_both(theirs, ours, batch, seed, env=None):
    np.random.seed(seed)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
    a = theirs.sample(batch, env)
    after_theirs = np.random.get_state()[1].copy()  # noqa: NPY002
    np.random.seed(seed)  # noqa: NPY002
    b = ours.sample(batch, env)
    # Both consumed the generator alike, so later draws (the next batch, the policy) are unchanged.
    np.testing.assert_array_equal(np.random.get_state()[1], after_theirs)  # noqa: NPY002
    return a, b


@pytest.fixture(scope="module")
def two_envs_wrapped(paper):
    """Two envs, a buffer that has wrapped around (700 rows per env into 500)."""
    return filled(paper["axes_priority"], env_id="FetchPickAndPlace-v4", n_envs=2, steps=700, buffer_size=500)


@pytest.mark.parametrize("batch", [1, 5, 256, 2048])
def test_same_batches_as_sb3_with_copied_infos(two_envs_wrapped, batch):
    theirs, ours = two_envs_wrapped
    assert theirs.full
    for seed in range(3):
        a, b = sample_both(theirs, ours, batch, seed)
        assert_same(a, b)


def test_batches_are_fresh_tensors(two_envs_wrapped):
    """A batch is not overwritten by the next one (no buffer reuse leaks into returned tensors)."""
    _, ours = two_envs_wrapped
    np.random.seed(0)  # noqa: NPY002
    first = ours.sample(256)
    kept = {k: v.clone() for k, v in first.observations.items()}
    kept_rewards = first.rewards.clone()
    ours.sample(256)
    for key, value in kept.items():
        assert th.equal(first.observations[key], value)
    assert th.equal(first.rewards, kept_rewards)
    assert first.observations["desired_goal"].data_ptr() != first.next_observations["desired_goal"].data_ptr()


def test_subprocess_envs(paper):
    theirs, ours = filled(
        paper["axes_priority"], env_id="FetchReach-v4", n_envs=2, steps=200, buffer_size=300, subprocesses=True
    )
    try:
        a, b = sample_both(theirs, ours, 1024, 5)
        assert_same(a, b)
    finally:
        theirs.env.close()


@pytest.mark.parametrize("strategy", ["final", "episode"])
def test_other_goal_strategies(paper, strategy):
    theirs, ours = filled(
        paper["axes_priority"], env_id="FetchReach-v4", n_envs=1, steps=300, buffer_size=1000, strategy=strategy
    )
    a, b = sample_both(theirs, ours, 512, 7)
    assert_same(a, b)


def test_shaping_reward_and_vec_normalize():
    """A reward reading the previous observation, sampled through VecNormalize (obs and reward normalized)."""
    reward = rewardc.loads(SHAPED)
    theirs, ours = filled(reward, env_id="FetchPickAndPlace-v4", n_envs=1, steps=300, buffer_size=1000)
    a, b = sample_both(theirs, ours, 512, 3)
    assert_same(a, b)
    norm = VecNormalize(DummyVecEnv([lambda: rewardc.wrap(gym.make("FetchPickAndPlace-v4"), reward)]), gamma=0.9)
    for key, rms in norm.obs_rms.items():
        rms.update(theirs.observations[key][:300, 0])
    norm.ret_rms.update(np.linspace(-20.0, 0.0, 50))
    a, b = sample_both(theirs, ours, 512, 4, env=norm)
    assert_same(a, b)
    assert a.observations["observation"].dtype == th.float32  # really normalized


def test_hook_path_gives_the_same_batches(two_envs_wrapped):
    """A subclass that overrides a per-part hook goes through SB3's sample, with the same result."""

    class Hooked(RewardHerReplayBuffer):
        def _get_real_samples(self, batch_indices, env_indices, env=None):
            return super()._get_real_samples(batch_indices, env_indices, env)

    _, ours = two_envs_wrapped
    hooked = Hooked.__new__(Hooked)
    hooked.__setstate__(ours.__getstate__())
    hooked.env = ours.env
    for batch in (5, 1024):
        a, b = sample_both(ours, hooked, batch, 11)
        assert_same(a, b)


def test_valid_rows_follow_new_episodes(paper):
    """The cached valid rows are recomputed when add() ends an episode or overwrites one."""
    theirs, ours = filled(paper["axes_priority"], env_id="FetchReach-v4", n_envs=1, steps=120, buffer_size=130)
    np.random.seed(0)  # noqa: NPY002
    ours.sample(8)
    before = ours._valid_rows.copy()
    for b in range(theirs.pos - 50, theirs.pos):  # replay one more episode: wraps, overwrites the first
        obs = {k: v[b].copy() for k, v in theirs.observations.items()}
        next_obs = {k: v[b].copy() for k, v in theirs.next_observations.items()}
        step = (theirs.actions[b].copy(), theirs.rewards[b].copy(), theirs.dones[b].copy(), list(theirs.infos[b]))
        ours.add(obs, next_obs, *step)
        theirs.add(obs, next_obs, *step)
        a, c = sample_both(theirs, ours, 64, b)
        assert_same(a, c)
    assert not np.array_equal(ours._valid_rows, before)


def test_empty_buffer_message(paper):
    env = gym.make("FetchReach-v4")
    buffer = RewardHerReplayBuffer(100, env.observation_space, env.action_space, reward=paper["axes_priority"])
    with pytest.raises(RuntimeError, match="before the end of the first episode"):
        buffer.sample(4)


class EvaluateOnly:
    """A reward with only `RewardLike`'s `evaluate` (no `evaluate_into`): the buffer must use it."""

    def __init__(self, reward):
        self._reward = reward
        self.name, self.inputs, self.term_names = reward.name, reward.inputs, reward.term_names
        self.calls = 0

    def evaluate(self, **inputs):
        self.calls += 1
        return self._reward.evaluate(**inputs)


def test_reward_without_evaluate_into(two_envs_wrapped):
    theirs, ours = two_envs_wrapped
    plain = EvaluateOnly(ours.reward)
    other = RewardHerReplayBuffer(
        ours.buffer_size * ours.n_envs, ours.observation_space, ours.action_space, n_envs=ours.n_envs, reward=plain
    )
    copy_contents(theirs, other)
    for batch in (256, 100):
        a, b = sample_both(theirs, other, batch, 1)
        assert_same(a, b)
    assert plain.calls == 2
