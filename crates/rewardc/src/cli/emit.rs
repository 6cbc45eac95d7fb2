//! `rewardc emit --target jax|torch|numpy FILE [-o OUT.py]`: the reward as
//! a standalone Python module (see `rewardc_emit`).

use super::{load, EXIT_OK, EXIT_USAGE};
use std::path::{Path, PathBuf};

/// Writes the module for `target` to `out`, or to standard output.
pub fn run(file: &Path, target: crate::emit::Target, out: Option<&PathBuf>) -> i32 {
    let compiled = match load(file) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let text = crate::emit::emit(compiled.program(), target);
    match out {
        Some(path) => match std::fs::write(path, text) {
            Ok(()) => EXIT_OK,
            Err(e) => {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                EXIT_USAGE
            }
        },
        None => {
            // The module ends with a newline already.
            use std::io::Write;
            let _ = std::io::stdout().lock().write_all(text.as_bytes());
            EXIT_OK
        }
    }
}
