"""HER for rewards with memory: which states depend on the goal, and the buffer that recomputes them.

`Reward.goal_dependent_states` is the analysis crate's answer, read here on
the reward the buffer's property test uses. The property: for random
episodes in 2 environments, a buffer that has wrapped around (old episodes
overwritten) and the same buffer after a pickle round trip, every reward
`RewardHerReplayBuffer.sample` returns, real or relabeled, equals the reward
of its episode replayed from the start with the sample's goal through
`Reward.evaluate` one step at a time, each state fed back by hand. The
buffer is filled with `add()` and the infos `rewardc.wrap` writes (every
input the memory supplies under `rewardc_inputs`), made here by the same
step-at-a-time replay with the episode's own goal.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field

import numpy as np
import pytest
from gymnasium import spaces

import rewardc
from rewardc.binding import INPUTS_INFO_KEY, RelabelError
from rewardc.her import RewardHerReplayBuffer

# A latch and a counter over the goal, a machine whose guard reads the goal, and a latch over
# the gripper alone (goal-independent: relabeling takes it as stored).
MEMORY = """reward memory
input grip: vec3 from observation[0:3]
input object: vec3 from achieved_goal
input goal: vec3 from desired_goal
input t: scalar from episode.step
input a_prev: vec2 from prev.action[0:2]
let near = dist(grip, object) < 0.3
let at_goal = dist(object, goal) < 0.3
state placed: bool init false next placed or at_goal
state at_goal_steps: scalar init 0 next if at_goal then at_goal_steps + 1 else at_goal_steps
state reached: bool init false next reached or near
machine task {
    stage reach pays -1
    stage carry pays -0.5
    stage done
    reach -> carry when near
    carry -> done when at_goal pays 1
    carry -> reach when not near
}
term placed_bonus = if next.placed then 1 else 0
term dwell = 0.1 * at_goal_steps
term reach = if next.reached then 0.25 else 0
term late = -0.01 * t
term smooth = -0.1 * dot(a_prev, a_prev)
success next.task.done
"""

# Each state's value at an episode's start, and the previous action's (written out: the test's own
# account of the file, not the buffer's).
INIT: dict[str, object] = {
    "placed": False,
    "at_goal_steps": 0.0,
    "reached": False,
    "task": 0.0,
    "a_prev": np.zeros(2),
}
STATES = ("placed", "at_goal_steps", "reached", "task")
# observation: the gripper (0:3), an id per transition (3), padding (4:6).
OBS_SPACE = spaces.Dict(
    {
        "observation": spaces.Box(-10.0, 10.0, (6,), np.float32),
        "achieved_goal": spaces.Box(-10.0, 10.0, (3,), np.float32),
        "desired_goal": spaces.Box(-10.0, 10.0, (3,), np.float32),
    }
)
ACT_SPACE = spaces.Box(-1.0, 1.0, (2,), np.float32)


@dataclass
class Episode:
    """One synthetic episode as the wrapped environment saw it (float32, as the buffer stores it)."""

    obs: list[dict[str, np.ndarray]] = field(default_factory=list)
    next_obs: list[dict[str, np.ndarray]] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)


def step_inputs(episode: Episode, t: int, goal: np.ndarray) -> dict[str, np.ndarray]:
    """The inputs of step `t` that the transition holds (the memory's are the caller's)."""
    nxt = episode.next_obs[t]
    return {
        "grip": nxt["observation"][:3].astype(np.float64),
        "object": nxt["achieved_goal"].astype(np.float64),
        "goal": np.asarray(goal, dtype=np.float64),
        "t": np.float64(t),
    }


def replay(reward: rewardc.Reward, episode: Episode, goal: np.ndarray, upto: int) -> list[tuple[float, dict]]:
    """Steps 0..upto of `episode` for `goal`, one `evaluate` each, the states fed back by hand: per step the
    total (float32, as the buffer returns it) and the memory's inputs before the step."""
    memory: dict[str, object] = dict(INIT)
    out = []
    for t in range(upto + 1):
        ev = reward.evaluate(**step_inputs(episode, t, goal), **memory)
        out.append((np.float32(ev.total[0]), dict(memory, t=np.float64(t))))
        memory = {name: ev.state[name][0] for name in STATES}
        memory["a_prev"] = episode.actions[t].astype(np.float64)
    return out


class Filler:
    """Random episodes in `n_envs` environments, added to a buffer as SB3 and rewardc.wrap would add them."""

    def __init__(self, reward: rewardc.Reward, n_envs: int, seed: int):
        self.reward = reward
        self.rng = np.random.default_rng(seed)
        self.n_envs = n_envs
        #: Every transition by its id: (env's episode, step index).
        self.by_id: dict[int, tuple[Episode, int, np.ndarray]] = {}
        self.next_id = 0
        #: The id of each environment's last transition (the observation before its next step).
        self.last_id: dict[int, int] = {}
        self.current = [self._new_episode() for _ in range(n_envs)]

    def _new_episode(self) -> tuple[Episode, np.ndarray, int, np.ndarray, np.ndarray]:
        length = int(self.rng.integers(2, 14))
        goal = self.rng.uniform(0, 1, 3).astype(np.float32)
        grip = self.rng.uniform(0, 1, 3).astype(np.float32)
        obj = self.rng.uniform(0, 1, 3).astype(np.float32)
        return Episode(), goal, length, grip, obj

    def _obs(self, grip: np.ndarray, obj: np.ndarray, goal: np.ndarray, ident: float) -> dict[str, np.ndarray]:
        o = np.zeros(6, np.float32)
        o[:3], o[3] = grip, ident
        return {"observation": o, "achieved_goal": obj.copy(), "desired_goal": goal.copy()}

    def add(self, buffer: RewardHerReplayBuffer) -> None:
        """One step in every environment."""
        obs: dict[str, np.ndarray] = {}
        nxt: dict[str, np.ndarray] = {}
        rows = []
        for env in range(self.n_envs):
            episode, goal, length, grip, obj = self.current[env]
            t = len(episode.actions)
            before = self._obs(grip, obj, goal, -1.0 if t == 0 else float(self.last_id[env]))
            # A random walk, so the latches, the counter and the machine move.
            grip = (grip + self.rng.normal(0, 0.15, 3)).astype(np.float32)
            obj = (obj + self.rng.normal(0, 0.1, 3)).astype(np.float32)
            ident = self.next_id
            self.next_id += 1
            after = self._obs(grip, obj, goal, float(ident))
            action = self.rng.uniform(-1, 1, 2).astype(np.float32)
            episode.obs.append(before)
            episode.next_obs.append(after)
            episode.actions.append(action)
            self.by_id[ident] = (episode, t, goal)
            total, memory = replay(self.reward, episode, goal, t)[-1]
            rows.append((before, after, action, total, t + 1 == length, memory))
            self.current[env] = (episode, goal, length, grip, obj)
            self.last_id[env] = ident
        for key in ("observation", "achieved_goal", "desired_goal"):
            obs[key] = np.stack([r[0][key] for r in rows])
            nxt[key] = np.stack([r[1][key] for r in rows])
        actions = np.stack([r[2] for r in rows])
        rewards = np.array([r[3] for r in rows], np.float32)
        dones = np.array([r[4] for r in rows])
        # As rewardc.wrap writes them: the inputs beyond the goals, the memory's among them.
        infos = [{INPUTS_INFO_KEY: {**r[5], "grip": r[1]["observation"][:3].astype(np.float64)}} for r in rows]
        buffer.add(obs, nxt, actions, rewards, dones, infos)
        for env in range(self.n_envs):
            if dones[env]:
                self.current[env] = self._new_episode()

    def fill(self, buffer: RewardHerReplayBuffer, steps: int) -> None:
        for _ in range(steps):
            self.add(buffer)


def buffer_for(reward: rewardc.Reward, size: int, n_envs: int) -> RewardHerReplayBuffer:
    return RewardHerReplayBuffer(
        size,
        OBS_SPACE,
        ACT_SPACE,
        device="cpu",
        n_envs=n_envs,
        reward=reward,
        actions_are_scaled=False,
        n_sampled_goal=4,
        goal_selection_strategy="future",
    )


def check_samples(buffer: RewardHerReplayBuffer, filler: Filler, reward: rewardc.Reward, batch: int) -> int:
    """Every reward of one `sample(batch)` against the step-at-a-time replay; returns how many were relabeled."""
    samples = buffer.sample(batch)
    ids = samples.next_observations["observation"][:, 3].numpy().astype(int)
    goals = samples.next_observations["desired_goal"].numpy()
    got = samples.rewards.numpy().reshape(-1)
    relabeled = 0
    for ident, goal, value in zip(ids, goals, got, strict=True):
        episode, t, own_goal = filler.by_id[int(ident)]
        relabeled += not np.array_equal(goal, own_goal)
        want = replay(reward, episode, goal, t)[-1][0]
        assert value == want, (int(ident), t, goal, value, want)
    return relabeled


def test_evaluate_sequences_equals_each_sequence_stepped_through_evaluate() -> None:
    reward = rewardc.loads(MEMORY)
    rng = np.random.default_rng(0)
    lengths = np.array([9, 6, 6, 2, 1])
    steps, count = int(lengths[0]), len(lengths)
    inputs = {
        "grip": rng.random((steps, count, 3)),
        "object": rng.random((steps, count, 3)),
        "goal": np.broadcast_to(rng.random((count, 3)), (steps, count, 3)),
        "t": np.broadcast_to(np.arange(steps, dtype=float).reshape(-1, 1), (steps, count)),
        "a_prev": rng.uniform(-1, 1, (steps, count, 2)),
        # The goal-independent latch as stored (random); the carried states' rows after step 0 are
        # garbage, which must not be read.
        "reached": rng.random((steps, count)) < 0.5,
        "placed": np.ones((steps, count), bool),
        "at_goal_steps": np.full((steps, count), 1e9),
        "task": np.full((steps, count), 7.0),
    }
    inputs["placed"][0], inputs["at_goal_steps"][0], inputs["task"][0] = False, 0.0, 0.0
    carried = reward.goal_dependent_states
    ev = reward.evaluate_sequences(inputs, lengths, carried)
    for b, length in enumerate(lengths):
        state = {name: inputs[name][0, b] for name in carried}
        for t in range(length):
            row = {name: v[t, b] for name, v in inputs.items() if name not in carried}
            step = reward.evaluate(**row, **state)
            state = {name: step.state[name][0] for name in carried}
        assert ev.total[b] == step.total[0]
        assert ev.success is not None and step.success is not None and ev.success[b] == step.success[0]
        for name in STATES:
            assert ev.state[name][b] == step.state[name][0], name
    with pytest.raises(ValueError, match="must not increase"):
        reward.evaluate_sequences({k: v[:1, :2] for k, v in inputs.items()}, [1, 2], carried)
    with pytest.raises(ValueError, match="input `grip`"):
        reward.evaluate_sequences(dict(inputs, grip=inputs["grip"][:, :2]), lengths, carried)


def test_goal_dependent_states_are_those_whose_update_reads_the_goal() -> None:
    reward = rewardc.loads(MEMORY)
    assert reward.goal_dependent_states == ("placed", "at_goal_steps", "task")
    # The same from the IR alone, as a pickle or a SubprocVecEnv worker rebuilds it.
    assert rewardc.from_ir(reward.ir).goal_dependent_states == reward.goal_dependent_states
    stateless = rewardc.loads(
        "reward r\ninput a: vec3 from achieved_goal\ninput g: vec3 from desired_goal\nterm t = -dist(a, g)\n"
    )
    assert stateless.goal_dependent_states == ()
    # A state over the achieved goal before and after the step reads what the agent did, not the goal.
    moved = rewardc.loads(
        "reward r\ninput a: vec3 from achieved_goal\ninput b: vec3 from prev.achieved_goal\n"
        "input g: vec3 from desired_goal\nstate moved: scalar init 0 next moved + dist(a, b)\n"
        "term t = next.moved - dist(a, g)\n"
    )
    assert moved.goal_dependent_states == ()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_relabeled_rewards_equal_the_episode_replayed_with_the_new_goal(seed: int) -> None:
    reward = rewardc.loads(MEMORY)
    # 2 envs, 60 rows each: 150 steps overwrite the oldest episodes (wrapped around, and cut).
    buffer = buffer_for(reward, 60, 2)
    filler = Filler(reward, 2, seed)
    filler.fill(buffer, 150)
    assert buffer.full
    np.random.seed(seed)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
    relabeled = sum(check_samples(buffer, filler, reward, 64) for _ in range(4))
    assert relabeled > 100  # her_ratio 0.8 of 256 samples, minus goals equal to the stored one
    # A pickle round trip (what save_replay_buffer/load_replay_buffer do) keeps what was stored.
    loaded = pickle.loads(pickle.dumps(buffer))
    for name, column in buffer.memory.items():
        np.testing.assert_array_equal(loaded.memory[name], column)
    np.random.seed(seed + 100)  # noqa: NPY002
    check_samples(loaded, filler, reward, 256)
    # ... and goes on: more episodes added after the load, sampled again.
    filler.fill(loaded, 40)
    check_samples(loaded, filler, reward, 256)


def test_a_buffer_not_yet_full_pickles_its_memory() -> None:
    reward = rewardc.loads(MEMORY)
    buffer = buffer_for(reward, 500, 2)
    filler = Filler(reward, 2, 7)
    filler.fill(buffer, 40)
    loaded = pickle.loads(pickle.dumps(buffer))
    assert not loaded.full
    for name, column in buffer.memory.items():
        np.testing.assert_array_equal(loaded.memory[name], column)
    np.random.seed(3)  # noqa: NPY002
    check_samples(loaded, filler, reward, 256)


def test_relabeling_leaves_the_goal_independent_state_as_stored() -> None:
    # Only `reached` (over the gripper and the object) is kept: nothing is replayed, and a stored
    # value the episode would not give is what the relabeled reward reads.
    only = rewardc.loads(
        "reward only\ninput grip: vec3 from observation[0:3]\ninput object: vec3 from achieved_goal\n"
        "input goal: vec3 from desired_goal\nstate reached: bool init false next reached or dist(grip, object) < 0.3\n"
        "term reach = if reached then 1 else 0\nterm place = -dist(object, goal)\n"
    )
    assert only.goal_dependent_states == ()
    buffer = buffer_for(only, 50, 1)
    space = OBS_SPACE
    for t in range(10):
        o = {k: np.zeros((1, *s.shape), np.float32) for k, s in space.spaces.items()}
        o["observation"][0, 3] = t
        info = {INPUTS_INFO_KEY: {"reached": t % 2 == 1, "grip": np.zeros(3)}}
        buffer.add(o, o, np.zeros((1, 2), np.float32), np.zeros(1, np.float32), np.array([t == 9]), [info])
    rows = np.arange(10)
    goals = np.ones((10, 3), np.float32)
    got = buffer.compute_rewards(rows, np.zeros(10, int), goals)
    np.testing.assert_array_equal(got, np.float32((rows % 2 == 1) - np.sqrt(3.0)))


def test_a_transition_without_the_memory_inputs_is_refused() -> None:
    buffer = buffer_for(rewardc.loads(MEMORY), 50, 1)
    o = {k: np.zeros((1, *s.shape), np.float32) for k, s in OBS_SPACE.spaces.items()}
    with pytest.raises(RelabelError, match="rewardc_inputs"):
        buffer.add(o, o, np.zeros((1, 2), np.float32), np.zeros(1, np.float32), np.array([False]), [{}])


# FetchReach: the gripper is the achieved goal. A latch and a machine over the goal, a counter of
# steps near the goal, a goal-independent latch over the gripper's height, the previous action.
FETCH = """reward fetch_memory
input grip: vec3 from observation[0:3]
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
input a_prev: vec4 from prev.action[0:4]
input t: scalar from episode.step
let close = dist(achieved, goal) < 0.15
state reached: bool init false next reached or close
state near_steps: scalar init 0 next if close then near_steps + 1 else near_steps
state high: bool init false next high or grip.z > 0.6
machine task {
    stage away pays -1
    stage near pays -0.5
    stage done
    away -> near when close
    near -> away when not close
    near -> done when dist(achieved, goal) < 0.05 pays 1
}
term latch = if next.reached then 1 else 0
term dwell = 0.05 * near_steps
term lift = if high then 0.1 else 0
term smooth = -0.01 * dot(a_prev, a_prev) - 0.001 * t
"""


def _fetch_reach() -> object:
    import gymnasium as gym

    from conftest import register_fetch

    register_fetch()
    return rewardc.wrap(gym.make("FetchReach-v4"), rewardc.loads(FETCH))


def _collect(buffer_class: type, n_envs: int, steps: int, buffer_size: int, **kwargs: object) -> object:
    """A SAC's replay buffer after `steps` random steps per env of FetchReach wrapped with FETCH."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    model = SAC(
        "MultiInputPolicy",
        DummyVecEnv([_fetch_reach] * n_envs),
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future", **kwargs),
        learning_starts=10**9,
        buffer_size=buffer_size,
        seed=0,
        device="cpu",
    )
    model.learn(steps * n_envs)
    return model.replay_buffer


def test_rewardc_wrap_on_fetch_reach_fills_a_buffer_whose_relabeled_rewards_replay_the_episode() -> None:
    """End to end: the infos come from rewardc.wrap on a real env, through SAC's collection (2 envs,
    SB3's rescaled actions, a buffer wrapped around). Each sampled reward is checked against the episode
    replayed from the buffer's own stored rows through `Reward.evaluate`, one step at a time."""
    reward = rewardc.loads(FETCH)
    assert reward.goal_dependent_states == ("reached", "near_steps", "task")
    buffer = _collect(RewardHerReplayBuffer, 2, 130, 200)
    assert isinstance(buffer, RewardHerReplayBuffer) and buffer.full
    space = buffer.action_space
    np.random.seed(0)  # noqa: NPY002 (SB3's HER sampling draws from numpy's global generator)
    samples = buffer.sample(128)
    stored_next = buffer.next_observations["observation"].reshape(-1, buffer.next_observations["observation"].shape[-1])
    got = samples.rewards.numpy().reshape(-1)
    relabeled = 0
    for k in range(128):
        row = int(np.flatnonzero((stored_next == samples.next_observations["observation"][k].numpy()).all(axis=1))[0])
        env, at = row % 2, row // 2
        start = int(buffer.ep_start[at, env])
        goal = samples.next_observations["desired_goal"][k].numpy().astype(np.float64)
        relabeled += not np.array_equal(goal, buffer.next_observations["desired_goal"][at, env])
        memory: dict[str, object] = {"reached": False, "near_steps": 0.0, "high": False, "task": 0.0}
        a_prev = np.zeros(4)
        for t in range((at - start) % buffer.buffer_size + 1):
            r = (start + t) % buffer.buffer_size
            nxt = {
                key: buffer.next_observations[key][r, env].astype(np.float64)
                for key in ("observation", "achieved_goal")
            }
            ev = reward.evaluate(
                grip=nxt["observation"][:3],
                achieved=nxt["achieved_goal"],
                goal=goal,
                a_prev=a_prev,
                t=float(t),
                **memory,
            )
            memory = {name: ev.state[name][0] for name in memory}
            # SB3 stores the action rescaled to [-1, 1]; the env got it mapped back (unscale_action).
            a_prev = space.low + 0.5 * (buffer.actions[r, env].astype(np.float64) + 1.0) * (space.high - space.low)
        assert got[k] == np.float32(ev.total[0]), (k, row)
    assert relabeled > 50
    # Replayed with their own goals, the stored episodes give what rewardc.wrap returned at step time.
    valid = np.flatnonzero(buffer.ep_length.reshape(-1) > 0)
    rows, envs = valid // 2, valid % 2
    own = buffer.next_observations["desired_goal"][rows, envs]
    np.testing.assert_array_equal(buffer.compute_rewards(rows, envs, own), buffer.rewards[rows, envs])


def test_sb3s_plain_her_buffer_refuses_a_reward_with_goal_dependent_state() -> None:
    from stable_baselines3.her import HerReplayBuffer

    buffer = _collect(HerReplayBuffer, 1, 60, 100, copy_info_dict=True)
    with pytest.raises(RelabelError, match=r"`reached`, `near_steps`, `task`.*RewardHerReplayBuffer"):
        buffer.sample(16)  # type: ignore[attr-defined]
