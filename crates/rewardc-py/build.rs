//! With the `bundle-cli` feature (pyproject.toml turns it on for maturin),
//! builds the `rewardc` command-line binary and places it at
//! `python/rewardc/bin/rewardc`, where the Python package's `rewardc`
//! command runs it and the wheel picks it up. The extension itself does not
//! link the command line (clap, `fmt`, `lsp`): it depends on the facade
//! without its `cli` feature, so the one CLI is the binary's.
//!
//! The binary is built by a nested cargo in its own target directory
//! (`TARGET/cli-bundle`: the outer build holds the lock on its own) with
//! the workspace's release profile, which has no debug info, and stripped
//! of its symbols too (as maturin strips the extension).
//!
//! `REWARDC_CLI_BIN=PATH` skips that second release build of the whole
//! workspace: the binary at PATH (the Makefile's `cargo build --release`,
//! in the one target dir) is copied and stripped with `strip` instead.

use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if env::var_os("CARGO_FEATURE_BUNDLE_CLI").is_none() {
        return;
    }
    let manifest = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let workspace = manifest.join("../..");
    for input in ["crates", "Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={}", workspace.join(input).display());
    }
    println!("cargo:rerun-if-env-changed=CARGO_TARGET_DIR");
    println!("cargo:rerun-if-env-changed=REWARDC_CLI_BIN");
    let exe = format!("rewardc{}", env::consts::EXE_SUFFIX);
    let bin = workspace.join("python/rewardc/bin");
    std::fs::create_dir_all(&bin).expect("cannot create python/rewardc/bin");
    if let Some(prebuilt) = env::var_os("REWARDC_CLI_BIN") {
        let prebuilt = PathBuf::from(prebuilt);
        println!("cargo:rerun-if-changed={}", prebuilt.display());
        assert!(
            prebuilt.is_file(),
            "REWARDC_CLI_BIN={} is not a file (build it first: cargo build --release -p rewardc)",
            prebuilt.display()
        );
        copy(&prebuilt, &bin.join(&exe));
        strip(&bin.join(&exe));
        return;
    }
    let target_dir = env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace.join("target"))
        .join("cli-bundle");
    let cargo = env::var_os("CARGO").expect("set by cargo");
    let status = Command::new(cargo)
        .current_dir(&workspace)
        .args([
            "build",
            "--release",
            "--locked",
            "-p",
            "rewardc",
            "--bin",
            "rewardc",
        ])
        .arg("--target-dir")
        .arg(&target_dir)
        .env("CARGO_PROFILE_RELEASE_STRIP", "symbols")
        // The outer build's flags for this crate, not for the binary: the
        // nested cargo reads RUSTFLAGS and the configuration itself.
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_TARGET_DIR")
        .status()
        .expect("cannot run cargo to build the `rewardc` binary");
    assert!(status.success(), "building the `rewardc` binary failed");

    let built = target_dir.join("release").join(&exe);
    copy(&built, &bin.join(&exe));
}

/// Strips the symbols of the copied binary, as the nested build's
/// `CARGO_PROFILE_RELEASE_STRIP=symbols` would have.
fn strip(binary: &Path) {
    let status = Command::new("strip")
        .arg("--strip-all")
        .arg(binary)
        .status()
        .expect("cannot run `strip` on the bundled `rewardc` binary (binutils)");
    assert!(status.success(), "`strip` failed on {}", binary.display());
}

/// Replaces `to` by a copy of `from` (through a temporary file, so a
/// `rewardc` running from `to` keeps its old image).
fn copy(from: &Path, to: &Path) {
    let partial = to.with_extension("partial");
    std::fs::copy(from, &partial).expect("cannot copy the `rewardc` binary");
    std::fs::rename(&partial, to).expect("cannot install the `rewardc` binary");
}
