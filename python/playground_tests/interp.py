"""A stand-in for ``rewardc.jax.compile`` that runs the interpreter through ``jax.pure_callback``.

Same signature and result (``total``, ``terms``, ``success``), for the tests of the Playground
binding while the JAX backend is not importable; its values are the interpreter's, rounded to
the inputs' float dtype.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from rewardc.reward import Reward


class Out(NamedTuple):
    total: Any
    terms: dict[str, Any]
    success: Any


def compile(reward: Reward) -> Any:
    names = [i.name for i in reward.inputs]
    kinds = {i.name: i.type for i in reward.inputs}
    terms = list(reward.term_names)

    def f(inputs: dict[str, Any], params: Any = None) -> Out:
        assert params is None
        args = [jnp.asarray(inputs[n]) for n in names]
        dtype = jnp.result_type(*[a.dtype for a in args]) if args else jnp.float32
        lead = jnp.shape(args[0])[: jnp.ndim(args[0]) - (0 if kinds[names[0]] == "scalar" else 1)]

        def host(*arrays: Any) -> Any:
            # Under vmap the arrays carry the batch axes in front: read the leading shape from them.
            first = np.asarray(arrays[0])
            shape = first.shape if kinds[names[0]] == "scalar" else first.shape[:-1]
            n = int(np.prod(shape))
            flat = {}
            for name, a in zip(names, arrays, strict=True):
                a = np.asarray(a, dtype=np.float64)
                flat[name] = a.reshape(n) if kinds[name] == "scalar" else a.reshape(n, a.shape[-1])
            ev = reward.evaluate(**flat)
            rows = np.stack([ev.total, *[ev.terms[t] for t in terms]], axis=-1)
            return rows.reshape((*shape, 1 + len(terms))).astype(dtype)

        out = jax.ShapeDtypeStruct((*lead, 1 + len(terms)), dtype)
        rows = jax.pure_callback(host, out, *args, vmap_method="broadcast_all")
        return Out(rows[..., 0], {t: rows[..., 1 + k] for k, t in enumerate(terms)}, None)

    return f
