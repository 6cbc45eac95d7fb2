"""rewards/robosuite/*.reward against robosuite's own shaped rewards, stepped through rewardc.wrap.

Each env is made once (robosuite 1.5.2, Panda, `reward_shaping=True`, no renderer), made a
Gymnasium env by `rewardc.robosuite.GymEnv` (robosuite's `GymWrapper` with MuJoCo's model and
data, and the finger pads' contacts in the info) and wrapped with its `.reward`. It runs a few
short episodes of random actions and one of a scripted policy that reaches the object, grasps
it and lifts it (PickPlaceCan: carries it over its bin and drops it in; Lift: comes down off the
cube's middle, so that one finger pad touches it before the other), and every step is
held to the env: the file's total to the env's reward, its `success` to `_check_success()`, and
its lets, read through a copy of the file with one term per let evaluated on the inputs
`rewardc.wrap` read, to `staged_rewards()` (PickPlaceCan) or to the env's own reach and
`_check_grasp` (Lift). robosuite's default hard reset rebuilds the simulator at every reset,
so the episodes also check the names bound once at wrap time against each rebuilt model.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
import robosuite

import rewardc
from conftest import REPO
from rewardc.binding import INPUTS_INFO_KEY
from rewardc.robosuite import GymEnv

#: Every value here is a handful of float64 operations on positions of about 1 (tanh, norms
#: taken by BLAS `dot` in numpy and left to right here): the two agree to a few ulp.
ATOL = 1e-12
RANDOM_EPISODES, RANDOM_STEPS = 2, 20
GRIP_SITE = "gripper0_right_grip_site"


def make(name: str) -> GymEnv:
    env = robosuite.make(
        name,
        robots="Panda",
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        reward_shaping=True,
        seed=0,
    )
    return GymEnv(env)


def scripted(env: GymEnv, body: str, waypoints: list[tuple[int, Callable[[np.ndarray], np.ndarray], float]]) -> Any:
    """A policy over steps: until each waypoint's step, move the grip site toward `target(object)`.

    The Panda's default controller takes a position change (clipped to [-1, 1]), a rotation
    change and the gripper (-1 open, 1 closed).
    """

    def act(t: int) -> np.ndarray:
        m, d = env.model, env.data
        grip = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, GRIP_SITE)]
        obj = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)]
        # The first waypoint not yet reached, the last one after the last.
        _, target, gripper = next((w for w in waypoints if t < w[0]), waypoints[-1])
        action = np.zeros(7)
        action[:3] = np.clip(10 * (target(obj.copy()) - grip), -1, 1)
        action[6] = gripper
        return action

    return act


def above(dz: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda obj: obj + np.array([0.0, 0.0, dz])


def at(x: float, y: float, z: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda obj: np.array([x, y, z])


def beside(dy: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda obj: obj + np.array([0.0, dy, 0.0])


def lifted_to(z: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda obj: np.array([obj[0], obj[1], z])


def probe(path: Any, lets: tuple[str, ...]) -> rewardc.Reward:
    """The file with one more term per let, `probe_NAME = NAME`, to read the lets' values."""
    text = path.read_text() + "".join(f"\nterm probe_{name} = {name}" for name in lets) + "\n"
    return rewardc.loads(text, name=f"{path.name} with probes")


def rollout(name: str, policy: Callable[[GymEnv], Callable[[int], np.ndarray]], steps: int) -> list[dict[str, Any]]:
    """Every step of the random episodes and the scripted one: the file's values and the env's."""
    path = REPO / "rewards" / "robosuite" / f"{name}.reward"
    gym_env = make(name)
    raw = gym_env.env
    wrapped = rewardc.wrap(gym_env, rewardc.load(path))
    lets = ("reach", "grasp", "lift", "hover") if name == "PickPlaceCan" else ("reach", "grasp")
    stages = probe(path, lets)
    rng = np.random.default_rng(0)
    out = []
    for episode in range(RANDOM_EPISODES + 1):
        wrapped.reset()
        scripted_policy = episode == RANDOM_EPISODES
        act = policy(gym_env) if scripted_policy else None
        for t in range(steps if scripted_policy else RANDOM_STEPS):
            action = act(t) if act is not None else rng.uniform(-1, 1, 7)
            _, total, _, _, info = wrapped.step(action)
            inputs = {k: np.asarray(v)[None] for k, v in info[INPUTS_INFO_KEY].items()}
            terms = stages.evaluate(**inputs).terms
            row = {
                "episode": episode,
                "total": total,
                "env_reward": info["env_reward"],
                "success": bool(info["is_success"]),
                "env_success": bool(raw._check_success()),
                "lets": {k: float(terms[f"probe_{k}"][0]) for k in lets},
                "pads": {k: v for k, v in info.items() if "_fingerpad_on_" in k},
            }
            if name == "PickPlaceCan":
                row["env_lets"] = dict(zip(lets, map(float, raw.staged_rewards()), strict=True))
            else:
                gripper = raw.robots[0].gripper
                d = raw._gripper_to_target(
                    gripper=gripper, target=raw.cube.root_body, target_type="body", return_distance=True
                )
                grasped = raw._check_grasp(gripper=gripper, object_geoms=raw.cube)
                row["env_lets"] = {"reach": float(1 - np.tanh(10.0 * d)), "grasp": 0.25 if grasped else 0.0}
            out.append(row)
    gym_env.close()
    return out


def pick_place_policy(env: GymEnv) -> Callable[[int], np.ndarray]:
    # Over the can, down, close, up, over the middle of its bin (target_bin_placements[3]), open, away.
    bin_x, bin_y = 0.1975, 0.4025
    return scripted(
        env,
        "Can_main",
        [
            (40, above(0.10), -1),
            (60, above(0.0), -1),
            (70, above(0.0), 1),
            (90, lifted_to(1.15), 1),
            (150, at(bin_x, bin_y, 1.15), 1),
            (160, at(bin_x, bin_y, 1.15), -1),
            (175, at(bin_x, bin_y, 1.3), -1),
        ],
    )


def lift_policy(env: GymEnv) -> Callable[[int], np.ndarray]:
    # Down beside the cube's middle (1.2 cm off in y, the axis the fingers close along), so that
    # closing touches it with one pad first and pushes it against the other; then up.
    return scripted(
        env,
        "cube_main",
        [(40, above(0.10), -1), (60, beside(0.012), -1), (75, beside(0.012), 1), (100, lifted_to(1.0), 1)],
    )


def check(rows: list[dict[str, Any]]) -> None:
    for i, row in enumerate(rows):
        where = f"step {i} (episode {row['episode']})"
        assert abs(row["total"] - row["env_reward"]) <= ATOL, (where, row)
        assert row["success"] == row["env_success"], (where, row)
        for k, value in row["lets"].items():
            assert abs(value - row["env_lets"][k]) <= ATOL, (where, k, row)


def test_pick_place_can() -> None:
    rows = rollout("PickPlaceCan", pick_place_policy, 175)
    check(rows)
    scripted_rows = [r["env_lets"] | {"reward": r["env_reward"]} for r in rows if r["episode"] == RANDOM_EPISODES]
    # Every stage, both branches of hover, and the can in its bin, in the scripted episode.
    assert any(r["grasp"] > 0 for r in scripted_rows)
    assert any(0.35 < r["lift"] < 0.5 for r in scripted_rows)  # grasped, on its way up
    assert any(r["grasp"] > 0 and r["hover"] > r["lift"] for r in scripted_rows)  # carried
    assert any(r["grasp"] == 0 and r["hover"] > 0.5 for r in scripted_rows)  # released over its bin
    assert any(r["reward"] == 1.0 for r in scripted_rows)  # in its bin
    assert any(r["success"] for r in rows)


def test_lift() -> None:
    rows = rollout("Lift", lift_policy, 100)
    check(rows)
    scripted_rows = [r for r in rows if r["episode"] == RANDOM_EPISODES]
    assert any(r["pads"]["left_fingerpad_on_cube"] != r["pads"]["right_fingerpad_on_cube"] for r in scripted_rows)
    assert any(r["env_lets"]["grasp"] > 0 and not r["success"] for r in scripted_rows)
    assert any(r["success"] and r["env_reward"] == 1.0 for r in scripted_rows)
