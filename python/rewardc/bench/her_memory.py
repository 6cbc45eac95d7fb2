"""The cost of HER sampling for a reward with goal-dependent state: ``python -m rewardc.bench.her_memory``.

Fills two :class:`rewardc.RewardHerReplayBuffer` with the same synthetic
FetchPickAndPlace-shaped episodes (a 25-value observation, 3-value goals,
a 4-value action, ``episode_steps`` steps an episode; the object and the
gripper on random walks, so latches and stages change) through ``add``,
with the infos ``rewardc.wrap`` writes, and times ``sample`` on each, side
by side in one process:

- ``stateless``: ``rewards/paper/axes_priority.reward``, one kernel call
  for the whole batch;
- ``memory``: ``tests/ui/lints/her_goal_dependent_state.reward`` (a latch,
  a counter and a machine over the goal, and a latch over the gripper),
  whose relabeled samples replay their episodes from the start through
  ``Reward.evaluate_sequences``.

It also reports the kernel rows one batch of the memory buffer costs (the
real samples' one row each, and each relabeled sample's step index + 1), as
the lint ``goal-dependent-state`` states them. Each figure is the median
over ``runs`` repetitions of the time per call of ``calls`` consecutive
calls; the repetitions interleave the buffers.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..binding import INPUTS_INFO_KEY
from ..reward import Reward, load

__all__ = ["REWARDS", "bench", "filled", "main"]

_ROOT = Path(__file__).resolve().parents[3]
#: The buffers timed and their rewards.
REWARDS: dict[str, str] = {
    "stateless": "rewards/paper/axes_priority.reward",
    "memory": "tests/ui/lints/her_goal_dependent_state.reward",
}


def _spaces() -> tuple[Any, Any]:
    from gymnasium import spaces

    def box(n: int) -> Any:
        return spaces.Box(-np.inf, np.inf, (n,), np.float32)

    obs = spaces.Dict({"observation": box(25), "achieved_goal": box(3), "desired_goal": box(3)})
    return obs, spaces.Box(-1.0, 1.0, (4,), np.float32)


def filled(reward: Reward, *, episodes: int, episode_steps: int, seed: int = 0) -> Any:
    """A `RewardHerReplayBuffer` (one env) holding `episodes` synthetic episodes, just full."""
    from ..binding import InputBinding
    from ..her import RewardHerReplayBuffer

    obs_space, act_space = _spaces()
    size = episodes * episode_steps
    buffer = RewardHerReplayBuffer(size, obs_space, act_space, device="cpu", reward=reward, actions_are_scaled=False)
    binding = InputBinding(reward, obs_space, act_space, memory=True)
    rng = np.random.default_rng(seed)
    # Every episode's steps at once (episodes are the batch), as rewardc.wrap would evaluate them,
    # then added one transition at a time.
    centre = np.array([1.3, 0.75, 0.42])
    grip = centre + rng.normal(0, 0.1, (episodes, 3))
    obj = centre + rng.normal(0, 0.1, (episodes, 3))
    goal = (centre + rng.normal(0, 0.1, (episodes, 3))).astype(np.float32)

    def observe() -> dict[str, np.ndarray]:
        vec = np.zeros((episodes, 25), np.float32)
        vec[:, :3], vec[:, 3:6] = grip, obj
        return {"observation": vec, "achieved_goal": obj.astype(np.float32), "desired_goal": goal}

    memory = dict(reward.initial_memory(episodes))
    before = observe()
    steps = []
    for _ in range(episode_steps):
        grip = grip + rng.normal(0, 0.01, (episodes, 3))
        obj = np.where(rng.random((episodes, 1)) < 0.5, grip, obj)
        after = observe()
        action = rng.uniform(-1, 1, (episodes, 4)).astype(np.float32)
        inputs = {**binding.gather(next_obs=after, obs=before, action=action), **memory}
        evaluation = reward.evaluate(**inputs)
        recorded = {b.name: inputs[b.name] for b in binding.beyond_goals}
        steps.append((before, after, action, evaluation.total.astype(np.float32), recorded))
        memory = {**memory, **{k: np.array(v) for k, v in evaluation.state.items()}}
        before = after
    for e in range(episodes):
        for t, (obs, nxt, action, total, recorded) in enumerate(steps):
            info = {INPUTS_INFO_KEY: {k: v[e] for k, v in recorded.items()}}
            done = np.array([t == episode_steps - 1])
            buffer.add(
                {k: v[e : e + 1] for k, v in obs.items()},
                {k: v[e : e + 1] for k, v in nxt.items()},
                action[e : e + 1],
                total[e : e + 1],
                done,
                [info],
            )
    return buffer


def _per_call_ms(buffer: Any, batch: int, calls: int) -> float:
    start = time.perf_counter()
    for _ in range(calls):
        buffer.sample(batch)
    return (time.perf_counter() - start) / calls * 1e3


def bench(
    batches: Sequence[int] = (256, 2048),
    *,
    episodes: int = 200,
    episode_steps: int = 50,
    runs: int = 7,
    calls: int = 50,
    seed: int = 0,
) -> list[tuple[str, int, float, tuple[float, ...]]]:
    """`(buffer, batch, median ms per sample, every run's ms)` per buffer of :data:`REWARDS` and batch size."""
    import torch

    torch.set_num_threads(1)
    buffers = {
        name: filled(load(_ROOT / path), episodes=episodes, episode_steps=episode_steps, seed=seed)
        for name, path in REWARDS.items()
    }
    out = []
    for batch in batches:
        times: dict[str, list[float]] = {name: [] for name in buffers}
        for buffer in buffers.values():
            buffer.sample(batch)  # warm up
        for _ in range(runs):
            for name, buffer in buffers.items():
                np.random.seed(seed)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
                times[name].append(_per_call_ms(buffer, batch, calls))
        out += [(name, batch, statistics.median(t), tuple(t)) for name, t in times.items()]
    return out


def kernel_rows(buffer: Any, batch: int, seed: int = 0) -> tuple[int, int]:
    """The kernel rows one `sample(batch)` of `buffer` evaluates (real samples one each, a relabeled
    sample of a reward with goal-dependent state its step index + 1), and the batch's size, for the
    draws `sample` makes from `seed`."""
    np.random.seed(seed)  # noqa: NPY002
    valid = np.flatnonzero(buffer.ep_length > 0)
    sampled = valid.take(np.random.randint(0, len(valid), size=batch))  # noqa: NPY002 (as `sample` draws)
    n_virtual = int(buffer.her_ratio * batch)
    steps = (
        sampled[:n_virtual] // buffer.n_envs - buffer.ep_start.reshape(-1)[sampled[:n_virtual]]
    ) % buffer.buffer_size
    return int((batch - n_virtual) + (steps + 1).sum()), batch


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m rewardc.bench.her_memory", description=__doc__)
    parser.add_argument("--batches", default="256,2048")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--episode-steps", type=int, default=50)
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--calls", type=int, default=50)
    args = parser.parse_args(argv)
    batches = [int(b) for b in args.batches.split(",")]
    timings = bench(batches, episodes=args.episodes, episode_steps=args.episode_steps, runs=args.runs, calls=args.calls)
    print(
        f"{args.episodes} synthetic episodes of {args.episode_steps} steps (one env, buffer just full), "
        f"HER future, her_ratio 0.8; median of {args.runs} x {args.calls} calls"
    )
    by = {(name, batch): (median, runs) for name, batch, median, runs in timings}
    print(f"{'buffer':<10} {'batch':>6} {'ms/sample':>10} {'runs min-max':>15} {'x stateless':>12}")
    for batch in batches:
        base = by[("stateless", batch)][0]
        for name in REWARDS:
            median, runs = by[(name, batch)]
            spread = f"{min(runs):.3f}-{max(runs):.3f}"
            print(f"{name:<10} {batch:>6} {median:>10.3f} {spread:>15} {median / base:>12.2f}")
    memory = filled(load(_ROOT / REWARDS["memory"]), episodes=args.episodes, episode_steps=args.episode_steps)
    for batch in batches:
        rows, n = kernel_rows(memory, batch)
        print(f"memory, batch {n}: {rows} kernel rows ({rows / n:.1f} per sample; the stateless buffer: {n})")


if __name__ == "__main__":
    main()
