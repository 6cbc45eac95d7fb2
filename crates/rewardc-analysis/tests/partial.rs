//! The interval analysis over what the checker knows of a file with
//! errors: it runs on every invalid file the project ships, and gives each
//! node a value of the node's type.

use rewardc_analysis::{analyze_partial, AbstractValue};
use rewardc_diagnostics::SourceFile;
use rewardc_ir::Type;
use std::path::Path;

#[test]
fn every_invalid_file_gets_ranges_for_what_checked() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/ui/invalid");
    let mut analyzed = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "reward") {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let Ok(file) = rewardc_syntax::parse(&text) else {
            continue;
        };
        let source = SourceFile::new(path.to_string_lossy(), &text);
        let Err((_, partial)) = rewardc_check::check_with_partial(&file, &source) else {
            continue; // an invalid file whose error is a lint's or the IR's
        };
        let ranges = analyze_partial(&partial);
        let nodes = &partial.program().nodes;
        assert_eq!(ranges.nodes.len(), nodes.len(), "{}", path.display());
        for (node, value) in nodes.iter().zip(&ranges.nodes) {
            let fits = match (node.ty, value) {
                (Type::Scalar, AbstractValue::Scalar(_)) => true,
                (Type::Bool, AbstractValue::Bool(_)) => true,
                (Type::Vec(n), AbstractValue::Vec(lanes)) => lanes.len() == n as usize,
                _ => false,
            };
            assert!(fits, "{}: {node:?} has {value:?}", path.display());
        }
        assert_eq!(ranges.terms.len(), partial.program().terms.len());
        analyzed += 1;
    }
    assert!(analyzed > 20, "{analyzed}");
}
