"""rewardc: a reward-specification language and compiler for reinforcement learning.

Write a reward once in a ``.reward`` file, then load it and evaluate it on
batches of transitions::

    import rewardc

    reward = rewardc.load("rewards/paper/axes_priority.reward")
    ev = reward.evaluate(grip=grip, achieved=achieved, goal=goal)   # (N, 3) arrays
    ev.total, ev.terms["axes"], ev.success

See :mod:`rewardc.reward` for the error model.
"""

from typing import Any

from rewardc._native import CompileError, __version__
from rewardc.reward import Evaluation, Input, ParamValue, Reward, Source, from_ir, load, loads

__all__ = [
    "CompileError",
    "Evaluation",
    "Input",
    "ParamValue",
    "Reward",
    "Source",
    "__version__",
    "from_ir",
    "load",
    "loads",
]

# The gymnasium and Stable-Baselines3 integration, imported on first use so that `import rewardc`
# (and `rewardc check`) needs neither gymnasium nor torch.
_LAZY = {
    "wrap": "rewardc.wrappers",
    "RewardWrapper": "rewardc.wrappers",
    "RelabelError": "rewardc.wrappers",
    "SourceError": "rewardc.wrappers",
    "RewardVectorWrapper": "rewardc.vector",
    "VecRewardWrapper": "rewardc.vector_sb3",
    "RewardHerReplayBuffer": "rewardc.her",
    "RunFileError": "rewardc._io",
    "TrainingInterrupted": "rewardc.checkpoint",
}
__all__ += list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rewardc' has no attribute {name!r}")
