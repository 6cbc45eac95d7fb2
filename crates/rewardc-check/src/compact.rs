//! Drops nodes that no declaration needs (e.g. the bounds of ranges, once
//! evaluated) and renumbers the rest, keeping topological order.

use crate::SourceMap;
use rewardc_ir::{NodeId, Op, Program};

pub fn compact(mut program: Program, mut map: SourceMap) -> (Program, SourceMap) {
    let n = program.nodes.len();
    let mut keep = vec![false; n];
    let roots = program
        .params
        .iter()
        .map(|p| p.value)
        .chain(program.lets.iter().map(|l| l.value))
        .chain(program.terms.iter().map(|t| t.value))
        .chain(program.terms.iter().filter_map(|t| t.potential))
        .chain(program.success)
        .chain(program.states.iter().flat_map(|s| [s.init, s.next]))
        .chain(program.inputs.iter().filter_map(|i| i.init))
        .chain(program.machines.iter().flat_map(|m| {
            let stages = m.stages.iter().filter_map(|s| s.pays);
            let edges = m
                .edges
                .iter()
                .flat_map(|e| std::iter::once(e.guard).chain(e.pays));
            stages.chain(edges).collect::<Vec<_>>()
        }));
    let mut stack: Vec<NodeId> = roots.collect();
    // Param and input nodes stay even when unused, so lints can see them.
    for (i, node) in program.nodes.iter().enumerate() {
        if matches!(node.op, Op::Input { .. } | Op::Param { .. }) {
            stack.push(i as NodeId);
        }
    }
    while let Some(id) = stack.pop() {
        if !std::mem::replace(&mut keep[id as usize], true) {
            stack.extend(program.nodes[id as usize].op.operands());
        }
    }
    let mut new_id = vec![u32::MAX; n];
    let mut nodes = Vec::new();
    let mut spans = Vec::new();
    for (i, node) in program.nodes.into_iter().enumerate() {
        if !keep[i] {
            continue;
        }
        new_id[i] = nodes.len() as NodeId;
        let mut node = node;
        remap(&mut node.op, &new_id);
        nodes.push(node);
        spans.push(map.nodes[i]);
    }
    program.nodes = nodes;
    map.nodes = spans;
    let r = |id: &mut NodeId| *id = new_id[*id as usize];
    program.params.iter_mut().for_each(|p| r(&mut p.value));
    program.lets.iter_mut().for_each(|l| r(&mut l.value));
    program.terms.iter_mut().for_each(|t| {
        r(&mut t.value);
        if let Some(p) = t.potential.as_mut() {
            r(p);
        }
    });
    if let Some(s) = program.success.as_mut() {
        r(s);
    }
    for s in &mut program.states {
        r(&mut s.init);
        r(&mut s.next);
    }
    program
        .inputs
        .iter_mut()
        .filter_map(|i| i.init.as_mut())
        .for_each(r);
    for m in &mut program.machines {
        m.stages
            .iter_mut()
            .filter_map(|s| s.pays.as_mut())
            .for_each(r);
        for e in &mut m.edges {
            r(&mut e.guard);
            if let Some(p) = e.pays.as_mut() {
                r(p);
            }
        }
    }
    (program, map)
}

fn remap(op: &mut Op, new_id: &[u32]) {
    for id in op.operands_mut() {
        *id = new_id[*id as usize];
    }
}
