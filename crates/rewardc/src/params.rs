//! Param overrides as users write them: `NAME=VALUE` on the command line.

use rewardc_diagnostics::{suggest, Code, Diagnostic};
use rewardc_ir::{ops, Op, Program, Type, Value};

/// A param override that does not fit the program.
pub type ParamError = Diagnostic;

/// Parses `text` as a value of type `ty`: a number, `true`/`false`, or `x,y,z`.
pub fn parse_param_value(ty: Type, text: &str) -> Result<Value, String> {
    let num = |s: &str| -> Result<f64, String> {
        let s = s.trim();
        match s {
            "nan" | "NaN" => Ok(f64::NAN),
            "inf" | "+inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            "" => Err("no value was given".to_string()),
            _ => match s.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                // Spelled-out `inf` is accepted above; an overflowing literal is not, as in source.
                Ok(_) => Err(format!("`{s}` does not fit in an f64")),
                Err(_) => Err(format!("`{s}` is not a number")),
            },
        }
    };
    match ty {
        Type::Scalar => num(text).map(Value::Scalar),
        Type::Bool => match text.trim() {
            "true" => Ok(Value::Bool(true)),
            "false" => Ok(Value::Bool(false)),
            other => Err(format!("`{other}` is not `true` or `false`")),
        },
        Type::Vec(n) => {
            let n = n as usize;
            let constructor = format!("vec{n}(");
            let inner = text.trim();
            let inner = inner
                .strip_prefix(constructor.as_str())
                .and_then(|t| t.strip_suffix(')'))
                .unwrap_or(inner);
            let parts: Vec<&str> = inner.split(',').collect();
            if parts.len() != n {
                return Err(if n == 3 {
                    format!("`{text}` is not three numbers `x,y,z`")
                } else {
                    format!(
                        "`{text}` is not {n} comma-separated numbers (it has {})",
                        parts.len()
                    )
                });
            }
            Ok(Value::Vec(
                parts.into_iter().map(num).collect::<Result<_, _>>()?,
            ))
        }
    }
}

/// How to write a value of type `ty` on the command line.
fn value_help(ty: Type) -> String {
    match ty {
        Type::Scalar => "give a number, e.g. `0.05`".into(),
        Type::Bool => "give `true` or `false`".into(),
        Type::VEC3 => "give three numbers, e.g. `10,5,1`".into(),
        Type::Vec(n) => {
            let example: Vec<String> = (1..=n.min(4)).rev().map(|k| k.to_string()).collect();
            let more = if n > 4 { ",..." } else { "" };
            format!(
                "give {n} comma-separated numbers, e.g. `{}{more}`",
                example.join(",")
            )
        }
    }
}

/// Resolves `name` to a param index and checks `value`'s type.
pub fn check_override(
    program: &Program,
    name: &str,
    value: Value,
) -> Result<(usize, Value), ParamError> {
    let Some(index) = program.param_index(name) else {
        let mut d = Diagnostic::new(
            Code::InvalidParamOverride,
            format!("unknown param `{name}`"),
        );
        if program.input_index(name).is_some() {
            return Err(d
                .note(format!(
                    "`{name}` is an input of reward `{}`, not a param",
                    program.name
                ))
                .help("inputs are given per transition, e.g. in the `--inputs` batch"));
        }
        if let Some(s) = suggest(name, program.params.iter().map(|p| p.name.as_str())) {
            d = d.help(format!("did you mean `{s}`?"));
        } else if program.params.is_empty() {
            d = d.note(format!("reward `{}` declares no params", program.name));
        } else {
            let names: Vec<String> = program
                .params
                .iter()
                .map(|p| format!("`{}`", p.name))
                .collect();
            d = d.note(format!("the params are {}", names.join(", ")));
        }
        return Err(d);
    };
    let want = program.params[index].ty;
    if value.ty() != want {
        return Err(Diagnostic::new(
            Code::InvalidParamOverride,
            format!(
                "param `{name}` is {want}, but the override is {}",
                value.ty()
            ),
        )
        .help(value_help(want)));
    }
    Ok((index, value))
}

/// The overrides (later ones win) must keep every `tolerance` in the
/// domain dm_control accepts, as the checker required of the declared
/// values; `name` is the param whose override is being applied.
pub fn check_tolerances(
    program: &Program,
    name: &str,
    overrides: &[(usize, Value)],
) -> Result<(), ParamError> {
    let mut values: Vec<Value> = Vec::with_capacity(program.params.len());
    for (i, p) in program.params.iter().enumerate() {
        let v = match overrides.iter().rev().find(|(k, _)| *k == i) {
            Some((_, v)) => v.clone(),
            None => rewardc_interp::eval_constant(&program.nodes, &values, p.value)
                .unwrap_or_else(|| p.default.clone()),
        };
        values.push(v);
    }
    let lanes = |id| rewardc_interp::eval_constant(&program.nodes, &values, id).map(|v| v.lanes());
    for node in &program.nodes {
        let Op::Tolerance {
            sigmoid,
            lo,
            hi,
            margin,
            value_at_margin,
            ..
        } = &node.op
        else {
            continue;
        };
        let (lo, hi) = (lanes(*lo), lanes(*hi));
        let margin = lanes(*margin).map(|l| l[0]);
        let vam = lanes(*value_at_margin).map(|l| l[0]);
        if let Err(why) = ops::tolerance_domain(*sigmoid, lo.as_deref(), hi.as_deref(), margin, vam)
        {
            return Err(Diagnostic::new(
                Code::InvalidParamOverride,
                format!("the override of param `{name}` makes a `tolerance` invalid: {why}"),
            )
            .help("give a value dm_control's `tolerance` accepts"));
        }
    }
    Ok(())
}

/// Parses a command-line override `NAME=VALUE` against `program`.
pub fn parse_override(program: &Program, text: &str) -> Result<(usize, Value), ParamError> {
    let Some((name, value)) = text.split_once('=') else {
        return Err(Diagnostic::new(
            Code::InvalidParamOverride,
            format!("`{text}` is not of the form `NAME=VALUE`"),
        )
        .help("write e.g. `--param threshold=0.05`"));
    };
    let name = name.trim();
    let Some(p) = program.params.iter().find(|p| p.name == name) else {
        return check_override(program, name, Value::Scalar(0.0));
    };
    let value = parse_param_value(p.ty, value).map_err(|e| {
        Diagnostic::new(
            Code::InvalidParamOverride,
            format!("invalid value for param `{name}`: {e}"),
        )
        .help(value_help(p.ty))
    })?;
    check_override(program, name, value)
}
