//! Reading a batch's inputs: each one's array of the kernel's element type
//! ([`Typed`]), its layout checked against the input's type and the row
//! count, then borrowed or copied for the kernel ([`Held`]), or, for a batch
//! that runs without the GIL, copied into this thread's [`Scratch`].

use crate::errors::value_error;
use numpy::{Element, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use rewardc::ir::{Column, Type};
use std::cell::Cell;
use std::ops::Range;

/// Batches of at least this many rows evaluated by the interpreter into a
/// fresh result run without the GIL, so that other Python threads run
/// meanwhile; smaller ones, every batch of the JIT and every call into a
/// caller's result keep it, and then no Python code runs between reading
/// the inputs' layout and the kernel's last read (see [`releases_gil`]).
///
/// Without the GIL the kernel reads private copies of the inputs, because
/// any other thread may then resize, refill or free the caller's arrays
/// (`ndarray.resize(refcheck=False)`, `ndarray.__setstate__`) however many
/// references this call holds. A numpy borrow held across that window is no
/// guard either: its release looks the array up by a data pointer that may
/// have changed, and panics.
pub const RELEASE_GIL_ROWS: usize = 1 << 15;

/// Whether a batch of `n` rows into a fresh result is copied so that the
/// kernel can run without the GIL, or read in place with the GIL held.
///
/// The copy is another pass over every input byte, written as well as read.
/// The JIT's kernel runs at the memory floor (docs/performance.md), so the
/// copy about doubles its call at every size, more than numba's whole call
/// at N = 10^6 (18.2 against 9.2 ms): the caller pays that for other
/// threads' sake, and numba's `@njit`, numpy's small operations and this
/// call below the threshold all keep the GIL too. So the JIT reads in place
/// and holds the GIL for as long as its kernel runs (about 5 ns a row; a
/// batch of 10^6 rows holds it about as long as CPython's 5 ms switch
/// interval, and a batch of at least `rewardc::PARALLEL_MIN_ROWS` rows is
/// split across the cores meanwhile). The interpreter's kernel takes 30 or
/// more times as long as the copy, which then adds a few percent and frees
/// other threads for the whole kernel: it copies from [`RELEASE_GIL_ROWS`].
pub(super) fn releases_gil(backend: rewardc::Backend, n: usize) -> bool {
    match backend {
        rewardc::Backend::Interp => n >= RELEASE_GIL_ROWS,
        rewardc::Backend::Jit => false,
    }
}

/// An array of the kernel's element type for an input (its layout not yet checked).
pub(super) enum Typed<'py> {
    F64(Bound<'py, PyArrayDyn<f64>>),
    U8(Bound<'py, PyArrayDyn<u8>>),
}

/// The caller's arrays, borrowed until the kernel returns (the GIL held
/// throughout), or, when small, copied.
pub(super) enum Held<'py> {
    F64(PyReadonlyArrayDyn<'py, f64>),
    U8(PyReadonlyArrayDyn<'py, u8>),
    CopiedF64(Vec<f64>),
    CopiedU8(Vec<u8>),
}

/// Inputs of at most this many bytes are copied rather than borrowed when
/// the result is a fresh one: a numpy borrow registers the array in a table
/// shared by every extension and takes it out again, about 1,100
/// instructions an input (callgrind, docs/performance.md), more than a copy
/// of this many bytes costs. A result the caller passed is written with
/// every input borrowed: the copies would allocate, and the borrows are
/// what refuses an input that is a view of that result.
const COPY_INPUT_BYTES: usize = 2048;

impl<'py> Held<'py> {
    /// Reads `t` as the column of `input` with `n` rows, checking its layout
    /// again; a small one is copied if `copy_small`.
    pub(super) fn read(
        input: &rewardc::ir::Input,
        t: &Typed<'py>,
        n: usize,
        copy_small: bool,
    ) -> PyResult<Held<'py>> {
        let copy_error =
            |e: numpy::AsSliceError| value_error(format!("input `{}`: {e}", input.name));
        Ok(match t {
            Typed::F64(a) if copy_small && a.len() * 8 <= COPY_INPUT_BYTES => {
                check_layout(input, a, n)?;
                Held::CopiedF64(a.to_vec().map_err(copy_error)?)
            }
            Typed::U8(a) if copy_small && a.len() <= COPY_INPUT_BYTES => {
                check_layout(input, a, n)?;
                Held::CopiedU8(a.to_vec().map_err(copy_error)?)
            }
            Typed::F64(a) => Held::F64(borrow(input, a, n)?),
            Typed::U8(a) => Held::U8(borrow(input, a, n)?),
        })
    }

    pub(super) fn column(&self, ty: Type) -> Result<Column<'_>, numpy::AsSliceError> {
        Ok(match (self, ty) {
            (Held::F64(a), Type::Vec(w)) => Column::Vec(w, a.as_slice()?),
            (Held::F64(a), _) => Column::Scalar(a.as_slice()?),
            (Held::U8(a), _) => Column::Bool(a.as_slice()?),
            (Held::CopiedF64(v), Type::Vec(w)) => Column::Vec(w, v),
            (Held::CopiedF64(v), _) => Column::Scalar(v),
            (Held::CopiedU8(v), _) => Column::Bool(v),
        })
    }
}

/// `obj` as an array of the element type of `input`: float64 for a scalar
/// or a vector, uint8 for a bool (native byte order; numpy's dtype check).
pub(super) fn typed<'py>(
    input: &rewardc::ir::Input,
    obj: &Bound<'py, PyAny>,
) -> PyResult<Typed<'py>> {
    let name = &input.name;
    match input.ty {
        Type::Bool => obj
            .cast::<PyArrayDyn<u8>>()
            .map(|a| Typed::U8(a.clone()))
            .map_err(|_| {
                value_error(format!(
                    "input `{name}` (bool) must be given as a uint8 numpy array"
                ))
            }),
        _ => obj
            .cast::<PyArrayDyn<f64>>()
            .map(|a| Typed::F64(a.clone()))
            .map_err(|_| {
                value_error(format!(
                    "input `{name}` ({}) must be given as a float64 numpy array",
                    input.ty
                ))
            }),
    }
}

/// The shape of the column of `input` with `n` rows: `[n, N]` for a `vecN`, else `[n]`.
/// (An array, not a `Vec`: it is made for every input of every call.)
fn shape_of(input: &rewardc::ir::Input, n: usize) -> Shape {
    match input.ty {
        Type::Vec(w) => Shape([n, w as usize], 2),
        _ => Shape([n, 0], 1),
    }
}

/// A column's shape: `[n]` or `[n, K]`.
struct Shape([usize; 2], usize);

impl std::ops::Deref for Shape {
    type Target = [usize];

    fn deref(&self) -> &[usize] {
        &self.0[..self.1]
    }
}

/// Checks that `a` fits as the column of `input` with `n` rows: its shape, C-contiguous, aligned.
fn check_layout<T: Element>(
    input: &rewardc::ir::Input,
    a: &Bound<'_, PyArrayDyn<T>>,
    n: usize,
) -> PyResult<()> {
    let name = &input.name;
    let want = shape_of(input, n);
    // One row may come without its row axis: `(K,)` for a vecK, `()` for a scalar.
    if a.shape() != &*want && !(n == 1 && a.shape() == &want[1..]) {
        return Err(value_error(format!(
            "input `{name}` ({}) must have shape {:?}, got {:?}",
            input.ty,
            &*want,
            a.shape()
        )));
    }
    // Checked apart: `as_slice` also takes Fortran order, which would read a vec3 column by column.
    if !a.is_c_contiguous() {
        return Err(value_error(format!("input `{name}` must be C-contiguous")));
    }
    if !a.is_aligned() {
        return Err(value_error(format!(
            "input `{name}` must be aligned to its element size"
        )));
    }
    Ok(())
}

impl Typed<'_> {
    pub(super) fn check_layout(&self, input: &rewardc::ir::Input, n: usize) -> PyResult<()> {
        match self {
            Typed::F64(a) => check_layout(input, a, n),
            Typed::U8(a) => check_layout(input, a, n),
        }
    }
}

/// Borrows `a` as the column of `input` with `n` rows, checking its layout again.
fn borrow<'py, T: Element>(
    input: &rewardc::ir::Input,
    a: &Bound<'py, PyArrayDyn<T>>,
    n: usize,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    check_layout(input, a, n)?;
    a.try_readonly()
        .map_err(|e| value_error(format!("input `{}`: {e}", input.name)))
}

/// Memory for the inputs' private copies. Each thread keeps the last it used,
/// up to [`KEEP_SCRATCH_BYTES`], so that a large batch evaluated again and
/// again does not fault fresh pages in on every call (which costs more than
/// the copy itself).
pub(super) struct Scratch {
    f64s: Vec<f64>,
    bytes: Vec<u8>,
}

/// The most scratch memory a thread keeps between calls.
pub(super) const KEEP_SCRATCH_BYTES: usize = 128 << 20;

thread_local! {
    static SCRATCH: Cell<Scratch> = const { Cell::new(Scratch::new()) };
}

impl Scratch {
    pub(super) const fn new() -> Scratch {
        Scratch {
            f64s: Vec::new(),
            bytes: Vec::new(),
        }
    }

    /// This thread's scratch, if it kept one.
    pub(super) fn take() -> Scratch {
        SCRATCH.with(|s| s.replace(Scratch::new()))
    }

    /// Hands the memory back to this thread, unless it is too big to keep.
    pub(super) fn keep(self) {
        if self.f64s.capacity() * 8 + self.bytes.capacity() <= KEEP_SCRATCH_BYTES {
            SCRATCH.with(|s| s.set(self));
        }
    }

    /// Copies each input (checking its layout again) and returns where its copy is.
    pub(super) fn copy(
        &mut self,
        inputs: &[rewardc::ir::Input],
        typed: &[Typed<'_>],
        n: usize,
    ) -> PyResult<Vec<Range<usize>>> {
        let no_memory =
            |_| PyMemoryError::new_err(format!("no memory for a copy of {n} rows of inputs"));
        let (mut f64s, mut bytes) = (0, 0);
        for (i, t) in inputs.iter().zip(typed) {
            match t {
                Typed::F64(_) => f64s += shape_of(i, n).iter().product::<usize>(),
                Typed::U8(_) => bytes += n,
            }
        }
        self.f64s.clear();
        self.bytes.clear();
        self.f64s.try_reserve_exact(f64s).map_err(no_memory)?;
        self.bytes.try_reserve_exact(bytes).map_err(no_memory)?;
        inputs
            .iter()
            .zip(typed)
            .map(|(i, t)| {
                let slice_error =
                    |e: numpy::AsSliceError| value_error(format!("input `{}`: {e}", i.name));
                Ok(match t {
                    Typed::F64(a) => {
                        let start = self.f64s.len();
                        self.f64s
                            .extend_from_slice(borrow(i, a, n)?.as_slice().map_err(slice_error)?);
                        start..self.f64s.len()
                    }
                    Typed::U8(a) => {
                        let start = self.bytes.len();
                        self.bytes
                            .extend_from_slice(borrow(i, a, n)?.as_slice().map_err(slice_error)?);
                        start..self.bytes.len()
                    }
                })
            })
            .collect()
    }

    /// The columns of the copies made by [`Scratch::copy`].
    pub(super) fn columns<'a>(
        &'a self,
        inputs: &[rewardc::ir::Input],
        typed: &[Typed<'_>],
        ranges: Vec<Range<usize>>,
    ) -> Vec<Column<'a>> {
        inputs
            .iter()
            .zip(typed)
            .zip(ranges)
            .map(|((i, t), r)| match (t, i.ty) {
                (Typed::F64(_), Type::Vec(w)) => Column::Vec(w, &self.f64s[r]),
                (Typed::F64(_), _) => Column::Scalar(&self.f64s[r]),
                (Typed::U8(_), _) => Column::Bool(&self.bytes[r]),
            })
            .collect()
    }
}
