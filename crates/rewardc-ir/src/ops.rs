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

#[inline]
pub fn pow(a: f64, b: f64) -> f64 {
    a.powf(b)
}

#[inline]
pub fn exp(x: f64) -> f64 {
    x.exp()
}

#[inline]
pub fn log(x: f64) -> f64 {
    x.ln()
}

#[inline]
pub fn tanh(x: f64) -> f64 {
    x.tanh()
}

#[inline]
pub fn sum3(v: [f64; 3]) -> f64 {
    (v[0] + v[1]) + v[2]
}

#[inline]
pub fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]
}

#[inline]
pub fn norm3(v: [f64; 3]) -> f64 {
    dot3(v, v).sqrt()
}

#[inline]
pub fn norm1_3(v: [f64; 3]) -> f64 {
    (v[0].abs() + v[1].abs()) + v[2].abs()
}

/// Ordered comparisons: every comparison with NaN is false, `!=` included.
#[allow(
    clippy::double_comparisons,
    reason = "`a != b` is true for NaN; this is ordered not-equal"
)]
#[inline]
pub fn compare(op: crate::BinaryOp, a: f64, b: f64) -> bool {
    use crate::BinaryOp::*;
    match op {
        Lt => a < b,
        Le => a <= b,
        Gt => a > b,
        Ge => a >= b,
        Eq => a == b,
        Ne => a < b || a > b,
        _ => unreachable!("not a comparison: {op:?}"),
    }
}

/// Entry points for generated code: the same functions with the C ABI.
pub mod extern_c {
    pub extern "C" fn rewardc_pow(a: f64, b: f64) -> f64 {
        super::pow(a, b)
    }
    pub extern "C" fn rewardc_exp(x: f64) -> f64 {
        super::exp(x)
    }
    pub extern "C" fn rewardc_log(x: f64) -> f64 {
        super::log(x)
    }
    pub extern "C" fn rewardc_tanh(x: f64) -> f64 {
        super::tanh(x)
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
}
