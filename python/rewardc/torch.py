"""A reward as a PyTorch function on tensors: ``rewardc.torch.compile(reward)``.

::

    import rewardc, rewardc.torch
    reward = rewardc.load("rewards/paper/axes_priority.reward")
    f = rewardc.torch.compile(reward)               # tensors on any device
    out = f({"grip": g, "achieved": a, "goal": x})
    out.total, out.terms["axes"], out.success
    g = torch.compile(f, fullgraph=True)             # no graph break

The function runs the module ``rewardc emit --target torch`` writes; see ``docs/backends.md``.
"""

from __future__ import annotations

from typing import Any

import torch

from rewardc.emitted import RewardFunction, bind, load_module
from rewardc.reward import Reward

__all__ = ["compile"]


def _is_concrete(value: Any) -> bool:
    # Under torch.compile every value is traced; eager tensors and Python numbers are concrete.
    return not torch.compiler.is_compiling()


def _to_python(value: Any) -> Any:
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().tolist()
    return value


def compile(reward: Reward, *, ordered_sums: bool = False) -> RewardFunction:
    """``f(inputs, params=None)`` computing ``reward`` with ``torch`` (see :func:`rewardc.jax.compile`).

    Inputs and params are tensors (or array-likes) on one device; the result is on that device,
    in the inputs' floating dtype. ``torch.compile(f, fullgraph=True)`` traces it without a graph
    break; under it, param overrides are not checked. A sum over more than
    :data:`rewardc.emitted.WIDE` lanes is ``torch.sum`` unless ``ordered_sums=True`` (as
    :func:`rewardc.jax.compile`).
    """
    return bind(reward, load_module(reward, "torch", ordered_sums=ordered_sums), _is_concrete, _to_python)
