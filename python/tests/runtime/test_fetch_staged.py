"""rewards/gymnasium/staged/FetchPickAndPlace-v4.reward, the reward machine for pick and place, over rollouts.

FetchPickAndPlace-v4 is run with random actions and with a scripted pick-and-place policy
(above the object, down, close, carry to the goal), in a clean variant and a fumbling one that
leaves the object, lets go of it before lifting it and drops it in the air, so that every edge of
the machine is taken. Each episode is then replayed through `Reward.evaluate` one transition at
a time, as a host runs a reward with state: the stage before the step goes in as the input
`task`, the stage after it comes out in `Evaluation.state["task"]` and goes into the next step.
`reference` is the same staged reward written independently in plain Python from the file's
comments: every step's total, terms, stage and success must equal it, the sparse term must be
the env's own reward and `success` its `info["is_success"]`.

Beside the rollouts, every stage is evaluated once on each combination of what the guards read
(near or not, fingers closed or open, lifted or not, at the goal or not), which includes steps
no rollout meets. The mutants (a guard's threshold, an edge's condition, a stage's or an edge's
pay changed in the file's text) must each be caught: the test is only as good as its cover of
the machine.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pytest

import rewardc
from conftest import REPO, register_fetch

register_fetch()

REWARD = REPO / "rewards" / "gymnasium" / "staged" / "FetchPickAndPlace-v4.reward"
STAGES = ("reach", "grasp", "lift", "carry")

# -- the reference: the staged reward in plain Python ----------------------------------------------

#: What each stage pays per step; an edge pays the difference, so a step pays its end stage's value.
STAGE_PAY = {"reach": -0.375, "grasp": -0.25, "lift": -0.125, "carry": 0.0}


def reference(stage: str, obs: np.ndarray, achieved: np.ndarray, goal: np.ndarray) -> dict[str, Any]:
    """One transition: the stage before it and the observation after it -> stage after, terms, success."""
    to_object, object_z, fingers = obs[6:9], float(obs[5]), obs[9:11]
    near = float(np.sqrt(to_object[0] ** 2 + to_object[1] ** 2 + to_object[2] ** 2)) < 0.02
    width = float(fingers[0]) + float(fingers[1])
    held = near and width < 0.07
    lifted = object_z > 0.4249 + 0.025
    after = stage
    if stage == "reach" and near:
        after = "grasp"
    elif stage == "grasp":
        after = "lift" if held else "reach" if not near else stage
    elif stage == "lift":
        after = "carry" if held and lifted else "reach" if not held else stage
    elif stage == "carry" and not held:
        after = "reach"
    edge = 0.0 if after == stage else STAGE_PAY[after] - STAGE_PAY[stage]
    d = achieved - goal
    success = float(np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)) < 0.05
    sparse = 0.0 if success else -1.0
    task = STAGE_PAY[stage] + edge
    return {"stage": after, "sparse": sparse, "task": task, "total": sparse + task, "success": success}


# -- rollouts ----------------------------------------------------------------------------------------


@dataclass
class Episode:
    policy: str
    obs: list[np.ndarray] = field(default_factory=list)
    achieved: list[np.ndarray] = field(default_factory=list)
    goal: list[np.ndarray] = field(default_factory=list)
    reward: list[float] = field(default_factory=list)
    is_success: list[bool] = field(default_factory=list)


class Scripted:
    """Above the object with the fingers open, down onto it, close, then to the goal.

    `fumble` first leaves the object once reached, then lets go of it before lifting it, then
    lifts it; `juggle` lifts it, drops it from the air and picks it up again.
    """

    PLANS: ClassVar[dict[str, list[str]]] = {
        "scripted": ["above", "down", "close", "carry"],
        "fumble": ["above", "down", "away", "above", "down", "close", "open", "close", "carry"],
        "juggle": ["above", "down", "close", "carry", "drop", "above", "down", "close", "carry"],
    }

    def __init__(self, policy: str) -> None:
        self.plan = self.PLANS[policy]
        self.phase, self.ticks, self.lifted = 0, 0, False

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        o = obs["observation"]
        grip, obj, goal = o[0:3], o[3:6], obs["desired_goal"]
        name = self.plan[self.phase]
        fingers, target, done = 1.0, grip, False
        if name == "above":
            target = obj + np.array([0.0, 0.0, 0.06])
            done = np.linalg.norm(target - grip) < 0.01
        elif name == "down":
            target = obj
            done = np.linalg.norm(target - grip) < 0.008
        elif name == "away":
            target = obj + np.array([0.0, 0.0, 0.08])
            done = grip[2] > obj[2] + 0.05
        elif name in ("close", "open"):
            fingers, target, done = (-1.0 if name == "close" else 1.0), obj, self.ticks >= 3
        elif name == "carry":
            # Lift it first, then to the goal, never lower than 3.5 cm above the table: a goal on the
            # table is reached with the object held above it (within 5 cm). The fumbling plan drops it
            # on the way.
            fingers = -1.0
            self.lifted = self.lifted or obj[2] > 0.46
            target = np.append(goal[:2], max(goal[2], 0.46)) if self.lifted else obj + np.array([0.0, 0.0, 0.05])
            done = self.more_phases() and obj[2] > 0.5
        elif name == "drop":
            # Stop in the air, then let go.
            fingers = -1.0 if self.ticks < 4 else 1.0
            target, done = grip, self.ticks >= 8
        self.ticks += 1
        if done and self.more_phases():
            self.phase, self.ticks, self.lifted = self.phase + 1, 0, False
        return np.append(np.clip((target - grip) * 10.0, -1.0, 1.0), fingers)

    def more_phases(self) -> bool:
        return self.phase + 1 < len(self.plan)


def rollout(policy: str, seed: int) -> Episode:
    env = gym.make("FetchPickAndPlace-v4")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    act = Scripted(policy) if policy != "random" else None
    episode = Episode(policy)
    done = False
    while not done:
        action = rng.uniform(-1.0, 1.0, 4) if act is None else act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        episode.obs.append(obs["observation"].astype(np.float64))
        episode.achieved.append(obs["achieved_goal"].astype(np.float64))
        episode.goal.append(obs["desired_goal"].astype(np.float64))
        episode.reward.append(float(reward))
        episode.is_success.append(bool(info["is_success"]))
        done = terminated or truncated
    env.close()
    return episode


#: (policy, seed): seeds 1 and 6 put the goal in the air, seed 0 on the table.
ROLLOUTS = [
    ("scripted", 0),
    ("scripted", 1),
    ("scripted", 6),
    ("fumble", 2),
    ("juggle", 5),
    ("random", 3),
    ("random", 4),
]


@pytest.fixture(scope="module")
def episodes() -> list[Episode]:
    return [rollout(policy, seed) for policy, seed in ROLLOUTS]


# -- the replay --------------------------------------------------------------------------------------


def evaluate(
    reward: rewardc.Reward, stage: float, obs: np.ndarray, achieved: np.ndarray, goal: np.ndarray
) -> dict[str, Any]:
    """One transition through `reward.evaluate`: the stage before it in, the stage after it out."""
    out = reward.evaluate(
        to_object=obs[6:9], object=obs[3:6], fingers=obs[9:11], achieved=achieved, goal=goal, task=stage
    )
    return {
        "stage_before": stage,
        "stage": float(out.state["task"][0]),
        "sparse": float(out.terms["sparse"][0]),
        "task": float(out.terms["task"][0]),
        "total": float(out.total[0]),
        "success": bool(out.success[0]),
    }


def replay(reward: rewardc.Reward, episode: Episode) -> list[dict[str, Any]]:
    """The episode through `reward.evaluate`, one transition at a time, the stage carried by hand."""
    stage, steps = 0.0, []
    for obs, achieved, goal in zip(episode.obs, episode.achieved, episode.goal, strict=True):
        steps.append(evaluate(reward, stage, obs, achieved, goal))
        stage = steps[-1]["stage"]
    return steps


def corners() -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """Every stage with every combination of what the guards and `success` read, one transition each.

    The gripper 5 mm or 3 cm from the object, the fingers closed on it or open, the object on the
    table or 5.5 cm above it, the goal 1 cm or 20 cm away. Some of these the rollouts never meet:
    the object lifted but not held while the machine is in `lift` (it would have to be thrown).
    """
    cases = []
    for stage in STAGES:
        for gap in (0.005, 0.03):
            for width in (0.048, 0.1):
                for z in (0.4249, 0.48):
                    for away in (0.01, 0.2):
                        obs = np.zeros(25)
                        obs[3:6] = (1.3, 0.75, z)
                        obs[0:3] = obs[3:6] - np.array([gap, 0.0, 0.0])
                        obs[6:9] = obs[3:6] - obs[0:3]
                        obs[9:11] = width / 2
                        cases.append((stage, obs, obs[3:6].copy(), obs[3:6] + np.array([0.0, away, 0.0])))
    return cases


def differences(got: dict[str, Any], want: dict[str, Any]) -> dict[str, tuple[Any, Any]]:
    wanted = {**want, "stage": float(STAGES.index(want["stage"]))}
    return {k: (got[k], wanted[k]) for k in ("stage", "sparse", "task", "total", "success") if got[k] != wanted[k]}


def mismatches(reward: rewardc.Reward, episodes: list[Episode]) -> list[str]:
    """Every step (of the rollouts, then of `corners`) where the compiled reward and the reference disagree."""
    found = []
    for e, episode in enumerate(episodes):
        stage = "reach"
        for t, got in enumerate(replay(reward, episode)):
            want = reference(stage, episode.obs[t], episode.achieved[t], episode.goal[t])
            diff = differences(got, want)
            if diff or got["stage_before"] != STAGES.index(stage):
                found.append(f"episode {e} ({episode.policy}) step {t}: {diff}")
                break  # the stages part ways: the rest of the episode says nothing more
            stage = want["stage"]
    for stage, obs, achieved, goal in corners():
        diff = differences(
            evaluate(reward, STAGES.index(stage), obs, achieved, goal), reference(stage, obs, achieved, goal)
        )
        if diff:
            found.append(f"from `{stage}` with {obs[6:11].round(3).tolist()}, object z {obs[5]}: {diff}")
    return found


def test_every_step_equals_the_reference(episodes: list[Episode]) -> None:
    assert mismatches(rewardc.load(REWARD), episodes) == []


def test_the_sparse_term_and_success_are_the_envs(episodes: list[Episode]) -> None:
    reward = rewardc.load(REWARD)
    for episode in episodes:
        for got, env_reward, is_success in zip(
            replay(reward, episode), episode.reward, episode.is_success, strict=True
        ):
            assert got["sparse"] == env_reward and got["success"] == is_success


def test_the_rollouts_take_every_edge_and_reach_the_goal_carrying(episodes: list[Episode]) -> None:
    reward = rewardc.load(REWARD)
    edges: set[tuple[str, str]] = set()
    carried_to_goal = 0
    for episode in episodes:
        steps = replay(reward, episode)
        edges |= {(STAGES[int(s["stage_before"])], STAGES[int(s["stage"])]) for s in steps}
        carried_to_goal += any(s["stage"] == STAGES.index("carry") and s["success"] for s in steps)
    taken = {(a, b) for a, b in edges if a != b}
    assert taken == {
        ("reach", "grasp"),
        ("grasp", "lift"),
        ("grasp", "reach"),
        ("lift", "carry"),
        ("lift", "reach"),
        ("carry", "reach"),
    }
    # Each clean scripted episode ends holding the object at the goal.
    assert carried_to_goal >= 3


def test_the_random_episodes_stay_out_of_the_last_stages(episodes: list[Episode]) -> None:
    reward = rewardc.load(REWARD)
    for episode in (e for e in episodes if e.policy == "random"):
        assert max(s["stage"] for s in replay(reward, episode)) < STAGES.index("lift")


#: Changes to the file's text, each of which computes something else on some step of the rollouts.
MUTANTS = [
    ("param reach_radius = 0.02", "param reach_radius = 0.03"),
    ("param closed_max = 0.07", "param closed_max = 0.09"),
    ("param lift_height = 0.025", "param lift_height = 0.1"),
    ("grasp -> reach when not near", "grasp -> reach when not held"),
    ("lift -> reach when not held", "lift -> grasp when not held"),
    ("lift -> carry when held and lifted", "lift -> carry when lifted"),
    ("carry -> reach when not held pays -0.375", "carry -> reach when not held pays -0.25"),
    ("stage lift pays -0.125", "stage lift pays -0.1875"),
    ("reach -> grasp when near pays 0.125", "reach -> grasp when near pays 0.25"),
    ("stage carry\n", "stage carry pays -0.0625\n"),
]


@pytest.mark.parametrize(("before", "after"), MUTANTS, ids=[re.sub(r"\W+", "_", a).strip("_") for a, _ in MUTANTS])
def test_a_changed_guard_or_pay_is_caught(episodes: list[Episode], before: str, after: str) -> None:
    text = REWARD.read_text()
    assert text.count(before) == 1, before
    assert mismatches(rewardc.loads(text.replace(before, after)), episodes) != []
