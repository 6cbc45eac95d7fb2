//! `rewardc eval`.

use super::{load, param_overrides, read, EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::{batch_json, Backend, Reward};
use std::path::Path;

pub fn run(file: &Path, inputs: &Path, params: &[String], backend: &str) -> i32 {
    let Some(backend) = Backend::parse(backend) else {
        eprintln!("error: unknown backend `{backend}`");
        eprintln!("help: the backends are `jit` (the default) and `interp`");
        return EXIT_USAGE;
    };
    let compiled = match load(file) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let program = compiled.program().program();
    let overrides = match param_overrides(program, params) {
        Ok(o) => o,
        Err(code) => return code,
    };
    let reward = match Reward::new(compiled.checked.program.clone(), backend) {
        Ok(r) => r.with_resolved(overrides),
        Err(d) => {
            eprint!("{}", crate::diagnostics::render_human(&d, &compiled.source));
            return EXIT_ERRORS;
        }
    };
    let text = match read(inputs) {
        Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
        Err(code) => return code,
    };
    let batch = match batch_json::parse(program, &text) {
        Ok(b) => b,
        Err(msg) => {
            eprintln!("error: {msg}");
            return EXIT_ERRORS;
        }
    };
    match reward.evaluate(&batch.view()) {
        Ok(ev) => {
            outln!("{}", batch_json::result(program, &ev));
            EXIT_OK
        }
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_ERRORS
        }
    }
}
