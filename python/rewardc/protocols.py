"""What the gymnasium and Stable-Baselines3 integration needs of a reward.

`rewardc.wrap`, `RewardHerReplayBuffer` and `rewardc train` take a compiled
:class:`rewardc.Reward`; they are typed against these protocols, which it
satisfies, so that they depend on what they use (names, inputs and their
sources, `evaluate`) and not on how a reward or its result is built.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol, TypeAlias

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from .reward import Reward, Source

__all__ = ["EvaluationLike", "InputLike", "RewardLike", "RewardSpec", "StateLike"]


class EvaluationLike(Protocol):
    """The result of evaluating a reward on `N` transitions (see :class:`rewardc.Evaluation`)."""

    @property
    def total(self) -> npt.NDArray[np.float64]: ...
    @property
    def terms(self) -> Mapping[str, npt.NDArray[np.float64]]: ...
    @property
    def success(self) -> npt.NDArray[np.bool_] | None: ...
    @property
    def state(self) -> Mapping[str, npt.NDArray[Any]]: ...


class InputLike(Protocol):
    """A declared input (see :class:`rewardc.Input`)."""

    @property
    def name(self) -> str: ...
    @property
    def type(self) -> str: ...
    @property
    def source(self) -> Source | None: ...
    @property
    def previous_of(self) -> str | None: ...


class StateLike(Protocol):
    """A value a reward keeps across an episode's steps (see :class:`rewardc.State`)."""

    @property
    def name(self) -> str: ...
    @property
    def type(self) -> str: ...


class RewardLike(Protocol):
    """A compiled reward as the environment wrapper and the replay buffer use it."""

    @property
    def name(self) -> str: ...
    @property
    def inputs(self) -> Sequence[InputLike]: ...
    @property
    def term_names(self) -> Sequence[str]: ...
    @property
    def states(self) -> Sequence[StateLike]: ...
    def initial_memory(self, n: int, /) -> Mapping[str, npt.NDArray[Any]]: ...
    def evaluate(self, /, **inputs: npt.ArrayLike) -> EvaluationLike: ...


#: What `rewardc train` accepts as its reward: a compiled one, or the path of a `.reward` file.
RewardSpec: TypeAlias = "Reward | str | os.PathLike[str]"
