//! One open `.reward` file: its text, tokens, declarations and what the
//! compiler said about it, with the queries the requests need.

use crate::Outcome;
use lsp_types::{Position, Range};
use rewardc_analysis::{analyze, AbstractValue, Ranges};
use rewardc_check::Checked;
use rewardc_diagnostics::{Diagnostic, Span};
use rewardc_fmt::lex::{lex, Token, TokenKind};
use rewardc_ir::Type;
use rewardc_syntax::ast::{DeclKind, File};

/// A declared name.
#[derive(Debug, Clone)]
pub struct Decl {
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
    pub checked: Option<(Checked, Ranges)>,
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
            checked: None,
        };
        doc.update(text, version, compile, name);
        doc
    }

    /// Takes a new text: tokens and declarations at once, diagnostics from
    /// the compiler's own pipeline.
    pub fn update(&mut self, text: String, version: i32, compile: crate::Compile, name: &str) {
        self.tokens = lex(&text);
        match rewardc_syntax::parse(&text) {
            Ok(file) => {
                self.decls = declarations(&file, &text);
                self.parsed_now = true;
            }
            Err(_) => self.parsed_now = false,
        }
        let outcome: Outcome = compile(name, &text);
        match outcome {
            Ok((checked, warnings)) => {
                let ranges = analyze(&checked.program);
                self.checked = Some((checked, ranges));
                self.diagnostics = warnings;
            }
            Err(errors) => {
                self.checked = None;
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
    /// one (not a field after `.`, a call, or a source).
    pub fn resolve(&self, i: usize) -> Option<&Decl> {
        let t = &self.tokens[i];
        if t.kind != TokenKind::Ident
            || self.prev_text(i) == Some(".")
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

    /// The type and, for lets and terms, the computed range of `decl`.
    pub fn facts(&self, decl: &Decl) -> (Option<Type>, Option<String>) {
        let Some((checked, ranges)) = &self.checked else {
            return (None, None);
        };
        let p = checked.program.program();
        let name = decl.name.as_str();
        match decl.keyword {
            "input" => (p.inputs.iter().find(|x| x.name == name).map(|x| x.ty), None),
            "param" => (p.params.iter().find(|x| x.name == name).map(|x| x.ty), None),
            "let" => match p.lets.iter().find(|x| x.name == name) {
                Some(l) => (Some(l.ty), Some(describe(l.ty, ranges.node(l.value)))),
                None => (None, None),
            },
            "term" | "shaping" => match p.terms.iter().position(|x| x.name == name) {
                Some(k) => (Some(Type::Scalar), Some(ranges.terms[k].to_string())),
                None => (None, None),
            },
            _ => (None, None),
        }
    }

    /// A param's default value as the IR holds it.
    pub fn param_default(&self, name: &str) -> Option<String> {
        let (checked, _) = self.checked.as_ref()?;
        let p = checked.program.program();
        let param = p.params.iter().find(|x| x.name == name)?;
        serde_json::to_string(&param.default).ok()
    }
}

fn describe(ty: Type, v: &AbstractValue) -> String {
    if ty == Type::Bool {
        return match v.bool_set().constant() {
            Some(c) => format!("always {c}"),
            None => "true or false".into(),
        };
    }
    let lanes = v.intervals();
    match lanes.as_slice() {
        [one] => one.to_string(),
        many => many
            .iter()
            .enumerate()
            .map(|(i, l)| format!("[{i}] {l}"))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

fn declarations(file: &File, text: &str) -> Vec<Decl> {
    let slice = |s: Span| text[s.start..s.end].to_string();
    file.decls
        .iter()
        .filter_map(|d| {
            let name = d.kind.name()?;
            let (ty, range, source) = match &d.kind {
                DeclKind::Input {
                    ty, range, source, ..
                } => (
                    Some(ty.name.clone()),
                    range.as_ref().map(|(lo, hi)| slice(lo.span.to(hi.span))),
                    source.as_ref().map(|s| slice(s.span)),
                ),
                _ => (None, None, None),
            };
            Some(Decl {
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
