//! Sound interval arithmetic on IEEE 754 f64, with NaN tracked apart.
//!
//! An [`Interval`] is the set of values an expression can take: every
//! non-NaN value lies in `[lo, hi]` (the ends may be infinite), and NaN is
//! possible only where `nan` is set. Zero is one value here: `-0` and `+0`
//! are both "0", so the operations whose result depends on the sign of a
//! zero (division, `^`) assume either sign.
//!
//! Soundness rests on one fact: `+ - * /` and `sqrt` are correctly rounded,
//! and rounding to nearest is monotone, so evaluating the same operation on
//! the ends of the operands (the same way the backends evaluate it, see
//! `rewardc_ir::ops`) bounds every rounded result in between. The libm
//! functions (`exp`, `log`, `tanh`, `^`) are only faithful, so their ends are
//! widened by a few ulps.

/// How many ulps the ends of a libm result are widened by. glibc documents
/// at most 2 ulps of error for these functions; the margin is cheap.
const LIBM_ULPS: u32 = 8;

use rewardc_ir::ops::Libm;

/// A set of f64 values: `[lo, hi]` (no non-NaN value when `lo > hi`) plus
/// possibly NaN.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
    /// Whether NaN is a possible value.
    pub nan: bool,
}

/// A set of booleans: which of `false` and `true` are possible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoolSet {
    pub can_be_false: bool,
    pub can_be_true: bool,
}

// The operations are named after the IR ops they abstract (`add`, `not`, ...);
// they are set operations, not the arithmetic the std traits promise.
#[allow(clippy::should_implement_trait)]
impl BoolSet {
    pub const BOTH: BoolSet = BoolSet {
        can_be_false: true,
        can_be_true: true,
    };
    pub const NONE: BoolSet = BoolSet {
        can_be_false: false,
        can_be_true: false,
    };

    pub fn exactly(b: bool) -> BoolSet {
        BoolSet {
            can_be_false: !b,
            can_be_true: b,
        }
    }

    /// The one possible value, when there is exactly one.
    pub fn constant(self) -> Option<bool> {
        match (self.can_be_false, self.can_be_true) {
            (true, false) => Some(false),
            (false, true) => Some(true),
            _ => None,
        }
    }

    pub fn contains(self, b: bool) -> bool {
        if b {
            self.can_be_true
        } else {
            self.can_be_false
        }
    }

    pub fn union(self, o: BoolSet) -> BoolSet {
        BoolSet {
            can_be_false: self.can_be_false || o.can_be_false,
            can_be_true: self.can_be_true || o.can_be_true,
        }
    }

    pub fn not(self) -> BoolSet {
        BoolSet {
            can_be_false: self.can_be_true,
            can_be_true: self.can_be_false,
        }
    }

    pub fn and(self, o: BoolSet) -> BoolSet {
        BoolSet {
            can_be_false: self.can_be_false || o.can_be_false,
            can_be_true: self.can_be_true && o.can_be_true,
        }
    }

    pub fn or(self, o: BoolSet) -> BoolSet {
        BoolSet {
            can_be_false: self.can_be_false && o.can_be_false,
            can_be_true: self.can_be_true || o.can_be_true,
        }
    }
}

/// The next f64 above `x` (`inf` and NaN stay).
pub fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        x
    } else if x == 0.0 {
        f64::from_bits(1)
    } else if x > 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        f64::from_bits(x.to_bits() - 1)
    }
}

/// The next f64 below `x` (`-inf` and NaN stay).
pub fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

fn up(mut x: f64, ulps: u32) -> f64 {
    for _ in 0..ulps {
        x = next_up(x);
    }
    x
}

fn down(mut x: f64, ulps: u32) -> f64 {
    for _ in 0..ulps {
        x = next_down(x);
    }
    x
}

fn is_integer(y: f64) -> bool {
    y.is_finite() && y.fract() == 0.0
}

fn is_odd_integer(y: f64) -> bool {
    is_integer(y) && (y % 2.0).abs() == 1.0
}

#[allow(clippy::should_implement_trait)]
impl Interval {
    /// No value at all (not even NaN): the bottom of the lattice.
    pub const EMPTY: Interval = Interval {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        nan: false,
    };
    /// Every non-NaN value, infinities included.
    pub const UNBOUNDED: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
        nan: false,
    };
    /// Only NaN.
    pub const NAN: Interval = Interval {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        nan: true,
    };

    /// `[lo, hi]` without NaN (empty when `lo > hi`).
    pub fn new(lo: f64, hi: f64) -> Interval {
        if lo.is_nan() || hi.is_nan() {
            return Interval::UNBOUNDED.with_nan(true);
        }
        Interval { lo, hi, nan: false }
    }

    /// The single value `x` (NaN gives [`Interval::NAN`]).
    pub fn point(x: f64) -> Interval {
        if x.is_nan() {
            Interval::NAN
        } else {
            Interval {
                lo: x,
                hi: x,
                nan: false,
            }
        }
    }

    pub fn with_nan(mut self, nan: bool) -> Interval {
        self.nan |= nan;
        self
    }

    /// No non-NaN value is possible.
    pub fn is_empty(&self) -> bool {
        self.lo > self.hi
    }

    pub fn is_point(&self) -> bool {
        self.lo == self.hi
    }

    /// Whether `x` (NaN included) is a possible value. `-0` and `+0` are equal.
    pub fn contains(&self, x: f64) -> bool {
        if x.is_nan() {
            self.nan
        } else {
            self.lo <= x && x <= self.hi
        }
    }

    pub fn contains_zero(&self) -> bool {
        self.contains(0.0)
    }

    fn has_pos_inf(&self) -> bool {
        !self.is_empty() && self.hi == f64::INFINITY
    }

    fn has_neg_inf(&self) -> bool {
        !self.is_empty() && self.lo == f64::NEG_INFINITY
    }

    fn has_inf(&self) -> bool {
        self.has_pos_inf() || self.has_neg_inf()
    }

    /// Whether a finite value is possible (the set is not only infinities or NaN).
    pub fn has_finite(&self) -> bool {
        !(self.is_empty() || (self.is_point() && self.lo.is_infinite()))
    }

    /// Both ends finite (or no non-NaN value).
    pub fn is_bounded(&self) -> bool {
        self.is_empty() || (self.lo.is_finite() && self.hi.is_finite())
    }

    /// The largest `|x|` of a non-NaN value (0 when there is none).
    pub fn magnitude(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.lo.abs().max(self.hi.abs())
        }
    }

    /// The smallest interval holding both.
    pub fn union(self, o: Interval) -> Interval {
        Interval {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
            nan: self.nan || o.nan,
        }
    }

    /// Adds the non-NaN value `x` (a NaN `x` sets the flag).
    fn include(&mut self, x: f64) {
        if x.is_nan() {
            self.nan = true;
        } else {
            self.lo = self.lo.min(x);
            self.hi = self.hi.max(x);
        }
    }

    /// The result of an operation with no non-NaN operand value: only NaN
    /// if NaN was possible, else nothing.
    fn nothing(nan: bool) -> Interval {
        Interval::EMPTY.with_nan(nan)
    }

    pub fn neg(self) -> Interval {
        if self.is_empty() {
            return self;
        }
        Interval {
            lo: -self.hi,
            hi: -self.lo,
            nan: self.nan,
        }
    }

    pub fn abs(self) -> Interval {
        if self.is_empty() || self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            self.neg()
        } else {
            Interval {
                lo: 0.0,
                hi: (-self.lo).max(self.hi),
                nan: self.nan,
            }
        }
    }

    pub fn add(self, o: Interval) -> Interval {
        let nan = self.nan
            || o.nan
            || (self.has_pos_inf() && o.has_neg_inf())
            || (self.has_neg_inf() && o.has_pos_inf());
        if self.is_empty() || o.is_empty() {
            return Interval::nothing(nan);
        }
        // `-inf + inf` at an end: fall back to the widest bound.
        let lo = self.lo + o.lo;
        let hi = self.hi + o.hi;
        Interval {
            lo: if lo.is_nan() { f64::NEG_INFINITY } else { lo },
            hi: if hi.is_nan() { f64::INFINITY } else { hi },
            nan,
        }
    }

    pub fn sub(self, o: Interval) -> Interval {
        // `x - y` and `x + (-y)` round identically.
        self.add(o.neg())
    }

    pub fn mul(self, o: Interval) -> Interval {
        let nan = self.nan
            || o.nan
            || (self.contains_zero() && o.has_inf())
            || (o.contains_zero() && self.has_inf());
        if self.is_empty() || o.is_empty() {
            return Interval::nothing(nan);
        }
        let mut out = Interval::nothing(nan);
        for x in [self.lo, self.hi] {
            for y in [o.lo, o.hi] {
                let p = x * y;
                if !p.is_nan() {
                    out.include(p);
                    continue;
                }
                // A `0 * inf` corner: nearby products are 0 (a finite factor
                // times 0) and an infinity signed by the side the zero's
                // interval extends to.
                out.include(0.0);
                let (zero_side, inf) = if x == 0.0 { (self, y) } else { (o, x) };
                if zero_side.hi > 0.0 {
                    out.include(inf);
                }
                if zero_side.lo < 0.0 {
                    out.include(-inf);
                }
            }
        }
        out
    }

    pub fn div(self, o: Interval) -> Interval {
        let nan = self.nan
            || o.nan
            || (self.contains_zero() && o.contains_zero())
            || (self.has_inf() && o.has_inf());
        if self.is_empty() || o.is_empty() {
            return Interval::nothing(nan);
        }
        if o.contains_zero() {
            // The zero may be -0 or +0, so either infinity is possible,
            // unless the dividend is 0: then every quotient is a zero.
            if self.lo == 0.0 && self.hi == 0.0 {
                return if o.lo == 0.0 && o.hi == 0.0 {
                    Interval::nothing(nan)
                } else {
                    Interval::point(0.0).with_nan(nan)
                };
            }
            return Interval::UNBOUNDED.with_nan(nan);
        }
        let mut out = Interval::nothing(nan);
        for x in [self.lo, self.hi] {
            for y in [o.lo, o.hi] {
                let q = x / y;
                if q.is_nan() {
                    // `inf / inf`: nearby quotients are 0 and an infinity.
                    out.include(0.0);
                    out.include(x.signum() * y.signum() * f64::INFINITY);
                } else {
                    out.include(q);
                }
            }
        }
        out
    }

    /// NaN-propagating minimum (`rewardc_ir::ops::min`).
    pub fn min(self, o: Interval) -> Interval {
        let nan = self.nan || o.nan;
        if self.is_empty() || o.is_empty() {
            return Interval::nothing(nan);
        }
        Interval {
            lo: self.lo.min(o.lo),
            hi: self.hi.min(o.hi),
            nan,
        }
    }

    /// NaN-propagating maximum (`rewardc_ir::ops::max`).
    pub fn max(self, o: Interval) -> Interval {
        let nan = self.nan || o.nan;
        if self.is_empty() || o.is_empty() {
            return Interval::nothing(nan);
        }
        Interval {
            lo: self.lo.max(o.lo),
            hi: self.hi.max(o.hi),
            nan,
        }
    }

    pub fn sqrt(self) -> Interval {
        let nan = self.nan || (!self.is_empty() && self.lo < 0.0);
        if self.is_empty() || self.hi < 0.0 {
            return Interval::nothing(nan);
        }
        Interval {
            lo: self.lo.max(0.0).sqrt(),
            hi: self.hi.sqrt(),
            nan,
        }
    }

    /// A monotone non-decreasing libm function `f`, its ends widened unless
    /// the input end is one where `f` is exact.
    fn monotone_libm(self, f: fn(f64) -> f64, exact_at: f64, floor: f64, ceil: f64) -> Interval {
        if self.is_empty() {
            return self;
        }
        if self.is_point() {
            // The backends compute exactly this value.
            return Interval::point(f(self.lo)).with_nan(self.nan);
        }
        let lo = if self.lo == exact_at {
            f(self.lo)
        } else {
            down(f(self.lo), LIBM_ULPS)
        };
        let hi = if self.hi == exact_at {
            f(self.hi)
        } else {
            up(f(self.hi), LIBM_ULPS)
        };
        Interval {
            lo: lo.max(floor),
            hi: hi.min(ceil),
            nan: self.nan,
        }
    }

    pub fn exp(self) -> Interval {
        self.monotone_libm(rewardc_ir::ops::exp, 0.0, 0.0, f64::INFINITY)
    }

    pub fn tanh(self) -> Interval {
        self.monotone_libm(rewardc_ir::ops::tanh, 0.0, -1.0, 1.0)
    }

    pub fn log(self) -> Interval {
        let nan = self.nan || (!self.is_empty() && self.lo < 0.0);
        if self.is_empty() || self.hi < 0.0 {
            return Interval::nothing(nan);
        }
        let r = Interval {
            lo: self.lo.max(0.0),
            hi: self.hi,
            nan: false,
        };
        r.monotone_libm(rewardc_ir::ops::log, 1.0, f64::NEG_INFINITY, f64::INFINITY)
            .with_nan(nan)
    }

    /// A monotone non-increasing libm function `f`: `-g(-x)` ordering by hand.
    fn decreasing_libm(self, f: fn(f64) -> f64) -> Interval {
        if self.is_empty() {
            return self;
        }
        if self.is_point() {
            return Interval::point(f(self.lo)).with_nan(self.nan);
        }
        Interval {
            lo: down(f(self.hi), LIBM_ULPS),
            hi: up(f(self.lo), LIBM_ULPS),
            nan: self.nan,
        }
    }

    /// The part of `self` in `[lo, hi]` (a libm function's domain); values
    /// outside it give NaN.
    fn domain(self, lo: f64, hi: f64) -> (Interval, bool) {
        let nan = self.nan || (!self.is_empty() && (self.lo < lo || self.hi > hi));
        let r = Interval {
            lo: self.lo.max(lo),
            hi: self.hi.min(hi),
            nan: false,
        };
        (r, nan)
    }

    /// A periodic function bounded by `bound` whose infinities give NaN
    /// (`sin`, `cos`, `tan`, `wrap_angle`).
    fn periodic(self, f: fn(f64) -> f64, bound: Interval) -> Interval {
        let nan = self.nan || self.has_inf();
        if !self.has_finite() {
            return Interval::nothing(nan);
        }
        if self.is_point() {
            return Interval::point(f(self.lo)).with_nan(nan);
        }
        bound.with_nan(nan)
    }

    /// The one-argument libm function `f` (see [`Libm`]); two-argument
    /// ones go through [`Interval::libm2`].
    pub fn libm(self, f: Libm) -> Interval {
        use std::f64::consts::PI;
        let eval = |x: f64| f.eval(x, 0.0);
        match f {
            Libm::Exp => self.exp(),
            Libm::Log => self.log(),
            Libm::Tanh => self.tanh(),
            Libm::Sin => self.periodic(f64::sin, Interval::new(-1.0, 1.0)),
            Libm::Cos => self.periodic(f64::cos, Interval::new(-1.0, 1.0)),
            Libm::Tan => self.periodic(f64::tan, Interval::UNBOUNDED),
            Libm::WrapAngle => self.periodic(rewardc_ir::ops::wrap_angle, Interval::new(-PI, PI)),
            Libm::Asin | Libm::Atanh => {
                let (r, nan) = self.domain(-1.0, 1.0);
                if r.is_empty() {
                    return Interval::nothing(nan);
                }
                let f = if f == Libm::Asin {
                    f64::asin
                } else {
                    f64::atanh
                };
                r.monotone_libm(f, 0.0, f64::NEG_INFINITY, f64::INFINITY)
                    .with_nan(nan)
            }
            Libm::Acos => {
                let (r, nan) = self.domain(-1.0, 1.0);
                if r.is_empty() {
                    return Interval::nothing(nan);
                }
                r.decreasing_libm(f64::acos).with_nan(nan)
            }
            Libm::Acosh => {
                let (r, nan) = self.domain(1.0, f64::INFINITY);
                if r.is_empty() {
                    return Interval::nothing(nan);
                }
                r.monotone_libm(f64::acosh, 1.0, 0.0, f64::INFINITY)
                    .with_nan(nan)
            }
            Libm::Atan => self.monotone_libm(f64::atan, 0.0, -PI, PI),
            Libm::Sinh => self.monotone_libm(f64::sinh, 0.0, f64::NEG_INFINITY, f64::INFINITY),
            Libm::Cosh => {
                if self.is_point() {
                    return Interval::point(eval(self.lo)).with_nan(self.nan);
                }
                let m = self.abs();
                if m.is_point() {
                    // [-a, a]: cosh is even, so its ends are cosh(a) and cosh(0).
                    return Interval::new(1.0, up(eval(m.hi), LIBM_ULPS)).with_nan(self.nan);
                }
                m.monotone_libm(f64::cosh, 0.0, 1.0, f64::INFINITY)
            }
            Libm::Pow | Libm::Atan2 => unreachable!("two-argument function: {f:?}"),
        }
    }

    /// The two-argument libm function `f(self, y)`.
    pub fn libm2(self, f: Libm, y: Interval) -> Interval {
        use std::f64::consts::PI;
        match f {
            Libm::Pow => self.pow(y),
            Libm::Atan2 => {
                let nan = self.nan || y.nan;
                if self.is_empty() || y.is_empty() {
                    return Interval::nothing(nan);
                }
                // The sign of a zero matters (`atan2(-0, -1)` is -pi,
                // `atan2(0, -1)` pi) and an interval does not know it.
                if self.is_point() && y.is_point() && self.lo != 0.0 && y.lo != 0.0 {
                    return Interval::point(self.lo.atan2(y.lo)).with_nan(nan);
                }
                Interval::new(down(-PI, LIBM_ULPS), up(PI, LIBM_ULPS)).with_nan(nan)
            }
            _ => self.libm(f),
        }
    }

    /// `1 if x > 0 else 0`, NaN giving 0.
    pub fn step(self) -> Interval {
        let one = !self.is_empty() && self.hi > 0.0;
        let zero = self.nan || (!self.is_empty() && self.lo <= 0.0);
        let mut out = Interval::EMPTY;
        if zero {
            out.include(0.0);
        }
        if one {
            out.include(1.0);
        }
        out
    }

    /// `x ^ y` as C's `pow` (`f64::powf`).
    pub fn pow(self, y: Interval) -> Interval {
        let x = self;
        let mut out = Interval::EMPTY;
        // pow(NaN, 0) = 1 and pow(1, NaN) = 1.
        if x.nan {
            out.nan = true;
            if y.contains_zero() {
                out.include(1.0);
            }
        }
        if y.nan {
            out.nan = true;
            if x.contains(1.0) {
                out.include(1.0);
            }
        }
        if x.is_empty() || y.is_empty() {
            return out;
        }
        if x.is_point() && y.is_point() {
            out.include(rewardc_ir::ops::pow(x.lo, y.lo));
            if x.lo == 0.0 {
                // Either zero: pow(-0, -1) = -inf but pow(+0, -1) = +inf.
                out.include(rewardc_ir::ops::pow(-x.lo, y.lo));
            }
            return out;
        }
        // Over a non-negative base, pow is monotone in each argument on each
        // side of x = 1 and y = 0, so its extremes lie among these corners.
        let corners = |xl: f64, xh: f64| -> Interval {
            // +0: the sign of a zero base is handled apart, below.
            let (xl, xh) = (xl + 0.0, xh + 0.0);
            let mut xs = vec![xl, xh];
            if xl < 1.0 && 1.0 < xh {
                xs.push(1.0);
            }
            let mut ys = vec![y.lo, y.hi];
            if y.lo < 0.0 && 0.0 < y.hi {
                ys.push(0.0);
            }
            let mut r = Interval::EMPTY;
            for &a in &xs {
                for &b in &ys {
                    r.include(rewardc_ir::ops::pow(a, b));
                }
            }
            r
        };
        let widen = |r: Interval| -> Interval {
            Interval {
                lo: if r.lo >= 0.0 {
                    down(r.lo, LIBM_ULPS).max(0.0)
                } else {
                    down(r.lo, LIBM_ULPS)
                },
                hi: up(r.hi, LIBM_ULPS),
                nan: r.nan,
            }
        };
        let y_point_int = y.is_point() && is_integer(y.lo);
        if x.hi >= 0.0 {
            let r = widen(corners(x.lo.max(0.0), x.hi));
            out = out.union(r);
            // pow(-0, y) is -inf for a negative odd integer y.
            if x.contains_zero()
                && (if y.is_point() {
                    y.lo < 0.0 && is_odd_integer(y.lo)
                } else {
                    y.lo < 0.0
                })
            {
                out.include(f64::NEG_INFINITY);
            }
        }
        if x.lo < 0.0 {
            // A negative base: |x|^y with a sign for integer y, NaN for a finite
            // base with a finite non-integer exponent.
            let m = widen(corners((-x.hi).max(0.0), -x.lo));
            if y_point_int {
                if is_odd_integer(y.lo) {
                    out = out.union(m.neg());
                } else {
                    out = out.union(m);
                }
            } else {
                out = out.union(Interval {
                    lo: -m.hi,
                    hi: m.hi,
                    nan: false,
                });
                let finite_base = x.hi > f64::NEG_INFINITY;
                // Any interval wider than a point holds finite non-integers.
                let fractional_exponent = !y.is_point() || (y.lo.is_finite() && !is_integer(y.lo));
                if finite_base && fractional_exponent {
                    out.nan = true;
                }
            }
        }
        out
    }

    /// `x < y`
    pub fn lt(self, o: Interval) -> BoolSet {
        let both = !self.is_empty() && !o.is_empty();
        BoolSet {
            can_be_true: both && self.lo < o.hi,
            can_be_false: self.nan || o.nan || (both && self.hi >= o.lo),
        }
    }

    /// `x <= y`
    pub fn le(self, o: Interval) -> BoolSet {
        let both = !self.is_empty() && !o.is_empty();
        BoolSet {
            can_be_true: both && self.lo <= o.hi,
            can_be_false: self.nan || o.nan || (both && self.hi > o.lo),
        }
    }

    /// `x == y`
    pub fn eq(self, o: Interval) -> BoolSet {
        let both = !self.is_empty() && !o.is_empty();
        let overlap = both && self.lo <= o.hi && o.lo <= self.hi;
        let always = both && self.is_point() && o.is_point() && self.lo == o.lo;
        BoolSet {
            can_be_true: overlap,
            can_be_false: self.nan || o.nan || (both && !always),
        }
    }

    /// `x != y`, ordered: false when either side is NaN.
    pub fn ne(self, o: Interval) -> BoolSet {
        let e = self.eq(o);
        let both = !self.is_empty() && !o.is_empty();
        let always_equal = both && self.is_point() && o.is_point() && self.lo == o.lo;
        BoolSet {
            can_be_true: both && !always_equal,
            can_be_false: e.can_be_true || self.nan || o.nan,
        }
    }
}

impl std::fmt::Display for Interval {
    /// `[lo, hi]` with short numbers, `NaN` alone or `[lo, hi] or NaN`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_empty() {
            return f.write_str(if self.nan { "NaN" } else { "nothing" });
        }
        if self.is_point() {
            write!(f, "{}", crate::fmt::num(self.lo))?;
        } else {
            write!(
                f,
                "[{}, {}]",
                crate::fmt::num(self.lo),
                crate::fmt::num(self.hi)
            )?;
        }
        if self.nan {
            f.write_str(" or NaN")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn i(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi)
    }

    const INF: f64 = f64::INFINITY;

    #[test]
    fn arithmetic_on_ends() {
        assert_eq!(i(1.0, 2.0).add(i(-1.0, 3.0)), i(0.0, 5.0));
        assert_eq!(i(1.0, 2.0).sub(i(-1.0, 3.0)), i(-2.0, 3.0));
        assert_eq!(i(-2.0, 3.0).mul(i(-1.0, 4.0)), i(-8.0, 12.0));
        assert_eq!(i(1.0, 2.0).div(i(4.0, 8.0)), i(0.125, 0.5));
        assert_eq!(i(-3.0, 2.0).abs(), i(0.0, 3.0));
    }

    #[test]
    fn nan_sources_are_flagged() {
        assert!(i(0.0, 1.0).mul(i(1.0, INF)).nan);
        assert!(i(-INF, 0.0).add(i(0.0, INF)).nan);
        assert!(i(-1.0, 1.0).sqrt().nan);
        assert!(!i(0.0, 1.0).sqrt().nan);
        assert!(i(-1.0, 1.0).log().nan);
        assert!(i(0.0, 1.0).div(i(0.0, 1.0)).nan);
        assert!(i(-2.0, -1.0).pow(Interval::point(0.5)).nan);
        assert!(!i(-2.0, -1.0).pow(Interval::point(2.0)).nan);
        assert!(!i(1.0, 2.0).add(i(3.0, 4.0)).nan);
    }

    #[test]
    fn zero_times_infinity_corner_keeps_both_limits() {
        let r = i(0.0, 1.0).mul(i(1.0, INF));
        assert_eq!((r.lo, r.hi), (0.0, INF));
    }

    #[test]
    fn pow_of_even_and_odd_integers() {
        let r = i(-3.0, 2.0).pow(Interval::point(2.0));
        assert!(r.lo <= 0.0 && r.hi >= 9.0 && r.hi < 9.001 && !r.nan);
        let r = i(-3.0, -2.0).pow(Interval::point(3.0));
        assert!(r.lo <= -27.0 && r.hi >= -8.0 && r.hi < -7.99);
    }

    #[test]
    fn comparisons_give_bool_sets() {
        assert_eq!(i(0.0, 1.0).lt(i(2.0, 3.0)), BoolSet::exactly(true));
        assert_eq!(i(0.0, 1.0).lt(Interval::point(0.05)), BoolSet::BOTH);
        assert_eq!(
            i(0.1, 1.0).lt(Interval::point(0.05)),
            BoolSet::exactly(false)
        );
        assert_eq!(
            Interval::point(1.0).eq(Interval::point(1.0)),
            BoolSet::exactly(true)
        );
        assert_eq!(i(0.0, 1.0).lt(i(2.0, 3.0).with_nan(true)), BoolSet::BOTH);
    }

    #[test]
    fn step_is_never_nan() {
        assert_eq!(Interval::NAN.step(), Interval::point(0.0));
        assert_eq!(i(0.5, 1.0).step(), Interval::point(1.0));
        assert_eq!(i(-1.0, 1.0).step(), i(0.0, 1.0));
    }

    #[test]
    fn next_up_and_down() {
        assert!(next_up(1.0) > 1.0 && next_down(1.0) < 1.0);
        assert!(next_up(0.0) > 0.0 && next_down(0.0) < 0.0);
        assert_eq!(next_up(INF), INF);
        assert_eq!(next_up(f64::MAX), INF);
    }
}
