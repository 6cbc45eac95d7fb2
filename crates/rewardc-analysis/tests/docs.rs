//! Lint documentation is generated from each lint's doc comment.
//!
//! Every pass in `src/lints/NAME.rs` carries a doc comment with the
//! sections `## What it does`, `## Why it matters`, `## Example` (a
//! ```` ```reward ```` block) and `## Fix` (prose and a ```` ```reward ````
//! block). This test
//!
//! - compiles each example and checks that the lint fires on it, and that
//!   it does not fire on the fixed example;
//! - renders the page `crates/rewardc-diagnostics/errors/CODE.md` (what `rewardc explain CODE`
//!   prints) with the example's actual diagnostics, and the generated part
//!   of `docs/lints.md`;
//! - fails when the files on disk differ. `BLESS=1 cargo test -p
//!   rewardc-analysis --test docs` rewrites them (review the diff).

use rewardc_analysis::{lints::LINTS, LintConfig};
use rewardc_diagnostics::{render_human, Severity, SourceFile};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// The line in `docs/lints.md` after which everything is generated.
const MARKER: &str = "<!-- Everything below is generated from the lints' doc comments by crates/rewardc-analysis/tests/docs.rs; edit those, then run `BLESS=1 cargo test -p rewardc-analysis --test docs`. -->";

struct Doc {
    what: String,
    why: String,
    example: String,
    fix_prose: String,
    fix: String,
}

/// The `///` comment right above `pub struct` in a lint's file.
fn doc_comment(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.starts_with("pub struct "))
        .expect("a `pub struct` for the lint");
    let mut start = at;
    while start > 0 && lines[start - 1].trim_start().starts_with("///") {
        start -= 1;
    }
    lines[start..at]
        .iter()
        .map(|l| {
            let l = l.trim_start().trim_start_matches("///");
            l.strip_prefix(' ').unwrap_or(l)
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Splits `## Heading` sections.
fn sections(doc: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            out.push((h.trim().to_string(), String::new()));
        } else if let Some(last) = out.last_mut() {
            last.1.push_str(line);
            last.1.push('\n');
        }
    }
    for s in &mut out {
        s.1 = s.1.trim().to_string();
    }
    out
}

/// The prose before a ```reward block, and the block's contents.
fn split_block(text: &str) -> (String, String) {
    let open = text.find("```reward\n").expect("a ```reward block");
    let body = &text[open + "```reward\n".len()..];
    let close = body.find("```").expect("a closed block");
    (text[..open].trim().to_string(), body[..close].to_string())
}

fn parse_doc(text: &str, file: &str) -> Doc {
    let secs = sections(&doc_comment(text));
    let get = |name: &str| {
        secs.iter()
            .find(|s| s.0 == name)
            .map(|s| s.1.clone())
            .unwrap_or_else(|| panic!("{file}: no `## {name}` section"))
    };
    let (_, example) = split_block(&get("Example"));
    let (fix_prose, fix) = split_block(&get("Fix"));
    Doc {
        what: get("What it does"),
        why: get("Why it matters"),
        example,
        fix_prose,
        fix,
    }
}

/// The diagnostics of lint `code` on `src`, rendered; panics if `src` does not compile.
fn run(src: &str, code: rewardc_diagnostics::Code, what: &str) -> Vec<String> {
    let file = rewardc_syntax::parse(src)
        .unwrap_or_else(|d| panic!("{what} does not parse: {}", d.message));
    let name = format!("{}.reward", file.name.name);
    let source = SourceFile::new(name, src);
    let checked = rewardc_check::check(&file, &source).unwrap_or_else(|ds| {
        panic!(
            "{what} does not check: {}",
            ds.iter()
                .map(|d| render_human(d, &source))
                .collect::<String>()
        )
    });
    rewardc_analysis::run(&file, &checked, &source, &LintConfig::default(), LINTS)
        .iter()
        .filter(|d| d.code == code)
        .map(|d| render_human(d, &source))
        .collect()
}

fn lower_first(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_lowercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

/// The page of one lint, and its section in `docs/lints.md`.
fn page(lint: &dyn rewardc_analysis::Lint) -> (String, String) {
    let info = lint.code().info();
    let file = format!("src/lints/{}.rs", info.name.replace('-', "_"));
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(&file))
        .unwrap_or_else(|e| panic!("{file}: {e}"));
    let doc = parse_doc(&text, &file);
    let fired = run(&doc.example, lint.code(), &format!("{file}: the example"));
    assert!(
        !fired.is_empty(),
        "{file}: `{}` does not fire on its example",
        info.name
    );
    let quiet = run(&doc.fix, lint.code(), &format!("{file}: the fixed example"));
    assert!(
        quiet.is_empty(),
        "{file}: `{}` fires on its fixed example:\n{}",
        info.name,
        quiet.join("\n")
    );
    let severity = match info.severity {
        Severity::Note => {
            "It is a note: it informs, and never fails `rewardc check --deny-warnings`."
        }
        _ => "It is a warning: `rewardc check --deny-warnings` fails on it.",
    };
    let body = format!(
        "{}\n\n{}\n\n```reward\n{}```\n\n```text\n{}```\n\nFix: {}\n\n```reward\n{}```\n\n{severity} Where it is intended, allow it with \
         `# rewardc: allow({})` on the reported line or the line above.\n",
        doc.what,
        doc.why,
        doc.example,
        fired.join("\n"),
        lower_first(&doc.fix_prose),
        doc.fix,
        info.name
    );
    (
        format!("# {}: {}\n\n{body}", info.code, info.name),
        format!("## {}: {}\n\n{body}", info.code, info.name),
    )
}

#[test]
fn lint_pages_are_generated_from_doc_comments() {
    let bless = std::env::var_os("BLESS").is_some();
    let mut stale = Vec::new();
    let mut table = String::from("| Code | Name | Severity | Reports |\n|---|---|---|---|\n");
    let mut sections = String::new();
    for lint in LINTS {
        let info = lint.code().info();
        let (page, section) = page(*lint);
        // `rewardc explain` prints the page compiled into the registry.
        if !bless && info.explanation != page {
            stale.push(format!(
                "crates/rewardc-diagnostics/errors/{}.md (as compiled in)",
                info.code
            ));
        }
        let path = root().join(format!(
            "crates/rewardc-diagnostics/errors/{}.md",
            info.code
        ));
        if bless {
            std::fs::write(&path, &page).unwrap();
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(page.as_str()) {
            stale.push(format!(
                "crates/rewardc-diagnostics/errors/{}.md",
                info.code
            ));
        }
        table.push_str(&format!(
            "| [{}](../crates/rewardc-diagnostics/errors/{}.md) | `{}` | {} | {} |\n",
            info.code,
            info.code,
            info.name,
            info.severity.as_str(),
            info.summary
        ));
        sections.push('\n');
        sections.push_str(&section);
    }
    let path = root().join("docs/lints.md");
    let current = std::fs::read_to_string(&path).unwrap_or_default();
    let intro = match current.find(MARKER) {
        Some(at) => current[..at].to_string(),
        None => "# Lints\n\n".to_string(),
    };
    let lints_md = format!("{intro}{MARKER}\n\n{table}{sections}");
    if bless {
        std::fs::write(&path, &lints_md).unwrap();
    } else if current != lints_md {
        stale.push("docs/lints.md".into());
    }
    assert!(
        stale.is_empty(),
        "out of date (run `BLESS=1 cargo test -p rewardc-analysis --test docs`, then rebuild): {}",
        stale.join(", ")
    );
}

#[test]
fn every_lint_has_its_own_file_and_a_warning_or_note_code() {
    for lint in LINTS {
        let info = lint.code().info();
        assert!(
            info.code.starts_with('W'),
            "{} is not a lint code",
            info.code
        );
        assert!(
            matches!(info.severity, Severity::Warning | Severity::Note),
            "{} must be a warning or a note",
            info.code
        );
        let file = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("src/lints/{}.rs", info.name.replace('-', "_")));
        assert!(
            file.exists(),
            "{} has no file {}",
            info.name,
            file.display()
        );
    }
    let codes: Vec<_> = LINTS.iter().map(|l| l.code()).collect();
    let mut sorted = codes.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(
        codes, sorted,
        "LINTS must list each lint once, in code order"
    );
}
