"""Benchmark of the vector-environment wrappers: `bench_vector` (called by `python -m rewardc.bench`).

Two measurements at `num_envs` sub-environments:

- end to end: vector steps/s of a `SyncVectorEnv` of real environments,
  unwrapped and wrapped, in alternating runs. The difference is what a
  user sees, but it is the difference of two large, noisy step times;
- the wrapper's own cost: the same environments' recorded steps are
  replayed from memory (a vector environment whose `step` costs a dict copy),
  unwrapped and wrapped, so the difference is the wrapper's work per step
  alone. Of it, `evaluate_us` is the `Reward.evaluate` call (timed on the
  inputs the wrapper passed), and `wrapper_us` the rest. The same is
  measured for `VecRewardWrapper` on a replayed SB3 `DummyVecEnv` when SB3
  is installed, and, for comparison, what wrapping each sub-environment
  with `rewardc.wrap` costs. These run in this process alone, so they are
  timed on its CPU time (`time.process_time`), which other processes on a
  loaded machine inflate far less than wall time.

The recorded steps include the environments' own episode ends, so the
replay has autoreset rows at the rate the environment has them.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from ..protocols import EvaluationLike, RewardLike
from ..vector import RewardVectorWrapper

__all__ = ["bench_vector"]


class _Recording:
    """A reward that keeps the inputs of every `evaluate` call (to time `evaluate` alone on them)."""

    def __init__(self, reward: RewardLike):
        self.inner = reward
        self.calls: list[dict[str, Any]] = []
        self.name, self.inputs, self.term_names = reward.name, reward.inputs, reward.term_names
        self.states = reward.states

    def initial_memory(self, n: int, /) -> Mapping[str, Any]:
        return self.inner.initial_memory(n)

    def evaluate(self, /, **inputs: Any) -> EvaluationLike:
        self.calls.append(inputs)
        return self.inner.evaluate(**inputs)


class _ReplayVectorEnv(gym.vector.VectorEnv):
    """Replays recorded `step` results of a vector environment, in a loop, at the cost of an info dict copy."""

    def __init__(self, like: gym.vector.VectorEnv[Any, Any, Any], reset: Any, steps: Sequence[tuple[Any, ...]]):
        self.num_envs = like.num_envs
        self.metadata = dict(like.metadata)
        self.single_observation_space, self.single_action_space = (
            like.single_observation_space,
            like.single_action_space,
        )
        self.observation_space, self.action_space = like.observation_space, like.action_space
        self._reset, self._steps, self._t = reset, list(steps), 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        self._t = 0
        obs, infos = self._reset
        return obs, infos

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        obs, rewards, terminations, truncations, infos = self._steps[self._t % len(self._steps)]
        self._t += 1
        return obs, rewards, terminations, truncations, dict(infos)


def _per_step(step: Callable[[Any], Any], actions: Sequence[Any], calls: int, clock: Callable[[], float]) -> float:
    """Seconds per call of `step` over `calls` calls, cycling through `actions`, on `clock`."""
    n = len(actions)
    start = clock()
    for i in range(calls):
        step(actions[i % n])
    return (clock() - start) / calls


#: One timed run: what resets it, the call timed, and the arguments it cycles through.
_Run = tuple[Callable[[], Any], Callable[[Any], Any], Sequence[Any]]


def _medians(
    runs: Sequence[_Run], calls: int, repeats: int, clock: Callable[[], float] = time.perf_counter
) -> list[float]:
    """Median seconds per call of each run, the runs alternating `repeats` times (so load affects each alike)."""
    times: list[list[float]] = [[] for _ in runs]
    for _ in range(repeats):
        for (reset, step, args), t in zip(runs, times, strict=True):
            reset()
            t.append(_per_step(step, args, calls, clock))
    return [statistics.median(t) for t in times]


def _replay_gym(
    make_env: Callable[[], gym.Env[Any, Any]],
    reward: RewardLike,
    num_envs: int,
    record: int,
    calls: int,
    repeats: int,
    seed: int,
) -> dict[str, float]:
    envs = gym.vector.SyncVectorEnv([make_env for _ in range(num_envs)])
    envs.action_space.seed(seed)
    actions = [envs.action_space.sample() for _ in range(record)]
    reset = envs.reset(seed=seed)
    steps = [envs.step(a) for a in actions]
    envs.close()
    boundaries = sum(int(np.logical_or(s[2], s[3]).sum()) for s in steps) / (record * num_envs)

    plain = _ReplayVectorEnv(envs, reset, steps)
    recording = _Recording(reward)
    wrapped = RewardVectorWrapper(_ReplayVectorEnv(envs, reset, steps), recording)
    wrapped.reset()
    for a in actions:  # one pass to record the inputs the wrapper passes to `evaluate`
        wrapped.step(a)
    inputs = recording.calls[:record]
    wrapped = RewardVectorWrapper(_ReplayVectorEnv(envs, reset, steps), reward)

    def evaluate(i: int) -> None:
        reward.evaluate(**inputs[i % record])

    runs: list[_Run] = [(plain.reset, plain.step, actions), (wrapped.reset, wrapped.step, actions)]
    t_plain, t_wrapped, kernel = _medians(
        [*runs, (lambda: None, evaluate, range(record))], calls, repeats, time.process_time
    )
    overhead = t_wrapped - t_plain
    return {
        "overhead_us": overhead * 1e6,
        "evaluate_us": kernel * 1e6,
        "wrapper_us": (overhead - kernel) * 1e6,
        "boundary_rows": boundaries,
    }


class _ReplayEnv(gym.Env[Any, Any]):
    """Replays recorded `step` results of one environment, in a loop, at the cost of an info dict copy."""

    def __init__(self, like: gym.Env[Any, Any], reset: Any, steps: Sequence[tuple[Any, ...]]):
        self.observation_space, self.action_space = like.observation_space, like.action_space
        self._reset, self._steps, self._t = reset, list(steps), 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        self._t = 0
        obs, info = self._reset
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self._steps[self._t % len(self._steps)]
        self._t += 1
        return obs, reward, terminated, truncated, dict(info)


def _replay_per_env(
    make_env: Callable[[], gym.Env[Any, Any]], reward: RewardLike, record: int, calls: int, repeats: int, seed: int
) -> float:
    """CPU seconds `rewardc.wrap` adds to one sub-environment's step (per-env wrapping), on replayed steps."""
    from ..wrappers import RewardWrapper

    env = make_env()
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(record)]
    reset = env.reset(seed=seed)
    steps = [env.step(a) for a in actions]
    env.close()
    plain, wrapped = _ReplayEnv(env, reset, steps), RewardWrapper(_ReplayEnv(env, reset, steps), reward)
    t_plain, t_wrapped = _medians(
        [(plain.reset, plain.step, actions), (wrapped.reset, wrapped.step, actions)], calls, repeats, time.process_time
    )
    return t_wrapped - t_plain


def _replay_sb3(
    make_env: Callable[[], gym.Env[Any, Any]],
    reward: RewardLike,
    num_envs: int,
    record: int,
    calls: int,
    repeats: int,
    seed: int,
) -> dict[str, float]:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from ..vector_sb3 import VecRewardWrapper

    venv = DummyVecEnv([make_env for _ in range(num_envs)])
    venv.seed(seed)
    venv.action_space.seed(seed)
    actions = [np.stack([venv.action_space.sample() for _ in range(num_envs)]) for _ in range(record)]
    reset = venv.reset()
    recorded = []
    for a in actions:
        venv.step_async(a)
        recorded.append(venv.step_wait())

    class Replay(DummyVecEnv):
        def reset(self) -> Any:
            self._t = 0
            return reset

        def step_wait(self) -> Any:
            obs, rewards, dones, infos = recorded[self._t % record]
            self._t += 1
            return obs, rewards, dones, [dict(i) for i in infos]

    plain = Replay([make_env for _ in range(num_envs)])
    wrapped = VecRewardWrapper(Replay([make_env for _ in range(num_envs)]), reward)
    t_plain, t_wrapped = _medians(
        [(plain.reset, plain.step, actions), (wrapped.reset, wrapped.step, actions)], calls, repeats, time.process_time
    )
    venv.close()
    return {"sb3_overhead_us": (t_wrapped - t_plain) * 1e6}


def bench_vector(
    make_env: Callable[[], gym.Env[Any, Any]],
    reward: RewardLike,
    *,
    num_envs: int = 16,
    steps: int = 200,
    repeats: int = 7,
    seed: int = 0,
    replay_calls: int = 5000,
) -> dict[str, float]:
    """Steps/s of `num_envs` copies of `make_env()` unwrapped and wrapped with `reward`, and the wrapper's cost.

    Returns (medians over `repeats` runs): `unwrapped_steps_per_s` and
    `wrapped_steps_per_s` (vector steps of a `SyncVectorEnv`, `steps`
    random steps a run, wrapped and unwrapped runs alternating);
    `overhead_us` (the wrapper's CPU time per vector step, measured on
    replayed steps), `evaluate_us` (of which the `Reward.evaluate` call),
    `wrapper_us` (the rest: reading inputs, writing infos),
    `boundary_rows` (the fraction of rows that ended an episode),
    `per_env_wrapping_us` (for comparison: `num_envs` times what
    `rewardc.wrap` on one sub-environment adds to its step) and, with
    SB3 installed, `sb3_overhead_us` (the same overhead for
    `VecRewardWrapper` on a `DummyVecEnv`).
    """
    plain = gym.vector.SyncVectorEnv([make_env for _ in range(num_envs)])
    wrapped = RewardVectorWrapper(gym.vector.SyncVectorEnv([make_env for _ in range(num_envs)]), reward)
    plain.action_space.seed(seed)
    actions = [plain.action_space.sample() for _ in range(steps)]
    t_plain, t_wrapped = _medians(
        [
            (lambda: plain.reset(seed=seed), plain.step, actions),
            (lambda: wrapped.reset(seed=seed), wrapped.step, actions),
        ],
        steps,
        repeats,
    )
    plain.close()
    wrapped.close()
    record = min(steps, 100)
    result = {
        "num_envs": float(num_envs),
        "unwrapped_steps_per_s": 1.0 / t_plain,
        "wrapped_steps_per_s": 1.0 / t_wrapped,
        **_replay_gym(make_env, reward, num_envs, record, replay_calls, repeats, seed),
        "per_env_wrapping_us": num_envs * _replay_per_env(make_env, reward, record, replay_calls, repeats, seed) * 1e6,
    }
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:  # pragma: no cover - SB3 is part of the training extra
        return result
    result.update(_replay_sb3(make_env, reward, num_envs, record, replay_calls, repeats, seed))
    return result
