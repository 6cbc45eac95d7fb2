//! The lints: one pass per file, each with a stable code from the registry
//! in `rewardc-diagnostics`, a kebab-case name, and a doc comment (what it
//! does / why it matters / example / fix) from which its page
//! `crates/rewardc-diagnostics/errors/CODE.md` and `docs/lints.md` are generated (see
//! `tests/docs.rs`; `BLESS=1 cargo test -p rewardc-analysis --test docs`).
//!
//! A pass reads the shared [`Context`] and pushes diagnostics; it need not
//! handle suppression comments, ordering or duplicates: [`crate::lint`] does.
//! The domain lints (an operand outside its operation's domain) share their
//! loop and the form of their finding (`domain.rs`).

use crate::context::Context;
use rewardc_diagnostics::{Code, Diagnostic};

mod asin_acos_domain;
mod constant_condition;
mod division_by_zero;
mod domain;
mod dominant_term;
mod goal_dependent_state;
mod her_unrecomputable;
mod inescapable_stage;
mod log_of_non_positive;
mod machine_living_bonus;
mod nan_power;
mod overlapping_guards;
mod policy_invariance;
mod positive_living_reward;
mod sqrt_of_negative;
mod stage_potential;
mod success_certain;
mod success_impossible;
mod success_not_goal_space;
mod unreachable_stage;
mod unused_input;
mod unused_let;
mod unused_param;
mod zero_term;

pub use asin_acos_domain::AsinAcosDomain;
pub use constant_condition::ConstantCondition;
pub use division_by_zero::DivisionByZero;
pub use dominant_term::DominantTerm;
pub use goal_dependent_state::GoalDependentState;
pub use her_unrecomputable::HerUnrecomputable;
pub use inescapable_stage::InescapableStage;
pub use log_of_non_positive::LogOfNonPositive;
pub use machine_living_bonus::MachineLivingBonus;
pub use nan_power::NanPower;
pub use overlapping_guards::OverlappingGuards;
pub use policy_invariance::PolicyInvariance;
pub use positive_living_reward::PositiveLivingReward;
pub use sqrt_of_negative::SqrtOfNegative;
pub use stage_potential::StagePotential;
pub use success_certain::SuccessCertain;
pub use success_impossible::SuccessImpossible;
pub use success_not_goal_space::SuccessNotGoalSpace;
pub use unreachable_stage::UnreachableStage;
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
    &AsinAcosDomain,
    &OverlappingGuards,
    &UnreachableStage,
    &InescapableStage,
    &MachineLivingBonus,
    &StagePotential,
    &GoalDependentState,
];

/// The lint registered under `code`, if any.
pub fn by_code(code: Code) -> Option<&'static dyn Lint> {
    LINTS.iter().copied().find(|l| l.code() == code)
}

/// `""` for a scalar, else which lanes of a vector a finding concerns:
/// `" in component y"`, `" in components x and z"` on a vec3 (the names the
/// language gives them), `" in components [0], [4] and [5]"` on any other
/// width, `" in every component"` when all are concerned. At most
/// [`MAX_LANES_NAMED`] are listed; the rest are counted.
pub(crate) fn lanes_phrase(lanes: &[usize], width: usize) -> String {
    if width == 1 {
        return String::new();
    }
    if lanes.len() >= width {
        return " in every component".to_string();
    }
    let name = |&l: &usize| match (width, l) {
        (3, 0) => "x".to_string(),
        (3, 1) => "y".to_string(),
        (3, 2) => "z".to_string(),
        _ => format!("[{l}]"),
    };
    let mut names: Vec<String> = lanes.iter().take(MAX_LANES_NAMED).map(name).collect();
    if lanes.len() > MAX_LANES_NAMED {
        names.push(format!("{} more", lanes.len() - MAX_LANES_NAMED));
    }
    match names.as_slice() {
        [] => String::new(),
        [one] => format!(" in component {one}"),
        [init @ .., last] => format!(" in components {} and {last}", init.join(", ")),
    }
}

/// How many lanes [`lanes_phrase`] names before it counts the rest.
const MAX_LANES_NAMED: usize = 6;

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
