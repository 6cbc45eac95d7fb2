//! A compiled reward ready to evaluate: validated IR, resolved params and a
//! backend. Shared by the command line and the Python binding.

use crate::params::{check_override, check_tolerances};
use crate::threads;
use rewardc_diagnostics::Diagnostic;
use rewardc_ir::{Batch, BatchError, Evaluation, Outputs, ValidProgram, Value};
use std::sync::Arc;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// The reference interpreter (the oracle).
    Interp,
    /// Native code from cranelift, bit-identical to the interpreter.
    Jit,
}

impl Backend {
    /// Every backend, the default (fastest) last.
    pub const ALL: &'static [Backend] = &[Backend::Interp, Backend::Jit];

    pub fn parse(name: &str) -> Option<Backend> {
        match name {
            "interp" => Some(Backend::Interp),
            "jit" => Some(Backend::Jit),
            _ => None,
        }
    }

    /// The name [`Backend::parse`] accepts, e.g. `interp`.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Interp => "interp",
            Backend::Jit => "jit",
        }
    }
}

impl Default for Backend {
    /// The backend used when the caller names none: the JIT, which the
    /// differential tests hold to the interpreter bit for bit.
    fn default() -> Backend {
        Backend::Jit
    }
}

/// What runs a program: the backend and anything it compiled.
#[derive(Debug, Clone)]
enum Engine {
    Interp,
    /// Shared: a reward and its `with_params` copies run the same code.
    Jit(Arc<rewardc_jit::Kernel>),
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A reward program with param values bound, and the backend that runs it.
#[derive(Debug, Clone)]
pub struct Reward {
    program: ValidProgram,
    /// The value of every param (after overrides), in declaration order.
    values: Vec<Value>,
    /// The same, as the flat array backends read.
    flat: Vec<f64>,
    overrides: Vec<(usize, Value)>,
    engine: Engine,
    /// The most threads one call may use (see [`Reward::with_threads`]).
    threads: usize,
}

impl Reward {
    /// Prepares `program` for `backend` (the JIT compiles it here). A JIT
    /// failure on validated IR is an internal error, reported as a diagnostic.
    pub fn new(program: ValidProgram, backend: Backend) -> Result<Reward, Diagnostic> {
        let engine = match backend {
            Backend::Interp => Engine::Interp,
            Backend::Jit => Engine::Jit(Arc::new(rewardc_jit::compile(&program)?)),
        };
        let (values, flat) = rewardc_interp::resolve_params(&program, &[]);
        Ok(Reward {
            program,
            values,
            flat,
            overrides: Vec::new(),
            engine,
            threads: threads::default_threads(),
        })
    }

    pub fn program(&self) -> &ValidProgram {
        &self.program
    }

    pub fn backend(&self) -> Backend {
        match self.engine {
            Engine::Interp => Backend::Interp,
            Engine::Jit(_) => Backend::Jit,
        }
    }

    /// The current value of every param.
    pub fn param_values(&self) -> &[Value] {
        &self.values
    }

    /// The overrides applied so far, oldest first (a later one wins), so a
    /// host can rebuild this reward from its IR: `Reward::new(..).with_resolved(overrides)`.
    pub fn overrides(&self) -> &[(usize, Value)] {
        &self.overrides
    }

    /// The flat params array (see `rewardc_ir::Layout`).
    pub fn flat_params(&self) -> &[f64] {
        &self.flat
    }

    /// A copy with `overrides` applied on top of the current ones; params
    /// defined from an overridden param follow it. No recompilation.
    pub fn with_params(&self, overrides: &[(String, Value)]) -> Result<Reward, Diagnostic> {
        let mut all = self.overrides.clone();
        for (name, value) in overrides {
            all.push(check_override(self.program.program(), name, value.clone())?);
            check_tolerances(self.program.program(), name, &all)?;
        }
        Ok(self.with_resolved(all))
    }

    /// Like [`Reward::with_params`], for overrides already resolved to indices.
    pub fn with_resolved(&self, overrides: Vec<(usize, Value)>) -> Reward {
        let (values, flat) = rewardc_interp::resolve_params(&self.program, &overrides);
        Reward {
            program: self.program.clone(),
            values,
            flat,
            overrides,
            engine: self.engine.clone(),
            threads: self.threads,
        }
    }

    /// The most threads one call may use: a batch of at least
    /// [`PARALLEL_MIN_ROWS`](crate::PARALLEL_MIN_ROWS) rows is cut into
    /// that many blocks of rows, evaluated at once. Set by
    /// [`Reward::with_threads`]; by default `REWARDC_THREADS` or the cores.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// A copy that uses up to `threads` threads per call (`1`: only the
    /// calling thread; `0` is taken as `1`). The results do not depend on
    /// it: each row is computed by the same operations either way.
    pub fn with_threads(&self, threads: usize) -> Reward {
        Reward {
            threads: threads.clamp(1, threads::MAX_THREADS),
            ..self.clone()
        }
    }

    /// Evaluates every row of `batch` into `out`, across threads for a
    /// large batch (see [`Reward::threads`]).
    pub fn evaluate_into(
        &self,
        batch: &Batch<'_>,
        out: &mut Outputs<'_>,
    ) -> Result<(), BatchError> {
        let blocks = threads::blocks_for(batch.n, self.threads);
        if blocks == 1 {
            return self.evaluate_block(batch, out);
        }
        // Checked whole, so that an error is the one a single call reports.
        self.program.check_call(&self.flat, batch, out)?;
        threads::evaluate_blocks(batch, out, blocks, |b, o| self.evaluate_block(b, o))
    }

    /// One call of the backend, on the calling thread.
    fn evaluate_block(&self, batch: &Batch<'_>, out: &mut Outputs<'_>) -> Result<(), BatchError> {
        match &self.engine {
            Engine::Interp => rewardc_interp::evaluate_into(&self.program, &self.flat, batch, out),
            Engine::Jit(kernel) => kernel.evaluate_into(&self.flat, batch, out),
        }
    }

    pub fn evaluate(&self, batch: &Batch<'_>) -> Result<Evaluation, BatchError> {
        let mut ev = Evaluation::zeros(&self.program, batch.n);
        self.evaluate_into(batch, &mut ev.outputs())?;
        Ok(ev)
    }
}
