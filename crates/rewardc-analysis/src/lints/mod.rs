//! The lints: one pass per file, each with a stable code from the registry
//! in `rewardc-diagnostics`, a kebab-case name, and a doc comment (what it
//! does / why it matters / example / fix) from which its page
//! `crates/rewardc-diagnostics/errors/CODE.md` and `docs/lints.md` are generated (see
//! `tests/docs.rs`; `BLESS=1 cargo test -p rewardc-analysis --test docs`).
//!
//! A pass reads the shared [`Context`] and pushes diagnostics; it need not
//! handle suppression comments, ordering or duplicates: [`crate::lint`] does.

use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

mod constant_condition;
mod division_by_zero;
mod dominant_term;
mod her_unrecomputable;
mod log_of_non_positive;
mod nan_power;
mod policy_invariance;
mod positive_living_reward;
mod sqrt_of_negative;
mod success_certain;
mod success_impossible;
mod success_not_goal_space;
mod unused_input;
mod unused_let;
mod unused_param;
mod zero_term;

pub use constant_condition::ConstantCondition;
pub use division_by_zero::DivisionByZero;
pub use dominant_term::DominantTerm;
pub use her_unrecomputable::HerUnrecomputable;
pub use log_of_non_positive::LogOfNonPositive;
pub use nan_power::NanPower;
pub use policy_invariance::PolicyInvariance;
pub use positive_living_reward::PositiveLivingReward;
pub use sqrt_of_negative::SqrtOfNegative;
pub use success_certain::SuccessCertain;
pub use success_impossible::SuccessImpossible;
pub use success_not_goal_space::SuccessNotGoalSpace;
pub use unused_input::UnusedInput;
pub use unused_let::UnusedLet;
pub use unused_param::UnusedParam;
pub use zero_term::ZeroTerm;

/// One lint pass.
pub trait Lint: Sync {
    /// The registered code; the lint's name and default severity are the code's.
    fn code(&self) -> Code;

    /// Reports every finding in the program seen through `cx`.
    fn check(&self, cx: &Context<'_>, out: &mut Vec<Diagnostic>);
}

/// Every lint, in code order. Its source file is `src/lints/NAME.rs`, with
/// NAME its kebab-case name in snake case.
pub static LINTS: &[&dyn Lint] = &[
    &DominantTerm,
    &PositiveLivingReward,
    &SqrtOfNegative,
    &LogOfNonPositive,
    &DivisionByZero,
    &NanPower,
    &SuccessImpossible,
    &SuccessCertain,
    &ConstantCondition,
    &UnusedInput,
    &UnusedParam,
    &UnusedLet,
    &ZeroTerm,
    &HerUnrecomputable,
    &SuccessNotGoalSpace,
    &PolicyInvariance,
];

/// The lint registered under `code`, if any.
pub fn by_code(code: Code) -> Option<&'static dyn Lint> {
    LINTS.iter().copied().find(|l| l.code() == code)
}

/// `""` for a scalar, else `" in component y"` or `" in components x and z"`:
/// which lanes of a vec3 a finding concerns.
pub(crate) fn lanes_phrase(lanes: &[usize], width: usize) -> String {
    if width == 1 {
        return String::new();
    }
    let names: Vec<&str> = lanes.iter().map(|&l| ["x", "y", "z"][l]).collect();
    match names.as_slice() {
        [one] => format!(" in component {one}"),
        [a, b] => format!(" in components {a} and {b}"),
        _ => " in every component".to_string(),
    }
}

/// For an unused declaration that unused declarations mention: a note
/// naming them, so the user sees why it counts as unused.
pub(crate) fn unused_note(cx: &Context<'_>, d: Diagnostic, name: &str) -> Diagnostic {
    let users = cx.usage.users(name);
    if users.is_empty() {
        return d;
    }
    let list: Vec<String> = users.iter().map(|u| format!("`{u}`")).collect();
    let (it, are) = if users.len() == 1 {
        ("it", "is")
    } else {
        ("they", "are")
    };
    d.note(format!(
        "it is used only by {}, and {it} {are} unused too",
        list.join(", ")
    ))
}
