//! File-driven tests over `tests/ui/` at the repository root.
//!
//! - `invalid/NAME.reward` must fail to compile; its rendered diagnostics
//!   must equal `invalid/NAME.stderr`.
//! - `valid/NAME.reward` must compile without errors; when
//!   `valid/NAME.inputs.json` exists, evaluating it with every backend must
//!   give `valid/NAME.expected.json` (the `rewardc eval` output shape, values
//!   computed independently of rewardc), compared with a 1e-12 relative
//!   tolerance on numbers and exactly on strings and bools.
//! - `lints/NAME.reward` must compile without errors; the lints' rendered
//!   warnings and notes must equal `lints/NAME.stderr`.
//! - every file under `rewards/` must compile without errors.
//!
//! `BLESS=1 cargo test --test ui` rewrites the `.stderr` snapshots (review
//! the diff!). Expected values of valid programs are never blessed.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files(&p, ext));
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
    out.sort();
    out
}

fn rel(p: &Path) -> String {
    p.strip_prefix(root()).unwrap().display().to_string()
}

/// Compares `rendered` with `case`'s `.stderr` snapshot (or, when
/// blessing, writes it): the failure, if any.
fn snapshot(case: &Path, rendered: &str, bless: bool) -> Option<String> {
    let snap = case.with_extension("stderr");
    if bless {
        std::fs::write(&snap, rendered).unwrap();
        return None;
    }
    match std::fs::read_to_string(&snap) {
        Ok(expected) if expected == rendered => None,
        Ok(expected) => Some(format!(
            "{}:\n--- expected\n{expected}\n+++ got\n{rendered}",
            rel(case)
        )),
        Err(_) => Some(format!(
            "{}: no snapshot {} (run with BLESS=1)\n{rendered}",
            rel(case),
            rel(&snap)
        )),
    }
}

/// Each `.reward` under `tests/ui/DIR`, compiled and rendered by `render` (or a failure
/// message), against its snapshot: the cases and the failures.
fn snapshot_cases(
    dir: &str,
    render: impl Fn(&Path, Result<rewardc::Compiled, rewardc::Failed>) -> Result<String, String>,
) -> (Vec<PathBuf>, Vec<String>) {
    let dir = root().join("tests/ui").join(dir);
    let cases = files(&dir, "reward");
    assert!(!cases.is_empty(), "no cases under {}", dir.display());
    let bless = std::env::var_os("BLESS").is_some();
    let mut failures = Vec::new();
    for case in &cases {
        let bytes = std::fs::read(case).unwrap();
        match render(case, rewardc::compile_bytes(&rel(case), &bytes)) {
            Ok(rendered) => failures.extend(snapshot(case, &rendered, bless)),
            Err(failure) => failures.push(failure),
        }
    }
    (cases, failures)
}

#[test]
fn invalid_programs_match_their_snapshots() {
    let (cases, failures) = snapshot_cases("invalid", |case, compiled| match compiled {
        Ok(_) => Err(format!("{}: compiled, but it is under invalid/", rel(case))),
        Err(f) => Ok(f.render()),
    });
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

fn compile_ok(path: &Path) -> rewardc::Compiled {
    let bytes = std::fs::read(path).unwrap();
    match rewardc::compile_bytes(&rel(path), &bytes) {
        Ok(c) => c,
        Err(f) => panic!("{} does not compile:\n{}", rel(path), f.render()),
    }
}

#[test]
fn lint_programs_match_their_snapshots() {
    let (_, failures) = snapshot_cases("lints", |case, compiled| match compiled {
        Ok(c) => Ok(c
            .warnings
            .iter()
            .map(|d| rewardc::diagnostics::render_human(d, &c.source))
            .collect::<Vec<_>>()
            .join("\n")),
        Err(f) => Err(format!("{}: does not compile:\n{}", rel(case), f.render())),
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_shipped_reward_compiles() {
    let cases = files(&root().join("rewards"), "reward");
    assert!(cases.len() >= 4, "the paper's rewards are missing");
    for case in &cases {
        compile_ok(case);
    }
}

fn close(a: &serde_json::Value, b: &serde_json::Value, at: &str) -> Result<(), String> {
    use serde_json::Value as J;
    match (a, b) {
        (J::Number(x), J::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if x == y || (x - y).abs() <= 1e-12 * x.abs().max(y.abs()) {
                Ok(())
            } else {
                Err(format!("{at}: expected {y}, got {x}"))
            }
        }
        (J::Array(x), J::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .try_for_each(|(i, (p, q))| close(p, q, &format!("{at}[{i}]"))),
        (J::Object(x), J::Object(y)) => {
            let (kx, ky): (Vec<_>, Vec<_>) = (x.keys().collect(), y.keys().collect());
            if kx != ky {
                return Err(format!("{at}: keys {kx:?} differ from expected {ky:?}"));
            }
            x.iter()
                .try_for_each(|(k, v)| close(v, &y[k], &format!("{at}.{k}")))
        }
        _ if a == b => Ok(()),
        _ => Err(format!("{at}: expected {b}, got {a}")),
    }
}

#[test]
fn valid_programs_evaluate_as_expected() {
    let cases = files(&root().join("tests/ui/valid"), "reward");
    assert!(!cases.is_empty());
    let mut failures = Vec::new();
    let mut evaluated = 0;
    for case in &cases {
        let compiled = compile_ok(case);
        let inputs = case.with_extension("inputs.json");
        let Ok(text) = std::fs::read_to_string(&inputs) else {
            continue;
        };
        let expected: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(case.with_extension("expected.json")).unwrap(),
        )
        .unwrap();
        for backend in rewardc::Backend::ALL {
            let reward = rewardc::Reward::new(compiled.program().clone(), *backend).unwrap();
            let got = rewardc::batch_json::evaluate(&reward, &text)
                .unwrap_or_else(|e| panic!("{}: {e}", rel(case)));
            if let Err(e) = close(&got, &expected, &format!("{} ({backend:?})", rel(case))) {
                failures.push(e);
            }
        }
        evaluated += 1;
    }
    assert!(evaluated > 0, "no valid case has inputs");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `make demo` evaluates the paper's rewards on the example batches.
#[test]
fn the_demo_batches_fit_the_paper_rewards() {
    for (reward, batch) in [
        ("vanilla", "goal_batch"),
        ("z_priority", "paper_batch"),
        ("axes_priority", "paper_batch"),
        ("manhattan", "paper_batch"),
    ] {
        let compiled = compile_ok(&root().join(format!("rewards/paper/{reward}.reward")));
        let text = std::fs::read_to_string(root().join(format!("examples/{batch}.json"))).unwrap();
        let reward =
            rewardc::Reward::new(compiled.program().clone(), rewardc::Backend::default()).unwrap();
        let out = rewardc::batch_json::evaluate(&reward, &text)
            .unwrap_or_else(|e| panic!("{batch} for {reward:?}: {e}"));
        assert_eq!(out["total"].as_array().unwrap().len(), 4);
    }
}
