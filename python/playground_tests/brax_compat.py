"""brax 0.14.2's PPO calls ``jax.device_put_replicated``, which jax 0.10 removed (it raises
``AttributeError: jax.device_put_replicated is deprecated; use jax.device_put instead``).

:func:`install` puts back its single-device meaning (a copy of every leaf stacked on a new leading
axis of length ``len(devices)``, placed on that device), which is all a CPU run needs. It refuses
more than one device rather than guess a sharding.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp


def _device_put_replicated(x: Any, devices: Sequence[Any]) -> Any:
    if len(devices) != 1:
        raise NotImplementedError("this stand-in for jax.device_put_replicated handles one device")
    return jax.device_put(jax.tree.map(lambda a: jnp.stack([jnp.asarray(a)]), x), devices[0])


def install() -> None:
    """Gives ``jax`` a ``device_put_replicated`` again when it has none (jax >= 0.10)."""
    try:
        jax.device_put_replicated  # noqa: B018
    except AttributeError:
        jax.device_put_replicated = _device_put_replicated  # type: ignore[attr-defined]
