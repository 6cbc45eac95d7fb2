//! Every limit of the front end (documented in `docs/language.md`, "Limits").
//! Hitting one is a diagnostic that names the limit, gives its value and
//! says how to restructure, and is found before the parser recurses: the
//! 100,000-deep cases run on the test harness's own thread and stack.

use rewardc_diagnostics::{Code, Diagnostic};
use rewardc_syntax::{INLINE_NESTING, MAX_IFS_PER_DECLARATION, MAX_NESTING};

fn error(src: &str) -> Diagnostic {
    rewardc_syntax::parse(src).expect_err("over a limit")
}

/// The diagnostic of a limit: its code, its value in the message, a help
/// line, and a label inside the source.
fn hits(src: &str, code: Code, value: usize) {
    let d = error(src);
    let head: String = src.chars().take(60).collect();
    assert_eq!(d.code, code, "{head}...: {}", d.message);
    assert!(
        d.message.contains(&value.to_string()),
        "the message names the limit's value: {}",
        d.message
    );
    assert!(d.help.as_deref().is_some_and(|h| !h.is_empty()), "no help");
    let span = d.primary_span().expect("a primary label");
    assert!(span.start < span.end && span.end <= src.len());
}

fn nested(open: &str, inner: &str, close: &str, n: usize) -> String {
    format!(
        "reward r\ninput c: bool\ninput x: scalar\nterm t = {}{inner}{}",
        open.repeat(n),
        close.repeat(n)
    )
}

const DEEP: usize = 100_000;

#[test]
fn the_reported_chain_of_ifs_names_the_if_limit() {
    // Issue 9: this used to say "E0001: expected valid syntax after `if`".
    let src = format!("reward r\nterm t = {}", "if success then ".repeat(DEEP));
    hits(&src, Code::TooManyIfs, MAX_IFS_PER_DECLARATION);
    let d = error(&src);
    assert!(d.message.contains("`if`"), "{}", d.message);
}

#[test]
fn every_construct_nested_100000_deep_hits_its_limit() {
    let nesting = [
        ("(", "x", ")"),
        ("abs(", "x", ")"),
        ("max(x, ", "x", ")"),
        ("vec3(x, x, ", "x", ").x"),
        ("-", "x", ""),
        ("- ", "x", ""),
        ("not ", "c", ""),
        ("(if c then 0 else ", "1", ")"),
        ("(-", "x", ")"),
    ];
    for (open, inner, close) in nesting {
        hits(
            &nested(open, inner, close, DEEP),
            Code::NestingTooDeep,
            MAX_NESTING,
        );
    }
    let ifs = [
        ("if c then 0 else ", "1", ""),
        ("if c then ", "1", " else 0"),
        ("if ", "c", " then true else false"),
        ("if success then ", "1", " else 0"),
        ("if not success then ", "1", " else 0"),
    ];
    for (open, inner, close) in ifs {
        hits(
            &nested(open, inner, close, DEEP),
            Code::TooManyIfs,
            MAX_IFS_PER_DECLARATION,
        );
    }
}

#[test]
fn every_operator_chain_100000_long_hits_the_nesting_limit() {
    for op in [" + ", " - ", " * ", " / ", " ^ ", " ^ -"] {
        let src = format!(
            "reward r\ninput x: scalar\nterm t = x{}",
            format!("{op}x").repeat(DEEP)
        );
        hits(&src, Code::NestingTooDeep, MAX_NESTING);
    }
    for op in [" and ", " or "] {
        let src = format!(
            "reward r\ninput c: bool\nsuccess c{}",
            format!("{op}c").repeat(DEEP)
        );
        hits(&src, Code::NestingTooDeep, MAX_NESTING);
    }
    let src = format!("reward r\ninput v: vec3\nterm t = v{}", ".x".repeat(DEEP));
    hits(&src, Code::NestingTooDeep, MAX_NESTING);
}

#[test]
fn the_if_limit_counts_one_declaration() {
    // Many declarations with many `if`s each are fine: the count restarts at
    // each declaration keyword, also at `success` as a declaration.
    let one = format!("if c then 1 else {}0", "if c then 1 else ".repeat(9));
    let mut src = String::from("reward r\ninput c: bool\n");
    for i in 0..200 {
        src.push_str(&format!("term t{i} = {one}\nsuccess c\n"));
    }
    assert!(rewardc_syntax::nesting_bound(&src) <= 10 + 1);
    // `success` read inside an expression does not restart the count.
    let src = format!(
        "reward r\nterm t = {}1{}",
        "if success then 1 else ".repeat(MAX_IFS_PER_DECLARATION + 1),
        ""
    );
    assert_eq!(error(&src).code, Code::TooManyIfs);
}

/// `parse` is safe on any thread with Rust's default 2 MB stack, also at
/// the limits themselves, where the parser recurses as deep as they allow.
fn on_a_default_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    std::thread::scope(|s| {
        std::thread::Builder::new()
            .stack_size(2 << 20)
            .spawn_scoped(s, f)
            .unwrap()
            .join()
            .unwrap()
    })
}

#[test]
fn each_limit_is_exact() {
    on_a_default_thread(|| {
        let parens = |n| nested("(", "x", ")", n);
        assert!(rewardc_syntax::parse(&parens(MAX_NESTING)).is_ok());
        assert_eq!(error(&parens(MAX_NESTING + 1)).code, Code::NestingTooDeep);
        let negs = |n| nested("-", "x", "", n);
        // The term `-...-x` is one level deeper than its minus signs.
        assert!(rewardc_syntax::parse(&negs(MAX_NESTING - 1)).is_ok());
        assert_eq!(error(&negs(MAX_NESTING)).code, Code::NestingTooDeep);
        // `if`s side by side in one declaration, two levels deep each.
        let ifs = |n: usize| {
            let leaf = "(if c then 1 else 0)";
            let mut level: Vec<String> = vec![leaf.to_string(); n];
            while level.len() > 1 {
                level = level
                    .chunks(2)
                    .map(|p| match p {
                        [a, b] => format!("({a} + {b})"),
                        [a] => a.clone(),
                        _ => unreachable!(),
                    })
                    .collect();
            }
            format!("reward r\ninput c: bool\nterm t = {}", level[0])
        };
        assert!(rewardc_syntax::parse(&ifs(MAX_IFS_PER_DECLARATION)).is_ok());
        assert_eq!(
            error(&ifs(MAX_IFS_PER_DECLARATION + 1)).code,
            Code::TooManyIfs
        );
        // Either side of the depth up to which the caller's thread parses.
        for n in [INLINE_NESTING, INLINE_NESTING + 1] {
            assert!(rewardc_syntax::parse(&parens(n)).is_ok());
        }
    });
}
