"""MuJoCo state as reward inputs: ``from qpos.hinge``, ``from sensor.torso_velocity``, ...

A reward's MuJoCo sources name elements of a model (a joint, a sensor, a body, a site, a
geom, an actuator) or address ranges of ``mjData``'s flat arrays. :func:`bind` resolves them
against an ``mujoco.MjModel`` once, and the :class:`MujocoInputs` it returns reads them from a
``mujoco.MjData`` (numpy, on the CPU: a Gymnasium MuJoCo env's ``env.unwrapped.data``) or
from an ``mjx.Data`` (JAX arrays, with any leading batch shape, inside ``jax.jit`` and
``jax.vmap``). The same ``.reward`` therefore binds to both simulators::

    import rewardc, rewardc.mujoco
    reward = rewardc.load("rewards/playground/CartpoleBalance.reward")
    inputs = rewardc.mujoco.bind(reward, env.mj_model)
    values = inputs.read(data)              # {input name: array}

The checker fixes the width of what the field alone determines (a body's ``xpos`` is a vec3);
a joint's or a sensor's width is known only against the model, so the input's declared type is
the contract, checked here: a mismatch, like an unknown name, is a :class:`MujocoSourceError`
naming the model's nearest names.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from .protocols import InputLike, RewardLike
from .reward import Source, vector_width

__all__ = ["FIELDS", "MujocoInputs", "MujocoSourceError", "bind", "is_mujoco"]


class MujocoSourceError(ValueError):
    """A MuJoCo source that the model does not have, or of another width than its input."""


@dataclass(frozen=True)
class _Field:
    attr: str  # the mjData attribute
    obj: Any  # the mjtObj its names are of
    what: str  # the element, in messages
    width: int | None  # per named element, when the field fixes it
    flat: bool  # a one-dimensional array of mjData (sliceable)


#: Every field a ``from`` clause may name, as the language has them.
FIELDS: dict[str, _Field] = {
    "qpos": _Field("qpos", mujoco.mjtObj.mjOBJ_JOINT, "joint", None, True),
    "qvel": _Field("qvel", mujoco.mjtObj.mjOBJ_JOINT, "joint", None, True),
    "ctrl": _Field("ctrl", mujoco.mjtObj.mjOBJ_ACTUATOR, "actuator", 1, True),
    "sensor": _Field("sensordata", mujoco.mjtObj.mjOBJ_SENSOR, "sensor", None, True),
    "xpos": _Field("xpos", mujoco.mjtObj.mjOBJ_BODY, "body", 3, False),
    "xquat": _Field("xquat", mujoco.mjtObj.mjOBJ_BODY, "body", 4, False),
    "xmat": _Field("xmat", mujoco.mjtObj.mjOBJ_BODY, "body", 9, False),
    "xipos": _Field("xipos", mujoco.mjtObj.mjOBJ_BODY, "body", 3, False),
    "subtree_com": _Field("subtree_com", mujoco.mjtObj.mjOBJ_BODY, "body", 3, False),
    "site_xpos": _Field("site_xpos", mujoco.mjtObj.mjOBJ_SITE, "site", 3, False),
    "site_xmat": _Field("site_xmat", mujoco.mjtObj.mjOBJ_SITE, "site", 9, False),
    "geom_xpos": _Field("geom_xpos", mujoco.mjtObj.mjOBJ_GEOM, "geom", 3, False),
    "geom_xmat": _Field("geom_xmat", mujoco.mjtObj.mjOBJ_GEOM, "geom", 9, False),
}

# A joint's widths in qpos and in qvel, by type (free, ball, slide, hinge).
_QPOS_WIDTH = {0: 7, 1: 4, 2: 1, 3: 1}
_QVEL_WIDTH = {0: 6, 1: 3, 2: 1, 3: 1}


def is_mujoco(source: Source | None) -> bool:
    """Whether ``source`` reads MuJoCo state."""
    return source is not None and source.kind == "mujoco"


def _names(model: mujoco.MjModel, obj: Any, count: int) -> list[str]:
    out = []
    for i in range(count):
        name = mujoco.mj_id2name(model, obj, i)
        if name:
            out.append(name)
    return out


def _count(model: mujoco.MjModel, what: str) -> int:
    return int(
        {
            "joint": model.njnt,
            "actuator": model.nu,
            "sensor": model.nsensor,
            "body": model.nbody,
            "site": model.nsite,
            "geom": model.ngeom,
        }[what]
    )


def _flat_size(model: mujoco.MjModel, field: str) -> int:
    return int({"qpos": model.nq, "qvel": model.nv, "ctrl": model.nu, "sensor": model.nsensordata}[field])


@dataclass(frozen=True)
class _Read:
    """One input: which mjData array, its per-env shape, and the flat indices to take."""

    name: str
    attr: str
    rows: int  # elements of the array (0 for a flat array)
    width: int  # values per element (the flat array's length when rows == 0)
    index: npt.NDArray[np.intp]
    scalar: bool


def _resolve(model: mujoco.MjModel, inp: InputLike, source: Source) -> _Read:
    field = source.field or ""
    f = FIELDS.get(field)
    if f is None:
        raise MujocoSourceError(f"input `{inp.name}`: unknown MuJoCo field `{field}`; fields are {', '.join(FIELDS)}")
    want = vector_width(inp.type) if inp.type != "scalar" else 1
    if want is None:
        raise MujocoSourceError(f"input `{inp.name}` of type {inp.type} cannot read MuJoCo state")
    where = f"input `{inp.name}` reads `{source}`"
    if source.name is None:
        start, end = int(source.start or 0), int(source.end or 0)
        size = _flat_size(model, field)
        if end > size:
            raise MujocoSourceError(f"{where}, but the model's `{f.attr}` has {size} values")
        index = np.arange(start, end, dtype=np.intp)
        return _Read(inp.name, f.attr, 0, size, index, inp.type == "scalar")
    i = mujoco.mj_name2id(model, f.obj, source.name)
    if i < 0:
        names = _names(model, f.obj, _count(model, f.what))
        near = difflib.get_close_matches(source.name, names, n=3, cutoff=0.0)
        shown = ", ".join(f"`{n}`" for n in near) if near else "none"
        raise MujocoSourceError(f"{where}, but the model has no {f.what} `{source.name}`; nearest: {shown}")
    if f.flat:
        if field == "qpos":
            start, width = int(model.jnt_qposadr[i]), _QPOS_WIDTH[int(model.jnt_type[i])]
        elif field == "qvel":
            start, width = int(model.jnt_dofadr[i]), _QVEL_WIDTH[int(model.jnt_type[i])]
        elif field == "sensor":
            start, width = int(model.sensor_adr[i]), int(model.sensor_dim[i])
        else:
            start, width = i, 1
        if width != want:
            raise MujocoSourceError(f"{where}, which has {width} values, but input `{inp.name}` is {inp.type}")
        index = np.arange(start, start + width, dtype=np.intp)
        return _Read(inp.name, f.attr, 0, _flat_size(model, field), index, inp.type == "scalar")
    width = int(f.width or 0)
    if width != want:
        raise MujocoSourceError(f"{where}, which has {width} values, but input `{inp.name}` is {inp.type}")
    index = np.arange(i * width, (i + 1) * width, dtype=np.intp)
    return _Read(inp.name, f.attr, _count(model, f.what), width, index, inp.type == "scalar")


class MujocoInputs:
    """A reward's MuJoCo-sourced inputs resolved against one model: see :func:`bind`."""

    def __init__(self, reads: Sequence[_Read]) -> None:
        self._reads = tuple(reads)
        self._by_name = {r.name: r for r in self._reads}

    @property
    def names(self) -> tuple[str, ...]:
        """The names of the inputs read, in declaration order."""
        return tuple(r.name for r in self._reads)

    def read(self, data: Any) -> dict[str, Any]:
        """Every bound input from ``data``: a ``mujoco.MjData`` (numpy float64 arrays, copied)
        or an ``mjx.Data`` (JAX arrays in its dtype, with the data's leading batch shape)."""
        return {r.name: self._read_one(r, data) for r in self._reads}

    def read_one(self, name: str, data: Any) -> Any:
        """The input ``name`` from ``data``, as :meth:`read` reads it."""
        return self._read_one(self._by_name[name], data)

    @staticmethod
    def _read_one(r: _Read, data: Any) -> Any:
        arr = getattr(data, r.attr)
        per_env = r.width if r.rows == 0 else r.rows * r.width
        # mjData keeps a row-major (rows, width) array (xmat is (nbody, 9)); mjx.Data keeps
        # xmat as (..., rows, 3, 3): flatten the element's axes, keep the batch's.
        if r.rows == 0:
            trailing = 1
        elif r.width == 9 and arr.ndim >= 3 and tuple(arr.shape[-3:]) == (r.rows, 3, 3):
            trailing = 3
        else:
            trailing = 2
        if arr.ndim < trailing or int(np.prod(arr.shape[arr.ndim - trailing :])) != per_env:
            raise MujocoSourceError(f"`{r.attr}` of the data has shape {arr.shape}, not {per_env} values per env")
        flat = arr.reshape(*arr.shape[: arr.ndim - trailing], per_env)
        if isinstance(flat, np.ndarray):
            out: Any = np.array(flat[..., r.index], dtype=np.float64)
        else:
            out = flat[..., r.index]
        return out[..., 0] if r.scalar else out


def bind(reward: RewardLike, model: mujoco.MjModel, *, names: Sequence[str] | None = None) -> MujocoInputs:
    """Resolves ``reward``'s MuJoCo sources (those of ``names`` only, when given) against ``model``.

    Raises :class:`MujocoSourceError` for a name the model does not have (naming its nearest
    names), an address past the end of its array, or a width other than the input's type.
    """
    wanted = None if names is None else set(names)
    reads = []
    for inp in reward.inputs:
        if not is_mujoco(inp.source) or (wanted is not None and inp.name not in wanted):
            continue
        assert inp.source is not None
        if inp.previous_of is not None:
            raise MujocoSourceError(
                f"input `{inp.name}`: a `shaping` potential over MuJoCo state needs its value before the step, "
                "which this binding does not read yet"
            )
        reads.append(_resolve(model, inp, inp.source))
    return MujocoInputs(reads)


def mujoco_input_names(reward: RewardLike) -> list[str]:
    """The names of ``reward``'s inputs that read MuJoCo state."""
    return [i.name for i in reward.inputs if is_mujoco(i.source)]


def values(reward: RewardLike, model: mujoco.MjModel, data: Any) -> Mapping[str, Any]:
    """``bind(reward, model).read(data)``, for one call."""
    return bind(reward, model).read(data)
