//! Validation of what persists across steps: states, the previous action,
//! the episode's sources and reward machines. One valid program, then each
//! invariant broken once, each with the reason `validate` gives.

use rewardc_ir::{
    validate, BinaryOp, Edge, EpisodeField, Input, Machine, Node, Op, Program, Source, Stage,
    State, Term, Type, UnaryOp, Value, IR_VERSION,
};

fn input(name: &str, ty: Type, source: Option<Source>) -> Input {
    Input {
        name: name.into(),
        ty,
        range: None,
        source,
        prev_of: None,
        init: None,
    }
}

fn node(ty: Type, op: Op) -> Node {
    Node { ty, op }
}

/// `reached` latches `d < 0.012`; the machine `task` goes from `reach` to
/// `done` then; `a0` is the previous action, `t` the step.
fn program() -> Program {
    let scalar = |x: f64| {
        node(
            Type::Scalar,
            Op::Const {
                value: Value::Scalar(x),
            },
        )
    };
    let mut a0 = input(
        "a0",
        Type::Vec(2),
        Some(Source::Action {
            start: 0,
            end: 2,
            prev: true,
        }),
    );
    a0.init = Some(12);
    Program {
        version: IR_VERSION,
        name: "memory".into(),
        inputs: vec![
            input("d", Type::Scalar, None),
            input("reached", Type::Bool, Some(Source::State)),
            input("task", Type::Scalar, Some(Source::State)),
            a0,
            input(
                "t",
                Type::Scalar,
                Some(Source::Episode {
                    field: EpisodeField::Step,
                }),
            ),
        ],
        params: vec![],
        lets: vec![],
        success: None,
        terms: vec![Term {
            name: "task".into(),
            value: 14,
            potential: None,
        }],
        nodes: vec![
            node(Type::Scalar, Op::Input { index: 0 }),
            node(Type::Bool, Op::Input { index: 1 }),
            node(Type::Scalar, Op::Input { index: 2 }),
            node(Type::Vec(2), Op::Input { index: 3 }),
            node(Type::Scalar, Op::Input { index: 4 }),
            node(
                Type::Bool,
                Op::Const {
                    value: Value::Bool(false),
                },
            ),
            scalar(0.012),
            node(
                Type::Bool,
                Op::Binary {
                    op: BinaryOp::Lt,
                    lhs: 0,
                    rhs: 6,
                },
            ),
            node(
                Type::Bool,
                Op::Binary {
                    op: BinaryOp::Or,
                    lhs: 1,
                    rhs: 7,
                },
            ),
            scalar(0.0),
            scalar(1.0),
            node(
                Type::Scalar,
                Op::Select {
                    cond: 7,
                    then: 10,
                    otherwise: 2,
                },
            ),
            node(
                Type::Vec(2),
                Op::Const {
                    value: Value::Vec(vec![0.0, 0.0]),
                },
            ),
            node(
                Type::Scalar,
                Op::Unary {
                    op: UnaryOp::Sum,
                    arg: 3,
                },
            ),
            node(
                Type::Scalar,
                Op::Binary {
                    op: BinaryOp::Add,
                    lhs: 13,
                    rhs: 4,
                },
            ),
        ],
        states: vec![
            State {
                name: "reached".into(),
                ty: Type::Bool,
                init: 5,
                next: 8,
                slot: 1,
            },
            State {
                name: "task".into(),
                ty: Type::Scalar,
                init: 9,
                next: 11,
                slot: 2,
            },
        ],
        machines: vec![Machine {
            name: "task".into(),
            state: 1,
            term: 0,
            stages: vec![
                Stage {
                    name: "reach".into(),
                    pays: None,
                },
                Stage {
                    name: "done".into(),
                    pays: Some(10),
                },
            ],
            edges: vec![Edge {
                from: 0,
                to: 1,
                guard: 7,
                pays: None,
            }],
        }],
    }
}

fn fails(change: impl FnOnce(&mut Program), reason: &str) {
    let mut p = program();
    change(&mut p);
    match validate(p) {
        Ok(_) => panic!("validated, but expected: {reason}"),
        Err(e) => assert!(e.contains(reason), "expected {reason:?}, got {e:?}"),
    }
}

#[test]
fn the_program_validates_and_its_updates_are_live() {
    let valid = validate(program()).expect("valid");
    let live = &valid.layout().live;
    // `next` of both states is computed per transition, though no term reads it.
    assert!(live[8] && live[11]);
    // The init nodes are not per transition.
    assert!(!live[5] && !live[12]);
}

#[test]
fn ir_written_before_states_reads_unchanged() {
    let mut p = program();
    p.states.clear();
    p.machines.clear();
    p.inputs.truncate(1);
    p.nodes.truncate(1);
    p.terms[0].value = 0;
    let json = p.to_json_pretty();
    assert!(!json.contains("states") && !json.contains("machines") && !json.contains("init"));
    let back = Program::from_json(&json).unwrap();
    assert_eq!(back, p);
    // The new pieces round-trip.
    let p = program();
    assert_eq!(Program::from_json(&p.to_json_pretty()).unwrap(), p);
}

#[test]
fn a_state_reads_the_input_of_its_name_type_and_source() {
    fails(
        |p| p.states[0].slot = 9,
        "reads input 9, which does not exist",
    );
    fails(|p| p.states[0].slot = 0, "which is not its old value");
    fails(|p| p.inputs[1].source = None, "which is not its old value");
    fails(
        |p| {
            p.inputs[2].name = "reached2".into();
            p.states[1].name = "reached2".into();
            p.states[1].slot = 1;
            p.states[1].ty = Type::Bool;
        },
        "which is not its old value",
    );
    fails(
        |p| {
            p.inputs
                .push(input("ghost", Type::Scalar, Some(Source::State)))
        },
        "input `ghost` reads a state, but no state is named `ghost`",
    );
}

#[test]
fn two_states_never_share_a_name() {
    fails(
        |p| {
            let copy = p.states[1].clone();
            p.states.push(State {
                name: "task".into(),
                ..copy
            });
        },
        "state `task` is declared twice",
    );
}

#[test]
fn a_states_init_is_a_constant_and_init_and_next_have_its_type() {
    fails(
        |p| p.states[0].init = 9,
        "the init of state `reached` is scalar, but the state is bool",
    );
    fails(
        |p| p.states[0].next = 11,
        "the next of state `reached` is scalar, but the state is bool",
    );
    fails(
        |p| p.states[0].init = 7,
        "the init of state `reached` depends on an input",
    );
    fails(
        |p| p.states[0].next = 99,
        "refers to node 99, which does not exist",
    );
}

#[test]
fn the_previous_actions_init_is_a_constant_of_its_type_on_prev_action_only() {
    fails(
        |p| p.inputs[3].init = Some(9),
        "the init of input `a0` is not a constant vec2",
    );
    fails(
        |p| p.inputs[3].init = Some(3),
        "the init of input `a0` is not a constant vec2",
    );
    fails(
        |p| {
            p.inputs[3].source = Some(Source::Action {
                start: 0,
                end: 2,
                prev: false,
            })
        },
        "has an initial value but does not read `prev.action`",
    );
}

#[test]
fn an_episode_source_has_the_type_of_its_field() {
    fails(
        |p| {
            p.inputs[4].source = Some(Source::Episode {
                field: EpisodeField::Truncated,
            })
        },
        "input `t` is scalar but `episode.truncated` is bool",
    );
}

#[test]
fn a_machine_has_distinct_stages_and_edges_between_them() {
    fails(
        |p| {
            p.machines[0].stages.clear();
            p.machines[0].edges.clear();
        },
        "machine `task` has no stage",
    );
    fails(
        |p| p.machines[0].stages[1].name = "reach".into(),
        "has two stages named `reach`",
    );
    fails(
        |p| p.machines[0].edges[0].to = 2,
        "joins stages 0 and 2, of 2",
    );
    fails(
        |p| p.machines[0].edges[0].guard = 0,
        "the guard of edge 0 of machine `task` is not bool",
    );
    fails(
        |p| p.machines[0].edges[0].pays = Some(7),
        "the reward of edge 0 of machine `task` is not scalar",
    );
    fails(
        |p| p.machines[0].stages[0].pays = Some(3),
        "the reward of stage `reach` is not scalar",
    );
    let extra = program().machines[0].clone();
    fails(
        move |p| p.machines.push(extra),
        "machine `task` is declared twice",
    );
}

#[test]
fn a_machine_keeps_its_stage_in_a_scalar_state_from_zero_and_pays_through_its_term() {
    fails(
        |p| p.machines[0].state = 5,
        "in state 5, which does not exist",
    );
    fails(
        |p| p.machines[0].state = 0,
        "which is not a scalar starting at 0",
    );
    fails(
        |p| p.states[1].init = 10,
        "which is not a scalar starting at 0",
    );
    fails(
        |p| p.terms[0].name = "other".into(),
        "which is not named `task`",
    );
    fails(|p| p.machines[0].term = 3, "pays through term 3");
}
