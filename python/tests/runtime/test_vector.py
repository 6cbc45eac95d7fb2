"""Vector environments: `rewardc.wrap` on a gymnasium VectorEnv and `rewardc.VecRewardWrapper` on an SB3 VecEnv.

Each wrapped vector environment is stepped side by side with the same
vector environment built from `rewardc.wrap`-ped sub-environments (same
seeds, same actions) and must give the same observations, rewards, dones
and infos, bit for bit, over hundreds of steps with many episode
boundaries, while calling `evaluate` exactly once per step on all rows.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import rewardc
from conftest import PAPER, REPO, register_fetch
from rewardc.bench.vector import bench_vector
from rewardc.vector import RewardVectorWrapper
from rewardc.wrappers import RelabelError, SourceError
from vector_envs import ShortGoalEnv, make_short

register_fetch()

#: A reward that reads everything a step has: goals, an observation slice, the action, an info value, and the
#: previous observation (a `shaping` potential over the step count `o[3]`, which tells every observation apart).
SHORT_REWARD = """
reward short_probe
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
input o: vec5 from observation[0:5]
input push: vec3 from action[0:3]
input speed: scalar from info.speed
param gamma = 0.9
let d = dist(achieved, goal)
success d < 0.5
term sparse = if success then 0 else -1
shaping progress = -(d + 0.1 * o[3] + 0.01 * o[4])
term effort = -(0.1 * speed) - 0.01 * sum(push * push)
"""


class CountingReward:
    """A reward that records the number of rows of every `evaluate` call."""

    def __init__(self, reward: Any):
        self.inner = reward
        self.calls: list[int] = []
        self.last: dict[str, Any] = {}

    @property
    def name(self) -> str:
        return str(self.inner.name)

    @property
    def inputs(self) -> Any:
        return self.inner.inputs

    @property
    def term_names(self) -> Any:
        return self.inner.term_names

    def evaluate(self, /, **inputs: Any) -> Any:
        self.calls.append(max(len(np.atleast_1d(v)) for v in inputs.values()))
        self.last = inputs
        return self.inner.evaluate(**inputs)


def assert_same(mine: Any, theirs: Any, path: str = "info") -> None:
    """Equal structure, dtypes and values (NaN-free), recursing into dicts and object arrays."""
    if isinstance(theirs, dict):
        assert isinstance(mine, dict), path
        assert sorted(mine) == sorted(theirs), (path, sorted(mine), sorted(theirs))
        for key in theirs:
            assert_same(mine[key], theirs[key], f"{path}.{key}")
    elif isinstance(theirs, (tuple, list)):
        assert type(mine) is type(theirs) and len(mine) == len(theirs), path
        for i, (a, b) in enumerate(zip(mine, theirs, strict=True)):
            assert_same(a, b, f"{path}[{i}]")
    elif isinstance(theirs, np.ndarray) and theirs.dtype == object:
        assert isinstance(mine, np.ndarray) and mine.shape == theirs.shape, path
        for i, (a, b) in enumerate(zip(mine.tolist(), theirs.tolist(), strict=True)):
            assert_same(a, b, f"{path}[{i}]")
    elif isinstance(theirs, np.ndarray):
        assert isinstance(mine, np.ndarray) and mine.dtype == theirs.dtype, (path, mine, theirs)
        np.testing.assert_array_equal(mine, theirs, err_msg=path)
    else:
        assert type(mine) is type(theirs) and mine == theirs, (path, mine, theirs)


# -- environments ------------------------------------------------------------------------------------


def _short(i: int) -> gym.Env[Any, Any]:
    return make_short(i)


def _fetch(i: int) -> gym.Env[Any, Any]:
    return gym.make("FetchReach-v4", max_episode_steps=3 + i % 4)


def _pendulum(i: int) -> gym.Env[Any, Any]:
    return gym.make("Pendulum-v1", max_episode_steps=2 + i % 5)


def _wrapped(make: Callable[[int], gym.Env[Any, Any]], reward: Any, i: int) -> gym.Env[Any, Any]:
    return rewardc.wrap(make(i), reward)


CASES = {
    # env maker, reward, steps
    "short": (_short, lambda: rewardc.loads(SHORT_REWARD), 400),
    "fetch-shaped": (_fetch, lambda: rewardc.load(PAPER / "axes_priority_shaped.reward"), 300),
    "fetch-axes": (_fetch, lambda: rewardc.load(PAPER / "axes_priority.reward"), 300),
    "pendulum": (_pendulum, lambda: rewardc.load(REPO / "rewards/gymnasium/Pendulum-v1.reward"), 300),
}
N_ENVS = 4


def _gym_vec(kind: str, fns: list[Callable[[], gym.Env[Any, Any]]], mode: AutoresetMode) -> gym.vector.VectorEnv:
    if kind == "sync":
        return SyncVectorEnv(fns, autoreset_mode=mode)
    return AsyncVectorEnv(fns, autoreset_mode=mode, context="fork")


def _run_gym(case: str, kind: str, mode: AutoresetMode) -> None:
    make, load, steps = CASES[case]
    reward = load()
    counting = CountingReward(reward)
    fns = [functools.partial(make, i) for i in range(N_ENVS)]
    per_env = _gym_vec(kind, [functools.partial(_wrapped, make, reward, i) for i in range(N_ENVS)], mode)
    envs = rewardc.wrap(_gym_vec(kind, fns, mode), counting)
    assert isinstance(envs, RewardVectorWrapper) and isinstance(envs, gym.vector.VectorWrapper)
    try:
        mine, theirs = envs.reset(seed=7), per_env.reset(seed=7)
        assert_same(mine, theirs, "reset")
        space = envs.single_action_space
        space.seed(3)
        boundaries = 0
        for t in range(steps):
            actions = np.stack([space.sample() for _ in range(N_ENVS)])
            obs, rew, term, trunc, info = envs.step(actions)
            ref = per_env.step(actions)
            assert_same(obs, ref[0], f"step {t} obs")
            assert rew.dtype == np.float64, rew.dtype
            np.testing.assert_array_equal(rew, ref[1], err_msg=f"step {t} rewards")
            np.testing.assert_array_equal(term, ref[2])
            np.testing.assert_array_equal(trunc, ref[3])
            assert_same(info, ref[4], f"step {t} info")
            boundaries += int(np.logical_or(term, trunc).sum())
        assert counting.calls == [N_ENVS] * steps
        assert boundaries >= steps // 3, boundaries
    finally:
        envs.close()
        per_env.close()


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("kind", ["sync", "async"])
def test_short_episodes_match_per_env_wrapping(kind, mode):
    _run_gym("short", kind, mode)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("case", ["fetch-shaped", "fetch-axes", "pendulum"])
def test_gym_envs_match_per_env_wrapping(case, mode):
    _run_gym(case, "sync", mode)


def test_fetch_async_matches_per_env_wrapping():
    _run_gym("fetch-shaped", "async", AutoresetMode.NEXT_STEP)


def test_next_step_reset_rows_keep_the_env_reward_and_get_no_terms():
    """The step after a done is a reset: its reward is the environment's (0), and it has no reward terms.

    The one evaluation of the step covers those rows too (its values are dropped), but even there the
    previous observation is the row's own reset one, never the last one of the episode before.
    """
    counting = CountingReward(rewardc.loads(SHORT_REWARD))
    envs = rewardc.wrap(SyncVectorEnv([functools.partial(make_short, i) for i in range(3)]), counting)
    envs.reset(seed=0)
    seen = 0
    done = np.zeros(3, dtype=bool)
    for _ in range(60):
        obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
        if done.any():
            seen += int(done.sum())
            np.testing.assert_array_equal(rew[done], 0.0)
            np.testing.assert_array_equal(counting.last["prev.o"][done], obs["observation"][done])
            np.testing.assert_array_equal(counting.last["prev.achieved"][done], obs["achieved_goal"][done])
            assert (obs["observation"][done, 3] == 0).all()  # the step count of a reset observation
            if done.all():  # no row is a transition: no reward information at all, as with per-env wrapping
                assert "reward_terms" not in info and "env_reward" not in info
            else:
                np.testing.assert_array_equal(info["_reward_terms"], ~done)
                np.testing.assert_array_equal(info["_env_reward"], ~done)
            # A reset row's info is the reset info.
            np.testing.assert_array_equal(info["_reset_count"], done)
        done = np.logical_or(term, trunc)
    assert seen > 10


def test_disabled_autoreset_with_reset_mask():
    """AutoresetMode.DISABLED: the caller resets done rows; the next transition starts from the reset observation."""
    reward = rewardc.loads(SHORT_REWARD)
    mode = AutoresetMode.DISABLED
    fns = [functools.partial(make_short, i) for i in range(N_ENVS)]
    envs = rewardc.wrap(SyncVectorEnv(fns, autoreset_mode=mode), reward)
    per_env = SyncVectorEnv(
        [functools.partial(_wrapped, _short, reward, i) for i in range(N_ENVS)], autoreset_mode=mode
    )
    assert_same(envs.reset(seed=1), per_env.reset(seed=1))
    envs.single_action_space.seed(0)
    resets = 0
    for t in range(300):
        actions = np.stack([envs.single_action_space.sample() for _ in range(N_ENVS)])
        mine, theirs = envs.step(actions), per_env.step(actions)
        for a, b in zip(mine, theirs, strict=True):
            assert_same(a, b, f"step {t}")
        done = np.logical_or(mine[2], mine[3])
        if done.any():
            resets += int(done.sum())
            assert_same(envs.reset(options={"reset_mask": done}), per_env.reset(options={"reset_mask": done.copy()}))
    assert resets > 50


# -- Stable-Baselines3 -------------------------------------------------------------------------------


def _sb3_vec(kind: str, fns: list[Callable[[], gym.Env[Any, Any]]]) -> Any:
    return DummyVecEnv(fns) if kind == "dummy" else SubprocVecEnv(fns, start_method="fork")


@pytest.mark.parametrize("kind", ["dummy", "subproc"])
@pytest.mark.parametrize("case", ["short", "fetch-shaped", "fetch-axes"])
def test_sb3_vec_env_matches_per_env_wrapping(kind, case):
    make, load, steps = CASES[case]
    if kind == "subproc":
        steps //= 2
    reward = load()
    counting = CountingReward(reward)
    venv = rewardc.wrap(_sb3_vec(kind, [functools.partial(make, i) for i in range(N_ENVS)]), counting)
    assert isinstance(venv, rewardc.VecRewardWrapper)
    per_env = _sb3_vec(kind, [functools.partial(_wrapped, make, reward, i) for i in range(N_ENVS)])
    try:
        venv.seed(5)
        per_env.seed(5)
        assert_same(venv.reset(), per_env.reset(), "reset")
        space = venv.action_space
        space.seed(2)
        boundaries = 0
        for t in range(steps):
            actions = np.stack([space.sample() for _ in range(N_ENVS)])
            obs, rew, dones, infos = venv.step(actions)
            ref_obs, ref_rew, ref_dones, ref_infos = per_env.step(actions)
            assert_same(obs, ref_obs, f"step {t} obs")
            assert rew.dtype == ref_rew.dtype == (np.float32 if kind == "dummy" else np.float64)
            np.testing.assert_array_equal(rew, ref_rew, err_msg=f"step {t}")
            np.testing.assert_array_equal(dones, ref_dones)
            for i, (mine, theirs) in enumerate(zip(infos, ref_infos, strict=True)):
                # DummyVecEnv keeps rewards in float32: the environment's own reward is that, rounded.
                theirs = dict(theirs, env_reward=float(ref_rew.dtype.type(theirs["env_reward"])))
                assert_same(mine, theirs, f"step {t} env {i}")
            boundaries += int(dones.sum())
        assert counting.calls == [N_ENVS] * steps
        assert boundaries >= steps // 4, boundaries
    finally:
        venv.close()
        per_env.close()


def test_sb3_her_buffer_finds_the_reward_and_compute_reward_is_refused():
    from stable_baselines3.common.vec_env import VecEnv

    reward = rewardc.load(PAPER / "axes_priority.reward")
    venv = rewardc.VecRewardWrapper(DummyVecEnv([functools.partial(_fetch, 0)]), reward)
    assert isinstance(venv, VecEnv)
    assert venv.get_attr("rewardc_reward") == [reward]
    buffer = rewardc.RewardHerReplayBuffer(100, venv.observation_space, venv.action_space, env=venv)
    assert buffer.reward is reward
    # A plain HerReplayBuffer would call the sub-environments' own compute_reward: a wrong reward.
    with pytest.raises(RelabelError, match="RewardHerReplayBuffer"):
        venv.env_method("compute_reward", np.zeros(3), np.zeros(3), {}, indices=[0])
    venv.close()


# -- errors ------------------------------------------------------------------------------------------


def test_autoreset_mode_must_be_known():
    envs = SyncVectorEnv([functools.partial(make_short, 0)])
    envs.metadata = dict(envs.metadata, autoreset_mode=None)
    with pytest.raises(ValueError, match="autoreset_mode"):
        rewardc.wrap(envs, rewardc.loads(SHORT_REWARD))


def test_missing_info_key_and_her_are_errors():
    reward = rewardc.loads(SHORT_REWARD)
    envs = rewardc.wrap(SyncVectorEnv([lambda: ShortGoalEnv(info_key="velocity")] * 2), reward)
    envs.reset(seed=0)
    with pytest.raises(SourceError, match=r"info\.speed"):
        envs.step(envs.action_space.sample())
    venv = rewardc.wrap(DummyVecEnv([lambda: ShortGoalEnv(info_key="velocity")]), reward)
    venv.reset()
    with pytest.raises(SourceError, match=r"info\.speed"):
        venv.step(np.zeros((1, 3), dtype=np.float32))
    with pytest.raises(RelabelError):
        rewardc.wrap(SyncVectorEnv([functools.partial(make_short, 0)]), reward, her=True)
    with pytest.raises(SourceError, match="observation"):
        rewardc.wrap(SyncVectorEnv([lambda: gym.make("Pendulum-v1")]), rewardc.loads(SHORT_REWARD))


def test_bench_vector_reports_its_figures():
    """The benchmark runs and its figures are consistent (its speed is not asserted)."""
    figures = bench_vector(
        functools.partial(make_short, 0), rewardc.loads(SHORT_REWARD), num_envs=4, steps=50, repeats=2
    )
    assert set(figures) >= {"unwrapped_steps_per_s", "wrapped_steps_per_s", "overhead_us", "evaluate_us", "wrapper_us"}
    assert figures["evaluate_us"] > 0 and figures["wrapped_steps_per_s"] > 0
