//! What the lints know of each reward machine: where its stages and edges
//! are written, which edges the interval analysis allows to be taken, and
//! which stages a run of them reaches from the first.
//!
//! An edge can be taken when its guard can be true within the declared
//! ranges and no earlier edge out of the same stage has a guard that is
//! always true (the first edge in file order whose guard holds is taken,
//! so such an edge shadows every later one). A machine stays in a stage on
//! a step where no guard out of it holds.

use crate::analysis::Ranges;
use crate::interval::BoolSet;
use rewardc_diagnostics::Span;
use rewardc_ir::{Machine, NodeId, Program};
use rewardc_syntax::ast;

/// Which edges of a machine can be taken and which stages a run reaches,
/// given what each guard can be.
#[derive(Debug, Clone, PartialEq)]
pub struct Runs {
    /// Per edge: its guard can be true, and no earlier edge out of the
    /// same stage has a guard that is always true.
    pub takeable: Vec<bool>,
    /// Per edge: its guard is always true.
    pub always: Vec<bool>,
    /// Per stage: a run of takeable edges from the first reaches it.
    pub reachable: Vec<bool>,
}

impl Runs {
    pub fn of(machine: &Machine, guard: impl Fn(NodeId) -> BoolSet) -> Runs {
        let mut takeable = vec![false; machine.edges.len()];
        let mut always = vec![false; machine.edges.len()];
        let mut shadowed = vec![false; machine.stages.len()];
        for (j, e) in machine.edges.iter().enumerate() {
            let g = guard(e.guard);
            always[j] = !g.can_be_false && g.can_be_true;
            let from = e.from as usize;
            if from >= shadowed.len() {
                continue;
            }
            takeable[j] = g.can_be_true && !shadowed[from];
            shadowed[from] |= always[j];
        }
        let mut reachable = vec![false; machine.stages.len()];
        let mut stack = vec![0usize];
        while let Some(s) = stack.pop() {
            if s >= reachable.len() || std::mem::replace(&mut reachable[s], true) {
                continue;
            }
            for (j, e) in machine.edges.iter().enumerate() {
                if takeable[j] && e.from as usize == s {
                    stack.push(e.to as usize);
                }
            }
        }
        Runs {
            takeable,
            always,
            reachable,
        }
    }
}

/// Where a stage is written.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageSite {
    /// The stage's name in `stage NAME`.
    pub name: Span,
    /// Its `pays` expression.
    pub pays: Option<Span>,
}

/// Where an edge is written.
#[derive(Debug, Clone, Copy, Default)]
pub struct EdgeSite {
    /// `FROM -> TO`.
    pub ends: Span,
    pub guard: Span,
    pub pays: Option<Span>,
}

/// One machine of the program, with its sites and what the analysis says.
#[derive(Debug, Clone)]
pub struct MachineFacts<'a> {
    pub machine: &'a Machine,
    /// The machine's name in `machine NAME`.
    pub name_span: Span,
    pub stages: Vec<StageSite>,
    pub edges: Vec<EdgeSite>,
    /// The input that holds the stage's index before the step.
    pub stage_input: u32,
    /// The node of the stage's index after the step.
    pub next_stage: NodeId,
    /// Per edge: whether it can be taken.
    pub takeable: Vec<bool>,
    /// Per edge: whether its guard is always true.
    pub always: Vec<bool>,
    /// Per stage: whether a run of takeable edges from the first reaches it.
    pub reachable: Vec<bool>,
}

impl<'a> MachineFacts<'a> {
    /// The facts of every machine of `program`.
    pub fn of(program: &'a Program, file: &ast::File, ranges: &Ranges) -> Vec<MachineFacts<'a>> {
        program
            .machines
            .iter()
            .filter_map(|m| MachineFacts::one(program, file, ranges, m))
            .collect()
    }

    fn one(
        program: &'a Program,
        file: &ast::File,
        ranges: &Ranges,
        machine: &'a Machine,
    ) -> Option<MachineFacts<'a>> {
        let state = program.states.get(machine.state as usize)?;
        let (name_span, stages, edges) = sites(file, &machine.name)?;
        if stages.len() != machine.stages.len() || edges.len() != machine.edges.len() {
            return None;
        }
        let runs = Runs::of(machine, |g| ranges.node(g).bool_set());
        let Runs {
            takeable,
            always,
            reachable,
        } = runs;
        Some(MachineFacts {
            machine,
            name_span,
            stages,
            edges,
            stage_input: state.slot,
            next_stage: state.next,
            takeable,
            always,
            reachable,
        })
    }

    pub fn stage_name(&self, k: usize) -> &str {
        &self.machine.stages[k].name
    }

    /// `reach -> grasp`.
    pub fn edge_text(&self, j: usize) -> String {
        let e = &self.machine.edges[j];
        format!(
            "{} -> {}",
            self.stage_name(e.from as usize),
            self.stage_name(e.to as usize)
        )
    }

    /// The edges out of stage `k`, in file order.
    pub fn edges_from(&self, k: usize) -> Vec<usize> {
        (0..self.machine.edges.len())
            .filter(|&j| self.machine.edges[j].from as usize == k)
            .collect()
    }

    /// Whether no takeable edge leaves stage `k`: once in it, the machine
    /// stays in it for the rest of the episode.
    pub fn is_sink(&self, k: usize) -> bool {
        self.edges_from(k).into_iter().all(|j| !self.takeable[j])
    }
}

/// The spans of machine `name`'s declaration: its name, its stages and
/// its edges, in the order the IR keeps them (file order).
fn sites(file: &ast::File, name: &str) -> Option<(Span, Vec<StageSite>, Vec<EdgeSite>)> {
    file.decls.iter().find_map(|d| match &d.kind {
        ast::DeclKind::Machine { name: n, items, .. } if n.name == name => {
            let mut stages = Vec::new();
            let mut edges = Vec::new();
            for item in items {
                match item {
                    ast::MachineItem::Stage { name, pays, .. } => stages.push(StageSite {
                        name: name.span,
                        pays: pays.as_ref().map(|p| p.span),
                    }),
                    ast::MachineItem::Edge {
                        from,
                        to,
                        guard,
                        pays,
                    } => edges.push(EdgeSite {
                        ends: from.span.to(to.span),
                        guard: guard.span,
                        pays: pays.as_ref().map(|p| p.span),
                    }),
                }
            }
            Some((n.span, stages, edges))
        }
        _ => None,
    })
}

/// Whether a declaration other than machine `machine`'s reads its stage
/// `stage` by name (`M.S` or `next.M.S`).
pub fn stage_read_by_name(file: &ast::File, machine: &str, stage: &str) -> bool {
    file.decls.iter().any(|d| {
        if matches!(&d.kind, ast::DeclKind::Machine { name, .. } if name.name == machine) {
            return false;
        }
        d.kind.exprs().into_iter().any(|e| {
            let mut found = false;
            e.walk(&mut |e| match &e.kind {
                ast::ExprKind::Member { base, member } => {
                    found |= base.name == machine && member.name == stage;
                }
                ast::ExprKind::Next {
                    name,
                    member: Some(member),
                } => found |= name.name == machine && member.name == stage,
                _ => {}
            });
            found
        })
    })
}
