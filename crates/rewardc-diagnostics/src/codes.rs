//! The registry of stable diagnostic codes.
//!
//! Every code has a kebab-case name, a default severity, a one-line summary
//! and an explanation page (`errors/CODE.md` in this crate, compiled in, printed by
//! `rewardc explain CODE`). Codes are never reused once retired: add new
//! ones at the end.

use crate::Severity;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// What the registry knows about one code.
#[derive(Debug, Clone, Copy)]
pub struct CodeInfo {
    pub code: &'static str,
    pub name: &'static str,
    pub severity: Severity,
    pub summary: &'static str,
    /// The Markdown explanation page.
    pub explanation: &'static str,
}

/// Where the documentation site lives (`make docs` builds it from `docs/`
/// into `site/`, which any static file server can serve locally, e.g.
/// `python -m http.server -d site`). Each code has a page at
/// [`CodeInfo::url`]; `rewardc explain` prints it and the language server
/// links it from every diagnostic.
pub const DOCS_URL: &str = "https://rewardc.readthedocs.io/en/latest/";

impl CodeInfo {
    /// The address of this code's page on the documentation site.
    pub fn url(&self) -> String {
        format!("{DOCS_URL}codes/{}.html", self.code)
    }
}

macro_rules! registry {
    ($( $variant:ident = $code:literal, $name:literal, $sev:ident, $summary:literal; )*) => {
        /// A stable diagnostic code.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $( $variant, )* }

        /// Every registered code, in order.
        pub const CODES: &[CodeInfo] = &[
            $( CodeInfo {
                code: $code,
                name: $name,
                severity: Severity::$sev,
                summary: $summary,
                explanation: include_str!(concat!("../errors/", $code, ".md")),
            }, )*
        ];

        impl Code {
            pub const ALL: &'static [Code] = &[ $( Code::$variant, )* ];

            pub fn info(self) -> &'static CodeInfo {
                &CODES[self as usize]
            }
        }
    };
}

registry! {
    SyntaxError = "E0001", "syntax-error", Error, "the source does not follow the grammar";
    Redefinition = "E0002", "redefinition", Error, "a name is declared twice";
    UnknownName = "E0003", "unknown-name", Error, "a name is used that is not declared before it";
    TypeMismatch = "E0004", "type-mismatch", Error, "an operand or value has the wrong type";
    NonConstantParam = "E0005", "non-constant-param", Error, "a param's value depends on something that is not constant";
    DuplicateSuccess = "E0006", "duplicate-success", Error, "more than one `success` declaration";
    MissingTerm = "E0007", "missing-term", Error, "a reward declares no term";
    SourceWidth = "E0008", "source-width-mismatch", Error, "a slice source's width differs from its input's type";
    InvalidRange = "E0009", "invalid-range", Error, "an input's declared range is not a constant range of its type";
    ArgumentCount = "E0010", "wrong-argument-count", Error, "a function is called with the wrong number of arguments";
    UnknownFunction = "E0011", "unknown-function", Error, "a call names a function that does not exist";
    ReservedName = "E0012", "reserved-name", Error, "a keyword is used as a name";
    InvalidNumber = "E0013", "invalid-number", Error, "a number literal is not a finite f64";
    InvalidUtf8 = "E0014", "invalid-utf8", Error, "the source file is not valid UTF-8";
    NestingTooDeep = "E0015", "nesting-too-deep", Error, "an expression is nested too deeply";
    InvalidSource = "E0016", "invalid-source", Error, "an input's `from` clause names no known source";
    InvalidParamOverride = "E0017", "invalid-param-override", Error, "a param override names no param or has the wrong type";
    InvalidIr = "E0018", "invalid-ir", Error, "a serialized IR program is malformed";
    ShapingWithoutDiscount = "E0019", "shaping-without-discount", Error, "a `shaping` term is declared without a scalar param `gamma`";
    PotentialNotState = "E0020", "potential-not-state", Error, "a `shaping` potential reads an action or step info";
    JitFailed = "E0021", "jit-failed", Error, "the JIT backend could not compile a valid program";
    PotentialReadsShaping = "E0022", "potential-reads-shaping", Error, "a `shaping` potential reads a shaping term";
    InternalError = "E0023", "internal-compiler-error", Error, "the compiler broke one of its own invariants";
    TooManyIfs = "E0024", "too-many-ifs", Error, "a declaration holds more `if` expressions than the parser accepts";
    IndexOutOfRange = "E0025", "index-out-of-range", Error, "an index, slice or component lies outside a vector's width";
    InvalidTolerance = "E0026", "invalid-tolerance", Error, "a `tolerance` call's constant arguments are outside the domain dm_control accepts";
    InvalidPrevSource = "E0027", "invalid-prev-source", Error, "a `prev.` source has no value before the step, or a `shaping` potential reads one";
    StateTypeMismatch = "E0028", "state-type-mismatch", Error, "a state's `init` or `next`, or an input's `init`, is not of the declared type";
    NonConstantInit = "E0029", "non-constant-init", Error, "an `init` reads something that is not constant";
    StateCycle = "E0030", "state-cycle", Error, "a state's update reads its own value after the update";
    UnknownStage = "E0031", "unknown-stage", Error, "a machine's stage is named that the machine does not declare";
    DuplicateStage = "E0032", "duplicate-stage", Error, "a machine declares a stage, or an edge between two stages, twice";
    EmptyMachine = "E0033", "empty-machine", Error, "a machine declares no stage";
    GuardNotBool = "E0034", "guard-not-bool", Error, "a machine edge's guard is not bool";
    InvalidStateRead = "E0035", "invalid-state-read", Error, "`next.` of something that is not a state, or a machine used as a value";
    InitWithoutPrevAction = "E0036", "init-without-prev-action", Error, "an `init` clause on an input that does not read `prev.action`";
    InvalidStagePotential = "E0037", "invalid-stage-potential", Error, "`potential(...)` names no machine, stands outside `shaping NAME = potential(MACHINE)`, or has a discount outside [0, 1)";
    // Lints (crates/rewardc-analysis): each has its pass in `src/lints/NAME.rs`.
    DominantTerm = "W0001", "dominant-term", Warning, "a term's magnitude dwarfs the success signal's";
    PositiveLivingReward = "W0002", "positive-living-reward", Warning, "a term pays a constant positive reward on every step";
    SqrtOfNegative = "W0003", "sqrt-of-negative", Warning, "`sqrt` of a value that can be negative (NaN)";
    LogOfNonPositive = "W0004", "log-of-non-positive", Warning, "`log` of a value that can be zero (-inf) or negative (NaN)";
    DivisionByZero = "W0005", "division-by-zero", Warning, "a division by a value that can be zero";
    NanPower = "W0006", "nan-power", Warning, "`^` with a base that can be negative and an exponent that can be fractional (NaN)";
    SuccessImpossible = "W0007", "success-impossible", Warning, "`success` is never true within the declared ranges";
    SuccessCertain = "W0008", "success-certain", Warning, "`success` is always true within the declared ranges";
    ConstantCondition = "W0009", "constant-condition", Warning, "an `if` condition has the same value for every input within the declared ranges";
    UnusedInput = "W0010", "unused-input", Warning, "an input is not used by any term or `success`";
    UnusedParam = "W0011", "unused-param", Warning, "a param is not used by any term or `success`";
    UnusedLet = "W0012", "unused-let", Warning, "a let is not used by any term or `success`";
    ZeroTerm = "W0013", "zero-term", Warning, "a term is zero for every input within the declared ranges";
    HerUnrecomputable = "W0014", "her-unrecomputable", Warning, "a term or `success` reads a source HER cannot recompute for a relabeled goal";
    SuccessNotGoalSpace = "W0015", "success-not-goal-space", Warning, "`success` reads inputs outside goal space";
    PolicyInvariance = "W0016", "policy-invariance", Note, "a state-dependent term is not potential-based and may change the optimal policy";
    AsinAcosDomain = "W0017", "asin-acos-domain", Warning, "`asin` or `acos` of a value that can lie outside [-1, 1] (NaN)";
    OverlappingGuards = "W0018", "overlapping-guards", Warning, "two edges out of one machine stage have guards that can hold on the same step";
    UnreachableStage = "W0019", "unreachable-stage", Warning, "no run of a machine's edges from its first stage reaches a stage";
    InescapableStage = "W0020", "inescapable-stage", Note, "no edge can leave a machine stage that is neither its last nor read by name";
    MachineLivingBonus = "W0021", "machine-living-bonus", Warning, "a machine pays a positive reward forever: in a stage it never leaves, or around a cycle of stages";
    StagePotential = "W0022", "stage-potential", Note, "a `shaping` term is potential-based over a machine's stages, so it leaves the optimal policy unchanged";
    GoalDependentState = "W0023", "goal-dependent-state", Note, "a state depends on the desired goal, so HER recomputes it along the stored episode for a relabeled goal";
}

impl Code {
    pub fn as_str(self) -> &'static str {
        self.info().code
    }

    pub fn name(self) -> &'static str {
        self.info().name
    }
}

/// Looks a code up by its code (`E0003`, case-insensitive) or its name
/// (`unknown-name`).
pub fn lookup(key: &str) -> Option<Code> {
    Code::ALL
        .iter()
        .copied()
        .find(|c| c.as_str().eq_ignore_ascii_case(key) || c.name() == key)
}

impl Serialize for Code {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for Code {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        lookup(&s).ok_or_else(|| serde::de::Error::custom(format!("unknown diagnostic code `{s}`")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_ordered() {
        for (i, info) in CODES.iter().enumerate() {
            assert_eq!(Code::ALL[i].info().code, info.code);
            assert!(
                info.explanation.starts_with(&format!("# {}", info.code)),
                "{} page title",
                info.code
            );
            for other in &CODES[..i] {
                assert_ne!(other.code, info.code);
                assert_ne!(other.name, info.name);
            }
        }
    }
}
