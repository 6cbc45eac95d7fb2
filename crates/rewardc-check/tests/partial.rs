//! What the checker knows of a file with errors: an error poisons the
//! declaration it is in and those that read it, never the others, and
//! every declaration it knows points at an IR slot of its type.

use rewardc_check::{check_with_partial, Known, Slot};
use rewardc_diagnostics::{Code, SourceFile};
use rewardc_ir::{Program, Type};
use std::path::{Path, PathBuf};

/// `Some(type)` for each declaration the checker knows, `None` for each it
/// does not; the errors' codes.
fn partial_of(src: &str) -> (Vec<Option<Type>>, Vec<Code>) {
    let source = SourceFile::new("test.reward", src);
    let file = rewardc_syntax::parse(src).expect("parses");
    match check_with_partial(&file, &source) {
        Ok(_) => panic!("checks clean:\n{src}"),
        Err((errors, partial)) => {
            assert_eq!(partial.decls().len(), file.decls.len());
            for k in partial.decls().iter().flatten() {
                assert_slot_fits(partial.program(), k);
            }
            let types = partial
                .decls()
                .iter()
                .map(|k| k.ok().map(|k| k.ty))
                .collect();
            (types, errors.iter().map(|d| d.code).collect())
        }
    }
}

/// The slot exists and holds a value of the known type.
fn assert_slot_fits(p: &Program, k: &Known) {
    let ty = match k.slot {
        Slot::Input(i) => p.inputs[i].ty,
        Slot::Param(i) => p.params[i].ty,
        Slot::Let(i) => p.lets[i].ty,
        Slot::Term(i) => p.nodes[p.terms[i].value as usize].ty,
        Slot::Success => p.nodes[p.success.expect("a success") as usize].ty,
        Slot::State(i) | Slot::Machine(i) => p.states[i].ty,
    };
    assert_eq!(ty, k.ty, "{k:?}");
}

const S: Option<Type> = Some(Type::Scalar);

#[test]
fn an_error_poisons_what_reads_it_and_nothing_else() {
    let (types, codes) = partial_of(
        "reward r\ninput x: scalar in 0 .. 1\nlet a = nope\nlet b = a + 1\nlet c = x + 1\nterm t = b\nterm u = c\n",
    );
    assert_eq!(codes, [Code::UnknownName]);
    assert_eq!(types, [S, None, None, S, None, S]);
}

#[test]
fn a_bad_param_poisons_its_readers_and_a_bad_source_does_not() {
    let (types, codes) = partial_of(
        "reward r\ninput x: vec3 from observation[0:2]\nparam k = x.x\nparam w = 2\nlet a = x * k\nlet b = x * w\nterm t = sum(b)\n",
    );
    assert_eq!(codes, [Code::SourceWidth, Code::NonConstantParam]);
    assert_eq!(
        types,
        [Some(Type::VEC3), None, S, None, Some(Type::VEC3), S]
    );
}

#[test]
fn an_error_in_success_poisons_the_terms_that_read_it() {
    let (types, codes) = partial_of(
        "reward r\ninput x: scalar\nsuccess x + 1\nterm sparse = if success then 0 else -1\nterm dense = -x\n",
    );
    assert_eq!(codes, [Code::TypeMismatch]);
    assert_eq!(types, [S, None, None, S]);
}

#[test]
fn a_second_declaration_has_the_error_and_uses_read_the_first() {
    let (types, codes) = partial_of(
        "reward r\ninput x: bool\nlet y = 1\nlet y = x\nterm t = y * 2\nsuccess true\nsuccess x\n",
    );
    assert_eq!(codes, [Code::Redefinition, Code::DuplicateSuccess]);
    // The second `y` is known as what it computes; `t` reads the first.
    assert_eq!(
        types,
        [
            Some(Type::Bool),
            S,
            Some(Type::Bool),
            S,
            Some(Type::Bool),
            None
        ]
    );
}

#[test]
fn a_range_error_found_after_checking_leaves_every_declaration_known() {
    let source = "reward r\ninput x: scalar in 1 .. 0\ninput y: scalar in 0 .. 1\nterm t = x + y\n";
    let (types, codes) = partial_of(source);
    assert_eq!(codes, [Code::InvalidRange]);
    assert_eq!(types, [S, S, S]);
    // The empty range is left out; the good one is kept.
    let file = rewardc_syntax::parse(source).unwrap();
    let Err((_, partial)) = check_with_partial(&file, &SourceFile::new("t.reward", source)) else {
        panic!("checks clean");
    };
    let ranges: Vec<bool> = partial
        .program()
        .inputs
        .iter()
        .map(|i| i.range.is_some())
        .collect();
    assert_eq!(ranges, [false, true]);
}

fn reward_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            reward_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "reward") {
            out.push(path);
        }
    }
}

/// On every file the project ships: a file that checks knows every
/// declaration; one with errors reports exactly what `check` reports, and
/// what it knows fits its IR.
#[test]
fn every_shipped_file_has_a_table_that_fits_its_ir() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut files = Vec::new();
    reward_files(&root.join("tests/ui"), &mut files);
    reward_files(&root.join("rewards"), &mut files);
    let (mut clean, mut with_errors) = (0, 0);
    for path in files {
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue; // not UTF-8: a file for the reader's error
        };
        let Ok(file) = rewardc_syntax::parse(&text) else {
            continue;
        };
        let source = SourceFile::new(path.to_string_lossy(), &text);
        let codes = |ds: &[rewardc_diagnostics::Diagnostic]| -> Vec<Code> {
            ds.iter().map(|d| d.code).collect()
        };
        match (
            check_with_partial(&file, &source),
            rewardc_check::check(&file, &source),
        ) {
            (Ok(c), Ok(_)) => {
                assert_eq!(c.decls.len(), file.decls.len(), "{}", path.display());
                for k in &c.decls {
                    assert_slot_fits(c.program.program(), k);
                }
                clean += 1;
            }
            (Err((errors, partial)), Err(again)) => {
                assert_eq!(codes(&errors), codes(&again), "{}", path.display());
                assert_eq!(partial.decls().len(), file.decls.len());
                for k in partial.decls().iter().flatten() {
                    assert_slot_fits(partial.program(), k);
                }
                with_errors += 1;
            }
            _ => panic!(
                "`check` and `check_with_partial` disagree on {}",
                path.display()
            ),
        }
    }
    assert!(
        clean > 20 && with_errors > 20,
        "{clean} clean, {with_errors} with errors"
    );
}
