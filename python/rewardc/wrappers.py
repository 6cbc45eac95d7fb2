"""Compiled rewards in gymnasium environments.

`wrap(env, reward)` puts a compiled `Reward` in charge of a goal-conditioned
environment's reward: `step` evaluates it on the transition, reading every
input from its declared `from` source, and `compute_reward` evaluates it for
other goals (what HER needs). Both go through one `InputBinding`, which the
HER replay buffer (`rewardc.her`) shares, so the step reward, the relabeled
reward, the success flag and the per-term values all come from one spec.

Where each source is read in a transition `obs --action--> next_obs, info`:

| source              | read from                                             |
| ------------------- | ----------------------------------------------------- |
| `achieved_goal`     | `next_obs["achieved_goal"]`                           |
| `desired_goal`      | `next_obs["desired_goal"]` (the goal being relabeled) |
| `observation[A:B]`  | `next_obs["observation"][A:B]` (or a flat Box obs)    |
| `action[A:B]`       | the action passed to `step`                           |
| `info.NAME`         | the info dict `step` returns                          |

That is the state *after* the action, as in Gymnasium-Robotics' own
`compute_reward(next_achieved_goal, goal)`. The sources written
`prev.observation[A:B]` and `prev.achieved_goal`, and the previous-state
copies that a `shaping` potential reads (inputs named `prev.NAME`), are read
the same way from `obs`, the observation before the action; their goal is
the same `desired_goal`.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, overload

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from .protocols import EvaluationLike, RewardLike
from .reward import Source

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv

    from .vector import RewardVectorWrapper
    from .vector_sb3 import VecRewardWrapper

__all__ = [
    "INPUTS_INFO_KEY",
    "InputBinding",
    "RelabelError",
    "RewardWrapper",
    "SourceError",
    "wrap",
]

#: The info key under which `step` records the inputs that `compute_reward`
#: cannot get from its goal arguments, so that it can be given them back
#: (SB3's `HerReplayBuffer(copy_info_dict=True)` does).
INPUTS_INFO_KEY = "rewardc_inputs"


def _type_width(ty: str) -> int | None:
    """How many values an input of type `ty` reads: 1 for scalar and bool, N for vecN; None if unknown."""
    if ty in ("scalar", "bool"):
        return 1
    if ty.startswith("vec") and ty[3:].isdigit():
        return int(ty[3:])
    return None


_PREV = "prev."


class SourceError(ValueError):
    """An input's `from` source is missing or does not exist in the environment."""


class RelabelError(RuntimeError):
    """A reward cannot be recomputed for a relabeled goal from what it was given."""


@dataclass(frozen=True)
class BoundInput:
    """One reward input and where it is read."""

    name: str
    type: str
    source: Source
    #: A `prev.NAME` input of a `shaping` potential, or one `from prev.SOURCE`: read from the
    #: observation before the action.
    prev: bool = False

    # Cached: read on every step, for every input.
    @functools.cached_property
    def width(self) -> int:
        width = _type_width(self.type)
        assert width is not None, self.type
        return width

    @functools.cached_property
    def is_vector(self) -> bool:
        return self.type.startswith("vec")

    @property
    def relabelable(self) -> bool:
        """Whether the value can be found again for a stored transition and a new goal.

        An `info.NAME` value was computed by the environment for the goal of
        the step, and replay buffers do not store it, so it cannot.
        """
        return self.source.kind != "info"

    @property
    def from_goals(self) -> bool:
        """Whether `compute_reward(achieved_goal, desired_goal, info)` gets the value from its goal arguments."""
        return self.source.kind == "desired_goal" or (self.source.kind == "achieved_goal" and not self.prev)

    @property
    def where(self) -> str:
        if self.prev and not self.source.prev:
            return f"{self.source} of the previous observation"
        return str(self.source)


def _reward_name(reward: RewardLike) -> str:
    return reward.name


def _span(src: Source) -> tuple[int, int]:
    """The `[start:end]` of an `observation` or `action` source."""
    if src.start is None or src.end is None:
        raise SourceError(f"`{src}` has no `[start:end]` range")
    return src.start, src.end


def _box_dim(space: spaces.Space[Any] | None) -> int | None:
    """The length of a 1-D Box or MultiBinary (read as numbers, 0.0 and 1.0), or None for anything else."""
    if isinstance(space, (spaces.Box, spaces.MultiBinary)) and len(space.shape) == 1:
        return int(space.shape[0])
    return None


class InputBinding:
    """A reward bound to an environment's spaces: where every input is read.

    Built once (at wrap or buffer construction time), so that a source the
    environment does not have is an error before any step runs. Then
    `gather` turns batched transition arrays into the keyword arguments of
    `Reward.evaluate`, without a Python loop over rows.
    """

    def __init__(
        self, reward: RewardLike, observation_space: spaces.Space[Any], action_space: spaces.Space[Any] | None
    ):
        self.reward = reward
        self.observation_space = observation_space
        self.action_space = action_space
        self.goal_conditioned = isinstance(observation_space, spaces.Dict) and all(
            k in observation_space.spaces for k in ("achieved_goal", "desired_goal")
        )
        name = _reward_name(reward)
        inputs = []
        for inp in reward.inputs:
            ty = str(inp.type)
            width = _type_width(ty)
            if width is None:
                raise SourceError(f"input `{inp.name}` of reward `{name}` has unknown type `{ty}`")
            if inp.source is None:
                raise SourceError(
                    f"input `{inp.name}` of reward `{name}` has no `from` clause, so rewardc cannot tell "
                    f"where to read it in the environment; declare one, e.g. `input {inp.name}: {ty} from "
                    f"observation[0:{width}]`"
                )
            # A `shaping` potential's previous-state copy, or a `prev.` source.
            prev = inp.previous_of is not None or inp.name.startswith(_PREV) or inp.source.prev
            bound = BoundInput(inp.name, ty, inp.source, prev)
            self._check_source(name, bound)
            inputs.append(bound)
        self.inputs: tuple[BoundInput, ...] = tuple(inputs)
        self.reads_prev = any(b.prev for b in self.inputs)

    # -- validation -----------------------------------------------------------------------------

    def _check_source(self, reward_name: str, bound: BoundInput) -> None:
        src, where = bound.source, f"input `{bound.name}` of reward `{reward_name}` reads `{bound.source}`"
        obs_space = self.observation_space
        if bound.prev and src.kind in ("action", "info"):
            raise SourceError(f"{where}: a `shaping` potential can read observations and goals, not `{src.kind}`")
        if src.is_goal:
            if not self.goal_conditioned or not isinstance(obs_space, spaces.Dict):
                raise SourceError(f"{where}, but the environment is not goal-conditioned (no `{src.kind}` observation)")
            goal_space = obs_space[src.kind]
            dim = _box_dim(goal_space)
            if dim is None:
                raise SourceError(
                    f"{where}, which is a {type(goal_space).__name__} space, not a 1-D Box or MultiBinary"
                )
            if dim != bound.width:
                raise SourceError(f"{where}, which has shape ({dim},), but a {bound.type} needs ({bound.width},)")
        elif src.kind == "observation":
            dim = _box_dim(self._observation_vector_space())
            if dim is None:
                raise SourceError(
                    f"{where}, but the observation is neither a 1-D Box nor a dict with an `observation` 1-D Box"
                )
            if _span(src)[1] > dim:
                raise SourceError(f"{where}, but the observation has only {dim} values")
        elif src.kind == "action":
            dim = _box_dim(self.action_space)
            if dim is None:
                raise SourceError(f"{where}, but the action space is not a 1-D Box ({self.action_space})")
            if _span(src)[1] > dim:
                raise SourceError(f"{where}, but the action has only {dim} values")

    def _observation_vector_space(self) -> spaces.Space[Any] | None:
        space = self.observation_space
        if isinstance(space, spaces.Dict):
            return space.spaces.get("observation")
        return space

    @property
    def beyond_goals(self) -> tuple[BoundInput, ...]:
        """The inputs `compute_reward` cannot get from its goal arguments (the gripper position, say)."""
        return tuple(b for b in self.inputs if not b.from_goals)

    def require_relabelable(self, what: str) -> None:
        """Raises `RelabelError` if some input cannot be recomputed for a relabeled goal."""
        bad = [b for b in self.inputs if not b.relabelable]
        if bad:
            names = ", ".join(f"`{b.name}` (from {b.source})" for b in bad)
            raise RelabelError(
                f"{what}: reward `{_reward_name(self.reward)}` reads {names}; an info value is computed by the "
                "environment for the goal of the step, and is not stored with the transition, so the reward "
                "cannot be recomputed when HER relabels the goal; read the value from `observation[A:B]` "
                "instead, or train without HER"
            )

    # -- reading --------------------------------------------------------------------------------

    @staticmethod
    def _column(values: Any, bound: BoundInput, start: int, end: int) -> np.ndarray:
        """`values[..., start:end]` as an evaluate() argument: `(N, K)` for vecK, `(N,)` otherwise."""
        col: npt.NDArray[Any] = np.asarray(values)[..., start:end]
        if not bound.is_vector:
            col = col[..., 0]
        if bound.type == "bool":
            return np.asarray(col != 0, dtype=np.bool_)
        return np.ascontiguousarray(col, dtype=np.float64)

    def read(
        self,
        bound: BoundInput,
        *,
        next_obs: Any = None,
        obs: Any = None,
        action: Any = None,
        desired_goal: Any = None,
        info: Mapping[str, Any] | None = None,
        info_rows: int = 1,
    ) -> np.ndarray:
        """One input from batched transition arrays (each with a leading batch axis).

        `next_obs` and `obs` are observation dicts (or flat arrays) after and
        before the action; `desired_goal`, if given, replaces the goal (a
        relabeled one); `info` is one step's info dict, or with `info_rows`
        N, a dict whose values hold N rows (a vector environment's infos).
        """
        src = bound.source
        if src.kind == "desired_goal":
            goal = desired_goal
            if goal is None:
                goal = (obs if bound.prev else next_obs)["desired_goal"]
            return self._column(goal, bound, 0, bound.width)
        state = obs if bound.prev else next_obs
        if src.kind == "achieved_goal":
            return self._column(state["achieved_goal"], bound, 0, bound.width)
        if src.kind == "observation":
            vec = state["observation"] if isinstance(state, (dict, Mapping)) else state
            return self._column(vec, bound, *_span(src))
        if src.kind == "action":
            return self._column(action, bound, *_span(src))
        if info is None or src.key is None or src.key not in info:
            raise KeyError(src.key)
        return self._column(np.asarray(info[src.key], dtype=np.float64).reshape(info_rows, -1), bound, 0, bound.width)

    def gather(self, **transition: Any) -> dict[str, np.ndarray]:
        """Every input from batched transition arrays (see `read`), keyed by input name."""
        return {b.name: self.read(b, **transition) for b in self.inputs}

    def evaluate(self, **transition: Any) -> EvaluationLike:
        """`Reward.evaluate` on batched transition arrays (see `read`)."""
        return self.reward.evaluate(**self.gather(**transition))


def _as_info_list(info: Any, n: int) -> list[Mapping[str, Any]] | None:
    """The per-row info dicts of a `compute_reward` call, or None when there are none."""
    if info is None:
        return None
    if isinstance(info, Mapping):
        return [info] * n
    if isinstance(info, np.ndarray):
        info = info.reshape(-1).tolist()
    if isinstance(info, Iterable):
        infos = list(info)
        if len(infos) == n and all(isinstance(i, Mapping) for i in infos):
            return infos
    raise ValueError(f"compute_reward: info must be a dict or one dict per goal ({n}), got {type(info).__name__}")


def _add_batch_axis(obs: Any) -> Any:
    if isinstance(obs, Mapping):
        return {k: np.asarray(v)[None] for k, v in obs.items()}
    return np.asarray(obs)[None]


class RewardWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A goal-conditioned environment whose reward is a compiled rewardc `Reward`.

    `step` returns the reward's total as a Python float and adds to the info:
    `reward_terms` (term name -> float), `is_success` (0.0 or 1.0, as Fetch
    reports it) when the reward declares `success`, `env_reward` (what the
    environment itself returned), and `rewardc_inputs` (the values of the
    inputs that `compute_reward` cannot get from its goal arguments).

    `compute_reward(achieved_goal, desired_goal, info)` is vectorized and
    returns exactly what `step` would have returned had the goal been
    `desired_goal`. Inputs beyond the goals (e.g. the gripper position) are
    taken from `info["rewardc_inputs"]`; if the info lacks them, as it does
    in SB3's `HerReplayBuffer` by default, it raises `RelabelError` rather
    than compute a wrong reward. `rewardc.her.RewardHerReplayBuffer` needs no
    info: it reads them from the transitions it stores.

    Apply this wrapper last (only `Monitor` and the VecEnv outside it): the
    reward reads observations as this wrapper sees them, and a HER replay
    buffer as it stores them, so a wrapper that changes observations or
    actions must sit inside.
    """

    def __init__(self, env: gym.Env[Any, Any], reward: RewardLike, *, her: bool = False):
        # Recorded in `env.spec`, so that `env.spec.make()` (which gymnasium's check_env calls)
        # rebuilds the wrapped environment.
        gym.utils.RecordConstructorArgs.__init__(self, reward=reward, her=her, _disable_deepcopy=True)
        gym.Wrapper.__init__(self, env)
        self._reward = reward
        self.binding = InputBinding(reward, env.observation_space, env.action_space)
        if her:
            self.binding.require_relabelable("rewardc.wrap(..., her=True)")
        self._term_names = tuple(reward.term_names)
        self._beyond_goals = self.binding.beyond_goals
        self._last_obs: Any = None

    @property
    def reward(self) -> RewardLike:
        """The compiled reward."""
        return self._reward

    @property
    def rewardc_reward(self) -> RewardLike:
        """The compiled reward, under a name no other wrapper uses (found by `get_wrapper_attr`)."""
        return self._reward

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        prev_obs = self._last_obs
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        self._last_obs = obs
        transition = {
            "next_obs": _add_batch_axis(obs),
            "obs": None if prev_obs is None else _add_batch_axis(prev_obs),
            "action": np.asarray(action, dtype=np.float64).reshape(1, -1),
            "info": info,
        }
        try:
            inputs = self.binding.gather(**transition)
        except KeyError as missing:
            raise SourceError(
                f"reward `{_reward_name(self._reward)}` reads `info.{missing.args[0]}`, which the step's info "
                f"does not have (its keys: {sorted(info)})"
            ) from None
        ev = self._reward.evaluate(**inputs)
        info = dict(info)
        info["env_reward"] = float(env_reward)
        info["reward_terms"] = {name: float(ev.terms[name][0]) for name in self._term_names}
        if ev.success is not None:
            info["is_success"] = float(bool(ev.success[0]))
        if self._beyond_goals:
            info[INPUTS_INFO_KEY] = {b.name: inputs[b.name][0].copy() for b in self._beyond_goals}
        return obs, float(ev.total[0]), terminated, truncated, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """The reward for `(achieved_goal, desired_goal)`: `(N,)` float64 for `(N, G)` goals, a float for `(G,)`."""
        if not self.binding.goal_conditioned:
            raise RelabelError(f"compute_reward: {self.env} is not goal-conditioned")
        self.binding.require_relabelable("compute_reward")
        achieved = np.asarray(achieved_goal, dtype=np.float64)
        desired = np.asarray(desired_goal, dtype=np.float64)
        single = achieved.ndim == 1
        achieved, desired = np.atleast_2d(achieved), np.atleast_2d(desired)
        if achieved.shape != desired.shape:
            raise ValueError(
                f"compute_reward: achieved_goal {achieved.shape} and desired_goal {desired.shape} differ in shape"
            )
        n = achieved.shape[0]
        infos = _as_info_list(info, n) if self._beyond_goals else None
        values = {}
        for b in self.binding.inputs:
            if b.from_goals:
                values[b.name] = self.binding.read(b, next_obs={"achieved_goal": achieved}, desired_goal=desired)
            else:
                values[b.name] = self._from_infos(b, infos, n)
        total = np.asarray(self._reward.evaluate(**values).total, dtype=np.float64)
        return float(total[0]) if single else total

    def _from_infos(self, bound: BoundInput, infos: list[Mapping[str, Any]] | None, n: int) -> np.ndarray:
        """An input beyond the goals, from the `rewardc_inputs` that `step` stored in each info."""
        try:
            if infos is None:
                raise KeyError(INPUTS_INFO_KEY)
            rows = [i[INPUTS_INFO_KEY][bound.name] for i in infos]
        except (KeyError, TypeError):
            raise RelabelError(
                f"compute_reward: reward `{_reward_name(self._reward)}` reads input `{bound.name}` from "
                f"{bound.where}, which is not part of the goals, and the info it was given has no "
                f"`{INPUTS_INFO_KEY}` entry (SB3's HerReplayBuffer passes empty infos unless "
                "copy_info_dict=True); train with rewardc.her.RewardHerReplayBuffer, which recomputes every "
                "reward from the stored transitions"
            ) from None
        shape = (n, bound.width) if bound.is_vector else (n,)
        if bound.type == "bool":
            return np.asarray(rows, dtype=bool).reshape(shape)
        return np.ascontiguousarray(np.asarray(rows, dtype=np.float64).reshape(shape))


@overload
def wrap(env: gym.vector.VectorEnv[Any, Any, Any], reward: RewardLike, *, her: bool = False) -> RewardVectorWrapper: ...
@overload
def wrap(env: VecEnv, reward: RewardLike, *, her: bool = False) -> VecRewardWrapper: ...
@overload
def wrap(env: gym.Env[Any, Any], reward: RewardLike, *, her: bool = False) -> RewardWrapper: ...
def wrap(
    env: gym.Env[Any, Any] | gym.vector.VectorEnv[Any, Any, Any] | VecEnv, reward: RewardLike, *, her: bool = False
) -> RewardWrapper | RewardVectorWrapper | VecRewardWrapper:
    """Wraps `env` so that `reward` (a `rewardc.Reward`) gives its rewards; see `RewardWrapper`.

    A `gymnasium.vector.VectorEnv` gets a `rewardc.vector.RewardVectorWrapper`
    and a Stable-Baselines3 `VecEnv` a `rewardc.VecRewardWrapper`: one kernel
    call per step for all sub-environments (see `rewardc.vector`).

    Every input must have a `from` source that `env` has, else `SourceError`
    is raised here. With `her=True`, a reward that cannot be recomputed for a
    relabeled goal (one reading `info.NAME`) is rejected here too, with
    `RelabelError`.
    """
    if isinstance(env, gym.vector.VectorEnv):
        from .vector import RewardVectorWrapper

        return RewardVectorWrapper(env, reward, her=her)
    # An SB3 VecEnv can only exist once SB3 is imported: do not import it (and torch) for plain envs.
    sb3 = sys.modules.get("stable_baselines3.common.vec_env")
    if sb3 is not None and isinstance(env, sb3.VecEnv):
        from .vector_sb3 import VecRewardWrapper

        return VecRewardWrapper(env, reward, her=her)
    assert isinstance(env, gym.Env), type(env)
    return RewardWrapper(env, reward, her=her)
