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
pub mod eval;
mod num;
pub mod ops;
pub mod table;
mod validate;

pub use batch::{Batch, BatchError, Column, ColumnMut, Evaluation, Outputs, StateColumn};
pub use validate::{validate, Layout, ValidProgram};

use ops::{Libm, OneLane};
use serde::{Deserialize, Serialize};
use table::{BinaryHow, BinaryKind, Spelling, Target, UnaryHow, UnaryKind};

/// The IR format version; bumped on any incompatible change.
pub const IR_VERSION: u32 = 1;

/// The widest vector a program may hold.
pub const MAX_WIDTH: usize = 1024;

/// A value's type. `Vec(n)` is a vector of `n` f64 lanes, `1 <= n <=`
/// [`MAX_WIDTH`] (checked by [`validate`]); `vec3` is `Vec(3)`. Serialized
/// as `"scalar"`, `"bool"`, `"vec3"`, `"vec78"`, ...
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Type {
    Scalar,
    Bool,
    Vec(u16),
}

impl Type {
    pub const VEC3: Type = Type::Vec(3);
    pub const VEC4: Type = Type::Vec(4);

    /// How many f64 (or bool) lanes one value occupies.
    pub fn width(self) -> usize {
        match self {
            Type::Scalar | Type::Bool => 1,
            Type::Vec(n) => n as usize,
        }
    }

    /// `vecN`, or `None` when `n` is not a valid width.
    pub fn vec(n: usize) -> Option<Type> {
        (1..=MAX_WIDTH).contains(&n).then_some(Type::Vec(n as u16))
    }

    pub fn is_vec(self) -> bool {
        matches!(self, Type::Vec(_))
    }

    /// Scalar or vector: a type arithmetic applies to.
    pub fn is_numeric(self) -> bool {
        !matches!(self, Type::Bool)
    }

    pub fn name(self) -> String {
        self.to_string()
    }

    /// The type's name as written in a program, parsed back.
    pub fn parse(text: &str) -> Option<Type> {
        match text {
            "scalar" => Some(Type::Scalar),
            "bool" => Some(Type::Bool),
            _ => {
                let digits = text.strip_prefix("vec")?;
                if digits.is_empty()
                    || !digits.bytes().all(|b| b.is_ascii_digit())
                    || digits.starts_with('0')
                {
                    return None;
                }
                digits.parse::<u16>().ok().map(Type::Vec)
            }
        }
    }
}

impl std::fmt::Display for Type {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Type::Scalar => f.write_str("scalar"),
            Type::Bool => f.write_str("bool"),
            Type::Vec(n) => write!(f, "vec{n}"),
        }
    }
}

impl Serialize for Type {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Type {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Type, D::Error> {
        let text = String::deserialize(d)?;
        Type::parse(&text).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown type {text:?} (expected \"scalar\", \"bool\" or \"vecN\")"
            ))
        })
    }
}

/// A constant value. Non-finite numbers serialize as `"NaN"`, `"inf"`,
/// `"-inf"`; a vector as `{"vecN": [...]}` (so a vec3 reads as it always has).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Scalar(f64),
    Bool(bool),
    Vec(Vec<f64>),
}

impl Value {
    pub fn ty(&self) -> Type {
        match self {
            Value::Scalar(_) => Type::Scalar,
            Value::Bool(_) => Type::Bool,
            Value::Vec(v) => Type::Vec(u16::try_from(v.len()).unwrap_or(u16::MAX)),
        }
    }

    /// The value as lanes of f64 (bool as 0.0 / 1.0), as stored in a params array.
    pub fn lanes(&self) -> Vec<f64> {
        match self {
            Value::Scalar(x) => vec![*x],
            Value::Bool(b) => vec![if *b { 1.0 } else { 0.0 }],
            Value::Vec(v) => v.clone(),
        }
    }

    /// The value of type `ty` whose lanes are `lanes` (bool: non-zero is
    /// true, NaN included), or `None` if the count does not fit.
    pub fn from_lanes(ty: Type, lanes: &[f64]) -> Option<Value> {
        if lanes.len() != ty.width() {
            return None;
        }
        Some(match ty {
            Type::Scalar => Value::Scalar(lanes[0]),
            #[allow(clippy::float_cmp, reason = "a bool lane is true when it is not zero")]
            Type::Bool => Value::Bool(lanes[0] != 0.0),
            Type::Vec(_) => Value::Vec(lanes.to_vec()),
        })
    }

    /// Bitwise equality (NaN equals NaN of the same bits; -0 differs from 0).
    pub fn bit_eq(&self, other: &Value) -> bool {
        match (self, other) {
            (Value::Scalar(a), Value::Scalar(b)) => a.to_bits() == b.to_bits(),
            (Value::Bool(a), Value::Bool(b)) => a == b,
            (Value::Vec(a), Value::Vec(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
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
            Value::Vec(v) => {
                write!(f, "vec{}(", v.len())?;
                for (i, x) in v.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{x}")?;
                }
                f.write_str(")")
            }
        }
    }
}

impl Serialize for Value {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(1))?;
        match self {
            Value::Scalar(x) => map.serialize_entry("scalar", &num::Json(*x))?,
            Value::Bool(b) => map.serialize_entry("bool", b)?,
            Value::Vec(v) => {
                let lanes: Vec<num::Json> = v.iter().copied().map(num::Json).collect();
                map.serialize_entry(&format!("vec{}", v.len()), &lanes)?
            }
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Value {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Value, D::Error> {
        use serde::de::Error;
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Payload {
            Bool(bool),
            One(num::Json),
            Many(Vec<num::Json>),
        }
        let map = std::collections::BTreeMap::<String, Payload>::deserialize(d)?;
        let mut entries = map.into_iter();
        let (Some((key, payload)), None) = (entries.next(), entries.next()) else {
            return Err(D::Error::custom(
                "a value is one of {\"scalar\": x}, {\"bool\": b}, {\"vecN\": [...]}",
            ));
        };
        match (Type::parse(&key), payload) {
            (Some(Type::Scalar), Payload::One(x)) => Ok(Value::Scalar(x.0)),
            (Some(Type::Bool), Payload::Bool(b)) => Ok(Value::Bool(b)),
            (Some(Type::Vec(n)), Payload::Many(v)) if v.len() == n as usize => {
                Ok(Value::Vec(v.into_iter().map(|x| x.0).collect()))
            }
            (Some(Type::Vec(n)), Payload::Many(v)) => Err(D::Error::custom(format!(
                "a vec{n} value has {n} numbers, not {}",
                v.len()
            ))),
            _ => Err(D::Error::custom(format!("malformed {key:?} value"))),
        }
    }
}

/// Where a host finds an input's values for each transition.
///
/// `prev` marks a source read from the observation *before* the step
/// (`prev.observation[A:B]`, `prev.achieved_goal`), as hosts already read
/// the previous-state copies of a `shaping` potential's inputs, or the
/// action of the step before (`prev.action[A:B]`, which a host keeps per
/// environment and sets to the input's `init` at an episode's start). The
/// desired goal is the same before and after a step, and a transition holds
/// one info. It is left out of the JSON when false, so IR written before it
/// existed loads unchanged.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Source {
    /// `achieved_goal`, or `prev.achieved_goal` when `prev`.
    AchievedGoal {
        #[serde(default, skip_serializing_if = "is_false")]
        prev: bool,
    },
    DesiredGoal,
    /// `observation[start:end]` of the (flat, or `"observation"` key of a
    /// dict) observation; of the observation before the step when `prev`.
    Observation {
        start: usize,
        end: usize,
        #[serde(default, skip_serializing_if = "is_false")]
        prev: bool,
    },
    /// `action[start:end]`, or of the step before when `prev`.
    Action {
        start: usize,
        end: usize,
        #[serde(default, skip_serializing_if = "is_false")]
        prev: bool,
    },
    /// The value before the step of the state declared with the input's
    /// name ([`Program::states`]): the host keeps it per environment, sets
    /// it to the state's `init` at an episode's start and to the kernel's
    /// new value after each step.
    State,
    /// What the host knows of the episode (see [`EpisodeField`]).
    Episode {
        field: EpisodeField,
    },
    /// `info.KEY`: the step's info dict. Not recomputable when HER relabels a goal.
    Info {
        key: String,
    },
    /// MuJoCo state after the step, read from the simulator's `data` by the
    /// name of a model element (`qpos.hinge`, `sensor.torso_velocity`,
    /// `xmat.pole`) or by address (`qpos[0:2]`). Names are resolved against
    /// the model when a reward is bound to an env, which also checks the
    /// element's width against the input's declared type.
    Mujoco {
        field: MjField,
        #[serde(flatten)]
        at: MjAt,
    },
}

/// What a [`Source::Episode`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeField {
    /// The transition's index in its episode: 0 for the first (scalar).
    Step,
    /// Whether the episode ends at this transition in a terminal state, as
    /// Gymnasium's `terminated` (bool).
    Terminated,
    /// Whether the episode is cut at this transition, as Gymnasium's `truncated` (bool).
    Truncated,
}

impl EpisodeField {
    pub const ALL: [EpisodeField; 3] = [
        EpisodeField::Step,
        EpisodeField::Terminated,
        EpisodeField::Truncated,
    ];

    /// The name written after `episode.`.
    pub fn name(self) -> &'static str {
        match self {
            EpisodeField::Step => "step",
            EpisodeField::Terminated => "terminated",
            EpisodeField::Truncated => "truncated",
        }
    }

    pub fn from_name(name: &str) -> Option<EpisodeField> {
        EpisodeField::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The type of the value it reads.
    pub fn ty(self) -> Type {
        match self {
            EpisodeField::Step => Type::Scalar,
            EpisodeField::Terminated | EpisodeField::Truncated => Type::Bool,
        }
    }
}

/// The `mjData` array a [`Source::Mujoco`] reads, and how its rows are named.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MjField {
    /// Joint positions, by joint name (its `jnt_qposadr` and width) or address.
    Qpos,
    /// Joint velocities, by joint name (its `jnt_dofadr` and width) or address.
    Qvel,
    /// Actuator controls, by actuator name or address.
    Ctrl,
    /// Sensor readings (`sensordata`), by sensor name (`sensor_adr`, `sensor_dim`) or address.
    Sensor,
    /// A body's position in the world frame (vec3).
    Xpos,
    /// A body's orientation as a unit quaternion `(w, x, y, z)` (vec4).
    Xquat,
    /// A body's orientation matrix, row-major (vec9).
    Xmat,
    /// A body's centre of mass in the world frame (vec3).
    Xipos,
    /// A body's subtree centre of mass (vec3).
    SubtreeCom,
    /// A site's position (vec3).
    SiteXpos,
    /// A site's orientation matrix, row-major (vec9).
    SiteXmat,
    /// A geom's position (vec3).
    GeomXpos,
    /// A geom's orientation matrix, row-major (vec9).
    GeomXmat,
}

impl MjField {
    /// Every field, in the order the docs list them.
    pub const ALL: [MjField; 13] = [
        MjField::Qpos,
        MjField::Qvel,
        MjField::Ctrl,
        MjField::Sensor,
        MjField::Xpos,
        MjField::Xquat,
        MjField::Xmat,
        MjField::Xipos,
        MjField::SubtreeCom,
        MjField::SiteXpos,
        MjField::SiteXmat,
        MjField::GeomXpos,
        MjField::GeomXmat,
    ];

    /// The name written in a `from` clause (and in the IR's JSON).
    pub fn name(self) -> &'static str {
        match self {
            MjField::Qpos => "qpos",
            MjField::Qvel => "qvel",
            MjField::Ctrl => "ctrl",
            MjField::Sensor => "sensor",
            MjField::Xpos => "xpos",
            MjField::Xquat => "xquat",
            MjField::Xmat => "xmat",
            MjField::Xipos => "xipos",
            MjField::SubtreeCom => "subtree_com",
            MjField::SiteXpos => "site_xpos",
            MjField::SiteXmat => "site_xmat",
            MjField::GeomXpos => "geom_xpos",
            MjField::GeomXmat => "geom_xmat",
        }
    }

    /// The field named `name` in a `from` clause.
    pub fn from_name(name: &str) -> Option<MjField> {
        MjField::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The width of one named element, when the field alone fixes it (a
    /// body, site or geom row, an actuator); `None` where it depends on
    /// the model (a joint's type, a sensor's dimension).
    pub fn element_width(self) -> Option<usize> {
        match self {
            MjField::Qpos | MjField::Qvel | MjField::Sensor => None,
            MjField::Ctrl => Some(1),
            MjField::Xpos
            | MjField::Xipos
            | MjField::SubtreeCom
            | MjField::SiteXpos
            | MjField::GeomXpos => Some(3),
            MjField::Xquat => Some(4),
            MjField::Xmat | MjField::SiteXmat | MjField::GeomXmat => Some(9),
        }
    }

    /// Whether `field[A:B]` reads a flat address range (the one-dimensional
    /// arrays); the per-element arrays are read by name only.
    pub fn takes_slice(self) -> bool {
        matches!(
            self,
            MjField::Qpos | MjField::Qvel | MjField::Ctrl | MjField::Sensor
        )
    }
}

/// Which part of an [`MjField`] a source reads.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MjAt {
    /// The element of the model with this name.
    Name { name: String },
    /// The flat addresses `start..end`.
    Slice { start: usize, end: usize },
}

fn is_false(b: &bool) -> bool {
    !*b
}

impl Source {
    /// `achieved_goal` (read after the step).
    pub const ACHIEVED_GOAL: Source = Source::AchievedGoal { prev: false };

    /// Whether this source lives in goal space (changes when HER relabels).
    pub fn is_goal(&self) -> bool {
        matches!(self, Source::AchievedGoal { .. } | Source::DesiredGoal)
    }

    /// Whether the host reads it from the observation before the step.
    pub fn is_prev(&self) -> bool {
        matches!(
            self,
            Source::AchievedGoal { prev: true }
                | Source::Observation { prev: true, .. }
                | Source::Action { prev: true, .. }
        )
    }
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_prev() {
            f.write_str("prev.")?;
        }
        match self {
            Source::AchievedGoal { .. } => f.write_str("achieved_goal"),
            Source::DesiredGoal => f.write_str("desired_goal"),
            Source::Observation { start, end, .. } => write!(f, "observation[{start}:{end}]"),
            Source::Action { start, end, .. } => write!(f, "action[{start}:{end}]"),
            Source::State => f.write_str("state"),
            Source::Episode { field } => write!(f, "episode.{}", field.name()),
            Source::Info { key } => write!(f, "info.{key}"),
            Source::Mujoco { field, at } => match at {
                MjAt::Name { name } => write!(f, "{}.{name}", field.name()),
                MjAt::Slice { start, end } => write!(f, "{}[{start}:{end}]", field.name()),
            },
        }
    }
}

/// A declared range `lo .. hi`, both ends included: per component for a
/// vector, whose bounds are either vectors of its width or scalars (the
/// same bound for every component).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// For an input from `prev.action[A:B]`: the node (constants and params
    /// only) of its value before an episode's first step; zeros when `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<NodeId>,
}

/// A value that persists across the steps of an episode: `state NAME: TYPE
/// init EXPR next EXPR`. Its value before the step is input `slot` (whose
/// source is [`Source::State`] and whose name is the state's); the kernel
/// returns its value after the step, node `next`, beside the terms. `init`
/// (constants and params only) is its value at an episode's start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub name: String,
    pub ty: Type,
    pub init: NodeId,
    pub next: NodeId,
    pub slot: u32,
}

/// A reward machine as declared, kept for analysis: it has already been
/// lowered to `state` (the index of the scalar state holding the stage's
/// index, 0 at an episode's start), whose `next` takes the first edge in
/// file order whose guard holds, and to `term`, the index of the term
/// (named like the machine) that pays the stage's and the taken edge's rewards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    pub name: String,
    pub state: u32,
    pub term: u32,
    pub stages: Vec<Stage>,
    pub edges: Vec<Edge>,
}

/// A stage of a [`Machine`]; `pays` (scalar) is paid on each step the
/// machine is in it before the step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pays: Option<NodeId>,
}

/// An edge `from -> to when guard [pays pays]` of a [`Machine`] (stage
/// indices; `guard` is bool, `pays` scalar, both over the transition).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    pub from: u32,
    pub to: u32,
    pub guard: NodeId,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pays: Option<NodeId>,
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

/// The target spellings of a function of the target library: `jnp.NAME`,
/// `torch.NAME`, `np.NAME` with the same name in all three.
macro_rules! lib_fn {
    ($name:literal, $args:literal) => {
        table::Spelling {
            jax: concat!("jnp.", $name, "(", $args, ")"),
            torch: concat!("torch.", $name, "(", $args, ")"),
            numpy: concat!("np.", $name, "(", $args, ")"),
        }
    };
}

crate::op_table! {
    /// One-operand operations. Componentwise ones keep the operand's type
    /// (scalar or any vector); reductions take a vector and give a scalar.
    /// Each is one row: its kind, its evaluation (defined in [`ops`]) and
    /// its spelling in each emit target.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
    #[serde(rename_all = "snake_case")]
    pub enum UnaryOp: UnaryKind => UnaryHow {
        /// `-x`, sign flip (scalar or componentwise).
        Neg {
            kind: UnaryKind::Componentwise,
            how: UnaryHow::Lane { eval: |x| -x, py: Spelling::same("-{x}") },
        },
        /// `not b`.
        Not {
            kind: UnaryKind::Other,
            how: UnaryHow::Logic { eval: |b| !b, py: Spelling::same("~{x}") },
        },
        Abs {
            kind: UnaryKind::Componentwise,
            how: UnaryHow::Lane { eval: f64::abs, py: lib_fn!("abs", "{x}") },
        },
        Sqrt {
            kind: UnaryKind::Componentwise,
            how: UnaryHow::Lane { eval: f64::sqrt, py: lib_fn!("sqrt", "{x}") },
        },
        Exp { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Exp) },
        /// Natural logarithm.
        Log { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Log) },
        Tanh { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Tanh) },
        /// 1 if x > 0 else 0 (NaN gives 0).
        Step {
            kind: UnaryKind::Componentwise,
            how: UnaryHow::Lane {
                eval: ops::step,
                py: Spelling {
                    jax: "({x} > 0).astype({x}.dtype)",
                    torch: "({x} > 0).to({x}.dtype)",
                    numpy: "({x} > 0).astype({x}.dtype)",
                },
            },
        },
        Sin { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Sin) },
        Cos { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Cos) },
        Tan { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Tan) },
        Asin { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Asin) },
        Acos { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Acos) },
        Atan { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Atan) },
        Sinh { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Sinh) },
        Cosh { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::Cosh) },
        /// `((x + pi) mod 2pi) - pi` with a floored modulo ([`ops::wrap_angle`]).
        WrapAngle { kind: UnaryKind::Componentwise, how: UnaryHow::Libm(Libm::WrapAngle) },
        /// L2 norm: `sqrt(dot(v, v))`.
        Norm {
            kind: UnaryKind::Reduction,
            how: UnaryHow::Reduce {
                eval: |v| ops::norm(&mut OneLane, v),
                py: Spelling::same("_norm({x})"),
            },
        },
        /// L1 norm: the sum of `|v_i|`, left to right.
        Norm1 {
            kind: UnaryKind::Reduction,
            how: UnaryHow::Reduce {
                eval: |v| ops::norm1(&mut OneLane, v),
                py: Spelling::same("_norm1({x})"),
            },
        },
        /// `((v0 + v1) + v2) + ...`, left to right.
        Sum {
            kind: UnaryKind::Reduction,
            how: UnaryHow::Reduce {
                eval: |v| ops::sum(&mut OneLane, v),
                py: Spelling::same("_sum({x})"),
            },
        },
        /// The largest component (NaN-propagating [`ops::max`], left to right).
        MaxOf {
            kind: UnaryKind::Reduction,
            how: UnaryHow::Reduce {
                eval: |v| ops::max_of(&mut OneLane, v),
                py: Spelling::same("_max_of({x})"),
            },
        },
        /// The smallest component (NaN-propagating [`ops::min`], left to right).
        MinOf {
            kind: UnaryKind::Reduction,
            how: UnaryHow::Reduce {
                eval: |v| ops::min_of(&mut OneLane, v),
                py: Spelling::same("_min_of({x})"),
            },
        },
        /// `sum(v) / N`.
        Mean {
            kind: UnaryKind::Reduction,
            how: UnaryHow::Reduce {
                eval: |v| ops::mean(&mut OneLane, v),
                py: Spelling::same("_mean({x})"),
            },
        },
        /// `max_of(abs(v))`.
        NormInf {
            kind: UnaryKind::Reduction,
            how: UnaryHow::Reduce {
                eval: |v| ops::norm_inf(&mut OneLane, v),
                py: Spelling::same("_norm_inf({x})"),
            },
        },
        /// Bool: every component of a scalar or vector is finite.
        Finite {
            kind: UnaryKind::Other,
            how: UnaryHow::Map {
                eval: |v, out| out[0] = eval::lane_of(ops::finite(&mut OneLane, v)),
                py: Spelling::same("_finite({x})"),
            },
        },
        /// Quaternion conjugate `(w, -x, -y, -z)` of a vec4.
        QuatConj {
            kind: UnaryKind::Other,
            how: UnaryHow::Map {
                eval: |q, out| out.copy_from_slice(&ops::quat_conj(&mut OneLane, q)),
                py: Spelling::same("_quat_conj({x})"),
            },
        },
    }
}

/// The rows of `$Enum::ALL` for which `$Enum::$pred` holds, in table
/// order, as a constant array.
macro_rules! rows_where {
    ($Enum:ident :: $pred:ident) => {{
        const fn count() -> usize {
            let (mut n, mut i) = (0, 0);
            while i < $Enum::ALL.len() {
                if $Enum::ALL[i].$pred() {
                    n += 1;
                }
                i += 1;
            }
            n
        }
        const ROWS: [$Enum; count()] = {
            let mut out = [$Enum::ALL[0]; count()];
            let (mut n, mut i) = (0, 0);
            while i < $Enum::ALL.len() {
                if $Enum::ALL[i].$pred() {
                    out[n] = $Enum::ALL[i];
                    n += 1;
                }
                i += 1;
            }
            out
        };
        ROWS
    }};
}

impl UnaryOp {
    /// Every unary operation on numbers that keeps its operand's type (the
    /// componentwise rows), in table order: the op list the generators and
    /// property tests draw from.
    pub const NUMERIC: &'static [UnaryOp] = &rows_where!(UnaryOp::is_componentwise);

    /// Every reduction (vector to scalar), in table order.
    pub const REDUCTIONS: &'static [UnaryOp] = &rows_where!(UnaryOp::is_reduction);

    /// Whether the op maps each lane on its own (result type = operand type).
    pub const fn is_componentwise(self) -> bool {
        matches!(self.kind(), UnaryKind::Componentwise)
    }

    /// Whether the op takes a vector to a scalar.
    pub const fn is_reduction(self) -> bool {
        matches!(self.kind(), UnaryKind::Reduction)
    }

    /// The libm function it calls on each lane, if it is one of those.
    pub const fn libm(self) -> Option<Libm> {
        match self.how() {
            UnaryHow::Libm(f) => Some(f),
            _ => None,
        }
    }

    /// The operand's lanes to the result's lanes, as the interpreter
    /// computes them (bools as 1.0 / 0.0).
    pub fn eval(self, a: &[f64], out: &mut [f64]) {
        match self.how() {
            UnaryHow::Lane { eval, .. } => {
                for (o, &x) in out.iter_mut().zip(a) {
                    *o = eval(x);
                }
            }
            UnaryHow::Libm(f) => {
                for (o, &x) in out.iter_mut().zip(a) {
                    *o = f.eval(x, 0.0);
                }
            }
            UnaryHow::Logic { eval, .. } => out[0] = eval::lane_of(eval(a[0] != 0.0)),
            UnaryHow::Reduce { eval, .. } => out[0] = eval(a),
            UnaryHow::Map { eval, .. } => eval(a, out),
        }
    }

    /// Its spelling in `target`, over `{x}`.
    pub fn spelling(self, target: Target) -> &'static str {
        match self.how() {
            UnaryHow::Lane { py, .. }
            | UnaryHow::Logic { py, .. }
            | UnaryHow::Reduce { py, .. }
            | UnaryHow::Map { py, .. } => py.get(target),
            UnaryHow::Libm(f) => f.spelling(target),
        }
    }
}

crate::op_table! {
    /// Two-operand operations, one row each (see [`UnaryOp`]).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
    #[serde(rename_all = "snake_case")]
    pub enum BinaryOp: BinaryKind => BinaryHow {
        Add {
            kind: BinaryKind::Arithmetic,
            how: BinaryHow::Lane { eval: |a, b| a + b, py: Spelling::same("{a} + {b}") },
        },
        Sub {
            kind: BinaryKind::Arithmetic,
            how: BinaryHow::Lane { eval: |a, b| a - b, py: Spelling::same("{a} - {b}") },
        },
        Mul {
            kind: BinaryKind::Arithmetic,
            how: BinaryHow::Lane { eval: |a, b| a * b, py: Spelling::same("{a} * {b}") },
        },
        Div {
            kind: BinaryKind::Arithmetic,
            how: BinaryHow::Lane { eval: |a, b| a / b, py: Spelling::same("{a} / {b}") },
        },
        /// `^`, scalar `powf`.
        Pow { kind: BinaryKind::Other, how: BinaryHow::Libm(Libm::Pow) },
        /// NaN-propagating minimum (IEEE 754-2019 `minimum`: -0 < +0).
        Min {
            kind: BinaryKind::Arithmetic,
            how: BinaryHow::Lane { eval: ops::min, py: Spelling::same("_minimum({a}, {b})") },
        },
        /// NaN-propagating maximum (IEEE 754-2019 `maximum`).
        Max {
            kind: BinaryKind::Arithmetic,
            how: BinaryHow::Lane { eval: ops::max, py: Spelling::same("_maximum({a}, {b})") },
        },
        Lt {
            kind: BinaryKind::Comparison,
            how: BinaryHow::Compare { eval: |a, b| a < b, py: Spelling::same("{a} < {b}") },
        },
        Le {
            kind: BinaryKind::Comparison,
            how: BinaryHow::Compare { eval: |a, b| a <= b, py: Spelling::same("{a} <= {b}") },
        },
        Gt {
            kind: BinaryKind::Comparison,
            how: BinaryHow::Compare { eval: |a, b| a > b, py: Spelling::same("{a} > {b}") },
        },
        Ge {
            kind: BinaryKind::Comparison,
            how: BinaryHow::Compare { eval: |a, b| a >= b, py: Spelling::same("{a} >= {b}") },
        },
        Eq {
            kind: BinaryKind::Comparison,
            how: BinaryHow::Compare { eval: |a, b| a == b, py: Spelling::same("{a} == {b}") },
        },
        /// Ordered not-equal: false when either side is NaN (so not `!=`).
        Ne {
            kind: BinaryKind::Comparison,
            how: BinaryHow::Compare {
                eval: ops::ordered_ne,
                py: Spelling::same("({a} < {b}) | ({a} > {b})"),
            },
        },
        And {
            kind: BinaryKind::Other,
            how: BinaryHow::Logic { eval: |a, b| a && b, py: Spelling::same("{a} & {b}") },
        },
        Or {
            kind: BinaryKind::Other,
            how: BinaryHow::Logic { eval: |a, b| a || b, py: Spelling::same("{a} | {b}") },
        },
        /// `(a0*b0 + a1*b1) + a2*b2 + ...`, left to right, of two vectors of one width.
        Dot {
            kind: BinaryKind::Other,
            how: BinaryHow::Map {
                eval: |a, b, out| out[0] = ops::dot(&mut OneLane, a, b),
                py: Spelling::same("_dot({a}, {b})"),
            },
        },
        /// `atan2(y, x)`, componentwise (`lhs` is `y`).
        Atan2 { kind: BinaryKind::Arithmetic, how: BinaryHow::Libm(Libm::Atan2) },
        /// Hamilton product of two vec4 quaternions `(w, x, y, z)`.
        QuatMul {
            kind: BinaryKind::Other,
            how: BinaryHow::Map {
                eval: |p, q, out| out.copy_from_slice(&ops::quat_mul(&mut OneLane, p, q)),
                py: Spelling::same("_quat_mul({a}, {b})"),
            },
        },
        /// A vec3 rotated by a vec4 unit quaternion (`lhs` the quaternion).
        QuatRotate {
            kind: BinaryKind::Other,
            how: BinaryHow::Map {
                eval: |q, v, out| out.copy_from_slice(&ops::quat_rotate(&mut OneLane, q, v)),
                py: Spelling::same("_quat_rotate({a}, {b})"),
            },
        },
        /// The angle in `[0, pi]` of the rotation from quaternion `lhs` to `rhs`.
        QuatAngle {
            kind: BinaryKind::Other,
            how: BinaryHow::Map {
                eval: |p, q, out| out[0] = ops::quat_angle(&mut OneLane, p, q),
                py: Spelling::same("_quat_angle({a}, {b})"),
            },
        },
    }
}

impl BinaryOp {
    /// Every lane-by-lane op with scalar broadcasting, in table order.
    pub const ARITHMETIC: &'static [BinaryOp] = &rows_where!(BinaryOp::is_arithmetic);

    /// Every comparison, in table order.
    pub const COMPARISONS: &'static [BinaryOp] = &rows_where!(BinaryOp::is_comparison);

    pub const fn is_comparison(self) -> bool {
        matches!(self.kind(), BinaryKind::Comparison)
    }

    /// Whether the op applies lane by lane with scalar broadcasting.
    pub const fn is_arithmetic(self) -> bool {
        matches!(self.kind(), BinaryKind::Arithmetic)
    }

    /// The operands' lanes to the result's lanes, as the interpreter
    /// computes them (a scalar broadcasting in the lane-by-lane ops).
    pub fn eval(self, a: &[f64], b: &[f64], out: &mut [f64]) {
        let lane = |v: &[f64], k: usize| if v.len() == 1 { v[0] } else { v[k] };
        match self.how() {
            BinaryHow::Lane { eval, .. } => {
                for (k, o) in out.iter_mut().enumerate() {
                    *o = eval(lane(a, k), lane(b, k));
                }
            }
            BinaryHow::Libm(f) => {
                for (k, o) in out.iter_mut().enumerate() {
                    *o = f.eval(lane(a, k), lane(b, k));
                }
            }
            BinaryHow::Compare { eval, .. } => out[0] = eval::lane_of(eval(a[0], b[0])),
            BinaryHow::Logic { eval, .. } => {
                out[0] = eval::lane_of(eval(a[0] != 0.0, b[0] != 0.0));
            }
            BinaryHow::Map { eval, .. } => eval(a, b, out),
        }
    }

    /// Its spelling in `target`, over `{a}` and `{b}`.
    pub fn spelling(self, target: Target) -> &'static str {
        match self.how() {
            BinaryHow::Lane { py, .. }
            | BinaryHow::Compare { py, .. }
            | BinaryHow::Logic { py, .. }
            | BinaryHow::Map { py, .. } => py.get(target),
            BinaryHow::Libm(f) => f.spelling(target),
        }
    }
}

/// dm_control's `tolerance` sigmoids (`dm_control.utils.rewards`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sigmoid {
    Gaussian,
    Hyperbolic,
    LongTail,
    Reciprocal,
    Cosine,
    Linear,
    Quadratic,
    TanhSquared,
}

impl Sigmoid {
    pub const ALL: [Sigmoid; 8] = [
        Sigmoid::Gaussian,
        Sigmoid::Hyperbolic,
        Sigmoid::LongTail,
        Sigmoid::Reciprocal,
        Sigmoid::Cosine,
        Sigmoid::Linear,
        Sigmoid::Quadratic,
        Sigmoid::TanhSquared,
    ];

    /// The name dm_control gives it.
    pub fn name(self) -> &'static str {
        match self {
            Sigmoid::Gaussian => "gaussian",
            Sigmoid::Hyperbolic => "hyperbolic",
            Sigmoid::LongTail => "long_tail",
            Sigmoid::Reciprocal => "reciprocal",
            Sigmoid::Cosine => "cosine",
            Sigmoid::Linear => "linear",
            Sigmoid::Quadratic => "quadratic",
            Sigmoid::TanhSquared => "tanh_squared",
        }
    }

    pub fn from_name(name: &str) -> Option<Sigmoid> {
        Sigmoid::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Whether dm_control accepts `value_at_margin` for this sigmoid:
    /// `0 <= v < 1` for cosine, linear and quadratic, `0 < v < 1` otherwise.
    pub fn accepts_value_at_margin(self, v: f64) -> bool {
        match self {
            Sigmoid::Cosine | Sigmoid::Linear | Sigmoid::Quadratic => (0.0..1.0).contains(&v),
            _ => v > 0.0 && v < 1.0,
        }
    }
}

/// MuJoCo MPC's norms (`Norm()` in mjpc's `norm.cc`), over a residual.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MjpcNorm {
    Quadratic,
    L22,
    L2,
    Cosh,
    Power,
    SmoothAbs,
    SmoothAbs2,
    Rectify,
}

impl MjpcNorm {
    pub const ALL: [MjpcNorm; 8] = [
        MjpcNorm::Quadratic,
        MjpcNorm::L22,
        MjpcNorm::L2,
        MjpcNorm::Cosh,
        MjpcNorm::Power,
        MjpcNorm::SmoothAbs,
        MjpcNorm::SmoothAbs2,
        MjpcNorm::Rectify,
    ];

    /// How many scalar params (`p`, then `q`) it takes.
    pub fn param_count(self) -> usize {
        match self {
            MjpcNorm::Quadratic => 0,
            MjpcNorm::L22 | MjpcNorm::SmoothAbs2 => 2,
            _ => 1,
        }
    }
}

/// One operation. Operand types follow from [`Node::ty`] of the operands;
/// arithmetic ops and componentwise unary ops on a vector apply per lane, a
/// scalar operand of a vector op applying to every lane.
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
    /// Component `axis` (0-based) of a vector: `v.x` is 0, `v[i]` is `i`.
    Component {
        arg: NodeId,
        axis: u16,
    },
    MakeVec3 {
        x: NodeId,
        y: NodeId,
        z: NodeId,
    },
    /// Components `start .. end` (half-open) of a vector, as a `vec[end - start]`.
    Slice {
        arg: NodeId,
        start: u16,
        end: u16,
    },
    /// Scalars and vectors laid end to end as one vector.
    Concat {
        parts: Vec<NodeId>,
    },
    /// dm_control's `tolerance(x, bounds=(lo, hi), margin, sigmoid,
    /// value_at_margin)`, componentwise over `x`, `lo`, `hi` (scalars
    /// broadcast); `margin` and `value_at_margin` are scalars.
    Tolerance {
        sigmoid: Sigmoid,
        x: NodeId,
        lo: NodeId,
        hi: NodeId,
        margin: NodeId,
        value_at_margin: NodeId,
    },
    /// An mjpc norm of `arg` (scalar or vector) with its scalar params.
    Norm {
        norm: MjpcNorm,
        arg: NodeId,
        params: Vec<NodeId>,
    },
}

impl Op {
    /// The operand node ids, in order.
    pub fn operands(&self) -> Vec<NodeId> {
        match self {
            Op::Const { .. } | Op::Input { .. } | Op::Param { .. } => vec![],
            Op::Unary { arg, .. } | Op::Component { arg, .. } | Op::Slice { arg, .. } => {
                vec![*arg]
            }
            Op::Binary { lhs, rhs, .. } => vec![*lhs, *rhs],
            Op::Select {
                cond,
                then,
                otherwise,
            } => vec![*cond, *then, *otherwise],
            Op::MakeVec3 { x, y, z } => vec![*x, *y, *z],
            Op::Concat { parts } => parts.clone(),
            Op::Tolerance {
                x,
                lo,
                hi,
                margin,
                value_at_margin,
                ..
            } => vec![*x, *lo, *hi, *margin, *value_at_margin],
            Op::Norm { arg, params, .. } => std::iter::once(*arg)
                .chain(params.iter().copied())
                .collect(),
        }
    }

    /// The operand node ids, in order, to rewrite them (e.g. when nodes are renumbered).
    pub fn operands_mut(&mut self) -> Vec<&mut NodeId> {
        match self {
            Op::Const { .. } | Op::Input { .. } | Op::Param { .. } => vec![],
            Op::Unary { arg, .. } | Op::Component { arg, .. } | Op::Slice { arg, .. } => {
                vec![arg]
            }
            Op::Binary { lhs, rhs, .. } => vec![lhs, rhs],
            Op::Select {
                cond,
                then,
                otherwise,
            } => vec![cond, then, otherwise],
            Op::MakeVec3 { x, y, z } => vec![x, y, z],
            Op::Concat { parts } => parts.iter_mut().collect(),
            Op::Tolerance {
                x,
                lo,
                hi,
                margin,
                value_at_margin,
                ..
            } => vec![x, lo, hi, margin, value_at_margin],
            Op::Norm { arg, params, .. } => std::iter::once(arg).chain(params.iter_mut()).collect(),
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
    /// The states, in declaration order (a machine's stage is one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub states: Vec<State>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub machines: Vec<Machine>,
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

    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }
}
