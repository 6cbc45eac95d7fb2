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

use rewardc_ir::{BinaryOp, UnaryOp};

/// How a built-in's arguments and result are typed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// Scalar or vec3 arguments, applied per component; the result is vec3
    /// when any argument is.
    Componentwise,
    /// Every argument vec3, a scalar result.
    Reduce,
    /// Three scalars to a vec3.
    Construct,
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
    /// `vec3(a, b, c)`
    MakeVec3,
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
    /// How many arguments it takes, read from its signature.
    pub fn arity(&self) -> usize {
        let params = &self.signature[self.name.len() + 1..self.signature.len() - 1];
        if params.trim().is_empty() {
            0
        } else {
            params.split(',').count()
        }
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
use Shape::{Componentwise as Each, Construct, Reduce};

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
        "L1 norm `(abs(v.x) + abs(v.y)) + abs(v.z)`",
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
        "`(a.x * b.x + a.y * b.y) + a.z * b.z`",
    ),
    f(
        "sum",
        "sum(v)",
        Reduce,
        L::Unary(UnaryOp::Sum),
        "`(v.x + v.y) + v.z`",
    ),
    f(
        "vec3",
        "vec3(x, y, z)",
        Construct,
        L::MakeVec3,
        "from three scalars",
    ),
];

pub fn lookup(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

/// The names of every built-in as a sentence: `abs, sqrt, ... sum and vec3`,
/// each name wrapped in `quote`.
pub fn names(quote: &str) -> String {
    let names: Vec<String> = BUILTINS
        .iter()
        .map(|b| format!("{quote}{}{quote}", b.name))
        .collect();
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
                BUILTINS[..i].iter().all(|o| o.name != b.name),
                "{} twice",
                b.name
            );
            let want = match b.lowering {
                L::Unary(_) => 1,
                L::Binary(_) | L::OfDifference(_) => 2,
                L::Clamp | L::MakeVec3 => 3,
            };
            assert_eq!(b.arity(), want, "{}", b.name);
            assert!(!b.doc.is_empty() && !b.doc.ends_with('.'), "{}", b.name);
        }
        assert_eq!(lookup("clamp").map(|b| b.arity()), Some(3));
        assert!(lookup("sigmoid").is_none());
    }
}
