"""Type stubs for ``rewardc._native``, the PyO3 extension (crates/rewardc-py).

Use the Python API in :mod:`rewardc` instead: it converts array-likes and
names the input when one does not fit. This module checks its arguments
too, but takes arrays only in the exact layout the kernel reads.
"""

from typing import Any, Final

import numpy as np
import numpy.typing as npt

__version__: Final[str]
#: Names of the backends this build has, e.g. ``["interp"]``.
BACKENDS: Final[list[str]]
#: The backend used when none is named.
DEFAULT_BACKEND: Final[str]
#: Batches of at least this many rows into a fresh result are evaluated by the interpreter without
#: the GIL, on copies of the inputs (smaller ones, the JIT's and calls into a caller's result keep
#: it and read the arrays in place).
RELEASE_GIL_ROWS: Final[int]

_Value = float | bool | tuple[float, float, float]

class CompileError(ValueError):
    """A reward that does not compile, a param override that does not fit, or IR that does not validate.

    ``str(e)`` is the rendered diagnostics.
    """

    #: One dict per diagnostic, as ``rewardc check --format json`` prints them:
    #: code, name, severity, message, file, line, column, end_line, end_column,
    #: labels (message, primary, start, end, line, column, end_line, end_column), notes, help.
    diagnostics: list[dict[str, Any]]

class NativeReward:
    """A compiled reward with param values bound, and its backend. Immutable; safe to share between threads."""

    @property
    def name(self) -> str: ...
    @property
    def backend(self) -> str: ...
    @property
    def has_success(self) -> bool: ...
    @property
    def term_names(self) -> list[str]: ...
    @property
    def goal_dependent_states(self) -> list[str]:
        """The states whose value depends on the desired goal, in declaration order."""
    @property
    def inputs(self) -> list[tuple[str, str, tuple[_Value, _Value] | None, dict[str, Any] | None]]:
        """``(name, type, range, source)`` per input; ``source`` is the IR's dict, e.g. ``{"kind": "achieved_goal"}``."""
    @property
    def params(self) -> list[tuple[str, str, _Value]]:
        """``(name, type, current value)`` per param."""
    @property
    def initial_values(self) -> list[tuple[str, _Value]]:
        """``(input name, value)`` a host sets at an episode's start, with the current params: each state's
        ``init`` (under the state's name) and each ``prev.action`` input's ``init`` (or zeros), in input order."""
    @property
    def overrides(self) -> list[tuple[str, _Value]]:
        """The overrides applied so far, oldest first."""
    @property
    def warnings(self) -> list[dict[str, Any]]:
        """The lints of the source, as diagnostic dicts (empty when built from IR)."""
    @property
    def ir(self) -> str: ...
    def emit(self, target: str) -> str:
        """The reward as a standalone Python module for ``"jax"``, ``"torch"`` or ``"numpy"``
        (what ``rewardc emit --target TARGET`` writes); ``ValueError`` for another target."""
    def with_params(self, overrides: list[tuple[str, Any]]) -> NativeReward:
        """Raises :class:`CompileError` (E0017) for an unknown param or a value of the wrong type."""
    def evaluate_kwargs(self, /, **kwargs: Any) -> Evaluation:
        """``Reward.evaluate``: inputs by name, and ``out=`` the result to write into (unless an input
        is called ``out``). Exactly ``numpy.ndarray`` float64 C-order aligned arrays of their
        type's shape (``(n, K)``, or ``(K,)`` when n is 1; ``(n,)`` or ``()``) are read here;
        anything else goes to ``rewardc.reward._evaluate_converted``."""
    def evaluate_kwargs_into(self, result: Evaluation, /, **kwargs: Any) -> Evaluation:
        """``Reward.evaluate_into``: ``evaluate_kwargs`` writing into ``result``; every keyword is an input."""
    @property
    def spec(self) -> Any:
        """What ``rewardc.reward`` set with :meth:`set_spec`, or None."""
    def set_spec(self, spec: Any) -> None:
        """Keeps ``spec`` (the first one set stays) for the conversion of inputs."""
    def evaluate(self, columns: list[npt.NDArray[Any]], n: int, out: Evaluation | None = None) -> Evaluation:
        """One C-contiguous array per input in declaration order: float64 ``(n,)`` (scalar),
        float64 ``(n, K)`` (vecK), uint8 ``(n,)`` (bool). Writes into ``out`` if given, else a fresh
        result. From ``RELEASE_GIL_ROWS`` rows (into a fresh result) the interpreter copies the
        inputs and releases the GIL while its kernel runs; the JIT reads them in place."""
    def evaluate_sequences(self, columns: list[np.ndarray], lengths: list[int], carried: list[str]) -> Evaluation:
        """``len(lengths)`` sequences from their first step, one backend call per step: ``columns`` as
        :meth:`evaluate` takes them, of ``T * B`` rows in time-major order (``T = lengths[0]``, lengths
        not increasing); the ``carried`` states are read at step 0 and then carried from step to step.
        Returns each sequence's last step (``B`` rows)."""
    def new_result(self, n: int) -> Evaluation:
        """A zero-filled result of ``n`` rows."""

class Evaluation:
    """The result of evaluating a reward on ``N`` transitions.

    ``total`` and the ``terms`` are the rows of one float64 ``(1 + terms, N)`` block (views, made on
    first access); ``success`` is bool ``(N,)``, or None when the reward declares no success;
    ``state`` maps each state's name to its value after the step (float64 ``(N,)`` or ``(N, K)``,
    bool ``(N,)``), empty for a reward without state.
    """

    @property
    def total(self) -> npt.NDArray[np.float64]: ...
    @property
    def terms(self) -> dict[str, npt.NDArray[np.float64]]: ...
    @property
    def success(self) -> npt.NDArray[np.bool_] | None: ...
    @property
    def state(self) -> dict[str, npt.NDArray[Any]]: ...

def compile(name: str, text: str, backend: str | None = None) -> NativeReward: ...
def compile_bytes(name: str, data: bytes, backend: str | None = None) -> NativeReward: ...
def from_ir(ir: str, backend: str | None = None) -> NativeReward: ...
def suggest(name: str, candidates: list[str]) -> str | None:
    """The candidate closest to ``name`` if it is a likely typo."""
