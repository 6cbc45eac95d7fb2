//! Lowering a [`ValidProgram`] to one cranelift function: the batch kernel.
//!
//! Every value is computed for two transitions at once, in the lanes of
//! `f64x2` registers: a scalar is one `f64x2`, a bool an `i64x2` mask (all
//! ones is true; what vector comparisons produce and `bitselect` takes), a
//! vec3 three `f64x2`, either one per axis ([`Val::Vec3`]) or, straight from
//! memory, the six f64 of the two rows in their stored order
//! ([`Val::Rows3`]). Lane-wise ops work on either form alike; only
//! reductions, components and mixing with a per-axis operand rearrange a
//! `Rows3`, so `abs(grip - goal)` costs no shuffle.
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
//! - `exp`, `log`, `tanh` and `^` call the [`ops::extern_c`] symbols, one
//!   call per lane, so both backends share one libm.
//! - Reductions associate as `ops` does; nothing emits `fma`, and cranelift
//!   never fuses a multiply and an add by itself.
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

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::immediates::Ieee64;
use cranelift_codegen::ir::{
    types, BlockArg, ConstantData, Endianness, FuncRef, Function, InstBuilder, MemFlagsData,
    Type as ClifType, Value,
};
use cranelift_codegen::isa::TargetFrontendConfig;
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use rewardc_ir::{BinaryOp, NodeId, Op, Program, Type, UnaryOp, ValidProgram};

const F64X2: ClifType = types::F64X2;
const I64X2: ClifType = types::I64X2;

/// The imported `rewardc_ir::ops::extern_c` functions, as seen from the kernel.
#[derive(Clone, Copy)]
pub(crate) struct Libm {
    pub pow: FuncRef,
    pub exp: FuncRef,
    pub log: FuncRef,
    pub tanh: FuncRef,
}

/// One node's value for the rows at hand.
#[derive(Clone, Copy)]
enum Val {
    /// `f64x2`.
    Scalar(Value),
    /// `i64x2` mask.
    Bool(Value),
    /// One `f64x2` per axis: `[x0 x1]`, `[y0 y1]`, `[z0 z1]`.
    Vec3([Value; 3]),
    /// Rows `i`, `i + 1` as stored: `[x0 y0]`, `[z0 x1]`, `[y1 z1]`. Only
    /// for [`Rows::Pair`].
    Rows3([Value; 3]),
}

impl Val {
    fn scalar(self) -> Value {
        match self {
            Val::Scalar(v) => v,
            _ => unreachable!("validated IR: scalar expected"),
        }
    }
    fn mask(self) -> Value {
        match self {
            Val::Bool(v) => v,
            _ => unreachable!("validated IR: bool expected"),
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
    declare_libm: impl FnOnce(&mut Function) -> Libm,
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
    let n_outputs = 1 + p.terms.len() + usize::from(p.success.is_some());
    let outputs: Vec<Value> = (0..n_outputs)
        .map(|k| b.ins().load(ptr, table, outputs_arg, offset(k, 8)))
        .collect();

    let sign_mask = lanes_const(&mut b, 1 << 63);
    let abs_mask = lanes_const(&mut b, !(1 << 63));
    let mut e = Emitter {
        b,
        libm,
        program: p,
        uniform: uniform_nodes(p),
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
            // As the interpreter reads it: `x != 0.0` (unordered, NaN is true).
            Type::Bool => {
                let x = lane(&mut e, 0);
                let zero = e.f64_splat(0.0);
                Val::Bool(e.b.ins().fcmp(FloatCC::NotEqual, x, zero))
            }
            Type::Vec3 => Val::Vec3([lane(&mut e, 0), lane(&mut e, 1), lane(&mut e, 2)]),
        };
        e.params.push(v);
    }

    // Loop-invariant nodes, once.
    let mut invariant: Vec<Option<Val>> = vec![None; p.nodes.len()];
    for (i, &live) in layout.live.iter().enumerate() {
        if live && e.uniform[i] {
            invariant[i] = Some(e.node(i as NodeId, &invariant, Rows::Uniform));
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

/// `[x0 x1]` from `[x0 y0]`, `[z0 x1]`, and likewise for y and z:
/// (first operand, second operand, lanes) per axis of a [`Val::Rows3`].
const AXIS_OF_ROWS: [(usize, usize, Pick); 3] = [(0, 1, [0, 3]), (0, 2, [1, 2]), (1, 2, [0, 3])];

struct Emitter<'f> {
    b: FunctionBuilder<'f>,
    libm: Libm,
    program: &'f Program,
    uniform: Vec<bool>,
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
        if let Some(s) = p.success {
            let mask = self.ensure(s, &mut vals, rows).mask();
            self.store_bool(outputs[1 + p.terms.len()], mask, rows);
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
        vals[root as usize].expect("just computed")
    }

    /// Node `id`, whose operands are in `vals`.
    fn node(&mut self, id: NodeId, vals: &[Option<Val>], rows: Rows) -> Val {
        let node = &self.program.nodes[id as usize];
        let at = |id: u32| vals[id as usize].expect("operands precede their users");
        match &node.op {
            Op::Const { value } => match *value {
                rewardc_ir::Value::Scalar(x) => Val::Scalar(self.f64_splat(x)),
                rewardc_ir::Value::Bool(t) => Val::Bool(self.mask_splat(t)),
                rewardc_ir::Value::Vec3(v) => Val::Vec3(v.map(|x| self.f64_splat(x))),
            },
            Op::Input { index } => self.input(*index as usize, node.ty, rows),
            Op::Param { index } => self.params[*index as usize],
            Op::Unary { op, arg } => self.unary(*op, at(*arg), rows),
            Op::Binary { op, lhs, rhs } => {
                let a = (at(*lhs), self.uniform[*lhs as usize]);
                let b = (at(*rhs), self.uniform[*rhs as usize]);
                self.binary(*op, a, b, rows)
            }
            Op::Select {
                cond,
                then,
                otherwise,
            } => {
                let c = at(*cond).mask();
                match (at(*then), at(*otherwise)) {
                    (Val::Scalar(t), Val::Scalar(o)) => Val::Scalar(self.select(c, t, o)),
                    (Val::Bool(t), Val::Bool(o)) => Val::Bool(self.select(c, t, o)),
                    (t, o) => {
                        let t = (t, self.uniform[*then as usize]);
                        let o = (o, self.uniform[*otherwise as usize]);
                        let rows3 = self.use_rows3(&[t, o]);
                        let c = if rows3 && !self.uniform[*cond as usize] {
                            self.spread_rows(c)
                        } else {
                            [c; 3]
                        };
                        let (t, o) = (self.lanes(t, rows3), self.lanes(o, rows3));
                        let v = [0, 1, 2].map(|k| self.select(c[k], t[k], o[k]));
                        self.vec3(v, rows3)
                    }
                }
            }
            Op::Component { arg, axis } => Val::Scalar(match at(*arg) {
                Val::Vec3(v) => v[*axis as usize],
                Val::Rows3(r) => {
                    let (a, b, pick) = AXIS_OF_ROWS[*axis as usize];
                    self.shuffle(F64X2, r[a], r[b], pick)
                }
                _ => unreachable!("validated IR: vec3 expected"),
            }),
            Op::MakeVec3 { x, y, z } => {
                Val::Vec3([at(*x).scalar(), at(*y).scalar(), at(*z).scalar()])
            }
        }
    }

    fn unary(&mut self, op: UnaryOp, a: Val, rows: Rows) -> Val {
        let lanewise = |e: &mut Self, f: &dyn Fn(&mut Self, Value) -> Value| match a {
            Val::Scalar(x) => Val::Scalar(f(e, x)),
            Val::Vec3(v) => Val::Vec3(v.map(|x| f(e, x))),
            Val::Rows3(v) => Val::Rows3(v.map(|x| f(e, x))),
            Val::Bool(_) => unreachable!("validated IR: numeric operand expected"),
        };
        match op {
            UnaryOp::Neg => lanewise(self, &|e, x| e.fneg(x)),
            UnaryOp::Abs => lanewise(self, &|e, x| e.fabs(x)),
            UnaryOp::Sqrt => lanewise(self, &|e, x| e.b.ins().sqrt(x)),
            UnaryOp::Exp => lanewise(self, &|e, x| e.call1(e.libm.exp, x, rows)),
            UnaryOp::Log => lanewise(self, &|e, x| e.call1(e.libm.log, x, rows)),
            UnaryOp::Tanh => lanewise(self, &|e, x| e.call1(e.libm.tanh, x, rows)),
            UnaryOp::Step => lanewise(self, &|e, x| {
                // (x > 0) as a mask, anded with the bits of 1.0: 1.0 or +0.0.
                let zero = e.f64_splat(0.0);
                let one = e.f64_splat(1.0);
                let gt = e.b.ins().fcmp(FloatCC::GreaterThan, x, zero);
                let gt = e.as_f64x2(gt);
                e.b.ins().band(gt, one)
            }),
            UnaryOp::Not => Val::Bool(self.b.ins().bnot(a.mask())),
            UnaryOp::Norm => {
                // Square lane-wise in whatever form `a` is, then sum per row.
                let rows3 = matches!(a, Val::Rows3(_));
                let v = self.lanes((a, false), rows3);
                let sq = v.map(|l| self.b.ins().fmul(l, l));
                let d = self.sum3(sq, rows3);
                Val::Scalar(self.b.ins().sqrt(d))
            }
            UnaryOp::Norm1 => {
                let rows3 = matches!(a, Val::Rows3(_));
                let v = self.lanes((a, false), rows3);
                let abs = v.map(|l| self.fabs(l));
                Val::Scalar(self.sum3(abs, rows3))
            }
            UnaryOp::Sum => {
                let rows3 = matches!(a, Val::Rows3(_));
                let v = self.lanes((a, false), rows3);
                Val::Scalar(self.sum3(v, rows3))
            }
        }
    }

    /// `a op b`; each operand comes with whether it is loop-invariant.
    fn binary(&mut self, op: BinaryOp, a: (Val, bool), b: (Val, bool), rows: Rows) -> Val {
        if op.is_arithmetic() {
            let f = |e: &mut Self, x: Value, y: Value| -> Value {
                let ins = e.b.ins();
                match op {
                    BinaryOp::Add => ins.fadd(x, y),
                    BinaryOp::Sub => ins.fsub(x, y),
                    BinaryOp::Mul => ins.fmul(x, y),
                    BinaryOp::Div => ins.fdiv(x, y),
                    BinaryOp::Min => ins.fmin(x, y),
                    BinaryOp::Max => ins.fmax(x, y),
                    _ => unreachable!("not lanewise: {op:?}"),
                }
            };
            if let (Val::Scalar(x), Val::Scalar(y)) = (a.0, b.0) {
                return Val::Scalar(f(self, x, y));
            }
            let rows3 = self.use_rows3(&[a, b]);
            let (x, y) = (self.lanes(a, rows3), self.lanes(b, rows3));
            let v = [0, 1, 2].map(|k| f(self, x[k], y[k]));
            return self.vec3(v, rows3);
        }
        match op {
            BinaryOp::Pow => {
                let (x, y) = (a.0.scalar(), b.0.scalar());
                Val::Scalar(self.call2(self.libm.pow, x, y, rows))
            }
            BinaryOp::And => Val::Bool(self.b.ins().band(a.0.mask(), b.0.mask())),
            BinaryOp::Or => Val::Bool(self.b.ins().bor(a.0.mask(), b.0.mask())),
            BinaryOp::Dot => {
                // `(ax*bx + ay*by) + az*bz`, as `ops::dot3`.
                let rows3 = self.use_rows3(&[a, b]);
                let (x, y) = (self.lanes(a, rows3), self.lanes(b, rows3));
                let products = [0, 1, 2].map(|k| self.b.ins().fmul(x[k], y[k]));
                Val::Scalar(self.sum3(products, rows3))
            }
            _ => {
                let (x, y) = (a.0.scalar(), b.0.scalar());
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
                        return Val::Bool(self.b.ins().bor(lt, gt));
                    }
                    _ => unreachable!("not a comparison: {op:?}"),
                };
                Val::Bool(self.b.ins().fcmp(cc, x, y))
            }
        }
    }

    /// Whether a lane-wise op over `operands` (value, loop-invariant) should
    /// work on stored rows: when one is a [`Val::Rows3`] and every other
    /// vec3 is one too or loop-invariant (rearranged once, outside the loop).
    /// Scalars never prevent it.
    fn use_rows3(&self, operands: &[(Val, bool)]) -> bool {
        operands.iter().any(|(v, _)| matches!(v, Val::Rows3(_)))
            && operands
                .iter()
                .all(|(v, uniform)| !matches!(v, Val::Vec3(_)) || *uniform)
    }

    /// The three `f64x2` of a scalar or vec3 operand, per axis or as stored
    /// rows (`rows3`, see [`Emitter::use_rows3`]).
    fn lanes(&mut self, (v, uniform): (Val, bool), rows3: bool) -> [Value; 3] {
        match (v, rows3) {
            (Val::Vec3(v), false) | (Val::Rows3(v), true) => v,
            (Val::Rows3(r), false) => {
                AXIS_OF_ROWS.map(|(a, b, pick)| self.shuffle(F64X2, r[a], r[b], pick))
            }
            // `[x0 y0]`, `[z0 x1]`, `[y1 z1]` from the axes.
            (Val::Vec3([x, y, z]), true) => [
                self.shuffle(F64X2, x, y, [0, 2]),
                self.shuffle(F64X2, z, x, [0, 3]),
                self.shuffle(F64X2, y, z, [1, 3]),
            ],
            (Val::Scalar(s), false) => [s; 3],
            // A loop-invariant scalar has equal lanes: it is already spread.
            (Val::Scalar(s), true) if uniform => [s; 3],
            (Val::Scalar(s), true) => self.spread_rows(s),
            (Val::Bool(_), _) => unreachable!("validated IR: numeric operand expected"),
        }
    }

    /// A per-row value `[s0 s1]` spread over stored rows: `[s0 s0]`,
    /// `[s0 s1]`, `[s1 s1]`. Works for scalars and masks alike.
    fn spread_rows(&mut self, s: Value) -> [Value; 3] {
        let ty = self.b.func.dfg.value_type(s);
        [
            self.shuffle(ty, s, s, [0, 0]),
            s,
            self.shuffle(ty, s, s, [1, 1]),
        ]
    }

    fn vec3(&self, v: [Value; 3], rows3: bool) -> Val {
        if rows3 {
            Val::Rows3(v)
        } else {
            Val::Vec3(v)
        }
    }

    /// `(x + y) + z` per row, as `ops::sum3`, of lanes per axis or as stored rows.
    fn sum3(&mut self, v: [Value; 3], rows3: bool) -> Value {
        let [x, y, z] = if rows3 {
            AXIS_OF_ROWS.map(|(a, b, pick)| self.shuffle(F64X2, v[a], v[b], pick))
        } else {
            v
        };
        let xy = self.b.ins().fadd(x, y);
        self.b.ins().fadd(xy, z)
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

    /// `f` applied to each lane of `x` (once if the lanes are equal).
    fn call1(&mut self, f: FuncRef, x: Value, rows: Rows) -> Value {
        self.per_lane(rows, |e, lane| {
            let a = e.b.ins().extractlane(x, lane);
            let call = e.b.ins().call(f, &[a]);
            e.b.inst_results(call)[0]
        })
    }

    fn call2(&mut self, f: FuncRef, x: Value, y: Value, rows: Rows) -> Value {
        self.per_lane(rows, |e, lane| {
            let a = e.b.ins().extractlane(x, lane);
            let b = e.b.ins().extractlane(y, lane);
            let call = e.b.ins().call(f, &[a, b]);
            e.b.inst_results(call)[0]
        })
    }

    fn per_lane(&mut self, rows: Rows, mut lane: impl FnMut(&mut Self, u8) -> Value) -> Value {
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
            (Type::Vec3, Rows::Pair(i)) => {
                // Rows i, i+1 are six consecutive f64.
                let addr = self.row_addr(base, i, 24);
                Val::Rows3([0, 16, 32].map(|off| self.b.ins().load(F64X2, flags, addr, off)))
            }
            (Type::Vec3, Rows::Single(i)) => {
                let addr = self.row_addr(base, i, 24);
                Val::Vec3([0, 8, 16].map(|off| {
                    let x = self.b.ins().load(types::F64, flags, addr, off);
                    self.b.ins().splat(F64X2, x)
                }))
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
