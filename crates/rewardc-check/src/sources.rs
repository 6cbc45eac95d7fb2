//! `from` clauses: where a host finds an input.

use rewardc_diagnostics::{suggest, Code, Diagnostic};
use rewardc_ir::{Source, Type};
use rewardc_syntax::ast::SourceRef;

const BASES: &[&str] = &[
    "achieved_goal",
    "desired_goal",
    "observation",
    "action",
    "info",
];

/// Resolves a `from` clause for an input of type `ty`.
pub fn resolve(src: &SourceRef, ty: Type, input: &str) -> Result<Source, Diagnostic> {
    let base = src.base.name.as_str();
    let slice = |start: u64,
                 end: u64,
                 make: fn(usize, usize) -> Source|
     -> Result<Source, Diagnostic> {
        if end <= start || end - start != ty.width() as u64 {
            let width = end.saturating_sub(start);
            return Err(Diagnostic::new(
                Code::SourceWidth,
                format!("`{base}[{start}:{end}]` has width {width}, but input `{input}` is {ty} (width {})", ty.width()),
            )
            .primary(src.span, format!("{width} values"))
            .help(format!("use a slice of width {}, e.g. `{base}[{start}:{}]`", ty.width(), start + ty.width() as u64)));
        }
        Ok(make(start as usize, end as usize))
    };
    let shape_error = |form: &str| {
        Diagnostic::new(
            Code::InvalidSource,
            format!("source `{base}` is written `{form}`"),
        )
        .primary(src.span, "not a valid source")
        .help(format!("write `from {form}`"))
    };
    match base {
        "achieved_goal" | "desired_goal" => {
            if src.field.is_some() || src.slice.is_some() {
                return Err(Diagnostic::new(
                    Code::InvalidSource,
                    format!("source `{base}` takes no field or slice"),
                )
                .primary(src.span, "not a valid source")
                .help(format!("write `from {base}`; the whole goal is read")));
            }
            Ok(if base == "achieved_goal" {
                Source::AchievedGoal
            } else {
                Source::DesiredGoal
            })
        }
        "observation" | "action" => {
            let Some((a, b)) = src.slice else {
                return Err(shape_error(&format!("{base}[A:B]")));
            };
            if base == "observation" {
                slice(a, b, |start, end| Source::Observation { start, end })
            } else {
                slice(a, b, |start, end| Source::Action { start, end })
            }
        }
        "info" => match &src.field {
            Some(f) if src.slice.is_none() => Ok(Source::Info {
                key: f.name.clone(),
            }),
            _ => Err(shape_error("info.NAME")),
        },
        _ => {
            let mut d = Diagnostic::new(Code::InvalidSource, format!("unknown source `{base}`"))
                .primary(src.base.span, "not a source")
                .note("sources are `achieved_goal`, `desired_goal`, `observation[A:B]`, `action[A:B]` and `info.NAME`");
            if let Some(s) = suggest(base, BASES.iter().copied()) {
                d = d.help(format!("did you mean `{s}`?"));
            }
            Err(d)
        }
    }
}
