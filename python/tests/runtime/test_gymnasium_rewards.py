"""Gymnasium's own rewards, reproduced: an independent numpy oracle for each environment.

For every environment of `rewards/gymnasium/` and `rewards/sb3/`, `ORACLES`
holds the reward written in numpy from the environment's source (Gymnasium
1.4, Gymnasium-Robotics 1.4, Stable-Baselines3 2.9), reading only what the
`.reward` file reads: the observation after the step, the observation before
it, the action and the step's `info`. Each oracle returns the reward's terms,
named after the components the environment reports in `info` (`forward` is
`info["reward_forward"]`, and so on).

The test runs each environment for `STEPS` steps with random actions that
reach half a range beyond the action space's bounds on either side, across
episode resets, and checks that the oracle's terms add up to the
environment's reward and equal its `info` components. The run is made once
per environment, through `rewardc.wrap` with the shipped `.reward` file, and
`Recorder` keeps each step as the environment itself returned it (below every
wrapper): the oracle is checked on those, the shipped file on what
`rewardc.wrap` returned for the same steps. Actions are float64 in
even episodes and the action space's float32 in odd ones: an environment that
squares a float32 action computes its control cost in float32 (its relative
error is about 1e-7), one that gets float64 computes in float64.

Measured on these runs (relative to the terms' magnitudes): the Fetch tasks,
BitFlippingEnv, MountainCarContinuous and InvertedPendulum match exactly (and
are held to that); with float64
actions every other environment but Pendulum matches to the last bit or
within 3e-16; with float32 actions the MuJoCo control costs differ by up to 1.1e-7;
Pendulum differs by up to 1.1e-7 with either, because its reward reads the
angle it only reports as float32 cos/sin. Two facts the observation alone
cannot give, and where the oracles get them: the forward rewards'
`x_velocity` is a finite difference of a position the default observation
leaves out (read from `info`), and Hopper's health check bounds joint
velocities at 100 while its observation clips them to 10 (a velocity of 100
or more would be missed; it did not occur here).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import rewardc
from conftest import REPO, register_fetch

register_fetch()

STEPS = 2_000

Terms = dict[str, float]


@dataclass(frozen=True)
class Step:
    """One transition `prev_obs --action--> obs` as a reward sees it."""

    prev_obs: Any
    action: np.ndarray
    obs: Any
    reward: float
    info: Mapping[str, Any]


@dataclass(frozen=True)
class Case:
    """An environment, how to make it, its oracle and how closely it can be matched."""

    env_id: str
    oracle: Callable[[Step], Terms]
    #: Keyword arguments for `gym.make` (the `.reward` file's comment says why any are needed).
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    #: Relative tolerance of the total and the terms when the action is float64.
    rtol: float = 1e-12
    #: Relative tolerance when the action is float32 (a float32 control cost).
    rtol32: float = 1e-6
    #: Whether the step reached the goal, for environments that report `info["is_success"]`.
    success: Callable[[Step], bool] | None = None
    #: Terms that take two values (paid or not): the run must see both, or it tested one branch.
    two_valued: tuple[str, ...] = ()
    #: The policy: `None` for uniform random actions beyond the bounds.
    policy: Callable[[np.random.Generator, Any, gym.spaces.Box], np.ndarray] | None = None
    #: Where the file lives under `rewards/`.
    family: str = "gymnasium"


# -- the oracles, from the environments' sources ------------------------------------------------


def _sumsq(a: np.ndarray) -> float:
    return float(np.sum(np.square(a)))


def _norm(v: np.ndarray) -> float:
    return float(np.linalg.norm(v))


def pendulum(s: Step) -> Terms:
    # `costs = angle_normalize(th)**2 + .1*thdot**2 + .001*u**2` from the state *before* the
    # step, with `u` clipped to the torque limit. The observation holds cos/sin of `th` and
    # `thdot` in float32, so `th` is recovered by atan2 to float32 precision.
    cos, sin, thdot = (float(x) for x in s.prev_obs)
    th = math.atan2(sin, cos)
    u = float(np.clip(float(s.action[0]), -2.0, 2.0))
    return {"state_cost": -(th * th + 0.1 * (thdot * thdot)), "ctrl": -(0.001 * (u * u))}


def mountain_car(s: Step) -> Terms:
    # 100 when the step ends at the goal (position >= 0.45 and velocity >= 0), minus
    # 0.1 * action**2 of the unclipped action.
    position, velocity = (float(x) for x in s.obs)
    goal = 100.0 if position >= float(np.float32(0.45)) and velocity >= 0.0 else 0.0
    return {"goal": goal, "ctrl": -0.1 * float(s.action[0]) ** 2}


def inverted_pendulum(s: Step) -> Terms:
    ok = bool(np.isfinite(s.obs).all()) and abs(float(s.obs[1])) <= 0.2
    return {"survive": 1.0 if ok else 0.0}


def reacher(s: Step) -> Terms:
    # v5 computes the distance after the step; obs[8:10] is fingertip - target in x, y
    # (both bodies sit at the same height, so the 3-D norm is the 2-D one).
    return {"dist": -_norm(s.obs[8:10]), "ctrl": -_sumsq(s.action)}


def pusher(s: Step) -> Terms:
    tips, obj, goal = s.obs[14:17], s.obs[17:20], s.obs[20:23]
    return {"near": -0.5 * _norm(obj - tips), "dist": -_norm(obj - goal), "ctrl": -0.1 * _sumsq(s.action)}


def swimmer(s: Step) -> Terms:
    return {"forward": float(s.info["x_velocity"]), "ctrl": -1e-4 * _sumsq(s.action)}


def half_cheetah(s: Step) -> Terms:
    return {"forward": float(s.info["x_velocity"]), "ctrl": -0.1 * _sumsq(s.action)}


def hopper(s: Step) -> Terms:
    # healthy: 0.7 < z, -0.2 < angle < 0.2, every entry of qpos[2:] and qvel in (-100, 100);
    # obs = qpos[1:] (z, angle, 3 joints) then qvel clipped to [-10, 10].
    obs = s.obs
    healthy = obs[0] > 0.7 and -0.2 < obs[1] < 0.2 and bool(np.all((obs[1:] > -100) & (obs[1:] < 100)))
    return {
        "forward": float(s.info["x_velocity"]),
        "ctrl": -1e-3 * _sumsq(s.action),
        "survive": 1.0 if healthy else 0.0,
    }


def ant(s: Step) -> Terms:
    # obs = qpos[2:] (13: z first), qvel (14), clipped cfrc_ext[1:] (78). The contact cost
    # sums cfrc_ext[0:] clipped, and the world body's cfrc_ext[0] is always zero.
    obs = s.obs
    healthy = bool(np.isfinite(obs[0:27]).all()) and 0.2 <= obs[0] <= 1.0
    return {
        "forward": float(s.info["x_velocity"]),
        "ctrl": -0.5 * _sumsq(s.action),
        "contact": -5e-4 * _sumsq(obs[27:105]),
        "survive": 1.0 if healthy else 0.0,
    }


def _goal_distance(s: Step) -> float:
    # Fetch's `goal_distance`: `norm(a - b, axis=-1)` (three squares added left to right).
    return float(np.linalg.norm(s.obs["achieved_goal"] - s.obs["desired_goal"], axis=-1))


def fetch_sparse(s: Step) -> Terms:
    d = _goal_distance(s)
    return {"sparse": -1.0 if d > 0.05 else 0.0}


def fetch_dense(s: Step) -> Terms:
    return {"dense": -_goal_distance(s)}


def fetch_success(s: Step) -> bool:
    return _goal_distance(s) < 0.05


def bit_flipping_success(s: Step) -> bool:
    return bool(np.array_equal(s.obs["achieved_goal"], s.obs["desired_goal"]))


def bit_flipping(s: Step) -> Terms:
    return {"sparse": 0.0 if np.array_equal(s.obs["achieved_goal"], s.obs["desired_goal"]) else -1.0}


def _pump(rng: np.random.Generator, obs: Any, space: gym.spaces.Box) -> np.ndarray:
    """Mountain car: push along the velocity (reaches the goal), with noise and beyond the bounds."""
    push = 1.0 if float(obs[1]) >= 0 else -1.0
    return np.array([push * rng.uniform(0.5, 1.6)])


def _flip_towards_goal(rng: np.random.Generator, obs: Any, space: gym.spaces.Box) -> np.ndarray:
    """Bit flipping: mostly random, sometimes flips exactly the wrong bits (reaches the goal)."""
    if rng.random() < 0.3:
        wrong = obs["achieved_goal"] != obs["desired_goal"]
        return np.where(wrong, 1.0, -1.0) * rng.uniform(0.1, 1.5, size=wrong.shape)
    return rng.uniform(-1.5, 1.5, size=space.shape)


FETCH = [f"Fetch{task}{dense}-v4" for task in ("Reach", "Push", "Slide", "PickAndPlace") for dense in ("", "Dense")]

CASES = [
    Case("Pendulum-v1", pendulum, rtol=1e-6, rtol32=1e-6),
    Case("MountainCarContinuous-v0", mountain_car, two_valued=("goal",), rtol=0, rtol32=0, policy=_pump),
    Case("InvertedPendulum-v5", inverted_pendulum, two_valued=("survive",), rtol=0, rtol32=0),
    Case("Reacher-v5", reacher),
    Case("Pusher-v5", pusher),
    Case("Swimmer-v5", swimmer),
    Case("Hopper-v5", hopper, two_valued=("survive",)),
    Case("HalfCheetah-v5", half_cheetah),
    Case("Ant-v5", ant, two_valued=("survive",)),
    # The goal-conditioned rewards are exact: no float32 and the same operations in the same order.
    *(
        Case(env_id, fetch_dense, success=fetch_success, rtol=0, rtol32=0)
        if "Dense" in env_id
        else Case(env_id, fetch_sparse, success=fetch_success, two_valued=("sparse",), rtol=0, rtol32=0)
        for env_id in FETCH
    ),
    Case(
        "BitFlippingEnv",
        bit_flipping,
        success=bit_flipping_success,
        two_valued=("sparse",),
        rtol=0,
        rtol32=0,
        policy=_flip_towards_goal,
        family="sb3",
    ),
]


def make_env(case: Case) -> gym.Env[Any, Any]:
    if case.env_id == "BitFlippingEnv":
        from stable_baselines3.common.envs import BitFlippingEnv

        return gym.wrappers.TimeLimit(BitFlippingEnv(n_bits=8, continuous=True), max_episode_steps=8)
    return gym.make(case.env_id, **case.kwargs)


def _is_float32_episode(episode: int) -> bool:
    return episode % 2 == 1


def run(case: Case, env: gym.Env[Any, Any], steps: int = STEPS, seed: int = 0) -> Iterator[tuple[Step, bool]]:
    """`steps` transitions across resets, each with whether its action was float32."""
    rng = np.random.default_rng(seed)
    space = env.action_space
    assert isinstance(space, gym.spaces.Box)
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    span = high - low
    obs, _ = env.reset(seed=seed)
    episode = 0
    for _ in range(steps):
        if case.policy is None:
            action = rng.uniform(low - 0.5 * span, high + 0.5 * span)
        else:
            action = case.policy(rng, obs, space)
        f32 = _is_float32_episode(episode)
        if f32:
            action = action.astype(np.float32)
        prev = obs
        obs, reward, terminated, truncated, info = env.step(action)
        yield Step(prev, action, obs, float(reward), info), f32
        if terminated or truncated:
            episode += 1
            obs, _ = env.reset()


def info_component(step: Step, term: str) -> float | None:
    """The environment's own value of a term, when its info reports it."""
    key = f"reward_{term}"
    return float(step.info[key]) if key in step.info else None


def assert_close(what: str, got: float, want: float, rtol: float, scale: float | None = None) -> None:
    """`got == want` to `rtol` relative to `scale` (default: the values themselves).

    A total is compared relative to the sum of its terms' magnitudes: when a
    forward reward and a control cost nearly cancel, a float32 cost's rounding
    is small next to the terms but not next to their difference.
    """
    scale = max(abs(want), abs(got)) if scale is None else scale
    assert abs(got - want) <= rtol * scale, f"{what}: {got!r} != {want!r} (|diff| / {scale:.3g} > {rtol:g})"


# -- one run per environment, seen below and above `rewardc.wrap` --------------------------------


def reward_path(case: Case) -> Path:
    return REPO / "rewards" / case.family / f"{case.env_id}.reward"


class Recorder(gym.Wrapper[Any, Any, Any, Any]):
    """Passes every call through, and keeps a copy of each step as the environment returned it."""

    def __init__(self, env: gym.Env[Any, Any]):
        super().__init__(env)
        self.steps: list[Step] = []
        self._obs: Any = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = copy.deepcopy(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        kept = copy.deepcopy(obs)
        self.steps.append(Step(self._obs, np.array(action, copy=True), kept, float(reward), copy.deepcopy(info)))
        self._obs = kept
        return obs, reward, terminated, truncated, info


class KeepEnvSuccess(gym.Wrapper[Any, Any, Any, Any]):
    """Keeps the environment's own `is_success` as `env_is_success` (`rewardc.wrap` writes its own)."""

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info)
        if "is_success" in info:
            info["env_is_success"] = info["is_success"]
        return obs, reward, terminated, truncated, info


@dataclass(frozen=True)
class Trajectory:
    """One run of `STEPS` steps: each step with whether its action was float32, as the environment returned
    it (`env`) and as `rewardc.wrap` with the shipped file returned it (`wrapped`; `None` without a file)."""

    case: Case
    env: list[tuple[Step, bool]]
    wrapped: list[tuple[Step, bool]] | None


@pytest.fixture(scope="module")
def trajectory(request: pytest.FixtureRequest) -> Trajectory:
    """The run of `request.param` (a `Case`), made once for the oracle's test and the shipped file's.

    Module-scoped and parametrized indirectly: pytest runs both tests of one environment one after the
    other and then drops its run.
    """
    case: Case = request.param
    recorder = Recorder(make_env(case))
    shipped = reward_path(case).exists()
    env = rewardc.wrap(KeepEnvSuccess(recorder), rewardc.load(reward_path(case))) if shipped else recorder
    wrapped = list(run(case, env))
    env.close()
    assert len(recorder.steps) == len(wrapped)
    steps = [(step, f32) for step, (_, f32) in zip(recorder.steps, wrapped, strict=True)]
    return Trajectory(case=case, env=steps, wrapped=wrapped if shipped else None)


@pytest.mark.parametrize("trajectory", CASES, ids=[c.env_id for c in CASES], indirect=True)
def test_numpy_oracle_reproduces_the_environment(trajectory: Trajectory) -> None:
    case = trajectory.case
    compared = set()
    float32_steps = successes = 0
    seen: dict[str, set[float]] = {name: set() for name in case.two_valued}
    for i, (step, f32) in enumerate(trajectory.env):
        rtol = case.rtol32 if f32 else case.rtol
        terms = case.oracle(step)
        total = sum(terms.values())
        scale = sum(abs(v) for v in terms.values())
        assert_close(f"{case.env_id} step {i}: total", total, step.reward, rtol, scale)
        for name, value in terms.items():
            env_value = info_component(step, name)
            if env_value is not None:
                assert_close(f"{case.env_id} step {i}: term `{name}`", value, env_value, rtol)
                compared.add(name)
        for name in case.two_valued:
            seen[name].add(terms[name])
        if case.success is not None:
            success = case.success(step)
            assert bool(step.info["is_success"]) == success, f"{case.env_id} step {i}: is_success"
            successes += success
        float32_steps += f32
    reported = {k[len("reward_") :] for k in step.info if k.startswith("reward_")}
    # Every component the environment reports is one of the oracle's terms, and was compared.
    assert reported == compared
    assert float32_steps > 0, "no float32 episode: the run never reset"
    assert all(len(values) == 2 for values in seen.values()), f"a branch never taken: {seen}"
    assert case.success is None or successes > 0, "the goal was never reached"


# -- the shipped `.reward` files through `rewardc.wrap` -----------------------------------------


SHIPPED = [c for c in CASES if reward_path(c).exists()]


@pytest.mark.parametrize("trajectory", SHIPPED, ids=[c.env_id for c in SHIPPED], indirect=True)
def test_shipped_reward_reproduces_the_environment(trajectory: Trajectory) -> None:
    case = trajectory.case
    assert trajectory.wrapped is not None
    compared = set()
    for i, (step, f32) in enumerate(trajectory.wrapped):
        rtol = case.rtol32 if f32 else case.rtol
        where = f"{case.env_id} step {i}"
        terms = step.info["reward_terms"]
        oracle = case.oracle(step)
        assert set(terms) == set(oracle), where
        scale = sum(abs(v) for v in terms.values())
        # The compiled total against the environment's own reward, ...
        assert_close(f"{where}: total", step.reward, step.info["env_reward"], rtol, scale)
        for name, value in terms.items():
            # ... each term against the component the environment reports, ...
            env_value = info_component(step, name)
            if env_value is not None:
                assert_close(f"{where}: term `{name}`", value, env_value, rtol)
                compared.add(name)
            # ... and against the numpy oracle (which computes a float32 action's cost in float32,
            # like the environment).
            assert_close(f"{where}: term `{name}` vs numpy", value, oracle[name], rtol)
        if case.success is not None:
            assert bool(step.info["is_success"]) == bool(step.info["env_is_success"]), f"{where}: is_success"
    assert compared == {k[len("reward_") :] for k in step.info if k.startswith("reward_") and k != "reward_terms"}


# -- MultiBinary goals (SB3's BitFlippingEnv) ---------------------------------------------------

BITS3 = """reward bit_flipping_3
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
success not (dist(achieved, goal) > 0)
term sparse = if success then 0 else -1
"""


def test_multibinary_goals_are_read_as_numbers() -> None:
    from stable_baselines3.common.envs import BitFlippingEnv

    env = rewardc.wrap(BitFlippingEnv(n_bits=3, continuous=True), rewardc.loads(BITS3))
    obs, _ = env.reset(seed=0)
    obs, r, _, _, info = env.step(np.where(obs["achieved_goal"] == 1, -1.0, 1.0))  # flip every 0 bit
    assert obs["achieved_goal"].tolist() == [1, 1, 1]
    assert (r, info["is_success"], info["env_reward"]) == (0.0, 1.0, 0.0)


def test_a_goal_space_that_is_not_a_vector_is_named() -> None:
    from stable_baselines3.common.envs import BitFlippingEnv

    env = BitFlippingEnv(n_bits=3, continuous=True, discrete_obs_space=True)
    with pytest.raises(rewardc.SourceError, match=r"`achieved_goal`, which is a Discrete space"):
        rewardc.wrap(env, rewardc.loads(BITS3))


def her_on_bit_flipping(reward: rewardc.Reward, n_bits: int, steps: int) -> Any:
    """SAC with `RewardHerReplayBuffer` on `BitFlippingEnv(continuous=True)`, trained for `steps` steps."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.envs import BitFlippingEnv

    from rewardc.her import RewardHerReplayBuffer

    env = rewardc.wrap(BitFlippingEnv(n_bits=n_bits, continuous=True), reward, her=True)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=RewardHerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        learning_starts=200,
        buffer_size=steps,
        batch_size=64,
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=0,
        device="cpu",
    )
    model.learn(steps)
    return model


def check_relabeled_rewards(model: Any, n_bits: int) -> None:
    """Every sampled reward, real and relabeled, is SB3's own `compute_reward` of the sample."""
    from stable_baselines3.common.envs import BitFlippingEnv

    buffer = model.replay_buffer
    np.random.seed(0)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
    samples = buffer.sample(1024)
    next_obs = {k: v.cpu().numpy() for k, v in samples.next_observations.items()}
    rewards = samples.rewards.cpu().numpy()[:, 0]
    own = BitFlippingEnv(n_bits=n_bits, continuous=True).compute_reward(
        next_obs["achieved_goal"], next_obs["desired_goal"], None
    )
    np.testing.assert_array_equal(rewards, own)
    # The relabeled part of the batch (after the real samples) reaches its goal often, the real part
    # rarely: the relabeling is what produced the zeros.
    n_real = 1024 - int(buffer.her_ratio * 1024)
    assert (rewards[n_real:] == 0).mean() > 0.2
    assert set(np.unique(rewards[n_real:])) == {-1.0, 0.0}


@pytest.mark.slow
def test_her_relabels_multibinary_goals() -> None:
    model = her_on_bit_flipping(rewardc.loads(BITS3), n_bits=3, steps=600)
    check_relabeled_rewards(model, n_bits=3)


@pytest.mark.slow
def test_her_trains_on_8_bit_flipping_with_the_shipped_reward() -> None:
    case = next(c for c in CASES if c.env_id == "BitFlippingEnv")
    # 600 steps (75 episodes of 8, 400 gradient steps from `learning_starts`), as for 3 bits: every sampled
    # reward is checked on its own, and 36% of the relabeled ones are zeros here (the test asks for 20%).
    model = her_on_bit_flipping(rewardc.load(reward_path(case)), n_bits=8, steps=600)
    check_relabeled_rewards(model, n_bits=8)


def test_every_environment_has_its_reward_file() -> None:
    missing = [str(reward_path(c).relative_to(REPO)) for c in CASES if not reward_path(c).exists()]
    assert missing == []
