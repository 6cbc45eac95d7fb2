//! One open `.reward` file: its text, tokens, declarations and what the
//! compiler said about it, with the queries the requests need.

use crate::Outcome;
use lsp_types::{Position, Range};
use rewardc_analysis::{analyze, analyze_partial, AbstractValue, Ranges};
use rewardc_check::{Checked, Known, Partial, Slot};
use rewardc_diagnostics::{Diagnostic, SourceFile, Span};
use rewardc_fmt::lex::{lex, Token, TokenKind};
use rewardc_ir::{Program, Type};
use rewardc_syntax::ast::{DeclKind, File};

/// A declared name.
#[derive(Debug, Clone)]
pub struct Decl {
    /// Its position among the file's declarations (`File::decls`).
    pub order: usize,
    pub keyword: &'static str,
    pub name: String,
    pub name_span: Span,
    /// The whole declaration.
    pub span: Span,
    /// For inputs: the type, range and source as written.
    pub ty: Option<String>,
    pub range: Option<String>,
    pub source: Option<String>,
}

pub struct Document {
    pub text: String,
    pub version: i32,
    pub tokens: Vec<Token>,
    /// The last parse that succeeded (navigation keeps working while a
    /// file does not parse), and whether it is of the current text.
    pub decls: Vec<Decl>,
    pub parsed_now: bool,
    pub diagnostics: Vec<Diagnostic>,
    /// What the checker and the interval analysis know of the current
    /// text; `None` while it does not parse.
    pub knowledge: Option<Knowledge>,
}

/// The checker's program of a file, whole or in part, with its ranges.
pub enum Knowledge {
    /// The file checked.
    Checked(Checked, Ranges),
    /// The file has errors: the declarations that checked.
    Partial(Partial, Ranges),
}

impl Knowledge {
    fn program(&self) -> &Program {
        match self {
            Knowledge::Checked(c, _) => c.program.program(),
            Knowledge::Partial(p, _) => p.program(),
        }
    }

    fn ranges(&self) -> &Ranges {
        match self {
            Knowledge::Checked(_, r) | Knowledge::Partial(_, r) => r,
        }
    }

    /// What the checker knows of the declaration at `order`; nothing when
    /// it had an error or reads one that had.
    fn known(&self, order: usize) -> Option<Known> {
        match self {
            Knowledge::Checked(c, _) => c.decls.get(order).copied(),
            Knowledge::Partial(p, _) => p.decls().get(order).and_then(|k| k.ok()),
        }
    }
}

impl Document {
    pub fn new(text: String, version: i32, compile: crate::Compile, name: &str) -> Document {
        let mut doc = Document {
            text: String::new(),
            version,
            tokens: Vec::new(),
            decls: Vec::new(),
            parsed_now: false,
            diagnostics: Vec::new(),
            knowledge: None,
        };
        doc.update(text, version, compile, name);
        doc
    }

    /// Takes a new text: tokens and declarations at once, diagnostics from
    /// the compiler's own pipeline.
    pub fn update(&mut self, text: String, version: i32, compile: crate::Compile, name: &str) {
        self.tokens = lex(&text);
        let file = rewardc_syntax::parse(&text).ok();
        match &file {
            Some(file) => {
                self.decls = declarations(file, &text);
                self.parsed_now = true;
            }
            None => self.parsed_now = false,
        }
        let outcome: Outcome = compile(name, &text);
        match outcome {
            Ok((checked, warnings)) => {
                let ranges = analyze(&checked.program);
                self.knowledge = Some(Knowledge::Checked(checked, ranges));
                self.diagnostics = warnings;
            }
            Err(errors) => {
                // The diagnostics are the compiler's; what is known of the
                // declarations that checked comes from the checker again.
                self.knowledge = file.as_ref().and_then(|f| partial(f, name, &text));
                self.diagnostics = errors;
            }
        }
        self.text = text;
        self.version = version;
    }

    pub fn position(&self, offset: usize) -> Position {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Position::new(
            before.matches('\n').count() as u32,
            before[line_start..].encode_utf16().count() as u32,
        )
    }

    pub fn range(&self, span: Span) -> Range {
        Range::new(self.position(span.start), self.position(span.end))
    }

    pub fn offset(&self, pos: Position) -> usize {
        let mut start = 0;
        for _ in 0..pos.line {
            match self.text[start..].find('\n') {
                Some(i) => start += i + 1,
                None => return self.text.len(),
            }
        }
        let line = &self.text[start..];
        let line = &line[..line.find('\n').unwrap_or(line.len())];
        let mut units = 0;
        for (i, c) in line.char_indices() {
            if units >= pos.character as usize {
                return start + i;
            }
            units += c.len_utf16();
        }
        start + line.len()
    }

    pub fn token_text(&self, t: &Token) -> &str {
        t.text(&self.text)
    }

    /// The index of the code token before `i`.
    pub fn prev_code(&self, i: usize) -> Option<usize> {
        (0..i)
            .rev()
            .find(|&j| self.tokens[j].kind != TokenKind::Comment)
    }

    fn next_code(&self, i: usize) -> Option<usize> {
        (i + 1..self.tokens.len()).find(|&j| self.tokens[j].kind != TokenKind::Comment)
    }

    pub fn prev_text(&self, i: usize) -> Option<&str> {
        self.prev_code(i).map(|j| self.token_text(&self.tokens[j]))
    }

    pub fn next_text(&self, i: usize) -> Option<&str> {
        self.next_code(i).map(|j| self.token_text(&self.tokens[j]))
    }

    /// The identifier token at (or just before) `offset`.
    pub fn ident_at(&self, offset: usize) -> Option<usize> {
        self.tokens.iter().position(|t| {
            t.kind == TokenKind::Ident && t.span.start <= offset && offset <= t.span.end
        })
    }

    pub fn decl(&self, name: &str) -> Option<&Decl> {
        self.decls.iter().find(|d| d.name == name)
    }

    /// The declaration token `i` names, when it is a declared name used as
    /// one (not a field after `.`, a call, or a source). A declaration's own
    /// name is that declaration, also when it declares the name again (an
    /// error): uses resolve to the first, as the checker binds them.
    pub fn resolve(&self, i: usize) -> Option<&Decl> {
        let t = &self.tokens[i];
        if let Some(d) = self.decls.iter().find(|d| d.name_span == t.span) {
            return Some(d);
        }
        // `next.NAME` names a state (`.` after `next` is no field access).
        let after_next = self.prev_text(i) == Some(".")
            && self
                .prev_code(i)
                .and_then(|j| self.prev_text(j))
                .is_some_and(|w| w == "next");
        if t.kind != TokenKind::Ident
            || (self.prev_text(i) == Some(".") && !after_next)
            || self.prev_text(i) == Some("from")
            || self.next_text(i) == Some("(")
        {
            return None;
        }
        self.decl(self.token_text(t))
    }

    /// Every token that names `decl` (its declaration included).
    pub fn references(&self, decl: &Decl) -> Vec<Span> {
        (0..self.tokens.len())
            .filter(|&i| {
                self.tokens[i].span == decl.name_span
                    || self
                        .resolve(i)
                        .is_some_and(|d| d.name_span == decl.name_span)
            })
            .map(|i| self.tokens[i].span)
            .collect()
    }

    /// The type and, for lets and terms, the computed range of `decl`,
    /// when the checker knows them (in a file with errors too, for every
    /// declaration that checked).
    pub fn facts(&self, decl: &Decl) -> (Option<Type>, Option<String>) {
        let Some(knowledge) = &self.knowledge else {
            return (None, None);
        };
        let Some(known) = knowledge.known(decl.order) else {
            return (None, None);
        };
        let (p, ranges) = (knowledge.program(), knowledge.ranges());
        let computed = match known.slot {
            Slot::Let(i) => Some(describe(known.ty, ranges.node(p.lets[i].value))),
            Slot::Term(i) => Some(ranges.node(p.terms[i].value).scalar().to_string()),
            Slot::Input(_) | Slot::Param(_) | Slot::Success | Slot::State(_) | Slot::Machine(_) => {
                None
            }
        };
        (Some(known.ty), computed)
    }

    /// A param's default value as the IR holds it.
    pub fn param_default(&self, decl: &Decl) -> Option<String> {
        let knowledge = self.knowledge.as_ref()?;
        let Slot::Param(i) = knowledge.known(decl.order)?.slot else {
            return None;
        };
        serde_json::to_string(&knowledge.program().params[i].default).ok()
    }
}

/// What the checker knows of `file`, which has errors, and the ranges the
/// interval analysis computes from it. A deeply nested file is checked on
/// a thread with a deep stack, as the compiler's front end does.
fn partial(file: &File, name: &str, text: &str) -> Option<Knowledge> {
    let run = || {
        let source = SourceFile::new(name, text);
        match rewardc_check::check_with_partial(file, &source) {
            Ok(checked) => {
                let ranges = analyze(&checked.program);
                Knowledge::Checked(checked, ranges)
            }
            Err((_, partial)) => {
                let ranges = analyze_partial(&partial);
                Knowledge::Partial(*partial, ranges)
            }
        }
    };
    if rewardc_syntax::nesting_bound(text) <= rewardc_syntax::INLINE_NESTING {
        return Some(run());
    }
    std::thread::scope(|s| {
        std::thread::Builder::new()
            .stack_size(rewardc_syntax::DEEP_STACK)
            .spawn_scoped(s, run)
            .ok()?
            .join()
            .ok()
    })
}

/// A computed range as hover shows it. A vector's equal components are
/// said once: `[0, 1] (all 78 components)`, or per run of equal
/// neighbours, `components 0-2: [0, 1]; component 3: [-inf, inf] or NaN`.
pub fn describe(ty: Type, v: &AbstractValue) -> String {
    if ty == Type::Bool {
        return match v.bool_set().constant() {
            Some(c) => format!("always {c}"),
            None => "true or false".into(),
        };
    }
    // Compared as printed: what reads the same is the same to the reader.
    let lanes: Vec<String> = v.intervals().iter().map(ToString::to_string).collect();
    if !ty.is_vec() || lanes.len() == 1 {
        return lanes.join(", ");
    }
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for (k, lane) in lanes.iter().enumerate() {
        match runs.last_mut() {
            Some((_, end)) if lanes[*end] == *lane => *end = k,
            _ => runs.push((k, k)),
        }
    }
    if let [(0, end)] = runs.as_slice() {
        return format!("{} (all {} components)", lanes[0], end + 1);
    }
    runs.iter()
        .map(|&(start, end)| {
            if start == end {
                format!("component {start}: {}", lanes[start])
            } else {
                format!("components {start}-{end}: {}", lanes[start])
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn declarations(file: &File, text: &str) -> Vec<Decl> {
    let slice = |s: Span| text[s.start..s.end].to_string();
    file.decls
        .iter()
        .enumerate()
        .filter_map(|(order, d)| {
            let name = d.kind.name()?;
            let (ty, range, source) = match &d.kind {
                DeclKind::Input {
                    ty, range, source, ..
                } => (
                    Some(ty.name.clone()),
                    range.as_ref().map(|(lo, hi)| slice(lo.span.to(hi.span))),
                    source.as_ref().map(|s| slice(s.span)),
                ),
                DeclKind::State { ty, .. } => (Some(ty.name.clone()), None, None),
                _ => (None, None, None),
            };
            Some(Decl {
                order,
                keyword: d.kind.keyword(),
                name: name.name.clone(),
                name_span: name.span,
                span: d.span,
                ty,
                range,
                source,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rewardc_analysis::Interval;

    fn vector(lanes: &[Interval]) -> String {
        describe(
            Type::vec(lanes.len()).unwrap(),
            &AbstractValue::Vec(lanes.to_vec()),
        )
    }

    #[test]
    fn equal_components_are_said_once() {
        let unit = Interval::new(-1.0, 1.0);
        let any = Interval::UNBOUNDED.with_nan(true);
        assert_eq!(
            vector(&vec![any; 78]),
            "[-inf, inf] or NaN (all 78 components)"
        );
        assert_eq!(vector(&[unit; 3]), "[-1, 1] (all 3 components)");
        assert_eq!(
            vector(&[unit, unit, any, Interval::point(2.0), Interval::point(2.0)]),
            "components 0-1: [-1, 1]; component 2: [-inf, inf] or NaN; components 3-4: 2"
        );
        // Neighbours only: equal components apart are two runs.
        assert_eq!(
            vector(&[unit, any, unit]),
            "component 0: [-1, 1]; component 1: [-inf, inf] or NaN; component 2: [-1, 1]"
        );
        assert_eq!(
            describe(Type::Scalar, &AbstractValue::Scalar(unit)),
            "[-1, 1]"
        );
        assert_eq!(vector(&[unit]), "[-1, 1]");
    }
}
