//! Input batches and params drawn from IEEE edge cases, and the
//! differential check of the two backends.

use arbitrary::{Result, Unstructured};
use rewardc_ir::{Batch, Column, Evaluation, Type, ValidProgram};

/// Values where IEEE arithmetic has its corner cases (signed zeros,
/// infinities, NaNs, the extremes, denormals, overflow thresholds of `exp`)
/// and a few small exact ones.
pub const SPECIAL: &[f64] = &[
    0.0,
    -0.0,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    -f64::NAN,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -2.5e-310,
    1e300,
    -1e-300,
    1e-8,
    1.0,
    -1.0,
    0.5,
    2.0,
    -2.0,
    3.0,
    0.05,
    710.0,
    -745.5,
    1e16,
];

/// A number: mostly an edge case or a small value, sometimes any bit pattern
/// (NaN payloads included) or a denormal.
pub fn number(u: &mut Unstructured<'_>) -> Result<f64> {
    Ok(match u.int_in_range(0u8..=7)? {
        0..=2 => *u.choose(SPECIAL)?,
        3..=5 => f64::from(u.int_in_range(-4000i32..=4000)?) / 1000.0,
        6 => f64::from_bits(u.arbitrary()?),
        // Sign and mantissa only: a denormal (or a zero).
        _ => f64::from_bits(u.arbitrary::<u64>()? & 0x800f_ffff_ffff_ffff),
    })
}

/// A bool lane: mostly 0 or 1, sometimes any byte (any non-zero is true).
pub fn byte(u: &mut Unstructured<'_>) -> Result<u8> {
    Ok(if u.ratio(3, 4)? {
        u8::from(u.arbitrary::<bool>()?)
    } else {
        u.arbitrary()?
    })
}

/// Owned data for one input column.
#[derive(Debug, Clone)]
pub enum Data {
    Scalar(Vec<f64>),
    Bool(Vec<u8>),
    /// A `vecN` column: N lanes per row.
    Vec(u16, Vec<f64>),
}

impl Data {
    pub fn column(&self) -> Column<'_> {
        match self {
            Data::Scalar(v) => Column::Scalar(v),
            Data::Bool(v) => Column::Bool(v),
            Data::Vec(w, v) => Column::Vec(*w, v),
        }
    }

    /// The first `n` rows.
    pub fn prefix(&self, n: usize) -> Data {
        match self {
            Data::Scalar(v) => Data::Scalar(v[..n].to_vec()),
            Data::Bool(v) => Data::Bool(v[..n].to_vec()),
            Data::Vec(w, v) => Data::Vec(*w, v[..*w as usize * n].to_vec()),
        }
    }
}

pub fn batch(n: usize, data: &[Data]) -> Batch<'_> {
    Batch {
        n,
        columns: data.iter().map(Data::column).collect(),
    }
}

/// A batch of 0 to 40 rows (often 33: an odd tail after the SIMD pairs)
/// for every input of `program`, and its params: the defaults, or any
/// lanes (bool lanes included).
pub fn case(
    u: &mut Unstructured<'_>,
    program: &ValidProgram,
) -> Result<(usize, Vec<Data>, Vec<f64>)> {
    let n = if u.ratio(1, 3)? {
        33
    } else {
        u.int_in_range(0..=40)?
    };
    let mut data = Vec::new();
    for input in &program.program().inputs {
        data.push(match input.ty {
            Type::Scalar => Data::Scalar((0..n).map(|_| number(u)).collect::<Result<_>>()?),
            Type::Bool => Data::Bool((0..n).map(|_| byte(u)).collect::<Result<_>>()?),
            Type::Vec(w) => Data::Vec(
                w,
                (0..w as usize * n)
                    .map(|_| number(u))
                    .collect::<Result<_>>()?,
            ),
        });
    }
    let params = if u.arbitrary()? {
        (0..program.layout().param_len)
            .map(|_| number(u))
            .collect::<Result<_>>()?
    } else {
        program.default_params()
    };
    Ok((n, data, params))
}

/// Evaluates the `n` rows of `data` with both backends and panics unless they agree bit
/// for bit. The kernel is compiled once and run on several prefixes of the
/// batch, so empty batches and odd tails are covered too.
pub fn assert_backends_agree(
    program: &ValidProgram,
    params: &[f64],
    n: usize,
    data: &[Data],
) -> Evaluation {
    let kernel = rewardc_jit::compile(program).expect("valid IR compiles");
    let mut sizes = vec![0, 1, 2, 7, n];
    sizes.retain(|&s| s <= n);
    sizes.dedup();
    let mut last = None;
    for rows in sizes {
        let data: Vec<Data> = data.iter().map(|d| d.prefix(rows)).collect();
        let batch = batch(rows, &data);
        let want = rewardc_interp::evaluate(program, params, &batch).expect("interpreter accepts");
        let got = kernel.evaluate(params, &batch).expect("JIT accepts");
        assert!(
            want.bit_eq(&got),
            "JIT differs from the interpreter on {rows} rows\nprogram: {}\nparams: {params:?}\n\
             inputs: {data:?}\ninterpreter: {want:?}\njit: {got:?}",
            program.program().to_json_pretty()
        );
        last = Some(got);
    }
    last.expect("at least the empty batch")
}
