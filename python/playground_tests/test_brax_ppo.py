"""Brax PPO (the trainer Playground's notebooks use) on CartpoleBalance with the `.reward` in
place of the env's reward: a few iterations, to show the wrapped env trains end to end."""

from __future__ import annotations

from typing import Any

import numpy as np
from brax.training.agents.ppo import train as ppo
from mujoco_playground import registry, wrapper

import rewardc
from rewardc import playground

from . import brax_compat
from .conftest import REWARDS

brax_compat.install()


def test_ppo_trains_on_the_reward_file() -> None:
    env = registry.load("CartpoleBalance", config_overrides={"impl": "jax"})
    reward = rewardc.load(REWARDS / "CartpoleBalance.reward")
    env = playground.with_reward(env, reward, env_reward_metric="env_reward")
    evals: list[dict[str, Any]] = []
    make_policy, params, _ = ppo.train(
        environment=env,
        num_timesteps=1_280,
        # One evaluation, after the training: with two, brax also evaluates the initial policy and
        # compiles its evaluation again (the initial parameters trace to another program), 31 s here.
        num_evals=1,
        episode_length=50,
        num_envs=8,
        num_eval_envs=8,
        batch_size=8,
        num_minibatches=2,
        unroll_length=20,
        num_updates_per_batch=2,
        learning_rate=1e-3,
        normalize_observations=True,
        wrap_env_fn=wrapper.wrap_for_brax_training,
        progress_fn=lambda step, metrics: evals.append({"step": step, **metrics}),
        seed=0,
    )
    assert len(evals) == 1
    last = evals[-1]
    assert last["step"] >= 1_280
    # The episode's return is the sum of the .reward's totals; with one term, the term's metric
    # summed over the episode is the same number.
    ret, term = float(last["eval/episode_reward"]), float(last["eval/episode_reward/balance"])
    assert np.isfinite(ret) and 0 < ret <= 50
    np.testing.assert_allclose(term, ret, rtol=1e-5)
    # The .reward equals the env's own reward (kept in the metrics), so the evaluator's returns of
    # both agree: the trained policy's episodes are a rollout the reward is matched on.
    np.testing.assert_allclose(float(last["eval/episode_env_reward"]), ret, rtol=1e-6)
    assert callable(make_policy) and params is not None
