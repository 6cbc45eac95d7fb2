//! Source backends: a [`ValidProgram`] written as a standalone Python
//! module for JAX, PyTorch or NumPy.
//!
//! Like naga's `back::{wgsl, msl}`, a backend takes the validated program
//! and nothing else, and writes text; it re-implements no type rule. The
//! module it writes imports only its array library (`jax.numpy`, `torch`
//! or `numpy`) and the standard library's `typing`, and defines
//!
//! ```python
//! def reward(inputs, params=None) -> Output   # Output(total, terms, success, state)
//! ```
//!
//! over arrays with any leading batch shape (including none). Its
//! docstring lists the inputs with their widths, the params with their
//! defaults, the terms and whether there is a success condition.
//!
//! How each op is written comes from the op table
//! ([`rewardc_ir::table`]): each unary and binary op's row and each libm
//! function's row carry a spelling per [`Target`]. What is not an op
//! (constants, inputs, params, selects, components, slices, vectors,
//! `tolerance` and the mjpc norms) is written by [`Emitter::node`], whose
//! `match` names every kind of node. `tolerance` and the mjpc norms are
//! written by running their one definition in [`rewardc_ir::ops`] on
//! [`Writer`], a [`Lanes`] that writes each lane operation as a Python
//! statement: the emitted module performs the interpreter's operations in
//! the interpreter's order.

use std::fmt::Write as _;

use rewardc_ir::ops::{self, Lanes, Libm, OneLane};
use rewardc_ir::{eval, BinaryOp, NodeId, Op, Program, Type, UnaryOp, ValidProgram, Value};

pub use rewardc_ir::table::Target;
use rewardc_ir::table::{BinaryHow, UnaryHow};

/// The Python module for `program` in `target`.
pub fn emit(program: &ValidProgram, target: Target) -> String {
    let nodes = &program.program().nodes;
    let (offsets, len) = eval::offsets(nodes);
    let mut e = Emitter {
        target,
        program: program.program(),
        body: Vec::new(),
        next_temp: 0,
        done: vec![false; nodes.len()],
        exprs: Vec::new(),
        known: vec![None; nodes.len()],
        lanes: vec![0.0; len],
        offsets,
        constants: Vec::new(),
        absolute: Default::default(),
        batched: batched(nodes),
    };
    e.function(program);
    let mut out = String::new();
    out.push_str(&docstring(program.program(), target));
    out.push_str(prelude(target));
    out.push('\n');
    out.push_str(&tables(program.program()));
    out.push_str(&constants_table(&e.constants));
    out.push_str(
        "\n\ndef reward(inputs: Mapping[str, Any], params: Mapping[str, Any] | None = None) -> Output:\n",
    );
    out.push_str(
        "    \"\"\"The reward of the transitions in `inputs` (see the module's docstring).\"\"\"\n",
    );
    for line in &e.body {
        out.push_str("    ");
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// A Python float literal that reads back as `x`, bit for bit.
fn float(x: f64) -> String {
    if x.is_nan() {
        "float(\"nan\")".into()
    } else if x.is_infinite() {
        if x > 0.0 {
            "float(\"inf\")".into()
        } else {
            "float(\"-inf\")".into()
        }
    } else {
        // Rust's `{:?}` is the shortest text that round-trips, and Python
        // reads every form it writes (`1.0`, `1e-300`, `-0.0`).
        format!("{x:?}")
    }
}

/// A Python string literal.
fn string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\x{:02x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A value as a Python literal: a float, a bool, or a tuple of floats.
fn literal(v: &Value) -> String {
    match v {
        Value::Scalar(x) => float(*x),
        Value::Bool(b) => (if *b { "True" } else { "False" }).into(),
        Value::Vec(lanes) => {
            let items: Vec<String> = lanes.iter().map(|&x| float(x)).collect();
            format!("({},)", items.join(", "))
        }
    }
}

/// The shape of an array holding one value of `ty` per transition.
fn shape(ty: Type) -> String {
    match ty {
        Type::Scalar | Type::Bool => "(...)".into(),
        Type::Vec(n) => format!("(..., {n})"),
    }
}

fn docstring(p: &Program, target: Target) -> String {
    let library = match target {
        Target::Jax => "JAX (`jax.numpy`)",
        Target::Torch => "PyTorch",
        Target::Numpy => "NumPy",
    };
    let mut d = String::new();
    let _ = writeln!(
        d,
        "\"\"\"The reward `{}`, written for {library} by `rewardc emit --target {}`.",
        p.name.replace('"', "'"),
        target.name()
    );
    d.push_str(
        "
Call `reward(inputs, params=None)`. `inputs` maps each input's name to an
array; every array has the same leading batch shape `...` (possibly empty:
one transition), followed by the input's width for a vector. Bool inputs
are true where non-zero. The result is `Output(total, terms, success, state)`:
`total` and each of `terms[NAME]` have shape `...`, `success` is a bool
array of shape `...` (None when the reward declares no success), and
`state[NAME]` is each state's value after the step (an input named like the
state holds its value before; at an episode's start, its init).

Everything is computed in the floating dtype of the inputs (float64 when
none is floating); constants and params are cast to it. Params default to
the values below; `params` maps a param's name to an array (a scalar, or a
vector of the param's width) that replaces its default, and params defined
from it follow. Overrides are not range- or domain-checked here.

Inputs:
",
    );
    for input in &p.inputs {
        let _ = write!(d, "    {}: {} {}", input.name, input.ty, shape(input.ty));
        if let Some(k) = input.prev_of {
            let of = &p.inputs[k as usize].name;
            let _ = write!(d, ", `{of}` before the step");
        } else if let Some(source) = &input.source {
            let _ = write!(d, ", from {source}");
        }
        if let Some(r) = &input.range {
            let _ = write!(d, ", in {} .. {}", r.lo, r.hi);
        }
        d.push('\n');
    }
    d.push_str("\nParams (defaults):\n");
    if p.params.is_empty() {
        d.push_str("    (none)\n");
    }
    for param in &p.params {
        let _ = writeln!(d, "    {}: {} = {}", param.name, param.ty, param.default);
    }
    d.push_str("\nTerms (`total` is their sum, in this order):\n");
    if p.terms.is_empty() {
        d.push_str("    (none: `total` is 0)\n");
    }
    for term in &p.terms {
        let shaping = if term.potential.is_some() {
            " (shaping: gamma * PHI(next) - PHI(prev), from the `prev.` inputs)"
        } else {
            ""
        };
        let _ = writeln!(d, "    {}{shaping}", term.name);
    }
    d.push_str("\nStates (`state[NAME]` after the step; the input NAME before):\n");
    if p.states.is_empty() {
        d.push_str("    (none)\n");
    }
    for state in &p.states {
        let _ = writeln!(d, "    {}: {} {}", state.name, state.ty, shape(state.ty));
    }
    let _ = writeln!(
        d,
        "\nSuccess: {}",
        if p.success.is_some() {
            "declared"
        } else {
            "none (`success` is None)"
        }
    );
    d.push_str("\"\"\"\n\n");
    d.replace('\\', "\\\\")
}

/// The module-level tables: input widths (0 for a scalar, -1 for a bool),
/// param defaults, term names.
fn tables(p: &Program) -> String {
    let mut t = String::new();
    t.push_str("#: Each input's width: 0 for a scalar, -1 for a bool, N for a vecN.\nINPUTS: dict[str, int] = {\n");
    for input in &p.inputs {
        let w = width_code(input.ty);
        let _ = writeln!(t, "    {}: {w},", string(&input.name));
    }
    t.push_str("}\n#: Each param's default, as the source's constant folding computes it.\nPARAMS: dict[str, Any] = {\n");
    for param in &p.params {
        let _ = writeln!(
            t,
            "    {}: {},",
            string(&param.name),
            literal(&param.default)
        );
    }
    t.push_str("}\n#: The terms, in the order `total` sums them.\nTERMS: tuple[str, ...] = (");
    for term in &p.terms {
        let _ = write!(t, "{}, ", string(&term.name));
    }
    t.push_str(")\n");
    let _ = writeln!(
        t,
        "HAS_SUCCESS: bool = {}",
        if p.success.is_some() { "True" } else { "False" }
    );
    t.push_str(
        "#: Each state's width (as for inputs), in declaration order.\nSTATES: dict[str, int] = {",
    );
    for state in &p.states {
        let _ = write!(t, "{}: {}, ", string(&state.name), width_code(state.ty));
    }
    t.push_str("}\n");
    t
}

/// The module-level table of the constants `reward` reads as arrays (`k0`,
/// `k1`, ...: the values it folded that an operation needs as an array of
/// the computation's dtype, not as a Python number).
fn constants_table(constants: &[String]) -> String {
    let mut t = String::from(
        "#: The folded constants `reward` reads as arrays (k0, k1, ...), made in the inputs' dtype.\nCONSTANTS: tuple[Any, ...] = (",
    );
    for c in constants {
        let _ = write!(t, "{c}, ");
    }
    t.push_str(")\n");
    t
}

/// An input's or a state's width in the tables: 0 for a scalar, -1 for a bool, N for a vecN.
fn width_code(ty: Type) -> i64 {
    match ty {
        Type::Scalar => 0,
        Type::Bool => -1,
        Type::Vec(n) => i64::from(n),
    }
}

/// What each target's module defines before `reward`: imports, the result
/// type, and the helpers the op table's spellings call. The reductions and
/// quaternion helpers perform the operations of `rewardc_ir::ops` in its
/// order (sums left to right; no fused multiply-add is written).
fn prelude(target: Target) -> &'static str {
    match target {
        Target::Jax => PRELUDE_JAX,
        Target::Torch => PRELUDE_TORCH,
        Target::Numpy => PRELUDE_NUMPY,
    }
}

/// The helpers that read the same in every target: `$xp` is the target's
/// module, `$sum` its sum over the
/// lane axis, `$atan2` the name of its `atan2`, `$lanes` an expression of
/// `v` whose item `k` is lane `k` of every row (the reductions read each
/// lane from it once).
macro_rules! common {
    ($xp:literal, $sum:literal, $atan2:literal, $lanes:literal) => {
        concat!(
            "
def _minimum(a: Any, b: Any) -> Any:
    # IEEE 754-2019 minimum: NaN propagates, -0 is below +0.
    return ",
            $xp,
            ".where(",
            $xp,
            ".isnan(a) | ((a == b) & ",
            $xp,
            ".signbit(a)), a, ",
            $xp,
            ".where(a < b, a, b))


def _maximum(a: Any, b: Any) -> Any:
    # IEEE 754-2019 maximum: NaN propagates, +0 is above -0.
    return ",
            $xp,
            ".where(",
            $xp,
            ".isnan(a) | ((a == b) & ~",
            $xp,
            ".signbit(a)), a, ",
            $xp,
            ".where(a > b, a, b))


def _lanes(v: Any) -> Any:
    # Lane k of every row is `_lanes(v)[k]`.
    return ",
            $lanes,
            "


#: Sums (and `dot`, `norm`, `norm1`, `mean`) over at most this many lanes add the lanes left to
#: right, the interpreter's order: in float64, bit for bit its result. Wider ones use the
#: library's own sum, which may add in any order, within the bound docs/backends.md states (the
#: ordered chain of a wide vector is many times slower under XLA and eager torch). Set it to
#: `float(\"inf\")` (`compile(reward, ordered_sums=True)` does) for every sum in that order.
ORDERED_SUM_LANES: float = 8


def _sum(v: Any) -> Any:
    # ((v0 + v1) + v2) + ..., left to right.
    if v.shape[-1] > ORDERED_SUM_LANES:
        return ",
            $xp,
            ".",
            $sum,
            "
    lanes = _lanes(v)
    acc = lanes[0]
    for k in range(1, v.shape[-1]):
        acc = acc + lanes[k]
    return acc


def _max_of(v: Any) -> Any:
    lanes = _lanes(v)
    acc = lanes[0]
    for k in range(1, v.shape[-1]):
        acc = _maximum(acc, lanes[k])
    return acc


def _min_of(v: Any) -> Any:
    lanes = _lanes(v)
    acc = lanes[0]
    for k in range(1, v.shape[-1]):
        acc = _minimum(acc, lanes[k])
    return acc


def _dot(a: Any, b: Any) -> Any:
    return _sum(a * b)


def _norm(v: Any) -> Any:
    return ",
            $xp,
            ".sqrt(_sum(v * v))


def _norm1(v: Any) -> Any:
    return _sum(",
            $xp,
            ".abs(v))


def _norm_inf(v: Any) -> Any:
    return _max_of(",
            $xp,
            ".abs(v))


def _mean(v: Any) -> Any:
    return _sum(v) / v.shape[-1]


def _wrap_angle(x: Any) -> Any:
    # ((x + pi) mod 2pi) - pi with a floored modulo: fmod is exact, and a
    # negative remainder moves up by 2pi (a zero one gives -pi either way).
    m = ",
            $xp,
            ".fmod(x + 3.141592653589793, 6.283185307179586)
    m = ",
            $xp,
            ".where(m < 0, m + 6.283185307179586, m)
    return m - 3.141592653589793


def _quat_conj(q: Any) -> Any:
    return _stack([q[..., 0], -q[..., 1], -q[..., 2], -q[..., 3]])


def _quat_mul(p: Any, q: Any) -> Any:
    # The Hamilton product as MuJoCo's mju_mulQuat writes it.
    p0, p1, p2, p3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return _stack([
        p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
        p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
        p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
        p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
    ])


def _cross(a: Any, b: Any) -> Any:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _quat_rotate(q: Any, v: Any) -> Any:
    # v + 2 (u x t) with t = w v + u x v.
    u = [q[..., 1], q[..., 2], q[..., 3]]
    w = [v[..., 0], v[..., 1], v[..., 2]]
    uv = _cross(u, w)
    t = [q[..., 0] * w[k] + uv[k] for k in range(3)]
    ut = _cross(u, t)
    return _stack([w[k] + 2.0 * ut[k] for k in range(3)])


def _quat_angle(p: Any, q: Any) -> Any:
    # 2 atan2(|r_xyz|, |r_w|) with r = conj(p) q.
    r = _quat_mul(_quat_conj(p), q)
    n = ",
            $xp,
            ".sqrt(r[..., 1] * r[..., 1] + r[..., 2] * r[..., 2] + r[..., 3] * r[..., 3])
    return 2.0 * ",
            $xp,
            ".",
            $atan2,
            "(n, ",
            $xp,
            ".abs(r[..., 0]))
"
        )
    };
}

/// The prelude of a target whose module spells the array functions as
/// NumPy does (`jax.numpy` and `numpy`): `$import` is the line that imports
/// the module as `$xp`, `$output` the docstring of `Output`, and `$float`
/// the floating dtype a batch with no floating input computes in.
macro_rules! numpy_like {
    ($import:literal, $xp:literal, $output:literal, $float:literal) => {
        concat!(
            "from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

",
            $import,
            "


class Output(NamedTuple):
    \"\"\"",
            $output,
            "\"\"\"

    total: Any
    terms: dict[str, Any]
    success: Any
    state: dict[str, Any]


def _dtype(arrays: list[Any]) -> Any:
    dtype = ",
            $xp,
            ".result_type(*arrays) if arrays else ",
            $float,
            "
    if not ",
            $xp,
            ".issubdtype(dtype, ",
            $xp,
            ".floating):
        dtype = ",
            $float,
            "
    return dtype


def _stack(parts: list[Any]) -> Any:
    return ",
            $xp,
            ".stack(",
            $xp,
            ".broadcast_arrays(*parts), axis=-1)


def _concat(parts: list[Any]) -> Any:
    batch = ",
            $xp,
            ".broadcast_shapes(*(p.shape[:-1] for p in parts))
    return ",
            $xp,
            ".concatenate([",
            $xp,
            ".broadcast_to(p, batch + p.shape[-1:]) for p in parts], axis=-1)

",
            // The lanes as views: XLA fuses the slices into one pass over the rows.
            common!(
                $xp,
                "sum(v, axis=-1)",
                "arctan2",
                "[v[..., k] for k in range(v.shape[-1])]"
            ),
            "

def _start(inputs: Mapping[str, Any]) -> tuple[Any, Any, Any]:
    arrays = {name: ",
            $xp,
            ".asarray(inputs[name]) for name in INPUTS}
    floats = [a for name, a in arrays.items() if INPUTS[name] >= 0]
    dtype = _dtype(floats)
    batch = ",
            $xp,
            ".broadcast_shapes(*(a.shape[:-1] if INPUTS[n] > 0 else a.shape for n, a in arrays.items()))

    def const(x: Any) -> Any:
        return ",
            $xp,
            ".asarray(x, dtype=",
            $xp,
            ".bool_ if isinstance(x, bool) else dtype)

    return arrays, dtype, (batch, const, tuple(const(x) for x in CONSTANTS))


def _finite(v: Any) -> Any:
    return ",
            $xp,
            ".all(",
            $xp,
            ".isfinite(v), axis=-1)


def _float(x: Any, dtype: Any) -> Any:
    return ",
            $xp,
            ".asarray(x, dtype=dtype)


def _broadcast(x: Any, batch: Any) -> Any:
    return ",
            $xp,
            ".broadcast_to(x, batch)
"
        )
    };
}

const PRELUDE_JAX: &str = numpy_like!(
    "import jax.numpy as jnp",
    "jnp",
    "The reward of each transition: a pytree.",
    "jnp.result_type(float)"
);

const PRELUDE_NUMPY: &str = numpy_like!(
    "import numpy as np",
    "np",
    "The reward of each transition.",
    "np.float64"
);

const PRELUDE_TORCH: &str = concat!(
    "from __future__ import annotations

from collections.abc import Mapping
from functools import reduce
from typing import Any, NamedTuple

import torch


class Output(NamedTuple):
    \"\"\"The reward of each transition.\"\"\"

    total: Any
    terms: dict[str, Any]
    success: Any
    state: dict[str, Any]


def _dtype(arrays: list[Any]) -> Any:
    dtype = reduce(torch.promote_types, [a.dtype for a in arrays]) if arrays else torch.float64
    if not dtype.is_floating_point:
        dtype = torch.get_default_dtype()
    return dtype


def _stack(parts: list[Any]) -> Any:
    return torch.stack(torch.broadcast_tensors(*parts), dim=-1)


def _concat(parts: list[Any]) -> Any:
    batch = torch.broadcast_shapes(*(p.shape[:-1] for p in parts))
    return torch.cat([torch.broadcast_to(p, batch + p.shape[-1:]) for p in parts], dim=-1)

",
    // The lanes as views (`unbind`: one call for all of them). A lane-major
    // copy first (`movedim(-1, 0).contiguous()`) was measured slower at every
    // width from 3 to 78 lanes (vec3 at N = 4,096: 85 against 19 us for the
    // copy and two adds), and `torch.sum` over 3 lanes slower still (167 us).
    common!(
        "torch",
        "sum(v, dim=-1)",
        "atan2",
        "v.unbind(-1)"
    ),
    "

def _start(inputs: Mapping[str, Any]) -> tuple[Any, Any, Any]:
    arrays = {name: torch.as_tensor(inputs[name]) for name in INPUTS}
    floats = [a for name, a in arrays.items() if INPUTS[name] >= 0]
    dtype = _dtype(floats)
    device = next(iter(arrays.values())).device if arrays else None
    shapes = [a.shape[:-1] if INPUTS[n] > 0 else a.shape for n, a in arrays.items()]
    # torch.broadcast_shapes costs ~20 us a call: inputs of one batch shape (the common case) skip it.
    batch = shapes[0] if shapes and all(s == shapes[0] for s in shapes) else torch.broadcast_shapes(*shapes)

    def const(x: Any) -> Any:
        return torch.tensor(x, dtype=torch.bool if isinstance(x, bool) else dtype, device=device)

    return arrays, dtype, (batch, const, _constants(const, dtype, device))


#: The folded constants as tensors, by dtype and device: eager torch pays a call for each tensor it
#: makes, so each is made once (never mutated: an output that is a constant is a copy).
_MADE: dict[Any, tuple[Any, ...]] = {}


def _constants(const: Any, dtype: Any, device: Any) -> tuple[Any, ...]:
    if torch.compiler.is_compiling():  # traced: the graph holds them
        return tuple(const(x) for x in CONSTANTS)
    made = _MADE.get((dtype, device))
    if made is None:
        made = _MADE[(dtype, device)] = tuple(const(x) for x in CONSTANTS)
    return made


def _finite(v: Any) -> Any:
    # `v - v` is 0 where a lane is finite and NaN where not, so its sum (in any order) is 0
    # exactly when every lane is finite: at N = 4,096, 27 lanes, 0.2 ms against 0.9 ms for
    # `torch.all(torch.isfinite(v), dim=-1)` (isfinite alone 0.5 ms).
    return _sum(v - v) == 0


def _float(x: Any, dtype: Any) -> Any:
    # Eager torch pays for every call: an input already in the dtype is used as it is.
    if isinstance(x, torch.Tensor) and x.dtype == dtype:
        return x
    return torch.as_tensor(x, dtype=dtype)


def _broadcast(x: Any, batch: Any) -> Any:
    return x if x.shape == batch else torch.broadcast_to(x, batch)
"
);

/// Writes the body of `reward`.
///
/// A node whose operands are all known when the module is written (a
/// constant, or an operation of constants: `log(0.1)` inside a
/// `tolerance`, a select on a constant condition) is folded: computed here
/// by the interpreter's own evaluation ([`eval::eval_node`], and
/// [`OneLane`] for the lanes of `tolerance` and the mjpc norms), so the
/// folded value is bit for bit the interpreter's. A folded scalar is then
/// written as a Python float where an infix operator or a `where` arm
/// takes it (a weakly typed number: it takes the array's dtype, as
/// `const` casts it), and every other folded value as one of the module's
/// `CONSTANTS`, made once per call (once per dtype and device in torch).
/// Params are never folded: an override replaces them per call.
struct Emitter<'p> {
    target: Target,
    program: &'p Program,
    body: Vec<String>,
    next_temp: usize,
    /// Nodes already assigned to their variable (or folded).
    done: Vec<bool>,
    /// The Python expressions a [`Writer`]'s lanes name (lanes are `Copy` handles),
    /// each with its value when it is known.
    exprs: Vec<(String, Option<Known>)>,
    /// Each node's value, when it is folded.
    known: Vec<Option<Value>>,
    /// The folded nodes' lanes, at [`eval::offsets`], for [`eval::eval_node`].
    lanes: Vec<f64>,
    offsets: Vec<usize>,
    /// The module's `CONSTANTS`, as literals: `k{i}` is item `i`.
    constants: Vec<String>,
    /// The [`Writer`] lanes (indices in `exprs`) that are an `abs`: `abs` of one is itself.
    absolute: std::collections::HashSet<usize>,
    /// Whether each node depends on an input (has the batch shape); one that does not is
    /// made of params and constants, which the module's signature takes without a batch.
    batched: Vec<bool>,
}

/// [`Emitter::batched`]: a node has the batch shape when it reads an input, or a node that does.
fn batched(nodes: &[rewardc_ir::Node]) -> Vec<bool> {
    let mut out: Vec<bool> = Vec::with_capacity(nodes.len());
    for node in nodes {
        let b = matches!(node.op, Op::Input { .. })
            || node.op.operands().iter().any(|&a| out[a as usize]);
        out.push(b);
    }
    out
}

/// A lane's value known when the module is written.
#[derive(Debug, Clone, Copy)]
enum Known {
    F(f64),
    M(bool),
}

/// The variable holding node `id`.
fn var(id: NodeId) -> String {
    format!("v{id}")
}

/// `template` with `{x}` (or `{a}`, `{b}`) replaced by operand names.
fn fill(template: &str, subs: &[(&str, &str)]) -> String {
    let mut out = template.to_string();
    for (key, value) in subs {
        out = out.replace(key, value);
    }
    out
}

/// Drops each assignment to a node's or a temporary's variable (`v3 = ...`,
/// `t7 = ...`) that no later line reads: after folding, the arm a constant
/// condition does not take, and what only it read.
fn prune(body: &mut Vec<String>) {
    let mut read = std::collections::HashSet::new();
    let mut keep = vec![true; body.len()];
    for (i, line) in body.iter().enumerate().rev() {
        let (target, expr) = match line.split_once(" = ") {
            Some((name, expr)) if is_temp(name) => (Some(name), expr),
            _ => (None, line.as_str()),
        };
        if let Some(name) = target {
            if !read.contains(name) {
                keep[i] = false;
                continue;
            }
        }
        read.extend(identifiers(expr));
    }
    let mut k = keep.iter();
    body.retain(|_| *k.next().unwrap_or(&true));
}

/// `1 / c` when `c` is a power of two whose reciprocal is a normal number: then `x / c` and
/// `x * (1 / c)` are the same real number, rounded once, so the same float for every `x`
/// (signed zeros, subnormal results, infinities and NaN included), and a multiplication costs
/// less than a division.
fn exact_reciprocal(c: f64) -> Option<f64> {
    let power_of_two = c.is_normal() && c.to_bits() & ((1u64 << 52) - 1) == 0;
    let r = 1.0 / c;
    (power_of_two && r.is_normal()).then_some(r)
}

/// `v12` or `t3`: a name the emitter gives a node or a temporary.
fn is_temp(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some('v' | 't')) && name.len() > 1 && chars.all(|c| c.is_ascii_digit())
}

/// The identifiers of a line of Python (string literals hold no temporaries' names).
fn identifiers(line: &str) -> impl Iterator<Item = &str> {
    line.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .filter(|w| !w.is_empty())
}

/// Whether a spelling is Python's operators around its operands (`{a} + {b}`,
/// `({a} < {b}) | ({a} > {b})`): those take a Python float for an operand in
/// every target, where a function (`torch.maximum`, `_minimum`) may not.
fn infix(spelling: &str) -> bool {
    fill(spelling, &[("{a}", ""), ("{b}", ""), ("{x}", "")])
        .chars()
        .all(|c| " +-*/<>=&|~()".contains(c))
}

impl Emitter<'_> {
    fn line(&mut self, text: String) {
        self.body.push(text);
    }

    fn ty(&self, id: NodeId) -> Type {
        self.program.nodes[id as usize].ty
    }

    /// The name of a folded value in `CONSTANTS` (one entry per distinct value).
    fn constant(&mut self, value: Value) -> String {
        // Keyed by its literal: the module holds the text, which reads back bit for bit.
        let text = literal(&value);
        let i = match self.constants.iter().position(|c| *c == text) {
            Some(i) => i,
            None => {
                self.constants.push(text);
                self.constants.len() - 1
            }
        };
        format!("k{i}")
    }

    /// Node `id` as an operand: its variable, or its folded value (a Python
    /// float where `number` allows a scalar to be one, else a `CONSTANTS`
    /// entry).
    fn value_of(&mut self, id: NodeId, number: bool) -> String {
        match self.known[id as usize].clone() {
            Some(Value::Scalar(x)) if number => float(x),
            Some(v) => self.constant(v),
            None => var(id),
        }
    }

    /// Operand `id` of a node of type `result`: a scalar used in a vector
    /// op gets a lane axis so it broadcasts over the lanes.
    fn operand(&mut self, id: NodeId, result: Type, number: bool) -> String {
        // A Python float broadcasts as it is, and so does an array without the batch shape (a
        // param's, a folded constant's: shape `()`); one with it needs the axis.
        let float = number && matches!(self.known[id as usize], Some(Value::Scalar(_)));
        let text = self.value_of(id, number);
        if result.is_vec() && self.ty(id) == Type::Scalar && !float && self.batched[id as usize] {
            format!("{text}[..., None]")
        } else {
            text
        }
    }

    /// An output: node `id` with the batch shape; a folded one is a fresh array in torch,
    /// whose `CONSTANTS` tensors are shared between calls.
    fn output(&mut self, id: NodeId, shape: &str) -> String {
        let folded = self.known[id as usize].is_some();
        let text = format!("_broadcast({}, {shape})", self.value_of(id, false));
        if folded && self.target == Target::Torch {
            format!("{text}.clone()")
        } else {
            text
        }
    }

    fn function(&mut self, valid: &ValidProgram) {
        let p = self.program;
        self.line("params = {} if params is None else params".into());
        self.line("arrays, dtype, (batch, const, k) = _start(inputs)".into());
        let unpack = self.body.len();
        for (i, input) in p.inputs.iter().enumerate() {
            let read = match input.ty {
                Type::Bool => format!("arrays[{}] != 0", string(&input.name)),
                _ => format!("_float(arrays[{}], dtype)", string(&input.name)),
            };
            self.line(format!("i{i} = {read}"));
        }
        // Params in order: each one's default expression (constants and
        // earlier params), then the override if one is given.
        for (i, param) in p.params.iter().enumerate() {
            self.cone(param.value);
            let name = string(&param.name);
            let default = self.value_of(param.value, false);
            self.line(format!(
                "p{i} = _float(params[{name}], dtype) if {name} in params else {default}"
            ));
        }
        let live = &valid.layout().live;
        for (i, &needed) in live.iter().enumerate() {
            if needed {
                self.assign(i as NodeId);
            }
        }
        let mut total = None::<String>;
        for term in &p.terms {
            let v = self.value_of(term.value, total.is_some());
            total = Some(match total {
                None => v,
                Some(t) => format!("{t} + {v}"),
            });
        }
        let total = match total {
            Some(t) => format!("_broadcast({t}, batch)"),
            None => "_broadcast(const(0.0), batch)".into(),
        };
        self.line(format!("total = {total}"));
        let terms: Vec<String> = p
            .terms
            .iter()
            .map(|t| format!("{}: {}", string(&t.name), self.output(t.value, "batch")))
            .collect();
        self.line(format!("terms = {{{}}}", terms.join(", ")));
        let success = match p.success {
            Some(s) => self.output(s, "batch"),
            None => "None".into(),
        };
        let states: Vec<String> = p
            .states
            .iter()
            .map(|s| {
                let shape = match s.ty {
                    Type::Vec(n) => format!("tuple(batch) + ({n},)"),
                    _ => "batch".into(),
                };
                format!("{}: {}", string(&s.name), self.output(s.next, &shape))
            })
            .collect();
        self.line(format!("state = {{{}}}", states.join(", ")));
        self.line(format!("return Output(total, terms, {success}, state)"));
        prune(&mut self.body);
        if !self.constants.is_empty() {
            let names: Vec<String> = (0..self.constants.len()).map(|i| format!("k{i}")).collect();
            self.body
                .insert(unpack, format!("{}, = k", names.join(", ")));
        }
    }

    /// Assigns every node `id` depends on, then `id`, in arena order.
    fn cone(&mut self, id: NodeId) {
        let mut needed = std::collections::BTreeSet::new();
        let mut stack = vec![id];
        while let Some(i) = stack.pop() {
            if self.done[i as usize] || !needed.insert(i) {
                continue;
            }
            stack.extend(self.program.nodes[i as usize].op.operands());
        }
        for i in needed {
            self.assign(i);
        }
    }

    fn assign(&mut self, id: NodeId) {
        if self.done[id as usize] {
            return;
        }
        self.done[id as usize] = true;
        if let Some(value) = self.fold(id) {
            self.know(id, value);
            return;
        }
        if let Some(value) = self.node(id) {
            self.line(format!("{} = {value}", var(id)));
        }
    }

    /// Node `id` folded, when its operands all are (never an input or a param).
    fn fold(&mut self, id: NodeId) -> Option<Value> {
        let nodes = &self.program.nodes;
        let op = &nodes[id as usize].op;
        if matches!(op, Op::Input { .. } | Op::Param { .. }) {
            return None;
        }
        if !op
            .operands()
            .iter()
            .all(|&o| self.known[o as usize].is_some())
        {
            return None;
        }
        let none = |_: usize, _: &mut [f64]| unreachable!("a folded node reads no input or param");
        eval::eval_node(
            nodes,
            &self.offsets,
            id as usize,
            &mut self.lanes,
            &none,
            &none,
        );
        let at = self.offsets[id as usize];
        let ty = nodes[id as usize].ty;
        Value::from_lanes(ty, &self.lanes[at..at + ty.width()])
    }

    fn know(&mut self, id: NodeId, value: Value) {
        let at = self.offsets[id as usize];
        let lanes = value.lanes();
        self.lanes[at..at + lanes.len()].copy_from_slice(&lanes);
        self.known[id as usize] = Some(value);
    }

    /// The expression of node `id` (its operands already assigned and some
    /// of them not folded), or None when the node was folded after all
    /// (`tolerance` or a norm whose lanes all fold, a select on a folded
    /// condition whose arm is folded).
    fn node(&mut self, id: NodeId) -> Option<String> {
        let p = self.program;
        let node = &p.nodes[id as usize];
        let t = self.target;
        Some(match &node.op {
            Op::Const { value } => unreachable!("constants fold: {value:?}"),
            Op::Input { index } => format!("i{index}"),
            Op::Param { index } => match node.ty {
                // A bool param is true where its value is not zero (NaN included).
                Type::Bool => format!("p{index} != 0"),
                _ => format!("p{index}"),
            },
            Op::Unary { op, arg } => {
                let x = match op.how() {
                    UnaryHow::Reduce { .. } | UnaryHow::Map { .. }
                        if self.ty(*arg) == Type::Scalar =>
                    {
                        format!("{}[..., None]", var(*arg))
                    }
                    _ => var(*arg),
                };
                fill(op.spelling(t), &[("{x}", &x)])
            }
            Op::Binary { op, lhs, rhs } => {
                let divisor = match (op, &self.known[*rhs as usize]) {
                    (BinaryOp::Div, Some(Value::Scalar(c))) => exact_reciprocal(*c),
                    _ => None,
                };
                if let Some(r) = divisor {
                    let a = self.operand(*lhs, node.ty, true);
                    let spelling = BinaryOp::Mul.spelling(t);
                    return Some(fill(spelling, &[("{a}", &a), ("{b}", &float(r))]));
                }
                let number = infix(op.spelling(t));
                let a = self.operand(*lhs, node.ty, number);
                let b = self.operand(*rhs, node.ty, number);
                fill(op.spelling(t), &[("{a}", &a), ("{b}", &b)])
            }
            Op::Select {
                cond,
                then,
                otherwise,
            } => {
                if let Some(Value::Bool(c)) = self.known[*cond as usize] {
                    let arm = if c { *then } else { *otherwise };
                    if let Some(value) = self.known[arm as usize].clone() {
                        self.know(id, value);
                        return None;
                    }
                    return Some(var(arm));
                }
                // A vector's arms need the condition's lane axis.
                let c = if node.ty.is_vec() {
                    format!("{}[..., None]", var(*cond))
                } else {
                    var(*cond)
                };
                // One arm at least an array, so the result has the computation's dtype.
                let both = self.known[*then as usize].is_some()
                    && self.known[*otherwise as usize].is_some();
                let a = self.value_of(*then, !both);
                let b = self.value_of(*otherwise, true);
                format!("{}.where({c}, {a}, {b})", module(t))
            }
            Op::Component { arg, axis } => format!("{}[..., {axis}]", var(*arg)),
            Op::MakeVec3 { x, y, z } => {
                let parts = [*x, *y, *z].map(|q| self.value_of(q, false));
                format!("_stack([{}])", parts.join(", "))
            }
            Op::Slice { arg, start, end } => format!("{}[..., {start}:{end}]", var(*arg)),
            Op::Concat { parts } => {
                // A scalar part becomes one lane (an axis of its own, batched or not).
                let parts: Vec<String> = parts
                    .iter()
                    .map(|&q| {
                        let text = self.value_of(q, false);
                        match self.ty(q) {
                            Type::Scalar => format!("{text}[..., None]"),
                            _ => text,
                        }
                    })
                    .collect();
                format!("_concat([{}])", parts.join(", "))
            }
            Op::Tolerance {
                sigmoid,
                x,
                lo,
                hi,
                margin,
                value_at_margin,
            } => {
                let [x, lo, hi, m, v] =
                    [*x, *lo, *hi, *margin, *value_at_margin].map(|o| self.lane(o, node.ty));
                let mut w = Writer { e: self };
                let out = ops::tolerance(&mut w, *sigmoid, x, lo, hi, m, v);
                return self.finish(id, out);
            }
            Op::Norm { norm, arg, params } => {
                let lanes: Vec<Expr> = match self.ty(*arg) {
                    Type::Vec(n) => match self.known[*arg as usize].clone() {
                        Some(v) => v
                            .lanes()
                            .into_iter()
                            .map(|x| self.known_expr(Known::F(x)))
                            .collect(),
                        None => (0..n)
                            .map(|k| self.expr(format!("{}[..., {k}]", var(*arg))))
                            .collect(),
                    },
                    _ => vec![self.lane(*arg, Type::Scalar)],
                };
                let params: Vec<Expr> =
                    params.iter().map(|&q| self.lane(q, Type::Scalar)).collect();
                let mut w = Writer { e: self };
                let out = ops::mjpc_norm(&mut w, *norm, &lanes, &params);
                return self.finish(id, out);
            }
        })
    }

    /// Operand `id` of a lane-wise `tolerance` (or a norm's scalar) as a [`Writer`] lane.
    fn lane(&mut self, id: NodeId, result: Type) -> Expr {
        match self.known[id as usize].clone() {
            Some(Value::Scalar(x)) => self.known_expr(Known::F(x)),
            Some(Value::Bool(b)) => self.known_expr(Known::M(b)),
            Some(v) => {
                let text = self.constant(v);
                self.expr(text)
            }
            None => {
                let text = self.operand(id, result, false);
                self.expr(text)
            }
        }
    }

    /// The node's expression from its [`Writer`] result (None: folded).
    fn finish(&mut self, id: NodeId, out: Expr) -> Option<String> {
        match self.exprs[out.0] {
            (_, Some(Known::F(x))) => {
                let value = match self.ty(id) {
                    Type::Vec(n) => Value::Vec(vec![x; n as usize]),
                    _ => Value::Scalar(x),
                };
                self.know(id, value);
                None
            }
            (_, Some(Known::M(b))) => {
                self.know(id, Value::Bool(b));
                None
            }
            (ref text, None) => Some(text.clone()),
        }
    }

    /// A handle on the Python expression `text`.
    fn expr(&mut self, text: String) -> Expr {
        self.exprs.push((text, None));
        Expr(self.exprs.len() - 1)
    }

    /// A handle on a value known here.
    fn known_expr(&mut self, value: Known) -> Expr {
        self.exprs.push((String::new(), Some(value)));
        Expr(self.exprs.len() - 1)
    }

    /// A fresh temporary holding `value`, as a handle.
    fn temp(&mut self, value: String) -> Expr {
        let name = format!("t{}", self.next_temp);
        self.next_temp += 1;
        self.line(format!("{name} = {value}"));
        self.expr(name)
    }
}

/// The target's array module as the emitted code names it.
fn module(t: Target) -> &'static str {
    match t {
        Target::Jax => "jnp",
        Target::Torch => "torch",
        Target::Numpy => "np",
    }
}

/// [`Lanes`] that writes each lane operation as a statement of the
/// emitted function, spelled as the op table spells the op. A lane is a
/// whole array (every lane of a vector at once: the operations are lane by
/// lane). An operation of known lanes is not written: [`OneLane`] (the
/// interpreter's lanes) computes it.
struct Writer<'e, 'p> {
    e: &'e mut Emitter<'p>,
}

const ZERO: u64 = 0;
const NEG_ZERO: u64 = 0x8000_0000_0000_0000;
const ONE: u64 = 0x3ff0_0000_0000_0000;

/// A lane of [`Writer`]: the index of a Python expression in [`Emitter::exprs`].
#[derive(Debug, Clone, Copy)]
struct Expr(usize);

impl Writer<'_, '_> {
    fn f(&self, x: Expr) -> Option<f64> {
        match self.e.exprs[x.0].1 {
            Some(Known::F(v)) => Some(v),
            _ => None,
        }
    }

    /// A known lane's bits, to match the constants of the identities (`-0.0` is not `0.0`).
    fn bits(&self, x: Expr) -> Option<u64> {
        self.f(x).map(f64::to_bits)
    }

    fn m(&self, x: Expr) -> Option<bool> {
        match self.e.exprs[x.0].1 {
            Some(Known::M(b)) => Some(b),
            _ => None,
        }
    }

    /// Lane `x` as an operand: its expression, or its known value (a Python
    /// float where `number` allows, else a `CONSTANTS` entry).
    fn text(&mut self, x: Expr, number: bool) -> String {
        match self.e.exprs[x.0].clone() {
            (text, None) => text,
            (_, Some(Known::F(v))) if number => float(v),
            (_, Some(Known::F(v))) => self.e.constant(Value::Scalar(v)),
            (_, Some(Known::M(b))) => self.e.constant(Value::Bool(b)),
        }
    }

    fn unary(&mut self, op: UnaryOp, x: Expr) -> Expr {
        let x = self.text(x, false);
        let text = fill(op.spelling(self.e.target), &[("{x}", &x)]);
        self.e.temp(text)
    }

    fn binary(&mut self, op: BinaryOp, a: Expr, b: Expr) -> Expr {
        let spelling = op.spelling(self.e.target);
        let number = infix(spelling);
        let (a, b) = (self.text(a, number), self.text(b, number));
        let text = fill(spelling, &[("{a}", &a), ("{b}", &b)]);
        self.e.temp(text)
    }

    /// `f` of two known lanes, or the op written out.
    fn fold2(
        &mut self,
        op: BinaryOp,
        a: Expr,
        b: Expr,
        f: fn(&mut OneLane, f64, f64) -> f64,
    ) -> Expr {
        match (self.f(a), self.f(b)) {
            (Some(x), Some(y)) => self.e.known_expr(Known::F(f(&mut OneLane, x, y))),
            _ => self.binary(op, a, b),
        }
    }

    fn fold1(&mut self, op: UnaryOp, a: Expr, f: fn(&mut OneLane, f64) -> f64) -> Expr {
        match self.f(a) {
            Some(x) => self.e.known_expr(Known::F(f(&mut OneLane, x))),
            None => self.unary(op, a),
        }
    }
}

impl Lanes for Writer<'_, '_> {
    type F = Expr;
    type M = Expr;
    fn known(&self, a: Expr) -> Option<f64> {
        self.f(a)
    }
    fn constant(&mut self, x: f64) -> Expr {
        self.e.known_expr(Known::F(x))
    }
    // The identities below hold for every operand, signed zeros, infinities and NaN included
    // (`x + 0` does not: -0 + 0 is +0), so leaving the operation out changes no bit.
    fn add(&mut self, a: Expr, b: Expr) -> Expr {
        match (self.bits(a), self.bits(b)) {
            (_, Some(NEG_ZERO)) => a,
            (Some(NEG_ZERO), _) => b,
            _ => self.fold2(BinaryOp::Add, a, b, OneLane::add),
        }
    }
    fn sub(&mut self, a: Expr, b: Expr) -> Expr {
        match self.bits(b) {
            Some(ZERO) => a,
            _ => self.fold2(BinaryOp::Sub, a, b, OneLane::sub),
        }
    }
    fn mul(&mut self, a: Expr, b: Expr) -> Expr {
        match (self.bits(a), self.bits(b)) {
            (_, Some(ONE)) => a,
            (Some(ONE), _) => b,
            _ => self.fold2(BinaryOp::Mul, a, b, OneLane::mul),
        }
    }
    fn div(&mut self, a: Expr, b: Expr) -> Expr {
        match (
            self.bits(b),
            self.f(a),
            self.f(b).and_then(exact_reciprocal),
        ) {
            (Some(ONE), _, _) => a,
            (_, None, Some(r)) => {
                let r = self.constant(r);
                self.binary(BinaryOp::Mul, a, r)
            }
            _ => self.fold2(BinaryOp::Div, a, b, OneLane::div),
        }
    }
    fn min(&mut self, a: Expr, b: Expr) -> Expr {
        self.fold2(BinaryOp::Min, a, b, OneLane::min)
    }
    fn max(&mut self, a: Expr, b: Expr) -> Expr {
        self.fold2(BinaryOp::Max, a, b, OneLane::max)
    }
    fn neg(&mut self, a: Expr) -> Expr {
        self.fold1(UnaryOp::Neg, a, OneLane::neg)
    }
    fn abs(&mut self, a: Expr) -> Expr {
        // `abs` only clears the sign bit, so `abs(abs(x))` is `abs(x)`, NaN included.
        if self.e.absolute.contains(&a.0) {
            return a;
        }
        let r = self.fold1(UnaryOp::Abs, a, OneLane::abs);
        self.e.absolute.insert(r.0);
        r
    }
    fn sqrt(&mut self, a: Expr) -> Expr {
        self.fold1(UnaryOp::Sqrt, a, OneLane::sqrt)
    }
    fn compare(&mut self, op: BinaryOp, a: Expr, b: Expr) -> Expr {
        debug_assert!(matches!(op.how(), BinaryHow::Compare { .. }));
        match (self.f(a), self.f(b)) {
            (Some(x), Some(y)) => self.e.known_expr(Known::M(OneLane.compare(op, x, y))),
            _ => self.binary(op, a, b),
        }
    }
    fn and(&mut self, a: Expr, b: Expr) -> Expr {
        match (self.m(a), self.m(b)) {
            (Some(x), Some(y)) => self.e.known_expr(Known::M(OneLane.and(x, y))),
            // `false & c` is false and `true & c` is `c`, whatever `c` is.
            (Some(false), _) | (_, Some(false)) => self.e.known_expr(Known::M(false)),
            (Some(true), _) => b,
            (_, Some(true)) => a,
            _ => self.binary(BinaryOp::And, a, b),
        }
    }
    fn select(&mut self, c: Expr, t: Expr, o: Expr) -> Expr {
        if let Some(c) = self.m(c) {
            return if c { t } else { o };
        }
        // One arm at least an array, so the result has the computation's dtype.
        let both = self.f(t).is_some() && self.f(o).is_some();
        let (c, t, o) = (self.text(c, false), self.text(t, !both), self.text(o, true));
        let text = format!("{}.where({c}, {t}, {o})", module(self.e.target));
        self.e.temp(text)
    }
    fn call(&mut self, f: Libm, x: Expr, y: Expr) -> Expr {
        if let (Some(a), Some(b)) = (self.f(x), self.f(y).or((f.arity() == 1).then_some(0.0))) {
            return self.e.known_expr(Known::F(OneLane.call(f, a, b)));
        }
        let spelling = f.spelling(self.e.target);
        let text = if f.arity() == 1 {
            let x = self.text(x, false);
            fill(spelling, &[("{x}", &x)])
        } else {
            let (a, b) = (self.text(x, false), self.text(y, false));
            fill(spelling, &[("{a}", &a), ("{b}", &b)])
        };
        self.e.temp(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every op of the table has a spelling in every target, with the
    /// placeholders its operands fill.
    #[test]
    fn every_op_has_a_spelling_for_every_target() {
        for &t in &Target::ALL {
            for &op in UnaryOp::ALL {
                let s = op.spelling(t);
                assert!(s.contains("{x}"), "{op:?} in {}: {s:?}", t.name());
            }
            for &op in BinaryOp::ALL {
                let s = op.spelling(t);
                assert!(
                    s.contains("{a}") && s.contains("{b}"),
                    "{op:?} in {}: {s:?}",
                    t.name()
                );
            }
            for f in Libm::ALL {
                let s = f.spelling(t);
                let ok = if f.arity() == 1 {
                    s.contains("{x}")
                } else {
                    s.contains("{a}") && s.contains("{b}")
                };
                assert!(ok, "{f:?} in {}: {s:?}", t.name());
            }
        }
    }

    #[test]
    fn floats_read_back_bit_for_bit() {
        assert_eq!(float(0.1), "0.1");
        assert_eq!(float(-0.0), "-0.0");
        assert_eq!(float(1e-300), "1e-300");
        assert_eq!(float(f64::NAN), "float(\"nan\")");
        assert_eq!(float(f64::NEG_INFINITY), "float(\"-inf\")");
        assert_eq!(float(5e-324), "5e-324");
    }

    #[test]
    fn a_module_names_its_inputs_params_and_terms() {
        let text = "reward reach\ninput grip: vec3 from achieved_goal\ninput goal: vec3 from desired_goal\nparam w = 2.0\nterm reach = -w * norm(grip - goal)\nsuccess norm(grip - goal) < 0.05\n";
        let source = rewardc_diagnostics::SourceFile::new("reach.reward", text);
        let file = rewardc_syntax::parse(text).expect("parses");
        let checked = rewardc_check::check(&file, &source).expect("checks");
        for t in Target::ALL {
            let py = emit(&checked.program, t);
            assert!(
                py.contains("    grip: vec3 (..., 3), from achieved_goal"),
                "{py}"
            );
            assert!(py.contains("    w: scalar = 2"), "{py}");
            assert!(py.contains("def reward(inputs"), "{py}");
            assert!(!py.contains("rewardc\n") && !py.contains("import rewardc"));
        }
    }
}
