//! The built-in functions and how each is typed and lowered.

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

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Builtin {
    Abs,
    Sqrt,
    Exp,
    Log,
    Tanh,
    Step,
    Min,
    Max,
    Clamp,
    Norm,
    Norm1,
    Dist,
    Dist1,
    Dot,
    Sum,
    Vec3,
}

pub const BUILTINS: &[(&str, Builtin, usize, Shape)] = &[
    ("abs", Builtin::Abs, 1, Shape::Componentwise),
    ("sqrt", Builtin::Sqrt, 1, Shape::Componentwise),
    ("exp", Builtin::Exp, 1, Shape::Componentwise),
    ("log", Builtin::Log, 1, Shape::Componentwise),
    ("tanh", Builtin::Tanh, 1, Shape::Componentwise),
    ("step", Builtin::Step, 1, Shape::Componentwise),
    ("min", Builtin::Min, 2, Shape::Componentwise),
    ("max", Builtin::Max, 2, Shape::Componentwise),
    ("clamp", Builtin::Clamp, 3, Shape::Componentwise),
    ("norm", Builtin::Norm, 1, Shape::Reduce),
    ("norm1", Builtin::Norm1, 1, Shape::Reduce),
    ("dist", Builtin::Dist, 2, Shape::Reduce),
    ("dist1", Builtin::Dist1, 2, Shape::Reduce),
    ("dot", Builtin::Dot, 2, Shape::Reduce),
    ("sum", Builtin::Sum, 1, Shape::Reduce),
    ("vec3", Builtin::Vec3, 3, Shape::Construct),
];

pub fn lookup(name: &str) -> Option<(Builtin, usize, Shape)> {
    BUILTINS
        .iter()
        .find(|b| b.0 == name)
        .map(|b| (b.1, b.2, b.3))
}

/// How a call is written, for messages: `clamp(x, lo, hi)`.
pub fn signature(b: Builtin) -> &'static str {
    match b {
        Builtin::Abs => "abs(x)",
        Builtin::Sqrt => "sqrt(x)",
        Builtin::Exp => "exp(x)",
        Builtin::Log => "log(x)",
        Builtin::Tanh => "tanh(x)",
        Builtin::Step => "step(x)",
        Builtin::Min => "min(a, b)",
        Builtin::Max => "max(a, b)",
        Builtin::Clamp => "clamp(x, lo, hi)",
        Builtin::Norm => "norm(v)",
        Builtin::Norm1 => "norm1(v)",
        Builtin::Dist => "dist(a, b)",
        Builtin::Dist1 => "dist1(a, b)",
        Builtin::Dot => "dot(a, b)",
        Builtin::Sum => "sum(v)",
        Builtin::Vec3 => "vec3(x, y, z)",
    }
}

/// What a built-in computes, in one line (editors show it on hover).
pub fn doc(b: Builtin) -> &'static str {
    match b {
        Builtin::Abs => "absolute value, per component",
        Builtin::Sqrt => "square root, per component (NaN below 0)",
        Builtin::Exp => "e raised to the argument, per component",
        Builtin::Log => "natural logarithm, per component (NaN below 0, -inf at 0)",
        Builtin::Tanh => "hyperbolic tangent, per component",
        Builtin::Step => "1 where the argument is > 0, else 0, per component",
        Builtin::Min => "the smaller of two values, per component (NaN if either is)",
        Builtin::Max => "the larger of two values, per component (NaN if either is)",
        Builtin::Clamp => "`x` limited to `[lo, hi]`, per component",
        Builtin::Norm => "Euclidean length of a vector",
        Builtin::Norm1 => "sum of the absolute values of a vector's components",
        Builtin::Dist => "Euclidean distance between two vectors: `norm(a - b)`",
        Builtin::Dist1 => "Manhattan distance between two vectors: `norm1(a - b)`",
        Builtin::Dot => "dot product of two vectors",
        Builtin::Sum => "sum of a vector's components",
        Builtin::Vec3 => "the vector of three scalars",
    }
}
