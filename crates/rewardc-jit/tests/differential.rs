//! The JIT against the interpreter, bit for bit, on generated programs.
//!
//! A [`Recipe`] is a list of choices that [`build`] turns into a well-typed
//! program (every op kind, every unary and binary op, scalar/vec3
//! broadcasting, nested selects, bool inputs and params, several terms,
//! with or without success); the batches draw from a pool of IEEE edge
//! cases. Each generated program is compiled once and evaluated on several
//! prefixes of its batch, so odd tails and empty batches are covered too.

mod common;

use common::*;
use proptest::prelude::*;
use rewardc_ir::{BinaryOp, NodeId, Type, UnaryOp, Value};

/// Values where IEEE arithmetic has its corner cases, and a few small exact ones.
const SPECIAL: &[f64] = &[
    0.0,
    -0.0,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    -f64::NAN,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -2.5e-310,
    1e300,
    -1e-300,
    1e-8,
    1.0,
    -1.0,
    0.5,
    2.0,
    -2.0,
    3.0,
    0.05,
    710.0,
    -745.5,
    1e16,
];

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::sample::select(SPECIAL),
        3 => -4.0f64..4.0,
        1 => any::<f64>(),
        1 => any::<u64>().prop_map(f64::from_bits),
    ]
}

fn byte() -> impl Strategy<Value = u8> {
    prop_oneof![3 => prop::sample::select(&[0u8, 1][..]), 1 => any::<u8>()]
}

/// One generated node: `kind` picks the op family, `k` the op and shapes,
/// `a`, `b`, `c` the operands (mostly recent nodes, so expressions nest).
#[derive(Debug, Clone)]
struct Step {
    kind: u8,
    k: u8,
    a: u16,
    b: u16,
    c: u16,
}

#[derive(Debug, Clone)]
struct Recipe {
    inputs: Vec<Type>,
    params: Vec<(Type, [f64; 3])>,
    steps: Vec<Step>,
    terms: Vec<u16>,
    success: Option<u16>,
}

fn ty() -> impl Strategy<Value = Type> {
    prop::sample::select(&[Type::Scalar, Type::Bool, Type::Vec3][..])
}

fn recipe(max_steps: usize) -> impl Strategy<Value = Recipe> {
    let step = (
        any::<u8>(),
        any::<u8>(),
        any::<u16>(),
        any::<u16>(),
        any::<u16>(),
    )
        .prop_map(|(kind, k, a, b, c)| Step { kind, k, a, b, c });
    (
        prop::collection::vec(ty(), 0..5),
        prop::collection::vec((ty(), [number(), number(), number()]), 0..4),
        prop::collection::vec(step, 1..max_steps),
        prop::collection::vec(any::<u16>(), 1..4),
        prop::option::of(any::<u16>()),
    )
        .prop_map(|(inputs, params, steps, terms, success)| Recipe {
            inputs,
            params,
            steps,
            terms,
            success,
        })
}

/// The nodes built so far, by type.
struct Pools {
    b: Builder,
    scalar: Vec<NodeId>,
    bool: Vec<NodeId>,
    vec3: Vec<NodeId>,
}

impl Pools {
    fn add(&mut self, id: NodeId) -> NodeId {
        match self.b.ty(id) {
            Type::Scalar => self.scalar.push(id),
            Type::Bool => self.bool.push(id),
            Type::Vec3 => self.vec3.push(id),
        }
        id
    }

    /// A node of type `ty`, mostly one of the last few (so chains get deep);
    /// a new constant if there is none yet.
    fn pick(&mut self, ty: Type, r: u16) -> NodeId {
        let pool = match ty {
            Type::Scalar => &self.scalar,
            Type::Bool => &self.bool,
            Type::Vec3 => &self.vec3,
        };
        if pool.is_empty() {
            let x = |k: u16| SPECIAL[(r as usize + k as usize) % SPECIAL.len()];
            let value = match ty {
                Type::Scalar => Value::Scalar(x(0)),
                Type::Bool => Value::Bool(r & 1 == 0),
                Type::Vec3 => Value::Vec3([x(0), x(7), x(13)]),
            };
            let id = self.b.constant(value);
            return self.add(id);
        }
        let r = r as usize;
        if r & 3 != 0 {
            pool[pool.len() - 1 - (r / 4) % pool.len().min(4)]
        } else {
            pool[(r / 4) % pool.len()]
        }
    }

    fn numeric(&mut self, vec3: bool, r: u16) -> NodeId {
        self.pick(if vec3 { Type::Vec3 } else { Type::Scalar }, r)
    }
}

const UNARY: &[UnaryOp] = &[
    UnaryOp::Neg,
    UnaryOp::Abs,
    UnaryOp::Sqrt,
    UnaryOp::Exp,
    UnaryOp::Log,
    UnaryOp::Tanh,
    UnaryOp::Step,
];
const ARITH: &[BinaryOp] = &[
    BinaryOp::Add,
    BinaryOp::Sub,
    BinaryOp::Mul,
    BinaryOp::Div,
    BinaryOp::Min,
    BinaryOp::Max,
];
const COMPARE: &[BinaryOp] = &[
    BinaryOp::Lt,
    BinaryOp::Le,
    BinaryOp::Gt,
    BinaryOp::Ge,
    BinaryOp::Eq,
    BinaryOp::Ne,
];
const REDUCE: &[UnaryOp] = &[UnaryOp::Norm, UnaryOp::Norm1, UnaryOp::Sum];

fn build(r: &Recipe) -> rewardc_ir::ValidProgram {
    let mut p = Pools {
        b: Builder::new("generated"),
        scalar: vec![],
        bool: vec![],
        vec3: vec![],
    };
    for (i, &ty) in r.inputs.iter().enumerate() {
        let id = p.b.input(&format!("in{i}"), ty);
        p.add(id);
    }
    for (i, &(ty, v)) in r.params.iter().enumerate() {
        let default = match ty {
            Type::Scalar => Value::Scalar(v[0]),
            Type::Bool => Value::Bool(v[0] < 0.5),
            Type::Vec3 => Value::Vec3(v),
        };
        let id = p.b.param(&format!("p{i}"), default);
        p.add(id);
    }
    for s in &r.steps {
        let k = s.k as usize;
        let id = match s.kind % 12 {
            0 => {
                let x = p.numeric(k & 16 != 0, s.a);
                p.b.unary(UNARY[k % UNARY.len()], x)
            }
            1 => {
                let x = p.pick(Type::Bool, s.a);
                p.b.unary(UnaryOp::Not, x)
            }
            2 => {
                let x = p.pick(Type::Vec3, s.a);
                p.b.unary(REDUCE[k % REDUCE.len()], x)
            }
            // Arithmetic is the bulk of real rewards: two kinds of six.
            3 | 4 => {
                let shape = k / ARITH.len();
                let x = p.numeric(shape & 1 != 0, s.a);
                let y = p.numeric(shape & 2 != 0, s.b);
                p.b.binary(ARITH[k % ARITH.len()], x, y)
            }
            5 => {
                let (x, y) = (p.pick(Type::Scalar, s.a), p.pick(Type::Scalar, s.b));
                p.b.binary(BinaryOp::Pow, x, y)
            }
            6 => {
                let (x, y) = (p.pick(Type::Scalar, s.a), p.pick(Type::Scalar, s.b));
                p.b.binary(COMPARE[k % COMPARE.len()], x, y)
            }
            7 => {
                let (x, y) = (p.pick(Type::Bool, s.a), p.pick(Type::Bool, s.b));
                let op = if k & 1 == 0 {
                    BinaryOp::And
                } else {
                    BinaryOp::Or
                };
                p.b.binary(op, x, y)
            }
            8 => {
                let (x, y) = (p.pick(Type::Vec3, s.a), p.pick(Type::Vec3, s.b));
                p.b.binary(BinaryOp::Dot, x, y)
            }
            9 => {
                let ty = [Type::Scalar, Type::Bool, Type::Vec3][k % 3];
                let cond = p.pick(Type::Bool, s.c);
                let (x, y) = (p.pick(ty, s.a), p.pick(ty, s.b));
                p.b.select(cond, x, y)
            }
            10 => {
                if k & 1 == 0 {
                    let x = p.pick(Type::Vec3, s.a);
                    p.b.component(x, (k / 2 % 3) as u8)
                } else {
                    let x = p.pick(Type::Scalar, s.a);
                    let y = p.pick(Type::Scalar, s.b);
                    let z = p.pick(Type::Scalar, s.c);
                    p.b.make_vec3(x, y, z)
                }
            }
            _ => {
                let x = |r: u16| SPECIAL[r as usize % SPECIAL.len()];
                let value = match k % 3 {
                    0 => Value::Scalar(x(s.a)),
                    1 => Value::Bool(s.a % 2 == 0),
                    _ => Value::Vec3([x(s.a), x(s.b), x(s.c)]),
                };
                p.b.constant(value)
            }
        };
        p.add(id);
    }
    for (i, &t) in r.terms.iter().enumerate() {
        let id = p.pick(Type::Scalar, t);
        p.b.term(&format!("t{i}"), id);
    }
    if let Some(s) = r.success {
        let id = p.pick(Type::Bool, s);
        p.b.success(id);
    }
    p.b.finish()
}

/// A program, a batch of `n` rows for it, and a params array (the defaults,
/// or arbitrary values, bool lanes included).
fn case(max_steps: usize) -> impl Strategy<Value = (Recipe, usize, Vec<Data>, Option<Vec<f64>>)> {
    (recipe(max_steps), prop_oneof![Just(33usize), 0usize..40]).prop_flat_map(|(r, n)| {
        let columns: Vec<BoxedStrategy<Data>> = r
            .inputs
            .iter()
            .map(|ty| match ty {
                Type::Scalar => prop::collection::vec(number(), n)
                    .prop_map(Data::Scalar)
                    .boxed(),
                Type::Bool => prop::collection::vec(byte(), n)
                    .prop_map(Data::Bool)
                    .boxed(),
                Type::Vec3 => prop::collection::vec(number(), 3 * n)
                    .prop_map(Data::Vec3)
                    .boxed(),
            })
            .collect();
        let lanes: usize = r.params.iter().map(|(ty, _)| ty.width()).sum();
        let params = prop::option::of(prop::collection::vec(number(), lanes));
        (Just(r), Just(n), columns, params)
    })
}

/// The first `n` rows of every column.
fn prefix(data: &[Data], n: usize) -> Vec<Data> {
    data.iter()
        .map(|d| match d {
            Data::Scalar(v) => Data::Scalar(v[..n].to_vec()),
            Data::Bool(v) => Data::Bool(v[..n].to_vec()),
            Data::Vec3(v) => Data::Vec3(v[..3 * n].to_vec()),
        })
        .collect()
}

fn check(recipe: &Recipe, n: usize, data: &[Data], params: &Option<Vec<f64>>) {
    let program = build(recipe);
    let params = params.clone().unwrap_or_else(|| program.default_params());
    let kernel = rewardc_jit::compile(&program).expect("valid IR compiles");
    let mut sizes = vec![0, 1, 2, 7, n];
    sizes.retain(|&s| s <= n);
    sizes.dedup();
    for rows in sizes {
        let data = prefix(data, rows);
        let batch = batch(rows, &data);
        let want =
            rewardc_interp::evaluate(&program, &params, &batch).expect("interpreter accepts");
        let got = kernel.evaluate(&params, &batch).expect("JIT accepts");
        assert!(
            want.bit_eq(&got),
            "JIT differs from the interpreter on {rows} rows\nprogram: {}\nparams: {params:?}\n\
             inputs: {data:?}\ninterpreter: {want:?}\njit: {got:?}",
            program.program().to_json_pretty()
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    #[test]
    fn jit_matches_interpreter((recipe, n, data, params) in case(40)) {
        check(&recipe, n, &data, &params);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Long programs: deep nesting and more live values than registers.
    #[test]
    fn jit_matches_interpreter_on_long_programs((recipe, n, data, params) in case(250)) {
        check(&recipe, n, &data, &params);
    }
}
