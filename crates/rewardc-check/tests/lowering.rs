//! No declaration vanishes: each one reaches the IR or the check reports an
//! error, whatever a potential reads and however long the chain it reads.

use rewardc_diagnostics::{render_human, Code, SourceFile};
use std::path::{Path, PathBuf};

fn check(src: &str) -> Result<rewardc_check::Checked, Vec<Code>> {
    let source = SourceFile::new("test.reward", src);
    let file = rewardc_syntax::parse(src)
        .unwrap_or_else(|d| panic!("does not parse: {}", render_human(&d, &source)));
    rewardc_check::check(&file, &source).map_err(|ds| ds.iter().map(|d| d.code).collect())
}

fn fails_with(src: &str, code: Code) {
    match check(src) {
        Ok(c) => panic!(
            "checks clean with terms {:?}, expected {}:\n{src}",
            c.program
                .program()
                .terms
                .iter()
                .map(|t| &t.name)
                .collect::<Vec<_>>(),
            code.as_str()
        ),
        Err(codes) => assert_eq!(codes, [code], "{src}"),
    }
}

const HEAD: &str = "reward s\ninput a: vec3 from achieved_goal\ninput g: vec3 from desired_goal\ninput u: scalar from action[0:1]\nparam gamma = 0.95\n";

#[test]
fn a_potential_that_reads_a_shaping_term_is_an_error() {
    // The file of issue 9: it used to check clean without `s2`.
    fails_with(
        &format!("{HEAD}shaping s1 = -dist(a, g)\nshaping s2 = s1\nterm t = -1"),
        Code::PotentialReadsShaping,
    );
    // Through a term and a let.
    fails_with(
        &format!("{HEAD}shaping s1 = -dist(a, g)\nterm t = 2 * s1\nlet l = t\nshaping s2 = l + 1"),
        Code::PotentialReadsShaping,
    );
}

#[test]
fn a_potential_that_reads_an_action_through_declarations_is_an_error() {
    for via in [
        "let l = u",
        "term l = u",
        "success u > 0\nlet l = if success then 1 else 0",
    ] {
        fails_with(
            &format!("{HEAD}{via}\nshaping s = -dist(a, g) + l"),
            Code::PotentialNotState,
        );
    }
    // Read twice, reported twice (each read site once).
    assert_eq!(
        check(&format!("{HEAD}shaping s = u + u")).unwrap_err(),
        [Code::PotentialNotState, Code::PotentialNotState]
    );
}

#[test]
fn a_plain_term_may_read_a_shaping_term() {
    let c = check(&format!("{HEAD}shaping s1 = -dist(a, g)\nterm t = 2 * s1")).unwrap();
    let names: Vec<&str> = c
        .program
        .program()
        .terms
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    assert_eq!(names, ["s1", "t"]);
}

/// A potential that reads the end of a long chain of lets lowers each link
/// once, without recursing through the chain (the test thread's stack).
#[test]
fn a_potential_over_a_long_chain_of_lets_checks() {
    let n = 20_000;
    let mut src = format!("{HEAD}let l0 = a.x\n");
    for i in 1..n {
        src.push_str(&format!("let l{i} = l{} + 1\n", i - 1));
    }
    src.push_str(&format!("shaping s = l{}\n", n - 1));
    let c = check(&src).unwrap();
    let p = c.program.program();
    assert_eq!(p.terms.len(), 1);
    assert!(p.inputs.iter().any(|i| i.name == "prev.a"));
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn reward_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            reward_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "reward") {
            out.push(p);
        }
    }
}

/// On every valid program we ship, each declared term, let and `success`
/// is in the IR (once compaction has run).
#[test]
fn every_declaration_of_every_valid_program_reaches_the_ir() {
    let mut files = Vec::new();
    reward_files(&root().join("tests/ui/valid"), &mut files);
    reward_files(&root().join("rewards"), &mut files);
    assert!(files.len() > 20, "found only {} programs", files.len());
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let file = rewardc_syntax::parse(&text).unwrap();
        let c = check(&text).unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
        let p = c.program.program();
        for d in &file.decls {
            use rewardc_syntax::ast::DeclKind as D;
            let found = match &d.kind {
                D::Let { name, .. } => p.lets.iter().any(|l| l.name == name.name),
                D::Term { name, .. } | D::Shaping { name, .. } => {
                    p.terms.iter().any(|t| t.name == name.name)
                }
                D::Success { .. } => p.success.is_some(),
                D::Input { name, .. } => p.inputs.iter().any(|i| i.name == name.name),
                D::Param { name, .. } => p.params.iter().any(|i| i.name == name.name),
                D::State { name, .. } => p.states.iter().any(|s| s.name == name.name),
                D::Machine { name, .. } => {
                    p.machines.iter().any(|m| m.name == name.name)
                        && p.terms.iter().any(|t| t.name == name.name)
                }
            };
            assert!(
                found,
                "{}: `{}` is missing",
                path.display(),
                d.kind.keyword()
            );
        }
    }
}
