"""Learners `rewardc train` adds to Stable-Baselines3's: DDPG with OpenAI baselines' random actions.

OpenAI baselines' DDPG+HER (the paper's learner) explores with Gaussian noise
*and*, with probability `random_eps` (0.3 by default there), replaces the
noisy action by one drawn uniformly from the action space
(`baselines/her/ddpg.py`, `_get_actions`: `u += binomial(1, random_eps) *
(random_action - u)`). SB3's DDPG has action noise only; `EpsilonRandomDDPG`
adds the replacement, after the noise, as baselines does. With
`random_eps = 0` it is SB3's DDPG.

What SB3's DDPG still cannot express of baselines' learner (so a run with
these classes is close to, not the same as, the paper's):

- `action_l2 = 1.0`: baselines adds `action_l2 * mean(pi(s)^2)` to the
  actor's loss;
- `clip_return`: baselines clips the critic's target to `[-1 / (1 - gamma), 0]`,
  which assumes every reward is in `[-1, 0]` (not so for the paper's shaped
  rewards);
- the target networks: baselines updates them (polyak 0.95) once per cycle
  of 40 gradient steps, SB3 after every gradient step (`tau = 0.05`), i.e.
  40 times as often;
- observation clipping: baselines clips raw observations to +-200 and the
  normalized ones to +-5; `VecNormalize(clip_obs=5)` does the second, and
  Fetch observations never reach the first.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import ActionNoise

__all__ = ["EpsilonRandomDDPG"]


class EpsilonRandomDDPG(DDPG):
    """SB3's DDPG, whose exploration replaces the (noisy) action by a uniformly random one with probability `random_eps`.

    The coin and the random action come from the action space's random
    generator, which SB3 seeds with the model's seed, so a run stays
    reproducible. The replacement applies after `learning_starts` (before it,
    every action is random anyway) and only while training: `predict` is the
    deterministic policy, as in baselines' evaluation.
    """

    def __init__(self, *args: Any, random_eps: float = 0.0, **kwargs: Any):
        if not 0.0 <= float(random_eps) <= 1.0:
            raise ValueError(f"`random_eps` must be between 0 and 1, got {random_eps}")
        self.random_eps = float(random_eps)
        super().__init__(*args, **kwargs)

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        eps = getattr(self, "random_eps", 0.0)
        if eps <= 0.0 or self.num_timesteps < learning_starts or not isinstance(self.action_space, spaces.Box):
            return action, buffer_action
        rng = self.action_space.np_random
        replace = rng.random(n_envs) < eps
        if not replace.any():
            return action, buffer_action
        random = np.array([self.action_space.sample() for _ in range(n_envs)], dtype=action.dtype)
        action = np.where(replace[:, None], random, action)
        buffer_action = np.where(replace[:, None], self.policy.scale_action(random), buffer_action)
        return action, buffer_action
