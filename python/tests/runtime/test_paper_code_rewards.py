"""The paper-code rewards and the shaped reward against independent numpy implementations, and `rewardc check`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rewardc

REPO = Path(__file__).resolve().parents[3]
CODE = REPO / "rewards" / "paper-code"
SHAPED = REPO / "rewards" / "paper" / "axes_priority_shaped.reward"
SCALE = 1.6


def _batch(n: int = 512, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = np.array([1.0, 0.3, 0.35]), np.array([1.6, 1.2, 0.9])
    goal = rng.uniform(lo, hi, size=(n, 3))
    # half the achieved goals near the goal, so both success values occur
    near = goal + rng.normal(0, 0.03, size=(n, 3))
    far = rng.uniform(lo, hi, size=(n, 3))
    achieved = np.where(rng.random((n, 1)) < 0.5, near, far)
    return {"achieved": achieved, "goal": goal}


def _sparse(a: np.ndarray, g: np.ndarray) -> np.ndarray:
    return np.where(np.linalg.norm(a - g, axis=1) < 0.05, 0.0, -1.0)


def _weighted(w, v):
    return (w[0] * v[:, 0] + w[1] * v[:, 1]) + w[2] * v[:, 2]


EXPECTED = {
    "vanilla": lambda a, g: _sparse(a, g),
    "z_priority": lambda a, g: _sparse(a, g) - _weighted((0.1, 0.1, 1.0), np.abs(a - g) / SCALE),
    "axes_priority": lambda a, g: _sparse(a, g) - _weighted((1.0, 0.5, 0.1), np.abs(a - g) / SCALE),
    "manhattan": lambda a, g: (
        _sparse(a, g) - _weighted((1.0, 1.1, 1.2), (np.abs(a - g) / SCALE - 0.005 > 0).astype(float))
    ),
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_paper_code_reward_matches_the_description(name):
    reward = rewardc.load(CODE / f"{name}.reward")
    batch = _batch()
    ev = reward.evaluate(**batch)
    np.testing.assert_allclose(ev.total, EXPECTED[name](batch["achieved"], batch["goal"]), rtol=0, atol=1e-12)
    assert set(ev.success.tolist()) == {True, False}
    assert [i.source.kind for i in reward.inputs] == ["achieved_goal", "desired_goal"]  # the object, not the gripper


def test_scale_is_a_param_for_the_batch_norm():
    reward = rewardc.load(CODE / "axes_priority.reward")
    batch = _batch()
    twice = reward.with_params(scale=2 * SCALE).evaluate(**batch).terms["axes"]
    np.testing.assert_allclose(twice, reward.evaluate(**batch).terms["axes"] / 2, rtol=1e-12)


def test_shaped_reward_is_gamma_phi_next_minus_phi_prev():
    reward = rewardc.load(SHAPED)
    assert reward.params["gamma"] == 0.95
    batch = _batch()
    prev = batch["achieved"] + np.random.default_rng(1).normal(0, 0.02, size=batch["achieved"].shape)
    ev = reward.evaluate(**batch, **{"prev.achieved": prev})

    def phi(a):
        return -_weighted((10.0, 5.0, 1.0), np.abs(a - batch["goal"]))

    np.testing.assert_allclose(ev.terms["axes"], 0.95 * phi(batch["achieved"]) - phi(prev), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ev.total, _sparse(batch["achieved"], batch["goal"]) + ev.terms["axes"], atol=1e-12)


def test_every_shipped_paper_reward_passes_check(capfd):
    from rewardc import cli

    files = sorted(str(p) for p in [*CODE.glob("*.reward"), *(REPO / "rewards" / "paper").glob("*.reward")])
    assert cli.run(["check", *files]) == 0
