//! Which states depend on the desired goal: what hindsight relabeling
//! must recompute along a stored episode when it replaces the goal.
//!
//! A state depends on the goal when its `next` reads, through any chain of
//! lets, machine guards, `next.X` and other states, an input `from
//! desired_goal`, or the value before the step of a state that depends on
//! the goal. `achieved_goal` and `prev.achieved_goal` are what the agent
//! did, not what it was asked: relabeling leaves them as stored. A state's
//! `init` reads only constants and params, so it never depends on the goal.
//!
//! Computed on the IR alone (no source map), so a reward rebuilt from its
//! IR answers the same.

use crate::deps::Deps;
use rewardc_ir::{Program, Source};

/// Why a state depends on the goal: the first reason found, a direct read
/// before a read through another state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalPath {
    /// Its `next` reads `program.inputs[index]`, an input `from desired_goal`.
    Reads { input: u32 },
    /// Its `next` reads `program.states[state]` (before or after the step),
    /// which depends on the goal.
    Through { state: u32 },
}

/// A state whose value depends on the desired goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalDependence {
    /// Its index in `program.states`.
    pub state: u32,
    pub path: GoalPath,
}

/// Whether input `index` carries the desired goal (itself, or the copy of
/// it a `shaping` potential reads).
fn is_goal(program: &Program, index: u32) -> bool {
    let input = &program.inputs[index as usize];
    let own = input.prev_of.unwrap_or(index);
    program.inputs[own as usize].source == Some(Source::DesiredGoal)
}

/// The states of `program` that depend on the desired goal, in declaration
/// order, each with why.
pub fn goal_dependent_states(program: &Program) -> Vec<GoalDependence> {
    goal_dependent_states_with(program, &Deps::of(program))
}

pub(crate) fn goal_dependent_states_with(program: &Program, deps: &Deps) -> Vec<GoalDependence> {
    let mut path: Vec<Option<GoalPath>> = program
        .states
        .iter()
        .map(|s| {
            deps.node(s.next)
                .inputs
                .iter()
                .copied()
                .find(|&i| is_goal(program, i))
                .map(|input| GoalPath::Reads { input })
        })
        .collect();
    // The state whose old value each input holds, if any.
    let slot_of = |input: u32| program.states.iter().position(|s| s.slot == input);
    // A fixpoint: each round adds at least one state or stops, so it ends
    // within as many rounds as there are states.
    loop {
        let mut changed = false;
        for (k, s) in program.states.iter().enumerate() {
            if path[k].is_some() {
                continue;
            }
            let through = deps
                .node(s.next)
                .inputs
                .iter()
                .find_map(|&i| slot_of(i).filter(|&j| path[j].is_some() && j != k));
            if let Some(j) = through {
                path[k] = Some(GoalPath::Through { state: j as u32 });
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    path.into_iter()
        .enumerate()
        .filter_map(|(k, p)| {
            p.map(|path| GoalDependence {
                state: k as u32,
                path,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rewardc_diagnostics::SourceFile;

    fn program(src: &str) -> Program {
        let source = SourceFile::new("test.reward", src);
        let file = rewardc_syntax::parse(src).expect("parses");
        let checked = rewardc_check::check(&file, &source).expect("checks");
        checked.program.program().clone()
    }

    /// The names of the goal-dependent states.
    fn dependent(src: &str) -> Vec<String> {
        let p = program(src);
        goal_dependent_states(&p)
            .iter()
            .map(|d| p.states[d.state as usize].name.clone())
            .collect()
    }

    const HEAD: &str = "reward r\n\
        input grip: vec3 from observation[0:3]\n\
        input object: vec3 from achieved_goal\n\
        input before: vec3 from prev.achieved_goal\n\
        input goal: vec3 from desired_goal\n";

    fn with(body: &str) -> String {
        format!("{HEAD}{body}")
    }

    #[test]
    fn a_latch_on_the_goal_depends_on_it_and_one_on_the_gripper_does_not() {
        let src = with(
            "state placed: bool init false next placed or dist(object, goal) < 0.05\n\
             state reached: bool init false next reached or dist(grip, object) < 0.02\n\
             term t = if next.placed and next.reached then 1 else 0\n",
        );
        assert_eq!(dependent(&src), ["placed"]);
        let p = program(&src);
        let goal = p.input_index("goal").unwrap() as u32;
        assert_eq!(
            goal_dependent_states(&p)[0].path,
            GoalPath::Reads { input: goal }
        );
    }

    #[test]
    fn the_achieved_goal_before_and_after_the_step_is_not_the_goal() {
        let src = with(
            "state moved: scalar init 0 next moved + dist(before, object)\n\
             term t = next.moved + dist(object, goal)\n",
        );
        assert!(dependent(&src).is_empty());
    }

    #[test]
    fn a_let_carries_the_goal_into_a_counter() {
        let src = with(
            "let near = dist(object, goal) < 0.05\n\
             state count: scalar init 0 next if near then count + 1 else count\n\
             term t = count\n",
        );
        assert_eq!(dependent(&src), ["count"]);
    }

    #[test]
    fn reading_a_goal_dependent_state_before_the_step_passes_the_dependence_on() {
        let src = with(
            "state best: scalar init 0 next max(best, -dist(object, goal))\n\
             state last: scalar init 0 next best\n\
             state steps: scalar init 0 next steps + 1\n\
             term t = next.best - last + steps\n",
        );
        assert_eq!(dependent(&src), ["best", "last"]);
        let p = program(&src);
        let best = p.state_index("best").unwrap() as u32;
        assert_eq!(
            goal_dependent_states(&p)[1].path,
            GoalPath::Through { state: best }
        );
    }

    #[test]
    fn reading_a_goal_dependent_state_after_the_step_passes_the_dependence_on() {
        let src = with(
            "state close: bool init false next dist(object, goal) < 0.1\n\
             state held: scalar init 0 next if next.close then held + 1 else 0\n\
             term t = held\n",
        );
        assert_eq!(dependent(&src), ["close", "held"]);
    }

    #[test]
    fn a_machine_whose_guard_reads_the_goal_depends_on_it() {
        let src = with(
            "machine task {\n\
                 stage reach\n\
                 stage carry\n\
                 stage done\n\
                 reach -> carry when dist(grip, object) < 0.02\n\
                 carry -> done when dist(object, goal) < 0.05 pays 1\n\
             }\n\
             machine grip_only {\n\
                 stage open\n\
                 stage closed\n\
                 open -> closed when grip.z > 0.5\n\
             }\n\
             state stage_count: scalar init 0 next if next.task.done then stage_count + 1 else stage_count\n\
             term t = if grip_only.closed then 1 else 0\n",
        );
        assert_eq!(dependent(&src), ["task", "stage_count"]);
    }

    #[test]
    fn a_reward_without_state_or_goal_has_none() {
        assert!(dependent("reward r\ninput d: scalar\nterm t = d\n").is_empty());
        let src = "reward r\ninput d: scalar\nstate c: scalar init 0 next c + d\nterm t = c\n";
        assert!(dependent(src).is_empty());
    }
}
