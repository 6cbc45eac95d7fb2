//! The explanation pages of the errors (`crates/rewardc-diagnostics/errors/E*.md`,
//! what `rewardc explain` prints) hold to the compiler.
//!
//! - Every page's first ```` ```reward ```` block fails to compile with the
//!   page's own code among its errors (but for [`NOT_A_SOURCE`]).
//! - On the pages of the codes listed in [`RENDERED`], the ```` ```text ````
//!   block right after it is exactly the errors the compiler renders for it
//!   (as `NAME.reward`, NAME from its `reward` header), and the last
//!   ```` ```reward ```` block, the fix, compiles.

use rewardc_diagnostics::CODES;

/// The codes whose pages show the rendered errors and are held to them.
const RENDERED: &[&str] = &[
    "E0028", "E0029", "E0030", "E0031", "E0032", "E0033", "E0034", "E0035", "E0036", "E0037",
];

/// The codes whose example is not a source that fails to check: bytes that
/// are not UTF-8 (E0014), a file nested past the limit (E0015, shown
/// shortened), a `--param` override (E0017).
const NOT_A_SOURCE: &[&str] = &["E0014", "E0015", "E0017"];

/// The fenced blocks of `page` as (language, body).
fn blocks(page: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut lines = page.lines();
    while let Some(line) = lines.next() {
        let Some(lang) = line.strip_prefix("```") else {
            continue;
        };
        let mut body = String::new();
        for l in lines.by_ref() {
            if l == "```" {
                break;
            }
            body.push_str(l);
            body.push('\n');
        }
        out.push((lang.to_string(), body));
    }
    out
}

fn file_name(source: &str) -> String {
    let name = source
        .lines()
        .find_map(|l| l.strip_prefix("reward "))
        .expect("a reward header")
        .trim();
    format!("{name}.reward")
}

#[test]
fn every_error_page_fails_with_its_code_and_the_new_ones_show_what_is_rendered() {
    let mut failures = Vec::new();
    let mut rendered = 0;
    for info in CODES
        .iter()
        .filter(|c| c.code.starts_with('E') && !NOT_A_SOURCE.contains(&c.code))
    {
        let blocks = blocks(info.explanation);
        let Some(at) = blocks.iter().position(|(lang, _)| lang == "reward") else {
            continue;
        };
        let source = &blocks[at].1;
        let name = file_name(source);
        let failed = match rewardc::compile(&name, source) {
            Ok(_) => {
                failures.push(format!("{}: the first example compiles", info.code));
                continue;
            }
            Err(f) => f,
        };
        if !failed
            .diagnostics
            .iter()
            .any(|d| d.code.as_str() == info.code)
        {
            failures.push(format!(
                "{}: the first example fails without it:\n{}",
                info.code,
                failed.render()
            ));
        }
        if !RENDERED.contains(&info.code) {
            continue;
        }
        rendered += 1;
        let errors: Vec<String> = failed
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .map(|d| rewardc_diagnostics::render_human(d, &failed.source))
            .collect();
        let want = errors.join("\n");
        match blocks.get(at + 1) {
            Some((lang, text)) if lang == "text" && *text == want => {}
            _ => failures.push(format!(
                "{}: the block after the example is not what is rendered:\n{want}",
                info.code
            )),
        }
        let (_, fix) = blocks
            .iter()
            .rev()
            .find(|(lang, _)| lang == "reward")
            .expect("a reward block");
        if let Err(f) = rewardc::compile(&file_name(fix), fix) {
            failures.push(format!(
                "{}: the fix does not compile:\n{}",
                info.code,
                f.render()
            ));
        }
    }
    assert_eq!(
        rendered,
        RENDERED.len(),
        "a listed code has no page example"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    // The list names codes of the registry.
    for code in RENDERED {
        assert!(rewardc_diagnostics::lookup(code).is_some(), "{code}");
    }
}
