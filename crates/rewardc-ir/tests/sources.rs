//! Sources in the IR's JSON: the form written before pre-step sources
//! existed still loads, with the same meaning, and a `prev` source
//! round-trips and is validated.

use rewardc_ir::{validate, Program, Source};

/// A program reading `source` into a vec3 input `o`, and `copy` (if any)
/// as a previous-state copy of it.
fn program(source: &str, copy: bool) -> String {
    let copy = if copy {
        format!(r#", {{"name": "prev.o", "ty": "vec3", "source": {source}, "prev_of": 0}}"#)
    } else {
        String::new()
    };
    let nodes = if copy.is_empty() {
        r#"{"ty": "vec3", "kind": "input", "index": 0}, {"ty": "scalar", "kind": "unary", "op": "sum", "arg": 0}"#
    } else {
        r#"{"ty": "vec3", "kind": "input", "index": 1}, {"ty": "scalar", "kind": "unary", "op": "sum", "arg": 0}"#
    };
    format!(
        r#"{{"version": 1, "name": "r", "inputs": [{{"name": "o", "ty": "vec3", "source": {source}}}{copy}],
            "params": [], "lets": [], "success": null, "terms": [{{"name": "t", "value": 1}}],
            "nodes": [{nodes}]}}"#
    )
}

fn load(json: &str) -> Program {
    Program::from_json(json).unwrap_or_else(|e| panic!("{e}: {json}"))
}

#[test]
fn sources_written_before_prev_load_as_read_after_the_step() {
    let cases = [
        (r#"{"kind": "achieved_goal"}"#, Source::ACHIEVED_GOAL),
        (
            r#"{"kind": "observation", "start": 0, "end": 3}"#,
            Source::Observation {
                start: 0,
                end: 3,
                prev: false,
            },
        ),
    ];
    for (json, source) in cases {
        let p = load(&program(json, false));
        assert_eq!(p.inputs[0].source.as_ref(), Some(&source));
        // And they are written as before: no `prev` key.
        let text = serde_json::to_string(&source).expect("serializes");
        assert!(!text.contains("prev"), "{text}");
        validate(p).expect("valid");
    }
}

#[test]
fn a_prev_source_round_trips() {
    for (json, shown) in [
        (
            r#"{"kind": "achieved_goal", "prev": true}"#,
            "prev.achieved_goal",
        ),
        (
            r#"{"kind": "observation", "start": 1, "end": 4, "prev": true}"#,
            "prev.observation[1:4]",
        ),
    ] {
        let p = load(&program(json, false));
        let source = p.inputs[0].source.clone().expect("a source");
        assert!(source.is_prev());
        assert_eq!(source.to_string(), shown);
        let again: Source =
            serde_json::from_str(&serde_json::to_string(&source).expect("serializes"))
                .expect("loads");
        assert_eq!(again, source);
        validate(p).expect("valid");
    }
}

#[test]
fn a_previous_state_copy_of_a_prev_source_is_invalid() {
    // Its value would be the observation two steps back, which no host keeps.
    let json = r#"{"kind": "observation", "start": 0, "end": 3, "prev": true}"#;
    let err = validate(load(&program(json, true))).expect_err("invalid");
    assert!(err.to_string().contains("previous state"), "{err}");
    // The same copy of a source read after the step is fine.
    let json = r#"{"kind": "observation", "start": 0, "end": 3}"#;
    validate(load(&program(json, true))).expect("valid");
}

#[test]
fn mujoco_sources_round_trip() {
    use rewardc_ir::{MjAt, MjField};
    for (json, source, shown) in [
        (
            r#"{"kind": "mujoco", "field": "qpos", "name": "hinge"}"#,
            Source::Mujoco {
                field: MjField::Qpos,
                at: MjAt::Name {
                    name: "hinge".into(),
                },
            },
            "qpos.hinge",
        ),
        (
            r#"{"kind": "mujoco", "field": "site_xpos", "start": 0, "end": 3}"#,
            Source::Mujoco {
                field: MjField::SiteXpos,
                at: MjAt::Slice { start: 0, end: 3 },
            },
            "site_xpos[0:3]",
        ),
    ] {
        let p = load(&program(json, false));
        assert_eq!(p.inputs[0].source.as_ref(), Some(&source));
        assert_eq!(source.to_string(), shown);
        let text = serde_json::to_string(&source).expect("serializes");
        let back: Source = serde_json::from_str(&text).expect("loads");
        assert_eq!(back, source, "{text}");
    }
    for field in MjField::ALL {
        assert_eq!(MjField::from_name(field.name()), Some(field));
        let text = serde_json::to_string(&field).expect("serializes");
        assert_eq!(text, format!("\"{}\"", field.name()));
    }
}
