//! The interval analysis of a whole program: one abstract value per IR node,
//! computed front to back over the arena (operands precede their users).

use crate::interval::{BoolSet, Interval};
use rewardc_check::Partial;
use rewardc_ir::ops::{self, Lanes, Libm};
use rewardc_ir::{BinaryOp, NodeId, Op, Program, Type, UnaryOp, ValidProgram, Value};

/// The set of values a node can take: an interval per lane, or a bool set.
#[derive(Debug, Clone, PartialEq)]
pub enum AbstractValue {
    Scalar(Interval),
    Bool(BoolSet),
    /// One interval per component.
    Vec(Vec<Interval>),
}

impl AbstractValue {
    /// The exact set holding one constant.
    pub fn of(v: &Value) -> AbstractValue {
        match v {
            Value::Scalar(x) => AbstractValue::Scalar(Interval::point(*x)),
            Value::Bool(b) => AbstractValue::Bool(BoolSet::exactly(*b)),
            Value::Vec(a) => AbstractValue::Vec(a.iter().map(|&x| Interval::point(x)).collect()),
        }
    }

    /// Every value of type `ty` (NaN excluded).
    pub fn any(ty: Type) -> AbstractValue {
        match ty {
            Type::Scalar => AbstractValue::Scalar(Interval::UNBOUNDED),
            Type::Bool => AbstractValue::Bool(BoolSet::BOTH),
            Type::Vec(n) => AbstractValue::Vec(vec![Interval::UNBOUNDED; n as usize]),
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

    /// The numeric lanes (one for a scalar, N for a `vecN`; none for a bool).
    pub fn intervals(&self) -> Vec<Interval> {
        match self {
            AbstractValue::Scalar(i) => vec![*i],
            AbstractValue::Vec(l) => l.clone(),
            AbstractValue::Bool(_) => vec![],
        }
    }

    /// Lane `k`, a scalar standing for every lane.
    fn lane(&self, k: usize) -> Interval {
        match self {
            AbstractValue::Scalar(i) => *i,
            AbstractValue::Vec(l) => l[k],
            AbstractValue::Bool(_) => unreachable!("validated IR: number expected"),
        }
    }

    fn width(&self) -> Option<usize> {
        match self {
            AbstractValue::Vec(l) => Some(l.len()),
            _ => None,
        }
    }

    /// Whether the value may be NaN in some lane.
    pub fn may_be_nan(&self) -> bool {
        self.intervals().iter().any(|i| i.nan)
    }

    fn map(&self, f: impl Fn(Interval) -> Interval) -> AbstractValue {
        match self {
            AbstractValue::Scalar(i) => AbstractValue::Scalar(f(*i)),
            AbstractValue::Vec(l) => AbstractValue::Vec(l.iter().map(|&i| f(i)).collect()),
            AbstractValue::Bool(_) => unreachable!("validated IR: number expected"),
        }
    }

    /// `f` lane by lane over `operands`, scalars broadcast.
    fn zip_all(operands: &[&AbstractValue], f: impl Fn(&[Interval]) -> Interval) -> AbstractValue {
        match operands.iter().find_map(|o| o.width()) {
            None => {
                let l: Vec<Interval> = operands.iter().map(|o| o.scalar()).collect();
                AbstractValue::Scalar(f(&l))
            }
            Some(n) => AbstractValue::Vec(
                (0..n)
                    .map(|k| {
                        let l: Vec<Interval> = operands.iter().map(|o| o.lane(k)).collect();
                        f(&l)
                    })
                    .collect(),
            ),
        }
    }

    fn zip(&self, o: &AbstractValue, f: impl Fn(Interval, Interval) -> Interval) -> AbstractValue {
        AbstractValue::zip_all(&[self, o], |l| f(l[0], l[1]))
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
            AbstractValue::Vec(l) => AbstractValue::Vec(vec![Interval::EMPTY; l.len()]),
            AbstractValue::Bool(_) => AbstractValue::Bool(BoolSet::NONE),
        }
    }
}

/// [`Lanes`] on intervals: the compound ops of `rewardc_ir::ops`, run on
/// sets instead of numbers. Each lane operation is sound, so their
/// composition is too.
struct IntervalLanes;

impl Lanes for IntervalLanes {
    type F = Interval;
    type M = BoolSet;
    fn constant(&mut self, x: f64) -> Interval {
        Interval::point(x)
    }
    fn add(&mut self, a: Interval, b: Interval) -> Interval {
        a.add(b)
    }
    fn sub(&mut self, a: Interval, b: Interval) -> Interval {
        a.sub(b)
    }
    fn mul(&mut self, a: Interval, b: Interval) -> Interval {
        a.mul(b)
    }
    fn div(&mut self, a: Interval, b: Interval) -> Interval {
        a.div(b)
    }
    fn min(&mut self, a: Interval, b: Interval) -> Interval {
        a.min(b)
    }
    fn max(&mut self, a: Interval, b: Interval) -> Interval {
        a.max(b)
    }
    fn neg(&mut self, a: Interval) -> Interval {
        a.neg()
    }
    fn abs(&mut self, a: Interval) -> Interval {
        a.abs()
    }
    fn sqrt(&mut self, a: Interval) -> Interval {
        a.sqrt()
    }
    fn compare(&mut self, op: BinaryOp, a: Interval, b: Interval) -> BoolSet {
        compare(op, a, b)
    }
    fn and(&mut self, a: BoolSet, b: BoolSet) -> BoolSet {
        a.and(b)
    }
    fn select(&mut self, c: BoolSet, t: Interval, o: Interval) -> Interval {
        match (c.can_be_true, c.can_be_false) {
            (true, true) => t.union(o),
            (true, false) => t,
            (false, true) => o,
            (false, false) => Interval::EMPTY,
        }
    }
    fn call(&mut self, f: Libm, x: Interval, y: Interval) -> Interval {
        x.libm2(f, y)
    }
}

fn compare(op: BinaryOp, a: Interval, b: Interval) -> BoolSet {
    match op {
        BinaryOp::Lt => a.lt(b),
        BinaryOp::Le => a.le(b),
        BinaryOp::Gt => b.lt(a),
        BinaryOp::Ge => b.le(a),
        BinaryOp::Eq => a.eq(b),
        BinaryOp::Ne => a.ne(b),
        _ => unreachable!("not a comparison: {op:?}"),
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
    let (lo, hi) = (range.lo.lanes(), range.hi.lanes());
    let at = |v: &[f64], k: usize| if v.len() == 1 { v[0] } else { v[k] };
    match input.ty {
        Type::Scalar if lo.len() == 1 && hi.len() == 1 => AbstractValue::Scalar(lane(lo[0], hi[0])),
        Type::Vec(n)
            if [lo.len(), hi.len()]
                .iter()
                .all(|&l| l == 1 || l == n as usize) =>
        {
            AbstractValue::Vec(
                (0..n as usize)
                    .map(|k| lane(at(&lo, k), at(&hi, k)))
                    .collect(),
            )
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
    run(program.program(), params)
}

/// Analyzes what the checker knows of a file with errors, with the params
/// at their defaults: the same rules over the declarations that checked,
/// so a let that checked has the range it would have in the file without
/// the error (or a wider one, where an input's range had the error).
pub fn analyze_partial(partial: &Partial) -> Ranges {
    run(partial.program(), ParamValues::Defaults)
}

/// Rounds of the state fixpoint before a state that still grows is widened.
const STATE_ROUNDS: usize = 6;

/// The analysis over IR whose nodes are well formed: validated, or built
/// by the checker (a [`Partial`]). A state's old value (an input) ranges
/// over the fixpoint of its `next` from its `init`: its init first, then
/// joined with what `next` computes from it, round after round; one that
/// still grows after [`STATE_ROUNDS`] rounds is widened to every value of
/// its type. A machine's stage ranges over its stages' indices at once.
fn run(p: &Program, params: ParamValues<'_>) -> Ranges {
    let mut assumed: Vec<Option<AbstractValue>> = vec![None; p.inputs.len()];
    if !p.states.is_empty() {
        let first = eval_nodes(p, params, &assumed);
        let machine_stages = |k: usize| {
            p.machines
                .iter()
                .find(|m| m.state as usize == k)
                .map(|m| m.stages.len())
        };
        let valid_state = |s: &rewardc_ir::State| {
            (s.slot as usize) < p.inputs.len()
                && (s.init as usize) < first.len()
                && (s.next as usize) < first.len()
        };
        for (k, s) in p.states.iter().enumerate() {
            if !valid_state(s) {
                continue;
            }
            assumed[s.slot as usize] = Some(match machine_stages(k) {
                Some(n) => AbstractValue::Scalar(Interval::new(0.0, n.saturating_sub(1) as f64)),
                None => first[s.init as usize].clone(),
            });
        }
        let mut widened = vec![false; p.states.len()];
        loop {
            let mut growing = vec![false; p.states.len()];
            for _ in 0..STATE_ROUNDS {
                let nodes = eval_nodes(p, params, &assumed);
                growing.fill(false);
                for (k, s) in p.states.iter().enumerate() {
                    if !valid_state(s) || widened[k] || machine_stages(k).is_some() {
                        continue;
                    }
                    let slot = s.slot as usize;
                    let old = assumed[slot]
                        .clone()
                        .unwrap_or_else(|| AbstractValue::any(s.ty));
                    let joined = old.union(&nodes[s.next as usize]);
                    if joined != old {
                        assumed[slot] = Some(joined);
                        growing[k] = true;
                    }
                }
                if !growing.contains(&true) {
                    break;
                }
            }
            if !growing.contains(&true) {
                break;
            }
            // Each pass widens at least one state, so this ends.
            for (k, s) in p.states.iter().enumerate() {
                if growing[k] {
                    assumed[s.slot as usize] = Some(AbstractValue::any(s.ty));
                    widened[k] = true;
                }
            }
        }
    }
    refine_stages(p, params, &mut assumed);
    let nodes = eval_nodes(p, params, &assumed);
    summarize(p, nodes)
}

/// Narrows each machine's stage, once the fixpoint has settled, to the
/// stages a run of edges can reach (from stage 0 through edges whose
/// guards can hold, [`crate::machines::Runs`]): up to the last of them.
/// Sound, since the guards' sets hold every value they take.
fn refine_stages(p: &Program, params: ParamValues<'_>, assumed: &mut [Option<AbstractValue>]) {
    if p.machines.is_empty() {
        return;
    }
    let nodes = eval_nodes(p, params, assumed);
    for m in &p.machines {
        let Some(state) = p.states.get(m.state as usize) else {
            continue;
        };
        if (state.slot as usize) >= assumed.len()
            || m.edges.iter().any(|e| e.guard as usize >= nodes.len())
        {
            continue;
        }
        let runs = crate::machines::Runs::of(m, |g| match &nodes[g as usize] {
            AbstractValue::Bool(b) => *b,
            _ => BoolSet::BOTH,
        });
        if let Some(last) = runs.reachable.iter().rposition(|&r| r) {
            assumed[state.slot as usize] =
                Some(AbstractValue::Scalar(Interval::new(0.0, last as f64)));
        }
    }
}

/// Every node's set, with the inputs in `assumed` (where given) instead of
/// their declared ranges.
pub(crate) fn eval_nodes(
    p: &Program,
    params: ParamValues<'_>,
    assumed: &[Option<AbstractValue>],
) -> Vec<AbstractValue> {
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
        let at = |id: NodeId| &nodes[id as usize];
        let v = match &node.op {
            Op::Const { value } => AbstractValue::of(value),
            Op::Input { index } => match assumed.get(*index as usize) {
                Some(Some(v)) => v.clone(),
                _ => input_range(p, *index as usize),
            },
            Op::Param { index } => param(*index as usize),
            Op::Unary { op, arg } => unary(*op, at(*arg)),
            // `x * x` is `|x| * |x|` exactly (the sign of a product is the
            // xor of the signs): a square is never negative.
            Op::Binary {
                op: BinaryOp::Mul,
                lhs,
                rhs,
            } if same_value(p, *lhs, *rhs, SAME_VALUE_DEPTH) => {
                at(*lhs).map(|i| i.abs().mul(i.abs()))
            }
            Op::Binary { op, lhs, rhs } => binary(*op, at(*lhs), at(*rhs)),
            Op::Select {
                cond,
                then,
                otherwise,
            } => {
                let c = at(*cond).bool_set();
                let (t, o) = (at(*then), at(*otherwise));
                match (c.can_be_true, c.can_be_false) {
                    (true, true) => t.union(o),
                    (true, false) => t.clone(),
                    (false, true) => o.clone(),
                    (false, false) => t.empty_like(),
                }
            }
            Op::Component { arg, axis } => AbstractValue::Scalar(at(*arg).lane(*axis as usize)),
            Op::MakeVec3 { x, y, z } => {
                AbstractValue::Vec(vec![at(*x).scalar(), at(*y).scalar(), at(*z).scalar()])
            }
            Op::Slice { arg, start, end } => {
                AbstractValue::Vec(at(*arg).intervals()[*start as usize..*end as usize].to_vec())
            }
            Op::Concat { parts } => {
                AbstractValue::Vec(parts.iter().flat_map(|&p| at(p).intervals()).collect())
            }
            Op::Tolerance {
                sigmoid,
                x,
                lo,
                hi,
                margin,
                value_at_margin,
            } => {
                let (m, v) = (at(*margin).scalar(), at(*value_at_margin).scalar());
                AbstractValue::zip_all(&[at(*x), at(*lo), at(*hi)], |l| {
                    ops::tolerance(&mut IntervalLanes, *sigmoid, l[0], l[1], l[2], m, v)
                })
            }
            Op::Norm { norm, arg, params } => {
                let p: Vec<Interval> = params.iter().map(|&p| at(p).scalar()).collect();
                let r = at(*arg).intervals();
                AbstractValue::Scalar(ops::mjpc_norm(&mut IntervalLanes, *norm, &r, &p))
            }
        };
        nodes.push(v);
    }
    nodes
}

/// The terms, the total and `success` from every node's set.
fn summarize(p: &Program, nodes: Vec<AbstractValue>) -> Ranges {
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
    let l = &mut IntervalLanes;
    let lanes = || a.intervals();
    match op {
        UnaryOp::Not => AbstractValue::Bool(a.bool_set().not()),
        UnaryOp::Neg => a.map(Interval::neg),
        UnaryOp::Abs => a.map(Interval::abs),
        UnaryOp::Sqrt => a.map(Interval::sqrt),
        UnaryOp::Step => a.map(Interval::step),
        UnaryOp::Sum => AbstractValue::Scalar(ops::sum(l, &lanes())),
        UnaryOp::Norm1 => AbstractValue::Scalar(ops::norm1(l, &lanes())),
        UnaryOp::Norm => AbstractValue::Scalar(norm(&lanes())),
        UnaryOp::MaxOf => AbstractValue::Scalar(ops::max_of(l, &lanes())),
        UnaryOp::MinOf => AbstractValue::Scalar(ops::min_of(l, &lanes())),
        UnaryOp::Mean => AbstractValue::Scalar(ops::mean(l, &lanes())),
        UnaryOp::NormInf => AbstractValue::Scalar(ops::norm_inf(l, &lanes())),
        UnaryOp::Finite => AbstractValue::Bool(finite(&lanes())),
        UnaryOp::QuatConj => AbstractValue::Vec(ops::quat_conj(l, &lanes()).to_vec()),
        _ => {
            let f = ops::libm_of(op).expect("a componentwise libm op");
            a.map(|i| i.libm(f))
        }
    }
}

/// How deep [`same_value`] looks: enough for a square spelled twice
/// (`s[0] * s[0]`, `(x - 1) * (x - 1)`), bounded so a product costs a few
/// comparisons however large the program.
pub(crate) const SAME_VALUE_DEPTH: u8 = 6;

/// Whether nodes `a` and `b` always have the same value: the same node, or
/// the same operation (type, op and every field but the operands) on
/// operands that have, to `depth` levels. Expressions have no effects, so
/// the same operation on the same values is the same value, NaN included.
/// A constant equals only an equal constant (a NaN constant none): a miss
/// only loses precision.
pub(crate) fn same_value(p: &Program, a: NodeId, b: NodeId, depth: u8) -> bool {
    if a == b {
        return true;
    }
    let (x, y) = (&p.nodes[a as usize], &p.nodes[b as usize]);
    if depth == 0 || x.ty != y.ty || std::mem::discriminant(&x.op) != std::mem::discriminant(&y.op)
    {
        return false;
    }
    let theirs = y.op.operands();
    let mut op = x.op.clone();
    let mut ours = Vec::with_capacity(theirs.len());
    let mut slots = op.operands_mut();
    if slots.len() != theirs.len() {
        return false;
    }
    for (slot, &id) in slots.iter_mut().zip(&theirs) {
        ours.push(**slot);
        **slot = id;
    }
    op == y.op
        && ours
            .iter()
            .zip(&theirs)
            .all(|(&i, &j)| same_value(p, i, j, depth - 1))
}

/// Whether every lane can be finite, and whether one can be NaN or infinite.
fn finite(lanes: &[Interval]) -> BoolSet {
    let may_fail = |i: &Interval| {
        i.nan || (!i.is_empty() && (i.lo == f64::NEG_INFINITY || i.hi == f64::INFINITY))
    };
    BoolSet {
        can_be_true: lanes.iter().all(Interval::has_finite),
        can_be_false: lanes.iter().any(may_fail),
    }
}

/// `sqrt(dot(v, v))`: monotone in each `|lane|`, so its ends are the
/// formula at the lanes' smallest and largest distances from zero. This is
/// what makes `dist` tight: the nearest point of the box is used per lane.
pub fn norm(lanes: &[Interval]) -> Interval {
    let m: Vec<Interval> = lanes.iter().map(|l| l.abs()).collect();
    let nan = m.iter().any(|l| l.nan);
    if m.iter().any(Interval::is_empty) {
        return Interval::EMPTY.with_nan(nan);
    }
    let at = |f: fn(&Interval) -> f64| {
        let v: Vec<f64> = m.iter().map(f).collect();
        ops::norm(&mut ops::OneLane, &v)
    };
    Interval {
        lo: at(|l| l.lo),
        hi: at(|l| l.hi),
        nan,
    }
}

fn binary(op: BinaryOp, a: &AbstractValue, b: &AbstractValue) -> AbstractValue {
    let l = &mut IntervalLanes;
    match op {
        BinaryOp::Add => a.zip(b, Interval::add),
        BinaryOp::Sub => a.zip(b, Interval::sub),
        BinaryOp::Mul => a.zip(b, Interval::mul),
        BinaryOp::Div => a.zip(b, Interval::div),
        BinaryOp::Min => a.zip(b, Interval::min),
        BinaryOp::Max => a.zip(b, Interval::max),
        BinaryOp::Atan2 => a.zip(b, |y, x| y.libm2(Libm::Atan2, x)),
        BinaryOp::Pow => AbstractValue::Scalar(a.scalar().pow(b.scalar())),
        BinaryOp::And => AbstractValue::Bool(a.bool_set().and(b.bool_set())),
        BinaryOp::Or => AbstractValue::Bool(a.bool_set().or(b.bool_set())),
        BinaryOp::Dot => AbstractValue::Scalar(ops::dot(l, &a.intervals(), &b.intervals())),
        BinaryOp::QuatMul => {
            AbstractValue::Vec(ops::quat_mul(l, &a.intervals(), &b.intervals()).to_vec())
        }
        BinaryOp::QuatRotate => {
            AbstractValue::Vec(ops::quat_rotate(l, &a.intervals(), &b.intervals()).to_vec())
        }
        BinaryOp::QuatAngle => {
            AbstractValue::Scalar(ops::quat_angle(l, &a.intervals(), &b.intervals()))
        }
        _ => AbstractValue::Bool(compare(op, a.scalar(), b.scalar())),
    }
}
