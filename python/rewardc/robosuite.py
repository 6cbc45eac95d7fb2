"""robosuite environments for :func:`rewardc.wrap`: MuJoCo state by name, and the gripper's contacts.

::

    import robosuite, rewardc, rewardc.robosuite

    env = robosuite.make("PickPlaceCan", robots="Panda", reward_shaping=True, has_renderer=False,
                         has_offscreen_renderer=False, use_camera_obs=False)
    env = rewardc.wrap(rewardc.robosuite.GymEnv(env), rewardc.load("rewards/robosuite/PickPlaceCan.reward"))

robosuite's own ``GymWrapper`` makes a robosuite env a Gymnasium env, but MuJoCo's ``MjModel`` and
``MjData`` stay behind robosuite's simulator object (``env.sim.model._model`` and
``env.sim.data._data`` in robosuite 1.5), where :func:`rewardc.wrap` does not look: it reads
MuJoCo state from ``env.unwrapped.model`` and ``env.unwrapped.data``, as a Gymnasium MuJoCo env
has them (robosuite's ``GymWrapper.unwrapped`` is the robosuite env, whose ``model`` is its MJCF
task). :class:`GymEnv` is robosuite's ``GymWrapper`` with ``unwrapped`` itself, as a Gymnasium
env's is, and with ``model`` and ``data`` MuJoCo's. robosuite's
default hard reset builds a new simulator from the same model file at every ``reset``, so both
are looked up at each access; the names a reward reads resolve to the same indices in every
rebuilt model.

Contacts have no source in the language. robosuite's grasp check (``_check_grasp``) holds when
a geom of the gripper's ``left_fingerpad`` group and a geom of its ``right_fingerpad`` group
each touch a geom of the objects checked. :class:`GymEnv` adds to every step's info, for each
object ``O`` of the task that has contact geoms, ``left_fingerpad_on_O`` and
``right_fingerpad_on_O``: robosuite's own ``check_contact`` of that pad group with ``O``'s
contact geoms (``left_fingerpad_on_Can``, ``right_fingerpad_on_cube``). A ``.reward`` reads them
as ``info.NAME`` inputs and combines them as the env's reward does
(``rewards/robosuite/*.reward``).
"""

from __future__ import annotations

from typing import Any

import mujoco
from robosuite.wrappers.gym_wrapper import GymWrapper

__all__ = ["GymEnv"]

#: The gripper's geom groups whose contacts :class:`GymEnv` reports, as robosuite names them.
PAD_GROUPS = ("left_fingerpad", "right_fingerpad")


class GymEnv(GymWrapper):  # type: ignore[misc]
    """robosuite's ``GymWrapper`` with MuJoCo's ``model`` and ``data``, and the finger pads' contacts.

    ``env`` is a robosuite env with one robot of one gripper (a single arm); ``keys`` and
    ``flatten_obs`` are ``GymWrapper``'s. ``step`` adds ``PAD_on_OBJECT`` (a bool) to the info for
    each pad group of :data:`PAD_GROUPS` and each object of ``env.model.mujoco_objects`` that has
    contact geoms.
    """

    def __init__(self, env: Any, keys: list[str] | None = None, flatten_obs: bool = True) -> None:
        super().__init__(env, keys=keys, flatten_obs=flatten_obs)
        grippers = env.robots[0].gripper
        if len(env.robots) != 1 or not isinstance(grippers, dict) or len(grippers) != 1:
            raise ValueError(
                f"rewardc.robosuite.GymEnv reports the contacts of one robot with one gripper; "
                f"{type(env).__name__} has {len(env.robots)} robot(s), the first with grippers "
                f"{sorted(grippers) if isinstance(grippers, dict) else grippers}"
            )
        (gripper,) = grippers.values()
        self._pads = [(name, list(gripper.important_geoms[name])) for name in PAD_GROUPS]
        self._objects = [(obj.name, list(obj.contact_geoms)) for obj in env.model.mujoco_objects if obj.contact_geoms]

    @property
    def unwrapped(self) -> GymEnv:
        """This env, the Gymnasium env at the bottom of any Gymnasium wrappers around it.

        robosuite's wrapper returns the robosuite env here; a Gymnasium wrapper (``rewardc.wrap``)
        reads ``env.unwrapped.model`` and ``.data``, which this class has. robosuite's attributes
        are still reached through it (``env.unwrapped.sim``, ``.robots``), by ``GymWrapper``'s
        forwarding to the robosuite env.
        """
        return self

    @property
    def model(self) -> mujoco.MjModel:
        """The simulator's ``mujoco.MjModel`` (robosuite's MJCF task is ``self.env.model``)."""
        return self.env.sim.model._model

    @property
    def data(self) -> mujoco.MjData:
        """The simulator's ``mujoco.MjData``, after the last step."""
        return self.env.sim.data._data

    def contacts(self) -> dict[str, bool]:
        """``PAD_on_OBJECT`` for every pad group and object, in the simulator's current contacts."""
        check = self.env.check_contact
        return {
            f"{pad}_on_{name}": bool(check(pad_geoms, geoms))
            for pad, pad_geoms in self._pads
            for name, geoms in self._objects
        }

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)
        info = {**info, **self.contacts()}
        return obs, reward, terminated, truncated, info
