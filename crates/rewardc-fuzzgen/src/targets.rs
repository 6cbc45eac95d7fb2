//! The fuzz targets: each takes any bytes and panics when a property fails.

use crate::{ir, source, values};
use arbitrary::Unstructured;
use rewardc::{Compiled, Failed, Severity};
use rewardc_ir::Program;
use rewardc_syntax::ast::DeclKind;

/// A fuzz target: panics when a property fails on its input.
pub type Target = fn(&[u8]);

/// Every target, by the name its `fuzz/fuzz_targets/NAME.rs` and its
/// `regressions/NAME/` directory use.
pub const ALL: &[(&str, Target)] = &[
    ("parse_bytes", parse_bytes),
    ("check_generated", check_generated),
    ("jit_vs_interp", jit_vs_interp),
    ("validate_ir", validate_ir),
];

/// Arbitrary bytes through the whole front end (UTF-8, parse, check, lints),
/// as `rewardc check` and `rewardc.loads` run it.
pub fn parse_bytes(data: &[u8]) {
    match rewardc::compile_bytes("fuzz.reward", data) {
        Ok(compiled) => compiled_invariants(&compiled),
        Err(failed) => failed_invariants(&failed),
    }
}

/// Generated programs through the front end. A well-formed program checks,
/// with every declared term in its IR, in order; a mutated one checks or
/// gets well-formed errors.
pub fn check_generated(data: &[u8]) {
    let mut u = Unstructured::new(data);
    let Ok(mutate) = u.ratio(1, 2) else { return };
    let Ok(generated) = source::program(&mut u, mutate) else {
        return;
    };
    match rewardc::compile("generated.reward", &generated.text) {
        Ok(compiled) => {
            compiled_invariants(&compiled);
            if generated.well_formed {
                let ir = compiled.program().program();
                let terms: Vec<&str> = ir.terms.iter().map(|t| t.name.as_str()).collect();
                assert_eq!(
                    terms, generated.terms,
                    "the IR's terms differ from the declared ones\n{}",
                    generated.text
                );
                assert_eq!(
                    ir.success.is_some(),
                    generated.success,
                    "`success` lost or invented\n{}",
                    generated.text
                );
            }
        }
        Err(failed) => {
            assert!(
                !generated.well_formed,
                "a well-formed program was rejected\n{}\n{}",
                generated.text,
                failed.render()
            );
            failed_invariants(&failed);
        }
    }
}

/// Generated well-typed programs (checked sources, or IR built node by
/// node) on edge-value batches: the JIT agrees with the interpreter bit
/// for bit.
pub fn jit_vs_interp(data: &[u8]) {
    let mut u = Unstructured::new(data);
    let program = match u.int_in_range(0u8..=3) {
        Ok(0) => {
            let Ok(generated) = source::program(&mut u, false) else {
                return;
            };
            let compiled = rewardc::compile_unlinted("generated.reward", &generated.text)
                .unwrap_or_else(|f| {
                    panic!(
                        "a well-formed program was rejected\n{}\n{}",
                        generated.text,
                        f.render()
                    )
                });
            compiled.checked.program
        }
        Ok(1) => match ir::program(&mut u, 250) {
            Ok(p) => p,
            Err(_) => return,
        },
        _ => match ir::program(&mut u, 40) {
            Ok(p) => p,
            Err(_) => return,
        },
    };
    let Ok((n, data, params)) = values::case(&mut u, &program) else {
        return;
    };
    values::assert_backends_agree(&program, &params, n, &data);
}

/// IR JSON, as it arrives from pickles and `rewardc.from_ir`: raw text, or
/// a generated program's JSON with a few structural mutations. Whatever
/// validates runs on both backends without a panic, and they agree.
pub fn validate_ir(data: &[u8]) {
    let (raw, data) = match data.split_first() {
        Some((&mode, rest)) => (mode & 3 == 0, rest),
        None => return,
    };
    let mut u;
    let text = if raw {
        // The JSON text, then (after a NUL, which JSON never holds) the batch.
        let end = data.iter().position(|&b| b == 0).unwrap_or(data.len());
        u = Unstructured::new(&data[(end + 1).min(data.len())..]);
        String::from_utf8_lossy(&data[..end]).into_owned()
    } else {
        u = Unstructured::new(data);
        let Ok(program) = ir::program(&mut u, 30) else {
            return;
        };
        let mut json = serde_json::to_value(program.program()).expect("IR serializes");
        for _ in 0..u.int_in_range(1..=4).unwrap_or(1) {
            if mutate_json(&mut u, &mut json).is_err() {
                break;
            }
        }
        json.to_string()
    };
    let Ok(program) = Program::from_json(&text) else {
        return;
    };
    let Ok(valid) = rewardc_ir::validate(program) else {
        return;
    };
    // What `from_ir` does next: resolve the params and compile.
    let reward =
        rewardc::Reward::new(valid.clone(), rewardc::Backend::Jit).expect("validated IR compiles");
    let Ok((n, data, params)) = values::case(&mut u, &valid) else {
        return;
    };
    let params = if u.arbitrary().unwrap_or(false) {
        params
    } else {
        reward.flat_params().to_vec()
    };
    values::assert_backends_agree(&valid, &params, n, &data);
}

/// Replaces, removes or duplicates one piece of a JSON document.
fn mutate_json(u: &mut Unstructured<'_>, v: &mut serde_json::Value) -> arbitrary::Result<()> {
    use serde_json::Value as J;
    // Descend to a random node, more often to a shallow one.
    let descend = match v {
        J::Array(a) => !a.is_empty() && u.ratio(3, 4)?,
        J::Object(o) => !o.is_empty() && u.ratio(3, 4)?,
        _ => false,
    };
    if descend {
        return match v {
            J::Array(a) => {
                let i = u.choose_index(a.len())?;
                mutate_json(u, &mut a[i])
            }
            J::Object(o) => {
                let i = u.choose_index(o.len())?;
                let (_, child) = o.iter_mut().nth(i).expect("index in range");
                mutate_json(u, child)
            }
            _ => unreachable!(),
        };
    }
    const NUMBERS: &[f64] = &[
        0.0,
        1.0,
        2.0,
        3.0,
        -1.0,
        0.5,
        4294967295.0,
        4294967296.0,
        1e300,
    ];
    const STRINGS: &[&str] = &[
        "scalar",
        "bool",
        "vec3",
        "NaN",
        "inf",
        "-inf",
        "const",
        "input",
        "param",
        "unary",
        "binary",
        "select",
        "component",
        "make_vec3",
        "neg",
        "not",
        "norm",
        "sum",
        "log",
        "add",
        "pow",
        "lt",
        "and",
        "dot",
        "achieved_goal",
        "observation",
        "info",
        "",
    ];
    match (u.int_in_range(0u8..=6)?, &mut *v) {
        (0, J::Array(a)) if !a.is_empty() => {
            let i = u.choose_index(a.len())?;
            a.remove(i);
        }
        (0, J::Object(o)) if !o.is_empty() => {
            let i = u.choose_index(o.len())?;
            let key = o.keys().nth(i).expect("index in range").clone();
            o.remove(&key);
        }
        (1, J::Array(a)) if !a.is_empty() => {
            let i = u.choose_index(a.len())?;
            let item = a[i].clone();
            a.insert(u.choose_index(a.len())?, item);
        }
        (2, _) => *v = J::from(u.int_in_range(0u64..=12)?),
        (3, _) => *v = serde_json::json!(*u.choose(NUMBERS)?),
        (4, _) => *v = J::from(*u.choose(STRINGS)?),
        (5, _) => *v = J::from(u.arbitrary::<u64>()?),
        _ => {
            *v = match u.int_in_range(0u8..=3)? {
                0 => J::Null,
                1 => J::Bool(u.arbitrary()?),
                2 => J::Array(vec![]),
                _ => J::Object(serde_json::Map::new()),
            }
        }
    }
    Ok(())
}

/// What holds for any source that compiles: its IR survives a JSON round
/// trip through validation, and warnings are not errors.
fn compiled_invariants(compiled: &Compiled) {
    let json = compiled.program().program().to_json_pretty();
    let back = Program::from_json(&json).expect("the checker's IR parses back");
    let back = rewardc_ir::validate(back).expect("the checker's IR validates again");
    assert_eq!(back.program().to_json_pretty(), json, "IR round trip");
    for w in &compiled.warnings {
        assert_ne!(
            w.severity,
            Severity::Error,
            "an error among warnings: {w:?}"
        );
        spans_inside(w, &compiled.source.text);
    }
    // Every declared term reaches the IR, in declaration order (the AST is
    // parsed again here only when it is shallow enough for this thread).
    let text = &compiled.source.text;
    if rewardc_syntax::nesting_bound(text) <= 32 {
        let file = rewardc::parse(text).expect("a compiled source parses");
        let declared: Vec<&str> = file
            .decls
            .iter()
            .filter_map(|d| match &d.kind {
                // A machine's reward is a term of its name.
                DeclKind::Term { name, .. }
                | DeclKind::Shaping { name, .. }
                | DeclKind::Machine { name, .. } => Some(name.name.as_str()),
                _ => None,
            })
            .collect();
        let ir: Vec<&str> = compiled
            .program()
            .program()
            .terms
            .iter()
            .map(|t| t.name.as_str())
            .collect();
        assert_eq!(
            ir, declared,
            "a declared term is missing from the IR\n{text}"
        );
    }
}

/// What holds for any source that fails: at least one error, every
/// diagnostic points inside the source, and it renders.
fn failed_invariants(failed: &Failed) {
    assert!(
        failed
            .diagnostics
            .iter()
            .any(|d| d.severity == Severity::Error),
        "failed without an error: {:?}",
        failed.diagnostics
    );
    for d in &failed.diagnostics {
        spans_inside(d, &failed.source.text);
        assert!(
            !d.message.is_empty() && !d.message.contains("Rule::"),
            "{d:?}"
        );
    }
    let rendered = failed.render();
    assert!(!rendered.is_empty());
    for d in &failed.diagnostics {
        let _ = rewardc::diagnostics::to_json(d, &failed.source);
    }
}

fn spans_inside(d: &rewardc::Diagnostic, text: &str) {
    for label in &d.labels {
        assert!(
            label.span.start <= label.span.end && label.span.end <= text.len() + 1,
            "a label outside the source ({} bytes): {d:?}",
            text.len()
        );
    }
}
