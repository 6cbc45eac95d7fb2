"""Writes tests/ui/valid/NAME.{reward,inputs.json,expected.json}.

Every expected value is computed here, in plain Python, from the language
reference (docs/language.md) through the helpers in ieee.py: each case's
`compute` is a hand translation of its reward, never rewardc's output.

    python3 tests/ui/gen/valid_cases.py
"""

import json
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ieee import (
    INF,
    NAN,
    abs_,
    add,
    clamp,
    dist,
    dist1,
    div,
    dot,
    eq,
    exp,
    ge,
    gt,
    le,
    log,
    lt,
    max_,
    min_,
    mul,
    ne,
    neg,
    norm,
    norm1,
    pow_,
    select,
    sqrt,
    step,
    sub,
    sum_,
    tanh,
    to_json,
    total,
    vec3,
)

OUT = Path(__file__).resolve().parent.parent / "valid"
CASES = []


def case(name, source, inputs, compute):
    """`compute(row)` returns ([(term, value), ...] in declaration order, success or None)."""
    CASES.append((name, source, inputs, compute))


# ---------------------------------------------------------------- precedence

case(
    "precedence_power",
    """\
# `^` binds tighter than unary minus, is right associative, and its right
# operand may be negated.
reward precedence_power
input x: scalar

term neg_pow = -x ^ 2          # -(x ^ 2)
term neg_exp = x ^ -2          # x ^ (-2)
term right = 2 ^ 3 ^ 2         # 2 ^ (3 ^ 2) = 512
term neg_chain = 2 ^ -1 ^ 2    # 2 ^ (-(1 ^ 2)) = 0.5
term paren = (-x) ^ 2
term times = -x ^ 2 * 3        # (-(x ^ 2)) * 3
term double_neg = x ^ - -1     # x ^ (-(-1))
""",
    {"x": [3.0, -2.0, 0.5, -0.5]},
    lambda r: (
        [
            ("neg_pow", neg(pow_(r["x"], 2.0))),
            ("neg_exp", pow_(r["x"], neg(2.0))),
            ("right", pow_(2.0, pow_(3.0, 2.0))),
            ("neg_chain", pow_(2.0, neg(pow_(1.0, 2.0)))),
            ("paren", pow_(neg(r["x"]), 2.0)),
            ("times", mul(neg(pow_(r["x"], 2.0)), 3.0)),
            ("double_neg", pow_(r["x"], neg(neg(1.0)))),
        ],
        None,
    ),
)

case(
    "precedence_arithmetic",
    """\
reward precedence_arithmetic
input a: scalar
input b: scalar
input c: scalar

term left_sub = a - b - c      # (a - b) - c
term div_mul = a / b * c       # (a / b) * c
term mul_div = a * b / c       # (a * b) / c
term mixed = a - b * c + a     # (a - (b * c)) + a
term neg_mul = a * -b
term neg_neg = -a - -b
term pow_in_sum = a + b * c ^ 2  # a + (b * (c ^ 2))
term div_div = a / b / c       # (a / b) / c
""",
    {"a": [10.0, 1.0, -7.5], "b": [4.0, 3.0, 0.25], "c": [2.0, 7.0, -3.0]},
    lambda r: (
        [
            ("left_sub", sub(sub(r["a"], r["b"]), r["c"])),
            ("div_mul", mul(div(r["a"], r["b"]), r["c"])),
            ("mul_div", div(mul(r["a"], r["b"]), r["c"])),
            ("mixed", add(sub(r["a"], mul(r["b"], r["c"])), r["a"])),
            ("neg_mul", mul(r["a"], neg(r["b"]))),
            ("neg_neg", sub(neg(r["a"]), neg(r["b"]))),
            ("pow_in_sum", add(r["a"], mul(r["b"], pow_(r["c"], 2.0)))),
            ("div_div", div(div(r["a"], r["b"]), r["c"])),
        ],
        None,
    ),
)


def _bool_prec(r):
    a, b, c, x = r["a"], r["b"], r["c"], r["x"]
    one = lambda p: 1.0 if p else 0.0  # noqa: E731
    return (
        [
            ("not_and", one((not a) and b)),  # (not a) and b
            ("or_and", one(a or (b and c))),  # a or (b and c)
            ("not_not", one(bool(a))),
            ("not_cmp", one((not gt(x, 0.0)) or c)),  # not (x > 0) or c
            ("cmp_and", one(gt(x, 0.0) and lt(x, 2.0))),
            ("arith_cmp", one(lt(add(x, 1.0), mul(2.0, x)))),  # (x + 1) < (2 * x)
        ],
        (not a) and b,
    )


case(
    "precedence_bool",
    """\
# Loosest first: or, and, not, comparisons, arithmetic.
reward precedence_bool
input a: bool
input b: bool
input c: bool
input x: scalar

success not a and b

term not_and = if not a and b then 1 else 0
term or_and = if a or b and c then 1 else 0
term not_not = if not not a then 1 else 0
term not_cmp = if not x > 0 or c then 1 else 0
term cmp_and = if x > 0 and x < 2 then 1 else 0
term arith_cmp = if x + 1 < 2 * x then 1 else 0
""",
    {
        "a": [False, False, False, False, True, True, True, True],
        "b": [False, False, True, True, False, False, True, True],
        "c": [False, True, False, True, False, True, False, True],
        "x": [-1.0, 0.5, 1.5, 3.0, 0.0, 2.0, 1.0, -0.0],
    },
    _bool_prec,
)


def _if_nesting(r):
    a, b, x = r["a"], r["b"], r["x"]
    return (
        [
            # else binds to the nearest if
            ("inner_then", select(a, select(b, 1.0, 2.0), 3.0)),
            ("else_if", select(a, 1.0, select(b, 2.0, 3.0))),
            # an else arm extends as far right as it can
            ("wide_else", select(a, 1.0, add(2.0, x))),
            ("paren_if", add(select(a, 1.0, 2.0), x)),
            ("deep", select(a, select(b, select(gt(x, 0.0), 1.0, 2.0), 3.0), 4.0)),
        ],
        None,
    )


case(
    "if_nesting",
    """\
reward if_nesting
input a: bool
input b: bool
input x: scalar

term inner_then = if a then if b then 1 else 2 else 3
term else_if = if a then 1 else if b then 2 else 3
term wide_else = if a then 1 else 2 + x
term paren_if = (if a then 1 else 2) + x
term deep = if a then if b then if x > 0 then 1 else 2 else 3 else 4
""",
    {"a": [True, True, False, False, True], "b": [True, False, True, False, True], "x": [10.0, 10.0, 10.0, 10.0, -1.0]},
    _if_nesting,
)

# ---------------------------------------------------------------- built-ins

XS = [2.0, -3.5, 0.0, 0.25, 100.0]


def _scalar_builtins(r):
    x, y = r["x"], r["y"]
    return (
        [
            ("abs", abs_(x)),
            ("sqrt", sqrt(abs_(x))),
            ("exp", exp(mul(x, 0.1))),
            ("log", log(add(abs_(x), 1.0))),
            ("tanh", tanh(x)),
            ("step", step(x)),
            ("min", min_(x, y)),
            ("max", max_(x, y)),
            ("clamp", clamp(x, -1.0, 1.0)),
            ("clamp_y", clamp(y, x, 1.0)),
        ],
        None,
    )


case(
    "builtins_scalar",
    """\
reward builtins_scalar
input x: scalar
input y: scalar

term abs = abs(x)
term sqrt = sqrt(abs(x))
term exp = exp(x * 0.1)
term log = log(abs(x) + 1)
term tanh = tanh(x)
term step = step(x)
term min = min(x, y)
term max = max(x, y)
term clamp = clamp(x, -1, 1)
term clamp_y = clamp(y, x, 1)
""",
    {"x": XS, "y": [1.0, -4.0, 0.5, 0.25, -100.0]},
    _scalar_builtins,
)


def _lanes(prefix, v):
    return [(f"{prefix}_x", v[0]), (f"{prefix}_y", v[1]), (f"{prefix}_z", v[2])]


def _vec_builtins(r):
    v, w = r["v"], r["w"]
    out = []
    out += _lanes("abs", abs_(v))
    out += _lanes("sqrt", sqrt(abs_(v)))
    out += _lanes("exp", exp(v))
    out += _lanes("log", log(abs_(v)))
    out += _lanes("tanh", tanh(v))
    out += _lanes("step", step(v))
    out += _lanes("min", min_(v, w))
    out += _lanes("max", max_(v, w))
    out += _lanes("clamp", clamp(v, w, 2.0))
    return (out, None)


_vec_src = ["reward builtins_vec3", "input v: vec3", "input w: vec3", ""]
for _f, _e in [
    ("abs", "abs(v)"),
    ("sqrt", "sqrt(abs(v))"),
    ("exp", "exp(v)"),
    ("log", "log(abs(v))"),
    ("tanh", "tanh(v)"),
    ("step", "step(v)"),
    ("min", "min(v, w)"),
    ("max", "max(v, w)"),
    ("clamp", "clamp(v, w, 2)"),
]:
    for _c in "xyz":
        _vec_src.append(f"term {_f}_{_c} = {_e}.{_c}")
case(
    "builtins_vec3",
    "# Every componentwise built-in applied to vec3 arguments, lane by lane.\n" + "\n".join(_vec_src) + "\n",
    {"v": [(1.5, -2.0, 0.0), (-0.25, 3.0, 10.0)], "w": [(0.0, 0.0, 0.0), (-1.0, 4.0, 1.0)]},
    _vec_builtins,
)


def _broadcast(r):
    v, s = r["v"], r["s"]
    out = []
    out += _lanes("clamp", clamp(v, -1.0, 1.0))
    out += _lanes("min", min_(v, 0.5))
    out += _lanes("max", max_(0.5, v))
    out += _lanes("times", mul(v, s))
    out += _lanes("rsub", sub(s, v))
    out += _lanes("div", div(v, s))
    out += _lanes("rdiv", div(s, v))
    out += _lanes("plus", add(s, v))
    out += _lanes("sclamp", clamp(s, vec3(-1.0, 0.0, 1.0), vec3(0.0, 1.0, 2.0)))
    return (out, None)


_bc_src = [
    "# A scalar operand applies to every component of a vec3 operand.",
    "reward broadcasting",
    "input v: vec3",
    "input s: scalar",
    "",
]
for _f, _e in [
    ("clamp", "clamp(v, -1, 1)"),
    ("min", "min(v, 0.5)"),
    ("max", "max(0.5, v)"),
    ("times", "(v * s)"),
    ("rsub", "(s - v)"),
    ("div", "(v / s)"),
    ("rdiv", "(s / v)"),
    ("plus", "(s + v)"),
    ("sclamp", "clamp(s, vec3(-1, 0, 1), vec3(0, 1, 2))"),
]:
    for _c in "xyz":
        _bc_src.append(f"term {_f}_{_c} = {_e}.{_c}")
case(
    "broadcasting",
    "\n".join(_bc_src) + "\n",
    {"v": [(-2.0, 0.25, 3.0), (0.5, -0.75, 1.0)], "s": [2.0, 0.5]},
    _broadcast,
)


def _reductions(r):
    a, b = r["a"], r["b"]
    return (
        [
            ("norm", norm(a)),
            ("norm1", norm1(a)),
            ("dist", dist(a, b)),
            ("dist1", dist1(a, b)),
            ("dot", dot(a, b)),
            ("sum", sum_(a)),
        ],
        None,
    )


case(
    "reductions",
    """\
# Reductions associate left to right: sum(v) is (v.x + v.y) + v.z. The
# second row makes the order visible: (1e16 + 1) - 1e16 is 0, not 1.
reward reductions
input a: vec3
input b: vec3

term norm = norm(a)
term norm1 = norm1(a)
term dist = dist(a, b)
term dist1 = dist1(a, b)
term dot = dot(a, b)
term sum = sum(a)
""",
    {
        "a": [(3.0, 4.0, 12.0), (1e16, 1.0, -1e16), (-1.0, -2.0, 2.0)],
        "b": [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0)],
    },
    _reductions,
)


def _components(r):
    a, b = r["a"], r["b"]
    return (
        [
            ("ax", a[0]),
            ("ay", a[1]),
            ("az", a[2]),
            ("diff_z", sub(a, b)[2]),
            ("literal_y", vec3(1.0, 2.0, 3.0)[1]),
            ("call_x", abs_(b)[0]),
            ("neg_comp", neg(a[0])),  # -a.x is -(a.x)
            ("pow_comp", pow_(a[1], 2.0)),  # a.y ^ 2 is (a.y) ^ 2
        ],
        None,
    )


case(
    "components",
    """\
reward components
input a: vec3
input b: vec3

term ax = a.x
term ay = a.y
term az = a.z
term diff_z = (a - b).z
term literal_y = vec3(1, 2, 3).y
term call_x = abs(b).x
term neg_comp = -a.x
term pow_comp = a.y ^ 2
""",
    {"a": [(1.0, 2.0, 3.0), (-4.0, 0.5, 9.0)], "b": [(-1.0, 0.0, 1.0), (2.0, 2.0, 2.0)]},
    _components,
)


def _bool_values(r):
    done, x = r["done"], r["x"]
    enabled = True
    disabled = not enabled
    strict = enabled and not disabled
    return (
        [
            ("gated", select(enabled and done, -1.0, 0.0)),
            ("off", select(disabled, 100.0, 0.0)),
            ("strict_pos", select(strict and gt(x, 0.0), 1.0, 0.0)),
            ("flag", select(select(done, False, True), 1.0, 0.0)),
        ],
        done or gt(x, 1.0),
    )


case(
    "bool_inputs_params",
    """\
reward bool_inputs_params
input done: bool from info.is_success
input x: scalar

param enabled = true
param disabled = not enabled
param strict = enabled and not disabled

success done or x > 1

term gated = if enabled and done then -1 else 0
term off = if disabled then 100 else 0
term strict_pos = if strict and x > 0 then 1 else 0
term flag = if (if done then false else true) then 1 else 0
""",
    {"done": [True, False, False, True], "x": [0.0, 2.0, -1.0, 5.0]},
    _bool_values,
)

# ---------------------------------------------------------------- NaN, inf, -0


def _nan_minmax(r):
    x, y = r["x"], r["y"]
    return (
        [
            ("min_xy", min_(x, y)),
            ("min_yx", min_(y, x)),
            ("max_xy", max_(x, y)),
            ("max_yx", max_(y, x)),
            # 1 / z exposes the sign of a zero: -inf for -0, inf for +0.
            ("min_zeros", div(1.0, min_(0.0, -0.0))),
            ("min_zeros_rev", div(1.0, min_(-0.0, 0.0))),
            ("max_zeros", div(1.0, max_(-0.0, 0.0))),
            ("max_zeros_rev", div(1.0, max_(0.0, -0.0))),
            ("min_inputs_inv", div(1.0, min_(x, y))),
            ("max_inputs_inv", div(1.0, max_(x, y))),
            ("vmin_y", min_(vec3(1.0, x, 3.0), 2.0)[1]),
            ("vmax_z", max_(vec3(x, y, 5.0), vec3(0.0, 0.0, div(0.0, 0.0)))[2]),
        ],
        None,
    )


case(
    "nan_min_max",
    """\
# min and max propagate NaN from either side and order -0 below +0.
reward nan_min_max
input x: scalar
input y: scalar

term min_xy = min(x, y)
term min_yx = min(y, x)
term max_xy = max(x, y)
term max_yx = max(y, x)
term min_zeros = 1 / min(0, -0)
term min_zeros_rev = 1 / min(-0, 0)
term max_zeros = 1 / max(-0, 0)
term max_zeros_rev = 1 / max(0, -0)
term min_inputs_inv = 1 / min(x, y)
term max_inputs_inv = 1 / max(x, y)
term vmin_y = min(vec3(1, x, 3), 2).y
term vmax_z = max(vec3(x, y, 5), vec3(0, 0, 0 / 0)).z
""",
    {"x": [NAN, 1.0, NAN, 0.0, -0.0, -INF], "y": [1.0, NAN, NAN, -0.0, 0.0, 3.0]},
    _nan_minmax,
)


def _nan_cmp(r):
    x, y = r["x"], r["y"]
    one = lambda p: 1.0 if p else 0.0  # noqa: E731
    return (
        [
            ("lt", one(lt(x, y))),
            ("le", one(le(x, y))),
            ("gt", one(gt(x, y))),
            ("ge", one(ge(x, y))),
            ("eq", one(eq(x, y))),
            ("ne", one(ne(x, y))),
            ("not_eq", one(not eq(x, y))),
            ("self_eq", one(eq(x, x))),
            ("self_ne", one(ne(x, x))),
        ],
        ne(x, y),
    )


case(
    "nan_comparisons",
    """\
# A comparison with NaN is false: `!=` too (it is ordered), while
# `not (x == y)` is true.
reward nan_comparisons
input x: scalar
input y: scalar

success x != y

term lt = if x < y then 1 else 0
term le = if x <= y then 1 else 0
term gt = if x > y then 1 else 0
term ge = if x >= y then 1 else 0
term eq = if x == y then 1 else 0
term ne = if x != y then 1 else 0
term not_eq = if not (x == y) then 1 else 0
term self_eq = if x == x then 1 else 0
term self_ne = if x != x then 1 else 0
""",
    {"x": [NAN, 1.0, NAN, 1.0, 2.0, 1.0, -0.0, INF, -INF], "y": [1.0, NAN, NAN, 2.0, 1.0, 1.0, 0.0, INF, INF]},
    _nan_cmp,
)


def _step_edges(r):
    x = r["x"]
    v = step(vec3(x, NAN, -1.0))
    return ([("step", step(x)), ("vx", v[0]), ("vy", v[1]), ("vz", v[2])], None)


case(
    "step_edges",
    """\
# step(x) is 1 if x > 0 else 0, so step(NaN), step(0) and step(-0) are 0.
reward step_edges
input x: scalar

term step = step(x)
term vx = step(vec3(x, 0 / 0, -1)).x
term vy = step(vec3(x, 0 / 0, -1)).y
term vz = step(vec3(x, 0 / 0, -1)).z
""",
    {"x": [NAN, 0.0, -0.0, INF, -INF, 1e-300, -1e-300, 5.0]},
    _step_edges,
)


def _div_zero(r):
    x = r["x"]
    return (
        [
            ("pos", div(1.0, 0.0)),
            ("negnum", div(neg(1.0), 0.0)),
            ("zero", div(0.0, 0.0)),
            ("negzero", div(1.0, neg(0.0))),
            ("by_input", div(x, 0.0)),
            ("input_by_neg_zero", div(x, neg(0.0))),
            ("inf_minus_inf", sub(div(1.0, 0.0), div(1.0, 0.0))),
            ("inf_times_zero", mul(div(1.0, 0.0), 0.0)),
            ("overflow", mul(1e308, 10.0)),
            ("vec", div(vec3(1.0, neg(1.0), 0.0), x)[1]),
        ],
        None,
    )


case(
    "division_by_zero",
    """\
# No traps: division by zero gives inf, -inf or NaN.
reward division_by_zero
input x: scalar

term pos = 1 / 0
term negnum = -1 / 0
term zero = 0 / 0
term negzero = 1 / -0
term by_input = x / 0
term input_by_neg_zero = x / -0
term inf_minus_inf = 1 / 0 - 1 / 0
term inf_times_zero = 1 / 0 * 0
term overflow = 1e308 * 10
term vec = (vec3(1, -1, 0) / x).y
""",
    {"x": [2.0, -2.0, 0.0, NAN]},
    _div_zero,
)


def _math_domain(r):
    x = r["x"]
    return (
        [
            ("sqrt", sqrt(x)),
            ("log", log(x)),
            ("exp", exp(x)),
            ("tanh", tanh(x)),
            ("abs", abs_(x)),
            ("inv_sqrt_neg_zero", div(1.0, sqrt(neg(0.0)))),
            ("log_zero", log(0.0)),
            ("log_neg_zero", log(neg(0.0))),
            ("vsqrt_y", sqrt(vec3(4.0, neg(1.0), x))[1]),
        ],
        None,
    )


case(
    "math_domain",
    """\
# sqrt and log of negatives are NaN, log(0) is -inf, exp overflows to inf,
# sqrt(-0) is -0.
reward math_domain
input x: scalar

term sqrt = sqrt(x)
term log = log(x)
term exp = exp(x)
term tanh = tanh(x)
term abs = abs(x)
term inv_sqrt_neg_zero = 1 / sqrt(-0)
term log_zero = log(0)
term log_neg_zero = log(-0)
term vsqrt_y = sqrt(vec3(4, -1, x)).y
""",
    {"x": [-1.0, 0.0, -0.0, 1000.0, -1000.0, INF, -INF, NAN, 2.0]},
    _math_domain,
)


def _pow_edges(r):
    x, y = r["x"], r["y"]
    return (
        [
            ("xy", pow_(x, y)),
            ("zero_neg", pow_(0.0, neg(1.0))),
            ("neg_base_frac", pow_(neg(8.0), div(1.0, 3.0))),
            ("neg_base_int", pow_(neg(2.0), 3.0)),
            ("neg_of_pow", neg(pow_(2.0, 2.0))),
            ("pow_of_neg", pow_(neg(2.0), 2.0)),
            ("one_nan", pow_(1.0, div(0.0, 0.0))),
            ("nan_zero", pow_(div(0.0, 0.0), 0.0)),
            ("sqrt_pow", pow_(x, 0.5)),
        ],
        None,
    )


case(
    "power_edges",
    """\
# `^` is IEEE pow: 0 ^ -1 is inf, a negative base with a fractional
# exponent is NaN, 1 ^ NaN and NaN ^ 0 are 1.
reward power_edges
input x: scalar
input y: scalar

term xy = x ^ y
term zero_neg = 0 ^ -1
term neg_base_frac = (-8) ^ (1 / 3)
term neg_base_int = (-2) ^ 3
term neg_of_pow = -2 ^ 2
term pow_of_neg = (-2) ^ 2
term one_nan = 1 ^ (0 / 0)
term nan_zero = (0 / 0) ^ 0
term sqrt_pow = x ^ 0.5
""",
    {"x": [2.0, 9.0, -0.0, 0.5, -3.0, INF], "y": [10.0, -0.5, -3.0, INF, 2.0, -1.0]},
    _pow_edges,
)

# ---------------------------------------------------------------- declarations


def _params(r):
    x = r["x"]
    a = 2.0
    b = mul(a, 3.0)
    c = vec3(a, b, add(a, b))
    d = norm(c)
    e = clamp(b, 0.0, 5.0)
    f = select(gt(a, 1.0), b, a)
    g = sub(c, a)
    return (
        [
            ("scaled", mul(x, b)),
            ("vec", dot(c, vec3(x, x, x))),
            ("norm", d),
            ("clamped", e),
            ("chosen", f),
            ("shift", g[2]),
        ],
        None,
    )


case(
    "params_from_params",
    """\
# A param may use literals, built-ins and earlier params.
reward params_from_params
input x: scalar

param a = 2
param b = a * 3
param c = vec3(a, b, a + b)
param d = norm(c)
param e = clamp(b, 0, 5)
param f = if a > 1 then b else a
param g = c - a

term scaled = x * b
term vec = dot(c, vec3(x, x, x))
term norm = d
term clamped = e
term chosen = f
term shift = g.z
""",
    {"x": [1.0, -0.5]},
    _params,
)


def _term_refs(r):
    x = r["x"]
    a = x
    b = mul(a, 2.0)
    l_ = add(a, b)  # the reward's `let l`
    c = sub(l_, 1.0)
    return ([("a", a), ("b", b), ("c", c), ("d", add(c, c))], None)


case(
    "terms_reference_terms",
    """\
# Terms and lets can be used by later declarations.
reward terms_reference_terms
input x: scalar

term a = x
term b = a * 2
let l = a + b
term c = l - 1
term d = c + c
""",
    {"x": [1.0, 0.5, -3.0]},
    _term_refs,
)


case(
    "no_success",
    """\
# Without a `success` declaration, `success` in the output is null.
reward no_success
input x: scalar

term living = -0.01
term speed = -abs(x)
""",
    {"x": [0.5, -2.0]},
    lambda r: ([("living", neg(0.01)), ("speed", neg(abs_(r["x"])))], None),
)


case(
    "no_inputs",
    """\
# A reward without inputs evaluates one transition.
reward no_inputs
param bonus = 10
term constant = bonus / 4
""",
    {},
    lambda r: ([("constant", div(10.0, 4.0))], None),
)


def _total_order(r):
    return ([("big", 1e16), ("one", r["x"]), ("minus_big", -1e16)], None)


case(
    "total_order",
    """\
# The total sums the terms in declaration order, starting from the first:
# (1e16 + x) + -1e16. With x = 1 that is 0, not 1.
reward total_order
input x: scalar

term big = 1e16
term one = x
term minus_big = -1e16
""",
    {"x": [1.0, 4.0, 0.0]},
    _total_order,
)


def _success_use(r):
    a, g, x = r["achieved"], r["goal"], r["x"]
    d = dist(a, g)
    s = lt(d, 0.05)
    return (
        [
            ("sparse", select(s, 0.0, neg(1.0))),
            ("bonus", select(s and gt(x, 0.0), 10.0, 0.0)),
            ("failure", select(not s, d, 0.0)),
        ],
        s,
    )


case(
    "success_usage",
    """\
reward success_usage
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
input x: scalar

param threshold = 0.05
let d = dist(achieved, goal)
success d < threshold

term sparse = if success then 0 else -1
term bonus = if success and x > 0 then 10 else 0
term failure = if not success then d else 0
""",
    {
        "achieved": [(1.3, 0.75, 0.42), (1.3, 0.75, 0.42), (1.0, 1.0, 1.0)],
        "goal": [(1.31, 0.76, 0.43), (1.36, 0.75, 0.42), (1.0, 1.0, 1.049)],
        "x": [1.0, 1.0, -1.0],
    },
    _success_use,
)


def _if_types(r):
    c, v, x = r["c"], r["v"], r["x"]
    return (
        [
            ("vec_arms", sum_(select(c, v, neg(v)))),
            ("nested_vec", select(c, vec3(1.0, 2.0, 3.0), mul(v, 2.0))[1]),
        ],
        select(c, gt(x, 0.0), lt(x, 0.0)),
    )


case(
    "if_types",
    """\
# `if` works on every type as long as both arms agree.
reward if_types
input c: bool
input v: vec3
input x: scalar

success if c then x > 0 else x < 0

term vec_arms = sum(if c then v else -v)
term nested_vec = (if c then vec3(1, 2, 3) else v * 2).y
""",
    {
        "c": [True, False, True, False],
        "v": [(1.0, 2.0, 3.0), (1.0, 2.0, 3.0), (-1.0, 0.0, 4.0), (0.5, 0.5, 0.5)],
        "x": [1.0, 1.0, -1.0, -1.0],
    },
    _if_types,
)


def _neg_vec(r):
    a, b, x = r["a"], r["b"], r["x"]
    return (
        [
            ("neg_sum", sum_(neg(a))),
            ("neg_diff_x", neg(sub(a, b))[0]),
            ("double_neg", neg(neg(x))),
            ("neg_norm", neg(norm(a))),
        ],
        None,
    )


case(
    "unary_minus",
    """\
reward unary_minus
input a: vec3
input b: vec3
input x: scalar

term neg_sum = sum(-a)
term neg_diff_x = (-(a - b)).x
term double_neg = - -x
term neg_norm = -norm(a)
""",
    {"a": [(1.0, -2.0, 3.0)], "b": [(0.5, 0.5, 0.5)], "x": [7.0]},
    _neg_vec,
)


def _clamp_edges(r):
    x = r["x"]
    return (
        [
            ("inverted", clamp(x, 1.0, 0.0)),
            ("nan_lo", clamp(x, div(0.0, 0.0), 1.0)),
            ("plain", clamp(x, neg(1.0), 1.0)),
            ("vec_hi_y", clamp(vec3(x, x, x), 0.0, vec3(1.0, 0.5, 2.0))[1]),
        ],
        None,
    )


case(
    "clamp_edges",
    """\
# clamp(x, lo, hi) is min(max(x, lo), hi): with lo > hi it gives hi, and it
# propagates NaN from any argument.
reward clamp_edges
input x: scalar

term inverted = clamp(x, 1, 0)
term nan_lo = clamp(x, 0 / 0, 1)
term plain = clamp(x, -1, 1)
term vec_hi_y = clamp(vec3(x, x, x), 0, vec3(1, 0.5, 2)).y
""",
    {"x": [0.5, -5.0, 5.0, NAN]},
    _clamp_edges,
)


def _sources(r):
    grip, obj, goal, act, done = r["grip"], r["object"], r["goal"], r["act"], r["done"]
    return (
        [
            ("reach", neg(dist(grip, obj))),
            ("place", neg(dist1(obj, goal))),
            ("effort", mul(neg(0.1), abs_(act))),
            ("done_bonus", select(done, 1.0, 0.0)),
        ],
        done,
    )


case(
    "sources_and_ranges",
    """\
# `in` and `from` clauses are metadata for hosts: values come from the batch.
reward sources_and_ranges
input grip: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from observation[0:3]
input object: vec3 from observation[3:6]
input goal: vec3 from desired_goal
input act: scalar in -1 .. 1 from action[3:4]
input done: bool from info.is_success

success done

term reach = -dist(grip, object)
term place = -dist1(object, goal)
term effort = -0.1 * abs(act)
term done_bonus = if done then 1 else 0
""",
    {
        "grip": [(1.3, 0.75, 0.42), (2.0, 0.0, 0.0)],
        "object": [(1.3, 0.7, 0.42), (1.2, 0.8, 0.5)],
        "goal": [(1.3, 0.7, 0.42), (1.4, 0.9, 0.6)],
        "act": [0.5, -2.0],
        "done": [True, False],
    },
    _sources,
)


case(
    "layout_and_comments",
    "reward layout_and_comments   # a header comment\r\n"
    "\tinput   x :scalar#no space before the comment\r\n"
    "let y =\n"
    "   x\n"
    "   * 2   # an expression over lines\n"
    "   + 1\n"
    "term t=y term u =-x#two declarations on one line\n"
    "# a comment at the end, without a newline",
    {"x": [1.0, -2.5]},
    lambda r: ([("t", add(mul(r["x"], 2.0), 1.0)), ("u", neg(r["x"]))], None),
)


def _literals(r):
    return (
        [
            ("milli", 1e-3),
            ("upper_e", 1e3),
            ("plus_exp", 2.5e2),
            ("leading_zeros", 7.0),
            ("zero", 0.0),
            ("largest", 1.7976931348623157e308),
            ("tiny", 5e-324),
            ("underflow", 0.0),  # 1e-400 rounds to 0
            ("true_val", select(True, 1.0, 0.0)),
            ("false_val", select(False, 1.0, 0.0)),
        ],
        None,
    )


case(
    "number_literals",
    """\
reward number_literals
term milli = 1e-3
term upper_e = 1E3
term plus_exp = 2.5e+2
term leading_zeros = 007
term zero = 0.000
term largest = 1.7976931348623157e308
term tiny = 5e-324
term underflow = 1e-400
term true_val = if true then 1 else 0
term false_val = if false then 1 else 0
""",
    {},
    _literals,
)


def _names(r):
    x = r["x"]
    notx = neg(x[0])
    orange = add(x[1], 1.0)
    android = mul(x[2], 2.0)
    iffy = 3.0
    norm_value = 2.0  # the let `norm`, not the built-in
    return (
        [
            ("notx_", notx),
            ("orange_", orange),
            ("android_", android),
            ("iffy_", iffy),
            ("terms", mul(norm(x), norm_value)),
            ("x_", x[0]),
        ],
        None,
    )


case(
    "keyword_prefixed_names",
    """\
# Names may start with a keyword, and a value may be named like a built-in
# (a call always means the built-in).
reward keyword_prefixed_names
input x: vec3

let notx = -x.x
let orange = x.y + 1
let android = x.z * 2
let iffy = 3
let norm = 2

term notx_ = notx
term orange_ = orange
term android_ = android
term iffy_ = iffy
term terms = norm(x) * norm
term x_ = x.x
""",
    {"x": [(3.0, 4.0, 0.0), (-1.0, 2.0, 2.0)]},
    _names,
)


def _shaping(r):
    a, pa, g, push = r["achieved"], r["prev.achieved"], r["goal"], r["push"]
    gamma = 0.9
    phi = lambda ach: neg(dist(ach, g))  # noqa: E731  (the goal is the same in both states)
    sparse = select(lt(dist(a, g), 0.05), 0.0, neg(1.0))
    return (
        [
            ("sparse", sparse),
            ("progress", sub(mul(gamma, phi(a)), phi(pa))),
            ("effort", mul(neg(0.01), norm(push))),
        ],
        None,
    )


case(
    "shaping_potential",
    """\
# `shaping NAME = PHI` is the term gamma * PHI(next) - PHI(prev); the batch
# gives the previous state of every input the potential reads as `prev.NAME`
# (not for `desired_goal`, which is the same in both states).
reward shaping_potential
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
input push: vec3 from action[0:3]

param gamma = 0.9

term sparse = if dist(achieved, goal) < 0.05 then 0 else -1
shaping progress = -dist(achieved, goal)
term effort = -0.01 * norm(push)
""",
    {
        "achieved": [(1.0, 1.0, 1.0), (1.3, 0.7, 0.42), (0.0, 0.0, 0.0)],
        "goal": [(1.2, 1.0, 1.0), (1.3, 0.7, 0.44), (1.0, 0.0, 0.0)],
        "push": [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.6, 0.8, 0.0)],
        "prev.achieved": [(1.5, 1.0, 1.0), (1.3, 0.7, 0.42), (-1.0, 0.0, 0.0)],
    },
    _shaping,
)


def _shaping_reads(r):
    a, pa, g, h, ph = r["achieved"], r["prev.achieved"], r["goal"], r["height"], r["prev.height"]
    gamma = 0.9

    # Every declaration the potential reads is recomputed on the previous state.
    def phi(ach, height):
        d = dist(ach, g)
        near = neg(d)
        succ = lt(d, 0.05)
        return add(add(mul(2.0, near), height), select(succ, 1.0, 0.0))

    d = dist(a, g)
    return (
        [
            ("near", neg(d)),
            ("progress", sub(mul(gamma, phi(a, h)), phi(pa, ph))),
        ],
        lt(d, 0.05),
    )


case(
    "shaping_reads_declarations",
    """\
# A potential may read lets, plain terms and `success` that are functions of
# the state: each is recomputed on the previous state, through any chain.
reward shaping_reads_declarations
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
input height: scalar from observation[0:1]

param gamma = 0.9

let d = dist(achieved, goal)
success d < 0.05
term near = -d
shaping progress = 2 * near + height + (if success then 1 else 0)
""",
    {
        "achieved": [(1.0, 1.0, 1.0), (1.3, 0.7, 0.42), (0.0, 0.0, 0.0)],
        "goal": [(1.2, 1.0, 1.0), (1.3, 0.7, 0.44), (1.0, 0.0, 0.0)],
        "height": [0.5, 0.25, -1.0],
        "prev.achieved": [(1.5, 1.0, 1.0), (1.3, 0.7, 0.30), (-1.0, 0.0, 0.0)],
        "prev.height": [0.5, 0.75, 2.0],
    },
    _shaping_reads,
)


# ---------------------------------------------------------------- paper rewards, many rows


def _rows(n, seed):
    rng = random.Random(seed)

    def v(lo, hi):
        return tuple(rng.uniform(a, b) for a, b in zip(lo, hi, strict=True))

    lo, hi = (1.0, 0.3, 0.35), (1.6, 1.2, 0.9)
    grip, ach, goal = [], [], []
    for i in range(n):
        g = v(lo, hi)
        a = v(lo, hi)
        # Every few rows the object sits on (or near) the goal.
        if i % 4 == 0:
            a = tuple(c + rng.uniform(-0.02, 0.02) for c in g)
        grip.append(v(lo, hi))
        ach.append(a)
        goal.append(g)
    return {"grip": grip, "achieved": ach, "goal": goal}


def _paper(r):
    grip, ach, goal = r["grip"], r["achieved"], r["goal"]
    s = lt(dist(ach, goal), 0.05)
    sparse = select(s, 0.0, neg(1.0))
    axes = neg(sum_(mul(vec3(10.0, 5.0, 1.0), abs_(sub(grip, goal)))))
    eps = 0.01
    off = sub(abs_(sub(grip, goal)), eps)
    manhattan = neg(dot(vec3(5.0, 2.5, 1.0), step(off)))
    return ([("sparse", sparse), ("axes", axes), ("manhattan", manhattan)], s)


case(
    "paper_many_rows",
    """\
# The paper's vanilla, axes-priority and Manhattan terms together, on 64
# transitions spread over the Fetch workspace.
reward paper_many_rows
input grip: vec3 in vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9) from observation[0:3]
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal

param threshold = 0.05
param weights = vec3(10, 5, 1)
param eps = 0.01
param penalties = vec3(5, 2.5, 1)

success dist(achieved, goal) < threshold

term sparse = if success then 0 else -1
term axes = -sum(weights * abs(grip - goal))
term manhattan = -dot(penalties, step(abs(grip - goal) - eps))
""",
    _rows(64, 2024),
    _paper,
)


# ---------------------------------------------------------------- writer


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    for name, source, inputs, compute in CASES:
        n = len(next(iter(inputs.values()))) if inputs else 1
        totals, terms, succ = [], None, []
        for i in range(n):
            row = {k: v[i] for k, v in inputs.items()}
            ts, s = compute(row)
            if terms is None:
                terms = {k: [] for k, _ in ts}
            for k, v in ts:
                terms[k].append(to_json(v))
            totals.append(to_json(total(v for _, v in ts)))
            succ.append(s)
        has_success = succ[0] is not None
        expected = {"total": totals, "terms": terms, "success": succ if has_success else None}
        (OUT / f"{name}.reward").write_bytes(source.encode())
        (OUT / f"{name}.inputs.json").write_text(
            json.dumps({k: [to_json(x) for x in v] for k, v in inputs.items()}, indent=1) + "\n"
        )
        (OUT / f"{name}.expected.json").write_text(json.dumps(expected, indent=1) + "\n")
    print(f"wrote {len(CASES)} cases to {OUT}")


if __name__ == "__main__":
    main()
