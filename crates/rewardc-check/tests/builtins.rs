//! The documentation of the built-ins is the registry's: `crates/rewardc-diagnostics/errors/E0011.md`
//! lists exactly its names, and the table in `docs/language.md` has one row
//! per built-in with its signature, ◆ when componentwise, and its doc line.

use rewardc_check::builtins::{names, Shape, BUILTINS};
use std::path::Path;

fn doc(path: &str) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    std::fs::read_to_string(root.join(path)).unwrap()
}

fn words(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn the_unknown_function_page_lists_the_registry() {
    let page = words(&doc("crates/rewardc-diagnostics/errors/E0011.md"));
    let list = format!("Only the built-ins can be called ({});", names("`"));
    assert!(
        page.contains(&list),
        "crates/rewardc-diagnostics/errors/E0011.md should say:\n{list}"
    );
    let note = format!("= note: the built-in functions are {}", names(""));
    assert!(
        page.contains(&note),
        "crates/rewardc-diagnostics/errors/E0011.md should show:\n{note}"
    );
}

#[test]
fn the_reference_table_is_the_registry() {
    let text = doc("docs/language.md");
    let section = &text[text.find("## Built-in functions").unwrap()..];
    let rows: Vec<Vec<&str>> = section
        .lines()
        .skip_while(|l| !l.starts_with("| function"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| l.trim_matches('|').split(" | ").map(str::trim).collect())
        .collect();
    let want: Vec<String> = BUILTINS
        .iter()
        .map(|b| {
            let mark = if b.shape == Shape::Componentwise {
                " ◆"
            } else {
                ""
            };
            format!("`{}`{mark} … {}", b.signature, b.doc)
        })
        .collect();
    let got: Vec<String> = rows
        .iter()
        .map(|r| format!("{} … {}", r[0], r.last().unwrap()))
        .collect();
    assert_eq!(
        got, want,
        "the table in docs/language.md differs from the registry"
    );
}
