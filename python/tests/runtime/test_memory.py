"""Rewards with memory in the hosts: `rewardc.wrap`, the gymnasium vector wrapper, the SB3 vector wrapper.

Each reward here reads the past (a latch, a counter, the previous action with and without `init`,
the episode's time and end, a reward machine). The sub-environments record every reset and step
they see (`Recorder`, inside the wrapper), and every episode they lived is replayed here, one
transition at a time, through `Reward.evaluate`: each state starts at the `init` written in this
file and takes the value the previous transition returned, the previous action starts at its
`init` written here (or zeros) and is the last action, `episode.step` counts the transitions since
the reset. Every transition the host reports (its reward, terms, success and `rewardc_inputs`)
must equal the replay's, bit for bit, in order, and the host must report exactly the recorded
transitions. The episodes are short and of different lengths per sub-environment, end by
termination and by truncation, so a memory that is not reset, is reset a step late or early, or
advanced on a step that is no transition, breaks the replay within a few steps.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from stable_baselines3.common.vec_env import DummyVecEnv

import rewardc
from rewardc.binding import INPUTS_INFO_KEY, RelabelError, SourceError
from rewardc.reward import Source
from vector_envs import ShortGoalEnv

# ShortGoalEnv's observation: position (0:3), the step count (3), the position's sum (4).

LATCH = """
reward latch
input pos: vec3 from observation[0:3]
input goal: vec3 from desired_goal
state near: bool init false next near or dist(pos, goal) < 0.8
term was = if near then 1 else 0
term now = if next.near then 2 else 0
success next.near
"""

COUNTER = """
reward counter
input x: scalar from observation[4:5]
param start = 2
state count: scalar init start next count + 1
state best: scalar init -100 next max(best, x)
term c = count
term improved = next.best - best
"""

PREV_ACTION = """
reward rate
input a: vec3 from action[0:3]
input a_prev: vec3 from prev.action[0:3]
input a1: scalar from prev.action[1:2]
term rate = -dot(a - a_prev, a - a_prev)
term second = a1
"""

PREV_ACTION_INIT = """
reward rate_init
input a: vec3 from action[0:3]
param w = 0.5
input a_prev: vec3 from prev.action[0:3] init vec(w, -w, 0.25)
input a2: scalar from prev.action[2:3] init -3
term rate = -dot(a - a_prev, a - a_prev)
term third = a2
"""

EPISODE = """
reward timed
input x: scalar from observation[4:5]
input t: scalar from episode.step
input ended: bool from episode.terminated
input cut: bool from episode.truncated
term late = -0.5 * t
term landing = if ended then 100 + x else 0
term timeout = if cut then -10 else 0
success ended
"""

MACHINE = """
reward staged
input x: scalar from observation[4:5]
input t: scalar from observation[3:4]
machine task {
    stage low pays -1
    stage high pays 0.5
    stage done
    low -> high when x > 0 pays 1
    high -> low when x < -0.5
    high -> done when t >= 3 pays 10
}
success next.task.done
"""


@dataclass(frozen=True)
class Case:
    source: str
    #: Each memory input's value at an episode's start, as the file declares it (written here, not read).
    init: dict[str, Any]


CASES = {
    "latch": Case(LATCH, {"near": False}),
    "counter": Case(COUNTER, {"count": 2.0, "best": -100.0}),
    "prev_action": Case(PREV_ACTION, {"a_prev": [0.0, 0.0, 0.0], "a1": 0.0}),
    "prev_action_init": Case(PREV_ACTION_INIT, {"a_prev": [0.5, -0.5, 0.25], "a2": -3.0}),
    "episode": Case(EPISODE, {}),
    "machine": Case(MACHINE, {"task": 0.0}),
}


# -- the recorded episodes and their replay --------------------------------------------------------


@dataclass
class Log:
    """What one sub-environment saw: `("reset", obs)` and `("step", action, next_obs, terminated, truncated)`."""

    events: list[tuple[Any, ...]] = field(default_factory=list)


class Recorder(gym.Wrapper[Any, Any, Any, Any]):
    """Records every reset and step of the environment it wraps into `log`."""

    def __init__(self, env: gym.Env[Any, Any], log: Log):
        super().__init__(env)
        self.log = log

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.log.events.append(("reset", _copy(obs)))
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, r, terminated, truncated, info = self.env.step(action)
        self.log.events.append(("step", np.array(action), _copy(obs), bool(terminated), bool(truncated)))
        return obs, r, terminated, truncated, info


def _copy(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: np.array(v) for k, v in obs.items()}


@dataclass
class Step:
    """One transition's results: what the replay computed, or what a host reported."""

    total: float
    terms: dict[str, float]
    success: bool | None
    #: The memory inputs' values (each state before the step, the previous action, `episode.*`).
    memory: dict[str, Any]


def _read(src: Source, ty: str, action: np.ndarray, next_obs: dict[str, np.ndarray]) -> Any:
    """An input read in one transition, as `docs/language.md` says where each source is."""
    if src.kind in ("desired_goal", "achieved_goal"):
        return next_obs[src.kind]
    vec = np.asarray(action, dtype=np.float64) if src.kind == "action" else next_obs["observation"]
    value = vec[src.start : src.end]
    return value if ty.startswith("vec") else value[0]


def replay(reward: rewardc.Reward, case: Case, log: Log) -> list[Step]:
    """Every transition of `log`, evaluated one at a time, with the memory kept here."""
    memory_names = [i.name for i in reward.inputs if i.source is not None and _is_memory(i.source)]
    out: list[Step] = []
    mem: dict[str, Any] = {}
    t = 0
    for event in log.events:
        if event[0] == "reset":
            mem = {k: np.asarray(v) for k, v in case.init.items()}
            t = 0
            continue
        _, action, next_obs, terminated, truncated = event
        inputs: dict[str, Any] = {}
        for inp in reward.inputs:
            src = inp.source
            assert src is not None
            if src.kind == "state" or (src.kind == "action" and src.prev):
                inputs[inp.name] = mem[inp.name]
            elif src.kind == "episode":
                inputs[inp.name] = {"step": float(t), "terminated": terminated, "truncated": truncated}[src.field]
            else:
                inputs[inp.name] = _read(src, inp.type, action, next_obs)
        ev = reward.evaluate(**inputs)
        out.append(
            Step(
                float(ev.total[0]),
                {k: float(v[0]) for k, v in ev.terms.items()},
                None if ev.success is None else bool(ev.success[0]),
                {k: inputs[k] for k in memory_names},
            )
        )
        for name, value in ev.state.items():
            mem[name] = value[0]
        for inp in reward.inputs:
            src = inp.source
            if src is not None and src.kind == "action" and src.prev:
                mem[inp.name] = _read(Source("action", src.start, src.end), inp.type, action, next_obs)
        t += 1
    return out


def _is_memory(src: Source) -> bool:
    return src.kind in ("state", "episode") or (src.kind == "action" and src.prev)


def assert_same(reported: list[Step], expected: list[Step], *, reward_dtype: type = float) -> None:
    assert len(reported) == len(expected)
    for k, (got, want) in enumerate(zip(reported, expected, strict=True)):
        where = f"transition {k}"
        assert got.total == reward_dtype(want.total), where
        assert got.terms == want.terms, where
        assert got.success == want.success, where
        assert got.memory.keys() == want.memory.keys(), where
        for name, value in want.memory.items():
            np.testing.assert_array_equal(np.asarray(got.memory[name], dtype=np.asarray(value).dtype), value, where)


def _check_episodes(logs: list[Log]) -> None:
    """The recorded episodes have what the tests need: several each, of different lengths, ended both ways."""
    ends = {"terminated": 0, "truncated": 0}
    lengths = set()
    for log in logs:
        n = 0
        for event in log.events:
            if event[0] == "reset":
                n = 0
            else:
                n += 1
                ends["terminated"] += event[3]
                ends["truncated"] += event[4]
                if event[3] or event[4]:
                    lengths.add(n)
    assert ends["terminated"] >= 2 and ends["truncated"] >= 2, ends
    assert len(lengths) >= 3, lengths


def _actions(rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    shape = (3,) if n is None else (n, 3)
    return rng.uniform(-1, 1, size=shape).astype(np.float32)


def _short(index: int, log: Log) -> gym.Env[Any, Any]:
    # Different maximum lengths per sub-environment; random terminations besides.
    return Recorder(ShortGoalEnv(max_steps=4 + 3 * index, end_p=0.15), log)


# -- rewardc.wrap --------------------------------------------------------------------------------


def _from_info(reward: rewardc.Reward, total: float, info: dict[str, Any]) -> Step:
    names = [i.name for i in reward.inputs if i.source is not None and _is_memory(i.source)]
    stored = info.get(INPUTS_INFO_KEY, {})
    return Step(
        total,
        dict(info["reward_terms"]),
        None if "is_success" not in info else bool(info["is_success"]),
        {k: stored[k] for k in names},
    )


@pytest.mark.parametrize("name", CASES)
def test_wrap_matches_the_replay(name: str) -> None:
    case = CASES[name]
    reward = rewardc.loads(case.source)
    log = Log()
    env = rewardc.wrap(_short(1, log), reward)
    rng = np.random.default_rng(0)
    reported = []
    env.reset(seed=3)
    for _ in range(120):
        _, r, terminated, truncated, info = env.step(_actions(rng))
        reported.append(_from_info(reward, r, info))
        if terminated or truncated:
            env.reset()
    _check_episodes([log])
    assert_same(reported, replay(reward, case, log))


def test_initial_state_and_memory_read_the_params() -> None:
    counter = rewardc.loads(COUNTER)
    assert [(s.name, s.type, s.stages) for s in counter.states] == [("count", "scalar", None), ("best", "scalar", None)]
    init = counter.with_params(start=7).initial_state(3)
    assert list(init) == ["count", "best"]
    np.testing.assert_array_equal(init["count"], [7.0, 7.0, 7.0])
    np.testing.assert_array_equal(init["best"], [-100.0] * 3)
    assert init["count"].dtype == np.float64 and init["count"].flags.c_contiguous

    rate = rewardc.loads(PREV_ACTION_INIT).with_params(w=2)
    assert rate.states == []
    assert rate.initial_state(2) == {}
    memory = rate.initial_memory(2)
    np.testing.assert_array_equal(memory["a_prev"], [[2.0, -2.0, 0.25]] * 2)
    np.testing.assert_array_equal(memory["a2"], [-3.0, -3.0])
    np.testing.assert_array_equal(rewardc.loads(PREV_ACTION).initial_memory(1)["a_prev"], [[0.0, 0.0, 0.0]])

    latch = rewardc.loads(LATCH).initial_state(2)
    assert latch["near"].dtype == np.bool_ and not latch["near"].any()
    machine = rewardc.loads(MACHINE)
    assert [(s.name, s.type, s.stages) for s in machine.states] == [("task", "scalar", ("low", "high", "done"))]
    np.testing.assert_array_equal(machine.initial_state(1)["task"], [0.0])


@pytest.mark.parametrize("name", CASES)
def test_the_written_inits_are_the_rewards(name: str) -> None:
    """The replay's `init` values, written in this file, are what the reward declares."""
    case = CASES[name]
    memory = rewardc.loads(case.source).initial_memory(1)
    assert memory.keys() == case.init.keys()
    for k, v in case.init.items():
        np.testing.assert_array_equal(memory[k][0], v)


def test_wrap_resets_the_memory_on_reset_before_the_episode_ends() -> None:
    """An episode cut short by the caller's `reset()` starts the next one from `init` too."""
    reward = rewardc.loads(COUNTER)
    env = rewardc.wrap(ShortGoalEnv(max_steps=50, end_p=0.0), reward)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(3, dtype=np.float32))
    env.reset()
    _, _, _, _, info = env.step(np.zeros(3, dtype=np.float32))
    assert info["reward_terms"]["c"] == 2.0
    assert info[INPUTS_INFO_KEY]["count"] == 2.0


# -- compute_reward ----------------------------------------------------------------------------


def test_compute_reward_refuses_a_stateful_reward() -> None:
    env = rewardc.wrap(ShortGoalEnv(), rewardc.loads(LATCH))
    obs, _ = env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(RelabelError, match=r"`near`.*rewardc\.her\.RewardHerReplayBuffer"):
        env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)


def test_compute_reward_from_the_stored_memory_when_no_state_reads_the_goal(monkeypatch: pytest.MonkeyPatch) -> None:
    """With the goal-dependence check saying no state depends on the goal, compute_reward recomputes every
    step's reward from the stored state, previous action and episode time."""
    import rewardc.wrappers

    source = """
reward mixed
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
input x: scalar from observation[4:5]
input a_prev: vec3 from prev.action[0:3]
input t: scalar from episode.step
input cut: bool from episode.truncated
state best: scalar init -100 next max(best, x)
state seen: bool init false next seen or x > 0
term d = -dist(achieved, goal)
term b = best + sum(a_prev) - 0.1 * t
term s = if seen and not cut then 1 else 0
"""
    reward = rewardc.loads(source)
    monkeypatch.setattr(rewardc.wrappers, "goal_dependent_states", lambda r: ())
    env = rewardc.wrap(ShortGoalEnv(max_steps=6, end_p=0.1), reward)
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    achieved, goals, infos, rewards = [], [], [], []
    for _ in range(40):
        obs, r, terminated, truncated, info = env.step(_actions(rng))
        achieved.append(obs["achieved_goal"])
        goals.append(obs["desired_goal"])
        infos.append(info)
        rewards.append(r)
        if terminated or truncated:
            env.reset()
    assert any(i[INPUTS_INFO_KEY]["seen"] for i in infos) and not all(i[INPUTS_INFO_KEY]["seen"] for i in infos)
    achieved_goals, own = np.asarray(achieved), np.asarray(goals)
    # The step's own goal gives every step's reward back, all transitions at once.
    np.testing.assert_array_equal(env.compute_reward(achieved_goals, own, infos), rewards)
    # Another goal changes only the goal's term.
    moved = env.compute_reward(achieved_goals, own + 1.0, infos)
    d_old = np.asarray([i["reward_terms"]["d"] for i in infos])
    d_new = -np.sqrt(np.sum((achieved_goals - (own + 1.0)) ** 2, axis=1))
    np.testing.assert_allclose(moved - np.asarray(rewards), d_new - d_old, atol=1e-12)


# -- the vector wrappers ----------------------------------------------------------------------

N_ENVS = 2
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]


def _vector_row(reward: rewardc.Reward, total: Any, infos: dict[str, Any], i: int) -> Step:
    """Row `i` of a gymnasium vector info dict, which must have the reward's information there."""
    names = [inp.name for inp in reward.inputs if inp.source is not None and _is_memory(inp.source)]
    assert infos["_reward_terms"][i]
    memory = {}
    if names:
        assert infos["_" + INPUTS_INFO_KEY][i]
        stored = infos[INPUTS_INFO_KEY]
        memory = {k: stored[k][i] for k in names}
    return Step(
        float(total),
        {k: float(infos["reward_terms"][k][i]) for k in reward.term_names},
        None if "is_success" not in infos else bool(infos["is_success"][i]),
        memory,
    )


def run_gym_vector(reward: Any, mode: AutoresetMode, steps: int, seed: int = 5) -> tuple[list[list[Step]], list[Log]]:
    """Steps a wrapped SyncVectorEnv of recorded sub-environments; each row's reported transitions."""
    logs = [Log() for _ in range(N_ENVS)]
    fns: list[Callable[[], gym.Env[Any, Any]]] = [lambda i=i: _short(i, logs[i]) for i in range(N_ENVS)]
    envs = rewardc.wrap(SyncVectorEnv(fns, autoreset_mode=mode), reward)
    rng = np.random.default_rng(seed)
    reported: list[list[Step]] = [[] for _ in range(N_ENVS)]
    envs.reset(seed=seed)
    reset_step = np.zeros(N_ENVS, dtype=bool)  # NEXT_STEP: the rows whose step is a reset, not a transition
    for _ in range(steps):
        _, rewards, terminations, truncations, infos = envs.step(_actions(rng, N_ENVS))
        done = np.logical_or(terminations, truncations)
        for i in range(N_ENVS):
            if reset_step[i]:
                assert not infos.get("_reward_terms", np.zeros(N_ENVS, dtype=bool))[i]
                continue
            where = infos["final_info"] if mode is AutoresetMode.SAME_STEP and done[i] else infos
            reported[i].append(_vector_row(reward, rewards[i], where, i))
        if mode is AutoresetMode.NEXT_STEP:
            reset_step = done
        elif mode is AutoresetMode.DISABLED and done.any():
            envs.reset(options={"reset_mask": done})
    return reported, logs


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
@pytest.mark.parametrize("name", CASES)
def test_gym_vector_matches_the_replay(name: str, mode: AutoresetMode) -> None:
    case = CASES[name]
    reward = rewardc.loads(case.source)
    reported, logs = run_gym_vector(reward, mode, steps=80)
    _check_episodes(logs)
    for i in range(N_ENVS):
        assert_same(reported[i], replay(reward, case, logs[i]))


def run_sb3(reward: Any, steps: int, seed: int = 5) -> tuple[list[list[Step]], list[Log]]:
    """Steps a wrapped DummyVecEnv of recorded sub-environments; each row's reported transitions."""
    logs = [Log() for _ in range(N_ENVS)]
    fns: list[Callable[[], gym.Env[Any, Any]]] = [lambda i=i: _short(i, logs[i]) for i in range(N_ENVS)]
    venv = rewardc.wrap(DummyVecEnv(fns), reward)
    venv.seed(seed)
    venv.reset()
    rng = np.random.default_rng(seed)
    names = [inp.name for inp in reward.inputs if inp.source is not None and _is_memory(inp.source)]
    reported: list[list[Step]] = [[] for _ in range(N_ENVS)]
    for _ in range(steps):
        _, rewards, _dones, infos = venv.step(_actions(rng, N_ENVS))
        for i, info in enumerate(infos):
            stored = info.get(INPUTS_INFO_KEY, {})
            reported[i].append(
                Step(
                    rewards[i],
                    dict(info["reward_terms"]),
                    None if "is_success" not in info else bool(info["is_success"]),
                    {k: stored[k] for k in names},
                )
            )
    return reported, logs


@pytest.mark.parametrize("name", CASES)
def test_sb3_vector_matches_the_replay(name: str) -> None:
    case = CASES[name]
    reward = rewardc.loads(case.source)
    reported, logs = run_sb3(reward, steps=80)
    _check_episodes(logs)
    for i in range(N_ENVS):
        # DummyVecEnv keeps rewards as float32.
        assert_same(reported[i], replay(reward, case, logs[i]), reward_dtype=np.float32)


# -- bool inputs -----------------------------------------------------------------------------

BOOLS = """
reward bools
input pos: vec3 from observation[0:3]
input goal: vec3 from desired_goal
input ended: bool from episode.terminated
input cut: bool from episode.truncated
state near: bool init false next near or dist(pos, goal) < 0.8
state flips: bool init true next not flips
term both = if near and flips then 1 else 0
term end = if ended or cut then 5 else 0
"""


class RecordingReward:
    """A reward that records the keyword arguments of every `evaluate` call."""

    def __init__(self, inner: rewardc.Reward):
        self.inner = inner
        self.calls: list[dict[str, Any]] = []

    name = property(lambda self: self.inner.name)
    inputs = property(lambda self: self.inner.inputs)
    term_names = property(lambda self: self.inner.term_names)
    states = property(lambda self: self.inner.states)

    def initial_memory(self, n: int, /) -> dict[str, np.ndarray]:
        return self.inner.initial_memory(n)

    def evaluate(self, /, **inputs: Any) -> Any:
        self.calls.append(inputs)
        return self.inner.evaluate(**inputs)


def _assert_bool_arrays(reward: RecordingReward, rows: int) -> None:
    bools = [i.name for i in reward.inputs if i.type == "bool"]
    assert len(bools) == 4 and reward.calls
    for call in reward.calls:
        for name in bools:
            value = call[name]
            assert type(value) is np.ndarray and value.dtype == np.bool_ and value.shape == (rows,), (name, value)


@pytest.mark.parametrize("host", ["wrap", *(m.name for m in MODES), "sb3"])
def test_bool_memory_inputs_reach_the_kernel_as_bool_arrays(host: str) -> None:
    inner = rewardc.loads(BOOLS)
    case = Case(BOOLS, {"near": False, "flips": True})
    reward = RecordingReward(inner)
    if host == "wrap":
        log = Log()
        env = rewardc.wrap(_short(0, log), reward)  # type: ignore[arg-type]
        rng = np.random.default_rng(2)
        env.reset(seed=2)
        reported = []
        for _ in range(60):
            _, r, terminated, truncated, info = env.step(_actions(rng))
            reported.append(_from_info(inner, r, info))
            if terminated or truncated:
                env.reset()
        assert_same(reported, replay(inner, case, log))
        _assert_bool_arrays(reward, 1)
        return
    if host == "sb3":
        rows, logs = run_sb3(reward, steps=60)
        dtype: type = np.float32
    else:
        rows, logs = run_gym_vector(reward, AutoresetMode[host], steps=60)
        dtype = float
    for i in range(N_ENVS):
        assert_same(rows[i], replay(inner, case, logs[i]), reward_dtype=dtype)
        # The stored bools are bools, not numbers that would compare equal to them.
        assert all(isinstance(s.memory["near"], (bool, np.bool_)) for s in rows[i])
    _assert_bool_arrays(reward, N_ENVS)


# -- what still cannot work --------------------------------------------------------------------


def test_a_host_without_memory_refuses_memory_inputs() -> None:
    from rewardc.binding import InputBinding

    env = ShortGoalEnv()
    for source in (LATCH, PREV_ACTION, EPISODE, MACHINE):
        reward = rewardc.loads(source)
        with pytest.raises(SourceError, match="persists across the steps of an episode"):
            InputBinding(reward, env.observation_space, env.action_space)
        InputBinding(reward, env.observation_space, env.action_space, memory=True)


def test_prev_action_beyond_the_action_space_is_a_source_error() -> None:
    reward = rewardc.loads("reward r\ninput a: vec2 from prev.action[2:4]\nterm t = sum(a)\n")
    with pytest.raises(SourceError, match=r"prev\.action\[2:4\].*only 3 values"):
        rewardc.wrap(ShortGoalEnv(), reward)


# -- real environments -------------------------------------------------------------------------


def test_the_fetch_reward_machine_through_wrap_equals_its_reference() -> None:
    """rewards/gymnasium/staged/FetchPickAndPlace-v4.reward in `rewardc.wrap` on FetchPickAndPlace-v4, three
    scripted episodes in one wrapped env: every step equals the machine written in plain Python
    (test_fetch_staged.reference), the stage starting at `reach` at every reset."""
    from conftest import register_fetch
    from test_fetch_staged import REWARD, STAGES, Scripted, reference

    register_fetch()
    env = rewardc.wrap(gym.make("FetchPickAndPlace-v4"), rewardc.load(REWARD))
    seen = set()
    for policy, seed in (("juggle", 5), ("scripted", 0), ("fumble", 2)):
        obs, _ = env.reset(seed=seed)
        act, stage, done = Scripted(policy), "reach", False
        while not done:
            obs, r, terminated, truncated, info = env.step(act(obs))
            want = reference(stage, obs["observation"], obs["achieved_goal"], obs["desired_goal"])
            assert info[INPUTS_INFO_KEY]["task"] == STAGES.index(stage)
            assert r == want["total"]
            assert info["reward_terms"] == {"sparse": want["sparse"], "task": want["task"]}
            assert info["is_success"] == float(want["success"])
            stage, done = want["stage"], terminated or truncated
            seen.add(stage)
    assert seen == set(STAGES)


def test_lunar_lander_through_the_hosts_equals_the_environments_reward() -> None:
    """rewards/gymnasium/LunarLanderContinuous-v3.reward (prev.observation, the action, episode.terminated)
    in `rewardc.wrap` over consecutive episodes, and in an SB3 DummyVecEnv of 2 envs, where SB3's `done`
    must become `episode.terminated`: every step's reward is the environment's (to the float32 observation,
    as test_lunar_lander.py finds), and every episode's last step pays the environment's +-100."""
    pytest.importorskip("Box2D", reason="Box2D is not installed: pip install -r python/requirements.txt")
    from conftest import REPO

    reward = rewardc.load(REPO / "rewards" / "gymnasium" / "LunarLanderContinuous-v3.reward")
    atol = 1e-4
    env = rewardc.wrap(gym.make("LunarLanderContinuous-v3"), reward)
    rng = np.random.default_rng(0)
    ends = []
    for episode in range(4):
        env.reset(seed=episode)
        done = False
        while not done:
            _, r, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
            assert abs(r - info["env_reward"]) <= atol
            assert info[INPUTS_INFO_KEY]["terminated"] == terminated
            done = terminated or truncated
        ends.append(r)
    assert all(abs(abs(e) - 100) <= atol for e in ends), ends

    venv = rewardc.wrap(DummyVecEnv([lambda: gym.make("LunarLanderContinuous-v3")] * 2), reward)
    venv.seed(0)
    venv.reset()
    done_rewards = []
    for _ in range(400):
        _, rewards, dones, infos = venv.step(rng.uniform(-1, 1, (2, 2)).astype(np.float32))
        for i, info in enumerate(infos):
            assert abs(float(rewards[i]) - info["env_reward"]) <= atol
            assert info[INPUTS_INFO_KEY]["terminated"] == (dones[i] and not info["TimeLimit.truncated"])
            if dones[i]:
                done_rewards.append(float(rewards[i]))
    assert len(done_rewards) >= 4 and all(abs(abs(e) - 100) <= atol for e in done_rewards), done_rewards
