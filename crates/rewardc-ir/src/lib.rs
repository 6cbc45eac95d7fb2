//! The typed IR of a reward program.
//!
//! A [`Program`] is plain serde data (JSON via `rewardc ir`, pickles in
//! Python). Expressions live in one arena of [`Node`]s in topological order
//! (every operand precedes its user), so a backend evaluates them front to
//! back. `let`s are names for nodes, not nodes themselves; spans are kept
//! out of the IR, in the checker's side table.
//!
//! Backends never take a `Program`: they take a [`ValidProgram`], which
//! only [`validate`] produces, together with the [`Layout`] (param slots,
//! live nodes) the backends need.

pub mod batch;
mod num;
pub mod ops;
mod validate;

pub use batch::{Batch, BatchError, Column, Evaluation, Outputs};
pub use validate::{validate, Layout, ValidProgram};

use serde::{Deserialize, Serialize};

/// The IR format version; bumped on any incompatible change.
pub const IR_VERSION: u32 = 1;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Type {
    Scalar,
    Bool,
    Vec3,
}

impl Type {
    /// How many f64 (or bool) lanes one value occupies.
    pub fn width(self) -> usize {
        match self {
            Type::Scalar | Type::Bool => 1,
            Type::Vec3 => 3,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Type::Scalar => "scalar",
            Type::Bool => "bool",
            Type::Vec3 => "vec3",
        }
    }
}

impl std::fmt::Display for Type {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A constant value. Non-finite numbers serialize as `"NaN"`, `"inf"`, `"-inf"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Value {
    Scalar(#[serde(with = "num::f64_json")] f64),
    Bool(bool),
    Vec3(#[serde(with = "num::vec3_json")] [f64; 3]),
}

impl Value {
    pub fn ty(&self) -> Type {
        match self {
            Value::Scalar(_) => Type::Scalar,
            Value::Bool(_) => Type::Bool,
            Value::Vec3(_) => Type::Vec3,
        }
    }

    /// The value as lanes of f64 (bool as 0.0 / 1.0), as stored in a params array.
    pub fn lanes(&self) -> Vec<f64> {
        match *self {
            Value::Scalar(x) => vec![x],
            Value::Bool(b) => vec![if b { 1.0 } else { 0.0 }],
            Value::Vec3(v) => v.to_vec(),
        }
    }

    /// Bitwise equality (NaN equals NaN of the same bits; -0 differs from 0).
    pub fn bit_eq(&self, other: &Value) -> bool {
        match (self, other) {
            (Value::Scalar(a), Value::Scalar(b)) => a.to_bits() == b.to_bits(),
            (Value::Bool(a), Value::Bool(b)) => a == b,
            (Value::Vec3(a), Value::Vec3(b)) => {
                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
            }
            _ => false,
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Scalar(x) => write!(f, "{x}"),
            Value::Bool(b) => write!(f, "{b}"),
            Value::Vec3([x, y, z]) => write!(f, "vec3({x}, {y}, {z})"),
        }
    }
}

/// Where a host finds an input's values for each transition.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Source {
    AchievedGoal,
    DesiredGoal,
    /// `observation[start:end]` of the (flat, or `"observation"` key of a dict) observation.
    Observation {
        start: usize,
        end: usize,
    },
    /// `action[start:end]`.
    Action {
        start: usize,
        end: usize,
    },
    /// `info.KEY`: the step's info dict. Not recomputable when HER relabels a goal.
    Info {
        key: String,
    },
}

impl Source {
    /// Whether this source lives in goal space (changes when HER relabels).
    pub fn is_goal(&self) -> bool {
        matches!(self, Source::AchievedGoal | Source::DesiredGoal)
    }
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Source::AchievedGoal => f.write_str("achieved_goal"),
            Source::DesiredGoal => f.write_str("desired_goal"),
            Source::Observation { start, end } => write!(f, "observation[{start}:{end}]"),
            Source::Action { start, end } => write!(f, "action[{start}:{end}]"),
            Source::Info { key } => write!(f, "info.{key}"),
        }
    }
}

/// A declared range `lo .. hi` (per component for vec3), both ends included.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    pub lo: Value,
    pub hi: Value,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Input {
    pub name: String,
    pub ty: Type,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<Range>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<Source>,
    /// Set on the previous-state copy of an input that a `shaping`
    /// potential reads: this column holds input `prev_of` one step earlier
    /// (named `prev.NAME`). Hosts fill it from the previous observation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prev_of: Option<u32>,
}

/// A runtime argument with a default. `value` is the node computing the
/// default from literals and earlier params, so that overriding one param
/// re-derives those defined from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub name: String,
    pub ty: Type,
    pub default: Value,
    pub value: NodeId,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Let {
    pub name: String,
    pub ty: Type,
    pub value: NodeId,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Term {
    pub name: String,
    pub value: NodeId,
    /// For a `shaping` term, the potential `PHI(next)`; the term's value is
    /// then `gamma * PHI(next) - PHI(prev)` by construction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub potential: Option<NodeId>,
}

/// An index into [`Program::nodes`].
pub type NodeId = u32;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnaryOp {
    /// `-x`, sign flip (scalar or componentwise).
    Neg,
    /// `not b`.
    Not,
    Abs,
    Sqrt,
    Exp,
    /// Natural logarithm.
    Log,
    Tanh,
    /// 1 if x > 0 else 0 (NaN gives 0).
    Step,
    /// L2 norm of a vec3: `sqrt((x*x + y*y) + z*z)`.
    Norm,
    /// L1 norm of a vec3: `(|x| + |y|) + |z|`.
    Norm1,
    /// `(x + y) + z`.
    Sum,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BinaryOp {
    Add,
    Sub,
    Mul,
    Div,
    /// `^`, scalar `powf`.
    Pow,
    /// NaN-propagating minimum (IEEE 754-2019 `minimum`: -0 < +0).
    Min,
    /// NaN-propagating maximum (IEEE 754-2019 `maximum`).
    Max,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    /// Ordered not-equal: false when either side is NaN.
    Ne,
    And,
    Or,
    /// `(ax*bx + ay*by) + az*bz`.
    Dot,
}

impl BinaryOp {
    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge | BinaryOp::Eq | BinaryOp::Ne
        )
    }

    /// Whether the op applies lane by lane with scalar broadcasting.
    pub fn is_arithmetic(self) -> bool {
        matches!(
            self,
            BinaryOp::Add
                | BinaryOp::Sub
                | BinaryOp::Mul
                | BinaryOp::Div
                | BinaryOp::Min
                | BinaryOp::Max
        )
    }
}

/// One operation. Operand types follow from [`Node::ty`] of the operands;
/// arithmetic ops and componentwise unary ops on a vec3 apply per lane, a
/// scalar operand of a vec3 op applying to every lane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Op {
    Const {
        value: Value,
    },
    Input {
        index: u32,
    },
    Param {
        index: u32,
    },
    Unary {
        op: UnaryOp,
        arg: NodeId,
    },
    Binary {
        op: BinaryOp,
        lhs: NodeId,
        rhs: NodeId,
    },
    /// `if cond then a else b`: both arms are evaluated (they have no effects).
    Select {
        cond: NodeId,
        then: NodeId,
        otherwise: NodeId,
    },
    /// `v.x` (0), `v.y` (1), `v.z` (2).
    Component {
        arg: NodeId,
        axis: u8,
    },
    MakeVec3 {
        x: NodeId,
        y: NodeId,
        z: NodeId,
    },
}

impl Op {
    /// The operand node ids, in order.
    pub fn operands(&self) -> Vec<NodeId> {
        match *self {
            Op::Const { .. } | Op::Input { .. } | Op::Param { .. } => vec![],
            Op::Unary { arg, .. } | Op::Component { arg, .. } => vec![arg],
            Op::Binary { lhs, rhs, .. } => vec![lhs, rhs],
            Op::Select {
                cond,
                then,
                otherwise,
            } => vec![cond, then, otherwise],
            Op::MakeVec3 { x, y, z } => vec![x, y, z],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    pub ty: Type,
    #[serde(flatten)]
    pub op: Op,
}

/// A whole reward program.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Program {
    pub version: u32,
    pub name: String,
    pub inputs: Vec<Input>,
    pub params: Vec<Param>,
    pub lets: Vec<Let>,
    #[serde(default)]
    pub success: Option<NodeId>,
    pub terms: Vec<Term>,
    pub nodes: Vec<Node>,
}

impl Program {
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("IR serializes")
    }

    pub fn from_json(text: &str) -> Result<Program, serde_json::Error> {
        serde_json::from_str(text)
    }

    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|i| i.name == name)
    }

    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }
}
