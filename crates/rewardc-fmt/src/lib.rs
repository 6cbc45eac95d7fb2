//! `rewardc fmt`: the one canonical layout of a `.reward` file.
//!
//! The layout is computed from the token stream (comments included) with
//! the parser's declarations as its units, so it depends on no expression
//! form in particular: a new operator, type or built-in is formatted by the
//! spacing rules of its tokens. The rules:
//!
//! - declarations keep their order, one per line; one blank line where the
//!   source had one or more, none elsewhere; a machine's stages and edges
//!   one per line inside its braces, indented by four spaces;
//! - every comment is kept where it was: on its own line or after code;
//!   trailing comments of consecutive lines are aligned two spaces after
//!   the longest line's code;
//! - canonical spacing: binary operators, `=`, `..` and keywords spaced,
//!   nothing inside brackets, after unary `-`, around `.`, before `,` and
//!   `:`, nor around `:` in a slice; numbers as written;
//! - a declaration longer than [`MAX_WIDTH`] is broken before the operators
//!   of the loosest level it holds outside brackets (`in`/`from`, `..`,
//!   `else`, `then`, `or`, `and`, comparisons, `+ -`, `* /`), each further
//!   piece indented by four spaces and broken again if still too long; a
//!   piece with no such operator is broken inside its brackets, one
//!   argument per line.
//!
//! Formatting changes only whitespace: the code tokens of the output are
//! those of the input, so the program means the same.

pub mod lex;

use lex::{lex, Token, TokenKind};
use rewardc_diagnostics::Diagnostic;

/// The widest line (in characters, comments excluded) the layout aims for.
pub const MAX_WIDTH: usize = 100;
const INDENT: usize = 4;

/// Nesting up to this bound formats on any thread's stack; deeper sources
/// (the parser accepts up to [`rewardc_syntax::MAX_NESTING`]) get a thread
/// with a stack of their own, as the compiler's front end does.
const INLINE_NESTING: usize = 32;
const DEEP_STACK: usize = 64 << 20;

/// Formats `text`, or returns the syntax error that prevents it.
pub fn format(text: &str) -> Result<String, Diagnostic> {
    if rewardc_syntax::nesting_bound(text) <= INLINE_NESTING {
        return format_here(text);
    }
    std::thread::scope(|s| {
        std::thread::Builder::new()
            .stack_size(DEEP_STACK)
            .spawn_scoped(s, || format_here(text))
            .expect("spawn formatter thread")
            .join()
            .expect("the formatter does not panic")
    })
}

fn format_here(text: &str) -> Result<String, Diagnostic> {
    let file = rewardc_syntax::parse(text)?;
    let tokens = lex(text);
    // The items: the header, then each declaration, as byte ranges.
    let first_code = tokens
        .iter()
        .find(|t| t.kind != TokenKind::Comment)
        .map_or(0, |t| t.span.start);
    let mut items = vec![(first_code, file.name.span.end, 0)];
    for d in &file.decls {
        let rewardc_syntax::ast::DeclKind::Machine {
            items: parts, end, ..
        } = &d.kind
        else {
            items.push((d.span.start, d.span.end, 0));
            continue;
        };
        // `machine NAME {`, each stage and edge, then `}`.
        let open = text[d.span.start..end.start]
            .find('{')
            .map_or(end.start, |k| d.span.start + k + 1);
        items.push((d.span.start, open, 0));
        for part in parts {
            let (start, stop) = match part {
                rewardc_syntax::ast::MachineItem::Stage {
                    keyword_span,
                    name,
                    pays,
                } => (
                    keyword_span.start,
                    pays.as_ref().map_or(name.span.end, |p| p.span.end),
                ),
                rewardc_syntax::ast::MachineItem::Edge {
                    from, guard, pays, ..
                } => (
                    from.span.start,
                    pays.as_ref().map_or(guard.span.end, |p| p.span.end),
                ),
            };
            items.push((start, stop, 1));
        }
        items.push((end.start, end.end, 0));
    }
    Ok(Formatter {
        text,
        tokens: &tokens,
        lines: Vec::new(),
    }
    .run(&items))
}

/// One output line: indented code and an optional comment after it.
struct Line {
    code: String,
    comment: Option<String>,
}

struct Formatter<'a> {
    text: &'a str,
    tokens: &'a [Token],
    lines: Vec<Line>,
}

/// What the layout knows about each code token of a declaration.
#[derive(Clone, Copy)]
struct Tok {
    /// Index into the file's tokens.
    index: usize,
    /// Bracket depth before the token (an opening bracket is outside itself).
    depth: usize,
    space_before: bool,
    /// A `-` with a left operand.
    binary: bool,
    /// A name that stands where only a keyword can (`init`, `when`, ...).
    keyword: bool,
}

impl<'a> Formatter<'a> {
    fn text_of(&self, t: &Token) -> &'a str {
        t.text(self.text)
    }

    fn newlines(&self, from: usize, to: usize) -> usize {
        self.text[from..to].bytes().filter(|&b| b == b'\n').count()
    }

    fn run(mut self, items: &[(usize, usize, usize)]) -> String {
        let mut cursor = 0;
        let mut next_token = 0;
        for &(start, end, indent) in items {
            // The comments between the previous item and this one.
            while next_token < self.tokens.len() && self.tokens[next_token].span.start < start {
                let t = self.tokens[next_token];
                self.gap(cursor, t.span.start, Some(t));
                cursor = t.span.end;
                next_token += 1;
            }
            self.gap(cursor, start, None);
            let first = next_token;
            while next_token < self.tokens.len() && self.tokens[next_token].span.start < end {
                next_token += 1;
            }
            self.item(first, next_token, indent);
            cursor = end;
        }
        while next_token < self.tokens.len() {
            let t = self.tokens[next_token];
            self.gap(cursor, t.span.start, Some(t));
            cursor = t.span.end;
            next_token += 1;
        }
        self.finish()
    }

    /// Separates what comes at `to` from what ended at `from`: a blank line
    /// if the source had one; then places `comment`, if any.
    fn gap(&mut self, from: usize, to: usize, comment: Option<Token>) {
        let newlines = self.newlines(from, to);
        if newlines >= 2 && !self.lines.is_empty() {
            self.lines.push(Line {
                code: String::new(),
                comment: None,
            });
        }
        if let Some(c) = comment {
            let text = self.text_of(&c).to_string();
            match self.lines.last_mut() {
                Some(last) if newlines == 0 && last.comment.is_none() => last.comment = Some(text),
                _ => self.lines.push(Line {
                    code: String::new(),
                    comment: Some(text),
                }),
            }
        }
    }

    /// Lays out the tokens `first..end` of one item (header, declaration,
    /// or a machine's line) at `indent`.
    fn item(&mut self, first: usize, end: usize, indent: usize) {
        let mut toks: Vec<Tok> = Vec::new();
        let mut stack: Vec<&str> = Vec::new();
        let mut prev: Option<&str> = None;
        let (mut prev_operand, mut prev_binary) = (false, false);
        for index in first..end {
            let t = self.tokens[index];
            if t.kind == TokenKind::Comment {
                toks.push(Tok {
                    index,
                    depth: stack.len(),
                    space_before: true,
                    binary: false,
                    keyword: false,
                });
                continue;
            }
            let s = self.text_of(&t);
            // `init`, `when`, `pays`, `stage`, `state` and `machine` are not
            // reserved: each is a keyword where a name cannot stand (at the
            // start of an item, or right after an operand).
            let keyword = t.kind == TokenKind::Ident
                && CONTEXTUAL.contains(&s)
                && (index == first || prev_operand);
            let in_brackets = stack.last() == Some(&"[");
            let binary = s == "-" && prev_operand;
            let space_before = match (prev, s) {
                (None, _) => false,
                // A unary minus sticks to its operand (but not to another minus).
                (Some("-"), next) if !prev_binary => next == "-",
                (_, ")" | "]" | "," | ".") | (Some("(" | "[" | "."), _) => false,
                (Some(p), "(" | "[") => !(is_name(p) || matches!(p, ")" | "]")),
                (_, ":") => false,
                (Some(":"), _) => !in_brackets,
                _ => true,
            };
            // An opening bracket is outside itself, and so is a closing one.
            let outside = stack.len();
            match s {
                "(" | "[" => stack.push(s),
                ")" | "]" => {
                    stack.pop();
                }
                _ => {}
            }
            toks.push(Tok {
                index,
                depth: outside.min(stack.len()),
                space_before,
                binary,
                keyword,
            });
            prev_operand = match t.kind {
                TokenKind::Ident => !keyword,
                TokenKind::Number => true,
                TokenKind::Keyword => {
                    matches!(s, "true" | "false") || (s == "success" && index != first)
                }
                _ => matches!(s, ")" | "]"),
            };
            prev_binary = binary;
            prev = Some(s);
        }
        self.layout(&toks, indent, 0, 0);
    }

    fn is_comment(&self, t: &Tok) -> bool {
        self.tokens[t.index].kind == TokenKind::Comment
    }

    fn flat(&self, toks: &[Tok]) -> String {
        let mut s = String::new();
        for (i, t) in toks.iter().enumerate() {
            if i > 0 && t.space_before {
                s.push(' ');
            }
            s.push_str(self.text_of(&self.tokens[t.index]));
        }
        s
    }

    /// Whether `toks` can be one line at `indent`: short enough, and no
    /// comment but one after the code.
    fn fits(&self, toks: &[Tok], indent: usize) -> bool {
        let body = match toks.split_last() {
            Some((l, b)) if self.is_comment(l) && !self.tokens[l.index].own_line => b,
            _ => toks,
        };
        !body.iter().any(|t| self.is_comment(t))
            && indent * INDENT + self.flat(body).chars().count() <= MAX_WIDTH
    }

    /// Pushes `toks` (code, then at most one comment) as one line, or as
    /// two when the comment was on a line of its own.
    fn push_line(&mut self, indent: usize, toks: &[Tok]) {
        let pad = " ".repeat(indent * INDENT);
        let (body, comment) = match toks.split_last() {
            Some((l, b)) if self.is_comment(l) => (b, Some(self.tokens[l.index])),
            _ => (toks, None),
        };
        let code = format!("{pad}{}", self.flat(body));
        let comment_text = comment.map(|c| self.text_of(&c).to_string());
        match comment {
            Some(c) if c.own_line && !body.is_empty() => {
                self.lines.push(Line {
                    code,
                    comment: None,
                });
                self.lines.push(Line {
                    code: pad,
                    comment: comment_text,
                });
            }
            Some(_) if body.is_empty() => self.lines.push(Line {
                code: pad,
                comment: comment_text,
            }),
            _ => self.lines.push(Line {
                code,
                comment: comment_text,
            }),
        }
    }

    /// Lays out `toks` (all at bracket depth `depth` or deeper) starting at
    /// `indent`, trying the break levels from `level` on.
    fn layout(&mut self, toks: &[Tok], indent: usize, level: usize, depth: usize) {
        if toks.is_empty() {
            return;
        }
        if self.fits(toks, indent) {
            self.push_line(indent, toks);
            return;
        }
        for lv in level..LEVELS.len() {
            let cuts: Vec<usize> = (1..toks.len())
                .filter(|&i| toks[i].depth == depth && self.breaks_at(&toks[i], lv))
                .collect();
            if cuts.is_empty() {
                continue;
            }
            let mut start = 0;
            for (n, &cut) in cuts.iter().chain([toks.len()].iter()).enumerate() {
                let piece_indent = if n == 0 { indent } else { indent + 1 };
                self.layout(&toks[start..cut], piece_indent, lv + 1, depth);
                start = cut;
            }
            return;
        }
        if self.break_group(toks, indent, depth) {
            return;
        }
        // No operator to break at: one line, broken only after comments.
        let mut start = 0;
        let mut first = true;
        for i in 0..toks.len() {
            if self.is_comment(&toks[i]) {
                let own = self.tokens[toks[i].index].own_line;
                if own && i > start {
                    self.push_line(if first { indent } else { indent + 1 }, &toks[start..i]);
                    first = false;
                    start = i;
                }
                self.push_line(if first { indent } else { indent + 1 }, &toks[start..=i]);
                first = false;
                start = i + 1;
            }
        }
        if start < toks.len() {
            self.push_line(if first { indent } else { indent + 1 }, &toks[start..]);
        }
    }

    fn breaks_at(&self, t: &Tok, level: usize) -> bool {
        let token = &self.tokens[t.index];
        let s = self.text_of(token);
        // `next.NAME` reads a state; only the `next` of a `state` breaks.
        let reads_state = s == "next"
            && self
                .tokens
                .get(t.index + 1)
                .is_some_and(|n| self.text_of(n) == ".");
        match token.kind {
            TokenKind::Keyword | TokenKind::Punct => {
                LEVELS[level].contains(&s) && (s != "-" || t.binary) && !reads_state
            }
            TokenKind::Ident if t.keyword => LEVELS[level].contains(&s),
            _ => false,
        }
    }

    /// Breaks inside the longest bracket group at `depth`: `f(` / one
    /// argument per line / `)` and the rest.
    fn break_group(&mut self, toks: &[Tok], indent: usize, depth: usize) -> bool {
        let text = |i: usize| self.text_of(&self.tokens[toks[i].index]);
        let mut groups: Vec<(usize, usize)> = Vec::new();
        let mut open = None;
        for (i, t) in toks.iter().enumerate() {
            if t.depth != depth || self.is_comment(t) {
                continue;
            }
            match (text(i), open) {
                ("(" | "[", None) => open = Some(i),
                (")" | "]", Some(o)) => {
                    groups.push((o, i));
                    open = None;
                }
                _ => {}
            }
        }
        // The group with the most text (the first of equals).
        let Some(&(open, close)) = groups.iter().rev().max_by_key(|(o, c)| c - o) else {
            return false;
        };
        if close == open + 1 {
            return false;
        }
        // Comments right after the bracket stay on its line.
        let mut body = open + 1;
        while body < close
            && self.is_comment(&toks[body])
            && !self.tokens[toks[body].index].own_line
        {
            body += 1;
        }
        self.layout_flat_or_plain(&toks[..body], indent);
        let mut start = body;
        let mut i = body;
        while i < close {
            let is_comma =
                toks[i].depth == depth + 1 && self.text_of(&self.tokens[toks[i].index]) == ",";
            i += 1;
            if is_comma {
                while i < close && self.is_comment(&toks[i]) && !self.tokens[toks[i].index].own_line
                {
                    i += 1;
                }
                self.layout(&toks[start..i], indent + 1, 0, depth + 1);
                start = i;
            }
        }
        self.layout(&toks[start..close], indent + 1, 0, depth + 1);
        self.layout(&toks[close..], indent, LEVELS.len(), depth);
        true
    }

    /// The head of a broken group (`prefix(` and a comment) on one line, or
    /// broken only after comments.
    fn layout_flat_or_plain(&mut self, toks: &[Tok], indent: usize) {
        self.layout(toks, indent, LEVELS.len(), usize::MAX);
    }

    fn finish(self) -> String {
        let lines = self.lines;
        let trailing = |l: &Line| !l.code.trim().is_empty() && l.comment.is_some();
        // Trailing comments align within a paragraph (lines up to a blank one).
        let mut column = vec![0; lines.len()];
        let mut start = 0;
        while start < lines.len() {
            let mut end = start;
            while end < lines.len() && !(lines[end].code.is_empty() && lines[end].comment.is_none())
            {
                end += 1;
            }
            let widest = lines[start..end]
                .iter()
                .filter(|l| trailing(l))
                .map(|l| l.code.chars().count())
                .max()
                .unwrap_or(0);
            column[start..end].fill(widest + 2);
            start = end + 1;
        }
        let mut out = String::new();
        for (l, column) in lines.iter().zip(column) {
            match &l.comment {
                Some(c) if trailing(l) => {
                    out.push_str(&l.code);
                    out.push_str(&" ".repeat(column - l.code.chars().count()));
                    out.push_str(c);
                }
                Some(c) => {
                    out.push_str(&l.code);
                    out.push_str(c);
                }
                None => out.push_str(l.code.trim_end()),
            }
            out.push('\n');
        }
        out
    }
}

/// The names that are keywords where they stand (see [`Formatter::item`]).
const CONTEXTUAL: &[&str] = &["init", "when", "pays", "stage", "state", "machine"];

/// The break levels, loosest first.
const LEVELS: &[&[&str]] = &[
    &["in", "from", "init", "next", "when", "pays"],
    &[".."],
    &["else"],
    &["then"],
    &["or"],
    &["and"],
    &["<", "<=", ">", ">=", "==", "!="],
    &["+", "-"],
    &["*", "/"],
];

fn is_name(s: &str) -> bool {
    s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && !rewardc_syntax::KEYWORDS.contains(&s)
}

/// Whether formatting `text` changes it (`rewardc fmt --check`).
pub fn needs_format(text: &str) -> Result<bool, Diagnostic> {
    Ok(format(text)? != text)
}

/// A unified diff from `old` to `new` (`rewardc fmt --diff`), with three
/// lines of context; empty when they are equal.
pub fn unified_diff(path: &str, old: &str, new: &str) -> String {
    let a: Vec<&str> = old.lines().collect();
    let b: Vec<&str> = new.lines().collect();
    // Longest common subsequence table (files are small).
    let (n, m) = (a.len(), b.len());
    let mut lcs = vec![vec![0u32; m + 1]; n + 1];
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            lcs[i][j] = if a[i] == b[j] {
                lcs[i + 1][j + 1] + 1
            } else {
                lcs[i + 1][j].max(lcs[i][j + 1])
            };
        }
    }
    // The edit script: (' ' | '-' | '+', line in a, line in b).
    let mut ops: Vec<(char, usize, usize)> = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < n || j < m {
        if i < n && j < m && a[i] == b[j] {
            ops.push((' ', i, j));
            i += 1;
            j += 1;
        } else if i < n && (j == m || lcs[i + 1][j] >= lcs[i][j + 1]) {
            ops.push(('-', i, j));
            i += 1;
        } else {
            ops.push(('+', i, j));
            j += 1;
        }
    }
    let mut out = String::new();
    let changed: Vec<usize> = (0..ops.len()).filter(|&k| ops[k].0 != ' ').collect();
    if changed.is_empty() {
        return out;
    }
    out.push_str(&format!("--- {path}\n+++ {path} (formatted)\n"));
    const CONTEXT: usize = 3;
    let mut k = 0;
    while k < changed.len() {
        let lo = changed[k].saturating_sub(CONTEXT);
        let mut hi = changed[k];
        while k < changed.len() && changed[k] <= hi + 2 * CONTEXT + 1 {
            hi = changed[k];
            k += 1;
        }
        let hi = (hi + CONTEXT + 1).min(ops.len());
        let hunk = &ops[lo..hi];
        let old_len = hunk.iter().filter(|o| o.0 != '+').count();
        let new_len = hunk.iter().filter(|o| o.0 != '-').count();
        let start = |len: usize, at: usize| if len == 0 { at } else { at + 1 };
        out.push_str(&format!(
            "@@ -{},{} +{},{} @@\n",
            start(old_len, hunk[0].1),
            old_len,
            start(new_len, hunk[0].2),
            new_len
        ));
        for &(op, i, j) in hunk {
            let line = if op == '+' { b[j] } else { a[i] };
            out.push(op);
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(s: &str) -> String {
        format(s).unwrap_or_else(|d| panic!("{}", d.message))
    }

    #[test]
    fn canonical_spacing() {
        assert_eq!(
            fmt("reward   r\ninput  x :scalar in -1..1 from observation[ 0 : 1 ]\nlet a=-x^2*3+abs( x )\nterm t = if a<0 then - -a else a.x\n"),
            "reward r\ninput x: scalar in -1 .. 1 from observation[0:1]\nlet a = -x ^ 2 * 3 + abs(x)\nterm t = if a < 0 then - -a else a.x\n"
        );
    }

    #[test]
    fn prev_sources_are_written_without_spaces() {
        assert_eq!(
            fmt("reward r\ninput o: vec3 from prev . observation [ 0 : 3 ]\ninput a: vec3 from prev .achieved_goal\nterm t = sum(o - a)\n"),
            "reward r\ninput o: vec3 from prev.observation[0:3]\ninput a: vec3 from prev.achieved_goal\nterm t = sum(o - a)\n"
        );
    }

    #[test]
    fn states_and_machines_have_one_item_per_line() {
        let messy = "reward r\ninput d: scalar\ninput a: vec2 from prev.action [0:2] init vec(0,-1)\nstate  c : scalar init -1 next c+1\nmachine m{stage a pays -1 stage b\n\n\na->b when d<1 and m.a pays -2}\nterm t = next.c+next.m.b\n";
        let tidy = "reward r\ninput d: scalar\ninput a: vec2 from prev.action[0:2] init vec(0, -1)\nstate c: scalar init -1 next c + 1\nmachine m {\n    stage a pays -1\n    stage b\n\n    a -> b when d < 1 and m.a pays -2\n}\nterm t = next.c + next.m.b\n";
        assert_eq!(fmt(messy), tidy);
        assert_eq!(fmt(tidy), tidy);
        // A name spelt like a contextual keyword stays a name.
        let names = "reward r\ninput init: scalar\nlet when = init - 1\nterm t = when - init\n";
        assert_eq!(fmt(names), names);
    }

    #[test]
    fn one_declaration_per_line_and_blank_lines_kept() {
        assert_eq!(
            fmt("\n\nreward r let a = 1 let b = 2\n\n\n\nterm t = a - b\n\n"),
            "reward r\nlet a = 1\nlet b = 2\n\nterm t = a - b\n"
        );
    }

    #[test]
    fn comments_stay_and_align() {
        assert_eq!(
            fmt("# head\nreward r # name\nlet a = 1    # one\nlet bb = 22 # two\n\n# tail\n"),
            "# head\nreward r     # name\nlet a = 1    # one\nlet bb = 22  # two\n\n# tail\n"
        );
    }

    #[test]
    fn long_expressions_break_at_the_loosest_level() {
        let long = "reward r\nterm t = aaaaaaaaaaaaaaaaaaaa * bbbbbbbbbbbbbbbbbbbb + cccccccccccccccccccc * dddddddddddddddddddd - eeeeeeeeeeeeeeeeeeee\n";
        assert_eq!(
            fmt(long),
            "reward r\nterm t = aaaaaaaaaaaaaaaaaaaa * bbbbbbbbbbbbbbbbbbbb\n    + cccccccccccccccccccc * dddddddddddddddddddd\n    - eeeeeeeeeeeeeeeeeeee\n"
        );
        let iff = format!(
            "reward r\nterm t = if {} < 1 then {} else {}\n",
            "a".repeat(35),
            "b".repeat(35),
            "c".repeat(35)
        );
        assert_eq!(
            fmt(&iff),
            format!(
                "reward r\nterm t = if {} < 1 then {}\n    else {}\n",
                "a".repeat(35),
                "b".repeat(35),
                "c".repeat(35)
            )
        );
    }

    #[test]
    fn calls_break_one_argument_per_line() {
        let src = format!(
            "reward r\nterm t = max({}, {})\n",
            "a".repeat(60),
            "b".repeat(60)
        );
        assert_eq!(
            fmt(&src),
            format!(
                "reward r\nterm t = max(\n    {},\n    {}\n)\n",
                "a".repeat(60),
                "b".repeat(60)
            )
        );
    }

    #[test]
    fn comments_inside_expressions_keep_their_line() {
        let src = "reward r\nterm t = a # first\n    # between\n    * 2 + b\n";
        assert_eq!(
            fmt(src),
            "reward r\nterm t = a  # first\n    # between\n    * 2\n    + b\n"
        );
        assert_eq!(fmt(&fmt(src)), fmt(src));
    }

    #[test]
    fn syntax_errors_are_reported() {
        assert!(format("reward r\nlet = 1").is_err());
    }

    #[test]
    fn diff_shows_changed_lines() {
        let d = unified_diff("f.reward", "reward r\nlet a=1\n", "reward r\nlet a = 1\n");
        assert_eq!(d, "--- f.reward\n+++ f.reward (formatted)\n@@ -1,2 +1,2 @@\n reward r\n-let a=1\n+let a = 1\n");
    }
}
