//! `from` clauses: where a host finds an input.

use rewardc_diagnostics::{suggest, Code, Diagnostic};
use rewardc_ir::{EpisodeField, MjAt, MjField, Source, Type};
use rewardc_syntax::ast::SourceRef;

const BASES: &[&str] = &[
    "achieved_goal",
    "desired_goal",
    "observation",
    "action",
    "info",
    "episode",
];

/// Resolves a `from` clause for an input of type `ty`.
pub fn resolve(src: &SourceRef, ty: Type, input: &str) -> Result<Source, Diagnostic> {
    let source = resolve_after(src, ty, input)?;
    let Some(prev) = src.prev else {
        return Ok(source);
    };
    // What the host can read in the observation before the step: the same
    // values it keeps for a `shaping` potential's previous state.
    let why = match source {
        Source::AchievedGoal { .. } => return Ok(Source::AchievedGoal { prev: true }),
        // The host keeps the step's action for the next one.
        Source::Action { start, end, .. } => {
            return Ok(Source::Action {
                start,
                end,
                prev: true,
            })
        }
        Source::Observation { start, end, .. } => {
            return Ok(Source::Observation {
                start,
                end,
                prev: true,
            })
        }
        Source::DesiredGoal => "the desired goal is the same before and after a step",
        Source::Info { .. } => "a transition holds the info of this step only",
        Source::Mujoco { .. } => "MuJoCo state is read from the simulator after the step",
        Source::Episode { .. } => "the episode's time and end are those of this step",
        Source::State => "a state's value is read by its name",
    };
    let help = match source {
        Source::DesiredGoal => format!("write `from {source}`"),
        _ => format!("write `from {source}`; `prev.` reads `observation[A:B]`, `achieved_goal` and `action[A:B]` before the step"),
    };
    Err(Diagnostic::new(
        Code::InvalidPrevSource,
        format!("`prev.{source}` has no value before the step"),
    )
    .primary(prev.to(src.span), "not a source before the step")
    .note(why)
    .help(help))
}

/// Resolves a `from` clause, ignoring `prev.`.
fn resolve_after(src: &SourceRef, ty: Type, input: &str) -> Result<Source, Diagnostic> {
    let base = src.base.name.as_str();
    let shown = match src.prev {
        Some(_) => format!("prev.{base}"),
        None => base.to_string(),
    };
    let slice = |start: u64,
                 end: u64,
                 make: fn(usize, usize) -> Source|
     -> Result<Source, Diagnostic> {
        if end <= start || end - start != ty.width() as u64 {
            let width = end.saturating_sub(start);
            let want = ty.width() as u64;
            // The slice of the right width from the same start, or, where no
            // index can end it (a start near `u64::MAX`), up to the same end.
            let example = match start.checked_add(want) {
                Some(stop) => format!("{shown}[{start}:{stop}]"),
                None => format!("{shown}[{}:{}]", end.saturating_sub(want), end.max(want)),
            };
            return Err(Diagnostic::new(
                Code::SourceWidth,
                format!("`{shown}[{start}:{end}]` has width {width}, but input `{input}` is {ty} (width {want})"),
            )
            .primary(src.span, format!("{width} values"))
            .help(format!("use a slice of width {want}, e.g. `{example}`")));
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
                Source::ACHIEVED_GOAL
            } else {
                Source::DesiredGoal
            })
        }
        "observation" | "action" => {
            let Some((a, b)) = src.slice else {
                return Err(shape_error(&format!("{base}[A:B]")));
            };
            if base == "observation" {
                slice(a, b, |start, end| Source::Observation {
                    start,
                    end,
                    prev: false,
                })
            } else {
                slice(a, b, |start, end| Source::Action {
                    start,
                    end,
                    prev: false,
                })
            }
        }
        "episode" => {
            let Some(f) = src.field.as_ref().filter(|_| src.slice.is_none()) else {
                return Err(shape_error("episode.step"));
            };
            let Some(field) = EpisodeField::from_name(&f.name) else {
                let mut d = Diagnostic::new(
                    Code::InvalidSource,
                    format!("unknown source `episode.{}`", f.name),
                )
                .primary(f.span, "not a field of `episode`")
                .note("`episode.step` is the transition's index in its episode (0 for the first), `episode.terminated` and `episode.truncated` how it ends there");
                if let Some(s) = suggest(&f.name, EpisodeField::ALL.iter().map(|f| f.name())) {
                    d = d.help(format!("did you mean `episode.{s}`?"));
                }
                return Err(d);
            };
            if field.ty() != ty {
                return Err(Diagnostic::new(
                    Code::InvalidSource,
                    format!(
                        "`episode.{}` is {}, but input `{input}` is {ty}",
                        field.name(),
                        field.ty()
                    ),
                )
                .primary(src.span, format!("a {} source", field.ty()))
                .help(format!("declare `input {input}: {}`", field.ty())));
            }
            Ok(Source::Episode { field })
        }
        "info" => match &src.field {
            Some(f) if src.slice.is_none() => Ok(Source::Info {
                key: f.name.clone(),
            }),
            _ => Err(shape_error("info.NAME")),
        },
        _ if MjField::from_name(base).is_some() => {
            let field = MjField::from_name(base).expect("a field");
            mujoco(src, field, ty, input, &shown, slice)
        }
        _ => {
            let mut d = Diagnostic::new(Code::InvalidSource, format!("unknown source `{base}`"))
                .primary(src.base.span, "not a source")
                .note("sources are `achieved_goal`, `desired_goal`, `observation[A:B]`, `action[A:B]` and `info.NAME`, `prev.observation[A:B]`, `prev.achieved_goal` and `prev.action[A:B]` before the step, `episode.step`, `episode.terminated` and `episode.truncated`, and MuJoCo state by name (`qpos.NAME`, `sensor.NAME`, `xpos.NAME`, ...)");
            let names = BASES
                .iter()
                .copied()
                .chain(MjField::ALL.iter().map(|f| f.name()));
            if let Some(s) = suggest(base, names) {
                d = d.help(format!("did you mean `{s}`?"));
            }
            Err(d)
        }
    }
}

/// `FIELD.NAME` or `FIELD[A:B]` of MuJoCo's state. A name's width is known
/// only against a model, except where the field fixes it (a body's `xpos`
/// is a vec3): then it is checked here; otherwise the declared type is the
/// contract, checked when the reward is bound to an env.
fn mujoco(
    src: &SourceRef,
    field: MjField,
    ty: Type,
    input: &str,
    shown: &str,
    slice: impl Fn(u64, u64, fn(usize, usize) -> Source) -> Result<Source, Diagnostic>,
) -> Result<Source, Diagnostic> {
    let base = field.name();
    let forms = if field.takes_slice() {
        format!("`{base}.NAME` or `{base}[A:B]`")
    } else {
        format!("`{base}.NAME`")
    };
    let invalid = || {
        Diagnostic::new(
            Code::InvalidSource,
            format!("source `{base}` is written {forms}"),
        )
        .primary(src.span, "not a valid source")
        .help(format!(
            "write `from {base}.NAME` with the name of an element of the model"
        ))
    };
    match (&src.field, src.slice) {
        (Some(name), None) => {
            if let Some(want) = field.element_width() {
                if want != ty.width() {
                    let of = match want {
                        1 => "scalar".to_string(),
                        _ => format!("vec{want}"),
                    };
                    return Err(Diagnostic::new(
                        Code::SourceWidth,
                        format!(
                            "`{shown}.{}` is a {of} (width {want}), but input `{input}` is {ty} (width {})",
                            name.name,
                            ty.width()
                        ),
                    )
                    .primary(src.span, format!("{want} values"))
                    .help(format!("declare `input {input}: {of}`")));
                }
            }
            Ok(Source::Mujoco {
                field,
                at: MjAt::Name {
                    name: name.name.clone(),
                },
            })
        }
        (None, Some((a, b))) if field.takes_slice() => {
            // `slice` checks the width and builds a placeholder; the field is
            // put back here (a plain `fn` cannot capture it).
            slice(a, b, |start, end| Source::Action {
                start,
                end,
                prev: false,
            })
            .map(|s| match s {
                Source::Action { start, end, .. } => Source::Mujoco {
                    field,
                    at: MjAt::Slice { start, end },
                },
                other => other,
            })
        }
        _ => Err(invalid()),
    }
}
