//! Rendering diagnostics at the edges: rustc-style text and JSON.

use crate::{Diagnostic, SourceFile, Span};
use serde::Serialize;
use std::fmt::Write;

/// Renders `diag` against `file` the way rustc does:
///
/// ```text
/// error[E0003]: unknown name `gaol`
///  --> rewards/a.reward:9:24
///   |
/// 9 | let d = dist(achieved, gaol)
///   |                        ^^^^ not declared before this use
///   |
///   = help: did you mean `goal`?
/// ```
pub fn render_human(diag: &Diagnostic, file: &SourceFile) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}[{}]: {}",
        diag.severity.as_str(),
        diag.code.as_str(),
        diag.message
    );

    // Labels resolved to lines, sorted by position; the primary one names the location.
    let mut labels: Vec<(usize, usize, usize, &crate::Label)> = diag
        .labels
        .iter()
        .map(|l| {
            let start = file.line_col(l.span.start);
            let end = file.line_col(l.span.end.max(l.span.start));
            let end_col = if end.line == start.line {
                end.column
            } else {
                file.line_text(start.line).chars().count() + 1
            };
            (start.line, start.column, end_col.max(start.column + 1), l)
        })
        .collect();
    labels.sort_by_key(|&(line, col, _, l)| (line, col, !l.primary));
    let width = labels
        .iter()
        .map(|l| l.0)
        .max()
        .unwrap_or(1)
        .to_string()
        .len();
    let pad = " ".repeat(width);

    let location = diag
        .primary_span()
        .or_else(|| diag.labels.first().map(|l| l.span));
    match location {
        Some(span) => {
            let lc = file.line_col(span.start);
            let _ = writeln!(out, "{pad}--> {}:{}:{}", file.name, lc.line, lc.column);
        }
        None => {
            let _ = writeln!(out, "{pad}--> {}", file.name);
        }
    }
    if !labels.is_empty() {
        let _ = writeln!(out, "{pad} |");
        let mut last_line = 0;
        // Long lines are shown as a window around their first label.
        let mut shift = 0;
        for (line, col, end_col, label) in &labels {
            if *line != last_line {
                if last_line != 0 && *line > last_line + 1 {
                    let _ = writeln!(out, "{pad} ...");
                }
                let (text, s) = window(file.line_text(*line), *col);
                shift = s;
                let _ = writeln!(out, "{line:>width$} | {text}");
                last_line = *line;
            }
            let marker = if label.primary { '^' } else { '-' };
            let col = col.saturating_sub(shift).max(1);
            let end_col = end_col.saturating_sub(shift).clamp(col + 1, col + WINDOW);
            let underline: String = std::iter::repeat_n(marker, end_col - col).collect();
            let mut row = format!("{pad} | {}{}", " ".repeat(col - 1), underline);
            if !label.message.is_empty() {
                row.push(' ');
                row.push_str(&label.message);
            }
            let _ = writeln!(out, "{}", row.trim_end());
        }
    }
    if !diag.notes.is_empty() || diag.help.is_some() {
        let _ = writeln!(out, "{pad} |");
        for note in &diag.notes {
            let _ = writeln!(out, "{pad} = note: {note}");
        }
        if let Some(help) = &diag.help {
            let _ = writeln!(out, "{pad} = help: {help}");
        }
    }
    out
}

/// The widest source excerpt shown, in characters.
const WINDOW: usize = 100;

/// The part of `line` to show so that 1-based column `col` is visible, with
/// control characters made printable, and how many columns were cut on the left.
fn window(line: &str, col: usize) -> (String, usize) {
    let clean = |c: char| {
        if c == '\t' {
            ' '
        } else if c.is_control() {
            '\u{FFFD}'
        } else {
            c
        }
    };
    let chars: Vec<char> = line.chars().map(clean).collect();
    if chars.len() <= WINDOW {
        return (chars.into_iter().collect(), 0);
    }
    let start = col
        .saturating_sub(WINDOW / 2)
        .min(chars.len().saturating_sub(WINDOW));
    let end = (start + WINDOW).min(chars.len());
    let mut text = String::new();
    // "..." replaces three characters so the columns after it stay aligned.
    let (mut from, mut cut) = (start, start);
    if start > 0 {
        text.push_str("...");
        from = start + 3;
        cut = start;
    }
    text.extend(&chars[from.min(end)..end]);
    if end < chars.len() {
        text.push_str("...");
    }
    (text, cut)
}

/// A diagnostic as printed by `rewardc check --format json`.
#[derive(Debug, Clone, Serialize)]
pub struct JsonDiagnostic {
    pub code: &'static str,
    pub name: &'static str,
    pub severity: &'static str,
    pub message: String,
    pub file: String,
    /// 1-based line and column of the primary label (1, 1 without labels).
    pub line: usize,
    pub column: usize,
    pub end_line: usize,
    pub end_column: usize,
    pub labels: Vec<JsonLabel>,
    pub notes: Vec<String>,
    pub help: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct JsonLabel {
    pub message: String,
    pub primary: bool,
    /// Byte offsets into the file.
    pub start: usize,
    pub end: usize,
    pub line: usize,
    pub column: usize,
    pub end_line: usize,
    pub end_column: usize,
}

fn json_label(file: &SourceFile, span: Span, message: &str, primary: bool) -> JsonLabel {
    let s = file.line_col(span.start);
    let e = file.line_col(span.end);
    JsonLabel {
        message: message.to_string(),
        primary,
        start: span.start,
        end: span.end,
        line: s.line,
        column: s.column,
        end_line: e.line,
        end_column: e.column,
    }
}

pub fn to_json(diag: &Diagnostic, file: &SourceFile) -> JsonDiagnostic {
    let labels: Vec<JsonLabel> = diag
        .labels
        .iter()
        .map(|l| json_label(file, l.span, &l.message, l.primary))
        .collect();
    let main = labels.iter().find(|l| l.primary).or(labels.first());
    let (line, column, end_line, end_column) = main
        .map(|l| (l.line, l.column, l.end_line, l.end_column))
        .unwrap_or((1, 1, 1, 1));
    JsonDiagnostic {
        code: diag.code.as_str(),
        name: diag.code.name(),
        severity: diag.severity.as_str(),
        message: diag.message.clone(),
        file: file.name.clone(),
        line,
        column,
        end_line,
        end_column,
        labels,
        notes: diag.notes.clone(),
        help: diag.help.clone(),
    }
}

/// Renders a diagnostic that has no source location (e.g. about a command-line argument).
pub fn render_plain(diag: &Diagnostic) -> String {
    let mut out = format!(
        "{}[{}]: {}\n",
        diag.severity.as_str(),
        diag.code.as_str(),
        diag.message
    );
    for note in &diag.notes {
        let _ = writeln!(out, "  = note: {note}");
    }
    if let Some(help) = &diag.help {
        let _ = writeln!(out, "  = help: {help}");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Code;

    #[test]
    fn renders_like_rustc() {
        let file = SourceFile::new("a.reward", "reward a\nlet d = dist(x, gaol)\n");
        let d = Diagnostic::new(Code::UnknownName, "unknown name `gaol`")
            .primary(Span::new(25, 29), "not declared before this use")
            .help("did you mean `goal`?");
        let text = render_human(&d, &file);
        assert_eq!(
            text,
            "error[E0003]: unknown name `gaol`\n --> a.reward:2:17\n  |\n2 | let d = dist(x, gaol)\n  |                 ^^^^ not declared before this use\n  |\n  = help: did you mean `goal`?\n"
        );
        let j = to_json(&d, &file);
        assert_eq!((j.line, j.column, j.end_column), (2, 17, 21));
    }
}
