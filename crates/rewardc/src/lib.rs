//! rewardc: a reward-specification language and compiler for reinforcement
//! learning. This crate is the facade over the pipeline
//!
//! ```text
//! source ──parse──▶ AST ──check──▶ validated IR ──▶ interpreter | JIT
//! ```
//!
//! with one entry point per stage ([`parse`], [`check`], [`compile`]) and a
//! [`Reward`] runtime that the command line and the Python binding share.

pub mod batch_json;
#[cfg(feature = "cli")]
pub mod cli;
mod params;
mod reward;
mod sequences;
pub(crate) mod threads;

pub use params::{
    check_override, parse_override as params_override, parse_param_value, ParamError,
};
pub use reward::{Backend, Reward};
pub use rewardc_analysis::{goal_dependent_states, GoalDependence, GoalPath};
pub use rewardc_check::{Checked, SourceMap};
pub use rewardc_diagnostics::{self as diagnostics, Code, Diagnostic, Severity, SourceFile, Span};
/// The source backends: a validated program as a JAX, PyTorch or NumPy module.
pub use rewardc_emit as emit;
pub use rewardc_ir::{self as ir, Evaluation, Program, ValidProgram};
pub use sequences::SequenceError;
pub use threads::{default_threads, parse_threads, MAX_THREADS, PARALLEL_MIN_ROWS, THREADS_VAR};

/// A successfully compiled source: its IR, spans, and any warnings.
#[derive(Debug, Clone)]
pub struct Compiled {
    pub source: SourceFile,
    pub checked: Checked,
    /// Non-error diagnostics (lints).
    pub warnings: Vec<Diagnostic>,
}

impl Compiled {
    pub fn program(&self) -> &ValidProgram {
        &self.checked.program
    }
}

/// A source that did not compile, with every diagnostic found.
#[derive(Debug, Clone)]
pub struct Failed {
    pub source: SourceFile,
    pub diagnostics: Vec<Diagnostic>,
}

impl Failed {
    /// The diagnostics rendered as rustc-style text.
    pub fn render(&self) -> String {
        self.diagnostics
            .iter()
            .map(|d| diagnostics::render_human(d, &self.source))
            .collect::<Vec<_>>()
            .join("\n")
    }
}

/// Stage 1: source text to AST.
pub fn parse(text: &str) -> Result<rewardc_syntax::ast::File, Diagnostic> {
    rewardc_syntax::parse(text)
}

/// Stage 2: AST to validated IR.
pub fn check(
    file: &rewardc_syntax::ast::File,
    source: &SourceFile,
) -> Result<Checked, Vec<Diagnostic>> {
    rewardc_check::check(file, source)
}

/// The stack the front end runs on: nesting is bounded by the parser, and
/// this leaves room for it on any thread a host calls from.
const FRONT_END_STACK: usize = 64 << 20;

/// Parses, checks and lints `text` (named `name` in diagnostics).
pub fn compile(name: &str, text: &str) -> Result<Compiled, Failed> {
    front_end(name, text, true)
}

/// Parses and checks `text` without running the lints: what a host that
/// only evaluates needs (`Compiled::warnings` is empty).
pub fn compile_unlinted(name: &str, text: &str) -> Result<Compiled, Failed> {
    front_end(name, text, false)
}

/// Nesting up to this bound parses on any thread's stack; deeper sources
/// get a thread with [`FRONT_END_STACK`].
const INLINE_NESTING: usize = 32;

fn front_end(name: &str, text: &str, lint: bool) -> Result<Compiled, Failed> {
    let source = SourceFile::new(name, text);
    let run = |source: &SourceFile| -> Result<(Checked, Vec<Diagnostic>), Vec<Diagnostic>> {
        let file = parse(&source.text).map_err(|d| vec![d])?;
        let checked = check(&file, source)?;
        // The lints (interval analysis, reward design, HER), minus what
        // `# rewardc: allow(NAME)` comments silence.
        let warnings = if lint {
            rewardc_analysis::lint(&file, &checked, source)
        } else {
            Vec::new()
        };
        Ok((checked, warnings))
    };
    // Shallow sources (all real ones) need no stack of their own.
    let result = if rewardc_syntax::nesting_bound(text) <= INLINE_NESTING {
        run(&source)
    } else {
        std::thread::scope(|s| {
            std::thread::Builder::new()
                .stack_size(FRONT_END_STACK)
                .spawn_scoped(s, || run(&source))
                .expect("spawn front-end thread")
                .join()
                .expect("front end does not panic")
        })
    };
    match result {
        Ok((checked, warnings)) => Ok(Compiled {
            source,
            checked,
            warnings,
        }),
        Err(diagnostics) => Err(Failed {
            source,
            diagnostics,
        }),
    }
}

/// Compiles source bytes, reporting invalid UTF-8 as a diagnostic.
pub fn compile_bytes(name: &str, bytes: &[u8]) -> Result<Compiled, Failed> {
    match std::str::from_utf8(bytes) {
        Ok(text) => compile(name, text),
        Err(e) => {
            let valid = &bytes[..e.valid_up_to()];
            // Show the file up to the bad byte so the label has a line to sit on.
            let text = String::from_utf8_lossy(bytes).into_owned();
            let at = valid.len();
            let d = Diagnostic::new(
                Code::InvalidUtf8,
                format!("the file is not valid UTF-8 (byte {at})"),
            )
            .primary(Span::new(at, at + 1), "invalid byte")
            .help("save the file as UTF-8");
            Err(Failed {
                source: SourceFile::new(name, text),
                diagnostics: vec![d],
            })
        }
    }
}
