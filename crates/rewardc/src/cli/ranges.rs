//! `rewardc ranges`: what every let, term, the total and `success` can be
//! with the inputs in their declared ranges (the interval analysis behind
//! `rewardc check`'s lints).
//!
//! JSON (normative): `{"terms": {"NAME": [lo, hi]}, "total": [lo, hi]}`
//! with infinite bounds as `"inf"`/`"-inf"`; it also carries `"lets"`
//! (`[lo, hi]`, `[[lo, hi] x3]` for a vec3, the possible values for a bool),
//! `"success"` (`{"possible": .., "certain": ..}` or `null`) and `"nan"`
//! (the names, `"total"` included, that may be NaN).

use super::{load, param_overrides, Format, EXIT_OK};
use rewardc_analysis::{analyze_with, input_range, AbstractValue, Interval, ParamValues};
use serde_json::{json, Map, Value as Json};
use std::path::Path;

pub fn run(file: &Path, format: Format, params: &[String]) -> i32 {
    let compiled = match load(file) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let valid = compiled.program();
    let program = valid.program();
    let overrides = match param_overrides(program, params) {
        Ok(o) => o,
        Err(code) => return code,
    };
    let (values, _) = rewardc_interp::resolve_params(valid, &overrides);
    let ranges = analyze_with(valid, ParamValues::Given(&values));
    match format {
        Format::Json => {
            let mut terms = Map::new();
            let mut nan = Vec::new();
            for (t, r) in program.terms.iter().zip(&ranges.terms) {
                terms.insert(t.name.clone(), bounds(r));
                if r.nan {
                    nan.push(Json::from(t.name.clone()));
                }
            }
            let mut lets = Map::new();
            for l in &program.lets {
                let v = ranges.node(l.value);
                lets.insert(l.name.clone(), abstract_json(v));
                if v.may_be_nan() {
                    nan.push(Json::from(l.name.clone()));
                }
            }
            if ranges.total.nan {
                nan.push(Json::from("total"));
            }
            let success = ranges
                .success
                .map(|s| json!({"possible": s.can_be_true, "certain": !s.can_be_false}));
            let out = json!({
                "terms": terms,
                "total": bounds(&ranges.total),
                "lets": lets,
                "success": success,
                "nan": nan,
            });
            outln!(
                "{}",
                serde_json::to_string_pretty(&out).expect("ranges serialize")
            );
        }
        Format::Human => {
            let mut rows: Vec<(&str, String, String)> = Vec::new();
            for (i, input) in program.inputs.iter().enumerate() {
                if input.prev_of.is_none() {
                    let text = if input.range.is_some() {
                        human(&input_range(program, i))
                    } else {
                        "unbounded (no declared range)".into()
                    };
                    rows.push(("input", input.name.clone(), text));
                }
            }
            for l in &program.lets {
                rows.push(("let", l.name.clone(), human(ranges.node(l.value))));
            }
            for (t, r) in program.terms.iter().zip(&ranges.terms) {
                rows.push(("term", t.name.clone(), r.to_string()));
            }
            rows.push(("", "total".into(), ranges.total.to_string()));
            if let Some(s) = ranges.success {
                let text = match (s.can_be_true, s.can_be_false) {
                    (true, true) => "possible, not certain",
                    (true, false) => "certain (always true)",
                    (false, _) => "impossible (never true)",
                };
                rows.push(("", "success".into(), text.into()));
            }
            let width = rows.iter().map(|r| r.1.chars().count()).max().unwrap_or(0);
            outln!("reward `{}` ({})", program.name, compiled.source.name);
            let with = if overrides.is_empty() {
                "the params at their defaults"
            } else {
                "the params as overridden"
            };
            outln!("per step, with the inputs in their declared ranges and {with}:");
            outln!();
            let nan = rows.iter().any(|r| r.2.contains("NaN"));
            for (kind, name, text) in rows {
                outln!("  {kind:<5} {name:<width$}  {text}");
            }
            if nan && program.inputs.iter().any(|i| i.range.is_none()) {
                outln!();
                outln!("(an input without a declared range may be infinite, and `inf - inf` is NaN: declare ranges to bound these)");
            }
        }
    }
    EXIT_OK
}

/// A bound as JSON: a number, or `"inf"`/`"-inf"`/`"NaN"`.
fn bound(x: f64) -> Json {
    if x.is_nan() {
        Json::from("NaN")
    } else if x.is_infinite() {
        Json::from(if x > 0.0 { "inf" } else { "-inf" })
    } else {
        // `-0` prints as `-0.0`; it is the same bound.
        Json::from(x + 0.0)
    }
}

/// `[lo, hi]`; `["NaN", "NaN"]` when the only possible value is NaN.
fn bounds(i: &Interval) -> Json {
    if i.is_empty() {
        json!([bound(f64::NAN), bound(f64::NAN)])
    } else {
        json!([bound(i.lo), bound(i.hi)])
    }
}

fn abstract_json(v: &AbstractValue) -> Json {
    match v {
        AbstractValue::Scalar(i) => bounds(i),
        AbstractValue::Vec(l) => Json::Array(l.iter().map(bounds).collect()),
        AbstractValue::Bool(b) => {
            let mut values = Vec::new();
            if b.can_be_false {
                values.push(Json::Bool(false));
            }
            if b.can_be_true {
                values.push(Json::Bool(true));
            }
            Json::Array(values)
        }
    }
}

fn human(v: &AbstractValue) -> String {
    match v {
        AbstractValue::Scalar(i) => i.to_string(),
        AbstractValue::Vec(l) if l.len() == 3 => format!("x {}, y {}, z {}", l[0], l[1], l[2]),
        AbstractValue::Vec(l) if l.len() > 3 && l.iter().all(|i| i == &l[0]) => {
            format!("each of the {} components {}", l.len(), l[0])
        }
        AbstractValue::Vec(l) => {
            let lanes: Vec<String> = l
                .iter()
                .enumerate()
                .map(|(k, i)| format!("[{k}] {i}"))
                .collect();
            lanes.join(", ")
        }
        AbstractValue::Bool(b) => match b.constant() {
            Some(c) => format!("always {c}"),
            None => "true or false".into(),
        },
    }
}
