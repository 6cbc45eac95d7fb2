//! Numbers and ranges as messages show them: short, and exact where short.

use crate::interval::Interval;

/// `x` with at most four significant digits (`11.05`, `0.6`, `1.208`,
/// `1.5e-7`), `inf`/`-inf`, and `0` for either zero.
pub fn num(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if !(1e-4..1e7).contains(&a) {
        let s = format!("{x:.3e}");
        // `1.500e-7` -> `1.5e-7`
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{e}", trim(m));
    }
    let digits = 4 - (a.log10().floor() as i32 + 1);
    let s = format!("{x:.*}", digits.max(0) as usize);
    let s = trim(&s);
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

fn trim(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// A ratio such as `11x` or `8.5x`.
pub fn ratio(r: f64) -> String {
    if r.is_infinite() {
        return "unboundedly".into();
    }
    let s = if r >= 10.0 {
        format!("{r:.0}")
    } else {
        format!("{r:.1}")
    };
    format!("{}x", trim(&s))
}

/// An interval for a message: `[-11.05, 0]`, `0.05`, `[0, 1] or NaN`.
pub fn range(i: &Interval) -> String {
    i.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers() {
        assert_eq!(num(11.05), "11.05");
        assert_eq!(num(0.6000000000000001), "0.6");
        assert_eq!(num(1.2083045973594573), "1.208");
        assert_eq!(num(-552.5), "-552.5");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(1.5e-7), "1.5e-7");
        assert_eq!(num(50.0), "50");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
        assert_eq!(ratio(11.05), "11x");
        assert_eq!(ratio(8.5), "8.5x");
        assert_eq!(ratio(7.000000001), "7x");
    }
}
