//! Checking stays near-linear in the size of a file, counted in work rather
//! than timed: the "did you mean" search compares an unknown name with every
//! name in scope, so it runs for at most
//! [`rewardc_check::MAX_NAME_SUGGESTIONS`] unknown names per file. (The
//! timings on big files are in `docs/reliability.md`, from the hostile
//! corpus in `tests/hostile`.)

use rewardc_diagnostics::{Diagnostic, SourceFile};

fn errors(src: &str) -> Vec<Diagnostic> {
    let source = SourceFile::new("scale.reward", src);
    let file = rewardc_syntax::parse(src).expect("parses");
    rewardc_check::check(&file, &source).expect_err("has errors")
}

fn suggested(d: &Diagnostic) -> bool {
    d.help
        .as_deref()
        .is_some_and(|h| h.starts_with("did you mean"))
}

/// `count` lets, each followed by a term that misspells it by one letter.
fn misspellings(count: usize) -> String {
    let mut src = String::from("reward r\n");
    for i in 0..count {
        src.push_str(&format!("let value{i} = {i}\nterm t{i} = valeu{i}\n"));
    }
    src
}

#[test]
fn unknown_names_get_a_bounded_number_of_suggestions() {
    let max = rewardc_check::MAX_NAME_SUGGESTIONS;
    for count in [max / 2, 2_000] {
        let ds = errors(&misspellings(count));
        assert_eq!(ds.len(), count, "one error per unknown name");
        let with = ds.iter().filter(|d| suggested(d)).count();
        assert_eq!(with, count.min(max), "{count} unknown names");
        // The first ones get theirs, in source order.
        assert!(ds.iter().take(with).all(suggested));
        assert_eq!(ds[0].help.as_deref(), Some("did you mean `value0`?"));
    }
}
