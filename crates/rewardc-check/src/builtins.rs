//! The registry of built-in functions: adding one is one entry here.
//!
//! Everything else reads the registry: the checker types and lowers a call
//! from its entry, the "did you mean" suggestions and the list in E0011
//! come from its names, editors show its signatures and doc lines
//! ([`crate::builtins()`]), and `tests/builtins.rs` checks that
//! `crates/rewardc-diagnostics/errors/E0011.md` and the table in `docs/language.md` list exactly
//! these functions with these signatures and doc lines.
//!
//! Interval rules belong to the IR operations a built-in lowers to (the
//! analysis works on IR), so a built-in made of existing operations needs
//! no rule of its own; one that needs a new operation adds that operation's
//! rule in `rewardc-analysis` beside its semantics in `rewardc_ir::ops`.

use rewardc_ir::{BinaryOp, MjpcNorm, UnaryOp};

/// How a built-in's arguments and result are typed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// Scalars and vectors of one width, applied per component (a scalar
    /// applying to every component); the result has that width.
    Componentwise,
    /// Vectors of one width (any), a scalar result.
    Reduce,
    /// Scalars and vectors laid end to end into one vector.
    Construct,
    /// A scalar or a vector to a bool.
    Predicate,
    /// Quaternions (`vec4`, MuJoCo's `(w, x, y, z)`) and 3-vectors, as the
    /// signature names them: `q`, `p` are vec4, `v` is vec3.
    Quaternion,
    /// `tolerance`: componentwise in `x`, `lo`, `hi`; the rest constant.
    Tolerance,
    /// A residual (scalar or vector) and scalar params, a scalar result.
    Norm,
}

/// The IR a call lowers to, its arguments being `a`, `b`, `c`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lowering {
    /// `op(a)`
    Unary(UnaryOp),
    /// `op(a, b)`
    Binary(BinaryOp),
    /// `op(a - b)`
    OfDifference(UnaryOp),
    /// `min(max(a, b), c)`
    Clamp,
    /// `vec(...)`: the arguments end to end (`vec3` of three scalars is `MakeVec3`).
    Concat,
    /// dm_control's `tolerance`.
    Tolerance,
    /// An mjpc norm: `Norm { norm, arg: a, params: [b, c] }`.
    Norm(MjpcNorm),
}

/// One built-in function.
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    pub name: &'static str,
    /// How a call is written, for messages and the reference: `clamp(x, lo, hi)`.
    pub signature: &'static str,
    pub shape: Shape,
    pub lowering: Lowering,
    /// What it computes, one line (the "meaning" column of the reference).
    pub doc: &'static str,
}

impl Builtin {
    /// The parameters as the signature lists them.
    pub fn params(&self) -> Vec<&'static str> {
        let open = self
            .signature
            .find('(')
            .expect("a signature has parentheses");
        let params = &self.signature[open + 1..self.signature.len() - 1];
        if params.trim().is_empty() {
            vec![]
        } else {
            params.split(',').map(str::trim).collect()
        }
    }

    /// How many arguments it takes at most, read from its signature
    /// (`usize::MAX` when it ends in `...`).
    pub fn arity(&self) -> usize {
        if self.signature.contains("...") {
            usize::MAX
        } else {
            self.params().len()
        }
    }

    /// How many arguments it needs: those without a default (`margin = 0`).
    pub fn required(&self) -> usize {
        self.params()
            .iter()
            .filter(|p| !p.contains('=') && **p != "...")
            .count()
    }

    pub fn accepts(&self, args: usize) -> bool {
        (self.required()..=self.arity()).contains(&args)
    }
}

const fn f(
    name: &'static str,
    signature: &'static str,
    shape: Shape,
    lowering: Lowering,
    doc: &'static str,
) -> Builtin {
    Builtin {
        name,
        signature,
        shape,
        lowering,
        doc,
    }
}

use Lowering as L;
use Shape::{Componentwise as Each, Construct, Norm, Predicate, Quaternion, Reduce, Tolerance};

/// Every built-in, in the order the reference lists them.
pub const BUILTINS: &[Builtin] = &[
    f(
        "abs",
        "abs(x)",
        Each,
        L::Unary(UnaryOp::Abs),
        "absolute value (`abs(-0)` is `+0`)",
    ),
    f(
        "sqrt",
        "sqrt(x)",
        Each,
        L::Unary(UnaryOp::Sqrt),
        "square root; `sqrt(-1)` is NaN, `sqrt(-0)` is `-0`",
    ),
    f(
        "exp",
        "exp(x)",
        Each,
        L::Unary(UnaryOp::Exp),
        "e^x; overflows to `inf`, `exp(-inf)` is 0",
    ),
    f(
        "log",
        "log(x)",
        Each,
        L::Unary(UnaryOp::Log),
        "natural logarithm; `log(0)` is `-inf`, `log(-1)` is NaN",
    ),
    f(
        "tanh",
        "tanh(x)",
        Each,
        L::Unary(UnaryOp::Tanh),
        "hyperbolic tangent; `tanh(±inf)` is ±1",
    ),
    f(
        "step",
        "step(x)",
        Each,
        L::Unary(UnaryOp::Step),
        "`1` if `x > 0`, else `0`; so `step(0)`, `step(-0)`, `step(NaN)` are 0",
    ),
    f(
        "min",
        "min(a, b)",
        Each,
        L::Binary(BinaryOp::Min),
        "the smaller; NaN if either is NaN; `-0` counts as below `+0`",
    ),
    f(
        "max",
        "max(a, b)",
        Each,
        L::Binary(BinaryOp::Max),
        "the larger; NaN if either is NaN; `+0` counts as above `-0`",
    ),
    f(
        "clamp",
        "clamp(x, lo, hi)",
        Each,
        L::Clamp,
        "exactly `min(max(x, lo), hi)`: `hi` when `lo > hi`, NaN if any argument is",
    ),
    f(
        "sin",
        "sin(x)",
        Each,
        L::Unary(UnaryOp::Sin),
        "sine (radians); `sin(±inf)` is NaN",
    ),
    f("cos", "cos(x)", Each, L::Unary(UnaryOp::Cos), "cosine (radians)"),
    f("tan", "tan(x)", Each, L::Unary(UnaryOp::Tan), "tangent (radians)"),
    f(
        "asin",
        "asin(x)",
        Each,
        L::Unary(UnaryOp::Asin),
        "arcsine in `[-pi/2, pi/2]`; NaN outside `[-1, 1]`",
    ),
    f(
        "acos",
        "acos(x)",
        Each,
        L::Unary(UnaryOp::Acos),
        "arccosine in `[0, pi]`; NaN outside `[-1, 1]`",
    ),
    f(
        "atan",
        "atan(x)",
        Each,
        L::Unary(UnaryOp::Atan),
        "arctangent in `[-pi/2, pi/2]`",
    ),
    f(
        "atan2",
        "atan2(y, x)",
        Each,
        L::Binary(BinaryOp::Atan2),
        "the angle of `(x, y)` in `[-pi, pi]`, as Rust's `f64::atan2`",
    ),
    f("sinh", "sinh(x)", Each, L::Unary(UnaryOp::Sinh), "hyperbolic sine"),
    f("cosh", "cosh(x)", Each, L::Unary(UnaryOp::Cosh), "hyperbolic cosine"),
    f(
        "wrap_angle",
        "wrap_angle(x)",
        Each,
        L::Unary(UnaryOp::WrapAngle),
        "`((x + pi) mod 2pi) - pi` with a floored modulo, in `[-pi, pi)` (Gymnasium's `angle_normalize`)",
    ),
    f(
        "norm",
        "norm(v)",
        Reduce,
        L::Unary(UnaryOp::Norm),
        "L2 norm `sqrt(dot(v, v))`",
    ),
    f(
        "norm1",
        "norm1(v)",
        Reduce,
        L::Unary(UnaryOp::Norm1),
        "L1 norm `(abs(v[0]) + abs(v[1])) + ...`",
    ),
    f(
        "dist",
        "dist(a, b)",
        Reduce,
        L::OfDifference(UnaryOp::Norm),
        "`norm(a - b)`",
    ),
    f(
        "dist1",
        "dist1(a, b)",
        Reduce,
        L::OfDifference(UnaryOp::Norm1),
        "`norm1(a - b)`",
    ),
    f(
        "dot",
        "dot(a, b)",
        Reduce,
        L::Binary(BinaryOp::Dot),
        "`(a[0] * b[0] + a[1] * b[1]) + ...`, two vectors of one width",
    ),
    f(
        "sum",
        "sum(v)",
        Reduce,
        L::Unary(UnaryOp::Sum),
        "`(v[0] + v[1]) + ...`",
    ),
    f(
        "max",
        "max(v)",
        Reduce,
        L::Unary(UnaryOp::MaxOf),
        "the largest component, `max(max(v[0], v[1]), ...)`",
    ),
    f(
        "min",
        "min(v)",
        Reduce,
        L::Unary(UnaryOp::MinOf),
        "the smallest component, `min(min(v[0], v[1]), ...)`",
    ),
    f(
        "mean",
        "mean(v)",
        Reduce,
        L::Unary(UnaryOp::Mean),
        "`sum(v) / N` for a `vecN`",
    ),
    f(
        "norm_inf",
        "norm_inf(v)",
        Reduce,
        L::Unary(UnaryOp::NormInf),
        "`max(abs(v))`",
    ),
    f(
        "finite",
        "finite(x)",
        Predicate,
        L::Unary(UnaryOp::Finite),
        "bool: every component of `x` is finite (not NaN or infinite)",
    ),
    f(
        "vec",
        "vec(x, ...)",
        Construct,
        L::Concat,
        "scalars and vectors end to end: `vec(1, 2)` is vec2, `vec(v3, 1)` vec4",
    ),
    f(
        "vecN",
        "vecN(x, ...)",
        Construct,
        L::Concat,
        "`vec(...)` whose width must be N: `vec4(1, 0, 0, 0)`, `vec3(x, y, z)`",
    ),
    f(
        "quat_mul",
        "quat_mul(p, q)",
        Quaternion,
        L::Binary(BinaryOp::QuatMul),
        "the Hamilton product of two vec4 quaternions `(w, x, y, z)`",
    ),
    f(
        "quat_conj",
        "quat_conj(q)",
        Quaternion,
        L::Unary(UnaryOp::QuatConj),
        "`(w, -x, -y, -z)`",
    ),
    f(
        "quat_rotate",
        "quat_rotate(q, v)",
        Quaternion,
        L::Binary(BinaryOp::QuatRotate),
        "the vec3 `v` rotated by the unit quaternion `q`",
    ),
    f(
        "quat_angle",
        "quat_angle(p, q)",
        Quaternion,
        L::Binary(BinaryOp::QuatAngle),
        "the angle in `[0, pi]` of the rotation from `p` to `q`, the same for `q` and `-q`",
    ),
    f(
        "tolerance",
        "tolerance(x, lo, hi, margin = 0, sigmoid = gaussian, value_at_margin = 0.1)",
        Tolerance,
        L::Tolerance,
        "dm_control's `rewards.tolerance`: 1 in `[lo, hi]`, a sigmoid of the distance outside",
    ),
    f(
        "norm_quadratic",
        "norm_quadratic(r)",
        Norm,
        L::Norm(MjpcNorm::Quadratic),
        "mjpc `kQuadratic`: `0.5 * sum(r * r)`",
    ),
    f(
        "norm_l22",
        "norm_l22(r, p, q)",
        Norm,
        L::Norm(MjpcNorm::L22),
        "mjpc `kL22`: `(c^(q/2) + p^q)^(1/q) - p`, `c = sum(r * r)`",
    ),
    f(
        "norm_l2",
        "norm_l2(r, p)",
        Norm,
        L::Norm(MjpcNorm::L2),
        "mjpc `kL2`: `sqrt(sum(r * r) + p * p) - p`",
    ),
    f(
        "norm_cosh",
        "norm_cosh(r, p)",
        Norm,
        L::Norm(MjpcNorm::Cosh),
        "mjpc `kCosh`: `sum(p * p * (cosh(r / p) - 1))`",
    ),
    f(
        "norm_power",
        "norm_power(r, p)",
        Norm,
        L::Norm(MjpcNorm::Power),
        "mjpc `kPowerLoss`: `sum(abs(r) ^ p)`",
    ),
    f(
        "norm_smooth_abs",
        "norm_smooth_abs(r, p)",
        Norm,
        L::Norm(MjpcNorm::SmoothAbs),
        "mjpc `kSmoothAbsLoss`: `sum(sqrt(r * r + p * p) - p)`",
    ),
    f(
        "norm_smooth_abs2",
        "norm_smooth_abs2(r, p, q)",
        Norm,
        L::Norm(MjpcNorm::SmoothAbs2),
        "mjpc `kSmoothAbs2Loss`: `sum((abs(r)^q + p^q)^(1/q) - p)`",
    ),
    f(
        "norm_rectify",
        "norm_rectify(r, p)",
        Norm,
        L::Norm(MjpcNorm::Rectify),
        "mjpc `kRectifyLoss` as its code computes it: per component `r / p` when `r / p >= 4`, else `log(1 + exp(r / p))`; `max(r, 0)` when `p <= 0`",
    ),
];

/// The entries named `name` (two for `min` and `max`), with the width a
/// `vecN` name asks for; `vecN` stands for every `vec` + width.
pub fn lookup(name: &str) -> (Vec<&'static Builtin>, Option<usize>) {
    let exact: Vec<&'static Builtin> = BUILTINS.iter().filter(|b| b.name == name).collect();
    if !exact.is_empty() {
        return (exact, None);
    }
    match name.strip_prefix("vec").map(str::parse::<usize>) {
        Some(Ok(n)) if !name[3..].starts_with('0') => (
            BUILTINS.iter().filter(|b| b.name == "vecN").collect(),
            Some(n),
        ),
        _ => (vec![], None),
    }
}

/// The names of every built-in as a sentence: `abs, sqrt, ... sum and vec3`,
/// each name wrapped in `quote`.
pub fn names(quote: &str) -> String {
    let mut names: Vec<String> = Vec::new();
    for b in BUILTINS {
        let name = format!("{quote}{}{quote}", b.name);
        if !names.contains(&name) {
            names.push(name);
        }
    }
    match names.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_are_consistent() {
        for (i, b) in BUILTINS.iter().enumerate() {
            assert!(
                b.signature.starts_with(&format!("{}(", b.name)),
                "{}",
                b.name
            );
            assert!(
                BUILTINS[..i]
                    .iter()
                    .all(|o| o.name != b.name || o.arity() != b.arity()),
                "{} twice",
                b.name
            );
            let want = match b.lowering {
                L::Unary(_) => 1,
                L::Binary(_) | L::OfDifference(_) => 2,
                L::Clamp => 3,
                L::Concat => usize::MAX,
                L::Tolerance => 6,
                L::Norm(n) => 1 + n.param_count(),
            };
            assert_eq!(b.arity(), want, "{}", b.name);
            assert!(!b.doc.is_empty() && !b.doc.ends_with('.'), "{}", b.name);
        }
        assert_eq!(lookup("clamp").0[0].arity(), 3);
        assert!(lookup("sigmoid").0.is_empty());
        assert_eq!(lookup("vec78").1, Some(78));
        assert_eq!(lookup("tolerance").0[0].required(), 3);
    }
}
