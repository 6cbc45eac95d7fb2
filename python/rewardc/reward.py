"""Compiled rewards in Python: :func:`load`, :func:`loads`, :func:`from_ir` and :class:`Reward`.

The compiled code lives in the native extension (``rewardc._native``), which
reads a batch of float64 C-order arrays straight from the keyword arguments
and builds the result (:class:`Evaluation`, a native type). Anything else
comes back here: this module turns array-likes into the exact arrays the
kernel reads (float64 C-contiguous, ``(N,)`` per scalar, ``(N, K)`` per vecK,
uint8 per bool) and names the input whenever something does not fit. The
extension checks the arrays again, so nothing passed here can reach a kernel
with buffers that do not fit.

Errors:

- a source with errors, a param override that names no param or has the
  wrong type, and IR that does not validate all raise :class:`CompileError`
  (a ``ValueError``) carrying the diagnostics as data;
- a file that cannot be read raises the usual ``OSError``;
- a bad input to :meth:`Reward.evaluate` raises ``ValueError`` naming it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np

from rewardc import _native
from rewardc._native import CompileError, Evaluation, NativeReward

__all__ = [
    "CompileError",
    "Evaluation",
    "Input",
    "Reward",
    "Source",
    "State",
    "extension_path",
    "from_ir",
    "load",
    "loads",
    "vector_width",
]

#: A param value: a number (scalar), a bool, or N numbers (vecN).
ParamValue: TypeAlias = float | bool | tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Source:
    """Where a host finds an input's values (the ``from`` clause).

    ``kind`` is ``"achieved_goal"``, ``"desired_goal"``, ``"observation"``
    (``observation[start:end]``), ``"action"`` (``action[start:end]``) or
    ``"info"`` (``info.key``) or ``"mujoco"`` (MuJoCo state: ``field`` is
    ``"qpos"``, ``"sensor"``, ``"xpos"``, ..., read by element ``name`` or by
    ``start:end``; bound by :mod:`rewardc.mujoco`), ``"episode"``
    (``episode.field``: ``"step"``, ``"terminated"`` or ``"truncated"``) or
    ``"state"`` (a ``state``'s value before the step, the input named like
    it). ``prev`` is true for ``prev.observation[A:B]`` and
    ``prev.achieved_goal``, read from the observation before the step, and
    for ``prev.action[A:B]``, the action of the step before.
    """

    kind: str
    start: int | None = None
    end: int | None = None
    key: str | None = None
    prev: bool = False
    field: str | None = None
    name: str | None = None

    @property
    def is_goal(self) -> bool:
        """Whether the source is in goal space (it changes when HER relabels a goal)."""
        return self.kind in ("achieved_goal", "desired_goal")

    def __str__(self) -> str:
        before = "prev." if self.prev else ""
        if self.kind in ("observation", "action"):
            return f"{before}{self.kind}[{self.start}:{self.end}]"
        if self.kind == "info":
            return f"info.{self.key}"
        if self.kind == "mujoco":
            at = f".{self.name}" if self.name is not None else f"[{self.start}:{self.end}]"
            return f"{self.field}{at}"
        if self.kind == "episode":
            return f"episode.{self.field}"
        return before + self.kind


@dataclass(frozen=True, slots=True)
class Input:
    """A declared input: its name, type (``"scalar"``, ``"bool"`` or ``"vec3"``),
    declared range ``(lo, hi)`` if any, and source if any."""

    name: str
    type: str
    range: tuple[ParamValue, ParamValue] | None
    source: Source | None
    #: For the previous-state copy of an input that a ``shaping`` potential
    #: reads (named ``prev.NAME``): the name of that input. Hosts fill it from
    #: the observation before the step.
    previous_of: str | None = None


@dataclass(frozen=True, slots=True)
class State:
    """A value the reward keeps across the steps of an episode: a ``state`` declaration, or a reward
    machine's stage.

    ``type`` is ``"scalar"``, ``"bool"`` or ``"vecN"``. A machine's stage is a scalar holding the index of
    the stage the machine is in (0 for the first); ``stages`` names them in order (None for a ``state``).
    Its value before the step is the input named like it, its value after the step
    ``Evaluation.state[name]``.
    """

    name: str
    type: str
    stages: tuple[str, ...] | None = None

    @property
    def width(self) -> int:
        """How many values one environment's state holds: 1 for scalar and bool, N for vecN."""
        return vector_width(self.type) or 1


@dataclass(frozen=True, slots=True)
class _Spec:
    """What every :class:`Reward` compiled from one program shares."""

    name: str
    inputs: tuple[Input, ...]
    names: frozenset[str]
    #: The states that depend on the desired goal (`Reward.goal_dependent_states`).
    goal_dependent_states: tuple[str, ...]
    term_names: tuple[str, ...]
    has_success: bool
    #: Whether `out=` is an input (the reward declares one of that name), not the result to write into.
    out_is_input: bool
    states: tuple[State, ...]

    @staticmethod
    def of(native: _native.NativeReward) -> _Spec:
        ir = json.loads(native.ir)
        prev_of = [i.get("prev_of") for i in ir["inputs"]]
        stages = {m["state"]: tuple(s["name"] for s in m["stages"]) for m in ir.get("machines", [])}
        states = tuple(State(s["name"], s["ty"], stages.get(k)) for k, s in enumerate(ir.get("states", [])))
        declared = list(native.inputs)
        inputs = tuple(
            Input(name, ty, rng, None if src is None else Source(**src), None if p is None else declared[p][0])
            for (name, ty, rng, src), p in zip(declared, prev_of, strict=True)
        )
        return _Spec(
            name=native.name,
            inputs=inputs,
            names=frozenset(i.name for i in inputs),
            goal_dependent_states=tuple(native.goal_dependent_states),
            term_names=tuple(native.term_names),
            has_success=native.has_success,
            out_is_input="out" in {i.name for i in inputs},
            states=states,
        )


def vector_width(type_: str) -> int | None:
    """The width of a ``vecN`` type (``"vec78"`` is 78); None for any other type (``scalar``, ``bool``).

    The one parser of type strings: the input binding and the benchmarks read widths through it. A
    malformed ``vec`` type (which the compiler never produces) raises ``ValueError``.
    """
    return int(type_[3:]) if type_.startswith("vec") else None


def _shapes(type_: str) -> str:
    w = vector_width(type_)
    return "(N,) or ()" if w is None else f"(N, {w}) or ({w},)"


_F64 = np.dtype(np.float64)


def _column(inp: Input, value: Any) -> tuple[np.ndarray, int | None]:
    """``value`` as the array the kernel reads for ``inp``, and its row count (None for a single row)."""
    # The common case, a float64 C-order batch as numpy makes it, needs no conversion.
    if (
        type(value) is np.ndarray
        and value.dtype == _F64
        and value.flags.c_contiguous
        and value.flags.aligned
        and inp.type != "bool"
        and value.shape[1:] == (() if vector_width(inp.type) is None else (vector_width(inp.type),))
        and value.ndim == (1 if vector_width(inp.type) is None else 2)
    ):
        return value, value.shape[0]
    if isinstance(value, np.ma.MaskedArray):
        raise ValueError(
            f"input `{inp.name}` is a masked array, whose mask would be ignored: pass `a.filled(value)` instead"
        )
    try:
        a = np.asarray(value)
    except Exception as e:  # ragged nesting and the like
        raise ValueError(f"input `{inp.name}` ({inp.type}) cannot be read as an array: {e}") from None
    kind = a.dtype.kind
    if inp.type == "bool":
        if kind != "b":
            raise ValueError(f"input `{inp.name}` is bool: expected booleans, got an array of {a.dtype}")
    elif kind not in "fiub":  # booleans are 0 and 1, as numpy converts them (MultiBinary observations)
        raise ValueError(f"input `{inp.name}` is {inp.type}: expected numbers, got an array of {a.dtype}")
    shape = a.shape
    width = vector_width(inp.type)
    if width is not None:
        if shape == (width,):
            rows = None
        elif len(shape) == 2 and shape[1] == width:
            rows = shape[0]
        else:
            raise ValueError(f"input `{inp.name}` is {inp.type}: expected shape {_shapes(inp.type)}, got {shape}")
    elif shape == ():
        rows = None
    elif len(shape) == 1:
        rows = shape[0]
    else:
        raise ValueError(f"input `{inp.name}` is {inp.type}: expected shape {_shapes(inp.type)}, got {shape}")
    if inp.type == "bool":
        a = np.ascontiguousarray(a).view(np.uint8)
    else:
        a = np.ascontiguousarray(a, dtype=np.float64)
        if not a.flags.aligned:  # e.g. np.frombuffer at an odd offset: the kernel reads whole f64s
            a = a.copy()
    if rows is None:
        a = a.reshape((1,) if width is None else (1, width))
    return a, rows


def _param_value(value: Any) -> Any:
    """numpy scalars and arrays as the plain Python values the extension reads."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    return value


class Reward:
    """A compiled reward with its param values bound.

    Immutable and thread-safe. The JIT reads the input arrays in place with
    the GIL held, at every batch size (its kernel runs at the speed a copy of
    the inputs would; a batch of 131,072 rows or more is split across the
    cores meanwhile). The interpreter, for a batch of at least
    ``rewardc._native.RELEASE_GIL_ROWS`` rows into a fresh result, copies the
    inputs and releases the GIL while its kernel runs on the copies, so
    other threads run meanwhile, and one that resizes or frees an input
    cannot pull memory from under the kernel. Every call that writes into a
    caller's result (``out=``, :meth:`evaluate_into`) keeps the GIL. A large
    fresh result (256 KiB of outputs or more) is written into the arrays of
    an earlier one that nothing reaches any more, where there is one.
    Pickles as its IR, param overrides and backend (re-validated on load),
    so it crosses into ``SubprocVecEnv`` workers.
    """

    __slots__ = ("__dict__", "_native", "_spec")

    _native: NativeReward
    _spec: _Spec

    def __init__(self, native: NativeReward, _spec: _Spec | None = None) -> None:
        """Wraps a native reward; use :func:`load`, :func:`loads` or :func:`from_ir` to make one."""
        self._native = native
        self._spec = _Spec.of(native) if _spec is None else _spec
        native.set_spec(self._spec)
        # `reward.evaluate` and `reward.evaluate_into` are the native methods themselves (an
        # instance attribute comes before a class's function), so a call reaches Rust with no
        # Python frame in between; the methods below are what the class shows and documents.
        self.__dict__["evaluate"] = native.evaluate_kwargs
        self.__dict__["evaluate_into"] = native.evaluate_kwargs_into

    @property
    def name(self) -> str:
        """The name after ``reward``."""
        return self._spec.name

    @property
    def inputs(self) -> list[Input]:
        """The declared inputs, in declaration order."""
        return list(self._spec.inputs)

    @property
    def term_names(self) -> list[str]:
        """The term names, in declaration order (the order of :attr:`Evaluation.terms`)."""
        return list(self._spec.term_names)

    @property
    def has_success(self) -> bool:
        """Whether the reward declares ``success``."""
        return self._spec.has_success

    @property
    def states(self) -> list[State]:
        """The values kept across an episode's steps (``state`` declarations and reward machines' stages),
        in declaration order (the order of :attr:`Evaluation.state`). Empty for a reward without memory."""
        return list(self._spec.states)

    def initial_state(self, n: int, /) -> dict[str, np.ndarray]:
        """Each state's ``init`` (with the current param values) for ``n`` environments, by name, as the
        arrays :meth:`evaluate` takes: float64 ``(n,)`` or ``(n, K)``, bool ``(n,)``."""
        names = {s.name for s in self._spec.states}
        return {name: a for name, a in self.initial_memory(n).items() if name in names}

    def initial_memory(self, n: int, /) -> dict[str, np.ndarray]:
        """What a host sets at an episode's start for ``n`` environments, by input name: each state's
        ``init`` (see :meth:`initial_state`) and each ``prev.action[A:B]`` input's ``init`` (zeros when the
        file gives none), in input order, with the current param values."""
        if n < 0:
            raise ValueError(f"`n` must be at least 0, got {n}")
        types = {i.name: i.type for i in self._spec.inputs}
        out: dict[str, np.ndarray] = {}
        for name, value in self._native.initial_values:
            row: np.ndarray = np.asarray(value, dtype=np.bool_ if types[name] == "bool" else np.float64)
            out[name] = np.ascontiguousarray(np.broadcast_to(row, (n, *row.shape)))
        return out

    @property
    def params(self) -> dict[str, ParamValue]:
        """Each param's current value: a float, a bool, or a tuple of three floats for a vec3."""
        return {name: value for name, _ty, value in self._native.params}

    @property
    def param_types(self) -> dict[str, str]:
        """Each param's type: ``"scalar"``, ``"bool"`` or ``"vec3"``."""
        return {name: ty for name, ty, _value in self._native.params}

    @property
    def goal_dependent_states(self) -> tuple[str, ...]:
        """The states (a machine's under its name) whose value depends on the desired goal, in
        declaration order: through lets, guards and other states, a ``next`` that reads an input
        ``from desired_goal``. A HER buffer recomputes them along the stored episode for a relabeled
        goal (``rewardc check`` notes it: ``goal-dependent-state``); empty when none does."""
        return self._spec.goal_dependent_states

    @property
    def backend(self) -> str:
        """The backend that runs the kernel, e.g. ``"interp"``."""
        return self._native.backend

    @property
    def warnings(self) -> list[dict[str, Any]]:
        """The compiler's lints for the source (what ``rewardc check`` prints), as diagnostic dicts
        in the shape of :attr:`CompileError.diagnostics`. Empty for a reward rebuilt from IR."""
        return self._native.warnings

    @property
    def ir(self) -> str:
        """The checked IR as JSON, as ``rewardc ir FILE`` prints it; :func:`from_ir` reads it back."""
        return self._native.ir

    def emit(self, target: str) -> str:
        """The reward as a standalone Python module for ``"jax"``, ``"torch"`` or ``"numpy"``.

        The text ``rewardc emit --target TARGET FILE`` writes (file param defaults, not this
        reward's overrides); :func:`rewardc.jax.compile` and :func:`rewardc.torch.compile` run it.
        """
        return self._native.emit(target)

    def with_params(self, /, **overrides: Any) -> Reward:
        """A copy with new param values; the compiled code is shared, nothing is recompiled.

        Values are numbers, bools, or three numbers (a sequence or a ``(3,)``
        array) for a vec3. Params defined from an overridden param follow it.
        An unknown name or a value of the wrong type raises
        :class:`CompileError` naming the param. Any param name can be passed
        (``self`` too), if need be as ``**{"name": value}``.
        """
        if not overrides:
            return self
        native = self._native.with_params([(k, _param_value(v)) for k, v in overrides.items()])
        return Reward(native, self._spec)

    # `self` is positional-only so that an input may be called `self`; any parameter added here
    # must be positional-only too, or it takes an input name away.
    def evaluate(self, /, **inputs: Any) -> Evaluation:
        """Evaluates the reward on a batch of ``N`` transitions, given every input by name.

        A vecK input is ``(N, K)`` or ``(K,)``, a scalar ``(N,)`` or ``()``,
        a bool ``(N,)`` or ``()`` of booleans. Any float, int or bool dtype
        (for a scalar or vector input), any memory order and any strides are
        accepted; float64 C-order arrays are read in place, anything else is
        converted to them first (a copy only where needed). A single row
        (``(K,)`` or ``()``) is repeated to the ``N`` of the others; when
        every input is a single row, ``N`` is 1. Inputs given with rows must
        agree on ``N``.

        Returns a new :class:`Evaluation`, unless ``out=result`` names one
        (from :meth:`new_result` or an earlier call, for the same ``N``) to
        write into and return; that allocates nothing. ``out`` is an input
        instead when the reward declares an input called ``out``; then use
        :meth:`evaluate_into`.

        Any input name can be passed (``self`` and Python keywords such as
        ``lambda`` too, as ``**{"lambda": x}``).

        Raises ``ValueError`` naming the input that is missing, unknown,
        mis-shaped or of the wrong type, or naming ``out`` when it does not
        fit. A masked array is refused (its mask would be dropped silently):
        pass ``a.filled(value)``.
        """
        return self._native.evaluate_kwargs(**inputs)

    def evaluate_into(self, result: Evaluation, /, **inputs: Any) -> Evaluation:
        """:meth:`evaluate` writing into ``result`` (from :meth:`new_result` or :meth:`evaluate`,
        for the same ``N``) and returning it; every keyword is an input, ``out`` too."""
        return self._native.evaluate_kwargs_into(result, **inputs)

    def evaluate_sequences(self, inputs: Mapping[str, Any], lengths: Any, /, carried: Sequence[str] = ()) -> Evaluation:
        """Evaluates ``B`` sequences of transitions, each from its first step to its last, in one call.

        ``lengths`` is ``(B,)``: the steps of each sequence, at least 1 and not increasing (sort
        the sequences longest first). Each input is time-major, ``(T, B)`` for a scalar or a bool
        and ``(T, B, K)`` for a vecK, with ``T = lengths[0]``: ``[t, b]`` is step ``t`` of sequence
        ``b``; the rows past a sequence's length are never read. The states named in ``carried``
        (:attr:`goal_dependent_states`, for a HER buffer) take their value before step 0 from the
        inputs (``[0, b]``, e.g. their ``init``) and before every later step from what the kernel
        computed at the step before; every other input, the other states included, is read at
        every step. The loop over time runs in Rust, one call of the backend per step on the
        sequences still running.

        Returns an :class:`Evaluation` of ``B`` rows: row ``b`` is the last step of sequence ``b``
        (``lengths[b] - 1``), and its ``state`` every state's value after it. Raises
        ``ValueError`` naming the input that is missing, unknown or mis-shaped.
        """
        spec = self._spec
        counts = [int(n) for n in np.asarray(lengths).reshape(-1)]
        if inputs.keys() != spec.names:
            _raise_names(spec, inputs)
        steps = counts[0] if counts else 0
        columns: list[np.ndarray] = []
        for inp in spec.inputs:
            a = np.asarray(inputs[inp.name])
            width = vector_width(inp.type)
            rows = (steps, len(counts))
            if a.shape[:2] != rows or a.ndim != (2 if width is None else 3):
                want = rows if width is None else (*rows, width)
                raise ValueError(f"input `{inp.name}` is {inp.type}: expected shape {want} (T, B), got {a.shape}")
            column, _ = _column(inp, a.reshape(steps * len(counts), *a.shape[2:]))
            columns.append(column)
        return self._native.evaluate_sequences(columns, counts, list(carried))

    def new_result(self, n: int, /) -> Evaluation:
        """A zero-filled result of ``n`` rows for ``evaluate(..., out=result)`` or :meth:`evaluate_into`."""
        return self._native.new_result(n)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_restore, (self.ir, self._native.overrides, self.backend))

    def __copy__(self) -> Reward:
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> Reward:
        return self

    def __repr__(self) -> str:
        spec = self._spec
        inputs = ", ".join(f"{i.name}: {i.type}" for i in spec.inputs)
        params = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        parts = [f"inputs ({inputs})", f"terms ({', '.join(spec.term_names)})"]
        if spec.states:
            parts.append(f"state ({', '.join(f'{s.name}: {s.type}' for s in spec.states)})")
        if spec.has_success:
            parts.append("success")
        if params:
            parts.append(f"params ({params})")
        parts.append(f"backend {self.backend}")
        return f"<Reward {spec.name}: {'; '.join(parts)}>"


def _evaluate_converted(native: NativeReward, inputs: dict[str, Any], out: Any, explicit: bool) -> Evaluation:
    """:meth:`Reward.evaluate` for inputs that are not all float64 C-order arrays of their shapes
    (the native fast path hands them here): converts them, or raises naming the one that does not
    fit, and evaluates the converted columns. ``explicit`` is true for :meth:`Reward.evaluate_into`,
    whose ``out`` is the result given; otherwise ``out`` may be in ``inputs``."""
    spec: _Spec | None = native.spec
    if spec is None:
        spec = _Spec.of(native)
        native.set_spec(spec)
    if explicit and out is None:
        raise ValueError("`out` must be a result of `evaluate` or `new_result`, got `NoneType`")
    if not explicit and not spec.out_is_input and "out" in inputs:
        inputs = dict(inputs)
        out = inputs.pop("out")
    if inputs.keys() != spec.names:
        _raise_names(spec, inputs)
    columns: list[np.ndarray] = []
    single: list[int] = []
    n: int | None = None
    first = ""
    for k, inp in enumerate(spec.inputs):
        array, rows = _column(inp, inputs[inp.name])
        if rows is None:
            single.append(k)
        elif n is None:
            n, first = rows, inp.name
        elif rows != n:
            raise ValueError(f"input `{inp.name}` has {rows} rows but input `{first}` has {n}")
        columns.append(array)
    if n is None:
        n = 1
    elif n != 1:
        for k in single:
            a = columns[k]
            columns[k] = np.ascontiguousarray(np.broadcast_to(a, (n, *a.shape[1:])))
    return native.evaluate(columns, n, out)


def _raise_names(spec: _Spec, inputs: Mapping[str, object]) -> None:
    declared = [i.name for i in spec.inputs]
    for name in inputs:
        if name not in spec.names:
            message = f"unknown input `{name}`: reward `{spec.name}` declares no such input"
            hint = _native.suggest(name, declared)
            if hint is not None:
                message += f" (did you mean `{hint}`?)"
            else:
                message += f"; its inputs are {', '.join(f'`{d}`' for d in declared)}"
            raise ValueError(message)
    for inp in spec.inputs:
        if inp.name not in inputs:
            raise ValueError(f"missing input `{inp.name}` ({inp.type}): reward `{spec.name}` needs every input")


def _restore(ir: str, overrides: list[tuple[str, ParamValue]], backend: str) -> Reward:
    """Unpickles a :class:`Reward`: validates the IR again and re-applies the overrides."""
    native = _native.from_ir(ir, backend)
    if overrides:
        native = native.with_params(overrides)
    return Reward(native)


def _bind(native: _native.NativeReward, params: Mapping[str, Any] | None) -> Reward:
    reward = Reward(native)
    return reward.with_params(**params) if params else reward


def extension_path() -> Path:
    """The file of the compiled extension that holds the kernels, for tools that inspect the build (the benchmarks)."""
    return Path(str(_native.__file__))


def load(
    path: str | os.PathLike[str],
    params: Mapping[str, Any] | None = None,
    *,
    backend: str | None = None,
) -> Reward:
    """Compiles the reward file at ``path``.

    ``params`` maps param names to values (numbers, bools, or three numbers
    for a vec3). ``backend`` names the backend (default: the compiler's
    default, ``rewardc._native.DEFAULT_BACKEND``). Raises ``OSError`` if the
    file cannot be read and :class:`CompileError` if it does not compile or
    ``params`` does not fit.
    """
    data = Path(path).read_bytes()
    return _bind(_native.compile_bytes(os.fspath(path), data, backend), params)


def loads(
    text: str | bytes,
    params: Mapping[str, Any] | None = None,
    *,
    backend: str | None = None,
    name: str = "<string>",
) -> Reward:
    """Compiles reward source ``text`` (called ``name`` in diagnostics); see :func:`load`."""
    if isinstance(text, bytes):
        return _bind(_native.compile_bytes(name, text, backend), params)
    return _bind(_native.compile(name, text, backend), params)


def from_ir(
    ir: str,
    params: Mapping[str, Any] | None = None,
    *,
    backend: str | None = None,
) -> Reward:
    """Rebuilds a reward from its IR JSON (:attr:`Reward.ir`, ``rewardc ir FILE``), validating it.

    Raises :class:`CompileError` (code E0018) if the JSON is not a valid reward program.
    """
    return _bind(_native.from_ir(ir, backend), params)
