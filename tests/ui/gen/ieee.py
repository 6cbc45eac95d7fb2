"""The reward language's value semantics in plain Python, written from the
language reference (docs/language.md), not from rewardc's code.

Scalars are Python floats (IEEE 754 binary64), vec3 values are 3-tuples of
floats and bools are Python bools. Every operation is total: none raises
where IEEE 754 arithmetic (with no traps) gives inf or NaN, which is why
Python's `/`, `math.sqrt`, `math.log`, `math.exp` and `**` are wrapped.
"""

import math

NAN = float("nan")
INF = float("inf")


def isnan(x):
    return x != x


def neg_zero(x):
    return x == 0 and math.copysign(1.0, x) < 0


# ---- broadcasting -------------------------------------------------------


def is_vec(v):
    return isinstance(v, tuple)


def lift1(f, a):
    return tuple(f(x) for x in a) if is_vec(a) else f(a)


def lift2(f, a, b):
    """A scalar operand applies to every component of a vec3 operand."""
    if is_vec(a) and is_vec(b):
        return tuple(f(x, y) for x, y in zip(a, b, strict=True))
    if is_vec(a):
        return tuple(f(x, b) for x in a)
    if is_vec(b):
        return tuple(f(a, y) for y in b)
    return f(a, b)


# ---- scalar operations --------------------------------------------------


def _div(a, b):
    if b == 0:
        if isnan(a) or a == 0:
            return NAN
        sign = math.copysign(1.0, a) * math.copysign(1.0, b)
        return math.copysign(INF, sign)
    return a / b


def _sqrt(x):
    if isnan(x) or x < 0:
        return NAN
    return math.sqrt(x)  # sqrt(-0) = -0, sqrt(inf) = inf


def _log(x):
    if isnan(x) or x < 0:
        return NAN
    if x == 0:
        return -INF
    return math.log(x)


def _exp(x):
    try:
        return math.exp(x)
    except OverflowError:
        return INF


def _is_int(y):
    return math.isfinite(y) and y == math.floor(y)


def _is_odd_int(y):
    return _is_int(y) and abs(y) < 2**53 and int(y) % 2 == 1


def _pow(x, y):
    """C99 Annex F `pow`."""
    if y == 0:
        return 1.0
    if x == 1:
        return 1.0
    if isnan(x) or isnan(y):
        return NAN
    if x == 0:
        if y < 0:
            return math.copysign(INF, x) if _is_odd_int(y) else INF
        return x if _is_odd_int(y) else 0.0
    if math.isinf(y):
        if x == -1:
            return 1.0
        if (abs(x) < 1) == (y < 0):
            return INF
        return 0.0
    if math.isinf(x):
        if x < 0:
            if y < 0:
                return -0.0 if _is_odd_int(y) else 0.0
            return -INF if _is_odd_int(y) else INF
        return 0.0 if y < 0 else INF
    if x < 0 and not _is_int(y):
        return NAN
    try:
        return math.pow(x, y)
    except OverflowError:
        return -INF if (x < 0 and _is_odd_int(y)) else INF


def _min(a, b):
    """NaN-propagating; -0 counts as less than +0."""
    if isnan(a) or isnan(b):
        return NAN
    if a == b:
        return a if neg_zero(a) else b
    return a if a < b else b


def _max(a, b):
    if isnan(a) or isnan(b):
        return NAN
    if a == b:
        return b if neg_zero(a) else a
    return a if a > b else b


def _step(x):
    return 1.0 if x > 0 else 0.0  # NaN > 0 is false


# ---- the language's operators and built-ins ------------------------------


def add(a, b):
    return lift2(lambda x, y: x + y, a, b)


def sub(a, b):
    return lift2(lambda x, y: x - y, a, b)


def mul(a, b):
    return lift2(lambda x, y: x * y, a, b)


def div(a, b):
    return lift2(_div, a, b)


def neg(a):
    return lift1(lambda x: -x, a)


def pow_(a, b):
    return _pow(a, b)


def abs_(a):
    return lift1(abs, a)


def sqrt(a):
    return lift1(_sqrt, a)


def exp(a):
    return lift1(_exp, a)


def log(a):
    return lift1(_log, a)


def tanh(a):
    return lift1(math.tanh, a)


def step(a):
    return lift1(_step, a)


def min_(a, b):
    return lift2(_min, a, b)


def max_(a, b):
    return lift2(_max, a, b)


def clamp(x, lo, hi):
    return min_(max_(x, lo), hi)


# Reductions associate left to right: (x + y) + z.
def sum_(v):
    return (v[0] + v[1]) + v[2]


def dot(a, b):
    return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]


def norm(v):
    return _sqrt(dot(v, v))


def norm1(v):
    return (abs(v[0]) + abs(v[1])) + abs(v[2])


def dist(a, b):
    return norm(sub(a, b))


def dist1(a, b):
    return norm1(sub(a, b))


def vec3(x, y, z):
    return (x, y, z)


# Comparisons are ordered: false whenever an operand is NaN, `!=` included.
def lt(a, b):
    return a < b


def le(a, b):
    return a <= b


def gt(a, b):
    return a > b


def ge(a, b):
    return a >= b


def eq(a, b):
    return a == b


def ne(a, b):
    return not isnan(a) and not isnan(b) and a != b


def select(c, a, b):
    return a if c else b


def total(terms):
    """The sum of the terms in declaration order, starting from the first."""
    values = list(terms)
    acc = values[0]
    for v in values[1:]:
        acc = acc + v
    return acc


# ---- JSON ----------------------------------------------------------------


def to_json(x):
    """Non-finite numbers as the strings rewardc uses."""
    if isinstance(x, bool) or x is None:
        return x
    if isinstance(x, tuple):
        return [to_json(c) for c in x]
    if isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return float(x)


def from_json(v):
    if isinstance(v, bool):
        return v
    if isinstance(v, list):
        return tuple(from_json(c) for c in v)
    if isinstance(v, str):
        return {"NaN": NAN, "inf": INF, "-inf": -INF}[v]
    return float(v)
