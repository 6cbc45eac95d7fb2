"""rewards/gymnasium/LunarLanderContinuous-v3.reward against Gymnasium's own LunarLander reward.

The environment's reward is `shaping - prev_shaping` less the fuel burnt, replaced on the
step that ends the episode by -100 (a crash) or +100 (the lander at rest). The file reads the
observation before and after the step, the action and `episode.terminated`; the episodes here
land (Gymnasium's own heuristic pilot, with noise) and crash (random actions), and every step's
total is checked against the environment's reward, to the float32 rounding of the observation
the file reads (the environment computes its potential from its float64 state).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import rewardc
from conftest import REPO

pytest.importorskip("Box2D", reason="Box2D is not installed: pip install -r python/requirements.txt")
from gymnasium.envs.box2d.lunar_lander import heuristic

REWARD = REPO / "rewards" / "gymnasium" / "LunarLanderContinuous-v3.reward"
#: The float32 observation against the environment's float64 state, on potentials of about 100-300.
ATOL = 1e-4


def rollouts(episodes: int, seed: int) -> dict[str, Any]:
    """Steps of `episodes` episodes, half flown by the heuristic pilot (with noise), half at random."""
    env = gym.make("LunarLanderContinuous-v3")
    rng = np.random.default_rng(seed)
    rows: dict[str, list[Any]] = {"s": [], "s0": [], "a": [], "terminated": [], "reward": [], "first": []}
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        pilot = episode % 2 == 0
        first, done = True, False
        while not done:
            # The pilot with noise lands; random actions, beyond the bounds too (the env clips them), crash.
            action = heuristic(env.unwrapped, obs) + rng.normal(0.0, 0.05, 2) if pilot else rng.uniform(-1.5, 1.5, 2)
            action = action.astype(np.float32 if episode % 4 < 2 else np.float64)
            after, reward, terminated, truncated, _ = env.step(action)
            for key, value in (("s", after), ("s0", obs), ("a", action), ("terminated", terminated),
                               ("reward", reward), ("first", first)):  # fmt: skip
                rows[key].append(value)
            obs, first, done = after, False, terminated or truncated
    env.close()
    return {
        "s": np.asarray(rows["s"], dtype=np.float64),
        "s0": np.asarray(rows["s0"], dtype=np.float64),
        "a": np.asarray(rows["a"], dtype=np.float64),
        "terminated": np.asarray(rows["terminated"], dtype=bool),
        "reward": np.asarray(rows["reward"], dtype=np.float64),
        "first": np.asarray(rows["first"], dtype=bool),
    }


@pytest.fixture(scope="module")
def steps() -> dict[str, Any]:
    return rollouts(episodes=8, seed=0)


def test_the_reward_equals_the_environments_on_every_step(steps: dict[str, Any]) -> None:
    reward = rewardc.load(REWARD)
    out = reward.evaluate(**{k: steps[k] for k in ("s", "s0", "a", "terminated")})
    env = steps["reward"]
    worst = int(np.argmax(np.abs(out.total - env)))
    assert np.abs(out.total - env).max() <= ATOL, f"step {worst}: {out.total[worst]} against {env[worst]}"
    # Both endings and the ordinary steps between them were seen, the first step of an episode too.
    ends = env[steps["terminated"]]
    assert set(ends.tolist()) == {-100.0, 100.0}, ends
    assert (~steps["terminated"]).sum() > 1000 and steps["first"].sum() == 8
    assert np.array_equal(out.success, steps["terminated"] & (env == 100.0))
    # The terms: the fuel terms are what the environment subtracts, only before the end.
    live = ~steps["terminated"]
    fuel = -(out.terms["main_engine"] + out.terms["side_engine"])
    assert (fuel[live] >= 0).all() and (fuel[live] > 0).any() and (fuel[~live] == 0).all()
    # The end pays +-100 alone, exactly.
    assert np.array_equal(out.terms["landing"][~live], env[~live]) and (out.terms["landing"][live] == 0).all()
    assert np.array_equal(out.total[~live], env[~live])
