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

import numpy as np
import pytest

import rewardc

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

STATES = ("placed", "at_goal_steps", "reached", "task")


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
