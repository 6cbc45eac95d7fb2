//! The workspace's lint policy holds for every crate: each one inherits
//! `[workspace.lints]` (which forbids `unsafe_code`), except the JIT, which
//! denies `unsafe_code` and allows it on the items its crate docs list.

use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// The `[section]` of a Cargo.toml, up to the next section header.
fn section<'a>(manifest: &'a str, header: &str) -> Option<&'a str> {
    let start = manifest.find(&format!("\n{header}\n"))? + header.len() + 2;
    let rest = &manifest[start..];
    Some(rest.find("\n[").map_or(rest, |end| &rest[..end]))
}

#[test]
fn the_workspace_forbids_unsafe_code() {
    let manifest = fs::read_to_string(root().join("Cargo.toml")).unwrap();
    let lints = section(&manifest, "[workspace.lints.rust]").expect("[workspace.lints.rust]");
    assert!(lints.contains("unsafe_code = \"forbid\""), "{lints}");
}

#[test]
fn every_crate_but_the_jit_inherits_the_workspace_lints() {
    let mut crates = 0;
    for entry in fs::read_dir(root().join("crates")).unwrap() {
        let dir = entry.unwrap().path();
        let Ok(manifest) = fs::read_to_string(dir.join("Cargo.toml")) else {
            continue;
        };
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        crates += 1;
        if name == "rewardc-jit" {
            let lints = section(&manifest, "[lints.rust]").expect("rewardc-jit: [lints.rust]");
            assert!(
                lints.contains("unsafe_code = \"deny\""),
                "rewardc-jit: {lints}"
            );
            let lib = fs::read_to_string(dir.join("src/lib.rs")).unwrap();
            assert!(
                lib.contains("#![deny(unsafe_code)]"),
                "rewardc-jit/src/lib.rs"
            );
            // call_kernel, its one call, and the drop that frees the code.
            assert_eq!(lib.matches("#[allow(unsafe_code)]").count(), 3);
        } else {
            let lints = section(&manifest, "[lints]")
                .unwrap_or_else(|| panic!("{name}/Cargo.toml has no [lints] section"));
            assert!(
                lints.trim() == "workspace = true",
                "{name}/Cargo.toml: [lints] must be `workspace = true`, found {lints:?}"
            );
        }
    }
    assert!(crates >= 9, "found only {crates} crates under crates/");
}
