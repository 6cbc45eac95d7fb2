//! The meaning of each IR operation on f64 lanes.
//!
//! Both backends implement exactly these functions: the interpreter calls
//! them, the JIT either emits the same IEEE instruction sequence or calls
//! the `extern "C"` wrappers below (so transcendental functions come from
//! one libm and agree bit for bit). No operation fuses a multiply and an
//! add; reductions associate left to right.

/// `min` that propagates NaN and orders -0 below +0 (IEEE 754-2019 `minimum`).
#[inline]
pub fn min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a == b {
        // Equal values differ at most in the sign of zero: prefer -0.
        if a.is_sign_negative() {
            a
        } else {
            b
        }
    } else if a < b {
        a
    } else {
        b
    }
}

/// `max` that propagates NaN and orders -0 below +0 (IEEE 754-2019 `maximum`).
#[inline]
pub fn max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a == b {
        if a.is_sign_negative() {
            b
        } else {
            a
        }
    } else if a > b {
        a
    } else {
        b
    }
}

/// 1 if x > 0 else 0; NaN gives 0.
#[inline]
pub fn step(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else {
        0.0
    }
}

/// `((x + pi) mod 2pi) - pi` with the floored modulo of Python's and
/// numpy's `%` (`fmod`, then shifted by `2pi` when its sign differs from
/// `2pi`'s; a zero remainder is +0): Gymnasium's `angle_normalize`.
#[inline]
pub fn wrap_angle(x: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let m = (x + PI) % TAU;
    let m = if m == 0.0 {
        0.0
    } else if m < 0.0 {
        m + TAU
    } else {
        m
    };
    m - PI
}

/// Declares [`Libm`] from rows `Name { symbol, arity, eval, py }`: the
/// enum, `ALL`, and per function its arity, its evaluation, the C symbol
/// and address of its [`extern_c`] entry point, and its spelling in each
/// emit target. Every field is required.
macro_rules! libm_table {
    ($(
        $(#[$doc:meta])*
        $Var:ident { symbol: $sym:ident, arity: $arity:literal, eval: $eval:expr, py: $py:expr $(,)? }
    ),* $(,)?) => {
        /// The functions the backends share from one libm: the interpreter
        /// calls [`Libm::eval`], generated code calls [`Libm::address`]
        /// (the same Rust function with the C ABI), one call per lane; the
        /// emitted Python calls the target library's function
        /// ([`Libm::spelling`]), which agrees within the bound
        /// `docs/backends.md` states.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Libm {
            $( $(#[$doc])* $Var, )*
        }

        impl Libm {
            pub const ALL: [Libm; [$( Libm::$Var, )*].len()] = [ $( Libm::$Var, )* ];

            /// 1 or 2.
            pub const fn arity(self) -> usize {
                match self {
                    $( Libm::$Var => $arity, )*
                }
            }

            /// The function on one lane (`y` is ignored by one-argument functions).
            #[inline]
            pub fn eval(self, x: f64, y: f64) -> f64 {
                match self {
                    $( Libm::$Var => {
                        let f: fn(f64, f64) -> f64 = $eval;
                        f(x, y)
                    } )*
                }
            }

            /// The symbol generated code imports it under.
            pub fn symbol(self) -> &'static str {
                match self {
                    $( Libm::$Var => stringify!($sym), )*
                }
            }

            /// The address of its `extern "C"` entry point.
            pub fn address(self) -> *const u8 {
                match self {
                    $( Libm::$Var => extern_c::$sym as *const u8, )*
                }
            }

            /// Its spelling in `target`: over `{x}` (one argument) or
            /// `{a}`, `{b}` (two).
            pub fn spelling(self, target: crate::table::Target) -> &'static str {
                let py: crate::table::Spelling = match self {
                    $( Libm::$Var => $py, )*
                };
                py.get(target)
            }
        }

        /// Entry points for generated code: the [`Libm`] functions with the
        /// C ABI. Every entry takes two arguments so one signature serves
        /// all; the one-argument functions ignore the second.
        pub mod extern_c {
            use super::Libm;
            $(
                pub extern "C" fn $sym(x: f64, y: f64) -> f64 {
                    Libm::$Var.eval(x, y)
                }
            )*
        }
    };
}

/// `jnp.NAME_JAX`, `torch.NAME_TORCH`, `np.NAME_NUMPY` over `{x}`.
macro_rules! unary_fn {
    ($jax:literal, $torch:literal, $numpy:literal) => {
        crate::table::Spelling {
            jax: concat!("jnp.", $jax, "({x})"),
            torch: concat!("torch.", $torch, "({x})"),
            numpy: concat!("np.", $numpy, "({x})"),
        }
    };
}

libm_table! {
    Exp { symbol: rewardc_exp, arity: 1, eval: |x, _| x.exp(), py: unary_fn!("exp", "exp", "exp") },
    Log { symbol: rewardc_log, arity: 1, eval: |x, _| x.ln(), py: unary_fn!("log", "log", "log") },
    Tanh {
        symbol: rewardc_tanh, arity: 1, eval: |x, _| x.tanh(),
        py: unary_fn!("tanh", "tanh", "tanh"),
    },
    Sin { symbol: rewardc_sin, arity: 1, eval: |x, _| x.sin(), py: unary_fn!("sin", "sin", "sin") },
    Cos { symbol: rewardc_cos, arity: 1, eval: |x, _| x.cos(), py: unary_fn!("cos", "cos", "cos") },
    Tan { symbol: rewardc_tan, arity: 1, eval: |x, _| x.tan(), py: unary_fn!("tan", "tan", "tan") },
    Asin {
        symbol: rewardc_asin, arity: 1, eval: |x, _| x.asin(),
        py: unary_fn!("arcsin", "asin", "arcsin"),
    },
    Acos {
        symbol: rewardc_acos, arity: 1, eval: |x, _| x.acos(),
        py: unary_fn!("arccos", "acos", "arccos"),
    },
    Atan {
        symbol: rewardc_atan, arity: 1, eval: |x, _| x.atan(),
        py: unary_fn!("arctan", "atan", "arctan"),
    },
    Sinh {
        symbol: rewardc_sinh, arity: 1, eval: |x, _| x.sinh(),
        py: unary_fn!("sinh", "sinh", "sinh"),
    },
    Cosh {
        symbol: rewardc_cosh, arity: 1, eval: |x, _| x.cosh(),
        py: unary_fn!("cosh", "cosh", "cosh"),
    },
    Acosh {
        symbol: rewardc_acosh, arity: 1, eval: |x, _| x.acosh(),
        py: unary_fn!("arccosh", "acosh", "arccosh"),
    },
    Atanh {
        symbol: rewardc_atanh, arity: 1, eval: |x, _| x.atanh(),
        py: unary_fn!("arctanh", "atanh", "arctanh"),
    },
    /// [`wrap_angle`]; the emitted module's `_wrap_angle` writes it with
    /// the target's `fmod`, as exact as Rust's `%`.
    WrapAngle {
        symbol: rewardc_wrap_angle, arity: 1, eval: |x, _| wrap_angle(x),
        py: crate::table::Spelling::same("_wrap_angle({x})"),
    },
    Pow {
        symbol: rewardc_pow, arity: 2, eval: |x, y| x.powf(y),
        py: crate::table::Spelling {
            jax: "jnp.power({a}, {b})",
            torch: "torch.pow({a}, {b})",
            numpy: "np.power({a}, {b})",
        },
    },
    Atan2 {
        symbol: rewardc_atan2, arity: 2, eval: |x, y| x.atan2(y),
        py: crate::table::Spelling {
            jax: "jnp.arctan2({a}, {b})",
            torch: "torch.atan2({a}, {b})",
            numpy: "np.arctan2({a}, {b})",
        },
    },
}

#[inline]
pub fn pow(a: f64, b: f64) -> f64 {
    Libm::Pow.eval(a, b)
}

#[inline]
pub fn exp(x: f64) -> f64 {
    Libm::Exp.eval(x, 0.0)
}

#[inline]
pub fn log(x: f64) -> f64 {
    Libm::Log.eval(x, 0.0)
}

#[inline]
pub fn tanh(x: f64) -> f64 {
    Libm::Tanh.eval(x, 0.0)
}

/// The libm function a componentwise unary op calls, if it is one (its
/// row's [`crate::UnaryOp::libm`]).
pub fn libm_of(op: crate::UnaryOp) -> Option<Libm> {
    op.libm()
}

/// The lane operations the compound ops below are written in. The
/// interpreter implements it on `f64` ([`OneLane`]); the JIT on registers
/// holding two rows, emitting the same IEEE operation per lane. Each
/// compound op is written once, here, as a sequence of these operations,
/// so both backends compute it in the same order with the same roundings.
pub trait Lanes {
    /// A lane of f64.
    type F: Copy;
    /// A lane of bool.
    type M: Copy;
    fn constant(&mut self, x: f64) -> Self::F;
    fn add(&mut self, a: Self::F, b: Self::F) -> Self::F;
    fn sub(&mut self, a: Self::F, b: Self::F) -> Self::F;
    fn mul(&mut self, a: Self::F, b: Self::F) -> Self::F;
    fn div(&mut self, a: Self::F, b: Self::F) -> Self::F;
    /// [`min`].
    fn min(&mut self, a: Self::F, b: Self::F) -> Self::F;
    /// [`max`].
    fn max(&mut self, a: Self::F, b: Self::F) -> Self::F;
    fn neg(&mut self, a: Self::F) -> Self::F;
    fn abs(&mut self, a: Self::F) -> Self::F;
    fn sqrt(&mut self, a: Self::F) -> Self::F;
    /// A comparison as [`compare`] does it.
    fn compare(&mut self, op: crate::BinaryOp, a: Self::F, b: Self::F) -> Self::M;
    fn and(&mut self, a: Self::M, b: Self::M) -> Self::M;
    fn select(&mut self, c: Self::M, t: Self::F, o: Self::F) -> Self::F;
    fn call(&mut self, f: Libm, x: Self::F, y: Self::F) -> Self::F;
    /// `a`'s value when it is known as the lanes are written (a constant, or an operation of
    /// constants), else `None`. A writer of code may then take a shorter form of the same
    /// result (see [`tolerance`]); lanes that compute as they go know nothing ahead.
    fn known(&self, _a: Self::F) -> Option<f64> {
        None
    }
}

/// [`Lanes`] on plain f64: one row, the reference semantics.
pub struct OneLane;

impl Lanes for OneLane {
    type F = f64;
    type M = bool;
    fn constant(&mut self, x: f64) -> f64 {
        x
    }
    fn add(&mut self, a: f64, b: f64) -> f64 {
        a + b
    }
    fn sub(&mut self, a: f64, b: f64) -> f64 {
        a - b
    }
    fn mul(&mut self, a: f64, b: f64) -> f64 {
        a * b
    }
    fn div(&mut self, a: f64, b: f64) -> f64 {
        a / b
    }
    fn min(&mut self, a: f64, b: f64) -> f64 {
        min(a, b)
    }
    fn max(&mut self, a: f64, b: f64) -> f64 {
        max(a, b)
    }
    fn neg(&mut self, a: f64) -> f64 {
        -a
    }
    fn abs(&mut self, a: f64) -> f64 {
        a.abs()
    }
    fn sqrt(&mut self, a: f64) -> f64 {
        a.sqrt()
    }
    fn compare(&mut self, op: crate::BinaryOp, a: f64, b: f64) -> bool {
        compare(op, a, b)
    }
    fn and(&mut self, a: bool, b: bool) -> bool {
        a & b
    }
    fn select(&mut self, c: bool, t: f64, o: f64) -> f64 {
        if c {
            t
        } else {
            o
        }
    }
    fn call(&mut self, f: Libm, x: f64, y: f64) -> f64 {
        f.eval(x, y)
    }
}

/// `((v0 + v1) + v2) + ...`.
pub fn sum<L: Lanes>(l: &mut L, v: &[L::F]) -> L::F {
    v[1..].iter().fold(v[0], |acc, &x| l.add(acc, x))
}

/// `(a0*b0 + a1*b1) + a2*b2 + ...`: the products, then summed left to right.
pub fn dot<L: Lanes>(l: &mut L, a: &[L::F], b: &[L::F]) -> L::F {
    let products: Vec<L::F> = a.iter().zip(b).map(|(&x, &y)| l.mul(x, y)).collect();
    sum(l, &products)
}

/// `sqrt(dot(v, v))`.
pub fn norm<L: Lanes>(l: &mut L, v: &[L::F]) -> L::F {
    let d = dot(l, v, v);
    l.sqrt(d)
}

/// `(|v0| + |v1|) + ...`.
pub fn norm1<L: Lanes>(l: &mut L, v: &[L::F]) -> L::F {
    let abs: Vec<L::F> = v.iter().map(|&x| l.abs(x)).collect();
    sum(l, &abs)
}

/// `max(max(v0, v1), v2) ...` with NaN-propagating [`max`].
pub fn max_of<L: Lanes>(l: &mut L, v: &[L::F]) -> L::F {
    v[1..].iter().fold(v[0], |acc, &x| l.max(acc, x))
}

/// `min(min(v0, v1), v2) ...` with NaN-propagating [`min`].
pub fn min_of<L: Lanes>(l: &mut L, v: &[L::F]) -> L::F {
    v[1..].iter().fold(v[0], |acc, &x| l.min(acc, x))
}

/// `sum(v) / N`.
pub fn mean<L: Lanes>(l: &mut L, v: &[L::F]) -> L::F {
    let s = sum(l, v);
    let n = l.constant(v.len() as f64);
    l.div(s, n)
}

/// `max_of(abs(v))`.
pub fn norm_inf<L: Lanes>(l: &mut L, v: &[L::F]) -> L::F {
    let abs: Vec<L::F> = v.iter().map(|&x| l.abs(x)).collect();
    max_of(l, &abs)
}

/// Whether every lane is finite: `x - x == 0` exactly when `x` is finite.
pub fn finite<L: Lanes>(l: &mut L, v: &[L::F]) -> L::M {
    let zero = l.constant(0.0);
    let each: Vec<L::M> = v
        .iter()
        .map(|&x| {
            let d = l.sub(x, x);
            l.compare(crate::BinaryOp::Eq, d, zero)
        })
        .collect();
    each[1..].iter().fold(each[0], |acc, &m| l.and(acc, m))
}

/// `(w, -x, -y, -z)`.
pub fn quat_conj<L: Lanes>(l: &mut L, q: &[L::F]) -> [L::F; 4] {
    [q[0], l.neg(q[1]), l.neg(q[2]), l.neg(q[3])]
}

/// `a0*b0 + s1*a1*b1 + s2*a2*b2 + s3*a3*b3` left to right, where a sign
/// `s` of -1 subtracts the product.
fn signed_sum4<L: Lanes>(l: &mut L, terms: [(bool, L::F, L::F); 4]) -> L::F {
    let (_, a, b) = terms[0];
    let mut acc = l.mul(a, b);
    for &(minus, a, b) in &terms[1..] {
        let p = l.mul(a, b);
        acc = if minus { l.sub(acc, p) } else { l.add(acc, p) };
    }
    acc
}

/// The Hamilton product `p q` of quaternions `(w, x, y, z)`, as MuJoCo's
/// `mju_mulQuat` writes it.
pub fn quat_mul<L: Lanes>(l: &mut L, p: &[L::F], q: &[L::F]) -> [L::F; 4] {
    let (p0, p1, p2, p3) = (p[0], p[1], p[2], p[3]);
    let (q0, q1, q2, q3) = (q[0], q[1], q[2], q[3]);
    [
        signed_sum4(
            l,
            [
                (false, p0, q0),
                (true, p1, q1),
                (true, p2, q2),
                (true, p3, q3),
            ],
        ),
        signed_sum4(
            l,
            [
                (false, p0, q1),
                (false, p1, q0),
                (false, p2, q3),
                (true, p3, q2),
            ],
        ),
        signed_sum4(
            l,
            [
                (false, p0, q2),
                (true, p1, q3),
                (false, p2, q0),
                (false, p3, q1),
            ],
        ),
        signed_sum4(
            l,
            [
                (false, p0, q3),
                (false, p1, q2),
                (true, p2, q1),
                (false, p3, q0),
            ],
        ),
    ]
}

/// `a1*b2 - a2*b1` and its rotations: the cross product of 3-vectors.
fn cross<L: Lanes>(l: &mut L, a: [L::F; 3], b: [L::F; 3]) -> [L::F; 3] {
    let mut c = |i: usize, j: usize| {
        let x = l.mul(a[i], b[j]);
        let y = l.mul(a[j], b[i]);
        l.sub(x, y)
    };
    [c(1, 2), c(2, 0), c(0, 1)]
}

/// `v` rotated by the unit quaternion `q = (w, u)`: with `t = w v + u x v`,
/// the result is `v + 2 (u x t)` (each step rounded as written).
pub fn quat_rotate<L: Lanes>(l: &mut L, q: &[L::F], v: &[L::F]) -> [L::F; 3] {
    let u = [q[1], q[2], q[3]];
    let v = [v[0], v[1], v[2]];
    let uv = cross(l, u, v);
    let t = [0, 1, 2].map(|k| {
        let wv = l.mul(q[0], v[k]);
        l.add(wv, uv[k])
    });
    let ut = cross(l, u, t);
    let two = l.constant(2.0);
    [0, 1, 2].map(|k| {
        let d = l.mul(two, ut[k]);
        l.add(v[k], d)
    })
}

/// The angle of the rotation from `p` to `q`: with `r = conj(p) q`,
/// `2 atan2(|r_xyz|, |r_w|)`, in `[0, pi]` and the same for `q` and `-q`.
pub fn quat_angle<L: Lanes>(l: &mut L, p: &[L::F], q: &[L::F]) -> L::F {
    let c = quat_conj(l, p);
    let r = quat_mul(l, &c, q);
    let n = norm(l, &r[1..]);
    let w = l.abs(r[0]);
    let a = l.call(Libm::Atan2, n, w);
    let two = l.constant(2.0);
    l.mul(two, a)
}

/// dm_control's `tolerance(x, bounds=(lo, hi), margin, sigmoid,
/// value_at_margin)` on one lane: 1 inside the bounds; outside, 0 when
/// `margin == 0`, else the sigmoid of the distance to the nearer bound in
/// units of `margin`, scaled so that it is `value_at_margin` one margin away.
pub fn tolerance<L: Lanes>(
    l: &mut L,
    sigmoid: crate::Sigmoid,
    x: L::F,
    lo: L::F,
    hi: L::F,
    margin: L::F,
    value_at_margin: L::F,
) -> L::F {
    use crate::BinaryOp::{Eq, Le, Lt};
    // The bounds' one value, when both are known and the same.
    let bound = match (l.known(lo), l.known(hi)) {
        (Some(a), Some(b)) if a.to_bits() == b.to_bits() => Some(a),
        _ => None,
    };
    let (in_bounds, d) = if bound.is_some() {
        // Equal bounds (dm_control's common `bounds=(0, 0)`), known when code is written:
        // `x == lo` is `lo <= x && x <= hi` for every x, and where it is false, `|x - lo|` is
        // the distance below: `lo - x` is exactly `-(x - lo)` (rounding is symmetric), `x - hi`
        // is `x - lo`, and neither is zero there. The result is the general form's, bit for
        // bit, but for the sign of a NaN.
        let at = l.compare(Eq, x, lo);
        let off = l.sub(x, lo);
        (at, l.abs(off))
    } else {
        let ge_lo = l.compare(Le, lo, x);
        let le_hi = l.compare(Le, x, hi);
        let in_bounds = l.and(ge_lo, le_hi);
        let below = l.compare(Lt, x, lo);
        let under = l.sub(lo, x);
        let over = l.sub(x, hi);
        (in_bounds, l.select(below, under, over))
    };
    let d = l.div(d, margin);
    let s = sigmoid_of(l, sigmoid, d, value_at_margin);
    if bound.is_some_and(f64::is_finite)
        && sigmoid_is_one_at_the_bounds(l, sigmoid, margin, value_at_margin)
    {
        // Where `x == lo`, `d` is +0 (`|x - lo|` is +0 for a finite `lo`, and so is +0 over a
        // positive margin), and the sigmoid is exactly 1 there: selecting 1 changes nothing.
        return s;
    }
    let zero = l.constant(0.0);
    let one = l.constant(1.0);
    let no_margin = l.compare(Eq, margin, zero);
    let outside = l.select(no_margin, zero, s);
    l.select(in_bounds, one, outside)
}

/// Whether, with `margin` and `value_at_margin` known, the margin is positive and the sigmoid
/// at distance +0 is exactly 1: every sigmoid is (`exp(-0)`, `cos(0)`, `cosh(0)` are 1 and
/// `tanh(0)` is 0 in every libm; `0 * scale` is 0 for a finite scale), which this checks
/// rather than assumes, by computing it as the interpreter does.
fn sigmoid_is_one_at_the_bounds<L: Lanes>(
    l: &L,
    sigmoid: crate::Sigmoid,
    margin: L::F,
    value_at_margin: L::F,
) -> bool {
    match (l.known(margin), l.known(value_at_margin)) {
        (Some(m), Some(v)) if m > 0.0 => {
            sigmoid_of(&mut OneLane, sigmoid, 0.0, v).to_bits() == 1.0f64.to_bits()
        }
        _ => false,
    }
}

/// Why dm_control's `tolerance` would reject its arguments when it runs.
#[derive(Debug, Clone, PartialEq)]
pub enum ToleranceDomain {
    /// `lo > hi` (on some component).
    ReversedBounds { lo: f64, hi: f64 },
    /// `margin < 0` (or NaN).
    NegativeMargin(f64),
    /// With a non-zero margin, `value_at_margin` outside the sigmoid's domain.
    ValueAtMargin {
        value: f64,
        /// The domain as dm_control states it: `0 < value_at_margin < 1`.
        domain: &'static str,
    },
}

impl std::fmt::Display for ToleranceDomain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ToleranceDomain::ReversedBounds { lo, hi } => {
                write!(
                    f,
                    "the bounds of `tolerance` are reversed: lo {lo} > hi {hi}"
                )
            }
            ToleranceDomain::NegativeMargin(m) => write!(
                f,
                "the margin of `tolerance` must be non-negative, but it is {m}"
            ),
            ToleranceDomain::ValueAtMargin { value, domain } => write!(
                f,
                "the value_at_margin of `tolerance` must satisfy {domain}, but it is {value}"
            ),
        }
    }
}

/// Checks what dm_control checks at run time, on whichever arguments are
/// known (`None` for one that is not constant): `lo <= hi` per component
/// (a scalar bound applying to every component), `margin >= 0`, and, when
/// the margin is not 0, `value_at_margin` in the sigmoid's domain.
pub fn tolerance_domain(
    sigmoid: crate::Sigmoid,
    lo: Option<&[f64]>,
    hi: Option<&[f64]>,
    margin: Option<f64>,
    value_at_margin: Option<f64>,
) -> Result<(), ToleranceDomain> {
    if let (Some(lo), Some(hi)) = (lo, hi) {
        let at = |v: &[f64], k: usize| if v.len() == 1 { v[0] } else { v[k] };
        for k in 0..lo.len().max(hi.len()) {
            let (l, h) = (at(lo, k), at(hi, k));
            if l > h {
                return Err(ToleranceDomain::ReversedBounds { lo: l, hi: h });
            }
        }
    }
    let Some(m) = margin else { return Ok(()) };
    if m.is_nan() || m < 0.0 {
        return Err(ToleranceDomain::NegativeMargin(m));
    }
    match value_at_margin {
        Some(v) if m != 0.0 && !sigmoid.accepts_value_at_margin(v) => {
            Err(ToleranceDomain::ValueAtMargin {
                value: v,
                domain: match sigmoid {
                    crate::Sigmoid::Cosine | crate::Sigmoid::Linear | crate::Sigmoid::Quadratic => {
                        "0 <= value_at_margin < 1"
                    }
                    _ => "0 < value_at_margin < 1",
                },
            })
        }
        _ => Ok(()),
    }
}

/// dm_control's `_sigmoids(x, value_at_1, sigmoid)`.
fn sigmoid_of<L: Lanes>(l: &mut L, sigmoid: crate::Sigmoid, x: L::F, v: L::F) -> L::F {
    use crate::Sigmoid as S;
    let one = l.constant(1.0);
    let zero = l.constant(0.0);
    // `where(|scaled| < 1, inside, 0)`.
    let bounded = |l: &mut L, scaled: L::F, inside: L::F| {
        let a = l.abs(scaled);
        let c = l.compare(crate::BinaryOp::Lt, a, one);
        l.select(c, inside, zero)
    };
    match sigmoid {
        S::Gaussian => {
            // exp(-0.5 * (x * sqrt(-2 ln v))^2)
            let ln = l.call(Libm::Log, v, zero);
            let m2 = l.constant(-2.0);
            let a = l.mul(m2, ln);
            let scale = l.sqrt(a);
            let t = l.mul(x, scale);
            let t2 = l.mul(t, t);
            let h = l.constant(-0.5);
            let e = l.mul(h, t2);
            l.call(Libm::Exp, e, zero)
        }
        S::Hyperbolic => {
            // 1 / cosh(x * acosh(1 / v))
            let r = l.div(one, v);
            let scale = l.call(Libm::Acosh, r, zero);
            let t = l.mul(x, scale);
            let c = l.call(Libm::Cosh, t, zero);
            l.div(one, c)
        }
        S::LongTail => {
            // 1 / ((x * sqrt(1 / v - 1))^2 + 1)
            let r = l.div(one, v);
            let r = l.sub(r, one);
            let scale = l.sqrt(r);
            let t = l.mul(x, scale);
            let t2 = l.mul(t, t);
            let d = l.add(t2, one);
            l.div(one, d)
        }
        S::Reciprocal => {
            // 1 / (|x| * (1 / v - 1) + 1)
            let r = l.div(one, v);
            let scale = l.sub(r, one);
            let a = l.abs(x);
            let t = l.mul(a, scale);
            let d = l.add(t, one);
            l.div(one, d)
        }
        S::Cosine => {
            // scale = acos(2v - 1) / pi; where(|x s| < 1, (1 + cos(pi x s)) / 2, 0)
            let two = l.constant(2.0);
            let pi = l.constant(std::f64::consts::PI);
            let a = l.mul(two, v);
            let a = l.sub(a, one);
            let ac = l.call(Libm::Acos, a, zero);
            let scale = l.div(ac, pi);
            let scaled = l.mul(x, scale);
            let arg = l.mul(pi, scaled);
            let c = l.call(Libm::Cos, arg, zero);
            let c1 = l.add(one, c);
            let inside = l.div(c1, two);
            bounded(l, scaled, inside)
        }
        S::Linear => {
            // where(|x (1 - v)| < 1, 1 - x (1 - v), 0)
            let scale = l.sub(one, v);
            let scaled = l.mul(x, scale);
            let inside = l.sub(one, scaled);
            bounded(l, scaled, inside)
        }
        S::Quadratic => {
            // where(|x sqrt(1 - v)| < 1, 1 - (x sqrt(1 - v))^2, 0)
            let a = l.sub(one, v);
            let scale = l.sqrt(a);
            let scaled = l.mul(x, scale);
            let sq = l.mul(scaled, scaled);
            let inside = l.sub(one, sq);
            bounded(l, scaled, inside)
        }
        S::TanhSquared => {
            // 1 - tanh(x * atanh(sqrt(1 - v)))^2
            let a = l.sub(one, v);
            let r = l.sqrt(a);
            let scale = l.call(Libm::Atanh, r, zero);
            let t = l.mul(x, scale);
            let th = l.call(Libm::Tanh, t, zero);
            let sq = l.mul(th, th);
            l.sub(one, sq)
        }
    }
}

/// `Norm()` of mjpc's `norm.cc` (the value, not its derivatives), over the
/// lanes of `r` with params `p` (`params[0]`) and `q` (`params[1]`), as its
/// code computes it: sums start from 0 and add left to right.
///
/// - quadratic: `0.5 * sum(r_i^2)`
/// - l22: `(c^(q/2) + p^q)^(1/q) - p` with `c = sum(r_i^2)`
/// - l2: `sqrt(sum(r_i^2) + p^2) - p`
/// - cosh: `sum(p^2 (cosh(r_i / p) - 1))`
/// - power: `sum(|r_i|^p)`
/// - smooth_abs: `sum(sqrt(r_i^2 + p^2) - p)`
/// - smooth_abs2: `sum((|r_i|^q + p^q)^(1/q) - p)`
/// - rectify: for `p > 0`, `sum(r_i / p)` over the lanes with `r_i / p >= 4`
///   and `log(1 + exp(r_i / p))` over the others (no factor `p`); for
///   `p <= 0` (or NaN), `sum(max(r_i, 0))` (`r_i > 0 ? r_i : 0`).
pub fn mjpc_norm<L: Lanes>(l: &mut L, norm: crate::MjpcNorm, r: &[L::F], params: &[L::F]) -> L::F {
    use crate::BinaryOp::{Ge, Gt};
    use crate::MjpcNorm as N;
    let zero = l.constant(0.0);
    let one = l.constant(1.0);
    let p = params.first().copied().unwrap_or(zero);
    let q = params.get(1).copied().unwrap_or(zero);
    let squares = |l: &mut L| {
        let mut c = zero;
        for &x in r {
            let x2 = l.mul(x, x);
            c = l.add(c, x2);
        }
        c
    };
    let sum_of = |l: &mut L, f: &dyn Fn(&mut L, L::F) -> L::F| {
        let mut y = zero;
        for &x in r {
            let t = f(l, x);
            y = l.add(y, t);
        }
        y
    };
    match norm {
        N::Quadratic => {
            let c = squares(l);
            let h = l.constant(0.5);
            l.mul(c, h)
        }
        N::L22 => {
            let c = squares(l);
            let two = l.constant(2.0);
            let q2 = l.div(q, two);
            let cq = l.call(Libm::Pow, c, q2);
            let pq = l.call(Libm::Pow, p, q);
            let a = l.add(cq, pq);
            let inv = l.div(one, q);
            let s = l.call(Libm::Pow, a, inv);
            l.sub(s, p)
        }
        N::L2 => {
            let c = squares(l);
            let p2 = l.mul(p, p);
            let a = l.add(c, p2);
            let s = l.sqrt(a);
            l.sub(s, p)
        }
        N::Cosh => sum_of(l, &|l, x| {
            let p2 = l.mul(p, p);
            let t = l.div(x, p);
            let c = l.call(Libm::Cosh, t, zero);
            let c = l.sub(c, one);
            l.mul(p2, c)
        }),
        N::Power => sum_of(l, &|l, x| {
            let s = l.abs(x);
            l.call(Libm::Pow, s, p)
        }),
        N::SmoothAbs => sum_of(l, &|l, x| {
            let x2 = l.mul(x, x);
            let p2 = l.mul(p, p);
            let a = l.add(x2, p2);
            let s = l.sqrt(a);
            l.sub(s, p)
        }),
        N::SmoothAbs2 => sum_of(l, &|l, x| {
            let a = l.abs(x);
            let d = l.call(Libm::Pow, a, q);
            let pq = l.call(Libm::Pow, p, q);
            let e = l.add(d, pq);
            let inv = l.div(one, q);
            let s = l.call(Libm::Pow, e, inv);
            l.sub(s, p)
        }),
        N::Rectify => sum_of(l, &|l, x| {
            let t = l.div(x, p);
            let four = l.constant(4.0);
            let large = l.compare(Ge, t, four);
            let e = l.call(Libm::Exp, t, zero);
            let e1 = l.add(one, e);
            let soft = l.call(Libm::Log, e1, zero);
            let smooth = l.select(large, t, soft);
            let pos = l.compare(Gt, x, zero);
            let relu = l.select(pos, x, zero);
            let p_pos = l.compare(Gt, p, zero);
            l.select(p_pos, smooth, relu)
        }),
    }
}

/// Ordered not-equal: `a < b || a > b`, false when either is NaN (Rust's
/// `!=` is unordered, true with NaN).
#[allow(
    clippy::double_comparisons,
    reason = "`a != b` is true for NaN; this is ordered not-equal"
)]
#[inline]
pub fn ordered_ne(a: f64, b: f64) -> bool {
    a < b || a > b
}

/// Ordered comparisons: every comparison with NaN is false, `!=` included
/// (each comparison's row in [`crate::BinaryOp`]).
#[inline]
pub fn compare(op: crate::BinaryOp, a: f64, b: f64) -> bool {
    match op.how() {
        crate::table::BinaryHow::Compare { eval, .. } => eval(a, b),
        _ => unreachable!("not a comparison: {op:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_propagate_nan_and_order_zeros() {
        assert!(min(f64::NAN, 1.0).is_nan() && min(1.0, f64::NAN).is_nan());
        assert!(max(f64::NAN, 1.0).is_nan() && max(1.0, f64::NAN).is_nan());
        assert!(min(0.0, -0.0).is_sign_negative() && min(-0.0, 0.0).is_sign_negative());
        assert!(max(0.0, -0.0).is_sign_positive() && max(-0.0, 0.0).is_sign_positive());
        assert_eq!(min(1.0, 2.0), 1.0);
        assert_eq!(max(1.0, 2.0), 2.0);
    }

    #[test]
    fn step_and_comparisons_with_nan() {
        assert_eq!(step(f64::NAN), 0.0);
        assert_eq!(step(0.0), 0.0);
        assert_eq!(step(1e-300), 1.0);
        for op in [
            crate::BinaryOp::Lt,
            crate::BinaryOp::Eq,
            crate::BinaryOp::Ne,
            crate::BinaryOp::Ge,
        ] {
            assert!(!compare(op, f64::NAN, 1.0));
        }
        assert!(compare(crate::BinaryOp::Ne, 1.0, 2.0));
    }

    /// Expected values from Gymnasium's `angle_normalize` formula in numpy:
    /// `((x + np.pi) % (2 * np.pi)) - np.pi`.
    #[test]
    fn wrap_angle_is_numpys_floored_modulo() {
        let cases = [
            (-10.0, 2.5663706143591725),
            (-3.5, 2.7831853071795862),
            (1.0, 1.0),
            (7.0, 0.7168146928204138),
            (100.0, -0.5309649148733762),
            (-1e-17, 0.0),
            (std::f64::consts::PI, -std::f64::consts::PI),
            (-std::f64::consts::PI, -std::f64::consts::PI),
            (1e10, -0.5092313101815087),
        ];
        for (x, want) in cases {
            assert_eq!(
                wrap_angle(x).to_bits(),
                f64::to_bits(want),
                "wrap_angle({x})"
            );
        }
        assert!(wrap_angle(f64::INFINITY).is_nan() && wrap_angle(f64::NAN).is_nan());
    }

    /// Expected values from `dm_control.utils.rewards.tolerance(x, (0, 1),
    /// margin=0.5, sigmoid=..., value_at_margin=0.2)` (dm-control 1.0.53).
    #[test]
    fn tolerance_matches_dm_control() {
        let xs = [-0.3, 1.25, 2.0, 0.5];
        let want: [(crate::Sigmoid, [f64; 4]); 8] = [
            (
                crate::Sigmoid::Gaussian,
                [
                    0.5602357237932531,
                    0.668740304976422,
                    0.0016000000000000005,
                    1.0,
                ],
            ),
            (
                crate::Sigmoid::Hyperbolic,
                [
                    0.4751027064491369,
                    0.5773502691896258,
                    0.02040816326530612,
                    1.0,
                ],
            ),
            (
                crate::Sigmoid::LongTail,
                [0.4098360655737705, 0.5, 0.058823529411764705, 1.0],
            ),
            (
                crate::Sigmoid::Reciprocal,
                [
                    0.29411764705882354,
                    0.3333333333333333,
                    0.1111111111111111,
                    1.0,
                ],
            ),
            (
                crate::Sigmoid::Cosine,
                [0.6199281684836019, 0.723606797749979, 0.0, 1.0],
            ),
            (crate::Sigmoid::Linear, [0.52, 0.6, 0.0, 1.0]),
            (
                crate::Sigmoid::Quadratic,
                [0.7120000000000001, 0.8, 0.0, 1.0],
            ),
            (
                crate::Sigmoid::TanhSquared,
                [
                    0.5107994391259096,
                    0.6180339887498949,
                    0.012345679012345512,
                    1.0,
                ],
            ),
        ];
        for (sigmoid, values) in want {
            for (x, w) in xs.into_iter().zip(values) {
                let got = tolerance(&mut OneLane, sigmoid, x, 0.0, 1.0, 0.5, 0.2);
                assert!(
                    (got - w).abs() <= 1e-15 * w.abs().max(1.0),
                    "{sigmoid:?} at {x}: {got} != {w}"
                );
            }
        }
        // margin 0: an indicator of the bounds.
        assert_eq!(
            tolerance(
                &mut OneLane,
                crate::Sigmoid::Gaussian,
                1.5,
                0.0,
                1.0,
                0.0,
                0.1
            ),
            0.0
        );
        assert_eq!(
            tolerance(
                &mut OneLane,
                crate::Sigmoid::Gaussian,
                1.0,
                0.0,
                1.0,
                0.0,
                0.1
            ),
            1.0
        );
    }

    #[test]
    fn quaternions() {
        let l = &mut OneLane;
        let h = std::f64::consts::FRAC_1_SQRT_2;
        // 90 degrees about z maps x to y.
        let q = [h, 0.0, 0.0, h];
        let v = quat_rotate(l, &q, &[1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15 && v[2].abs() < 1e-15);
        let qq = quat_mul(l, &q, &q);
        assert!((qq[0]).abs() < 1e-15 && (qq[3] - 1.0).abs() < 1e-15);
        let one = [1.0, 0.0, 0.0, 0.0];
        let a = quat_angle(l, &one, &q);
        assert!((a - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        let minus: Vec<f64> = q.iter().map(|x| -x).collect();
        assert_eq!(quat_angle(l, &one, &minus).to_bits(), a.to_bits());
        assert_eq!(quat_conj(l, &q), [h, -0.0, -0.0, -h]);
    }

    /// mjpc's rectify: the code's `x / p` above 4 and `log(1 + exp(x / p))`
    /// below, without the factor `p` its comment shows.
    #[test]
    fn mjpc_rectify_follows_the_code() {
        let l = &mut OneLane;
        let y = mjpc_norm(l, crate::MjpcNorm::Rectify, &[10.0, 0.5], &[2.0]);
        assert_eq!(y, 5.0 + (1.0 + (0.25f64).exp()).ln());
        let relu = mjpc_norm(l, crate::MjpcNorm::Rectify, &[-1.0, 3.0], &[0.0]);
        assert_eq!(relu, 3.0);
        let q = mjpc_norm(l, crate::MjpcNorm::Quadratic, &[3.0, 4.0], &[]);
        assert_eq!(q, 12.5);
        let l2 = mjpc_norm(l, crate::MjpcNorm::L2, &[3.0, 4.0], &[0.0]);
        assert_eq!(l2, 5.0);
    }
}
