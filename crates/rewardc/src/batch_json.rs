//! Batches as JSON: `{"input": [row, ...], ...}` in, results out.

use crate::ir::{Batch, Column, Evaluation, Program, StateColumn, Type};
use serde_json::{Map, Value as Json};

/// Owned input columns in the layout of `rewardc_ir::batch`.
pub enum Owned {
    Scalar(Vec<f64>),
    Bool(Vec<u8>),
    /// A `vecN` column: `[rows, N]` row-major.
    Vec(u16, Vec<f64>),
}

pub struct OwnedBatch {
    pub n: usize,
    pub columns: Vec<Owned>,
}

impl OwnedBatch {
    pub fn view(&self) -> Batch<'_> {
        let columns = self
            .columns
            .iter()
            .map(|c| match c {
                Owned::Scalar(v) => Column::Scalar(v),
                Owned::Bool(v) => Column::Bool(v),
                Owned::Vec(w, v) => Column::Vec(*w, v),
            })
            .collect();
        Batch { n: self.n, columns }
    }
}

fn number(v: &Json) -> Option<f64> {
    match v {
        Json::Number(n) => n.as_f64(),
        Json::String(s) => match s.as_str() {
            "NaN" | "nan" => Some(f64::NAN),
            "inf" | "+inf" | "Infinity" => Some(f64::INFINITY),
            "-inf" | "-Infinity" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

fn show(v: &Json) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 {
        format!("{}...", s.chars().take(40).collect::<String>())
    } else {
        s
    }
}

/// Parses a batch for `program`; errors name the offending input.
pub fn parse(program: &Program, text: &str) -> Result<OwnedBatch, String> {
    let json: Json = serde_json::from_str(text)
        .map_err(|e| format!("the inputs file is not valid JSON: {e}"))?;
    let Json::Object(map) = json else {
        return Err(
            "the inputs file must be a JSON object mapping each input name to a list of rows"
                .into(),
        );
    };
    check_names(program, &map)?;
    let mut n: Option<(usize, &str)> = None;
    let mut columns = Vec::with_capacity(program.inputs.len());
    for input in &program.inputs {
        let name = input.name.as_str();
        let Json::Array(rows) = &map[name] else {
            return Err(format!(
                "input `{name}` must be a list of rows, got {}",
                show(&map[name])
            ));
        };
        match n {
            Some((len, first)) if len != rows.len() => {
                return Err(format!(
                    "input `{name}` has {} rows but input `{first}` has {len}",
                    rows.len()
                ));
            }
            None => n = Some((rows.len(), name)),
            _ => {}
        }
        let bad = |i: usize, want: &str, got: &Json| {
            format!("input `{name}` row {i}: expected {want}, got {}", show(got))
        };
        columns.push(match input.ty {
            Type::Scalar => Owned::Scalar(
                rows.iter()
                    .enumerate()
                    .map(|(i, r)| number(r).ok_or_else(|| bad(i, "a number", r)))
                    .collect::<Result<_, _>>()?,
            ),
            Type::Bool => Owned::Bool(
                rows.iter()
                    .enumerate()
                    .map(|(i, r)| {
                        r.as_bool()
                            .map(u8::from)
                            .ok_or_else(|| bad(i, "true or false", r))
                    })
                    .collect::<Result<_, _>>()?,
            ),
            Type::Vec(w) => {
                let width = w as usize;
                let (row, of_numbers) = if width == 3 {
                    ("[x, y, z]".to_string(), "[x, y, z] of numbers".to_string())
                } else {
                    let row = format!("a list of {width} numbers");
                    (row.clone(), row)
                };
                let mut lanes = Vec::with_capacity(rows.len() * width);
                for (i, r) in rows.iter().enumerate() {
                    let parts = r
                        .as_array()
                        .filter(|a| a.len() == width)
                        .ok_or_else(|| bad(i, &row, r))?;
                    for c in parts {
                        lanes.push(number(c).ok_or_else(|| bad(i, &of_numbers, r))?);
                    }
                }
                Owned::Vec(w, lanes)
            }
        });
    }
    // A reward without inputs still evaluates one transition.
    Ok(OwnedBatch {
        n: n.map_or(1, |(len, _)| len),
        columns,
    })
}

fn check_names(program: &Program, map: &Map<String, Json>) -> Result<(), String> {
    if let Some(extra) = map.keys().find(|k| program.input_index(k).is_none()) {
        let mut msg = format!(
            "unknown input `{extra}`: reward `{}` declares no such input",
            program.name
        );
        let names = program.inputs.iter().map(|i| i.name.as_str());
        if let Some(s) = crate::diagnostics::suggest(extra, names) {
            msg.push_str(&format!(" (did you mean `{s}`?)"));
        }
        return Err(msg);
    }
    if let Some(missing) = program.inputs.iter().find(|i| !map.contains_key(&i.name)) {
        return Err(format!(
            "missing input `{}` ({}): the inputs file must give every input",
            missing.name, missing.ty
        ));
    }
    Ok(())
}

fn num(x: f64) -> Json {
    if x.is_nan() {
        Json::String("NaN".into())
    } else if x.is_infinite() {
        Json::String(if x > 0.0 { "inf" } else { "-inf" }.into())
    } else {
        serde_json::Number::from_f64(x).map_or(Json::Null, Json::Number)
    }
}

/// The result object `{"total": [...], "terms": {...}, "success": [...] | null}`,
/// and for a reward with state `"state": {NAME: [...]}`, each state's value
/// after the step (a vector's as a list per row).
pub fn result(program: &Program, ev: &Evaluation) -> Json {
    let list = |v: &[f64]| Json::Array(v.iter().map(|&x| num(x)).collect());
    let mut terms = Map::new();
    for (t, values) in program.terms.iter().zip(&ev.terms) {
        terms.insert(t.name.clone(), list(values));
    }
    let mut out = Map::new();
    out.insert("total".into(), list(&ev.total));
    out.insert("terms".into(), Json::Object(terms));
    out.insert(
        "success".into(),
        ev.success.as_ref().map_or(Json::Null, |s| {
            Json::Array(s.iter().map(|&b| Json::Bool(b != 0)).collect())
        }),
    );
    if !program.states.is_empty() {
        let mut state = Map::new();
        for (s, column) in program.states.iter().zip(&ev.states) {
            let values = match column {
                StateColumn::Bool(b) => {
                    Json::Array(b.iter().map(|&b| Json::Bool(b != 0)).collect())
                }
                StateColumn::Lanes(l) if s.ty.is_vec() => {
                    Json::Array(l.chunks(s.ty.width()).map(list).collect())
                }
                StateColumn::Lanes(l) => list(l),
            };
            state.insert(s.name.clone(), values);
        }
        out.insert("state".into(), Json::Object(state));
    }
    Json::Object(out)
}

/// Parses `text` as a batch for `reward` and evaluates it to the result object.
pub fn evaluate(reward: &crate::Reward, text: &str) -> Result<Json, String> {
    let program = reward.program().program();
    let batch = parse(program, text)?;
    let ev = reward.evaluate(&batch.view()).map_err(|e| e.to_string())?;
    Ok(result(program, &ev))
}
