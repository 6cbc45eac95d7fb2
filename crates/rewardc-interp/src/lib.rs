//! The reference interpreter: evaluates a [`ValidProgram`] one transition
//! at a time, node by node, each node's lanes (one for a scalar or bool,
//! `N` for a `vecN`) in one flat buffer per row.
//!
//! It is deliberately simple: it is the oracle that the JIT must match bit
//! for bit. Each node is evaluated by [`rewardc_ir::eval::eval_node`], with
//! the semantics of [`rewardc_ir::ops`] (the compound operations run
//! through [`rewardc_ir::ops::OneLane`]); constant folding lives beside it
//! in the IR crate and is re-exported here.

pub use rewardc_ir::eval::{eval_constant, eval_constant_with, resolve_params};
use rewardc_ir::eval::{eval_node, lane_of, offsets};
use rewardc_ir::{Batch, BatchError, Column, ColumnMut, Evaluation, NodeId, Outputs, ValidProgram};

/// Evaluates every transition of `batch` into `out`, after checking that
/// `params`, `batch` and `out` fit the program.
pub fn evaluate_into(
    program: &ValidProgram,
    params: &[f64],
    batch: &Batch<'_>,
    out: &mut Outputs<'_>,
) -> Result<(), BatchError> {
    program.check_call(params, batch, out)?;
    let p = program.program();
    let layout = program.layout();
    let live = &layout.live;
    let (offsets, len) = offsets(&p.nodes);
    let mut vals = vec![0.0; len];
    let param = |index: usize, out: &mut [f64]| {
        let o = layout.param_offsets[index];
        out.copy_from_slice(&params[o..o + out.len()]);
    };
    let value = |id: NodeId, vals: &[f64]| vals[offsets[id as usize]];
    for row in 0..batch.n {
        let input = |i: usize, out: &mut [f64]| match batch.columns[i] {
            Column::Scalar(s) => out[0] = s[row],
            Column::Bool(s) => out[0] = lane_of(s[row] != 0),
            Column::Vec(w, s) => {
                let w = w as usize;
                out.copy_from_slice(&s[w * row..w * (row + 1)]);
            }
        };
        for (i, &needed) in live.iter().enumerate() {
            if needed {
                eval_node(&p.nodes, &offsets, i, &mut vals, &input, &param);
            }
        }
        // The total sums the terms in declaration order, starting from the first.
        let mut total = 0.0;
        for (k, term) in p.terms.iter().enumerate() {
            let v = value(term.value, &vals);
            out.terms[k][row] = v;
            total = if k == 0 { v } else { total + v };
        }
        out.total[row] = total;
        if let (Some(s), Some(buf)) = (p.success, out.success.as_deref_mut()) {
            buf[row] = u8::from(value(s, &vals) != 0.0);
        }
        // Each state's value after the step, in its input's layout.
        for (state, buf) in p.states.iter().zip(out.states.iter_mut()) {
            let at = offsets[state.next as usize];
            match buf {
                ColumnMut::Bool(b) => b[row] = u8::from(vals[at] != 0.0),
                ColumnMut::Lanes(l) => {
                    let w = state.ty.width();
                    l[w * row..w * (row + 1)].copy_from_slice(&vals[at..at + w]);
                }
            }
        }
    }
    Ok(())
}

/// Evaluates `batch` into freshly allocated buffers.
pub fn evaluate(
    program: &ValidProgram,
    params: &[f64],
    batch: &Batch<'_>,
) -> Result<Evaluation, BatchError> {
    let mut ev = Evaluation::zeros(program, batch.n);
    evaluate_into(program, params, batch, &mut ev.outputs())?;
    Ok(ev)
}
