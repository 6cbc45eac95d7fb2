//! The front end never panics, whatever it is given.

use proptest::prelude::*;

/// Fragments that make random sources look like reward files, so the
/// generator reaches deep into the grammar instead of failing at byte 0.
const TOKENS: &[&str] = &[
    "reward r\n",
    "input ",
    "param ",
    "let ",
    "success ",
    "term ",
    "x",
    "goal",
    ": ",
    "vec3",
    "scalar",
    "bool",
    " in ",
    " .. ",
    " from ",
    "observation[0:3]",
    "achieved_goal",
    "info.k",
    "=",
    " = ",
    "(",
    ")",
    ",",
    "+",
    "-",
    "*",
    "/",
    "^",
    "<",
    "<=",
    "==",
    "!=",
    " and ",
    " or ",
    " not ",
    "if ",
    " then ",
    " else ",
    ".x",
    ".y",
    ".",
    "..",
    "1",
    "0.5",
    "1e-3",
    "1e999",
    "true",
    "false",
    "abs(",
    "dist(",
    "clamp(",
    "#c\n",
    "\n",
    " ",
    "\u{e9}",
    "\0",
];

fn tokens() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(TOKENS), 0..60).prop_map(|t| t.concat())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn token_soup_never_panics(src in tokens()) {
        let _ = rewardc_syntax::parse(&src);
    }

    #[test]
    fn arbitrary_text_never_panics(src in "\\PC{0,200}") {
        let _ = rewardc_syntax::parse(&src);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let src = String::from_utf8_lossy(&bytes);
        let _ = rewardc_syntax::parse(&src);
    }

    #[test]
    fn errors_point_inside_the_source(src in tokens()) {
        if let Err(d) = rewardc_syntax::parse(&src) {
            let span = d.primary_span().expect("syntax errors have a primary label");
            prop_assert!(span.start <= src.len() && span.end <= src.len() + 1);
            prop_assert!(!d.message.contains("Rule::") && !d.message.contains("_expr"), "{}", d.message);
        }
    }
}

#[test]
fn multibyte_text_before_an_error_is_not_split() {
    // Found by `arbitrary_text_never_panics`: a multi-byte character before
    // the error position used to be cut in half when naming the last token.
    assert!(rewardc_syntax::parse("#\u{a1}\u{1d360}").is_err());
    assert!(rewardc_syntax::parse("reward r\nterm t = \u{e9}\u{1d360} +").is_err());
}

#[test]
fn precedence_follows_the_spec() {
    use rewardc_syntax::ast::{BinaryOp as B, DeclKind, ExprKind as K, UnaryOp as U};
    let parse_term = |e: &str| {
        let f = rewardc_syntax::parse(&format!("reward r\nterm t = {e}")).unwrap();
        match f.decls.into_iter().next().unwrap().kind {
            DeclKind::Term { value, .. } => value,
            _ => unreachable!(),
        }
    };
    // -x ^ 2 is -(x ^ 2)
    let e = parse_term("-x ^ 2");
    let K::Unary { op: U::Neg, arg } = e.kind else {
        panic!("{e:?}")
    };
    assert!(matches!(arg.kind, K::Binary { op: B::Pow, .. }));
    // x ^ -2 is x ^ (-2); 2 ^ 3 ^ 2 is 2 ^ (3 ^ 2)
    let e = parse_term("x ^ -2");
    let K::Binary {
        op: B::Pow, rhs, ..
    } = e.kind
    else {
        panic!()
    };
    assert!(matches!(rhs.kind, K::Unary { op: U::Neg, .. }));
    let e = parse_term("2 ^ 3 ^ 2");
    let K::Binary {
        op: B::Pow,
        lhs,
        rhs,
        ..
    } = e.kind
    else {
        panic!()
    };
    assert!(
        matches!(lhs.kind, K::Number { .. }) && matches!(rhs.kind, K::Binary { op: B::Pow, .. })
    );
    // a - b - c is (a - b) - c
    let e = parse_term("a - b - c");
    let K::Binary {
        op: B::Sub, lhs, ..
    } = e.kind
    else {
        panic!()
    };
    assert!(matches!(lhs.kind, K::Binary { op: B::Sub, .. }));
    // not a < b and c is (not (a < b)) and c
    let e = parse_term("not a < b and c");
    let K::Binary {
        op: B::And, lhs, ..
    } = e.kind
    else {
        panic!()
    };
    let K::Unary { op: U::Not, arg } = lhs.kind else {
        panic!()
    };
    assert!(matches!(arg.kind, K::Binary { op: B::Lt, .. }));
    // else binds to the nearest if
    let e = parse_term("if a then if b then 1 else 2 else 3");
    let K::If {
        then, otherwise, ..
    } = e.kind
    else {
        panic!()
    };
    assert!(matches!(then.kind, K::If { .. }) && matches!(otherwise.kind, K::Number { .. }));
    // comparisons are not chainable
    assert!(rewardc_syntax::parse("reward r\nterm t = a < b < c").is_err());
    // 1 + 2 * 3 and a or b and c
    let e = parse_term("1 + 2 * 3");
    assert!(matches!(e.kind, K::Binary { op: B::Add, .. }));
    let e = parse_term("a or b and c");
    assert!(matches!(e.kind, K::Binary { op: B::Or, .. }));
    // postfix binds tightest: -v.x is -(v.x)
    let e = parse_term("-v.x");
    let K::Unary { arg, .. } = e.kind else {
        panic!()
    };
    assert!(matches!(arg.kind, K::Component { axis: 0, .. }));
}

#[test]
fn syntax_errors_speak_the_language() {
    let err = rewardc_syntax::parse("reward r\nlet a =\nterm t = 1").unwrap_err();
    assert_eq!(err.message, "expected an expression after `=`");
    let err = rewardc_syntax::parse("").unwrap_err();
    assert!(
        err.message.starts_with("expected `reward NAME`"),
        "{}",
        err.message
    );
}
