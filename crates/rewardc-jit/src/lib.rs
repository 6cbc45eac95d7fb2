//! The cranelift JIT backend: compiles a [`ValidProgram`] to a native batch
//! kernel whose results match the reference interpreter (`rewardc_interp`)
//! bit for bit.
//!
//! [`compile`] generates one function per reward; [`Kernel::evaluate_into`]
//! checks the call exactly as the interpreter does
//! ([`ValidProgram::check_call`]) and then runs that function over the
//! whole batch. Params are read at run time, so changing one never
//! recompiles.
//!
//! # The kernel ABI
//!
//! ```text
//! extern "C" fn kernel(
//!     inputs: *const *const u8,  // one pointer per input, in declaration order
//!     params: *const f64,        // the flat params array (`Layout::param_offsets`)
//!     outputs: *const *mut u8,   // total, each term in order, success if declared, each state
//!     n: usize,                  // rows
//! )
//! ```
//!
//! Columns use the layout of [`rewardc_ir::batch`]: a scalar input is `[n]`
//! f64, a bool input `[n]` bytes (non-zero is true), a `vecK` input
//! `[n, K]` f64 row-major; the total and the terms are `[n]` f64, success `[n]`
//! bytes written as 0 or 1, and each state's value after the step is
//! written in the layout of an input of its type. A bool param is true when its f64 is `!= 0.0`
//! (as the interpreter reads it: NaN is true). The kernel reads and writes
//! nothing else (with `n = 0` it touches no column), keeps no pointer after
//! it returns, and needs no alignment beyond that of the element types. It
//! is called with the platform's C calling convention.
//!
//! # How it computes
//!
//! Two rows per loop iteration, in `f64x2` lanes; each lane op is the IEEE
//! operation `rewardc_ir::ops` specifies; the libm functions (`exp`, `sin`,
//! `atan2`, `^`, ...) call the [`rewardc_ir::ops::extern_c`] symbols; `if` is a branch-free select;
//! nodes that read no input are computed once before the loop. The details
//! and the reasons are in `codegen.rs`.
//!
//! # Unsafe code
//!
//! Calling the generated code is the one unsafe operation (`call_kernel`,
//! reached only after `check_call`); freeing the code when the [`Kernel`]
//! drops is the other `unsafe` block. `Kernel` is `Send + Sync` without an
//! `unsafe impl`. The rest of the workspace forbids `unsafe_code`; this
//! crate denies it and allows it on exactly those items: `call_kernel`, its
//! one call in [`Kernel::evaluate_into`], and `JitMemory`'s `drop`.

#![deny(unsafe_code)]

mod codegen;

use std::sync::{Mutex, OnceLock, PoisonError};

use cranelift_codegen::ir::{types, AbiParam, UserFuncName};
use cranelift_codegen::isa::OwnedTargetIsa;
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::FunctionBuilderContext;
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{default_libcall_names, Linkage, Module};
use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_ir::ops::Libm;
use rewardc_ir::{Batch, BatchError, Column, ColumnMut, Evaluation, Outputs, ValidProgram};

/// A compiled reward: native code for one [`ValidProgram`].
///
/// Immutable once compiled, so one kernel may be called from many threads
/// at once.
pub struct Kernel {
    program: ValidProgram,
    /// The address of the finalized kernel function inside `memory`.
    entry: usize,
    #[expect(dead_code, reason = "held for its drop, which frees the code")]
    memory: JitMemory,
}

impl std::fmt::Debug for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Kernel")
            .field("program", &self.program.program().name)
            .field("entry", &format_args!("{:#x}", self.entry))
            .finish_non_exhaustive()
    }
}

/// The signature of generated kernels (see the crate docs).
type KernelFn = unsafe extern "C" fn(*const *const u8, *const f64, *const *mut u8, usize);

/// Compiles `program` to a native kernel.
///
/// Fails only if cranelift cannot target this machine or rejects the
/// generated code (a bug in this crate), never on valid IR.
pub fn compile(program: &ValidProgram) -> Result<Kernel, Diagnostic> {
    compile_with(program, false).map(|(kernel, _)| kernel)
}

/// [`compile`], also returning the lowered machine code as text if `disasm`.
fn compile_with(
    program: &ValidProgram,
    disasm: bool,
) -> Result<(Kernel, Option<String>), Diagnostic> {
    let fail = |what: &str, err: &dyn std::fmt::Display| {
        Diagnostic::new(
            Code::JitFailed,
            format!(
                "the JIT could not compile `{}`: {what}",
                program.program().name
            ),
        )
        .note(err.to_string())
        .help("evaluate it with the interpreter instead")
    };
    let isa = host_isa().map_err(|e| fail("this machine is not supported", &e))?;

    let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
    for f in Libm::ALL {
        builder.symbol(f.symbol(), f.address());
    }
    let mut memory = JitMemory::new(JITModule::new(builder));
    let module = memory.module();

    let ptr = module.target_config().pointer_type();
    let mut sig = module.make_signature();
    sig.params = vec![AbiParam::new(ptr); 4];
    // Every libm entry point takes (x, y) and returns f64 (see `ops::extern_c`).
    let mut binary = module.make_signature();
    binary.params = vec![AbiParam::new(types::F64); 2];
    binary.returns.push(AbiParam::new(types::F64));
    let mut libm = Vec::with_capacity(Libm::ALL.len());
    for f in Libm::ALL {
        let id = module
            .declare_function(f.symbol(), Linkage::Import, &binary)
            .map_err(|e| fail("cannot declare a math function", &e))?;
        libm.push(id);
    }
    let kernel = module
        .declare_function("rewardc_kernel", Linkage::Local, &sig)
        .map_err(|e| fail("cannot declare the kernel", &e))?;

    let mut ctx = module.make_context();
    ctx.func.signature = sig;
    ctx.func.name = UserFuncName::user(0, kernel.as_u32());
    let mut fctx = FunctionBuilderContext::new();
    let config = module.target_config();
    codegen::build_kernel(program, &mut ctx.func, &mut fctx, config, |func| {
        codegen::LibmRefs(
            libm.iter()
                .map(|&id| module.declare_func_in_func(id, func))
                .collect(),
        )
    });
    ctx.set_disasm(disasm);
    module
        .define_function(kernel, &mut ctx)
        .map_err(|e| fail("code generation failed", &e))?;
    let text = ctx.compiled_code().and_then(|c| c.vcode.clone());
    module.clear_context(&mut ctx);
    module
        .finalize_definitions()
        .map_err(|e| fail("cannot make the code executable", &e))?;
    let entry = module.get_finalized_function(kernel).expose_provenance();

    let kernel = Kernel {
        program: program.clone(),
        entry,
        memory,
    };
    Ok((kernel, text))
}

impl Kernel {
    /// The program this kernel computes.
    pub fn program(&self) -> &ValidProgram {
        &self.program
    }

    /// Evaluates every transition of `batch` into `out`, after checking that
    /// `params`, `batch` and `out` fit the program; the same contract as
    /// `rewardc_interp::evaluate_into`.
    pub fn evaluate_into(
        &self,
        params: &[f64],
        batch: &Batch<'_>,
        out: &mut Outputs<'_>,
    ) -> Result<(), BatchError> {
        self.program.check_call(params, batch, out)?;
        let inputs = batch.columns.iter().map(|c| match c {
            Column::Scalar(s) | Column::Vec(_, s) => s.as_ptr().cast::<u8>(),
            Column::Bool(s) => s.as_ptr(),
        });
        let outputs = std::iter::once(out.total.as_mut_ptr().cast::<u8>())
            .chain(out.terms.iter_mut().map(|t| t.as_mut_ptr().cast::<u8>()))
            .chain(out.success.as_deref_mut().map(<[u8]>::as_mut_ptr))
            .chain(out.states.iter_mut().map(|s| match s {
                ColumnMut::Lanes(l) => l.as_mut_ptr().cast::<u8>(),
                ColumnMut::Bool(b) => b.as_mut_ptr(),
            }));
        with_table(inputs, std::ptr::null(), |inputs| {
            with_table(outputs, std::ptr::null_mut(), |outputs| {
                // SAFETY: `entry` is the kernel compiled from `self.program`,
                // kept alive by `self.memory`. `check_call` has just verified
                // that `params` has `param_len` values, that there is one
                // column per input of its type with `n` rows, one output
                // buffer of `n` rows for the total, for each term, (when
                // declared) for success and for each state in its type's
                // layout; the tables list exactly those
                // buffers in ABI order, and every buffer outlives the call.
                #[allow(unsafe_code)]
                unsafe {
                    call_kernel(self.entry, inputs, params, outputs, batch.n)
                };
            })
        });
        Ok(())
    }

    /// Evaluates `batch` into freshly allocated buffers.
    pub fn evaluate(&self, params: &[f64], batch: &Batch<'_>) -> Result<Evaluation, BatchError> {
        let mut ev = Evaluation::zeros(&self.program, batch.n);
        self.evaluate_into(params, batch, &mut ev.outputs())?;
        Ok(ev)
    }
}

/// Runs the kernel at `entry` over `n` rows.
///
/// # Safety
///
/// `entry` must be the address of a live kernel compiled by [`compile`]
/// from a program `p`, and for `p`: `params` holds `param_len` values;
/// `inputs` holds one pointer per input of `p`, each valid for reads of `n`
/// rows of that input's type in the [`rewardc_ir::batch`] layout; `outputs`
/// holds the total's, each term's, (if `p` declares success) success's and
/// each state's buffer, each valid for writes of `n` rows of its type and
/// aliasing no input.
#[allow(unsafe_code)]
unsafe fn call_kernel(
    entry: usize,
    inputs: &[*const u8],
    params: &[f64],
    outputs: &[*mut u8],
    n: usize,
) {
    let code = std::ptr::with_exposed_provenance::<u8>(entry);
    // SAFETY: the caller guarantees `code` is a finalized function with the
    // `KernelFn` signature and that its arguments are valid as it requires.
    unsafe {
        let kernel = std::mem::transmute::<*const u8, KernelFn>(code);
        kernel(inputs.as_ptr(), params.as_ptr(), outputs.as_ptr(), n);
    }
}

/// Calls `f` with the items as a slice, without allocating for short lists.
fn with_table<T: Copy, R>(items: impl Iterator<Item = T>, fill: T, f: impl FnOnce(&[T]) -> R) -> R {
    const INLINE: usize = 16;
    let mut buf = [fill; INLINE];
    let mut len = 0;
    let mut spill = Vec::new();
    for item in items {
        if len < INLINE {
            buf[len] = item;
        } else {
            if spill.is_empty() {
                spill.extend_from_slice(&buf);
            }
            spill.push(item);
        }
        len += 1;
    }
    if len <= INLINE {
        f(&buf[..len])
    } else {
        f(&spill)
    }
}

/// The host's ISA with our flags, built once per process.
fn host_isa() -> Result<OwnedTargetIsa, String> {
    static ISA: OnceLock<Result<OwnedTargetIsa, String>> = OnceLock::new();
    ISA.get_or_init(|| {
        let mut flags = settings::builder();
        let mut set = |name, value| {
            flags
                .set(name, value)
                .map_err(|e| format!("cranelift setting `{name}`: {e}"))
        };
        set("opt_level", "speed")?;
        // cranelift-jit requires non-PIC code and absolute calls to imports.
        set("is_pic", "false")?;
        set("use_colocated_libcalls", "false")?;
        // Nothing unwinds through a kernel (a panic cannot cross `extern "C"`).
        set("unwind_info", "false")?;
        // Kept on, also in release builds: it turns a bug of ours into an
        // error instead of wrong code, for about 100 us of a 450 us compile.
        set("enable_verifier", "true")?;
        let isa = cranelift_native::builder()
            .map_err(|e| e.to_string())?
            .finish(settings::Flags::new(flags))
            .map_err(|e| e.to_string())?;
        Ok(isa)
    })
    .clone()
}

/// Owns a kernel's `JITModule` and so its executable memory, which it frees
/// on drop (cranelift-jit would leak it).
///
/// The module is only touched while compiling, through `&mut`; the `Mutex`
/// (never locked) makes the owner `Sync`, which `JITModule` alone is not.
struct JitMemory {
    module: Option<Mutex<JITModule>>,
}

impl JitMemory {
    fn new(module: JITModule) -> Self {
        JitMemory {
            module: Some(Mutex::new(module)),
        }
    }

    fn module(&mut self) -> &mut JITModule {
        self.module
            .as_mut()
            .expect("present until drop")
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner)
    }
}

impl Drop for JitMemory {
    #[allow(unsafe_code)]
    fn drop(&mut self) {
        if let Some(module) = self.module.take() {
            let module = module.into_inner().unwrap_or_else(PoisonError::into_inner);
            // SAFETY: the only pointer into this memory is the `entry` of the
            // `Kernel` that owns `self` (or none, while compiling); it is
            // used only by `Kernel::evaluate_into`, which borrows the kernel,
            // so no call is running and none can start once it is dropped.
            unsafe { module.free_memory() };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_send_and_sync() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<Kernel>();
    }

    // The tests below assert x86-64 instructions, so they run only there;
    // the differential tests check the values on every architecture.

    /// The machine code of a program with min, max, and products and sums
    /// of every shape, as cranelift prints it.
    #[cfg(target_arch = "x86_64")]
    fn lowered_arithmetic() -> String {
        let text = r#"{
            "version": 1, "name": "arithmetic",
            "inputs": [
                {"name": "a", "ty": "scalar"}, {"name": "b", "ty": "scalar"},
                {"name": "v", "ty": "vec3"}, {"name": "w", "ty": "vec3"}
            ],
            "params": [], "lets": [],
            "terms": [
                {"name": "min", "value": 4}, {"name": "max", "value": 5},
                {"name": "dot", "value": 6}, {"name": "mul_add", "value": 8},
                {"name": "norm", "value": 9}, {"name": "sum", "value": 12}
            ],
            "nodes": [
                {"ty": "scalar", "kind": "input", "index": 0},
                {"ty": "scalar", "kind": "input", "index": 1},
                {"ty": "vec3", "kind": "input", "index": 2},
                {"ty": "vec3", "kind": "input", "index": 3},
                {"ty": "scalar", "kind": "binary", "op": "min", "lhs": 0, "rhs": 1},
                {"ty": "scalar", "kind": "binary", "op": "max", "lhs": 0, "rhs": 1},
                {"ty": "scalar", "kind": "binary", "op": "dot", "lhs": 2, "rhs": 3},
                {"ty": "scalar", "kind": "binary", "op": "mul", "lhs": 0, "rhs": 1},
                {"ty": "scalar", "kind": "binary", "op": "add", "lhs": 7, "rhs": 0},
                {"ty": "scalar", "kind": "unary", "op": "norm", "arg": 2},
                {"ty": "vec3", "kind": "binary", "op": "mul", "lhs": 2, "rhs": 0},
                {"ty": "vec3", "kind": "binary", "op": "add", "lhs": 10, "rhs": 3},
                {"ty": "scalar", "kind": "unary", "op": "sum", "arg": 11}
            ]
        }"#;
        let program = rewardc_ir::Program::from_json(text).expect("test IR parses");
        let program = rewardc_ir::validate(program).expect("test IR is valid");
        let (_, code) = compile_with(&program, true).expect("compiles");
        code.expect("disassembly was requested")
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn no_fused_multiply_add() {
        // The host may well have FMA; cranelift only uses it for `fma`,
        // which the JIT never emits.
        let code = lowered_arithmetic();
        assert!(code.contains("mulpd") && code.contains("addpd"), "{code}");
        assert!(!code.contains("fmadd") && !code.contains("fmsub"), "{code}");
        assert!(
            !code.contains("fnmadd") && !code.contains("fnmsub"),
            "{code}"
        );
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn min_max_lower_to_branch_free_ieee_sequences() {
        // cranelift lowers f64x2 `fmin` to `minpd` both ways, or-ed (so -0
        // wins), plus an unordered compare that forces NaN; `fmax` to
        // `maxpd` both ways with xor/or/sub. A bare `minpd`/`maxpd` (x86
        // semantics: returns the second operand on NaN or ±0) would show
        // as a single instruction, and a scalar `minsd` as a branchy one.
        let code = lowered_arithmetic();
        assert!(code.matches("minpd").count() >= 2, "{code}");
        assert!(code.matches("maxpd").count() >= 2, "{code}");
        assert!(code.contains("unord"), "{code}");
        assert!(!code.contains("minsd") && !code.contains("maxsd"), "{code}");
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn a_clamp_to_negated_constants_is_one_instruction_per_bound() {
        // `clamp(x, -1, 1)` as the checker lowers it: `-1` is `neg 1`.
        let text = r#"{
            "version": 1, "name": "clamp",
            "inputs": [{"name": "x", "ty": "scalar"}],
            "params": [], "lets": [],
            "terms": [{"name": "clamped", "value": 4}],
            "nodes": [
                {"ty": "scalar", "kind": "input", "index": 0},
                {"ty": "scalar", "kind": "const", "value": {"scalar": 1.0}},
                {"ty": "scalar", "kind": "unary", "op": "neg", "arg": 1},
                {"ty": "scalar", "kind": "binary", "op": "max", "lhs": 0, "rhs": 2},
                {"ty": "scalar", "kind": "binary", "op": "min", "lhs": 3, "rhs": 1}
            ]
        }"#;
        let program = rewardc_ir::Program::from_json(text).expect("test IR parses");
        let program = rewardc_ir::validate(program).expect("test IR is valid");
        let (_, code) = compile_with(&program, true).expect("compiles");
        let code = code.expect("disassembly was requested");
        // The IEEE sequences (see above) need an unordered compare; the
        // pair loop and the odd-row tail each have one max and one min.
        assert!(!code.contains("unord"), "{code}");
        assert_eq!(code.matches("maxpd").count(), 2, "{code}");
        assert_eq!(code.matches("minpd").count(), 2, "{code}");
    }

    #[test]
    fn with_table_spills_long_lists() {
        for len in [0, 1, 16, 17, 40] {
            let got = with_table(0..len, 0, |s| s.to_vec());
            assert_eq!(got, (0..len).collect::<Vec<_>>());
        }
    }
}
