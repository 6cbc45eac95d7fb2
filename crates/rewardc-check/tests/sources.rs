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

fn source_of(src: &str) -> rewardc_ir::Source {
    let source = SourceFile::new("test.reward", src);
    let file = rewardc_syntax::parse(src).expect("parses");
    let checked = rewardc_check::check(&file, &source)
        .unwrap_or_else(|ds| panic!("{src}: {}", render_human(&ds[0], &source)));
    checked.program.program().inputs[0]
        .source
        .clone()
        .expect("a source")
}

#[test]
fn mujoco_sources_by_name_and_by_slice() {
    for (from, ty, shown) in [
        ("qpos.hinge", "scalar", "qpos.hinge"),
        ("qvel[0:2]", "vec2", "qvel[0:2]"),
        ("sensor.torso_velocity", "vec3", "sensor.torso_velocity"),
        ("xmat.pole", "vec9", "xmat.pole"),
        ("xquat.torso", "vec4", "xquat.torso"),
        ("site_xpos.grip", "vec3", "site_xpos.grip"),
        ("ctrl.motor", "scalar", "ctrl.motor"),
        ("ctrl[0:1]", "vec1", "ctrl[0:1]"),
    ] {
        let src = format!("reward r\ninput x: {ty} from {from}\nterm t = 1\n");
        let s = source_of(&src);
        assert_eq!(s.to_string(), shown);
    }
}

#[test]
fn a_mujoco_element_of_fixed_width_is_checked_against_the_type() {
    let ds = errors("reward r\ninput p: scalar from xpos.torso\nterm t = p\n");
    assert_eq!(ds[0].code, Code::SourceWidth, "{ds:?}");
    assert!(ds[0].message.contains("vec3"), "{}", ds[0].message);
    let ds = errors("reward r\ninput p: vec3 from xmat.torso\nterm t = p.x\n");
    assert_eq!(ds[0].code, Code::SourceWidth, "{ds:?}");
}

#[test]
fn mujoco_sources_in_the_wrong_shape() {
    for from in [
        "xpos[0:3]",
        "qpos",
        "prev.qpos.hinge",
        "sensor[2:1]",
        "qvel[0:1]",
    ] {
        let ds = errors(&format!(
            "reward r\ninput p: vec2 from {from}\nterm t = p.x\n"
        ));
        assert!(
            matches!(
                ds[0].code,
                Code::InvalidSource | Code::SourceWidth | Code::InvalidPrevSource
            ),
            "{from}: {ds:?}"
        );
    }
    let ds = errors("reward r\ninput p: vec3 from xpso.torso\nterm t = p.x\n");
    assert_eq!(ds[0].help.as_deref(), Some("did you mean `xpos`?"));
}
