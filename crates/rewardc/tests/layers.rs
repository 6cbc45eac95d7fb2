//! Dependencies point one way: from the Cargo manifests, no crate depends on
//! a crate of its own stage or a later one, and no dev-dependency closes a
//! cycle (a crate's tests may use a later stage only if that stage does not
//! depend on the crate itself). ARCHITECTURE.md draws the same order.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Every workspace crate with its stage: a crate may depend only on crates
/// of lower stages. Written once, here; a new crate must be given a stage.
const STAGES: &[(&str, u32)] = &[
    ("rewardc-diagnostics", 0),
    ("rewardc-syntax", 1),
    ("rewardc-ir", 1),
    ("rewardc-fmt", 2),
    ("rewardc-check", 2),
    ("rewardc-interp", 2),
    ("rewardc-jit", 2),
    ("rewardc-emit", 2),
    ("rewardc-analysis", 3),
    ("rewardc-lsp", 4),
    ("rewardc", 5),
    ("rewardc-py", 6),
    ("rewardc-fuzzgen", 6),
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// The workspace crates named in one `[section]` of a manifest.
fn deps(manifest: &str, header: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut inside = false;
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            inside = line == header;
            continue;
        }
        if !inside {
            continue;
        }
        let name = line.split(['=', '.', ' ']).next().unwrap_or("");
        if name.starts_with("rewardc") {
            out.insert(name.to_string());
        }
    }
    out
}

struct Manifests {
    normal: BTreeMap<String, BTreeSet<String>>,
    dev: BTreeMap<String, BTreeSet<String>>,
}

fn manifests() -> Manifests {
    let mut normal = BTreeMap::new();
    let mut dev = BTreeMap::new();
    for entry in fs::read_dir(root().join("crates")).unwrap() {
        let dir = entry.unwrap().path();
        let Ok(manifest) = fs::read_to_string(dir.join("Cargo.toml")) else {
            continue;
        };
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let mut all = deps(&manifest, "[dependencies]");
        all.extend(deps(&manifest, "[build-dependencies]"));
        normal.insert(name.clone(), all);
        dev.insert(name, deps(&manifest, "[dev-dependencies]"));
    }
    assert!(normal.len() >= 12, "found only {} crates", normal.len());
    Manifests { normal, dev }
}

fn stage(name: &str) -> u32 {
    STAGES
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| {
            panic!(
                "crate `{name}` has no stage: add it to STAGES in {}",
                file!()
            )
        })
        .1
}

#[test]
fn every_crate_has_a_stage() {
    let m = manifests();
    for name in m.normal.keys() {
        stage(name);
    }
    for (name, _) in STAGES {
        assert!(
            m.normal.contains_key(*name),
            "STAGES names `{name}`, which is not a crate"
        );
    }
}

#[test]
fn dependencies_point_to_earlier_stages_only() {
    let m = manifests();
    let mut wrong = Vec::new();
    for (name, deps) in &m.normal {
        for dep in deps {
            if stage(dep) >= stage(name) {
                wrong.push(format!(
                    "{name} (stage {}) -> {dep} (stage {})",
                    stage(name),
                    stage(dep)
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "dependencies against the stage order:\n{}",
        wrong.join("\n")
    );
}

/// Everything `name` depends on, transitively, through normal dependencies.
fn closure(m: &Manifests, name: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut todo = vec![name.to_string()];
    while let Some(n) = todo.pop() {
        for d in m.normal.get(&n).into_iter().flatten() {
            if seen.insert(d.clone()) {
                todo.push(d.clone());
            }
        }
    }
    seen
}

#[test]
fn no_dev_dependency_closes_a_cycle() {
    let m = manifests();
    let mut cycles = Vec::new();
    for (name, devs) in &m.dev {
        for dev in devs {
            if dev == name || closure(&m, dev).contains(name) {
                cycles.push(format!("{name} [dev] -> {dev}, which depends on {name}"));
            }
        }
    }
    assert!(
        cycles.is_empty(),
        "dev-dependency cycles:\n{}",
        cycles.join("\n")
    );
}

#[test]
fn the_parser_of_this_test_reads_each_kind_of_dependency_line() {
    let manifest = "[package]\nname = \"x\"\n[dependencies]\nrewardc-ir.workspace = true\n\
                    rewardc = { workspace = true }\nserde = \"1\"\n[dev-dependencies]\nrewardc-jit.workspace = true\n";
    assert_eq!(
        deps(manifest, "[dependencies]"),
        BTreeSet::from(["rewardc-ir".to_string(), "rewardc".to_string()])
    );
    assert_eq!(
        deps(manifest, "[dev-dependencies]"),
        BTreeSet::from(["rewardc-jit".to_string()])
    );
}
