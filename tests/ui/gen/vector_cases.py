"""Writes tests/ui/valid/NAME.{reward,inputs.json,expected.json} for vectors of
any width, the angle and rotation built-ins, dm_control's tolerance and MuJoCo
MPC's norms.

Every expected value is computed here with numpy, dm_control's own
`dm_control.utils.rewards.tolerance` and a transcription of `Norm()` from
mjpc's norm.cc, never with rewardc:

    .venv/bin/python tests/ui/gen/vector_cases.py
"""

import json
import math
from pathlib import Path

import numpy as np
from dm_control.utils.rewards import tolerance

OUT = Path(__file__).resolve().parent.parent / "valid"
RNG = np.random.default_rng(2026)


def to_json(x):
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def row(v):
    """A scalar input's row is a number, a vector input's a list of numbers."""
    return [to_json(x) for x in v] if np.ndim(v) else to_json(v)


def write(name, source, inputs, rows):
    """`rows[i]` is ([(term, value), ...], success or None) for row i."""
    names = [k for k, _ in rows[0][0]]
    terms = {k: [to_json(r[0][j][1]) for r in rows] for j, k in enumerate(names)}
    totals = []
    for ts, _ in rows:
        t = ts[0][1]
        for _, v in ts[1:]:
            t = t + v
        totals.append(to_json(t))
    success = [r[1] for r in rows] if rows[0][1] is not None else None
    (OUT / f"{name}.reward").write_text(source)
    (OUT / f"{name}.inputs.json").write_text(
        json.dumps({k: [row(v) for v in vs] for k, vs in inputs.items()}, indent=1) + "\n"
    )
    (OUT / f"{name}.expected.json").write_text(
        json.dumps({"total": totals, "terms": terms, "success": success}, indent=1) + "\n"
    )


def lsum(xs):
    """Left to right, from the first element."""
    acc = float(xs[0])
    for x in xs[1:]:
        acc = acc + float(x)
    return acc


def dot(a, b):
    return lsum([float(x) * float(y) for x, y in zip(a, b, strict=True)])


def wrap_angle(x):
    return float(((np.float64(x) + np.pi) % (2 * np.pi)) - np.pi)


def quat_mul(p, q):
    w = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
    x = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]
    y = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]
    z = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]
    return np.array([w, x, y, z])


def quat_conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_rotate(q, v):
    u = q[1:]
    t = q[0] * v + np.cross(u, v)
    return v + 2 * np.cross(u, t)


def quat_angle(p, q):
    r = quat_mul(quat_conj(p), q)
    return 2 * math.atan2(math.sqrt(dot(r[1:], r[1:])), abs(r[0]))


# ---------------------------------------------------------------- vectors

VECTORS = """\
# Vectors of several widths: slices, indexes, concatenation, broadcasting,
# reductions, angles and rotations.
reward vectors_any_width
input a: vec4 in -1 .. 1 from action[0:4]
input c: vec[8] from observation[0:8]
input th: scalar from observation[8:9]
input q: vec4 from observation[9:13]

param w = vec4(4, 3, 2, 1)

let cc = clamp(c, -0.5, 0.5)

success finite(c) and norm(a) < 1.5

term contact = -0.0005 * dot(cc, cc)
term ctrl = -sum(w * a * a)
term pend = -(wrap_angle(th) ^ 2 + 0.1 * atan2(a.y, a.x) ^ 2)
term trig = sin(a[0]) + cos(a[1]) * tan(a[2] / 4) + asin(a[3] / 2) + acos(a[0] / 2)
term hyp = atan(c[0]) + sinh(a[1]) - cosh(a[2] / 3)
term spread = max(c) - min(c) + mean(c[0:3]) + norm_inf(a)
term reduce = norm(c[2:6]) + norm1(a) + dist(a, c[0:4]) + dist1(c[4:8], a)
term build = sum(vec(a[0:2], th, 2) * vec4(1, 2, 3, 4)) + vec(c).x + pi
term open = if th < inf then 0 else 1
term angle = quat_angle(q, vec4(1, 0, 0, 0))
term rot = quat_rotate(q, vec3(1, 2, 3)).y + sum(quat_mul(q, quat_conj(q)))
"""


def vectors():
    n = 9
    a = RNG.uniform(-1, 1, (n, 4))
    c = RNG.uniform(-2, 2, (n, 8))
    c[3, 5] = np.inf
    th = RNG.uniform(-10, 10, n)
    q = RNG.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[0] = [1, 0, 0, 0]
    w = np.array([4.0, 3, 2, 1])
    rows = []
    for i in range(n):
        ai, ci, ti, qi = a[i], c[i], th[i], q[i]
        cc = np.minimum(np.maximum(ci, -0.5), 0.5)
        contact = -0.0005 * dot(cc, cc)
        ctrl = -lsum(w * ai * ai)
        pend = -(wrap_angle(ti) ** 2 + 0.1 * math.atan2(ai[1], ai[0]) ** 2)
        trig = math.sin(ai[0]) + math.cos(ai[1]) * math.tan(ai[2] / 4) + math.asin(ai[3] / 2) + math.acos(ai[0] / 2)
        hyp = math.atan(ci[0]) + math.sinh(ai[1]) - math.cosh(ai[2] / 3)
        spread = float(np.max(ci)) - float(np.min(ci)) + lsum(ci[0:3]) / 3 + float(np.max(np.abs(ai)))
        reduce = (
            math.sqrt(dot(ci[2:6], ci[2:6]))
            + lsum(np.abs(ai))
            + math.sqrt(dot(ai - ci[0:4], ai - ci[0:4]))
            + lsum(np.abs(ci[4:8] - ai))
        )
        build = lsum(np.array([ai[0], ai[1], ti, 2.0]) * np.array([1.0, 2, 3, 4])) + ci[0] + math.pi
        open_ = 0.0 if ti < math.inf else 1.0
        angle = quat_angle(qi, np.array([1.0, 0, 0, 0]))
        rot = quat_rotate(qi, np.array([1.0, 2, 3]))[1] + lsum(quat_mul(qi, quat_conj(qi)))
        success = bool(np.all(np.isfinite(ci)) and math.sqrt(dot(ai, ai)) < 1.5)
        terms = [
            ("contact", contact),
            ("ctrl", ctrl),
            ("pend", pend),
            ("trig", trig),
            ("hyp", hyp),
            ("spread", spread),
            ("reduce", reduce),
            ("build", build),
            ("open", open_),
            ("angle", angle),
            ("rot", rot),
        ]
        rows.append((terms, success))
    write("vectors_any_width", VECTORS, {"a": list(a), "c": list(c), "th": list(th), "q": list(q)}, rows)


# ---------------------------------------------------------------- tolerance

# tanh_squared gets a wider margin: `1 - tanh(d)^2` deep in its tail turns a
# one-ulp difference between numpy's tanh and libm's into more than the 1e-12
# relative error the test allows.
MARGIN = {
    "tanh_squared": 1.0,
    **dict.fromkeys(("gaussian", "hyperbolic", "long_tail", "reciprocal", "cosine", "linear", "quadratic"), 0.25),
}
SIGMOIDS = ["gaussian", "hyperbolic", "long_tail", "reciprocal", "cosine", "linear", "quadratic", "tanh_squared"]

TOLERANCE = (
    """\
# dm_control's tolerance with each sigmoid, its defaults, margin 0 and
# vector bounds.
reward tolerance_sigmoids
input x: vec3
input s: scalar

"""
    + "".join(f"term {s} = sum(tolerance(x, -0.5, 0.5, {MARGIN[s]}, {s}, 0.2))\n" for s in SIGMOIDS)
    + """\
term defaults = tolerance(s, 0, 1, 0.5)
term hard = tolerance(s, 0, 1)
term vector_bounds = sum(tolerance(x, vec3(-1, 0, 0.5), vec3(0, 1, 2), 0.5, quadratic, 0))
term open_bound = tolerance(s, 0.5, inf, 1, long_tail)
"""
)


def tolerances():
    n = 12
    x = RNG.uniform(-2, 2, (n, 3))
    s = RNG.uniform(-1.5, 2.5, n)
    x[0] = [-0.5, 0.5, 0.0]
    s[0] = 1.0
    rows = []
    for i in range(n):
        terms = [(sg, lsum(tolerance(x[i], (-0.5, 0.5), MARGIN[sg], sg, 0.2))) for sg in SIGMOIDS]
        terms.append(("defaults", tolerance(s[i], (0.0, 1.0), 0.5)))
        terms.append(("hard", tolerance(s[i], (0.0, 1.0))))
        lo, hi = np.array([-1.0, 0, 0.5]), np.array([0.0, 1, 2])
        vb = lsum([tolerance(x[i][k], (lo[k], hi[k]), 0.5, "quadratic", 0.0) for k in range(3)])
        terms.append(("vector_bounds", vb))
        terms.append(("open_bound", tolerance(s[i], (0.5, np.inf), 1.0, "long_tail")))
        rows.append(([(k, float(v)) for k, v in terms], None))
    write("tolerance_sigmoids", TOLERANCE, {"x": list(x), "s": list(s)}, rows)


# ---------------------------------------------------------------- mjpc norms

NORMS = """\
# MuJoCo MPC's norms over a residual, as Norm() in mjpc's norm.cc computes them.
reward mjpc_norms
input r: vec5
param p = 0.3
param q = 1.5

term quadratic = norm_quadratic(r)
term l22 = norm_l22(r, p, q)
term l2 = norm_l2(r, p)
term cosh_ = norm_cosh(r, p)
term power = norm_power(r, q)
term smooth_abs = norm_smooth_abs(r, p)
term smooth_abs2 = norm_smooth_abs2(r, p, q)
term rectify = norm_rectify(r, p)
term relu = norm_rectify(r, 0)
"""


def norm(kind, x, p=0.0, q=0.0):
    """A transcription of the value computed by mjpc::Norm (norm.cc)."""
    y = 0.0
    if kind == "quadratic":
        for v in x:
            y += v * v
        return y * 0.5
    if kind == "l22":
        c = 0.0
        for v in x:
            c += v * v
        a = c ** (q / 2) + p**q
        return a ** (1 / q) - p
    if kind == "l2":
        c = 0.0
        for v in x:
            c += v * v
        return math.sqrt(c + p * p) - p
    for v in x:
        if kind == "cosh":
            y += p * p * (math.cosh(v / p) - 1.0)
        elif kind == "power":
            y += abs(v) ** p
        elif kind == "smooth_abs":
            y += math.sqrt(v * v + p * p) - p
        elif kind == "smooth_abs2":
            e = abs(v) ** q + p**q
            y += e ** (1 / q) - p
        elif kind == "rectify":
            if p > 0:
                if v / p >= 4.0:
                    y += v / p
                else:
                    y += math.log(1.0 + math.exp(v / p))
            else:
                y += v if v > 0 else 0
    return y


def norms():
    n = 10
    r = RNG.uniform(-3, 3, (n, 5))
    p, q = 0.3, 1.5
    rows = []
    for i in range(n):
        x = [float(v) for v in r[i]]
        terms = [
            ("quadratic", norm("quadratic", x)),
            ("l22", norm("l22", x, p, q)),
            ("l2", norm("l2", x, p)),
            ("cosh_", norm("cosh", x, p)),
            ("power", norm("power", x, q)),
            ("smooth_abs", norm("smooth_abs", x, p)),
            ("smooth_abs2", norm("smooth_abs2", x, p, q)),
            ("rectify", norm("rectify", x, p)),
            ("relu", norm("rectify", x, 0.0)),
        ]
        rows.append((terms, None))
    write("mjpc_norms", NORMS, {"r": list(r)}, rows)


if __name__ == "__main__":
    vectors()
    tolerances()
    norms()
    print(f"wrote 3 cases to {OUT}")
