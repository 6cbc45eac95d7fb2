"""Evaluation episodes whose goal starts far from the gripper on every axis, with the 3-D trajectory recorded.

The paper shows, per reward, the end-effector's 3-D trajectory (its Fig. 6)
and the frame at which it reached the goal's x, y and z coordinate (Fig. 7):
that is how it shows that the Manhattan reward fixes one axis after the
other. Both only say something when the goal differs from the start on every
axis; on a goal level with the gripper in z, "z reached at frame 0" tells
nothing. So these episodes use a fixed set of goals, the same for every
policy, each at least `margin` away from the gripper's start on x, y and z:

* `far_goal_reset(env, seed, margin)` resets the Fetch env with `seed`, then
  draws goals from the env's own goal distribution (`_sample_goal`, the
  env's random generator, so it stays reproducible) until
  `|goal - grip| > margin` on every axis, and sets it as the episode's goal
  (`env.unwrapped.goal`), returning the observation recomputed for it.
  This is rejection sampling: the goals keep the env's distribution,
  conditioned on being far on every axis. In FetchReach the goal is the
  gripper's start plus U(-0.15, 0.15) m per axis, so the default margin of
  5 cm keeps (0.10 / 0.15)^3, about 30 %, of the draws.
* `record_episodes(model, ...)` runs the deterministic policy on those
  episodes and records, per step, the gripper position (`observation[0:3]`),
  the achieved goal (the object; the gripper in FetchReach) and the goal.
* `reach_frames(...)` gives, per episode and axis, the first frame at which
  the tracked point is within `tolerance` of the goal's coordinate on that
  axis (NaN if it never is). The default tolerance, 2 cm, is about the
  per-axis share of Fetch's 5 cm success radius (0.05 / sqrt(3) = 2.9 cm).
  Frame 0 is the state at reset; frame k the state after k actions
  (one frame = 0.04 s of simulated time in Fetch v4).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_TOLERANCE",
    "Trajectories",
    "far_goal_reset",
    "reach_frames",
    "record_episodes",
    "record_run",
]

#: Minimum |goal - grip| on every axis at the start of an episode, metres.
DEFAULT_MARGIN = 0.05
#: A coordinate counts as reached within this distance, metres.
DEFAULT_TOLERANCE = 0.02
#: Seeds of the evaluation episodes: episode i resets with seed EPISODE_SEED + i.
EPISODE_SEED = 100_000
CACHE = "trajectories.npz"


@dataclass
class Trajectories:
    """The recorded episodes of one policy. Positions in metres, world frame."""

    #: gripper positions, `(episodes, frames, 3)`; frame 0 is the reset state
    grip: np.ndarray
    #: achieved goal (the object; the gripper in FetchReach), `(episodes, frames, 3)`
    achieved: np.ndarray
    #: the goal of each episode, `(episodes, 3)`
    goal: np.ndarray
    #: whether the env reported success at the last step, `(episodes,)`
    success: np.ndarray
    #: what `reach_frames` measures on: `"grip"` or `"achieved"`
    track: str = "grip"

    @property
    def frames(self) -> int:
        return int(self.grip.shape[1])

    def reach_frames(self, tolerance: float = DEFAULT_TOLERANCE) -> np.ndarray:
        """`(episodes, 3)`: the first frame each axis is within `tolerance` of the goal (NaN: never)."""
        points = self.grip if self.track == "grip" else self.achieved
        return reach_frames(points, self.goal, tolerance)

    def save(self, path: str | os.PathLike[str], **meta: Any) -> None:
        np.savez_compressed(
            path,
            grip=self.grip,
            achieved=self.achieved,
            goal=self.goal,
            success=self.success,
            track=np.array(self.track),
            meta=np.array(json.dumps(meta, sort_keys=True)),
        )

    @staticmethod
    def load(path: str | os.PathLike[str]) -> tuple[Trajectories, dict[str, Any]]:
        with np.load(path) as data:
            t = Trajectories(
                grip=data["grip"],
                achieved=data["achieved"],
                goal=data["goal"],
                success=data["success"],
                track=str(data["track"]),
            )
            return t, json.loads(str(data["meta"]))


def reach_frames(points: np.ndarray, goal: np.ndarray, tolerance: float = DEFAULT_TOLERANCE) -> np.ndarray:
    """For `points` `(E, T, 3)` and `goal` `(E, 3)`: the first frame per episode and axis within `tolerance`."""
    points = np.asarray(points, dtype=np.float64)
    goal = np.asarray(goal, dtype=np.float64)
    close = np.abs(points - goal[:, None, :]) <= tolerance  # (E, T, 3)
    first: np.ndarray = np.argmax(close, axis=1).astype(np.float64)
    first[~close.any(axis=1)] = np.nan
    return first


def _grip(obs: dict[str, np.ndarray]) -> np.ndarray:
    return np.asarray(obs["observation"][0:3], dtype=np.float64)


def far_goal_reset(
    env: Any, seed: int, margin: float | Sequence[float] = DEFAULT_MARGIN, max_tries: int = 10_000
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Resets a Fetch env with `seed` and a goal farther than `margin` from the gripper on every axis.

    The goal is drawn from the env's own goal distribution until it is far
    enough, then set on the unwrapped env (see the module doc). Raises
    `RuntimeError` if no goal is far enough after `max_tries` draws (a margin
    larger than the env's goal range).
    """
    obs, info = env.reset(seed=int(seed))
    base = env.unwrapped
    if not hasattr(base, "_sample_goal") or not hasattr(base, "_get_obs"):
        raise TypeError(f"{base} is not a Gymnasium-Robotics Fetch env (no `_sample_goal`/`_get_obs`)")
    need = np.broadcast_to(np.asarray(margin, dtype=np.float64), (3,))
    grip = _grip(obs)
    goal = np.asarray(base.goal, dtype=np.float64).copy()
    tries = 0
    while not np.all(np.abs(goal - grip) > need):
        tries += 1
        if tries > max_tries:
            raise RuntimeError(
                f"no goal farther than {need.tolist()} m from the gripper on every axis in {max_tries} draws"
            )
        goal = np.asarray(base._sample_goal(), dtype=np.float64).copy()
    base.goal = goal.copy()
    obs = base._get_obs()
    return {k: np.asarray(v).copy() for k, v in obs.items()}, dict(info, goal_draws=tries + 1)


def _make_env(env_id: str) -> Any:
    import gymnasium as gym

    if env_id not in gym.registry:
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)
    return gym.make(env_id)


def record_episodes(
    policy: Any,
    env_id: str,
    *,
    episodes: int = 10,
    margin: float | Sequence[float] = DEFAULT_MARGIN,
    normalize: Any = None,
    track: str = "grip",
) -> Trajectories:
    """Runs `policy` (an SB3 model, or any `predict(obs, deterministic=True)`) on the far-goal episodes.

    `normalize` is the run's `VecNormalize` (or anything with `normalize_obs`),
    applied to the observation before `predict`, as in training.
    """
    env = _make_env(env_id)
    limit = int(env.spec.max_episode_steps or 50)
    grips, achieved, goals, success = [], [], [], []
    try:
        for i in range(episodes):
            obs, _ = far_goal_reset(env, EPISODE_SEED + i, margin)
            g, a = [_grip(obs)], [np.asarray(obs["achieved_goal"], dtype=np.float64)]
            info: dict[str, Any] = {}
            for _ in range(limit):
                batch = {k: v[None] for k, v in obs.items()}
                if normalize is not None:
                    batch = normalize.normalize_obs(batch)
                action, _ = policy.predict(batch, deterministic=True)
                obs, _, terminated, truncated, info = env.step(np.asarray(action)[0])
                g.append(_grip(obs))
                a.append(np.asarray(obs["achieved_goal"], dtype=np.float64))
                if terminated or truncated:
                    break
            while len(g) < limit + 1:  # an early end: hold the last state, so episodes stack
                g.append(g[-1])
                a.append(a[-1])
            grips.append(g)
            achieved.append(a)
            goals.append(np.asarray(env.unwrapped.goal, dtype=np.float64).copy())
            success.append(bool(info.get("is_success", 0.0)))
    finally:
        env.close()
    return Trajectories(np.array(grips), np.array(achieved), np.array(goals), np.array(success), track)


def _algorithm(algo: str) -> Any:
    """The SB3 class of a `rewardc train --algo` name."""
    if algo == "tqc":
        from sb3_contrib import TQC

        return TQC
    import stable_baselines3 as sb3

    return {"sac": sb3.SAC, "td3": sb3.TD3, "ddpg": sb3.DDPG}[algo]


def record_run(
    run_dir: str | os.PathLike[str],
    *,
    episodes: int = 10,
    margin: float | Sequence[float] = DEFAULT_MARGIN,
    track: str = "grip",
    refresh: bool = False,
) -> Trajectories:
    """The far-goal episodes of the final policy of a `rewardc train` run, cached in `RUN/trajectories.npz`."""
    run_dir = Path(run_dir)
    record = json.loads((run_dir / "run.json").read_text())
    meta = {
        "episodes": int(episodes),
        "margin": np.broadcast_to(np.asarray(margin, dtype=np.float64), (3,)).tolist(),
        "track": track,
        "episode_seed": EPISODE_SEED,
    }
    model_path = run_dir / "model.zip"
    mtime = model_path.stat().st_mtime if model_path.exists() else None
    cache = run_dir / CACHE
    if cache.exists() and not refresh:
        try:
            cached, cached_meta = Trajectories.load(cache)
            recorded_from = cached_meta.pop("model_mtime", None)
            # The same episodes of the same model; or the model is gone (not committed) and this is its record.
            if cached_meta == meta and (mtime is None or recorded_from == mtime):
                return cached
        except (OSError, ValueError, KeyError):
            pass
    if mtime is None:
        raise FileNotFoundError(f"{run_dir} has no model.zip (and no recorded {CACHE} for these episodes)")
    from stable_baselines3.common.buffers import DictReplayBuffer

    # Only the policy is needed: a tiny plain buffer instead of the run's HER buffer (which needs the env).
    no_buffer = {"replay_buffer_class": DictReplayBuffer, "replay_buffer_kwargs": {}, "buffer_size": 1}
    model = _algorithm(str(record["algo"])).load(run_dir / "model.zip", device="cpu", custom_objects=no_buffer)
    normalize = None
    if (run_dir / "vecnormalize.pkl").exists():
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        env_id = str(record["env"])
        normalize = VecNormalize.load(str(run_dir / "vecnormalize.pkl"), DummyVecEnv([lambda: _make_env(env_id)]))
        normalize.training = False
    traj = record_episodes(
        model, str(record["env"]), episodes=episodes, margin=margin, normalize=normalize, track=track
    )
    traj.save(cache, **meta, model_mtime=mtime)
    return traj
