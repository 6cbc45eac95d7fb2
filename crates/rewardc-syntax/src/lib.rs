//! The rewardc front end: source text to [`ast::File`].
//!
//! The grammar lives in `src/reward.pest`; pest is an implementation
//! detail of this crate. Its rule names never reach a user: syntax errors
//! are [`Diagnostic`]s phrased in the language's own words.

pub mod ast;
mod parser;

pub use parser::{
    nesting_bound, parse, DEEP_STACK, INLINE_NESTING, MAX_IFS_PER_DECLARATION, MAX_NESTING,
};

/// The keywords of the language; none may be used as a declared name.
pub const KEYWORDS: &[&str] = &[
    "reward", "input", "param", "let", "success", "term", "shaping", "in", "from", "if", "then",
    "else", "and", "or", "not", "true", "false", "next",
];

pub use rewardc_diagnostics::{Diagnostic, Span};
