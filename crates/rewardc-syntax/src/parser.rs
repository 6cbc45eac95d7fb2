//! pest parse tree to AST, and pest errors to diagnostics.

use crate::ast::*;
use pest::iterators::Pair;
use pest::Parser as _;
use rewardc_diagnostics::{Code, Diagnostic, Span};

#[derive(pest_derive::Parser)]
#[grammar = "reward.pest"]
struct RewardParser;

/// The deepest expression nesting accepted (parentheses, `if`s, operator
/// chains). Deeper input is rejected with E0015 before it can exhaust the stack.
pub const MAX_NESTING: usize = 256;

/// Parses `text` into an AST, or returns the (single) syntax error.
///
/// Any thread with the 2 MB stack Rust gives a new thread may call it: a
/// source nested deeper than [`INLINE_NESTING`] is parsed on a thread of its
/// own with a [`DEEP_STACK`] stack, enough for every source within the
/// limits (a debug build overflowed a 2 MB stack at 16 nested parentheses).
pub fn parse(text: &str) -> Result<File, Diagnostic> {
    if prescan_nesting(text)? <= INLINE_NESTING {
        return parse_within_limits(text);
    }
    std::thread::scope(|s| {
        let parser = std::thread::Builder::new()
            .stack_size(DEEP_STACK)
            .spawn_scoped(s, || parse_within_limits(text));
        match parser {
            Ok(parser) => parser
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
            // No thread to be had: try on this one (pest reports running out of stack).
            Err(_) => parse_within_limits(text),
        }
    })
}

/// Nesting up to this bound (parentheses plus `if`s, see [`nesting_bound`])
/// parses on the caller's thread.
pub const INLINE_NESTING: usize = 8;

/// The stack a deeper source is parsed on.
pub const DEEP_STACK: usize = 64 << 20;

fn parse_within_limits(text: &str) -> Result<File, Diagnostic> {
    let mut pairs = RewardParser::parse(Rule::program, text).map_err(|e| syntax_error(text, e))?;
    let program = pairs.next().expect("program rule");
    build_file(program)
}

/// The span of `pair` without the whitespace and comments pest lets a
/// rule consume after its last token.
fn span_of(pair: &Pair<'_, Rule>) -> Span {
    let s = pair.as_span();
    Span::new(s.start(), s.start() + code_len(pair.as_str()))
}

/// The length of `text` once trailing whitespace and comments are cut.
fn code_len(text: &str) -> usize {
    let mut t = text.trim_end();
    // `#` only ever starts a comment, so one on the last line ends the code.
    while let Some(hash) = t.rfind('#').filter(|&h| !t[h..].contains('\n')) {
        t = t[..hash].trim_end();
    }
    t.len()
}

fn too_deep(span: Span) -> Diagnostic {
    Diagnostic::new(
        Code::NestingTooDeep,
        format!("expression is nested more than {MAX_NESTING} levels deep"),
    )
    .primary(span, "nested too deeply")
    .note(format!("the nesting limit is {MAX_NESTING}: each parenthesis, `if`, operator, call, component access and unary `-` or `not` adds a level"))
    .help("split the expression into `let` declarations; each declaration starts again at depth 0")
}

fn too_many_ifs(span: Span) -> Diagnostic {
    Diagnostic::new(
        Code::TooManyIfs,
        format!("a declaration may hold at most {MAX_IFS_PER_DECLARATION} `if` expressions, and this one holds more"),
    )
    .primary(span, format!("`if` number {} of this declaration", MAX_IFS_PER_DECLARATION + 1))
    .note("the parser reads each `if` by recursion; this limit bounds it before parsing starts")
    .help("move parts of the expression into `let` declarations; the count starts again at each declaration")
}

/// An upper bound on how deeply pest will recurse on `text` (parentheses
/// plus `if`s per declaration), for hosts that pick a stack size; a source
/// the parser rejects for a limit gives `usize::MAX`.
pub fn nesting_bound(text: &str) -> usize {
    prescan_nesting(text).unwrap_or(usize::MAX)
}

/// The most `if`s one declaration may hold. pest parses an `if` inside
/// another recursively; counting them (rather than their nesting, which
/// needs a parse) bounds that recursion. Generous: real rewards hold a few.
pub const MAX_IFS_PER_DECLARATION: usize = 1024;

/// Bounds the parser's recursion before pest runs: parentheses and `if`s
/// are the only constructs pest parses recursively. The `if` count starts
/// again at each declaration keyword outside parentheses; `success` counts
/// as one only where an operand cannot stand (after a name, a number or a
/// `)`), since `if success then ...` reads it.
fn prescan_nesting(text: &str) -> Result<usize, Diagnostic> {
    let bytes = text.as_bytes();
    let (mut depth, mut ifs, mut i) = (0usize, 0usize, 0usize);
    let mut deepest = 0;
    // Whether the last token leaves the expression waiting for an operand.
    let mut operand_expected = true;
    let is_ident = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    while i < bytes.len() {
        match bytes[i] {
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'(' => {
                depth += 1;
                operand_expected = true;
            }
            b')' => {
                depth = depth.saturating_sub(1);
                operand_expected = false;
            }
            b if is_ident(b) && (i == 0 || !is_ident(bytes[i - 1])) => {
                let start = i;
                while i < bytes.len() && is_ident(bytes[i]) {
                    i += 1;
                }
                let word = &text[start..i];
                let declaration = match word {
                    "input" | "param" | "let" | "term" | "shaping" => true,
                    // Names too: a declaration only where no operand is due.
                    "success" | "state" | "machine" => !operand_expected,
                    _ => false,
                };
                if word == "if" {
                    ifs += 1;
                } else if declaration && depth == 0 {
                    ifs = 0;
                }
                operand_expected = declaration
                    || matches!(
                        word,
                        "if" | "then"
                            | "else"
                            | "and"
                            | "or"
                            | "not"
                            | "in"
                            | "init"
                            | "next"
                            | "when"
                            | "pays"
                    );
                if depth > MAX_NESTING {
                    return Err(too_deep(Span::new(start, i)));
                }
                if ifs > MAX_IFS_PER_DECLARATION {
                    return Err(too_many_ifs(Span::new(start, i)));
                }
                continue;
            }
            b if b.is_ascii_whitespace() => {}
            b => operand_expected = b != b']',
        }
        if depth > MAX_NESTING {
            return Err(too_deep(Span::new(i, i + 1)));
        }
        deepest = deepest.max(depth + ifs);
        i += 1;
    }
    Ok(deepest)
}

/// How a grammar rule is named to a user.
fn describe(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::EOI => "end of file",
        Rule::header | Rule::kw_reward => "`reward NAME`",
        Rule::input_decl | Rule::kw_input => "`input`",
        Rule::param_decl | Rule::kw_param => "`param`",
        Rule::let_decl | Rule::kw_let => "`let`",
        Rule::success_decl | Rule::kw_success => "`success`",
        Rule::term_decl | Rule::kw_term => "`term`",
        Rule::shaping_decl | Rule::kw_shaping => "`shaping`",
        Rule::state_decl | Rule::kw_state => "`state`",
        Rule::machine_decl | Rule::kw_machine => "`machine`",
        Rule::stage_decl | Rule::kw_stage => "`stage`",
        Rule::edge_decl => "an edge (`FROM -> TO when GUARD`)",
        Rule::init_clause | Rule::kw_init => "`init`",
        Rule::kw_next => "`next`",
        Rule::kw_when => "`when`",
        Rule::pays_clause | Rule::kw_pays => "`pays`",
        Rule::lbrace => "`{`",
        Rule::rbrace => "`}`",
        Rule::arrow => "`->`",
        Rule::range_clause | Rule::kw_in => "`in`",
        Rule::from_clause | Rule::kw_from => "`from`",
        Rule::source | Rule::source_prev | Rule::kw_prev => "a source (`achieved_goal`, `desired_goal`, `observation[A:B]`, `action[A:B]` or `info.NAME`, after `prev.` for the observation before the step)",
        Rule::type_name => "a type (`scalar`, `bool`, `vec3` or `vecN`)",
        Rule::index => "`[i]` or `[a:b]`",
        Rule::expr
        | Rule::if_expr
        | Rule::or_expr
        | Rule::and_expr
        | Rule::not_expr
        | Rule::cmp_expr
        | Rule::add_expr
        | Rule::mul_expr
        | Rule::unary_expr
        | Rule::power_expr
        | Rule::postfix_expr
        | Rule::paren
        | Rule::call
        | Rule::callee
        | Rule::number
        | Rule::kw_true
        | Rule::kw_false
        | Rule::kw_if
        | Rule::next_ref
        | Rule::member
        | Rule::not_op
        | Rule::kw_not
        | Rule::neg_op => "an expression",
        Rule::ident | Rule::name => "a name",
        Rule::kw_then => "`then`",
        Rule::kw_else => "`else`",
        Rule::kw_and | Rule::kw_or => "an operator",
        Rule::cmp_op | Rule::add_op | Rule::mul_op | Rule::pow_op => "an operator",
        Rule::component => "`.x`, `.y` or `.z`",
        Rule::axis => "`x`, `y` or `z`",
        Rule::integer => "an integer",
        Rule::colon => "`:`",
        Rule::dotdot => "`..`",
        Rule::equals => "`=`",
        Rule::lparen => "`(`",
        Rule::rparen => "`)`",
        Rule::comma => "`,`",
        Rule::lbracket => "`[`",
        Rule::rbracket => "`]`",
        _ => return None,
    })
}

/// The last token before byte `pos`, for "after `=`" (comments skipped,
/// operators such as `==` kept whole).
fn previous_token(text: &str, pos: usize) -> Option<&str> {
    let before = &text[..code_len(&text[..pos])];
    let last = before.chars().last()?;
    let word = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
    let op = |c: char| "=<>!".contains(c);
    let start = if word(last) || op(last) {
        let same = |c: char| if word(last) { word(c) } else { op(c) };
        before
            .char_indices()
            .rev()
            .find(|&(_, c)| !same(c))
            .map_or(0, |(i, c)| i + c.len_utf8())
    } else {
        before.len() - last.len_utf8()
    };
    let tok = &before[start..];
    (tok.chars().count() <= 24).then_some(tok)
}

fn syntax_error(text: &str, err: pest::error::Error<Rule>) -> Diagnostic {
    let pos = match err.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    // pest stops, rather than overflow, when the thread's stack runs low:
    // that is the nesting, not the syntax.
    if let pest::error::ErrorVariant::CustomError { message } = &err.variant {
        if message.contains("limit") {
            let width = text[pos..].chars().next().map_or(0, char::len_utf8);
            return Diagnostic::new(
                Code::NestingTooDeep,
                "expression is nested too deeply for the stack of this thread",
            )
            .primary(Span::new(pos, pos + width), "the parser ran out of stack here")
            .note(format!("the parser stopped: {message}"))
            .help("split the expression into `let` declarations, or parse on a thread with a larger stack");
        }
    }
    let mut expected: Vec<&str> = match &err.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => {
            positives.iter().filter_map(|r| describe(*r)).collect()
        }
        pest::error::ErrorVariant::CustomError { .. } => vec![],
    };
    expected.dedup();
    let mut seen = Vec::new();
    expected.retain(|e| {
        if seen.contains(e) {
            false
        } else {
            seen.push(*e);
            true
        }
    });
    // Where a new declaration could start, say so once instead of listing
    // every keyword (and the end of the file).
    const DECLS: [&str; 8] = [
        "`input`",
        "`param`",
        "`let`",
        "`success`",
        "`term`",
        "`shaping`",
        "`state`",
        "`machine`",
    ];
    if expected.iter().any(|e| DECLS.contains(e)) {
        expected.retain(|e| !DECLS.contains(e) && *e != "end of file");
        expected.push("a declaration (`input`, `param`, `let`, `success`, `term`, `shaping`, `state` or `machine`)");
    }
    if expected.contains(&"an operator") {
        expected.retain(|e| *e != "`.x`, `.y` or `.z`");
    }
    let rest = text[pos..].trim_start();
    if ["<", ">", "==", "!="].iter().any(|op| rest.starts_with(op))
        && expected.contains(&"an operator")
    {
        let width =
            if rest.starts_with("==") || rest.starts_with("!=") || rest[1..].starts_with('=') {
                2
            } else {
                1
            };
        return Diagnostic::new(Code::SyntaxError, "comparison operators cannot be chained")
            .primary(Span::new(pos, pos + width), "second comparison")
            .help("combine two comparisons with `and`, e.g. `0 < x and x < 1`");
    }
    // `if` is the loosest operator: as an operand it needs parentheses.
    let is_if =
        rest.starts_with("if") && !rest[2..].starts_with(|c: char| c.is_alphanumeric() || c == '_');
    if is_if && expected.contains(&"an expression") {
        return Diagnostic::new(
            Code::SyntaxError,
            "an `if` expression used as an operand needs parentheses",
        )
        .primary(
            Span::new(pos, pos + 2),
            "`if` binds loosest of all operators",
        )
        .help("wrap it: e.g. `1 + (if c then 2 else 3)`");
    }
    let found_end = text[pos..].trim_start().is_empty();
    let found: String = text[pos..]
        .chars()
        .take_while(|c| !c.is_whitespace())
        .take(16)
        .collect();
    let what = match expected.len() {
        0 => "valid syntax".to_string(),
        1 => expected[0].to_string(),
        _ => {
            let (last, rest) = expected.split_last().unwrap();
            format!("{} or {}", rest.join(", "), last)
        }
    };
    let mut message = format!("expected {what}");
    if let Some(prev) = previous_token(text, pos) {
        message.push_str(&format!(" after `{prev}`"));
    }
    let width = text[pos..].chars().next().map_or(0, char::len_utf8);
    let label = if found_end {
        "the file ends here".to_string()
    } else if found.is_empty() {
        "unexpected character".to_string()
    } else {
        format!("found `{}`", found.replace('`', "'"))
    };
    let mut d =
        Diagnostic::new(Code::SyntaxError, message).primary(Span::new(pos, pos + width), label);
    if code_len(&text[..pos]) == 0 && expected.contains(&"`reward NAME`") {
        d = d.help("a reward file starts with `reward NAME`");
    }
    d
}

/// The children of `pair` that carry meaning (punctuation dropped).
fn inner(pair: Pair<'_, Rule>) -> impl Iterator<Item = Pair<'_, Rule>> {
    pair.into_inner().filter(|p| {
        !matches!(
            p.as_rule(),
            Rule::colon
                | Rule::dotdot
                | Rule::equals
                | Rule::lparen
                | Rule::rparen
                | Rule::comma
                | Rule::lbracket
                | Rule::index_open
                | Rule::rbracket
                | Rule::lbrace
                | Rule::arrow
        )
    })
}

/// A type as written: `vec[N]` keeps its brackets (`vec[4]`), so messages
/// quote it; the checker reads both spellings.
fn type_name(pair: Pair<'_, Rule>) -> Ident {
    let span = span_of(&pair);
    let mut parts = inner(pair);
    let base = ident(parts.next().unwrap());
    match parts.next() {
        Some(width) => Ident {
            name: format!("{}[{}]", base.name, width.as_str()),
            span,
        },
        None => base,
    }
}

fn ident(pair: Pair<'_, Rule>) -> Ident {
    Ident {
        name: pair.as_str().to_string(),
        span: span_of(&pair),
    }
}

fn build_file(program: Pair<'_, Rule>) -> Result<File, Diagnostic> {
    let mut children = inner(program);
    let header = children.next().expect("header");
    let name = ident(inner(header).nth(1).expect("name"));
    let mut decls = Vec::new();
    for pair in children {
        if pair.as_rule() == Rule::EOI {
            break;
        }
        decls.push(build_decl(pair)?);
    }
    Ok(File { name, decls })
}

fn build_decl(pair: Pair<'_, Rule>) -> Result<Decl, Diagnostic> {
    let span = span_of(&pair);
    let rule = pair.as_rule();
    let mut it = inner(pair);
    let keyword_span = span_of(&it.next().expect("keyword"));
    let kind = match rule {
        Rule::input_decl => {
            let name = ident(it.next().unwrap());
            let ty = type_name(it.next().unwrap());
            let (mut range, mut source, mut init) = (None, None, None);
            for clause in it {
                match clause.as_rule() {
                    Rule::range_clause => {
                        let mut c = inner(clause).skip(1);
                        let lo = build_expr(c.next().unwrap())?;
                        let hi = build_expr(c.next().unwrap())?;
                        range = Some((lo, hi));
                    }
                    Rule::from_clause => source = Some(build_source(inner(clause).nth(1).unwrap())),
                    Rule::init_clause => init = Some(build_expr(inner(clause).nth(1).unwrap())?),
                    r => unreachable!("input clause {r:?}"),
                }
            }
            DeclKind::Input {
                name,
                ty,
                range,
                source,
                init,
            }
        }
        Rule::state_decl => {
            let name = ident(it.next().unwrap());
            let ty = type_name(it.next().unwrap());
            let init = build_expr(it.nth(1).unwrap())?;
            let next = build_expr(it.nth(1).unwrap())?;
            DeclKind::State {
                name,
                ty,
                init,
                next,
            }
        }
        Rule::machine_decl => {
            let name = ident(it.next().unwrap());
            let mut items = Vec::new();
            let mut end = span;
            for item in it {
                match item.as_rule() {
                    Rule::stage_decl => {
                        let mut parts = inner(item);
                        let keyword_span = span_of(&parts.next().unwrap());
                        let name = ident(parts.next().unwrap());
                        let pays = parts.next().map(pays).transpose()?;
                        items.push(MachineItem::Stage {
                            name,
                            pays,
                            keyword_span,
                        });
                    }
                    Rule::edge_decl => {
                        let mut parts = inner(item);
                        let from = ident(parts.next().unwrap());
                        let to = ident(parts.next().unwrap());
                        let guard = build_expr(parts.nth(1).unwrap())?;
                        let pays = parts.next().map(pays).transpose()?;
                        items.push(MachineItem::Edge {
                            from,
                            to,
                            guard,
                            pays,
                        });
                    }
                    Rule::rbrace => end = span_of(&item),
                    r => unreachable!("machine item {r:?}"),
                }
            }
            DeclKind::Machine { name, items, end }
        }
        Rule::param_decl => DeclKind::Param {
            name: ident(it.next().unwrap()),
            value: build_expr(it.next().unwrap())?,
        },
        Rule::let_decl => DeclKind::Let {
            name: ident(it.next().unwrap()),
            value: build_expr(it.next().unwrap())?,
        },
        Rule::term_decl => DeclKind::Term {
            name: ident(it.next().unwrap()),
            value: build_expr(it.next().unwrap())?,
        },
        Rule::shaping_decl => DeclKind::Shaping {
            name: ident(it.next().unwrap()),
            value: build_expr(it.next().unwrap())?,
        },
        Rule::success_decl => DeclKind::Success {
            value: build_expr(it.next().unwrap())?,
        },
        r => unreachable!("declaration {r:?}"),
    };
    Ok(Decl {
        kind,
        span,
        keyword_span,
    })
}

/// The expression of a `pays EXPR` clause.
fn pays(clause: Pair<'_, Rule>) -> Result<Expr, Diagnostic> {
    build_expr(inner(clause).nth(1).unwrap())
}

fn build_source(pair: Pair<'_, Rule>) -> SourceRef {
    let span = span_of(&pair);
    let mut it = inner(pair).peekable();
    let prev = it
        .next_if(|p| p.as_rule() == Rule::source_prev)
        .map(|p| span_of(&p));
    let base = ident(it.next().unwrap());
    let (mut field, mut slice) = (None, None);
    let rest: Vec<_> = it.collect();
    match rest.as_slice() {
        [] => {}
        [f] if f.as_rule() == Rule::ident => field = Some(ident(f.clone())),
        [a, b] => {
            // Integers too large for u64 saturate; the checker reports the width.
            let n = |p: &Pair<'_, Rule>| p.as_str().parse::<u64>().unwrap_or(u64::MAX);
            slice = Some((n(a), n(b)));
        }
        _ => unreachable!("source shape"),
    }
    SourceRef {
        prev,
        base,
        field,
        slice,
        span,
    }
}

/// An expression under construction, with its nesting depth.
struct Built {
    expr: Expr,
    depth: usize,
}

fn node(kind: ExprKind, span: Span, depth: usize) -> Result<Built, Diagnostic> {
    if depth > MAX_NESTING {
        return Err(too_deep(span));
    }
    Ok(Built {
        expr: Expr { kind, span },
        depth,
    })
}

fn build_expr(pair: Pair<'_, Rule>) -> Result<Expr, Diagnostic> {
    Ok(expr(pair)?.expr)
}

fn binary(op: BinaryOp, op_span: Span, lhs: Built, rhs: Built) -> Result<Built, Diagnostic> {
    let span = lhs.expr.span.to(rhs.expr.span);
    let depth = lhs.depth.max(rhs.depth) + 1;
    node(
        ExprKind::Binary {
            op,
            op_span,
            lhs: Box::new(lhs.expr),
            rhs: Box::new(rhs.expr),
        },
        span,
        depth,
    )
}

fn unary(op: UnaryOp, op_span: Span, arg: Built) -> Result<Built, Diagnostic> {
    let span = op_span.to(arg.expr.span);
    node(
        ExprKind::Unary {
            op,
            arg: Box::new(arg.expr),
        },
        span,
        arg.depth + 1,
    )
}

fn binop(pair: &Pair<'_, Rule>) -> BinaryOp {
    match pair.as_str() {
        "or" => BinaryOp::Or,
        "and" => BinaryOp::And,
        "<" => BinaryOp::Lt,
        "<=" => BinaryOp::Le,
        ">" => BinaryOp::Gt,
        ">=" => BinaryOp::Ge,
        "==" => BinaryOp::Eq,
        "!=" => BinaryOp::Ne,
        "+" => BinaryOp::Add,
        "-" => BinaryOp::Sub,
        "*" => BinaryOp::Mul,
        "/" => BinaryOp::Div,
        "^" => BinaryOp::Pow,
        s => unreachable!("operator {s}"),
    }
}

/// A left-associative chain `a op b op c ...`.
fn left_chain(pair: Pair<'_, Rule>) -> Result<Built, Diagnostic> {
    let mut it = inner(pair);
    let mut acc = expr(it.next().unwrap())?;
    while let Some(op) = it.next() {
        let rhs = expr(it.next().unwrap())?;
        acc = binary(binop(&op), span_of(&op), acc, rhs)?;
    }
    Ok(acc)
}

fn expr(pair: Pair<'_, Rule>) -> Result<Built, Diagnostic> {
    let span = span_of(&pair);
    match pair.as_rule() {
        Rule::expr | Rule::paren => {
            let inner = expr(inner(pair).next().unwrap())?;
            // Parentheses keep their own span so labels cover them.
            let depth = inner.depth;
            Ok(Built {
                expr: Expr { span, ..inner.expr },
                depth,
            })
        }
        Rule::if_expr => {
            let mut it = inner(pair);
            let cond = expr(it.nth(1).unwrap())?;
            let then = expr(it.nth(1).unwrap())?;
            let otherwise = expr(it.nth(1).unwrap())?;
            let depth = cond.depth.max(then.depth).max(otherwise.depth) + 1;
            let kind = ExprKind::If {
                cond: Box::new(cond.expr),
                then: Box::new(then.expr),
                otherwise: Box::new(otherwise.expr),
            };
            node(kind, span, depth)
        }
        Rule::or_expr | Rule::and_expr | Rule::add_expr | Rule::mul_expr | Rule::cmp_expr => {
            // `kw_or`/`kw_and` pairs act as operators, like `add_op`.
            left_chain(pair)
        }
        Rule::not_expr | Rule::unary_expr => {
            let ops: Vec<Pair<'_, Rule>> = inner(pair.clone()).collect();
            let (prefix, operand) = ops.split_at(ops.len() - 1);
            let mut acc = expr(operand[0].clone())?;
            for op in prefix.iter().rev() {
                let u = if op.as_rule() == Rule::not_op {
                    UnaryOp::Not
                } else {
                    UnaryOp::Neg
                };
                acc = unary(u, span_of(op), acc)?;
            }
            Ok(acc)
        }
        Rule::power_expr => {
            // Items: operand (pow_op neg_op* operand)*, folded from the right:
            // `a ^ -b ^ c` is `a ^ (-(b ^ c))`.
            let mut groups: Vec<(Option<Span>, Vec<Span>, Pair<'_, Rule>)> = Vec::new();
            let (mut pow, mut negs) = (None, Vec::new());
            for item in inner(pair) {
                match item.as_rule() {
                    Rule::pow_op => pow = Some(span_of(&item)),
                    Rule::neg_op => negs.push(span_of(&item)),
                    _ => groups.push((pow.take(), std::mem::take(&mut negs), item)),
                }
            }
            let (mut pow_span, mut negs, last) = groups.pop().unwrap();
            let mut acc = expr(last)?;
            while let Some((prev_pow, prev_negs, operand)) = groups.pop() {
                for n in negs.iter().rev() {
                    acc = unary(UnaryOp::Neg, *n, acc)?;
                }
                let lhs = expr(operand)?;
                acc = binary(
                    BinaryOp::Pow,
                    pow_span.expect("pow between operands"),
                    lhs,
                    acc,
                )?;
                pow_span = prev_pow;
                negs = prev_negs;
            }
            Ok(acc)
        }
        Rule::postfix_expr => {
            let mut it = inner(pair);
            let mut acc = expr(it.next().unwrap())?;
            for comp in it {
                if comp.as_rule() == Rule::index {
                    let index_span = span_of(&comp);
                    let mut ints =
                        inner(comp).map(|i| i.as_str().parse::<u64>().unwrap_or(u64::MAX));
                    let start = ints.next().expect("an index has an integer");
                    let end = ints.next();
                    let span = acc.expr.span.to(index_span);
                    let depth = acc.depth + 1;
                    acc = node(
                        ExprKind::Index {
                            arg: Box::new(acc.expr),
                            start,
                            end,
                            index_span,
                        },
                        span,
                        depth,
                    )?;
                    continue;
                }
                let axis_pair = inner(comp).next().unwrap();
                let axis_span = span_of(&axis_pair);
                let axis = match axis_pair.as_str() {
                    "x" => 0,
                    "y" => 1,
                    _ => 2,
                };
                let span = acc.expr.span.to(axis_span);
                let depth = acc.depth + 1;
                acc = node(
                    ExprKind::Component {
                        arg: Box::new(acc.expr),
                        axis,
                        axis_span,
                    },
                    span,
                    depth,
                )?;
            }
            Ok(acc)
        }
        Rule::call => {
            let mut it = inner(pair);
            let func = ident(it.next().unwrap());
            let mut args = Vec::new();
            let mut depth = 0;
            for a in it {
                let b = expr(a)?;
                depth = depth.max(b.depth);
                args.push(b.expr);
            }
            node(ExprKind::Call { func, args }, span, depth + 1)
        }
        Rule::number => {
            let text = pair.as_str().to_string();
            let value = text.parse::<f64>().unwrap_or(f64::INFINITY);
            node(ExprKind::Number { value, text }, span, 1)
        }
        Rule::kw_true => node(ExprKind::Bool(true), span, 1),
        Rule::kw_false => node(ExprKind::Bool(false), span, 1),
        Rule::kw_success => node(ExprKind::Success, span, 1),
        Rule::ident => node(ExprKind::Name(ident(pair)), span, 1),
        Rule::member => {
            let mut it = inner(pair);
            let base = ident(it.next().unwrap());
            let member = ident(it.next().unwrap());
            node(ExprKind::Member { base, member }, span, 1)
        }
        Rule::next_ref => {
            let mut it = inner(pair).skip(1);
            let name = ident(it.next().unwrap());
            let member = it.next().map(ident);
            node(ExprKind::Next { name, member }, span, 1)
        }
        r => unreachable!("expression rule {r:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// pest ends a parse that would exhaust the stack with a custom error;
    /// that is a nesting problem, never "expected valid syntax".
    #[test]
    fn running_out_of_stack_is_not_a_syntax_error() {
        let text = "reward r\nterm t = ((((x))))";
        for message in ["stack limit reached", "call limit reached"] {
            let err = pest::error::Error::<Rule>::new_from_pos(
                pest::error::ErrorVariant::CustomError {
                    message: message.to_string(),
                },
                pest::Position::new(text, 20).unwrap(),
            );
            let d = syntax_error(text, err);
            assert_eq!(d.code, Code::NestingTooDeep, "{}", d.message);
            assert!(d.help.is_some() && d.notes[0].contains(message));
        }
    }
}
