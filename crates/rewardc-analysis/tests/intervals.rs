//! The interval analysis is sound: for inputs sampled inside their declared
//! ranges (ends, zeros and infinities included), the value the reference
//! interpreter computes for every node lies in the node's interval, and is
//! NaN only where NaN is flagged possible.
//!
//! Programs are random IR (every op, every type, random ranges, random
//! params) and every shipped reward. To observe every node, each is exposed
//! as an extra term: a scalar directly, a vec3 through its three components,
//! a bool through `if b then 1 else 0`; those wrappers are exact, so a value
//! outside its interval is a bug in the analysis of the node itself.

use proptest::prelude::*;
use rewardc_analysis::{analyze_with, AbstractValue, ParamValues, Ranges};
use rewardc_ir::{
    validate, Batch, BinaryOp, Input, Node, NodeId, Op, Param, Program, Range, StateColumn, Term,
    Type, UnaryOp, ValidProgram, Value, IR_VERSION,
};
use rewardc_ir::{MjpcNorm, Sigmoid};
use std::path::Path;

/// splitmix64: a small deterministic generator driven by proptest's seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len())]
    }
}

/// Numbers that make edges happen: zeros, ones, halves, large, tiny.
const NICE: &[f64] = &[
    0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 2.0, -2.0, 3.0, 0.05, -3.5, 10.0, 1e-3, 100.0, 1e300, -1e300,
    5e-324,
];
/// What an input without a range may be.
const WILD: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    -2.5,
    1e308,
    -1e308,
    f64::INFINITY,
    f64::NEG_INFINITY,
    5e-324,
    1e-200,
    7.25,
    -0.125,
];

fn nice_range(rng: &mut Rng) -> (f64, f64) {
    let (a, b) = (rng.pick(NICE), rng.pick(NICE));
    let (a, b) = if rng.chance(0.3) { (a, a) } else { (a, b) };
    if a <= b {
        (a, b)
    } else {
        (b, a)
    }
}

fn random_value(rng: &mut Rng, ty: Type) -> Value {
    match ty {
        Type::Scalar => Value::Scalar(rng.pick(WILD)),
        Type::Bool => Value::Bool(rng.chance(0.5)),
        Type::Vec(n) => Value::Vec((0..n).map(|_| rng.pick(WILD)).collect()),
    }
}

/// A random well-typed program.
fn random_program(rng: &mut Rng) -> Program {
    let mut p = Program {
        version: IR_VERSION,
        name: "random".into(),
        inputs: vec![],
        params: vec![],
        lets: vec![],
        success: None,
        terms: vec![],
        nodes: vec![],
        states: vec![],
        machines: vec![],
    };
    let push = |p: &mut Program, ty: Type, op: Op| -> NodeId {
        p.nodes.push(Node { ty, op });
        (p.nodes.len() - 1) as NodeId
    };
    for i in 0..1 + rng.below(4) {
        let ty = rng.pick(&[
            Type::Scalar,
            Type::Scalar,
            Type::VEC3,
            Type::VEC3,
            Type::Bool,
        ]);
        let range = match ty {
            Type::Bool => None,
            _ if rng.chance(0.25) => None,
            Type::Scalar => {
                let (lo, hi) = nice_range(rng);
                Some(Range {
                    lo: Value::Scalar(lo),
                    hi: Value::Scalar(hi),
                })
            }
            Type::Vec(n) => {
                let lanes: Vec<(f64, f64)> = (0..n).map(|_| nice_range(rng)).collect();
                Some(Range {
                    lo: Value::Vec(lanes.iter().map(|l| l.0).collect()),
                    hi: Value::Vec(lanes.iter().map(|l| l.1).collect()),
                })
            }
        };
        p.inputs.push(Input {
            name: format!("in{i}"),
            ty,
            range,
            source: None,
            prev_of: None,
            init: None,
        });
        push(&mut p, ty, Op::Input { index: i as u32 });
    }
    for i in 0..rng.below(3) {
        let ty = rng.pick(&[Type::Scalar, Type::VEC3, Type::Bool]);
        let default = random_value(rng, ty);
        let value = push(
            &mut p,
            ty,
            Op::Const {
                value: default.clone(),
            },
        );
        p.params.push(Param {
            name: format!("p{i}"),
            ty,
            default,
            value,
        });
        push(&mut p, ty, Op::Param { index: i as u32 });
    }
    for _ in 0..rng.below(3) {
        let ty = rng.pick(&[Type::Scalar, Type::VEC3]);
        let v = match ty {
            Type::Scalar => Value::Scalar(rng.pick(NICE)),
            _ => Value::Vec((0..3).map(|_| rng.pick(NICE)).collect()),
        };
        push(&mut p, ty, Op::Const { value: v });
    }
    let of = |p: &Program, ty: Type| -> Vec<NodeId> {
        (0..p.nodes.len() as NodeId)
            .filter(|&i| p.nodes[i as usize].ty == ty && !is_param_value(p, i))
            .collect()
    };
    for _ in 0..4 + rng.below(24) {
        let (s, v, b) = (of(&p, Type::Scalar), of(&p, Type::VEC3), of(&p, Type::Bool));
        let num = |rng: &mut Rng| -> Option<NodeId> {
            match (s.is_empty(), v.is_empty()) {
                (true, true) => None,
                (false, true) => Some(rng.pick(&s)),
                (true, false) => Some(rng.pick(&v)),
                _ => Some(if rng.chance(0.5) {
                    rng.pick(&s)
                } else {
                    rng.pick(&v)
                }),
            }
        };
        let ty_of = |id: NodeId| p.nodes[id as usize].ty;
        let made: Option<(Type, Op)> = match rng.below(9) {
            0 | 1 => num(rng).map(|a| {
                let op = rng.pick(UnaryOp::NUMERIC);
                (ty_of(a), Op::Unary { op, arg: a })
            }),
            2 | 3 => num(rng).and_then(|a| {
                let op = rng.pick(&[
                    BinaryOp::Add,
                    BinaryOp::Sub,
                    BinaryOp::Mul,
                    BinaryOp::Div,
                    BinaryOp::Min,
                    BinaryOp::Max,
                    BinaryOp::Atan2,
                ]);
                let b = if rng.chance(0.5) { num(rng)? } else { a };
                let ty = if ty_of(a) == Type::VEC3 || ty_of(b) == Type::VEC3 {
                    Type::VEC3
                } else {
                    Type::Scalar
                };
                Some((ty, Op::Binary { op, lhs: a, rhs: b }))
            }),
            4 if !s.is_empty() => {
                let (a, c) = (rng.pick(&s), rng.pick(&s));
                match rng.below(3) {
                    0 => Some((
                        Type::Scalar,
                        Op::Binary {
                            op: BinaryOp::Pow,
                            lhs: a,
                            rhs: c,
                        },
                    )),
                    _ => {
                        let op = rng.pick(&[
                            BinaryOp::Lt,
                            BinaryOp::Le,
                            BinaryOp::Gt,
                            BinaryOp::Ge,
                            BinaryOp::Eq,
                            BinaryOp::Ne,
                        ]);
                        Some((Type::Bool, Op::Binary { op, lhs: a, rhs: c }))
                    }
                }
            }
            5 if !v.is_empty() => {
                let a = rng.pick(&v);
                match rng.below(9) {
                    5..=7 => Some((
                        Type::Scalar,
                        Op::Unary {
                            op: rng.pick(&[
                                UnaryOp::MaxOf,
                                UnaryOp::MinOf,
                                UnaryOp::Mean,
                                UnaryOp::NormInf,
                            ]),
                            arg: a,
                        },
                    )),
                    8 => Some((
                        Type::Bool,
                        Op::Unary {
                            op: UnaryOp::Finite,
                            arg: a,
                        },
                    )),
                    0 => Some((
                        Type::Scalar,
                        Op::Unary {
                            op: UnaryOp::Norm,
                            arg: a,
                        },
                    )),
                    1 => Some((
                        Type::Scalar,
                        Op::Unary {
                            op: UnaryOp::Norm1,
                            arg: a,
                        },
                    )),
                    2 => Some((
                        Type::Scalar,
                        Op::Unary {
                            op: UnaryOp::Sum,
                            arg: a,
                        },
                    )),
                    3 => Some((
                        Type::Scalar,
                        Op::Binary {
                            op: BinaryOp::Dot,
                            lhs: a,
                            rhs: rng.pick(&v),
                        },
                    )),
                    _ => Some((
                        Type::Scalar,
                        Op::Component {
                            arg: a,
                            axis: rng.below(3) as u16,
                        },
                    )),
                }
            }
            6 if !b.is_empty() => {
                let c = rng.pick(&b);
                match rng.below(4) {
                    0 => Some((
                        Type::Bool,
                        Op::Unary {
                            op: UnaryOp::Not,
                            arg: c,
                        },
                    )),
                    1 => Some((
                        Type::Bool,
                        Op::Binary {
                            op: rng.pick(&[BinaryOp::And, BinaryOp::Or]),
                            lhs: c,
                            rhs: rng.pick(&b),
                        },
                    )),
                    _ => {
                        let pool = rng.pick(&[&s, &v, &b]);
                        if pool.is_empty() {
                            None
                        } else {
                            let (t, o) = (rng.pick(pool), rng.pick(pool));
                            Some((
                                ty_of(t),
                                Op::Select {
                                    cond: c,
                                    then: t,
                                    otherwise: o,
                                },
                            ))
                        }
                    }
                }
            }
            // dm_control's tolerance and the mjpc norms: compound ops whose
            // bounds come from running them on intervals.
            8 if !s.is_empty() => {
                let pool = if v.is_empty() || rng.chance(0.5) {
                    &s
                } else {
                    &v
                };
                let x = rng.pick(pool);
                if rng.chance(0.5) {
                    Some((
                        ty_of(x),
                        Op::Tolerance {
                            sigmoid: rng.pick(&Sigmoid::ALL),
                            x,
                            lo: rng.pick(&s),
                            hi: rng.pick(&s),
                            margin: rng.pick(&s),
                            value_at_margin: rng.pick(&s),
                        },
                    ))
                } else {
                    let norm = rng.pick(&MjpcNorm::ALL);
                    let params = (0..norm.param_count()).map(|_| rng.pick(&s)).collect();
                    Some((
                        Type::Scalar,
                        Op::Norm {
                            norm,
                            arg: x,
                            params,
                        },
                    ))
                }
            }
            7 if !s.is_empty() => Some((
                Type::VEC3,
                Op::MakeVec3 {
                    x: rng.pick(&s),
                    y: rng.pick(&s),
                    z: rng.pick(&s),
                },
            )),
            _ => None,
        };
        if let Some((ty, op)) = made {
            push(&mut p, ty, op);
        }
    }
    let b = of(&p, Type::Bool);
    if !b.is_empty() && rng.chance(0.7) {
        p.success = Some(rng.pick(&b));
    }
    let s = of(&p, Type::Scalar);
    let first = if s.is_empty() {
        push(
            &mut p,
            Type::Scalar,
            Op::Const {
                value: Value::Scalar(1.0),
            },
        )
    } else {
        rng.pick(&s)
    };
    p.terms.push(Term {
        name: "t0".into(),
        value: first,
        potential: None,
    });
    p
}

/// A node that is only a param's default value (not part of a transition).
fn is_param_value(p: &Program, id: NodeId) -> bool {
    p.params.iter().any(|q| q.value == id)
}

/// `program` with every node exposed as a term (see the module comment).
/// Returns it and, per extra term, the node and lane it shows.
fn expose(program: &Program) -> (Program, Vec<(NodeId, usize)>) {
    let mut p = program.clone();
    let mut shown = Vec::new();
    let n = p.nodes.len() as NodeId;
    for id in 0..n {
        if is_param_value(program, id) {
            continue;
        }
        let ty = p.nodes[id as usize].ty;
        let mut add = |p: &mut Program, op: Op, lane: usize| {
            p.nodes.push(Node {
                ty: Type::Scalar,
                op,
            });
            let value = (p.nodes.len() - 1) as NodeId;
            p.terms.push(Term {
                name: format!("node{id}_{lane}"),
                value,
                potential: None,
            });
            shown.push((id, lane));
        };
        match ty {
            Type::Scalar => {
                p.terms.push(Term {
                    name: format!("node{id}"),
                    value: id,
                    potential: None,
                });
                shown.push((id, 0));
            }
            Type::Vec(n) => {
                for axis in 0..n {
                    add(&mut p, Op::Component { arg: id, axis }, axis as usize);
                }
            }
            Type::Bool => {
                p.nodes.push(Node {
                    ty: Type::Scalar,
                    op: Op::Const {
                        value: Value::Scalar(1.0),
                    },
                });
                let one = (p.nodes.len() - 1) as NodeId;
                p.nodes.push(Node {
                    ty: Type::Scalar,
                    op: Op::Const {
                        value: Value::Scalar(0.0),
                    },
                });
                let zero = (p.nodes.len() - 1) as NodeId;
                add(
                    &mut p,
                    Op::Select {
                        cond: id,
                        then: one,
                        otherwise: zero,
                    },
                    0,
                );
            }
        }
    }
    (p, shown)
}

/// One sample of each input inside its range: often an end, a zero or a wild value.
fn sample(rng: &mut Rng, program: &Program, index: usize) -> Vec<f64> {
    let input = &program.inputs[index];
    let lane = |rng: &mut Rng, k: usize| -> f64 {
        let Some(r) = &input.range else {
            return if rng.chance(0.6) {
                rng.pick(WILD)
            } else {
                (rng.unit() - 0.5) * 10.0
            };
        };
        // A vector's bounds may be scalars, the same for every component.
        let at = |v: Vec<f64>| v[k.min(v.len() - 1)];
        let (lo, hi) = (at(r.lo.lanes()), at(r.hi.lanes()));
        let x = match rng.below(6) {
            0 => lo,
            1 => hi,
            2 => 0.0,
            3 => rng.pick(NICE),
            _ => lo + (hi - lo) * rng.unit(),
        };
        if x.is_finite() && lo <= x && x <= hi {
            x
        } else {
            lo
        }
    };
    match input.ty {
        Type::Bool => vec![if rng.chance(0.5) { 1.0 } else { 0.0 }],
        t => (0..t.width()).map(|k| lane(rng, k)).collect(),
    }
}

/// For an input holding a state's old value: its node, and whether the state is a machine's
/// stage index.
fn state_input(program: &Program, index: usize) -> Option<(NodeId, bool)> {
    let slot = program
        .states
        .iter()
        .position(|s| s.slot as usize == index)?;
    let node = program
        .nodes
        .iter()
        .position(|n| matches!(n.op, Op::Input { index: i } if i as usize == index))?;
    let stage = program.machines.iter().any(|m| m.state as usize == slot);
    Some((node as NodeId, stage))
}

/// A value inside `set` (an input node's range): its bounds, zero, or between them; a stage
/// index when `stage`. An unbounded side is drawn as the free inputs are.
fn sample_inside(rng: &mut Rng, set: &AbstractValue, stage: bool) -> Vec<f64> {
    let mut lane = |i: &rewardc_analysis::Interval| -> f64 {
        let free = if rng.chance(0.6) {
            rng.pick(WILD)
        } else {
            (rng.unit() - 0.5) * 10.0
        };
        let (lo, hi) = (i.lo, i.hi);
        let x = match rng.below(4) {
            0 => lo,
            1 => hi,
            2 => 0.0,
            _ if lo.is_finite() && hi.is_finite() => lo + (hi - lo) * rng.unit(),
            _ => free,
        };
        let x = if stage { x.round() } else { x };
        if x.is_finite() && i.contains(x) {
            x
        } else if lo.is_finite() {
            lo
        } else if hi.is_finite() {
            hi
        } else {
            free
        }
    };
    match set {
        AbstractValue::Scalar(i) => vec![lane(i)],
        AbstractValue::Vec(lanes) => lanes.iter().map(&mut lane).collect(),
        AbstractValue::Bool(b) => vec![match (b.can_be_false, b.can_be_true) {
            (true, true) => f64::from(u8::from(rng.chance(0.5))),
            (false, true) => 1.0,
            _ => 0.0,
        }],
    }
}

fn inside(v: f64, set: &AbstractValue, lane: usize) -> bool {
    match set {
        AbstractValue::Scalar(i) => i.contains(v),
        AbstractValue::Vec(l) => l[lane].contains(v),
        // Exposed as `if b then 1 else 0`.
        AbstractValue::Bool(b) => b.contains(v == 1.0),
    }
}

/// Evaluates `rows` random transitions and checks every exposed node, every
/// term and the total against `ranges`.
fn check_rows(
    rng: &mut Rng,
    valid: &ValidProgram,
    params: &[Value],
    sets: &[(&str, Ranges)],
    shown: &[(NodeId, usize)],
    rows: usize,
) -> Result<(), String> {
    let p = valid.program();
    // A state's old value is one its `init` and `next` produce (the host feeds back what the
    // kernel returned): the analysis's fixpoint range for it, under the params evaluated with
    // (the first set's), and for a machine a stage's index. Elsewhere the inputs are free.
    let reachable = &sets[0].1;
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); p.inputs.len()];
    for _ in 0..rows {
        for (i, col) in columns.iter_mut().enumerate() {
            col.extend(match state_input(p, i) {
                Some((node, stage)) => sample_inside(rng, reachable.node(node), stage),
                None => sample(rng, p, i),
            });
        }
    }
    let bools: Vec<Vec<u8>> = columns
        .iter()
        .map(|c| c.iter().map(|&x| u8::from(x != 0.0)).collect())
        .collect();

    let flat: Vec<f64> = params.iter().flat_map(Value::lanes).collect();
    let ev = rewardc_interp::evaluate(
        valid,
        &flat,
        &Batch::of_inputs(&p.inputs, rows, &columns, &bools),
    )
    .map_err(|e| e.to_string())?;
    for (what, ranges) in sets {
        for row in 0..rows {
            let inputs = || {
                p.inputs
                    .iter()
                    .enumerate()
                    .map(|(i, inp)| {
                        let w = inp.ty.width();
                        format!("{} = {:?}", inp.name, &columns[i][row * w..row * w + w])
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            for (k, term) in p.terms.iter().enumerate() {
                let v = ev.terms[k][row];
                if !ranges.terms[k].contains(v) {
                    return Err(format!(
                        "{what}: term `{}` = {v:?} outside {:?} for {}",
                        term.name,
                        ranges.terms[k],
                        inputs()
                    ));
                }
            }
            for (k, &(id, lane)) in shown.iter().enumerate() {
                let t = p.terms.len() - shown.len() + k;
                let v = ev.terms[t][row];
                if !inside(v, ranges.node(id), lane) {
                    return Err(format!(
                        "{what}: node {id} {:?} lane {lane} = {v:?} outside {:?} for {}",
                        p.nodes[id as usize].op,
                        ranges.node(id),
                        inputs()
                    ));
                }
            }
            if !ranges.total.contains(ev.total[row]) {
                return Err(format!(
                    "{what}: total = {:?} outside {:?} for {}",
                    ev.total[row],
                    ranges.total,
                    inputs()
                ));
            }
            if let (Some(s), Some(set)) = (&ev.success, ranges.success) {
                if !set.contains(s[row] != 0) {
                    return Err(format!(
                        "{what}: success = {} outside {set:?} for {}",
                        s[row],
                        inputs()
                    ));
                }
            }
            // The states' ranges are an invariant: from old values inside them, the new values
            // stay inside (what makes drawing the old values from them sound).
            for (k, state) in p.states.iter().enumerate() {
                let Some((node, _)) = state_input(p, state.slot as usize) else {
                    continue;
                };
                let w = state.ty.width();
                let values: Vec<f64> = match &ev.states[k] {
                    StateColumn::Lanes(v) => v[row * w..row * w + w].to_vec(),
                    StateColumn::Bool(v) => vec![f64::from(v[row])],
                };
                for (lane, &v) in values.iter().enumerate() {
                    if !inside(v, ranges.node(node), lane) {
                        return Err(format!(
                            "{what}: state `{}` lane {lane} becomes {v:?}, outside its range {:?}, for {}",
                            state.name,
                            ranges.node(node),
                            inputs()
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Checks a program with its defaults, with random param values, and with
/// params unknown.
fn check_program(rng: &mut Rng, program: &Program, rounds: usize) -> Result<(), String> {
    let (exposed, shown) = expose(program);
    let valid = validate(exposed).map_err(|e| format!("generated IR is invalid: {e}"))?;
    let defaults: Vec<Value> = program.params.iter().map(|q| q.default.clone()).collect();
    let unknown = analyze_with(&valid, ParamValues::Unknown);
    for round in 0..rounds {
        let params: Vec<Value> = if round == 0 {
            defaults.clone()
        } else {
            program
                .params
                .iter()
                .map(|q| random_value(rng, q.ty))
                .collect()
        };
        let given = analyze_with(&valid, ParamValues::Given(&params));
        check_rows(
            rng,
            &valid,
            &params,
            &[("given params", given), ("unknown params", unknown.clone())],
            &shown,
            32,
        )?;
    }
    // The original program's own total, as shipped.
    let original = validate(program.clone()).map_err(|e| e.to_string())?;
    let ranges = analyze_with(&original, ParamValues::Defaults);
    check_rows(rng, &original, &defaults, &[("original", ranges)], &[], 32)
}

proptest! {
    // PROPTEST_CASES=100000 for a long run.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(2000),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_programs_stay_inside_their_intervals(seed in any::<u64>()) {
        let mut rng = Rng(seed);
        let program = random_program(&mut rng);
        if let Err(e) = check_program(&mut rng, &program, 3) {
            prop_assert!(false, "seed {seed}: {e}\n{}", program.to_json_pretty());
        }
    }
}

#[test]
fn shipped_rewards_stay_inside_their_intervals() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rewards");
    let mut files = Vec::new();
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "reward") {
                files.push(p);
            }
        }
    }
    files.sort();
    let mut checked = 0;
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let source =
            rewardc_diagnostics::SourceFile::new(path.display().to_string(), text.as_str());
        let Ok(file) = rewardc_syntax::parse(&text) else {
            continue;
        };
        // A reward another change is still being built for may not check yet.
        let Ok(c) = rewardc_check::check(&file, &source) else {
            continue;
        };
        let mut rng = Rng(0x5eed ^ checked as u64);
        check_program(&mut rng, c.program.program(), 20)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        checked += 1;
    }
    assert!(checked >= 4, "the paper's rewards are missing");
}

/// The analysis is also tight where it matters: the paper's ranges.
#[test]
fn paper_ranges_are_tight() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rewards/paper/axes_priority.reward");
    let text = std::fs::read_to_string(path).unwrap();
    let source = rewardc_diagnostics::SourceFile::new("axes_priority.reward", text.as_str());
    let file = rewardc_syntax::parse(&text).unwrap();
    let c = rewardc_check::check(&file, &source).unwrap();
    let r = rewardc_analysis::analyze(&c.program);
    let p = c.program.program();
    let axes = p.terms.iter().position(|t| t.name == "axes").unwrap();
    // -(10 * 0.6 + 5 * 0.9 + 1 * 0.55), attained at opposite corners of the box.
    assert!(
        (r.terms[axes].lo + 11.05).abs() < 1e-9 && r.terms[axes].hi == 0.0,
        "{:?}",
        r.terms[axes]
    );
    let sparse = p.terms.iter().position(|t| t.name == "sparse").unwrap();
    assert_eq!((r.terms[sparse].lo, r.terms[sparse].hi), (-1.0, 0.0));
    let d = r.scalar(p.lets[0].value);
    assert_eq!(d.lo, 0.0);
    assert!((d.hi - (0.6f64.powi(2) + 0.9f64.powi(2) + 0.55f64.powi(2)).sqrt()).abs() < 1e-9);
    let s = r.success.unwrap();
    assert!(s.can_be_true && s.can_be_false);
}
