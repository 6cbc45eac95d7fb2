"""rewards/playground/action_rate/*.reward against MuJoCo Playground's own `_cost_action_rate`.

Go1JoystickFlatTerrain pays the first-order form (`sum((act - last_act)^2)`), Go1Getup the
second-order one (plus `sum((act - 2 * last_act + last_last_act)^2)`); the env keeps both
previous actions in `state.info`, zeros after `reset`. Here the actions of a few episodes, the
previous ones as the env keeps them, and Playground's functions called on them (they read
nothing of the env), in float64, against the files: equal, and the scales the files declare
are the env configs'.
"""

from __future__ import annotations

import numpy as np
import pytest

import rewardc

from .conftest import REWARDS

jax = pytest.importorskip("jax")
joystick = pytest.importorskip("mujoco_playground._src.locomotion.go1.joystick")
getup = pytest.importorskip("mujoco_playground._src.locomotion.go1.getup")

EPISODE = 50


@pytest.fixture(scope="module")
def actions() -> dict[str, np.ndarray]:
    """Six episodes of random actions, with the previous action and the one before it as the env keeps them."""
    rng = np.random.default_rng(0)
    act = rng.uniform(-1.5, 1.5, (6 * EPISODE, 12))
    last, last_last = np.zeros_like(act), np.zeros_like(act)
    for t in range(len(act)):
        k = t % EPISODE  # the step within its episode
        if k >= 1:
            last[t] = act[t - 1]
        if k >= 2:
            last_last[t] = act[t - 2]
    return {"act": act, "last_act": last, "last_last_act": last_last}


def test_the_first_order_rate_is_go1_joysticks(actions: dict[str, np.ndarray]) -> None:
    reward = rewardc.load(REWARDS / "action_rate" / "Go1Joystick.reward")
    scale = joystick.default_config().reward_config.scales.action_rate
    assert reward.params["scale"] == scale
    with jax.enable_x64(True):
        ref = [scale * float(joystick.Joystick._cost_action_rate(None, a, b, None))
               for a, b in zip(actions["act"], actions["last_act"], strict=True)]  # fmt: skip
    out = reward.evaluate(act=actions["act"], last_act=actions["last_act"])
    np.testing.assert_allclose(out.terms["action_rate"], ref, rtol=1e-13, atol=0)


def test_the_second_order_rate_is_go1_getups(actions: dict[str, np.ndarray]) -> None:
    reward = rewardc.load(REWARDS / "action_rate" / "Go1Getup.reward")
    scale = getup.default_config().reward_config.scales.action_rate
    assert reward.params["scale"] == scale
    with jax.enable_x64(True):
        ref = [
            scale * float(getup.Getup._cost_action_rate(None, a, {"last_act": b, "last_last_act": c}))
            for a, b, c in zip(actions["act"], actions["last_act"], actions["last_last_act"], strict=True)
        ]
    # The state's value before each step is an input named like the state.
    out = reward.evaluate(**actions)
    np.testing.assert_allclose(out.terms["action_rate"], ref, rtol=1e-13, atol=0)
