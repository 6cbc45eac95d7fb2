//! The data a backend evaluates: borrowed input columns and output buffers.
//!
//! Layout (the same one numpy arrays have, so Python passes them without
//! copying): a scalar input is `[N]` f64, a bool input `[N]` bytes (non-zero
//! is true), a `vecK` input `[N, K]` f64 row-major, i.e. `K * N` values.
//! Outputs are `[N]` f64 for the total and each term, `[N]` bytes (0 or 1)
//! for success, and each state's value after the step in the layout of an
//! input of its type (a bool state's bytes 0 or 1).

use crate::{Type, ValidProgram};

#[derive(Debug, Clone, Copy)]
pub enum Column<'a> {
    Scalar(&'a [f64]),
    Bool(&'a [u8]),
    /// A vector column of the given width: `[N, width]` row-major.
    Vec(u16, &'a [f64]),
}

impl Column<'_> {
    pub fn ty(&self) -> Type {
        match self {
            Column::Scalar(_) => Type::Scalar,
            Column::Bool(_) => Type::Bool,
            Column::Vec(w, _) => Type::Vec(*w),
        }
    }

    /// The number of rows, given the layout above.
    pub fn rows(&self) -> usize {
        match self {
            Column::Scalar(s) => s.len(),
            Column::Bool(s) => s.len(),
            Column::Vec(w, s) => s.len() / (*w).max(1) as usize,
        }
    }

    fn lanes(&self) -> usize {
        match self {
            Column::Scalar(s) => s.len(),
            Column::Bool(s) => s.len(),
            Column::Vec(_, s) => s.len(),
        }
    }
}

/// An output buffer of a state: `[N]` or `[N, K]` f64, or `[N]` bytes for a bool.
#[derive(Debug)]
pub enum ColumnMut<'a> {
    Lanes(&'a mut [f64]),
    Bool(&'a mut [u8]),
}

impl<'a> ColumnMut<'a> {
    /// The same buffer, borrowed again for a shorter time.
    pub fn reborrow(&mut self) -> ColumnMut<'_> {
        match self {
            ColumnMut::Lanes(s) => ColumnMut::Lanes(s),
            ColumnMut::Bool(s) => ColumnMut::Bool(s),
        }
    }

    fn len(&self) -> usize {
        match self {
            ColumnMut::Lanes(s) => s.len(),
            ColumnMut::Bool(s) => s.len(),
        }
    }

    /// The first `rows` rows (of `width` lanes each), and the rest.
    fn split_rows(self, rows: usize, width: usize) -> (ColumnMut<'a>, ColumnMut<'a>) {
        match self {
            ColumnMut::Lanes(s) => {
                let (a, b) = s.split_at_mut(rows * width);
                (ColumnMut::Lanes(a), ColumnMut::Lanes(b))
            }
            ColumnMut::Bool(s) => {
                let (a, b) = s.split_at_mut(rows);
                (ColumnMut::Bool(a), ColumnMut::Bool(b))
            }
        }
    }
}

/// One column per program input, in declaration order, each of `n` rows.
#[derive(Debug, Clone)]
pub struct Batch<'a> {
    pub n: usize,
    pub columns: Vec<Column<'a>>,
}

impl<'a> Batch<'a> {
    /// The batch of `n` rows whose input `i` is `lanes[i]` (a scalar or a
    /// vector) or, for a bool input, `bools[i]`: each input's column of the
    /// type it declares, from buffers a host filled per input.
    pub fn of_inputs(
        inputs: &[crate::Input],
        n: usize,
        lanes: &'a [Vec<f64>],
        bools: &'a [Vec<u8>],
    ) -> Batch<'a> {
        let columns = inputs
            .iter()
            .enumerate()
            .map(|(i, input)| match input.ty {
                Type::Scalar => Column::Scalar(&lanes[i]),
                Type::Bool => Column::Bool(&bools[i]),
                Type::Vec(w) => Column::Vec(w, &lanes[i]),
            })
            .collect();
        Batch { n, columns }
    }

    /// Rows `start .. start + len` of every column.
    pub fn rows(&self, start: usize, len: usize) -> Batch<'a> {
        let columns = self
            .columns
            .iter()
            .map(|c| match *c {
                Column::Scalar(s) => Column::Scalar(&s[start..start + len]),
                Column::Bool(s) => Column::Bool(&s[start..start + len]),
                Column::Vec(w, s) => {
                    let lanes = usize::from(w);
                    Column::Vec(w, &s[start * lanes..(start + len) * lanes])
                }
            })
            .collect();
        Batch { n: len, columns }
    }
}

/// Output buffers, each of `n` rows.
#[derive(Debug)]
pub struct Outputs<'a> {
    pub total: &'a mut [f64],
    /// One buffer per term, in declaration order.
    pub terms: Vec<&'a mut [f64]>,
    /// Present exactly when the program declares success.
    pub success: Option<&'a mut [u8]>,
    /// Each state's value after the step, in declaration order.
    pub states: Vec<ColumnMut<'a>>,
}

impl<'a> Outputs<'a> {
    /// The first `len` rows of every buffer, and the rest. (A state
    /// buffer's lanes per row are its length over the total's.)
    pub fn split_at(self, len: usize) -> (Outputs<'a>, Outputs<'a>) {
        let rows = self.total.len().max(1);
        let (total, total_rest) = self.total.split_at_mut(len);
        let (terms, terms_rest) = self.terms.into_iter().map(|t| t.split_at_mut(len)).unzip();
        let (success, success_rest) = match self.success.map(|s| s.split_at_mut(len)) {
            Some((a, b)) => (Some(a), Some(b)),
            None => (None, None),
        };
        let (states, states_rest) = self
            .states
            .into_iter()
            .map(|s| {
                let width = (s.len() / rows).max(1);
                s.split_rows(len, width)
            })
            .unzip();
        (
            Outputs {
                total,
                terms,
                success,
                states,
            },
            Outputs {
                total: total_rest,
                terms: terms_rest,
                success: success_rest,
                states: states_rest,
            },
        )
    }
}

/// Why a batch or its outputs do not fit a program.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BatchError {
    InputCount {
        expected: usize,
        got: usize,
    },
    InputType {
        input: String,
        expected: Type,
        got: Type,
    },
    InputLength {
        input: String,
        expected: usize,
        got: usize,
    },
    OutputShape(String),
    ParamLength {
        expected: usize,
        got: usize,
    },
}

impl std::fmt::Display for BatchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BatchError::InputCount { expected, got } => {
                write!(f, "expected {expected} input columns, got {got}")
            }
            BatchError::InputType {
                input,
                expected,
                got,
            } => {
                write!(
                    f,
                    "input `{input}` is {expected}, but a {got} column was given"
                )
            }
            BatchError::InputLength {
                input,
                expected,
                got,
            } => {
                write!(f, "input `{input}` needs {expected} values, got {got}")
            }
            BatchError::OutputShape(what) => write!(f, "output buffers do not fit: {what}"),
            BatchError::ParamLength { expected, got } => {
                write!(f, "expected {expected} param values, got {got}")
            }
        }
    }
}

impl std::error::Error for BatchError {}

impl ValidProgram {
    /// Checks that `batch`, `params` and `out` fit this program exactly.
    /// Every backend calls this before touching any buffer.
    pub fn check_call(
        &self,
        params: &[f64],
        batch: &Batch<'_>,
        out: &Outputs<'_>,
    ) -> Result<(), BatchError> {
        let p = self.program();
        if params.len() != self.layout().param_len {
            return Err(BatchError::ParamLength {
                expected: self.layout().param_len,
                got: params.len(),
            });
        }
        if batch.columns.len() != p.inputs.len() {
            return Err(BatchError::InputCount {
                expected: p.inputs.len(),
                got: batch.columns.len(),
            });
        }
        let n = batch.n;
        for (input, col) in p.inputs.iter().zip(&batch.columns) {
            if col.ty() != input.ty {
                return Err(BatchError::InputType {
                    input: input.name.clone(),
                    expected: input.ty,
                    got: col.ty(),
                });
            }
            let expected = n
                .checked_mul(input.ty.width())
                .ok_or_else(|| BatchError::OutputShape("n overflows".into()))?;
            if col.lanes() != expected {
                return Err(BatchError::InputLength {
                    input: input.name.clone(),
                    expected,
                    got: col.lanes(),
                });
            }
        }
        if out.total.len() != n {
            return Err(BatchError::OutputShape(format!(
                "total has {} rows, expected {n}",
                out.total.len()
            )));
        }
        if out.terms.len() != p.terms.len() {
            return Err(BatchError::OutputShape(format!(
                "{} term buffers for {} terms",
                out.terms.len(),
                p.terms.len()
            )));
        }
        for (t, buf) in p.terms.iter().zip(&out.terms) {
            if buf.len() != n {
                return Err(BatchError::OutputShape(format!(
                    "term `{}` has {} rows, expected {n}",
                    t.name,
                    buf.len()
                )));
            }
        }
        if out.states.len() != p.states.len() {
            return Err(BatchError::OutputShape(format!(
                "{} state buffers for {} states",
                out.states.len(),
                p.states.len()
            )));
        }
        for (s, buf) in p.states.iter().zip(&out.states) {
            let fits = matches!(
                (s.ty, buf),
                (Type::Bool, ColumnMut::Bool(_))
                    | (Type::Scalar | Type::Vec(_), ColumnMut::Lanes(_))
            );
            if !fits || Some(buf.len()) != n.checked_mul(s.ty.width()) {
                return Err(BatchError::OutputShape(format!(
                    "state `{}` needs {} {}, got {} {}",
                    s.name,
                    n * s.ty.width(),
                    if s.ty == Type::Bool {
                        "bytes"
                    } else {
                        "f64 values"
                    },
                    buf.len(),
                    if matches!(buf, ColumnMut::Bool(_)) {
                        "bytes"
                    } else {
                        "f64 values"
                    },
                )));
            }
        }
        match (&p.success, &out.success) {
            (Some(_), Some(s)) if s.len() == n => Ok(()),
            (Some(_), Some(s)) => Err(BatchError::OutputShape(format!(
                "success has {} rows, expected {n}",
                s.len()
            ))),
            (Some(_), None) => Err(BatchError::OutputShape(
                "the program declares success but no buffer was given".into(),
            )),
            (None, Some(_)) => Err(BatchError::OutputShape(
                "the program declares no success".into(),
            )),
            (None, None) => Ok(()),
        }
    }
}

/// An owned state column: lanes (`[N]` or `[N, K]` f64) or bool bytes.
#[derive(Debug, Clone, PartialEq)]
pub enum StateColumn {
    Lanes(Vec<f64>),
    Bool(Vec<u8>),
}

impl StateColumn {
    /// Zeros for `n` rows of a state of type `ty`.
    pub fn zeros(ty: Type, n: usize) -> StateColumn {
        match ty {
            Type::Bool => StateColumn::Bool(vec![0; n]),
            _ => StateColumn::Lanes(vec![0.0; n * ty.width()]),
        }
    }

    pub fn as_mut(&mut self) -> ColumnMut<'_> {
        match self {
            StateColumn::Lanes(v) => ColumnMut::Lanes(v),
            StateColumn::Bool(v) => ColumnMut::Bool(v),
        }
    }

    /// The column as an input column of type `ty` (the next step's old value).
    pub fn as_column(&self, ty: Type) -> Column<'_> {
        match (self, ty) {
            (StateColumn::Bool(v), _) => Column::Bool(v),
            (StateColumn::Lanes(v), Type::Vec(w)) => Column::Vec(w, v),
            (StateColumn::Lanes(v), _) => Column::Scalar(v),
        }
    }
}

/// Owned results of evaluating `n` transitions.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub total: Vec<f64>,
    pub terms: Vec<Vec<f64>>,
    pub success: Option<Vec<u8>>,
    /// Each state's value after the step.
    pub states: Vec<StateColumn>,
}

impl Evaluation {
    /// Zeroed buffers shaped for `program` and `n` rows.
    pub fn zeros(program: &ValidProgram, n: usize) -> Evaluation {
        let p = program.program();
        Evaluation {
            total: vec![0.0; n],
            terms: vec![vec![0.0; n]; p.terms.len()],
            success: p.success.map(|_| vec![0; n]),
            states: p
                .states
                .iter()
                .map(|s| StateColumn::zeros(s.ty, n))
                .collect(),
        }
    }

    pub fn outputs(&mut self) -> Outputs<'_> {
        Outputs {
            total: &mut self.total,
            terms: self.terms.iter_mut().map(|t| t.as_mut_slice()).collect(),
            success: self.success.as_deref_mut(),
            states: self.states.iter_mut().map(StateColumn::as_mut).collect(),
        }
    }

    /// Bitwise equality of every lane, NaN equal to NaN of any payload.
    pub fn bit_eq(&self, other: &Evaluation) -> bool {
        fn same(a: &[f64], b: &[f64]) -> bool {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
        }
        same(&self.total, &other.total)
            && self.terms.len() == other.terms.len()
            && self.terms.iter().zip(&other.terms).all(|(a, b)| same(a, b))
            && self.success == other.success
            && self.states.len() == other.states.len()
            && self
                .states
                .iter()
                .zip(&other.states)
                .all(|(a, b)| match (a, b) {
                    (StateColumn::Lanes(a), StateColumn::Lanes(b)) => same(a, b),
                    (a, b) => a == b,
                })
    }
}
