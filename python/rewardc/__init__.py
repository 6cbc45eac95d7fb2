"""rewardc: a reward-specification language and compiler for reinforcement learning.

Write a reward once in a ``.reward`` file, then load it and evaluate it on
batches of transitions::

    import rewardc

    reward = rewardc.load("rewards/paper/axes_priority.reward")
    ev = reward.evaluate(grip=grip, achieved=achieved, goal=goal)   # (N, 3) arrays
    ev.total, ev.terms["axes"], ev.success

See :mod:`rewardc.reward` for the error model.

This package is what a training script imports: the compiled reward, the
environment wrappers (`wrap`, `rewardc.vector`, `rewardc.vector_sb3`, all
reading inputs through `rewardc.binding`) and the HER replay buffer
(`rewardc.her`). The study tooling (`rewardc train`, `sweep`, `report`) is
`rewardc.studies`, and the benchmark suite `rewardc.bench`; neither is
imported from here.
"""

from typing import TYPE_CHECKING, Any

from rewardc._native import CompileError, __version__
from rewardc.reward import Evaluation, Input, ParamValue, Reward, Source, State, from_ir, load, loads

if TYPE_CHECKING:
    from rewardc.binding import RelabelError, SourceError
    from rewardc.her import RewardHerReplayBuffer
    from rewardc.vector import RewardVectorWrapper
    from rewardc.vector_sb3 import VecRewardWrapper
    from rewardc.wrappers import RewardWrapper, wrap

__all__ = [
    "CompileError",
    "Evaluation",
    "Input",
    "ParamValue",
    "RelabelError",
    "Reward",
    "RewardHerReplayBuffer",
    "RewardVectorWrapper",
    "RewardWrapper",
    "Source",
    "SourceError",
    "State",
    "VecRewardWrapper",
    "__version__",
    "from_ir",
    "load",
    "loads",
    "wrap",
]

# The gymnasium and Stable-Baselines3 integration, imported on first use so that `import rewardc`
# (and `rewardc check`) needs neither gymnasium nor torch. Each name is also imported above for
# type checkers, so that `rewardc.wrap` has its type there and not `Any`.
_LAZY = {
    "wrap": "rewardc.wrappers",
    "RewardWrapper": "rewardc.wrappers",
    "RelabelError": "rewardc.binding",
    "SourceError": "rewardc.binding",
    "RewardVectorWrapper": "rewardc.vector",
    "VecRewardWrapper": "rewardc.vector_sb3",
    "RewardHerReplayBuffer": "rewardc.her",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rewardc' has no attribute {name!r}")
