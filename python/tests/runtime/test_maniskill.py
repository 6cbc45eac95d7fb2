"""rewards/maniskill/PickCube-v1.reward against ManiSkill3's own PickCube-v1 dense reward.

ManiSkill's simulator does not start on this machine (SAPIEN finds no Vulkan device it supports;
docs/backends.md), so no env is stepped. What runs is the env's own code without the simulator:
`PickCubeEnv.compute_dense_reward` and `PickCubeEnv._get_obs_extra` called on a stand-in `self`
that holds the poses and joint velocities of a batch of states, and ManiSkill's
`flatten_state_dict` building the flat `state` observation from them as `BaseEnv.get_obs` does.
The `.reward` is computed with `rewardc.torch.compile` from that observation and info, read as its
`from` clauses say. Runs where `mani_skill` imports (`pip install mani-skill`, CPU torch).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import torch

import rewardc
import rewardc.torch
from conftest import REPO

pytest.importorskip("mani_skill", reason="ManiSkill3 is not installed (pip install mani-skill)")
from mani_skill.envs.tasks.tabletop.pick_cube import PickCubeEnv
from mani_skill.utils import common

N = 4096
GOAL_THRESH = 0.025  # PICK_CUBE_CONFIGS["panda"]["goal_thresh"]


def states(seed: int) -> tuple[SimpleNamespace, dict[str, torch.Tensor], torch.Tensor]:
    """A stand-in env `self` for N states, the `evaluate()` info of each, and the flat observation."""
    g = torch.Generator().manual_seed(seed)
    u = lambda *s: torch.rand(*s, generator=g)  # noqa: E731
    cube = torch.cat([u(N, 2) * 0.2 - 0.1, torch.full((N, 1), 0.02)], 1)
    # The TCP from on the cube to 0.3 m away, the goal from 0 to 0.06 m off the cube (inside and
    # outside goal_thresh), joint velocities from still (below 0.2 rad/s) to 2 rad/s.
    tcp = cube + (u(N, 3) - 0.5) * 0.6 * u(N, 1)
    goal = cube + (u(N, 3) - 0.5) * 0.07 * u(N, 1)
    qpos = u(N, 9) * 2 - 1
    qvel = (u(N, 9) * 2 - 1) * 2 * u(N, 1) ** 3
    quat = torch.nn.functional.normalize(u(N, 4) - 0.5, dim=1)

    def pose(p: torch.Tensor) -> SimpleNamespace:
        return SimpleNamespace(p=p, raw_pose=torch.cat([p, quat], 1))

    robot = SimpleNamespace(get_qvel=lambda: qvel, get_qpos=lambda: qpos)
    env = SimpleNamespace(
        cube=SimpleNamespace(pose=pose(cube)),
        goal_site=SimpleNamespace(pose=pose(goal)),
        agent=SimpleNamespace(tcp_pose=pose(tcp), robot=robot),
        robot_uids="panda",
        obs_mode="state",
    )
    # PickCubeEnv.evaluate, with the grasp (a contact query of the simulator) drawn at random.
    placed = torch.linalg.norm(goal - cube, axis=1) <= GOAL_THRESH
    static = torch.max(torch.abs(qvel[..., :-2]), 1)[0] <= 0.2
    info = {
        "success": placed & static,
        "is_obj_placed": placed,
        "is_robot_static": static,
        "is_grasped": u(N) < 0.5,
    }
    agent = {"qpos": qpos, "qvel": qvel}  # BaseAgent.get_proprioception (no controller state)
    obs = common.flatten_state_dict({"agent": agent, "extra": PickCubeEnv._get_obs_extra(env, info)}, use_torch=True)
    return env, info, obs


def inputs_from_sources(reward: rewardc.Reward, obs: torch.Tensor, info: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for inp in reward.inputs:
        src = inp.source
        assert src is not None, inp.name
        if src.kind == "observation":
            out[inp.name] = obs[:, src.start : src.end]
        elif src.kind == "info":
            out[inp.name] = info[str(src.key)]
        else:
            raise AssertionError(f"unexpected source {src}")
    return out


def test_pick_cube_reward_equals_the_envs() -> None:
    reward = rewardc.load(REPO / "rewards" / "maniskill" / "PickCube-v1.reward")
    f = rewardc.torch.compile(reward)
    for seed in range(3):
        env, info, obs = states(seed)
        assert obs.shape == (N, 42) and obs.dtype == torch.float32
        want = PickCubeEnv.compute_dense_reward(env, obs=obs, action=None, info=info)
        out = f(inputs_from_sources(reward, obs, info))
        assert out.total.dtype == torch.float32 and out.total.shape == (N,)
        # float32 norms and tanh in another order of operations: measured at most 4.8e-7 (4 ulps near 3).
        np.testing.assert_allclose(out.total.numpy(), want.numpy(), rtol=0, atol=1e-6)
        np.testing.assert_array_equal(out.success.numpy(), info["success"].numpy())
        # Every branch of the reward is taken: the success bonus, placed but not static, grasped
        # but not placed, neither.
        placed, grasped = info["is_obj_placed"], info["is_grasped"]
        assert int(info["success"].sum()) > 10
        assert int((placed & ~info["success"] & grasped).sum()) > 10
        assert int((grasped & ~placed).sum()) > 10 and int((~grasped & ~placed).sum()) > 10
        assert float(want.max()) == 5.0 and float(want[~info["success"]].max()) > 2.5
