//! Suppression comments: `# rewardc: allow(NAME, ...)` on the line of a
//! lint's primary label, or on the line above, silences that lint there.
//! A lint may be named by its name (`dominant-term`) or code (`W0001`).

use rewardc_diagnostics::{Diagnostic, SourceFile};
use std::collections::HashMap;

/// The marker that starts a suppression inside a comment.
pub const MARKER: &str = "rewardc: allow(";

/// The lints allowed on each line (1-based).
#[derive(Debug, Clone, Default)]
pub struct Suppressions {
    lines: HashMap<usize, Vec<String>>,
}

impl Suppressions {
    pub fn parse(source: &SourceFile) -> Suppressions {
        let mut lines: HashMap<usize, Vec<String>> = HashMap::new();
        for (i, line) in source.text.split('\n').enumerate() {
            // The language has no strings: every `#` starts a comment.
            let Some(hash) = line.find('#') else { continue };
            let mut rest = &line[hash + 1..];
            while let Some(at) = rest.find(MARKER) {
                rest = &rest[at + MARKER.len()..];
                let Some(close) = rest.find(')') else { break };
                let names = rest[..close]
                    .split(',')
                    .map(|n| n.trim().to_ascii_lowercase())
                    .filter(|n| !n.is_empty());
                lines.entry(i + 1).or_default().extend(names);
                rest = &rest[close..];
            }
        }
        Suppressions { lines }
    }

    /// Whether `diag` is allowed where its primary label is.
    pub fn allows(&self, diag: &Diagnostic, source: &SourceFile) -> bool {
        let Some(span) = diag.primary_span() else {
            return false;
        };
        let line = source.line_col(span.start).line;
        let code = diag.code.as_str().to_ascii_lowercase();
        let name = diag.code.name();
        [line, line.saturating_sub(1)]
            .iter()
            .filter_map(|l| self.lines.get(l))
            .flatten()
            .any(|n| *n == code || n == name)
    }
}
