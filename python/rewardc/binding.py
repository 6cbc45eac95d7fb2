"""Input binding: where each input of a reward is read in an environment's transitions.

`InputBinding` binds a compiled reward to an environment's observation and
action spaces once, so that a source the environment does not have is an
error (`SourceError`) before any step runs, and then reads every input from
batched transition arrays. Everything that reads a reward's inputs goes
through it: `rewardc.wrap` on one environment (`rewardc.wrappers`), the
vector wrappers (`rewardc.vector`, `rewardc.vector_sb3`, which share
`VectorBinding` and `VectorRewardMixin` from here) and the HER replay buffer
(`rewardc.her`), so the step reward, the relabeled reward, the success flag
and the per-term values all come from one spec.

Where each source is read in a transition `obs --action--> next_obs, info`:

| source              | read from                                             |
| ------------------- | ----------------------------------------------------- |
| `achieved_goal`     | `next_obs["achieved_goal"]`                           |
| `desired_goal`      | `next_obs["desired_goal"]` (the goal being relabeled) |
| `observation[A:B]`  | `next_obs["observation"][A:B]` (or a flat Box obs)    |
| `action[A:B]`       | the action passed to `step`                           |
| `info.NAME`         | the info dict `step` returns                          |
| `qpos.JOINT`, ...   | MuJoCo's `env.unwrapped.data` after the step          |

That is the state *after* the action, as in Gymnasium-Robotics' own
`compute_reward(next_achieved_goal, goal)`. The sources written
`prev.observation[A:B]` and `prev.achieved_goal`, and the previous-state
copies that a `shaping` potential reads (inputs named `prev.NAME`), are read
the same way from `obs`, the observation before the action; their goal is
the same `desired_goal`.

MuJoCo state (`qpos.JOINT`, `sensor.NAME`, `xmat.BODY`, ...: `rewardc.mujoco`) is read from
the model and data of one MuJoCo environment: `InputBinding(..., mujoco_model=MODEL)` resolves
every name against the model when it is built (an unknown name is a `SourceError` naming the
model's nearest names), and `read(..., mujoco_data=DATA)` reads the `mjData` after the step.
`rewardc.wrap` gives them from a Gymnasium MuJoCo env's `env.unwrapped` (and from a robosuite env
made a Gymnasium env by `rewardc.robosuite.GymEnv`, which has them there too); the vector wrappers and
the HER buffer see only observations, so a reward that reads MuJoCo state is rejected there.

A new kind of source is bound here: `InputBinding._check_source` says
whether the environment has it, `InputBinding.read` reads it from one batch,
and `column_reader` reads it on every step of a vector environment.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from .memory import EpisodeMemory, is_memory
from .protocols import EvaluationLike, RewardLike
from .reward import Source, vector_width

if TYPE_CHECKING:
    from .mujoco import MujocoInputs

__all__ = [
    "INPUTS_INFO_KEY",
    "BoundInput",
    "ColumnReader",
    "InputBinding",
    "RelabelError",
    "SourceError",
    "VectorBinding",
    "VectorRewardMixin",
    "as_column",
    "column_reader",
    "type_width",
]

#: The info key under which `step` records the inputs that `compute_reward`
#: cannot get from its goal arguments, so that it can be given them back
#: (SB3's `HerReplayBuffer(copy_info_dict=True)` does).
INPUTS_INFO_KEY = "rewardc_inputs"


def type_width(ty: str) -> int | None:
    """How many values an input of type `ty` reads: 1 for scalar and bool, N for vecN; None if unknown."""
    if ty in ("scalar", "bool"):
        return 1
    try:
        return vector_width(ty)
    except ValueError:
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
        width = type_width(self.type)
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

    @functools.cached_property
    def from_memory(self) -> bool:
        """Whether the host's memory of the episode supplies the value (`rewardc.memory`): a state's old
        value, `prev.action[A:B]`, `episode.FIELD`."""
        return is_memory(self.source)

    @property
    def from_goals(self) -> bool:
        """Whether `compute_reward(achieved_goal, desired_goal, info)` gets the value from its goal arguments."""
        return self.source.kind == "desired_goal" or (self.source.kind == "achieved_goal" and not self.prev)

    @property
    def where(self) -> str:
        if self.prev and not self.source.prev:
            return f"{self.source} of the previous observation"
        return str(self.source)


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


def as_column(values: Any, bound: BoundInput, start: int, end: int) -> np.ndarray:
    """`values[..., start:end]` as an evaluate() argument for `bound`: `(N, K)` for vecK, `(N,)` otherwise."""
    col: npt.NDArray[Any] = np.asarray(values)[..., start:end]
    if not bound.is_vector:
        col = col[..., 0]
    if bound.type == "bool":
        return np.asarray(col != 0, dtype=np.bool_)
    return np.ascontiguousarray(col, dtype=np.float64)


class InputBinding:
    """A reward bound to an environment's spaces: where every input is read.

    Built once (at wrap or buffer construction time), so that a source the
    environment does not have is an error before any step runs. Then
    `gather` turns batched transition arrays into the keyword arguments of
    `Reward.evaluate`, without a Python loop over rows.
    """

    def __init__(
        self,
        reward: RewardLike,
        observation_space: spaces.Space[Any],
        action_space: spaces.Space[Any] | None,
        *,
        mujoco_model: Any = None,
        memory: bool = False,
    ):
        self.reward = reward
        #: Whether the host keeps the episode's memory (`rewardc.memory.EpisodeMemory`) and supplies the
        #: inputs that read it; without, such an input is a `SourceError`.
        self.memory = memory
        self.observation_space = observation_space
        self.action_space = action_space
        self.goal_conditioned = isinstance(observation_space, spaces.Dict) and all(
            k in observation_space.spaces for k in ("achieved_goal", "desired_goal")
        )
        name = reward.name
        inputs = []
        for inp in reward.inputs:
            ty = str(inp.type)
            width = type_width(ty)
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
        #: The inputs read in the transition (`read`, `gather`): all but those the memory supplies.
        self.transition_inputs = tuple(b for b in self.inputs if not b.from_memory)
        #: Whether some input reads the episode's memory.
        self.reads_memory = len(self.transition_inputs) < len(self.inputs)
        self.reads_prev = any(b.prev for b in self.inputs)
        #: The MuJoCo sources resolved against `mujoco_model` (None when the reward reads none).
        self.mujoco: MujocoInputs | None = self._bind_mujoco(mujoco_model)

    # -- validation -----------------------------------------------------------------------------

    def _check_source(self, reward_name: str, bound: BoundInput) -> None:
        src, where = bound.source, f"input `{bound.name}` of reward `{reward_name}` reads `{bound.source}`"
        obs_space = self.observation_space
        if bound.from_memory and not self.memory:
            what = "a state" if src.kind == "state" else f"`{src}`"
            raise SourceError(
                f"input `{bound.name}` of reward `{reward_name}` is {what}, which persists across the steps of "
                "an episode; this host reads one transition at a time and keeps nothing between them: evaluate "
                "the reward with `Reward.evaluate`, giving the values before the step"
            )
        if src.kind in ("state", "episode"):
            return
        if bound.prev and not bound.from_memory and src.kind in ("action", "info"):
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

    def _bind_mujoco(self, model: Any) -> MujocoInputs | None:
        reads = [b for b in self.inputs if b.source.kind == "mujoco"]
        if not reads:
            return None
        import mujoco

        from . import mujoco as rmujoco

        if not isinstance(model, mujoco.MjModel):
            b = reads[0]
            raise SourceError(
                f"input `{b.name}` of reward `{self.reward.name}` reads `{b.source}`, MuJoCo state, but this "
                "environment has no MuJoCo model: rewardc.wrap reads MuJoCo state from one Gymnasium MuJoCo "
                "env's `env.unwrapped.model` and `.data` (a robosuite env: wrap `rewardc.robosuite.GymEnv(env)`); "
                "wrap each sub-environment of a vector env instead"
            )
        try:
            return rmujoco.bind(self.reward, model, names=[b.name for b in reads])
        except rmujoco.MujocoSourceError as e:
            raise SourceError(f"reward `{self.reward.name}`: {e}") from e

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
                f"{what}: reward `{self.reward.name}` reads {names}; an info value is computed by the "
                "environment for the goal of the step, and is not stored with the transition, so the reward "
                "cannot be recomputed when HER relabels the goal; read the value from `observation[A:B]` "
                "instead, or train without HER"
            )

    # -- reading --------------------------------------------------------------------------------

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
        mujoco_data: Any = None,
    ) -> np.ndarray:
        """One input from batched transition arrays (each with a leading batch axis).

        `next_obs` and `obs` are observation dicts (or flat arrays) after and
        before the action; `desired_goal`, if given, replaces the goal (a
        relabeled one); `info` is one step's info dict, or with `info_rows`
        N, a dict whose values hold N rows (a vector environment's infos);
        `mujoco_data` is the environment's `mujoco.MjData` after the step
        (one row).
        """
        src = bound.source
        if src.kind == "mujoco":
            if self.mujoco is None or mujoco_data is None:
                raise SourceError(f"input `{bound.name}` reads `{src}`, MuJoCo state, and no MuJoCo data was given")
            value = np.asarray(self.mujoco.read_one(bound.name, mujoco_data), dtype=np.float64)
            return value.reshape(1, bound.width) if bound.is_vector else value.reshape(1)
        if src.kind == "desired_goal":
            goal = desired_goal
            if goal is None:
                goal = (obs if bound.prev else next_obs)["desired_goal"]
            return as_column(goal, bound, 0, bound.width)
        state = obs if bound.prev else next_obs
        if src.kind == "achieved_goal":
            return as_column(state["achieved_goal"], bound, 0, bound.width)
        if src.kind == "observation":
            vec = state["observation"] if isinstance(state, (dict, Mapping)) else state
            return as_column(vec, bound, *_span(src))
        if src.kind == "action":
            return as_column(action, bound, *_span(src))
        if info is None or src.key is None or src.key not in info:
            raise KeyError(src.key)
        return as_column(np.asarray(info[src.key], dtype=np.float64).reshape(info_rows, -1), bound, 0, bound.width)

    def gather(self, **transition: Any) -> dict[str, np.ndarray]:
        """Every input read in the transition (all but the memory's) from batched transition arrays (see
        `read`), keyed by input name."""
        return {b.name: self.read(b, **transition) for b in self.transition_inputs}

    def evaluate(self, **transition: Any) -> EvaluationLike:
        """`Reward.evaluate` on batched transition arrays (see `read`), for a reward without memory."""
        assert not self.reads_memory, "the memory's inputs are the host's to supply"
        return self.reward.evaluate(**self.gather(**transition))


_OBS_KINDS = ("observation", "achieved_goal", "desired_goal")

#: Reads one input's column from `(next_obs, prev, actions, info_values)`.
ColumnReader = Callable[[Any, Any, Any, Any], npt.NDArray[Any]]


def column_reader(
    bound: BoundInput, flat: bool, num_envs: int, space: spaces.Space[Any] | None, copy: bool
) -> ColumnReader:
    """What `InputBinding.read` does for `bound` on batched arrays, decided once: the entry, the columns,
    the conversion (the same values, bit for bit). With `copy` the column is always a fresh array (the
    inputs that also go into the infos); without, the observation's own memory when it already fits."""
    src, width = bound.source, bound.width
    kind, prev, scalar, boolean = src.kind, bound.prev, not bound.is_vector, bound.type == "bool"
    f64 = np.float64
    key = src.key
    if kind == "info":

        def column(nxt: Any, prv: Any, act: Any, info: Any) -> npt.NDArray[Any]:
            return as_column(np.asarray(info[key], dtype=f64).reshape(num_envs, -1), bound, 0, width)

        if not copy:
            return column
        return lambda nxt, prv, act, info: np.array(column(nxt, prv, act, info), order="C")
    if kind in ("desired_goal", "achieved_goal"):
        start, end, key = 0, width, kind
    else:
        assert src.start is not None and src.end is not None
        start, end = src.start, src.end
        key = None if kind == "action" or flat else "observation"
    dim = space.shape[0] if isinstance(space, (spaces.Box, spaces.MultiBinary)) and len(space.shape) == 1 else None
    # The columns read: all of them (no slice), one (a scalar's), or a range.
    cols: Any = slice(None) if start == 0 and end == dim and not scalar else (start if scalar else slice(start, end))

    whole = isinstance(cols, slice) and cols == slice(None)
    asarray = np.asarray
    # The entry the input reads (one small closure), then its columns and conversion (another).
    pick: Callable[[Any, Any, Any], Any]
    if kind == "action":
        pick = lambda nxt, prv, act: act  # noqa: E731
    elif key is None:
        pick = (lambda nxt, prv, act: prv) if prev else (lambda nxt, prv, act: nxt)
    else:
        pick = (lambda nxt, prv, act: prv[key]) if prev else (lambda nxt, prv, act: nxt[key])
    if boolean:
        if whole:
            return lambda nxt, prv, act, info: np.not_equal(pick(nxt, prv, act), 0)
        return lambda nxt, prv, act, info: np.not_equal(asarray(pick(nxt, prv, act))[..., cols], 0)
    if copy:
        if whole:
            return lambda nxt, prv, act, info: np.array(pick(nxt, prv, act), dtype=f64, order="C")
        return lambda nxt, prv, act, info: np.array(asarray(pick(nxt, prv, act))[..., cols], dtype=f64, order="C")
    if whole:
        return lambda nxt, prv, act, info: np.ascontiguousarray(pick(nxt, prv, act), dtype=f64)
    return lambda nxt, prv, act, info: np.ascontiguousarray(asarray(pick(nxt, prv, act))[..., cols], dtype=f64)


class VectorBinding:
    """What both wrappers share: the binding, the observations before the step, one evaluate per step."""

    def __init__(
        self,
        reward: RewardLike,
        observation_space: spaces.Space[Any],
        action_space: spaces.Space[Any],
        num_envs: int,
        her: bool,
    ):
        self.reward = reward
        self.binding = InputBinding(reward, observation_space, action_space, memory=True)
        #: The episode memory of every sub-environment, for a reward that reads one (None otherwise).
        self.memory = EpisodeMemory(reward, num_envs) if self.binding.reads_memory else None
        if her:
            self.binding.require_relabelable("rewardc.wrap(..., her=True)")
        self.num_envs = num_envs
        self.term_names = tuple(reward.term_names)
        self.beyond_goals = self.binding.beyond_goals
        self.info_inputs = tuple(b for b in self.binding.inputs if b.source.kind == "info")
        self.flat = not isinstance(observation_space, spaces.Dict)
        inputs = self.binding.inputs
        # The observation entries the inputs read, after the action and (prev.NAME) before it.
        self.next_keys = tuple(sorted({b.source.kind for b in inputs if b.source.kind in _OBS_KINDS and not b.prev}))
        self.prev_keys = tuple(sorted({b.source.kind for b in inputs if b.source.kind in _OBS_KINDS and b.prev}))
        #: Own copies of the observation entries before the step (the environment may reuse its buffers).
        self.prev: Any = None
        # One reader per input, decided here rather than on every step. The inputs beyond the goals go
        # into the infos too, so they are read as fresh arrays (one copy, where per-env wrapping makes one).
        beyond = {b.name for b in self.beyond_goals}
        self.readers = tuple(
            (
                b.name,
                column_reader(
                    b, self.flat, num_envs, self._space(b, observation_space, action_space), b.name in beyond
                ),
            )
            for b in self.binding.transition_inputs
        )
        self.fresh_beyond = tuple(b.name for b in self.beyond_goals if b.type != "bool")
        #: Whether each of `fresh_beyond` is a vecK (`(N, K)` rather than `(N,)`).
        self.fresh_is_vector = tuple(b.is_vector for b in self.beyond_goals if b.type != "bool")
        self.bool_beyond = tuple(b.name for b in self.beyond_goals if b.type == "bool")

    def _space(
        self, bound: BoundInput, observation_space: spaces.Space[Any], action_space: spaces.Space[Any]
    ) -> spaces.Space[Any] | None:
        """The space `bound` reads a range of (None for `info.NAME`)."""
        kind = bound.source.kind
        if kind == "action":
            return action_space
        if kind == "info":
            return None
        if isinstance(observation_space, spaces.Dict):
            return observation_space.spaces.get(kind)
        return observation_space

    def _entries(self, obs: Any, keys: tuple[str, ...]) -> Any:
        """Copies of the entries `keys` of a batched observation (the whole array for a flat one)."""
        if self.flat:
            return np.array(obs)
        return {k: np.array(obs[k]) for k in keys}

    def remember(self, obs: Any, rows: npt.NDArray[np.bool_] | None = None) -> None:
        """Records `obs` as the observation before the next step, for every row or for `rows`."""
        if not self.prev_keys:
            return
        if rows is None or self.prev is None:
            self.prev = self._entries(obs, self.prev_keys)
        else:
            # `copyto(where=)`: a quarter of what `prev[rows] = obs[rows]` costs on a few rows.
            where = rows.reshape(-1, 1)
            if self.flat:
                np.copyto(self.prev, np.asarray(obs), where=where)
            else:
                for k in self.prev_keys:
                    np.copyto(self.prev[k], np.asarray(obs[k]), where=where)

    def final_obs(self, obs: Any, rows: npt.NDArray[np.intp], finals: Sequence[Any]) -> Any:
        """`obs` (the entries the inputs read) with rows `rows` replaced by the unbatched `finals`."""
        patched = self._entries(obs, self.next_keys)
        for i, final in zip(rows.tolist(), finals, strict=True):
            if self.flat:
                patched[i] = final
            else:
                for k in self.next_keys:
                    patched[k][i] = final[k]
        return patched

    def evaluate(
        self, next_obs: Any, actions: Any, info: Mapping[str, Any] | None, terminated: Any, truncated: Any
    ) -> tuple[dict[str, Any], EvaluationLike]:
        """The inputs of the `num_envs` transitions and their evaluation, in one `evaluate` call; the
        memory's inputs (if any) as it holds them, with the step's `terminated` and `truncated`."""
        if self.prev_keys and self.prev is None:
            raise RuntimeError("reset() must be called before step()")
        prev = self.prev
        inputs = {name: read(next_obs, prev, actions, info) for name, read in self.readers}
        if self.memory is not None:
            inputs.update(self.memory.inputs(terminated, truncated))
        return inputs, self.reward.evaluate(**inputs)

    def missing_info(self, bound: BoundInput, keys: Any) -> SourceError:
        return SourceError(
            f"reward `{self.reward.name}` reads `info.{bound.source.key}`, which the step's info does not have "
            f"(its keys: {sorted(str(k) for k in keys if not str(k).startswith('_'))})"
        )


class VectorRewardMixin:
    """The reward and its binding, as both vector wrappers expose them (`rewardc_reward` is the name
    `rewardc.wrap` gives it, which `RewardHerReplayBuffer` looks up)."""

    #: Set by the wrapper's `__init__`.
    _batch: VectorBinding

    @property
    def reward(self) -> RewardLike:
        """The compiled reward."""
        return self._batch.reward

    @property
    def rewardc_reward(self) -> RewardLike:
        """The compiled reward, under the name `rewardc.wrap` uses for it."""
        return self._batch.reward

    @property
    def binding(self) -> InputBinding:
        """Where every input is read (built at wrap time)."""
        return self._batch.binding
