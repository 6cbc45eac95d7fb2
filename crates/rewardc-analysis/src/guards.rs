//! Whether two guards out of one stage can hold on the same step.
//!
//! Two steps, the first a proof and the second a search:
//!
//! 1. **Exclusive by their comparisons.** Each guard is put in disjunctive
//!    normal form over its comparisons and bool atoms (through `and`, `or`
//!    and `not`). For every pair of conjunctions, one from each guard, the
//!    constraints on each compared quantity are intersected: a quantity
//!    compared with a constant keeps an interval (and whether it may be
//!    NaN, which makes every comparison false and its negation true), two
//!    quantities compared with each other keep which of `<`, `=`, `>` and
//!    unordered is possible, a bool keeps its possible values. Quantities
//!    are the same when their IR nodes compute the same value (the
//!    analysis' structural test). If every pair has an empty intersection,
//!    the guards never hold together: `d < 0.02` and `d >= 0.02` are
//!    exclusive, though each can be true.
//! 2. **A witness by branch and prune.** Otherwise the box of the inputs
//!    the guards read (their declared ranges, the fixpoint's for states,
//!    the stage fixed to the edges' source) is split, widest lane first;
//!    depth first; a box where the interval analysis shows either guard
//!    always false is dropped, and a concrete point of every other box (its midpoint,
//!    rounded to a short decimal where that keeps both guards true) is
//!    evaluated with the IR's semantics, the interpreter's. A point where
//!    both guards are true is a witness. The search has a budget; without
//!    a witness or a proof, nothing is claimed.

use crate::analysis::{eval_nodes, same_value, AbstractValue, ParamValues, SAME_VALUE_DEPTH};
use crate::context::Context;
use crate::interval::{BoolSet, Interval};
use rewardc_ir::{eval, BinaryOp, NodeId, Op, Program, Type, UnaryOp, Value};

/// What is known of two guards.
#[derive(Debug, Clone, PartialEq)]
pub enum Overlap {
    /// They can hold together: with these inputs (index and value), both are true.
    Witness(Vec<(u32, Value)>),
    /// They never hold together.
    Exclusive,
    /// Neither was found within the budget.
    Unknown,
}

/// The most conjunctions a guard's normal form may have before step 1 gives up.
const MAX_CONJUNCTIONS: usize = 64;
/// The most boxes step 2 looks at.
const MAX_BOXES: usize = 1024;

/// Whether guards `a` and `b` can both hold in stage `stage`, whose index
/// is input `stage_input`.
pub fn overlap(cx: &Context<'_>, stage_input: u32, stage: usize, a: NodeId, b: NodeId) -> Overlap {
    let p = cx.program;
    let stage_node = p
        .nodes
        .iter()
        .position(|n| matches!(n.op, Op::Input { index } if index == stage_input))
        .map(|i| i as NodeId);
    let together = conjunctions(cx, stage_node, stage as f64, (a, true), (b, true));
    if together.as_ref().is_some_and(Vec::is_empty) {
        return Overlap::Exclusive;
    }
    // Each way both can hold narrows the box the search starts from; the
    // whole box is the last resort.
    let mut starts: Vec<Vec<Lit>> = together.unwrap_or_default();
    starts.truncate(MAX_STARTS);
    starts.push(Vec::new());
    let budget = MAX_BOXES / starts.len();
    for hint in &starts {
        if let Some(w) = witness(cx, stage_input, stage as f64, a, b, hint, budget) {
            return Overlap::Witness(w);
        }
    }
    Overlap::Unknown
}

/// The most conjunctions step 2 starts a search from.
const MAX_STARTS: usize = 3;

// ---- step 1: the proof ----------------------------------------------------

/// A set of numbers: an interval with open or closed ends, and NaN or not.
#[derive(Debug, Clone, Copy, PartialEq)]
struct NumSet {
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
    nan: bool,
}

impl NumSet {
    const ALL: NumSet = NumSet {
        lo: f64::NEG_INFINITY,
        lo_open: false,
        hi: f64::INFINITY,
        hi_open: false,
        nan: true,
    };

    fn of(i: Interval) -> NumSet {
        NumSet {
            lo: i.lo,
            lo_open: false,
            hi: i.hi,
            hi_open: false,
            nan: i.nan,
        }
    }

    fn numbers_empty(&self) -> bool {
        self.lo > self.hi || (self.lo == self.hi && (self.lo_open || self.hi_open))
    }

    fn is_empty(&self) -> bool {
        self.numbers_empty() && !self.nan
    }

    fn intersect(self, o: NumSet) -> NumSet {
        let (lo, lo_open) = match self.lo.partial_cmp(&o.lo) {
            Some(std::cmp::Ordering::Greater) => (self.lo, self.lo_open),
            Some(std::cmp::Ordering::Less) => (o.lo, o.lo_open),
            _ => (self.lo, self.lo_open || o.lo_open),
        };
        let (hi, hi_open) = match self.hi.partial_cmp(&o.hi) {
            Some(std::cmp::Ordering::Less) => (self.hi, self.hi_open),
            Some(std::cmp::Ordering::Greater) => (o.hi, o.hi_open),
            _ => (self.hi, self.hi_open || o.hi_open),
        };
        NumSet {
            lo,
            lo_open,
            hi,
            hi_open,
            nan: self.nan && o.nan,
        }
    }

    /// The values `x` for which `x OP c` is `holds`.
    fn comparison(op: BinaryOp, c: f64, holds: bool) -> NumSet {
        let (inf, neg) = (f64::INFINITY, f64::NEG_INFINITY);
        let set = |lo, lo_open, hi, hi_open, nan| NumSet {
            lo,
            lo_open,
            hi,
            hi_open,
            nan,
        };
        match (op, holds) {
            (BinaryOp::Lt, true) => set(neg, false, c, true, false),
            (BinaryOp::Le, true) => set(neg, false, c, false, false),
            (BinaryOp::Gt, true) => set(c, true, inf, false, false),
            (BinaryOp::Ge, true) => set(c, false, inf, false, false),
            (BinaryOp::Eq, true) => set(c, false, c, false, false),
            // NaN compares unequal (and unordered) to everything.
            (BinaryOp::Lt, false) => set(c, false, inf, false, true),
            (BinaryOp::Le, false) => set(c, true, inf, false, true),
            (BinaryOp::Gt, false) => set(neg, false, c, false, true),
            (BinaryOp::Ge, false) => set(neg, false, c, true, true),
            (BinaryOp::Ne, false) => set(c, false, c, false, false),
            // `x != c` and `not (x == c)`: every number but one, and NaN.
            _ => NumSet::ALL,
        }
    }
}

/// Which orderings of two quantities are possible: `<`, `=`, `>`, unordered.
const LT: u8 = 1;
const EQ: u8 = 2;
const GT: u8 = 4;
const UN: u8 = 8;

fn relation(op: BinaryOp, holds: bool) -> u8 {
    let r = match op {
        BinaryOp::Lt => LT,
        BinaryOp::Le => LT | EQ,
        BinaryOp::Gt => GT,
        BinaryOp::Ge => GT | EQ,
        BinaryOp::Eq => EQ,
        _ => LT | GT | UN,
    };
    if holds {
        r
    } else {
        (LT | EQ | GT | UN) ^ r
    }
}

/// The same comparison with its operands swapped.
fn flipped(op: BinaryOp) -> BinaryOp {
    match op {
        BinaryOp::Lt => BinaryOp::Gt,
        BinaryOp::Le => BinaryOp::Ge,
        BinaryOp::Gt => BinaryOp::Lt,
        BinaryOp::Ge => BinaryOp::Le,
        other => other,
    }
}

/// One constraint of a conjunction.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Lit {
    /// A scalar quantity lies in a set.
    Num(NodeId, NumSet),
    /// Two scalar quantities (the first the smaller id) are ordered so.
    Pair(NodeId, NodeId, u8),
    /// A bool quantity has one of these values (bit 1 false, bit 2 true).
    Bool(NodeId, u8),
    /// Nothing holds.
    False,
}

struct Normalizer<'c, 'a> {
    cx: &'c Context<'a>,
    /// One node per distinct quantity seen.
    reps: Vec<NodeId>,
}

impl Normalizer<'_, '_> {
    fn canon(&mut self, n: NodeId) -> NodeId {
        let p = self.cx.program;
        if let Some(&r) = self
            .reps
            .iter()
            .find(|&&r| same_value(p, r, n, SAME_VALUE_DEPTH))
        {
            return r;
        }
        self.reps.push(n);
        n
    }

    /// The value of a constant scalar node (params at their defaults).
    fn constant(&self, n: NodeId) -> Option<f64> {
        if !self.cx.deps.is_constant(n) {
            return None;
        }
        let i = self.cx.ranges.scalar(n);
        (i.is_point() && !i.nan).then_some(i.lo)
    }

    /// `node` (or its negation, when `!holds`) as a disjunction of
    /// conjunctions; `None` past [`MAX_CONJUNCTIONS`].
    fn dnf(&mut self, node: NodeId, holds: bool) -> Option<Vec<Vec<Lit>>> {
        let p = self.cx.program;
        match p.nodes[node as usize].op {
            Op::Unary {
                op: UnaryOp::Not,
                arg,
            } => self.dnf(arg, !holds),
            Op::Binary {
                op: op @ (BinaryOp::And | BinaryOp::Or),
                lhs,
                rhs,
            } => {
                let (l, r) = (self.dnf(lhs, holds)?, self.dnf(rhs, holds)?);
                // `a and b` holds, or `a or b` fails, when both sides do.
                if (op == BinaryOp::And) == holds {
                    let mut out = Vec::new();
                    for x in &l {
                        for y in &r {
                            out.push(x.iter().chain(y).copied().collect());
                            if out.len() > MAX_CONJUNCTIONS {
                                return None;
                            }
                        }
                    }
                    Some(out)
                } else {
                    let out: Vec<Vec<Lit>> = l.into_iter().chain(r).collect();
                    (out.len() <= MAX_CONJUNCTIONS).then_some(out)
                }
            }
            Op::Binary { op, lhs, rhs }
                if op.is_comparison()
                    && p.nodes[lhs as usize].ty == Type::Scalar
                    && p.nodes[rhs as usize].ty == Type::Scalar =>
            {
                Some(vec![vec![self.comparison(op, lhs, rhs, holds)]])
            }
            _ => {
                let b = self.cx.ranges.node(node).bool_set();
                match b.constant() {
                    Some(v) if v == holds => Some(vec![vec![]]),
                    Some(_) => Some(vec![]),
                    None => {
                        let n = self.canon(node);
                        Some(vec![vec![Lit::Bool(n, if holds { 2 } else { 1 })]])
                    }
                }
            }
        }
    }

    fn comparison(&mut self, op: BinaryOp, lhs: NodeId, rhs: NodeId, holds: bool) -> Lit {
        match (self.constant(lhs), self.constant(rhs)) {
            (Some(a), Some(b)) => {
                let v = match op {
                    BinaryOp::Lt => a < b,
                    BinaryOp::Le => a <= b,
                    BinaryOp::Gt => a > b,
                    BinaryOp::Ge => a >= b,
                    BinaryOp::Eq => a == b,
                    _ => a != b,
                };
                if v == holds {
                    Lit::Num(self.canon(lhs), NumSet::ALL)
                } else {
                    Lit::False
                }
            }
            (None, Some(c)) => Lit::Num(self.canon(lhs), NumSet::comparison(op, c, holds)),
            (Some(c), None) => Lit::Num(self.canon(rhs), NumSet::comparison(flipped(op), c, holds)),
            (None, None) => {
                let (a, b) = (self.canon(lhs), self.canon(rhs));
                if a == b {
                    // `x OP x`: equal, or unordered when NaN.
                    let r = relation(op, holds) & (EQ | UN);
                    return Lit::Pair(a, a, r);
                }
                if a < b {
                    Lit::Pair(a, b, relation(op, holds))
                } else {
                    Lit::Pair(b, a, relation(flipped(op), holds))
                }
            }
        }
    }

    /// Whether the literals can all hold (no quantity's constraints conflict).
    fn satisfiable(&self, lits: &[Lit]) -> bool {
        let mut nums: Vec<(NodeId, NumSet)> = Vec::new();
        let mut pairs: Vec<(NodeId, NodeId, u8)> = Vec::new();
        let mut bools: Vec<(NodeId, u8)> = Vec::new();
        for &lit in lits {
            match lit {
                Lit::False => return false,
                Lit::Num(n, s) => match nums.iter_mut().find(|(m, _)| *m == n) {
                    Some((_, t)) => *t = t.intersect(s),
                    None => {
                        let own = NumSet::of(self.cx.ranges.scalar(n));
                        nums.push((n, own.intersect(s)));
                    }
                },
                Lit::Pair(a, b, r) => match pairs.iter_mut().find(|(x, y, _)| (*x, *y) == (a, b)) {
                    Some((.., t)) => *t &= r,
                    None => pairs.push((a, b, r)),
                },
                Lit::Bool(n, v) => match bools.iter_mut().find(|(m, _)| *m == n) {
                    Some((_, t)) => *t &= v,
                    None => bools.push((n, v)),
                },
            }
        }
        nums.iter().all(|(_, s)| !s.is_empty())
            && pairs.iter().all(|&(.., r)| r != 0)
            && bools.iter().all(|&(_, v)| v != 0)
    }
}

/// Whether guard `b` holding in stage `stage` proves that guard `a` holds
/// too (by step 1's reasoning on `b and not a`): then the edge of `b`,
/// after `a`'s, is never taken.
pub fn implies(cx: &Context<'_>, stage_input: u32, stage: usize, b: NodeId, a: NodeId) -> bool {
    let stage_node = cx
        .program
        .nodes
        .iter()
        .position(|n| matches!(n.op, Op::Input { index } if index == stage_input))
        .map(|i| i as NodeId);
    conjunctions(cx, stage_node, stage as f64, (b, true), (a, false)).is_some_and(|c| c.is_empty())
}

/// Step 1: the ways node `a.0` being `a.1` and node `b.0` being `b.1` can
/// happen together, as the conjunctions of their normal forms whose
/// comparisons do not conflict (none: they never do). `None` when a
/// normal form is too large.
fn conjunctions(
    cx: &Context<'_>,
    stage_node: Option<NodeId>,
    stage: f64,
    a: (NodeId, bool),
    b: (NodeId, bool),
) -> Option<Vec<Vec<Lit>>> {
    let mut n = Normalizer {
        cx,
        reps: Vec::new(),
    };
    let here = stage_node.map(|s| {
        let s = n.canon(s);
        Lit::Num(s, NumSet::comparison(BinaryOp::Eq, stage, true))
    });
    let (da, db) = (n.dnf(a.0, a.1)?, n.dnf(b.0, b.1)?);
    let mut out = Vec::new();
    for x in &da {
        for y in &db {
            let lits: Vec<Lit> = x.iter().chain(y).chain(here.as_ref()).copied().collect();
            if n.satisfiable(&lits) {
                out.push(lits);
            }
        }
    }
    Some(out)
}

/// Where a quantity of a literal is an input's lane: the input and the lane.
fn input_lane(p: &Program, n: NodeId) -> Option<(u32, usize)> {
    match p.nodes[n as usize].op {
        Op::Input { index } if p.nodes[n as usize].ty == Type::Scalar => Some((index, 0)),
        Op::Component { arg, axis } => match p.nodes[arg as usize].op {
            Op::Input { index } => Some((index, axis as usize)),
            _ => None,
        },
        _ => None,
    }
}

// ---- step 2: the search ---------------------------------------------------

/// One lane of a box: numbers, or bools.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Lane {
    Num(f64, f64),
    Bool(BoolSet),
}

/// The values of the params, at their defaults (each default expression
/// over the params before it, as hosts resolve them).
pub(crate) fn param_values(p: &Program) -> Vec<Value> {
    let mut values: Vec<Value> = Vec::with_capacity(p.params.len());
    for param in &p.params {
        let v = eval::eval_constant(&p.nodes, &values, param.value)
            .unwrap_or_else(|| param.default.clone());
        values.push(v);
    }
    values
}

/// A number of `[lo, hi]` to try: the middle of a bounded interval, else
/// the point nearest zero.
fn pick(lo: f64, hi: f64) -> f64 {
    if lo.is_finite() && hi.is_finite() {
        lo + (hi - lo) / 2.0
    } else {
        0.0f64.clamp(lo, hi)
    }
}

/// Where to split `[lo, hi]`, for an interval with more than one number.
fn split_point(lo: f64, hi: f64) -> f64 {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) => lo + (hi - lo) / 2.0,
        (true, false) if lo >= 0.0 => lo * 2.0 + 1.0,
        (false, true) if hi <= 0.0 => hi * 2.0 - 1.0,
        _ => 0.0,
    }
}

/// The shortest decimal the messages print for `x`, if it reads back as a
/// number in `[lo, hi]`.
fn short(x: f64, lo: f64, hi: f64) -> f64 {
    match crate::fmt::num(x).parse::<f64>() {
        Ok(y) if lo <= y && y <= hi => y,
        _ => x,
    }
}

/// Step 2: inputs for which `a` and `b` are both true, with input
/// `stage_input` at `stage`.
fn witness(
    cx: &Context<'_>,
    stage_input: u32,
    stage: f64,
    a: NodeId,
    b: NodeId,
    hint: &[Lit],
    budget: usize,
) -> Option<Vec<(u32, Value)>> {
    let p = cx.program;
    let mut read: Vec<u32> = cx
        .deps
        .node(a)
        .inputs
        .union(&cx.deps.node(b).inputs)
        .copied()
        .collect();
    read.retain(|&i| i != stage_input);
    // Each input's set as the whole-program analysis has it (for a state:
    // the fixpoint), from the node that reads it.
    let mut start: Vec<Option<AbstractValue>> = vec![None; p.inputs.len()];
    for (id, node) in p.nodes.iter().enumerate() {
        if let Op::Input { index } = node.op {
            start[index as usize].get_or_insert_with(|| cx.ranges.nodes[id].clone());
        }
    }
    if (stage_input as usize) < start.len() {
        start[stage_input as usize] = Some(AbstractValue::Scalar(Interval::point(stage)));
    }
    let to_lanes = |v: &AbstractValue| -> Vec<Lane> {
        match v {
            AbstractValue::Bool(b) => vec![Lane::Bool(*b)],
            other => other
                .intervals()
                .iter()
                .map(|i| Lane::Num(i.lo, i.hi))
                .collect(),
        }
    };
    let mut first: Vec<Vec<Lane>> = read
        .iter()
        .map(|&i| {
            start[i as usize]
                .as_ref()
                .map(&to_lanes)
                .unwrap_or_default()
        })
        .collect();
    // The hint's constraints on inputs' lanes narrow the box (to their hull).
    for lit in hint {
        let Lit::Num(n, set) = *lit else {
            continue;
        };
        let Some((input, lane)) = input_lane(p, n) else {
            continue;
        };
        let Some(k) = read.iter().position(|&r| r == input) else {
            continue;
        };
        if let Some(Lane::Num(lo, hi)) = first[k].get_mut(lane) {
            if !set.numbers_empty() {
                *lo = lo.max(set.lo);
                *hi = hi.min(set.hi);
            }
        }
    }
    if first.iter().flatten().any(|l| match l {
        Lane::Num(lo, hi) => lo > hi || lo.is_nan() || hi.is_nan(),
        Lane::Bool(b) => *b == BoolSet::NONE,
    }) {
        return None;
    }
    let params = param_values(p);
    let (offsets, len) = eval::offsets(&p.nodes);
    let upto = a.max(b) as usize + 1;
    let mut vals = vec![0.0; len];
    // Inputs neither guard reads take any value: the middle of theirs.
    let fallback: Vec<Vec<f64>> = start
        .iter()
        .zip(&p.inputs)
        .map(|(v, input)| match v {
            Some(AbstractValue::Bool(b)) => vec![eval::lane_of(b.can_be_true)],
            Some(v) => v.intervals().iter().map(|i| pick(i.lo, i.hi)).collect(),
            None => vec![0.0; input.ty.width()],
        })
        .collect();
    let mut holds = |point: &[Vec<f64>]| -> bool {
        let input = |index: usize, out: &mut [f64]| {
            let lanes = match read.iter().position(|&r| r as usize == index) {
                Some(k) => &point[k],
                None if index == stage_input as usize => {
                    out.fill(stage);
                    return;
                }
                None => &fallback[index],
            };
            for (o, &x) in out.iter_mut().zip(lanes) {
                *o = x;
            }
        };
        let param = |index: usize, out: &mut [f64]| {
            out.copy_from_slice(&params[index].lanes());
        };
        for i in 0..upto {
            eval::eval_node(&p.nodes, &offsets, i, &mut vals, &input, &param);
        }
        vals[offsets[a as usize]] != 0.0 && vals[offsets[b as usize]] != 0.0
    };
    let mut stack: Vec<Vec<Vec<Lane>>> = vec![first];
    let mut boxes = 0;
    while let Some(bx) = stack.pop() {
        boxes += 1;
        if boxes > budget {
            return None;
        }
        let mut assumed = start.clone();
        for (k, &i) in read.iter().enumerate() {
            let ty = p.inputs[i as usize].ty;
            assumed[i as usize] = Some(match (ty, bx[k].as_slice()) {
                (Type::Bool, [Lane::Bool(b)]) => AbstractValue::Bool(*b),
                (Type::Scalar, [Lane::Num(lo, hi)]) => {
                    AbstractValue::Scalar(Interval::new(*lo, *hi))
                }
                (_, lanes) => AbstractValue::Vec(
                    lanes
                        .iter()
                        .map(|l| match l {
                            Lane::Num(lo, hi) => Interval::new(*lo, *hi),
                            Lane::Bool(_) => Interval::UNBOUNDED,
                        })
                        .collect(),
                ),
            });
        }
        let nodes = eval_nodes(p, ParamValues::Defaults, &assumed);
        let (ga, gb) = (nodes[a as usize].bool_set(), nodes[b as usize].bool_set());
        if !ga.can_be_true || !gb.can_be_true {
            continue;
        }
        // The box's point: short decimals if they keep both guards true.
        let exact: Vec<Vec<f64>> = bx
            .iter()
            .map(|lanes| {
                lanes
                    .iter()
                    .map(|l| match *l {
                        Lane::Num(lo, hi) => pick(lo, hi),
                        Lane::Bool(b) => eval::lane_of(b.can_be_true),
                    })
                    .collect()
            })
            .collect();
        let rounded: Vec<Vec<f64>> = bx
            .iter()
            .zip(&exact)
            .map(|(lanes, xs)| {
                lanes
                    .iter()
                    .zip(xs)
                    .map(|(l, &x)| match *l {
                        Lane::Num(lo, hi) => short(x, lo, hi),
                        Lane::Bool(_) => x,
                    })
                    .collect()
            })
            .collect();
        for point in [rounded, exact] {
            if holds(&point) {
                let values = read
                    .iter()
                    .zip(point)
                    .filter_map(|(&i, lanes)| {
                        Value::from_lanes(p.inputs[i as usize].ty, &lanes).map(|v| (i, v))
                    })
                    .collect();
                return Some(values);
            }
        }
        // Split the widest lane (a bool lane that can be both first).
        let mut best: Option<(usize, usize, f64)> = None;
        for (k, lanes) in bx.iter().enumerate() {
            for (l, lane) in lanes.iter().enumerate() {
                let width = match *lane {
                    Lane::Bool(b) if b == BoolSet::BOTH => f64::INFINITY,
                    Lane::Bool(_) => 0.0,
                    Lane::Num(lo, hi) if hi > lo => {
                        let w = hi - lo;
                        if w.is_finite() {
                            w
                        } else {
                            f64::MAX
                        }
                    }
                    Lane::Num(..) => 0.0,
                };
                if width > 0.0 && best.is_none_or(|(.., w)| width > w) {
                    best = Some((k, l, width));
                }
            }
        }
        let Some((k, l, _)) = best else {
            continue;
        };
        let halves = match bx[k][l] {
            Lane::Bool(_) => [
                Lane::Bool(BoolSet::exactly(true)),
                Lane::Bool(BoolSet::exactly(false)),
            ],
            Lane::Num(lo, hi) => {
                let m = split_point(lo, hi);
                // Too narrow to split: two neighbouring floats.
                if !(lo < m && m < hi) {
                    continue;
                }
                [Lane::Num(lo, m), Lane::Num(m, hi)]
            }
        };
        // Depth first, the lower half next: a witness in a thin region
        // (two points close to each other) needs small boxes, which a
        // breadth-first search reaches only past its budget.
        for half in halves.into_iter().rev() {
            let mut next = bx.clone();
            next[k][l] = half;
            stack.push(next);
        }
    }
    None
}
