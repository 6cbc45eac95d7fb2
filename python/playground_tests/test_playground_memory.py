"""A reward with memory in a Playground env's jitted step: ``with_reward`` keeps it in
``state.info``, per env, reset where an episode starts.

``pendulum_memory.reward`` remembers everything the language can remember (states, a machine,
the previous action with an ``init``, episode time and its end). The reference is the
interpreter: each env's episode replayed one transition at a time through ``Reward.evaluate``,
with the memory kept here in Python (each state's new value fed back, the previous action, the
step index). Bare, the wrapped env is stepped by hand; under ``wrap_for_brax_training`` (an
``EpisodeWrapper`` and the auto-reset wrapper outside it) episodes are truncated every
``EPISODE`` steps and restart from the reset state, so every episode after the first must pay
what the first paid for the same actions: memory carried over an auto-reset would not.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco_playground import registry, wrapper

import rewardc
from rewardc import playground

from .conftest import ROOT

REWARD = ROOT / "python" / "playground_tests" / "pendulum_memory.reward"
N_ENVS, EPISODE = 4, 7
# Inputs the host remembers or counts; the others are read from the simulator.
MEMORY = ("u_prev", "t", "ending", "best", "count", "was_level", "swing")
# float32 (the env) against float64 (the interpreter), relative to max(1, |value|).
TOL = 1e-5


@pytest.fixture(scope="module")
def env() -> Any:
    return registry.load("PendulumSwingup", config_overrides={"impl": "jax"})


@pytest.fixture(scope="module")
def reward() -> rewardc.Reward:
    return rewardc.load(REWARD)


@pytest.fixture(scope="module")
def wrapped(env: Any, reward: rewardc.Reward) -> playground.RewardWrapper:
    return playground.with_reward(env, reward, episode_length=EPISODE)


@pytest.fixture(scope="module")
def bare(wrapped: playground.RewardWrapper) -> tuple[Any, Any]:
    """The wrapped env's reset and step over N_ENVS envs, jitted once for the module."""
    return jax.jit(jax.vmap(wrapped.reset)), jax.jit(jax.vmap(wrapped.step))


def _rollout(bare: tuple[Any, Any], keys: jax.Array, actions: np.ndarray) -> list[Any]:
    reset, step = bare
    states = [reset(keys)]
    for a in actions:
        states.append(step(states[-1], jnp.asarray(a)))
    return states


def _actions(steps: int, seed: int) -> np.ndarray:
    """Swings of growing amplitude (the pole passes every stage of the machine) with noise."""
    rng = np.random.default_rng(seed)
    k = np.arange(steps)[:, None]
    swing = np.sign(np.sin(k / 3.0 + np.arange(N_ENVS)[None, :]))
    return np.clip(swing + rng.normal(0.0, 0.3, (steps, N_ENVS)), -1, 1)[..., None].astype(np.float32)


def _replay(
    reward: rewardc.Reward, wrapped: playground.RewardWrapper, states: list[Any], actions: np.ndarray
) -> list[rewardc.Evaluation]:
    """Each step's evaluation by the interpreter, with the memory kept here (one episode)."""
    memory: dict[str, np.ndarray] = {
        "u_prev": np.full(N_ENVS, 0.25),
        "best": np.full(N_ENVS, -1.0),
        "count": np.zeros(N_ENVS),
        "was_level": np.zeros(N_ENVS, bool),
        "swing": np.zeros(N_ENVS),
    }
    out = []
    for k, action in enumerate(actions):
        read = wrapped.inputs(states[k], states[k + 1], jnp.asarray(action))
        inputs = {name: np.asarray(v, np.float64) for name, v in read.items() if name not in MEMORY}
        inputs.update(memory)
        inputs["t"] = np.full(N_ENVS, float(k))
        inputs["ending"] = np.full(N_ENVS, k + 1 >= EPISODE)
        ev = reward.evaluate(**inputs)
        out.append(ev)
        memory = {**{name: np.asarray(v) for name, v in ev.state.items()}, "u_prev": action[:, 0].astype(np.float64)}
    return out


def _close(got: Any, want: Any, what: str) -> None:
    got, want = np.asarray(got, np.float64), np.asarray(want, np.float64)
    bad = np.abs(got - want) > TOL * np.maximum(1.0, np.abs(want))
    assert not bad.any(), f"{what}: got {got[bad][:5]}, want {want[bad][:5]}"


def test_the_memory_is_the_interpreters_replay_of_the_episode(
    reward: rewardc.Reward, wrapped: playground.RewardWrapper, bare: tuple[Any, Any]
) -> None:
    assert set(reward.term_names) >= {"swing", "rate", "progress", "level", "clock", "last"}
    actions = _actions(3 * EPISODE, seed=1)
    states = _rollout(bare, jax.random.split(jax.random.PRNGKey(0), N_ENVS), actions)
    want = _replay(reward, wrapped, states, actions)
    stages = set()
    for k, ev in enumerate(want):
        new = states[k + 1]
        _close(new.reward, ev.total, f"step {k}: total")
        for t in reward.term_names:
            _close(new.metrics[playground.metric_name(t)], ev.terms[t], f"step {k}: term {t}")
        kept = new.info[playground.MEMORY_KEY]
        for name, value in ev.state.items():
            _close(kept["inputs"][name], value, f"step {k}: state {name}")
        _close(kept["inputs"]["u_prev"], actions[k, :, 0], f"step {k}: previous action")
        stages.update(np.asarray(ev.state["swing"]).astype(int).tolist())
    # The machine left its first stage and reached its last; the latch was set in some envs and
    # not in others at some step.
    assert stages == {1, 2}, stages
    levels = np.array([ev.terms["level"] for ev in want])
    assert (levels == 0).any() and (levels == 1).any()


def test_an_auto_reset_starts_the_memory_again(
    reward: rewardc.Reward, wrapped: playground.RewardWrapper, bare: tuple[Any, Any]
) -> None:
    training = wrapper.wrap_for_brax_training(wrapped, episode_length=EPISODE, action_repeat=1)
    keys = jax.random.split(jax.random.PRNGKey(0), N_ENVS)
    episode = _actions(EPISODE, seed=2)
    actions = np.concatenate([episode, episode, episode[:3]])
    state = jax.jit(training.reset)(keys)
    step = jax.jit(training.step)
    rewards, terms = [], []
    for a in actions:
        state = step(state, jnp.asarray(a))
        rewards.append(np.asarray(state.reward))
        terms.append({t: np.asarray(state.metrics[playground.metric_name(t)]) for t in reward.term_names})
    # The first episode, bare, from the states the auto-reset wrapper resets to (it resets each
    # env with `vmap(split)(keys)[..., 1]`): what every episode must pay for the same actions.
    bare_states = _rollout(bare, jax.vmap(jax.random.split)(keys)[..., 1], episode)
    want = _replay(reward, wrapped, bare_states, episode)
    assert any(np.asarray(want[-1].terms["last"]) == 1)
    for k in range(len(actions)):
        ev = want[k % EPISODE]
        _close(rewards[k], ev.total, f"step {k} (step {k % EPISODE} of its episode): total")
        for t in reward.term_names:
            _close(terms[k][t], ev.terms[t], f"step {k} (step {k % EPISODE} of its episode): term {t}")


def test_a_reward_reading_the_episode_end_needs_its_length(env: Any, reward: rewardc.Reward) -> None:
    with pytest.raises(ValueError, match="episode_length"):
        playground.with_reward(env, reward)
