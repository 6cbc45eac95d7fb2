//! What each IR node depends on: which inputs, which params, and whether it
//! reads `success`. Computed front to back, like the analysis.

use rewardc_ir::{NodeId, Op, Program};
use std::collections::BTreeSet;

#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NodeDeps {
    /// Indices of the inputs the node reads.
    pub inputs: BTreeSet<u32>,
    /// Indices of the params the node reads (not those its params are defined from).
    pub params: BTreeSet<u32>,
    /// Whether the node is, or reads, the `success` node.
    pub success: bool,
}

/// Dependencies of every node of a program.
#[derive(Debug, Clone)]
pub struct Deps {
    pub nodes: Vec<NodeDeps>,
}

impl Deps {
    pub fn of(program: &Program) -> Deps {
        let mut nodes: Vec<NodeDeps> = Vec::with_capacity(program.nodes.len());
        for (i, node) in program.nodes.iter().enumerate() {
            let mut d = NodeDeps::default();
            match node.op {
                Op::Input { index } => {
                    d.inputs.insert(index);
                }
                Op::Param { index } => {
                    d.params.insert(index);
                }
                _ => {
                    for o in node.op.operands() {
                        let od = &nodes[o as usize];
                        d.inputs.extend(od.inputs.iter().copied());
                        d.params.extend(od.params.iter().copied());
                        d.success |= od.success;
                    }
                }
            }
            d.success |= program.success == Some(i as NodeId);
            nodes.push(d);
        }
        Deps { nodes }
    }

    pub fn node(&self, id: NodeId) -> &NodeDeps {
        &self.nodes[id as usize]
    }

    /// Whether the node reads no input (it is a constant, given the params).
    pub fn is_constant(&self, id: NodeId) -> bool {
        self.nodes[id as usize].inputs.is_empty()
    }
}
