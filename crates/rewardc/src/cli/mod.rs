//! Subcommands of `rewardc`. Exit codes: 0 success, 1 errors in the input
//! (or warnings under `--deny-warnings`), 2 usage or I/O errors.

/// `println!` for command output: a closed pipe (`rewardc check ... | head`)
/// ends the output quietly instead of panicking.
macro_rules! outln {
    () => {
        $crate::cli::write_stdout(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*))
    };
}

mod bench;
mod check;
mod emit;
mod eval;
mod fmt;
mod ranges;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "rewardc",
    version,
    about = "A reward-specification language and compiler for reinforcement learning"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Human,
    Json,
}

/// The `--target` of `rewardc emit`.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EmitTarget {
    Jax,
    Torch,
    Numpy,
}

impl EmitTarget {
    fn target(self) -> crate::emit::Target {
        match self {
            EmitTarget::Jax => crate::emit::Target::Jax,
            EmitTarget::Torch => crate::emit::Target::Torch,
            EmitTarget::Numpy => crate::emit::Target::Numpy,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Check reward files and report errors and lints.
    Check {
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
        /// Exit 1 when any warning is reported.
        #[arg(long)]
        deny_warnings: bool,
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Evaluate a reward on a batch of transitions given as JSON.
    Eval {
        file: PathBuf,
        /// A JSON object mapping each input name to a list of N rows.
        #[arg(long)]
        inputs: PathBuf,
        /// Override a param: NAME=VALUE (a number, true/false, or x,y,z).
        #[arg(long = "param", value_name = "NAME=VALUE")]
        params: Vec<String>,
        #[arg(long, default_value = "jit")]
        backend: String,
    },
    /// Print the range of every let, term, the total and success, given the
    /// inputs' declared ranges.
    Ranges {
        file: PathBuf,
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
        /// Override a param: NAME=VALUE (a number, true/false, or x,y,z).
        #[arg(long = "param", value_name = "NAME=VALUE")]
        params: Vec<String>,
    },
    /// Rewrite reward files in the canonical layout (`-` formats standard
    /// input to standard output).
    Fmt {
        /// Write nothing; exit 1 when a file would change.
        #[arg(long)]
        check: bool,
        /// Write nothing; print a unified diff of what would change (exit 1 if any).
        #[arg(long)]
        diff: bool,
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Run the language server on standard input and output (for editors).
    Lsp,
    /// Print the checked IR of a reward as JSON.
    Ir { file: PathBuf },
    /// Write a reward as a standalone Python module for JAX, PyTorch or NumPy.
    Emit {
        /// The array library the module uses.
        #[arg(long, value_enum)]
        target: EmitTarget,
        file: PathBuf,
        /// Write the module here instead of to standard output.
        #[arg(short = 'o', value_name = "OUT.py")]
        out: Option<PathBuf>,
    },
    /// Explain a diagnostic code (e.g. E0003).
    Explain { code: String },
    /// Measure compile time and evaluation speed of every backend.
    Bench {
        file: PathBuf,
        /// Batch sizes to measure (repeatable).
        #[arg(long = "n", default_values_t = [256usize, 1_000_000])]
        n: Vec<usize>,
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
    },
}

pub const EXIT_OK: i32 = 0;
pub const EXIT_ERRORS: i32 = 1;
pub const EXIT_USAGE: i32 = 2;

/// Runs the command line on the process arguments; returns the exit code.
pub fn run() -> i32 {
    run_from(std::env::args_os())
}

/// Runs the command line on `args` (the first is the program name).
pub fn run_from<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_USAGE } else { EXIT_OK };
            let _ = e.print();
            return code;
        }
    };
    match cli.command {
        Command::Check {
            format,
            deny_warnings,
            files,
        } => check::run(&files, format, deny_warnings),
        Command::Eval {
            file,
            inputs,
            params,
            backend,
        } => eval::run(&file, &inputs, &params, &backend),
        Command::Fmt { check, diff, files } => fmt::run(&files, check, diff),
        Command::Lsp => rewardc_lsp::run_stdio(lsp_compile),
        Command::Bench { file, n, format } => bench::run(&file, &n, format),
        Command::Ranges {
            file,
            format,
            params,
        } => ranges::run(&file, format, &params),
        Command::Emit { target, file, out } => emit::run(&file, target.target(), out.as_ref()),
        Command::Ir { file } => match load(&file) {
            Ok(compiled) => {
                outln!("{}", compiled.program().program().to_json_pretty());
                EXIT_OK
            }
            Err(code) => code,
        },
        Command::Explain { code } => match crate::diagnostics::lookup(&code) {
            Some(c) => {
                outln!("{}", c.info().explanation.trim_end());
                outln!("\nThis page on the documentation site: {}", c.info().url());
                EXIT_OK
            }
            None => {
                eprintln!("error: `{code}` is not a rewardc diagnostic code");
                eprintln!("help: codes look like `E0003`; `rewardc check` prints them in brackets");
                EXIT_USAGE
            }
        },
    }
}

/// The language server checks with exactly what `rewardc check` runs.
fn lsp_compile(name: &str, text: &str) -> rewardc_lsp::Outcome {
    crate::compile(name, text)
        .map(|c| (c.checked, c.warnings))
        .map_err(|f| f.diagnostics)
}

#[doc(hidden)]
pub fn write_stdout(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{args}");
}

/// Parses `--param NAME=VALUE` overrides against `program`, or reports the
/// first bad one (exit 1).
pub fn param_overrides(
    program: &crate::Program,
    params: &[String],
) -> Result<Vec<(usize, crate::ir::Value)>, i32> {
    let report = |d: crate::Diagnostic| {
        eprint!("{}", crate::diagnostics::render_plain(&d));
        EXIT_ERRORS
    };
    let overrides: Vec<(usize, crate::ir::Value)> = params
        .iter()
        .map(|text| crate::params_override(program, text).map_err(report))
        .collect::<Result<_, _>>()?;
    // Together, the overrides must keep every `tolerance` valid.
    for k in 0..overrides.len() {
        let name = &program.params[overrides[k].0].name;
        crate::params::check_tolerances(program, name, &overrides[..=k]).map_err(report)?;
    }
    Ok(overrides)
}

/// Reads a file, or reports the I/O error (exit 2).
pub fn read(path: &std::path::Path) -> Result<Vec<u8>, i32> {
    std::fs::read(path).map_err(|e| {
        eprintln!("error: cannot read `{}`: {e}", path.display());
        EXIT_USAGE
    })
}

/// Reads and compiles a reward file, printing diagnostics on failure.
pub fn load(path: &std::path::Path) -> Result<crate::Compiled, i32> {
    let bytes = read(path)?;
    crate::compile_bytes(&path.display().to_string(), &bytes).map_err(|failed| {
        eprint!("{}", failed.render());
        EXIT_ERRORS
    })
}
