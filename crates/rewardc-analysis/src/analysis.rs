//! The interval analysis of a whole program: one abstract value per IR node,
//! computed front to back over the arena (operands precede their users).

use crate::interval::{BoolSet, Interval};
use rewardc_ir::{BinaryOp, NodeId, Op, Program, Type, UnaryOp, ValidProgram, Value};

/// The set of values a node can take: an interval per lane, or a bool set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AbstractValue {
    Scalar(Interval),
    Bool(BoolSet),
    Vec3([Interval; 3]),
}

impl AbstractValue {
    /// The exact set holding one constant.
    pub fn of(v: &Value) -> AbstractValue {
        match *v {
            Value::Scalar(x) => AbstractValue::Scalar(Interval::point(x)),
            Value::Bool(b) => AbstractValue::Bool(BoolSet::exactly(b)),
            Value::Vec3(a) => AbstractValue::Vec3(a.map(Interval::point)),
        }
    }

    /// Every value of type `ty` (NaN excluded).
    pub fn any(ty: Type) -> AbstractValue {
        match ty {
            Type::Scalar => AbstractValue::Scalar(Interval::UNBOUNDED),
            Type::Bool => AbstractValue::Bool(BoolSet::BOTH),
            Type::Vec3 => AbstractValue::Vec3([Interval::UNBOUNDED; 3]),
        }
    }

    /// The interval of a scalar. Validated IR guarantees the type.
    pub fn scalar(&self) -> Interval {
        match self {
            AbstractValue::Scalar(i) => *i,
            _ => unreachable!("validated IR: scalar expected"),
        }
    }

    pub fn bool_set(&self) -> BoolSet {
        match self {
            AbstractValue::Bool(b) => *b,
            _ => unreachable!("validated IR: bool expected"),
        }
    }

    pub fn lanes(&self) -> [Interval; 3] {
        match self {
            AbstractValue::Vec3(l) => *l,
            AbstractValue::Scalar(i) => [*i; 3],
            AbstractValue::Bool(_) => unreachable!("validated IR: number expected"),
        }
    }

    /// The numeric lanes (one for a scalar, three for a vec3; none for a bool).
    pub fn intervals(&self) -> Vec<Interval> {
        match self {
            AbstractValue::Scalar(i) => vec![*i],
            AbstractValue::Vec3(l) => l.to_vec(),
            AbstractValue::Bool(_) => vec![],
        }
    }

    /// Whether the value may be NaN in some lane.
    pub fn may_be_nan(&self) -> bool {
        self.intervals().iter().any(|i| i.nan)
    }

    fn map(&self, f: impl Fn(Interval) -> Interval) -> AbstractValue {
        match self {
            AbstractValue::Scalar(i) => AbstractValue::Scalar(f(*i)),
            AbstractValue::Vec3(l) => AbstractValue::Vec3(l.map(f)),
            AbstractValue::Bool(_) => unreachable!("validated IR: number expected"),
        }
    }

    fn zip(&self, o: &AbstractValue, f: impl Fn(Interval, Interval) -> Interval) -> AbstractValue {
        match (self, o) {
            (AbstractValue::Scalar(a), AbstractValue::Scalar(b)) => {
                AbstractValue::Scalar(f(*a, *b))
            }
            _ => {
                let (a, b) = (self.lanes(), o.lanes());
                AbstractValue::Vec3([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])])
            }
        }
    }

    /// The union of two sets of the same type (the arms of an `if`).
    pub fn union(&self, o: &AbstractValue) -> AbstractValue {
        match (self, o) {
            (AbstractValue::Bool(a), AbstractValue::Bool(b)) => AbstractValue::Bool(a.union(*b)),
            _ => self.zip(o, Interval::union),
        }
    }

    fn empty_like(&self) -> AbstractValue {
        match self {
            AbstractValue::Scalar(_) => AbstractValue::Scalar(Interval::EMPTY),
            AbstractValue::Vec3(_) => AbstractValue::Vec3([Interval::EMPTY; 3]),
            AbstractValue::Bool(_) => AbstractValue::Bool(BoolSet::NONE),
        }
    }
}

/// Which values the params take during the analysis.
#[derive(Debug, Clone, Copy)]
pub enum ParamValues<'a> {
    /// Each param's default, as declared.
    Defaults,
    /// These values, one per param in declaration order (e.g. after overrides).
    Given(&'a [Value]),
    /// Any non-NaN value of the param's type: what holds whatever a user overrides.
    Unknown,
}

/// The result of the analysis: what every node, term, the total and
/// `success` can be when the inputs lie in their declared ranges.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranges {
    /// One set per IR node.
    pub nodes: Vec<AbstractValue>,
    /// One interval per term, in declaration order.
    pub terms: Vec<Interval>,
    /// The sum of the terms (summed in declaration order, as the backends do).
    pub total: Interval,
    /// Whether `success` can be false / true; `None` without `success`.
    pub success: Option<BoolSet>,
}

impl Ranges {
    pub fn node(&self, id: NodeId) -> &AbstractValue {
        &self.nodes[id as usize]
    }

    pub fn scalar(&self, id: NodeId) -> Interval {
        self.nodes[id as usize].scalar()
    }
}

/// The set an input takes: its declared range, or every value of its type.
pub fn input_range(program: &Program, index: usize) -> AbstractValue {
    let input = &program.inputs[index];
    let Some(range) = &input.range else {
        return AbstractValue::any(input.ty);
    };
    let lane = |lo: f64, hi: f64| {
        // A malformed range (possible only in hand-written IR) bounds nothing.
        if lo.is_nan() || hi.is_nan() || lo > hi {
            Interval::UNBOUNDED
        } else {
            Interval::new(lo, hi)
        }
    };
    match (range.lo, range.hi) {
        (Value::Scalar(lo), Value::Scalar(hi)) => AbstractValue::Scalar(lane(lo, hi)),
        (Value::Vec3(lo), Value::Vec3(hi)) => {
            AbstractValue::Vec3([lane(lo[0], hi[0]), lane(lo[1], hi[1]), lane(lo[2], hi[2])])
        }
        _ => AbstractValue::any(input.ty),
    }
}

/// Analyzes `program` with the params at their defaults.
pub fn analyze(program: &ValidProgram) -> Ranges {
    analyze_with(program, ParamValues::Defaults)
}

/// Analyzes `program` with the params as `params` says.
pub fn analyze_with(program: &ValidProgram, params: ParamValues<'_>) -> Ranges {
    let p = program.program();
    let param = |index: usize| -> AbstractValue {
        let decl = &p.params[index];
        match params {
            ParamValues::Defaults => AbstractValue::of(&decl.default),
            ParamValues::Given(values) => match values.get(index) {
                Some(v) if v.ty() == decl.ty => AbstractValue::of(v),
                _ => AbstractValue::of(&decl.default),
            },
            ParamValues::Unknown => AbstractValue::any(decl.ty),
        }
    };
    let mut nodes: Vec<AbstractValue> = Vec::with_capacity(p.nodes.len());
    for node in &p.nodes {
        let at = |id: NodeId| nodes[id as usize];
        let v = match &node.op {
            Op::Const { value } => AbstractValue::of(value),
            Op::Input { index } => input_range(p, *index as usize),
            Op::Param { index } => param(*index as usize),
            Op::Unary { op, arg } => unary(*op, &at(*arg)),
            Op::Binary { op, lhs, rhs } => binary(*op, &at(*lhs), &at(*rhs)),
            Op::Select {
                cond,
                then,
                otherwise,
            } => {
                let c = at(*cond).bool_set();
                let (t, o) = (at(*then), at(*otherwise));
                match (c.can_be_true, c.can_be_false) {
                    (true, true) => t.union(&o),
                    (true, false) => t,
                    (false, true) => o,
                    (false, false) => t.empty_like(),
                }
            }
            Op::Component { arg, axis } => AbstractValue::Scalar(at(*arg).lanes()[*axis as usize]),
            Op::MakeVec3 { x, y, z } => {
                AbstractValue::Vec3([at(*x).scalar(), at(*y).scalar(), at(*z).scalar()])
            }
        };
        nodes.push(v);
    }
    let terms: Vec<Interval> = p
        .terms
        .iter()
        .map(|t| nodes[t.value as usize].scalar())
        .collect();
    let total = terms
        .iter()
        .copied()
        .reduce(Interval::add)
        .unwrap_or(Interval::point(0.0));
    let success = p.success.map(|s| nodes[s as usize].bool_set());
    Ranges {
        nodes,
        terms,
        total,
        success,
    }
}

fn unary(op: UnaryOp, a: &AbstractValue) -> AbstractValue {
    match op {
        UnaryOp::Not => AbstractValue::Bool(a.bool_set().not()),
        UnaryOp::Neg => a.map(Interval::neg),
        UnaryOp::Abs => a.map(Interval::abs),
        UnaryOp::Sqrt => a.map(Interval::sqrt),
        UnaryOp::Exp => a.map(Interval::exp),
        UnaryOp::Log => a.map(Interval::log),
        UnaryOp::Tanh => a.map(Interval::tanh),
        UnaryOp::Step => a.map(Interval::step),
        UnaryOp::Sum => {
            let [x, y, z] = a.lanes();
            AbstractValue::Scalar(x.add(y).add(z))
        }
        UnaryOp::Norm1 => {
            let [x, y, z] = a.lanes().map(Interval::abs);
            AbstractValue::Scalar(x.add(y).add(z))
        }
        UnaryOp::Norm => AbstractValue::Scalar(norm(a.lanes())),
    }
}

/// `sqrt((x*x + y*y) + z*z)`: monotone in each `|lane|`, so its ends are the
/// formula at the lanes' smallest and largest distances from zero. This is
/// what makes `dist` tight: the nearest point of the box is used per lane.
pub fn norm(lanes: [Interval; 3]) -> Interval {
    let m = lanes.map(Interval::abs);
    let nan = m.iter().any(|l| l.nan);
    if m.iter().any(Interval::is_empty) {
        return Interval::EMPTY.with_nan(nan);
    }
    let at = |f: fn(&Interval) -> f64| {
        let [x, y, z] = [f(&m[0]), f(&m[1]), f(&m[2])];
        ((x * x + y * y) + z * z).sqrt()
    };
    Interval {
        lo: at(|l| l.lo),
        hi: at(|l| l.hi),
        nan,
    }
}

fn binary(op: BinaryOp, a: &AbstractValue, b: &AbstractValue) -> AbstractValue {
    let cmp = |f: fn(Interval, Interval) -> BoolSet| AbstractValue::Bool(f(a.scalar(), b.scalar()));
    match op {
        BinaryOp::Add => a.zip(b, Interval::add),
        BinaryOp::Sub => a.zip(b, Interval::sub),
        BinaryOp::Mul => a.zip(b, Interval::mul),
        BinaryOp::Div => a.zip(b, Interval::div),
        BinaryOp::Min => a.zip(b, Interval::min),
        BinaryOp::Max => a.zip(b, Interval::max),
        BinaryOp::Pow => AbstractValue::Scalar(a.scalar().pow(b.scalar())),
        BinaryOp::Lt => cmp(Interval::lt),
        BinaryOp::Le => cmp(Interval::le),
        BinaryOp::Gt => cmp(|x, y| y.lt(x)),
        BinaryOp::Ge => cmp(|x, y| y.le(x)),
        BinaryOp::Eq => cmp(Interval::eq),
        BinaryOp::Ne => cmp(Interval::ne),
        BinaryOp::And => AbstractValue::Bool(a.bool_set().and(b.bool_set())),
        BinaryOp::Or => AbstractValue::Bool(a.bool_set().or(b.bool_set())),
        BinaryOp::Dot => {
            let (x, y) = (a.lanes(), b.lanes());
            AbstractValue::Scalar(x[0].mul(y[0]).add(x[1].mul(y[1])).add(x[2].mul(y[2])))
        }
    }
}
