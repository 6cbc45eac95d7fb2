"""`rewardc.isaaclab`: a reward's terms as Isaac Lab `RewardTermCfg`-shaped entries.

Isaac Lab (`isaaclab` 2.3.2 from PyPI) does not import without Isaac Sim (its managers import
`omni.timeline`; docs/backends.md), so the entries are tested against `ContractManager` below,
which follows Isaac Lab's `RewardManager` as its source documents it: at construction, the check
of `ManagerBase._resolve_common_term_cfg` that a term's `params` are its function's arguments
after `env` (those without a default must be given); at each step, `compute(dt)` adds
`func(env, **params) * weight * dt` over the terms in order, skipping a term of weight 0. The env
is a stand-in with what the adapter reads: `num_envs`, `common_step_counter` (which
`ManagerBasedRLEnv.step` advances before the reward), and an observation manager with
`active_terms` and the resolved term configs.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
import torch

import rewardc
from rewardc import isaaclab as ril

SOURCE = """
reward reach_isaac
input ee: vec3
input goal: vec3
input joint_vel: vec4
input grasped: bool
param scale = 5
param threshold = 0.05
param sharpness = 0.2
let d = dist(ee, goal)
success d < threshold
term reach = 1 - tanh(scale * d)
term effort = -0.01 * dot(joint_vel, joint_vel)
term held = if grasped then tolerance(d, 0, threshold, 0.1, gaussian, sharpness) else 0
"""

NUM_ENVS = 6
DT = 0.02


@dataclass
class TermCfg:
    """Isaac Lab's `RewardTermCfg` fields (and `ObservationTermCfg`'s `func`/`params`)."""

    func: Any
    weight: float = 1.0
    params: dict[str, Any] = field(default_factory=dict)


class ObservationManager:
    def __init__(self, terms: dict[str, dict[str, TermCfg]]) -> None:
        self.active_terms = {group: list(t) for group, t in terms.items()}
        self._group_obs_term_cfgs = {group: list(t.values()) for group, t in terms.items()}


class Env:
    """The state of `NUM_ENVS` envs, advanced by `step` as `ManagerBasedRLEnv.step` does."""

    def __init__(self, seed: int, dtype: torch.dtype = torch.float64) -> None:
        self.num_envs = NUM_ENVS
        self.device = "cpu"
        self.common_step_counter = 0
        self.dtype = dtype
        self.gen = torch.Generator().manual_seed(seed)
        self.reads = 0
        self.observation_manager = ObservationManager(
            {"policy": {"target": TermCfg(func=lambda env, offset: env.goal + offset, params={"offset": 0.0})}}
        )
        self.randomize()

    def randomize(self) -> None:
        r = lambda *s: torch.rand(*s, generator=self.gen, dtype=torch.float64).to(self.dtype)  # noqa: E731
        self.ee = r(NUM_ENVS, 3)
        # half the envs near their goal, so `held` and the success condition take both values
        self.goal = self.ee + (r(NUM_ENVS, 3) - 0.5) * torch.tensor([0.02, 0.3, 0.02, 0.3, 0.02, 0.3])[:, None].to(
            self.dtype
        )
        self.joint_vel = (r(NUM_ENVS, 4) - 0.5) * 4
        self.grasped = r(NUM_ENVS) < 0.5

    def step(self) -> None:
        self.randomize()
        self.common_step_counter += 1


def readers() -> dict[str, ril.InputReader]:
    def ee(env: Env) -> torch.Tensor:
        env.reads += 1
        return env.ee

    return {
        "ee": ee,
        "goal": ril.observation_term("policy", "target"),
        "joint_vel": lambda env: env.joint_vel,
        "grasped": lambda env: env.grasped,
    }


class ContractManager:
    """Isaac Lab's `RewardManager` calling convention, with its check of each term's params."""

    def __init__(self, cfg: dict[str, TermCfg], env: Env) -> None:
        self.env = env
        self.terms = cfg
        for name, term in cfg.items():
            if not isinstance(term.weight, (float, int)):
                raise TypeError(f"weight of {name} is not a float or int")
            args = inspect.signature(term.func).parameters
            with_defaults = [a for a in args if args[a].default is not inspect.Parameter.empty]
            without = [a for a in args if args[a].default is inspect.Parameter.empty]
            ordered = without + with_defaults
            if len(ordered) > 1 and set(ordered[1:]) != set(list(term.params) + with_defaults):
                raise ValueError(f"the term '{name}' expects mandatory parameters: {without[1:]}")

    def compute(self, dt: float) -> torch.Tensor:
        total = torch.zeros(self.env.num_envs, dtype=torch.float64)
        for term in self.terms.values():
            if term.weight == 0.0:
                continue
            total += term.func(self.env, **term.params) * term.weight * dt
        return total


def interpreted(reward: rewardc.Reward, env: Env) -> rewardc.Evaluation:
    return reward.evaluate(
        ee=env.ee.double().numpy(),
        goal=env.goal.double().numpy(),
        joint_vel=env.joint_vel.double().numpy(),
        grasped=env.grasped.numpy(),
    )


@pytest.fixture
def reward() -> rewardc.Reward:
    return rewardc.loads(SOURCE)


def test_the_managers_reward_is_dt_times_the_files_total(reward: rewardc.Reward) -> None:
    cfg = ril.reward_term_cfgs(reward, readers(), TermCfg)
    assert list(cfg) == ["reach", "effort", "held"]
    assert all(t.weight == 1.0 and t.params == {} for t in cfg.values())
    env = Env(seed=0)
    manager = ContractManager(cfg, env)
    seen_held = set()
    for _ in range(20):
        env.step()
        got = manager.compute(DT)
        want = interpreted(reward, env)
        assert got.shape == (NUM_ENVS,) and got.dtype == torch.float64
        np.testing.assert_allclose(got.numpy(), DT * np.asarray(want.total), rtol=1e-12, atol=1e-15)
        for name, term in cfg.items():
            np.testing.assert_allclose(
                term.func(env).numpy(), np.asarray(want.terms[name]), rtol=1e-12, atol=1e-15, err_msg=name
            )
        seen_held |= {bool(v) for v in np.asarray(want.terms["held"]) != 0}
    assert seen_held == {True, False}


def test_weight_one_over_dt_gives_the_total(reward: rewardc.Reward) -> None:
    env = Env(seed=1)
    manager = ContractManager(ril.reward_term_cfgs(reward, readers(), TermCfg, weight=1 / DT), env)
    env.step()
    np.testing.assert_allclose(manager.compute(DT).numpy(), np.asarray(interpreted(reward, env).total), rtol=1e-12)


def test_inputs_are_read_and_the_reward_computed_once_per_step(reward: rewardc.Reward) -> None:
    env = Env(seed=2)
    manager = ContractManager(ril.reward_term_cfgs(reward, readers(), TermCfg), env)
    for k in range(1, 4):
        env.step()
        manager.compute(DT)
        assert env.reads == k  # three terms, one read of `ee` per step
    # Without the step counter every call computes (the state may have moved).
    del env.common_step_counter
    manager.compute(DT)
    assert env.reads == 3 + 3


def test_a_term_of_weight_zero_is_skipped_and_the_others_stay_right(reward: rewardc.Reward) -> None:
    cfg = ril.reward_term_cfgs(reward, readers(), TermCfg)
    cfg["reach"].weight = 0.0  # the first term: the manager never calls it
    env = Env(seed=3)
    manager = ContractManager(cfg, env)
    for _ in range(3):
        env.step()
        want = interpreted(reward, env)
        np.testing.assert_allclose(
            manager.compute(DT).numpy(),
            DT * (np.asarray(want.terms["effort"]) + np.asarray(want.terms["held"])),
            rtol=1e-12,
            atol=1e-15,
        )


def test_params_are_the_functions_keywords(reward: rewardc.Reward) -> None:
    terms = ril.reward_terms(reward, readers())
    sig = inspect.signature(terms["reach"].func)
    assert list(sig.parameters) == ["env", "scale", "threshold", "sharpness"]
    assert sig.parameters["scale"].default == 5.0
    # An override in the term's params, as a user writes it in a RewardTermCfg.
    cfg = ril.reward_term_cfgs(reward, readers(), TermCfg, params={"scale": 2.0})
    env = Env(seed=4)
    manager = ContractManager(cfg, env)
    env.step()
    want = interpreted(reward.with_params(scale=2.0), env)
    np.testing.assert_allclose(manager.compute(DT).numpy(), DT * np.asarray(want.total), rtol=1e-12)
    assert not np.allclose(np.asarray(want.total), np.asarray(interpreted(reward, env).total))
    # Two terms with different params each get their own: no stale result across them.
    cfg["reach"].params = {"scale": 9.0}
    ContractManager(cfg, env)
    np.testing.assert_allclose(
        cfg["reach"].func(env, **cfg["reach"].params).numpy(),
        np.asarray(interpreted(reward.with_params(scale=9.0), env).terms["reach"]),
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        cfg["effort"].func(env, **cfg["effort"].params).numpy(),
        np.asarray(want.terms["effort"]),
        rtol=1e-12,
    )


def test_bad_params_are_refused(reward: rewardc.Reward) -> None:
    cfg = ril.reward_term_cfgs(reward, readers(), TermCfg)
    cfg["held"].params = {"scael": 1.0}
    with pytest.raises(ValueError, match="the term 'held'"):
        ContractManager(cfg, Env(seed=5))
    with pytest.raises(TypeError, match="unknown param `scael`"):
        cfg["held"].func(Env(seed=5), scael=1.0)
    # Checked as the checker would: `tolerance`'s value_at_margin must lie in (0, 1) for a gaussian.
    with pytest.raises(rewardc.CompileError):
        ril.reward_terms(reward, readers(), params={"sharpness": 1.5})
    with pytest.raises(rewardc.CompileError):
        ril.reward_terms(reward, readers())["held"].func(Env(seed=5), sharpness=1.5)
    with pytest.raises(ValueError, match="finite number"):
        ril.reward_terms(reward, readers(), weight=float("nan"))


def test_every_input_needs_one_reader(reward: rewardc.Reward) -> None:
    r = readers()
    del r["grasped"]
    with pytest.raises(KeyError, match="input `grasped`"):
        ril.reward_terms(reward, r)
    with pytest.raises(KeyError, match="no input `gaol`"):
        ril.reward_terms(reward, {**readers(), "gaol": lambda env: env.goal})


def test_observation_terms_by_name() -> None:
    env = Env(seed=6)
    env.observation_manager._group_obs_term_cfgs["policy"][0].params = {"offset": 1.0}
    np.testing.assert_array_equal(ril.observation_term("policy", "target")(env).numpy(), (env.goal + 1.0).numpy())
    with pytest.raises(KeyError, match=r"no group `critic`.*policy"):
        ril.observation_term("critic", "target")(env)
    with pytest.raises(KeyError, match=r"no term `targt`.*target"):
        ril.observation_term("policy", "targt")(env)


def test_float32_state_gives_float32_terms(reward: rewardc.Reward) -> None:
    env = Env(seed=7, dtype=torch.float32)
    env.step()
    terms = ril.reward_terms(reward, readers())
    want = interpreted(reward, env)
    for name, term in terms.items():
        value = term.func(env)
        assert value.dtype == torch.float32 and value.shape == (NUM_ENVS,)
        np.testing.assert_allclose(value.numpy(), np.asarray(want.terms[name]), rtol=1e-5, atol=1e-6, err_msg=name)
