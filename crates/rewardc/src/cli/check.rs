//! `rewardc check`.

use super::{read, Format, EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::diagnostics::{render_human, to_json, JsonDiagnostic};
use crate::{Diagnostic, Severity, SourceFile};
use std::path::PathBuf;

pub fn run(files: &[PathBuf], format: Format, deny_warnings: bool) -> i32 {
    let mut all: Vec<(SourceFile, Vec<Diagnostic>)> = Vec::new();
    let mut io_error = false;
    for path in files {
        let Ok(bytes) = read(path) else {
            io_error = true;
            continue;
        };
        let name = path.display().to_string();
        match crate::compile_bytes(&name, &bytes) {
            Ok(c) => all.push((c.source, c.warnings)),
            Err(f) => all.push((f.source, f.diagnostics)),
        }
    }
    let count = |s: Severity| {
        all.iter()
            .flat_map(|(_, d)| d)
            .filter(|d| d.severity == s)
            .count()
    };
    let (errors, warnings) = (count(Severity::Error), count(Severity::Warning));
    match format {
        Format::Json => {
            let json: Vec<JsonDiagnostic> = all
                .iter()
                .flat_map(|(f, ds)| ds.iter().map(move |d| to_json(d, f)))
                .collect();
            outln!(
                "{}",
                serde_json::to_string_pretty(&json).expect("diagnostics serialize")
            );
        }
        Format::Human => {
            for (file, diags) in &all {
                for d in diags {
                    outln!("{}", render_human(d, file));
                }
            }
            let plural = |n: usize, w: &str| format!("{n} {w}{}", if n == 1 { "" } else { "s" });
            let notes = count(Severity::Note);
            let notes_text = if notes > 0 {
                format!(", {}", plural(notes, "note"))
            } else {
                String::new()
            };
            if errors > 0 || warnings > 0 {
                outln!(
                    "{}: {}, {}{notes_text} in {}",
                    if errors > 0 { "error" } else { "warning" },
                    plural(errors, "error"),
                    plural(warnings, "warning"),
                    plural(all.len(), "file")
                );
            } else if notes > 0 && !io_error {
                outln!(
                    "ok: {} checked, no errors or warnings{notes_text}",
                    plural(all.len(), "file")
                );
            } else if !io_error {
                outln!("ok: {} checked, no problems", plural(all.len(), "file"));
            }
        }
    }
    if io_error {
        EXIT_USAGE
    } else if errors > 0 || (deny_warnings && warnings > 0) {
        EXIT_ERRORS
    } else {
        EXIT_OK
    }
}
