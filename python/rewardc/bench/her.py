"""The cost of sampling a HER batch, as ``rewardc.bench`` reports it.

``python -m rewardc.bench.her`` fills a replay buffer from a real
FetchReach-v4 run (random actions through SB3's ``learn``, so the buffer
holds SB3's rescaled actions, terminal observations and timeouts), copies
its contents into three buffers, and times ``sample`` on each, side by side
in one process, at batch 256 and 2048:

- ``sb3-sparse``: SB3's ``HerReplayBuffer`` on the bare environment, whose
  ``compute_reward`` is Fetch's sparse reward on empty infos;
- ``sb3-info``: SB3's ``HerReplayBuffer(copy_info_dict=True)`` on the
  environment wrapped with the reward, whose ``compute_reward`` reads the
  gripper position from the copied infos (correct, and slow);
- ``rewardc``: :class:`rewardc.RewardHerReplayBuffer` with the reward.

Each figure is the median over ``runs`` repetitions of the time per call of
``calls`` consecutive calls; the repetitions interleave the three buffers so
that a change in machine load falls on all of them. :func:`bench_her`
returns the figures as records for other reports.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..protocols import RewardLike

__all__ = ["BUFFERS", "HerTiming", "bench_her", "build_buffers", "collect", "copy_contents", "main", "report"]

#: The buffers timed, in the order they are reported.
BUFFERS: tuple[str, ...] = ("sb3-sparse", "sb3-info", "rewardc")

_DEFAULT_REWARD = "rewards/paper/axes_priority.reward"


@dataclass(frozen=True, slots=True)
class HerTiming:
    """The median time of one ``sample(batch)`` call on one buffer."""

    buffer: str
    batch: int
    median_ms: float
    #: Every repetition's time per call, in ms, in the order they ran.
    runs_ms: tuple[float, ...]


def copy_contents(src: Any, dst: Any) -> None:
    """Makes the HER buffer `dst` hold exactly the transitions and episode bookkeeping of `src` (same shapes)."""
    for name in ("observations", "next_observations"):
        for key, array in getattr(src, name).items():
            getattr(dst, name)[key][...] = array
    for name in ("actions", "rewards", "dones", "timeouts", "ep_start", "ep_length", "_current_ep_start"):
        getattr(dst, name)[...] = getattr(src, name)
    dst.pos, dst.full = src.pos, src.full
    if dst.copy_info_dict:
        dst.infos[...] = src.infos


def collect(
    reward: RewardLike,
    *,
    env_id: str,
    steps: int,
    buffer_size: int,
    n_envs: int = 1,
    seed: int = 0,
    n_sampled_goal: int = 4,
    goal_selection_strategy: str = "future",
    subprocesses: bool = False,
) -> Any:
    """SB3's `HerReplayBuffer(copy_info_dict=True)` filled by `steps` random-action steps per env of a real run.

    The environments are `env_id` wrapped with `reward` (so the infos hold
    the inputs `compute_reward` needs); the buffer is filled through SAC's
    `learn` before learning starts, so it holds what training stores:
    rescaled actions, terminal observations, timeouts. `subprocesses` runs
    the environments in a `SubprocVecEnv` (default: a `DummyVecEnv`).
    """
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
    from stable_baselines3.her import HerReplayBuffer

    vec_env_class = SubprocVecEnv if subprocesses else DummyVecEnv
    model = SAC(
        "MultiInputPolicy",
        vec_env_class([partial(_wrapped_env, env_id, reward)] * n_envs),
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(
            copy_info_dict=True, n_sampled_goal=n_sampled_goal, goal_selection_strategy=goal_selection_strategy
        ),
        learning_starts=10**9,
        buffer_size=buffer_size,
        seed=seed,
        device="cpu",
    )
    model.learn(steps * n_envs)
    return model.replay_buffer


def _wrapped_env(env_id: str, reward: RewardLike) -> Any:
    """`env_id` wrapped with `reward` (a module-level function, so a `SubprocVecEnv` worker can unpickle it)."""
    import gymnasium as gym
    import gymnasium_robotics

    from ..wrappers import wrap

    gym.register_envs(gymnasium_robotics)
    return wrap(gym.make(env_id), reward)


def build_buffers(
    reward_path: str | Path = _DEFAULT_REWARD,
    *,
    env_id: str = "FetchReach-v4",
    steps: int = 10_000,
    buffer_size: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """The three buffers of :data:`BUFFERS`, holding the same `steps` transitions of a real run of `env_id`.

    `buffer_size` defaults to `steps` (a buffer just full).
    """
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv
    from stable_baselines3.her import HerReplayBuffer

    from ..her import RewardHerReplayBuffer
    from ..reward import load

    path = Path(reward_path)
    if not path.is_absolute() and not path.exists():
        path = Path(__file__).resolve().parents[3] / path
    reward = load(path)
    size = steps if buffer_size is None else buffer_size
    info_route = collect(reward, env_id=env_id, steps=steps, buffer_size=size, seed=seed)
    her = dict(n_sampled_goal=4, goal_selection_strategy="future")
    obs_space, act_space = info_route.observation_space, info_route.action_space
    bare = DummyVecEnv([lambda: gym.make(env_id)])
    sparse = HerReplayBuffer(size, obs_space, act_space, bare, device="cpu", **her)  # type: ignore[arg-type]
    ours = RewardHerReplayBuffer(size, obs_space, act_space, info_route.env, device="cpu", reward=reward, **her)  # type: ignore[arg-type]
    copy_contents(info_route, sparse)
    copy_contents(info_route, ours)
    return {"sb3-sparse": sparse, "sb3-info": info_route, "rewardc": ours}


def _per_call_ms(call: Callable[[], object], calls: int) -> float:
    start = time.perf_counter()
    for _ in range(calls):
        call()
    return (time.perf_counter() - start) / calls * 1e3


def bench_her(
    reward_path: str | Path = _DEFAULT_REWARD,
    batches: Sequence[int] = (256, 2048),
    *,
    env_id: str = "FetchReach-v4",
    steps: int = 10_000,
    buffer_size: int | None = None,
    runs: int = 7,
    calls: int = 200,
    seed: int = 0,
    buffers: dict[str, Any] | None = None,
    adds: bool = False,
) -> list[HerTiming]:
    """Times ``sample`` on each buffer of :data:`BUFFERS` at each batch size; see the module doc.

    `buffers` (as :func:`build_buffers` returns them) skips the collection.
    The info route makes `calls` 10x smaller for it (it is ~5 ms a call at
    batch 2048), so a run stays short.

    With `adds`, each `sample` follows one `add` (untimed), as in training
    with `train_freq=1`: the collected transitions are added again in order,
    so episodes end and old ones are overwritten between samples; every
    buffer gets the same adds (the info route ten per call), so the
    contents stay identical.
    """
    import torch

    torch.set_num_threads(1)  # as in training on this machine's shared cores; sampling uses none
    if buffers is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # gymnasium-robotics' registration warnings
            buffers = build_buffers(reward_path, env_id=env_id, steps=steps, buffer_size=buffer_size, seed=seed)
    stream = _Transitions(buffers["sb3-info"]) if adds else None
    timings: list[HerTiming] = []
    for batch in batches:
        per_buffer: dict[str, list[float]] = {name: [] for name in BUFFERS}
        for name in BUFFERS:
            buffers[name].sample(batch)  # warm up
        for _ in range(runs):
            start = 0 if stream is None else stream.next
            for name in BUFFERS:
                n_calls = max(1, calls // 10) if name == "sb3-info" else calls
                np.random.seed(seed)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
                if stream is None:
                    per_buffer[name].append(_per_call_ms(partial(buffers[name].sample, batch), n_calls))
                else:
                    stream.next = start
                    per_buffer[name].append(_per_call_ms_adding(buffers[name], batch, n_calls, stream, calls))
        for name in BUFFERS:
            times = per_buffer[name]
            timings.append(HerTiming(name, batch, statistics.median(times), tuple(times)))
    return timings


class _Transitions:
    """The transitions a buffer holds, oldest first, to add again in a loop (a copy: adding overwrites rows)."""

    def __init__(self, src: Any):
        rows = np.arange(src.pos, src.pos + src.buffer_size) % src.buffer_size if src.full else np.arange(src.pos)
        self.obs = {k: v[rows] for k, v in src.observations.items()}
        self.next_obs = {k: v[rows] for k, v in src.next_observations.items()}
        self.actions, self.rewards, self.dones = src.actions[rows], src.rewards[rows], src.dones[rows]
        self.infos = [list(i) for i in src.infos[rows]]
        self.next = 0

    def add_next(self, buffer: Any) -> None:
        i = self.next % len(self.infos)
        self.next += 1
        obs = {k: v[i] for k, v in self.obs.items()}
        next_obs = {k: v[i] for k, v in self.next_obs.items()}
        buffer.add(obs, next_obs, self.actions[i], self.rewards[i], self.dones[i], self.infos[i])


def _per_call_ms_adding(buffer: Any, batch: int, calls: int, stream: _Transitions, adds: int) -> float:
    """The time per `sample` of `calls` samples, with `adds` adds in all spread evenly before them (untimed)."""
    total = 0.0
    every = adds // calls
    for _ in range(calls):
        for _ in range(every):
            stream.add_next(buffer)
        start = time.perf_counter()
        buffer.sample(batch)
        total += time.perf_counter() - start
    for _ in range(adds - every * calls):
        stream.add_next(buffer)
    return total / calls * 1e3


def report(timings: Sequence[HerTiming]) -> str:
    """The figures as a table, with each buffer's ratio to SB3's sparse sampling."""
    by_key = {(t.buffer, t.batch): t for t in timings}
    batches = sorted({t.batch for t in timings})
    lines = [f"{'buffer':<12} {'batch':>6} {'ms/sample':>10} {'runs min-max':>15} {'x sb3-sparse':>13}"]
    for batch in batches:
        base = by_key[("sb3-sparse", batch)].median_ms
        for name in BUFFERS:
            t = by_key[(name, batch)]
            spread = f"{min(t.runs_ms):.3f}-{max(t.runs_ms):.3f}"
            lines.append(f"{name:<12} {batch:>6} {t.median_ms:>10.3f} {spread:>15} {t.median_ms / base:>13.2f}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m rewardc.bench.her", description=__doc__)
    parser.add_argument("reward", nargs="?", default=_DEFAULT_REWARD)
    parser.add_argument("--env", default="FetchReach-v4")
    parser.add_argument("--steps", type=int, default=10_000, help="transitions collected (default 10,000)")
    parser.add_argument("--buffer-size", type=int, default=None, help="default: --steps")
    parser.add_argument("--batches", default="256,2048")
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("--adds", action="store_true", help="one add() (untimed) before each sample, as in training")
    args = parser.parse_args(argv)
    timings = bench_her(
        args.reward,
        [int(b) for b in args.batches.split(",")],
        env_id=args.env,
        steps=args.steps,
        buffer_size=args.buffer_size,
        runs=args.runs,
        calls=args.calls,
        adds=args.adds,
    )
    size = args.steps if args.buffer_size is None else args.buffer_size
    print(
        f"{args.env}, {args.reward}, {args.steps} transitions in a buffer of {size}"
        f"{', one add() before each sample' if args.adds else ''}; median of {args.runs} x {args.calls} calls"
    )
    print(report(timings))


if __name__ == "__main__":
    main()
