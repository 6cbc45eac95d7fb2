//! `from` clauses at the edges of `u64`: a width error, never an overflow
//! (a slice start near `u64::MAX` once overflowed while the help text was
//! built; found by the libFuzzer `parse_bytes` campaign).

use rewardc_diagnostics::{render_human, Code, Diagnostic, SourceFile};

fn errors(src: &str) -> Vec<Diagnostic> {
    let source = SourceFile::new("test.reward", src);
    let file = rewardc_syntax::parse(src)
        .unwrap_or_else(|d| panic!("does not parse: {}", render_human(&d, &source)));
    match rewardc_check::check(&file, &source) {
        Ok(_) => panic!("checks clean:\n{src}"),
        Err(ds) => ds,
    }
}

#[test]
fn a_slice_starting_near_u64_max_is_a_width_error() {
    for start in [
        "18446744073709551615",
        "18446744073709551613",
        "7777777777777777777777777777777777720",
    ] {
        let src = format!("reward r\ninput g: vec3 from observation[{start}:23]\nterm t = g.x\n");
        let ds = errors(&src);
        assert_eq!(ds.len(), 1, "{src}: {ds:?}");
        let d = &ds[0];
        assert_eq!(d.code, Code::SourceWidth, "{src}: {d:?}");
        let help = d.help.as_deref().unwrap_or_default();
        assert!(help.contains("e.g. `observation[20:23]`"), "{src}: {help}");
    }
}

#[test]
fn a_slice_from_a_large_start_suggests_the_same_start() {
    let ds = errors("reward r\ninput g: vec3 from observation[100:90]\nterm t = g.x\n");
    assert_eq!(ds[0].code, Code::SourceWidth);
    assert!(
        ds[0]
            .help
            .as_deref()
            .unwrap_or_default()
            .contains("`observation[100:103]`"),
        "{:?}",
        ds[0].help
    );
}
