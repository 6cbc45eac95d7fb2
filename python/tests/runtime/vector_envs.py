"""Environments for the vector-wrapper tests (a module of its own, so subprocess workers can import them)."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class ShortGoalEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """A fast goal-conditioned environment whose episodes end often, by termination or truncation.

    The achieved goal moves by the action; an episode terminates when it
    comes within 0.2 of the goal or at random (probability `end_p` a step),
    and is truncated after `max_steps`. Every observation differs from the
    last, so a reward that read the wrong one would show it. The step info
    carries `speed` (the action's norm) and `energy`; the reset info has
    neither, as with most environments.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, max_steps: int = 9, end_p: float = 0.1, info_key: str = "speed"):
        box = spaces.Box(-10.0, 10.0, shape=(3,), dtype=np.float64)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-10.0, 10.0, shape=(5,), dtype=np.float64),
                "achieved_goal": box,
                "desired_goal": box,
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.max_steps, self.end_p, self.info_key = max_steps, end_p, info_key
        self._pos = np.zeros(3)
        self._goal = np.zeros(3)
        self._t = 0

    def _obs(self) -> dict[str, np.ndarray]:
        extra = np.array([self._t, self._pos.sum()], dtype=np.float64)
        return {
            "observation": np.concatenate([self._pos, extra]),
            "achieved_goal": self._pos.copy(),
            "desired_goal": self._goal.copy(),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self._pos = self.np_random.uniform(-1, 1, size=3)
        self._goal = self.np_random.uniform(-1, 1, size=3)
        self._t = 0
        return self._obs(), {"reset_count": 1}

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64)
        self._pos = self._pos + 0.3 * a
        self._t += 1
        near = float(np.linalg.norm(self._pos - self._goal)) < 0.2
        terminated = near or bool(self.np_random.random() < self.end_p)
        truncated = not terminated and self._t >= self.max_steps
        info = {self.info_key: float(np.linalg.norm(a)), "energy": float(a @ a)}
        return self._obs(), -float(np.linalg.norm(self._pos - self._goal)), terminated, truncated, info


def make_short(index: int, **kwargs: Any) -> gym.Env[Any, Any]:
    """Sub-environment `index`: a different episode length per index, so the boundaries do not line up."""
    return ShortGoalEnv(max_steps=4 + index % 5, **kwargs)
