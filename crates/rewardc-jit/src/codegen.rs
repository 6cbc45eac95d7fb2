//! Lowering a [`ValidProgram`] to one cranelift function: the batch kernel.
//!
//! Every value is computed for two transitions at once, in the lanes of
//! `f64x2` registers: a scalar is one `f64x2`, a bool an `i64x2` mask (all
//! ones is true; what vector comparisons produce and `bitselect` takes), a
//! `vecN` N `f64x2`, either one per component ([`Val::Vec`]) or, straight
//! from memory, the 2N f64 of the two rows in their stored order
//! ([`Val::Rows`]). Lane-wise ops work on either form alike; only
//! reductions, components and mixing with a per-component operand
//! rearrange a `Rows`, so `abs(grip - goal)` costs no shuffle, and a wide
//! vector streams through the loop as N loads and N lane ops per op.
//!
//! Each lane op is the IEEE operation `rewardc_ir::ops` performs on one
//! f64, so each lane gives the interpreter's result bit for bit:
//!
//! - `fmin`/`fmax` are CLIF's IEEE 754-2019 `minimum`/`maximum` (NaN
//!   propagating, -0 below +0), the semantics of [`ops::min`]/[`ops::max`].
//! - `-x` and `abs` flip and clear the sign bit, as Rust does.
//! - `!=` is `lt | gt` (CLIF's `ne` is unordered, and its ordered `one` has
//!   no vector lowering on x86-64); `step` is `(x > 0) & 1.0`.
//! - `if` is a `bitselect` on the condition's mask (an `and` when an arm is
//!   +0.0 or false: all zero bits); both arms are computed, as in the IR.
//! - The libm functions (`exp`, `log`, `sin`, `atan2`, `^`, ...) call the
//!   [`ops::extern_c`] symbols, one call per lane, so both backends share
//!   one libm.
//! - Reductions and the compound ops (quaternions, `tolerance`, the mjpc
//!   norms) are the generic functions of `ops`, run on [`Lanes2`]: the
//!   same sequence of lane operations the interpreter runs on f64. Nothing
//!   emits `fma`, and cranelift never fuses a multiply and an add by itself.
//!
//! Nodes that read no input (constants, params, and whatever is computed
//! from them only) are computed once, before the loop. The loop handles two
//! rows per iteration, computing each output's expression on demand (so
//! values live briefly); an odd last row goes through the same lane code
//! with both lanes holding that row, and only lane 0 is stored.
//!
//! [`ops::min`]: rewardc_ir::ops::min
//! [`ops::max`]: rewardc_ir::ops::max
//! [`ops::extern_c`]: rewardc_ir::ops::extern_c

use std::collections::HashSet;
use std::rc::Rc;

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::immediates::Ieee64;
use cranelift_codegen::ir::{
    types, BlockArg, ConstantData, Endianness, FuncRef, Function, InstBuilder, MemFlagsData,
    Type as ClifType, Value,
};
use cranelift_codegen::isa::TargetFrontendConfig;
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use rewardc_ir::ops::{self, Lanes, Libm};
use rewardc_ir::{BinaryOp, NodeId, Op, Program, Type, UnaryOp, ValidProgram};

const F64X2: ClifType = types::F64X2;
const I64X2: ClifType = types::I64X2;

/// The imported `rewardc_ir::ops::extern_c` functions, as seen from the
/// kernel: one per [`Libm::ALL`] entry, in that order.
pub(crate) struct LibmRefs(pub Vec<FuncRef>);

impl LibmRefs {
    fn get(&self, f: Libm) -> FuncRef {
        let i = Libm::ALL.iter().position(|&g| g == f).expect("listed");
        self.0[i]
    }
}

/// One node's value for the rows at hand.
#[derive(Clone)]
enum Val {
    /// `f64x2`.
    Scalar(Value),
    /// `i64x2` mask.
    Bool(Value),
    /// One `f64x2` per component: `[c0 c1]` of component c of both rows.
    Vec(Vec<Value>),
    /// Rows `i`, `i + 1` as stored: the 2N f64 `row_i ++ row_i+1` in N
    /// `f64x2` (for a vec3: `[x0 y0]`, `[z0 x1]`, `[y1 z1]`). Only for
    /// [`Rows::Pair`].
    Rows(Vec<Value>),
}

impl Val {
    fn scalar(&self) -> Value {
        match self {
            Val::Scalar(v) => *v,
            _ => unreachable!("validated IR: scalar expected"),
        }
    }
    fn mask(&self) -> Value {
        match self {
            Val::Bool(v) => *v,
            _ => unreachable!("validated IR: bool expected"),
        }
    }
    /// The vector width, or `None` for a scalar.
    fn width(&self) -> Option<usize> {
        match self {
            Val::Vec(v) | Val::Rows(v) => Some(v.len()),
            Val::Scalar(_) => None,
            Val::Bool(_) => unreachable!("validated IR: number expected"),
        }
    }
}

/// Which transitions the lanes hold.
#[derive(Clone, Copy)]
enum Rows {
    /// Rows `i` and `i + 1` (the value is `i`).
    Pair(Value),
    /// Row `i` in both lanes.
    Single(Value),
    /// No row: the loop-invariant nodes, equal in both lanes.
    Uniform,
}

impl Rows {
    /// Whether lane 1 is a copy of lane 0, so a per-lane call is needed once.
    fn lanes_equal(self) -> bool {
        !matches!(self, Rows::Pair(_))
    }
}

/// Emits the kernel's body into `func`, whose signature is
/// `(inputs: ptr, params: ptr, outputs: ptr, n: ptr-sized)` (see the crate docs).
pub(crate) fn build_kernel(
    program: &ValidProgram,
    func: &mut Function,
    fctx: &mut FunctionBuilderContext,
    config: TargetFrontendConfig,
    declare_libm: impl FnOnce(&mut Function) -> LibmRefs,
) {
    let ptr = config.pointer_type();
    let libm = declare_libm(func);
    let mut b = FunctionBuilder::new(func, fctx);
    let p = program.program();

    let entry = b.create_block();
    let body = b.create_block();
    let after_pairs = b.create_block();
    let tail = b.create_block();
    let exit = b.create_block();

    b.append_block_params_for_function_params(entry);
    b.switch_to_block(entry);
    let [inputs_arg, params_arg, outputs_arg, n] = b.block_params(entry) else {
        unreachable!("the kernel signature has four params")
    };
    let (inputs_arg, params_arg, outputs_arg, n) = (*inputs_arg, *params_arg, *outputs_arg, *n);

    // The pointer tables and the params are valid and unchanged for the
    // whole call (the caller checked their lengths).
    let table = MemFlagsData::new().with_notrap().with_readonly();
    let inputs: Vec<Value> = (0..p.inputs.len())
        .map(|k| b.ins().load(ptr, table, inputs_arg, offset(k, 8)))
        .collect();
    let n_outputs = 1 + p.terms.len() + usize::from(p.success.is_some()) + p.states.len();
    let outputs: Vec<Value> = (0..n_outputs)
        .map(|k| b.ins().load(ptr, table, outputs_arg, offset(k, 8)))
        .collect();

    let sign_mask = lanes_const(&mut b, 1 << 63);
    let abs_mask = lanes_const(&mut b, !(1 << 63));
    let mut e = Emitter {
        b,
        libm,
        program: p,
        uniform: uniform_nodes(p).into(),
        inputs,
        params: Vec::with_capacity(p.params.len()),
        sign_mask,
        abs_mask,
        zeros: HashSet::new(),
    };
    let layout = program.layout();
    for (i, param) in p.params.iter().enumerate() {
        let at = |lane: usize| offset(layout.param_offsets[i] + lane, 8);
        let lane = |e: &mut Emitter, k: usize| {
            let x = e.b.ins().load(types::F64, table, params_arg, at(k));
            e.b.ins().splat(F64X2, x)
        };
        let v = match param.ty {
            Type::Scalar => Val::Scalar(lane(&mut e, 0)),
            Type::Vec(n) => Val::Vec((0..n as usize).map(|k| lane(&mut e, k)).collect()),
            // As the interpreter reads it: `x != 0.0` (unordered, NaN is true).
            Type::Bool => {
                let x = lane(&mut e, 0);
                let zero = e.f64_splat(0.0);
                Val::Bool(e.b.ins().fcmp(FloatCC::NotEqual, x, zero))
            }
        };
        e.params.push(v);
    }

    // Loop-invariant nodes, once.
    let mut invariant: Vec<Option<Val>> = vec![None; p.nodes.len()];
    for (i, &live) in layout.live.iter().enumerate() {
        if live && e.uniform[i] {
            let v = e.node(i as NodeId, &invariant, Rows::Uniform);
            invariant[i] = Some(v);
        }
    }

    // Pairs of rows: i = 0, 2, ... while i < n - n % 2. (Not `n & !1`:
    // cranelift would recompute that at every use instead of keeping it.)
    let odd = e.b.ins().band_imm_u(n, 1);
    let n_even = e.b.ins().isub(n, odd);
    let zero = e.b.ins().iconst(ptr, 0);
    e.b.ins()
        .brif(n_even, body, &[BlockArg::Value(zero)], after_pairs, &[]);

    e.b.switch_to_block(body);
    let i = e.b.append_block_param(body, ptr);
    e.rows(&invariant, &outputs, Rows::Pair(i));
    let next = e.b.ins().iadd_imm_s(i, 2);
    let more = e.b.ins().icmp(IntCC::UnsignedLessThan, next, n_even);
    e.b.ins()
        .brif(more, body, &[BlockArg::Value(next)], after_pairs, &[]);

    // The odd last row, if any.
    e.b.switch_to_block(after_pairs);
    e.b.ins().brif(odd, tail, &[], exit, &[]);

    e.b.switch_to_block(tail);
    let last = e.b.ins().iadd_imm_s(n, -1);
    e.rows(&invariant, &outputs, Rows::Single(last));
    e.b.ins().jump(exit, &[]);

    e.b.switch_to_block(exit);
    e.b.ins().return_(&[]);

    e.b.seal_all_blocks();
    e.b.finalize(config);
}

/// `uniform[i]`: node `i` reads no input, so it is the same for every row.
fn uniform_nodes(p: &Program) -> Vec<bool> {
    let mut uniform: Vec<bool> = Vec::with_capacity(p.nodes.len());
    for node in &p.nodes {
        let u = match node.op {
            Op::Input { .. } => false,
            ref op => op.operands().iter().all(|&o| uniform[o as usize]),
        };
        uniform.push(u);
    }
    uniform
}

/// A byte offset that fits cranelift's 32-bit immediate (tables are small).
fn offset(index: usize, size: usize) -> i32 {
    i32::try_from(index * size).expect("pointer tables and params are small")
}

/// An `f64x2` constant with `bits` in both lanes.
fn lanes_const(b: &mut FunctionBuilder, bits: u64) -> Value {
    let bytes: Vec<u8> = [bits, bits].iter().flat_map(|l| l.to_le_bytes()).collect();
    let c = b.func.dfg.constants.insert(ConstantData::from(bytes));
    b.ins().vconst(F64X2, c)
}

/// Which f64 lanes of `[a0 a1]` and `[b0 b1]` (numbered 0, 1, 2, 3) a
/// shuffle picks.
type Pick = [u8; 2];

/// Where f64 number `k` of a two-row block of width `n` (`row_i ++
/// row_i+1`) sits: (register, lane).
fn stored_at(k: usize) -> (usize, u8) {
    (k / 2, (k % 2) as u8)
}

struct Emitter<'f> {
    b: FunctionBuilder<'f>,
    libm: LibmRefs,
    program: &'f Program,
    /// Whether each node is loop-invariant (shared so that operand lookups
    /// need not borrow the emitter).
    uniform: Rc<[bool]>,
    /// Each input column's base pointer.
    inputs: Vec<Value>,
    /// Each param's value (splatted).
    params: Vec<Val>,
    /// The sign bit of each lane.
    sign_mask: Value,
    /// Every bit but the sign bit.
    abs_mask: Value,
    /// Values known to be all zero bits (+0.0 or false in every lane).
    zeros: HashSet<Value>,
}

/// [`Lanes`] on `f64x2` registers holding `rows`: what runs the generic
/// compound ops of [`ops`] in generated code.
struct Lanes2<'e, 'f> {
    e: &'e mut Emitter<'f>,
    rows: Rows,
}

impl Lanes for Lanes2<'_, '_> {
    type F = Value;
    type M = Value;
    fn constant(&mut self, x: f64) -> Value {
        self.e.f64_splat(x)
    }
    fn add(&mut self, a: Value, b: Value) -> Value {
        self.e.b.ins().fadd(a, b)
    }
    fn sub(&mut self, a: Value, b: Value) -> Value {
        self.e.b.ins().fsub(a, b)
    }
    fn mul(&mut self, a: Value, b: Value) -> Value {
        self.e.b.ins().fmul(a, b)
    }
    fn div(&mut self, a: Value, b: Value) -> Value {
        self.e.b.ins().fdiv(a, b)
    }
    fn min(&mut self, a: Value, b: Value) -> Value {
        self.e.b.ins().fmin(a, b)
    }
    fn max(&mut self, a: Value, b: Value) -> Value {
        self.e.b.ins().fmax(a, b)
    }
    fn neg(&mut self, a: Value) -> Value {
        self.e.fneg(a)
    }
    fn abs(&mut self, a: Value) -> Value {
        self.e.fabs(a)
    }
    fn sqrt(&mut self, a: Value) -> Value {
        self.e.b.ins().sqrt(a)
    }
    fn compare(&mut self, op: BinaryOp, a: Value, b: Value) -> Value {
        self.e.compare(op, a, b)
    }
    fn and(&mut self, a: Value, b: Value) -> Value {
        self.e.b.ins().band(a, b)
    }
    fn select(&mut self, c: Value, t: Value, o: Value) -> Value {
        self.e.select(c, t, o)
    }
    fn call(&mut self, f: Libm, x: Value, y: Value) -> Value {
        self.e.call(f, x, y, self.rows)
    }
}

impl Emitter<'_> {
    /// Computes the outputs for `rows` and stores them, each output's
    /// expression just before its store.
    fn rows(&mut self, invariant: &[Option<Val>], outputs: &[Value], rows: Rows) {
        let p = self.program;
        let mut vals = invariant.to_vec();
        // The total sums the terms in declaration order, starting from the first.
        let mut total = None;
        for (k, term) in p.terms.iter().enumerate() {
            let v = self.ensure(term.value, &mut vals, rows).scalar();
            self.store_f64(outputs[1 + k], v, rows);
            total = Some(match total {
                None => v,
                Some(t) => self.b.ins().fadd(t, v),
            });
        }
        let total = total.expect("validated IR: at least one term");
        self.store_f64(outputs[0], total, rows);
        let mut at = 1 + p.terms.len();
        if let Some(s) = p.success {
            let mask = self.ensure(s, &mut vals, rows).mask();
            self.store_bool(outputs[at], mask, rows);
            at += 1;
        }
        // Each state's value after the step, in its input's layout.
        for (k, state) in p.states.iter().enumerate() {
            let v = self.ensure(state.next, &mut vals, rows);
            let base = outputs[at + k];
            match state.ty {
                Type::Bool => self.store_bool(base, v.mask(), rows),
                Type::Scalar => self.store_f64(base, v.scalar(), rows),
                Type::Vec(n) => self.store_vec(base, &v, n as usize, rows),
            }
        }
    }

    /// The value of node `root`, computing it and whatever it needs that is
    /// not in `vals` yet (operands in order, without recursion).
    fn ensure(&mut self, root: NodeId, vals: &mut [Option<Val>], rows: Rows) -> Val {
        let mut stack = vec![(root, false)];
        while let Some((id, operands_done)) = stack.pop() {
            if vals[id as usize].is_some() {
                continue;
            }
            if operands_done {
                vals[id as usize] = Some(self.node(id, vals, rows));
            } else {
                stack.push((id, true));
                let operands = self.program.nodes[id as usize].op.operands();
                for &o in operands.iter().rev() {
                    if vals[o as usize].is_none() {
                        stack.push((o, false));
                    }
                }
            }
        }
        vals[root as usize].clone().expect("just computed")
    }

    /// Node `id`, whose operands are in `vals`.
    fn node(&mut self, id: NodeId, vals: &[Option<Val>], rows: Rows) -> Val {
        let program = self.program;
        let node = &program.nodes[id as usize];
        let uniform = Rc::clone(&self.uniform);
        let at = |id: u32| -> (Val, bool) {
            let v = vals[id as usize]
                .clone()
                .expect("operands precede their users");
            (v, uniform[id as usize])
        };
        match &node.op {
            Op::Const { value } => match value {
                rewardc_ir::Value::Scalar(x) => Val::Scalar(self.f64_splat(*x)),
                rewardc_ir::Value::Bool(t) => Val::Bool(self.mask_splat(*t)),
                rewardc_ir::Value::Vec(v) => {
                    Val::Vec(v.iter().map(|&x| self.f64_splat(x)).collect())
                }
            },
            Op::Input { index } => self.input(*index as usize, node.ty, rows),
            Op::Param { index } => self.params[*index as usize].clone(),
            Op::Unary { op, arg } => self.unary(*op, at(*arg), rows),
            Op::Binary {
                op: op @ (BinaryOp::Min | BinaryOp::Max),
                lhs,
                rhs,
            } if self.exact_bound(*lhs) || self.exact_bound(*rhs) => {
                // A clamp to a constant: one `minpd`/`maxpd` instead of the
                // IEEE sequence (see `Emitter::pseudo_min_max`).
                let constant_first = self.exact_bound(*lhs);
                let op = *op;
                self.lanewise(&[at(*lhs), at(*rhs)], rows, &mut |l, v| {
                    let (c, x) = if constant_first {
                        (v[0], v[1])
                    } else {
                        (v[1], v[0])
                    };
                    l.e.pseudo_min_max(op, c, x)
                })
            }
            Op::Binary { op, lhs, rhs } => self.binary(*op, at(*lhs), at(*rhs), rows),
            Op::Select {
                cond,
                then,
                otherwise,
            } => {
                let (c, c_uniform) = at(*cond);
                let c = c.mask();
                match (at(*then), at(*otherwise)) {
                    ((Val::Scalar(t), _), (Val::Scalar(o), _)) => Val::Scalar(self.select(c, t, o)),
                    ((Val::Bool(t), _), (Val::Bool(o), _)) => Val::Bool(self.select(c, t, o)),
                    (t, o) => {
                        let n = t.0.width().expect("a vector");
                        let rows_form = self.use_rows(&[&t, &o]);
                        let c = if rows_form && !c_uniform {
                            self.spread(c, n)
                        } else {
                            vec![c; n]
                        };
                        let (t, o) = (self.lanes(&t, n, rows_form), self.lanes(&o, n, rows_form));
                        let v = (0..n).map(|k| self.select(c[k], t[k], o[k])).collect();
                        vector(v, rows_form)
                    }
                }
            }
            Op::Component { arg, axis } => {
                let (a, _) = at(*arg);
                Val::Scalar(self.component(&a, *axis as usize))
            }
            Op::MakeVec3 { x, y, z } => Val::Vec(vec![
                at(*x).0.scalar(),
                at(*y).0.scalar(),
                at(*z).0.scalar(),
            ]),
            Op::Slice { arg, start, end } => {
                let (a, _) = at(*arg);
                Val::Vec(
                    (*start as usize..*end as usize)
                        .map(|k| self.component(&a, k))
                        .collect(),
                )
            }
            Op::Concat { parts } => {
                let mut out = Vec::new();
                for &p in parts {
                    match at(p).0 {
                        Val::Scalar(s) => out.push(s),
                        v => out.extend(self.components(&v)),
                    }
                }
                Val::Vec(out)
            }
            Op::Tolerance {
                sigmoid,
                x,
                lo,
                hi,
                margin,
                value_at_margin,
            } => {
                let sigmoid = *sigmoid;
                let operands = [at(*x), at(*lo), at(*hi), at(*margin), at(*value_at_margin)];
                self.lanewise(&operands, rows, &mut |l, v| {
                    ops::tolerance(l, sigmoid, v[0], v[1], v[2], v[3], v[4])
                })
            }
            Op::Norm { norm, arg, params } => {
                let r = match at(*arg).0 {
                    Val::Scalar(s) => vec![s],
                    v => self.components(&v),
                };
                let p: Vec<Value> = params.iter().map(|&p| at(p).0.scalar()).collect();
                let mut l = Lanes2 { e: self, rows };
                Val::Scalar(ops::mjpc_norm(&mut l, *norm, &r, &p))
            }
        }
    }

    /// `f` applied lane by lane over `operands` (value, loop-invariant),
    /// scalars broadcast: a scalar if all are scalars, else a vector of
    /// their width, in stored-rows form where [`Emitter::use_rows`] says.
    fn lanewise(
        &mut self,
        operands: &[(Val, bool)],
        rows: Rows,
        f: &mut dyn FnMut(&mut Lanes2, &[Value]) -> Value,
    ) -> Val {
        let width = operands.iter().find_map(|(v, _)| v.width());
        let Some(n) = width else {
            let v: Vec<Value> = operands.iter().map(|(v, _)| v.scalar()).collect();
            return Val::Scalar(f(&mut Lanes2 { e: self, rows }, &v));
        };
        let refs: Vec<&(Val, bool)> = operands.iter().collect();
        let rows_form = self.use_rows(&refs);
        let lanes: Vec<Vec<Value>> = operands
            .iter()
            .map(|o| self.lanes(o, n, rows_form))
            .collect();
        let mut l = Lanes2 { e: self, rows };
        let out = (0..n)
            .map(|k| {
                let args: Vec<Value> = lanes.iter().map(|o| o[k]).collect();
                f(&mut l, &args)
            })
            .collect();
        vector(out, rows_form)
    }

    fn unary(&mut self, op: UnaryOp, a: (Val, bool), rows: Rows) -> Val {
        if op.is_componentwise() {
            let f: &mut dyn FnMut(&mut Lanes2, &[Value]) -> Value = match op {
                UnaryOp::Neg => &mut |l, x| l.e.fneg(x[0]),
                UnaryOp::Abs => &mut |l, x| l.e.fabs(x[0]),
                UnaryOp::Sqrt => &mut |l, x| l.e.b.ins().sqrt(x[0]),
                UnaryOp::Step => &mut |l, x| {
                    // (x > 0) as a mask, anded with the bits of 1.0: 1.0 or +0.0.
                    let zero = l.e.f64_splat(0.0);
                    let one = l.e.f64_splat(1.0);
                    let gt = l.e.b.ins().fcmp(FloatCC::GreaterThan, x[0], zero);
                    let gt = l.e.as_f64x2(gt);
                    l.e.b.ins().band(gt, one)
                },
                _ => {
                    let f = ops::libm_of(op).expect("a componentwise libm op");
                    return self.lanewise(&[a], rows, &mut |l, x| l.call(f, x[0], x[0]));
                }
            };
            return self.lanewise(&[a], rows, f);
        }
        match op {
            UnaryOp::Not => Val::Bool(self.b.ins().bnot(a.0.mask())),
            UnaryOp::Norm => {
                // Square lane-wise in whatever form `a` is, then sum per component.
                let sq = self.lanewise(&[a], rows, &mut |l, x| l.mul(x[0], x[0]));
                let c = self.components(&sq);
                let mut l = Lanes2 { e: self, rows };
                let d = ops::sum(&mut l, &c);
                Val::Scalar(l.sqrt(d))
            }
            UnaryOp::Norm1 | UnaryOp::NormInf => {
                let abs = self.lanewise(&[a], rows, &mut |l, x| l.abs(x[0]));
                let c = self.components(&abs);
                let mut l = Lanes2 { e: self, rows };
                Val::Scalar(if op == UnaryOp::Norm1 {
                    ops::sum(&mut l, &c)
                } else {
                    ops::max_of(&mut l, &c)
                })
            }
            UnaryOp::Finite => {
                let c = match a.0 {
                    Val::Scalar(s) => vec![s],
                    v => self.components(&v),
                };
                Val::Bool(ops::finite(&mut Lanes2 { e: self, rows }, &c))
            }
            _ => {
                let c = self.components(&a.0);
                let mut l = Lanes2 { e: self, rows };
                match op {
                    UnaryOp::Sum => Val::Scalar(ops::sum(&mut l, &c)),
                    UnaryOp::MaxOf => Val::Scalar(ops::max_of(&mut l, &c)),
                    UnaryOp::MinOf => Val::Scalar(ops::min_of(&mut l, &c)),
                    UnaryOp::Mean => Val::Scalar(ops::mean(&mut l, &c)),
                    UnaryOp::QuatConj => Val::Vec(ops::quat_conj(&mut l, &c).to_vec()),
                    _ => unreachable!("handled above: {op:?}"),
                }
            }
        }
    }

    /// `a op b`; each operand comes with whether it is loop-invariant.
    fn binary(&mut self, op: BinaryOp, a: (Val, bool), b: (Val, bool), rows: Rows) -> Val {
        if op.is_arithmetic() {
            return self.lanewise(&[a, b], rows, &mut |l, v| {
                let (x, y) = (v[0], v[1]);
                match op {
                    BinaryOp::Add => l.add(x, y),
                    BinaryOp::Sub => l.sub(x, y),
                    BinaryOp::Mul => l.mul(x, y),
                    BinaryOp::Div => l.div(x, y),
                    BinaryOp::Min => l.min(x, y),
                    BinaryOp::Max => l.max(x, y),
                    BinaryOp::Atan2 => l.call(Libm::Atan2, x, y),
                    _ => unreachable!("not lanewise: {op:?}"),
                }
            });
        }
        match op {
            BinaryOp::Pow => {
                let (x, y) = (a.0.scalar(), b.0.scalar());
                Val::Scalar(self.call(Libm::Pow, x, y, rows))
            }
            BinaryOp::And => Val::Bool(self.b.ins().band(a.0.mask(), b.0.mask())),
            BinaryOp::Or => Val::Bool(self.b.ins().bor(a.0.mask(), b.0.mask())),
            BinaryOp::Dot => {
                // The products lane-wise in whatever form the operands are,
                // then summed per component, as `ops::dot`.
                let products = self.lanewise(&[a, b], rows, &mut |l, v| l.mul(v[0], v[1]));
                let c = self.components(&products);
                Val::Scalar(ops::sum(&mut Lanes2 { e: self, rows }, &c))
            }
            BinaryOp::QuatMul | BinaryOp::QuatRotate | BinaryOp::QuatAngle => {
                let (p, q) = (self.components(&a.0), self.components(&b.0));
                let mut l = Lanes2 { e: self, rows };
                match op {
                    BinaryOp::QuatMul => Val::Vec(ops::quat_mul(&mut l, &p, &q).to_vec()),
                    BinaryOp::QuatRotate => Val::Vec(ops::quat_rotate(&mut l, &p, &q).to_vec()),
                    _ => Val::Scalar(ops::quat_angle(&mut l, &p, &q)),
                }
            }
            _ => Val::Bool(self.compare(op, a.0.scalar(), b.0.scalar())),
        }
    }

    /// Whether node `id` is a scalar constant that is neither NaN nor zero:
    /// a bound `pseudo_min_max` handles exactly. A negated constant counts
    /// (`clamp(x, -1, 1)`: the checker lowers `-1` to `neg 1`), through at
    /// most a few negations, so that the walk is short whatever the program.
    fn exact_bound(&self, id: NodeId) -> bool {
        const MAX_NEGATIONS: usize = 4;
        let mut id = id;
        for _ in 0..=MAX_NEGATIONS {
            match self.program.nodes[id as usize].op {
                // Negation flips the sign bit: it keeps a value NaN or zero or neither.
                Op::Const {
                    value: rewardc_ir::Value::Scalar(c),
                } => return !c.is_nan() && c != 0.0,
                Op::Unary {
                    op: UnaryOp::Neg,
                    arg,
                } => id = arg,
                _ => return false,
            }
        }
        false
    }

    /// `min(x, c)` / `max(x, c)` ([`ops::min`], [`ops::max`]) for a constant
    /// `c` that is neither NaN nor zero, as x86's `minpd c, x` = `c < x ? c : x`
    /// and `maxpd c, x` = `x < c ? c : x`: a NaN `x` fails the comparison and
    /// is returned, and with `c` not zero the sign of a zero never decides.
    /// (cranelift lowers exactly this compare-and-blend to the instruction.)
    fn pseudo_min_max(&mut self, op: BinaryOp, c: Value, x: Value) -> Value {
        let less = match op {
            BinaryOp::Min => self.b.ins().fcmp(FloatCC::LessThan, c, x),
            _ => self.b.ins().fcmp(FloatCC::LessThan, x, c),
        };
        let less = self.as_f64x2(less);
        self.b.ins().bitselect(less, c, x)
    }

    /// A comparison as a mask, as `ops::compare` (ordered: false with NaN).
    fn compare(&mut self, op: BinaryOp, x: Value, y: Value) -> Value {
        let cc = match op {
            BinaryOp::Lt => FloatCC::LessThan,
            BinaryOp::Le => FloatCC::LessThanOrEqual,
            BinaryOp::Gt => FloatCC::GreaterThan,
            BinaryOp::Ge => FloatCC::GreaterThanOrEqual,
            BinaryOp::Eq => FloatCC::Equal,
            BinaryOp::Ne => {
                // Ordered not-equal, as `ops::compare`: `x < y || x > y`.
                let lt = self.b.ins().fcmp(FloatCC::LessThan, x, y);
                let gt = self.b.ins().fcmp(FloatCC::GreaterThan, x, y);
                return self.b.ins().bor(lt, gt);
            }
            _ => unreachable!("not a comparison: {op:?}"),
        };
        self.b.ins().fcmp(cc, x, y)
    }

    /// Whether a lane-wise op over `operands` (value, loop-invariant) should
    /// work on stored rows: when one is a [`Val::Rows`] and every other
    /// vector is one too or loop-invariant (rearranged once, outside the
    /// loop). Scalars never prevent it.
    fn use_rows(&self, operands: &[&(Val, bool)]) -> bool {
        operands.iter().any(|(v, _)| matches!(v, Val::Rows(_)))
            && operands
                .iter()
                .all(|(v, uniform)| !matches!(v, Val::Vec(_)) || *uniform)
    }

    /// The `n` registers of an operand of a width-`n` lane-wise op, per
    /// component or as stored rows (`rows_form`, see [`Emitter::use_rows`]).
    fn lanes(&mut self, (v, uniform): &(Val, bool), n: usize, rows_form: bool) -> Vec<Value> {
        match (v, rows_form) {
            (Val::Vec(v), false) | (Val::Rows(v), true) => v.clone(),
            (Val::Rows(_), false) => self.components(v),
            (Val::Vec(c), true) => (0..n)
                .map(|j| {
                    // Register j holds numbers 2j and 2j + 1 of the block:
                    // (row, component) = (k / n, k % n).
                    let (k0, k1) = (2 * j, 2 * j + 1);
                    let (a, b) = (c[k0 % n], c[k1 % n]);
                    self.shuffle(F64X2, a, b, [(k0 / n) as u8, 2 + (k1 / n) as u8])
                })
                .collect(),
            (Val::Scalar(s), false) => vec![*s; n],
            // A loop-invariant scalar has equal lanes: it is already spread.
            (Val::Scalar(s), true) if *uniform => vec![*s; n],
            (Val::Scalar(s), true) => self.spread(*s, n),
            (Val::Bool(_), _) => unreachable!("validated IR: numeric operand expected"),
        }
    }

    /// A per-row value `[s0 s1]` (scalar or mask) spread over the stored
    /// rows of a width-`n` vector: register j gets the value of the rows of
    /// numbers 2j and 2j + 1.
    fn spread(&mut self, s: Value, n: usize) -> Vec<Value> {
        let ty = self.b.func.dfg.value_type(s);
        let mut firsts = None;
        let mut seconds = None;
        (0..n)
            .map(|j| match ((2 * j) / n, (2 * j + 1) / n) {
                (0, 0) => *firsts.get_or_insert_with(|| self.shuffle(ty, s, s, [0, 0])),
                (1, 1) => *seconds.get_or_insert_with(|| self.shuffle(ty, s, s, [1, 1])),
                _ => s,
            })
            .collect()
    }

    /// Component `k` of a vector, both rows in one register.
    fn component(&mut self, v: &Val, k: usize) -> Value {
        match v {
            Val::Vec(c) => c[k],
            Val::Rows(r) => {
                let n = r.len();
                let (a, la) = stored_at(k);
                let (b, lb) = stored_at(n + k);
                if a == b {
                    // Width 1: the register is the component.
                    r[a]
                } else {
                    self.shuffle(F64X2, r[a], r[b], [la, 2 + lb])
                }
            }
            _ => unreachable!("validated IR: vector expected"),
        }
    }

    /// Every component of a vector, one register each.
    fn components(&mut self, v: &Val) -> Vec<Value> {
        let n = v.width().expect("a vector");
        (0..n).map(|k| self.component(v, k)).collect()
    }

    /// `-x`: flips the sign bit, as `f64::neg` does (NaN included). As an
    /// xor with a loop-invariant mask: x86-64's `fneg` rebuilds the mask
    /// for every use.
    fn fneg(&mut self, x: Value) -> Value {
        self.b.ins().bxor(x, self.sign_mask)
    }

    /// `|x|`: clears the sign bit, as `f64::abs` does (NaN included).
    fn fabs(&mut self, x: Value) -> Value {
        self.b.ins().band(x, self.abs_mask)
    }

    /// `c ? t : o` per lane, branch-free, for f64 lanes or masks.
    fn select(&mut self, c: Value, t: Value, o: Value) -> Value {
        let c = if self.b.func.dfg.value_type(t) == F64X2 {
            self.as_f64x2(c)
        } else {
            c
        };
        // An arm of all-zero bits (`if success then 0 else -1`) needs one
        // and, not a blend: bitselect(c, 0, o) = !c & o.
        if self.zeros.contains(&t) {
            self.b.ins().band_not(o, c)
        } else if self.zeros.contains(&o) {
            self.b.ins().band(c, t)
        } else {
            self.b.ins().bitselect(c, t, o)
        }
    }

    fn as_f64x2(&mut self, mask: Value) -> Value {
        self.b.ins().bitcast(F64X2, MemFlagsData::new(), mask)
    }

    fn f64_splat(&mut self, x: f64) -> Value {
        let s = self.b.ins().f64const(Ieee64::with_bits(x.to_bits()));
        let v = self.b.ins().splat(F64X2, s);
        if x.to_bits() == 0 {
            self.zeros.insert(v);
        }
        v
    }

    fn mask_splat(&mut self, t: bool) -> Value {
        let s = self.b.ins().iconst(types::I64, if t { -1 } else { 0 });
        let v = self.b.ins().splat(I64X2, s);
        if !t {
            self.zeros.insert(v);
        }
        v
    }

    /// `[lanes of a ++ lanes of b][pick]`, for two-lane vectors of type `ty`.
    fn shuffle(&mut self, ty: ClifType, a: Value, b: Value, pick: Pick) -> Value {
        let le = MemFlagsData::new().with_endianness(Endianness::Little);
        let mask: Vec<u8> = pick
            .iter()
            .flat_map(|&l| (0..8).map(move |byte| l * 8 + byte))
            .collect();
        let mask = self.b.func.dfg.immediates.push(ConstantData::from(mask));
        let a = self.b.ins().bitcast(types::I8X16, le, a);
        let b = self.b.ins().bitcast(types::I8X16, le, b);
        let bytes = self.b.ins().shuffle(a, b, mask);
        self.b.ins().bitcast(ty, le, bytes)
    }

    /// `f(x, y)` for each lane (once if the lanes are equal); one-argument
    /// functions ignore `y`.
    fn call(&mut self, f: Libm, x: Value, y: Value, rows: Rows) -> Value {
        let func = self.libm.get(f);
        let lane = |e: &mut Self, lane: u8| {
            let a = e.b.ins().extractlane(x, lane);
            let b = if f.arity() == 2 {
                e.b.ins().extractlane(y, lane)
            } else {
                a
            };
            let call = e.b.ins().call(func, &[a, b]);
            e.b.inst_results(call)[0]
        };
        let r0 = lane(self, 0);
        if rows.lanes_equal() {
            return self.b.ins().splat(F64X2, r0);
        }
        let r1 = lane(self, 1);
        let v = self.b.ins().scalar_to_vector(F64X2, r0);
        self.b.ins().insertlane(v, r1, 1)
    }

    /// `base + row * size`.
    fn row_addr(&mut self, base: Value, row: Value, size: i64) -> Value {
        let off = self.b.ins().imul_imm_s(row, size);
        self.b.ins().iadd(base, off)
    }

    fn input(&mut self, index: usize, ty: Type, rows: Rows) -> Val {
        // Inputs are valid for n rows and never written during the call
        // (they are borrowed shared while the outputs are borrowed mutably).
        let flags = MemFlagsData::new().with_notrap().with_readonly();
        let base = self.inputs[index];
        match (ty, rows) {
            (_, Rows::Uniform) => unreachable!("an input is never loop-invariant"),
            (Type::Scalar, Rows::Pair(i)) => {
                let addr = self.row_addr(base, i, 8);
                Val::Scalar(self.b.ins().load(F64X2, flags, addr, 0))
            }
            (Type::Scalar, Rows::Single(i)) => {
                let addr = self.row_addr(base, i, 8);
                let x = self.b.ins().load(types::F64, flags, addr, 0);
                Val::Scalar(self.b.ins().splat(F64X2, x))
            }
            (Type::Vec(n), Rows::Pair(i)) => {
                // Rows i, i+1 are 2n consecutive f64: n registers.
                let n = n as usize;
                let addr = self.row_addr(base, i, 8 * n as i64);
                Val::Rows(
                    (0..n)
                        .map(|j| self.b.ins().load(F64X2, flags, addr, offset(j, 16)))
                        .collect(),
                )
            }
            (Type::Vec(n), Rows::Single(i)) => {
                let n = n as usize;
                let addr = self.row_addr(base, i, 8 * n as i64);
                Val::Vec(
                    (0..n)
                        .map(|k| {
                            let x = self.b.ins().load(types::F64, flags, addr, offset(k, 8));
                            self.b.ins().splat(F64X2, x)
                        })
                        .collect(),
                )
            }
            (Type::Bool, Rows::Pair(i)) => {
                let addr = self.row_addr(base, i, 1);
                let [m0, m1] = [0, 1].map(|off| {
                    let byte = self.b.ins().uload8(types::I64, flags, addr, off);
                    self.b.ins().bmask(types::I64, byte)
                });
                let v = self.b.ins().splat(I64X2, m0);
                Val::Bool(self.b.ins().insertlane(v, m1, 1))
            }
            (Type::Bool, Rows::Single(i)) => {
                let addr = self.row_addr(base, i, 1);
                let byte = self.b.ins().uload8(types::I64, flags, addr, 0);
                let m = self.b.ins().bmask(types::I64, byte);
                Val::Bool(self.b.ins().splat(I64X2, m))
            }
        }
    }

    fn store_f64(&mut self, base: Value, v: Value, rows: Rows) {
        let flags = MemFlagsData::new().with_notrap();
        match rows {
            Rows::Pair(i) => {
                let addr = self.row_addr(base, i, 8);
                self.b.ins().store(flags, v, addr, 0);
            }
            Rows::Single(i) => {
                let addr = self.row_addr(base, i, 8);
                let x = self.b.ins().extractlane(v, 0);
                self.b.ins().store(flags, x, addr, 0);
            }
            Rows::Uniform => unreachable!("outputs are stored per row"),
        }
    }

    /// Stores a vector of width `n` as `[rows, n]` f64, row-major.
    fn store_vec(&mut self, base: Value, v: &Val, n: usize, rows: Rows) {
        let flags = MemFlagsData::new().with_notrap();
        let (i, pair) = match rows {
            Rows::Pair(i) => (i, true),
            Rows::Single(i) => (i, false),
            Rows::Uniform => unreachable!("outputs are stored per row"),
        };
        let addr = self.row_addr(base, i, 8 * n as i64);
        if let (Val::Rows(r), true) = (v, pair) {
            // Rows i, i+1 are already the 2n consecutive f64 they are stored as.
            for (j, &reg) in r.iter().enumerate() {
                self.b.ins().store(flags, reg, addr, offset(j, 16));
            }
            return;
        }
        let components = self.components(v);
        for (k, c) in components.into_iter().enumerate() {
            let x = self.b.ins().extractlane(c, 0);
            self.b.ins().store(flags, x, addr, offset(k, 8));
            if pair {
                let y = self.b.ins().extractlane(c, 1);
                self.b.ins().store(flags, y, addr, offset(n + k, 8));
            }
        }
    }

    /// Stores a mask as bytes 0 / 1.
    fn store_bool(&mut self, base: Value, mask: Value, rows: Rows) {
        let flags = MemFlagsData::new().with_notrap();
        // Bit k of `bits` is lane k's sign bit: 1 exactly when it is true.
        let bits = self.b.ins().vhigh_bits(types::I32, mask);
        match rows {
            Rows::Pair(i) => {
                // Byte 0 = bit 0, byte 1 = bit 1: (bits | bits << 7) & 0x101,
                // the `|` as a multiplication (the two never overlap).
                let spread = self.b.ins().imul_imm_u(bits, 0x81);
                let both = self.b.ins().band_imm_u(spread, 0x101);
                let addr = self.row_addr(base, i, 1);
                self.b.ins().istore16(flags, both, addr, 0);
            }
            Rows::Single(i) => {
                let lo = self.b.ins().band_imm_u(bits, 1);
                let addr = self.row_addr(base, i, 1);
                self.b.ins().istore8(flags, lo, addr, 0);
            }
            Rows::Uniform => unreachable!("outputs are stored per row"),
        }
    }
}

/// A vector in stored-rows or per-component form.
fn vector(v: Vec<Value>, rows_form: bool) -> Val {
    if rows_form {
        Val::Rows(v)
    } else {
        Val::Vec(v)
    }
}
