//! The op table: every operation of the IR is one row, and everything a
//! stage needs to know about it is derived from that row.
//!
//! [`op_table!`] turns rows into an enum (with serde names and docs), its
//! `ALL` list, a `const fn kind()` (the classification the type rules and
//! the generators read) and a `const fn how()` (how each backend computes
//! it: the interpreter's evaluation, and each emit target's spelling). Each
//! row is a struct literal, so a row that lacks a piece does not compile:
//!
//! ```
//! use rewardc_ir::table::{Spelling, UnaryHow, UnaryKind};
//! rewardc_ir::op_table! {
//!     /// An op with every piece.
//!     #[derive(Debug, Clone, Copy)]
//!     pub enum Doubled: UnaryKind => UnaryHow {
//!         Twice {
//!             kind: UnaryKind::Componentwise,
//!             how: UnaryHow::Lane {
//!                 eval: |x| 2.0 * x,
//!                 py: Spelling::same("2.0 * {x}"),
//!             },
//!         },
//!     }
//! }
//! assert_eq!(Doubled::ALL.len(), 1);
//! ```
//!
//! ```compile_fail,E0063
//! use rewardc_ir::table::{Spelling, UnaryHow, UnaryKind};
//! rewardc_ir::op_table! {
//!     /// The same op without its emit targets' spelling: a compile error.
//!     #[derive(Debug, Clone, Copy)]
//!     pub enum Doubled: UnaryKind => UnaryHow {
//!         Twice {
//!             kind: UnaryKind::Componentwise,
//!             how: UnaryHow::Lane { eval: |x| 2.0 * x },
//!         },
//!     }
//! }
//! ```
//!
//! A [`Spelling`] names all three targets, so one without a target's
//! spelling does not compile either:
//!
//! ```compile_fail,E0063
//! let s = rewardc_ir::table::Spelling { jax: "jnp.exp({x})", numpy: "np.exp({x})" };
//! ```
//!
//! The libm functions have their own table, [`crate::ops::Libm`], whose
//! rows carry the C symbol the JIT imports and the three spellings.

/// An emit target: the array library the emitted Python module uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Target {
    /// `jax.numpy` (imported as `jnp`).
    Jax,
    /// `torch`.
    Torch,
    /// `numpy` (imported as `np`).
    Numpy,
}

impl Target {
    pub const ALL: [Target; 3] = [Target::Jax, Target::Torch, Target::Numpy];

    /// The name on the command line (`--target`).
    pub fn name(self) -> &'static str {
        match self {
            Target::Jax => "jax",
            Target::Torch => "torch",
            Target::Numpy => "numpy",
        }
    }

    pub fn from_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// How an op is written in each emit target: a Python expression template
/// whose placeholders (`{x}` for one operand, `{a}` and `{b}` for two) are
/// replaced by the operands' variable names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Spelling {
    pub jax: &'static str,
    pub torch: &'static str,
    pub numpy: &'static str,
}

impl Spelling {
    /// The same text in every target (operators, and the helpers every
    /// emitted module defines).
    pub const fn same(text: &'static str) -> Spelling {
        Spelling {
            jax: text,
            torch: text,
            numpy: text,
        }
    }

    /// The template for `target`.
    pub fn get(self, target: Target) -> &'static str {
        match target {
            Target::Jax => self.jax,
            Target::Torch => self.torch,
            Target::Numpy => self.numpy,
        }
    }
}

/// How a one-operand op applies to its operand's type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnaryKind {
    /// Lane by lane on a scalar or any vector; the result has its type.
    Componentwise,
    /// A vector to a scalar.
    Reduction,
    /// Its own typing rule (in `validate`).
    Other,
}

/// How a one-operand op is computed. The interpreter runs `eval`; the
/// emitted Python module writes `py` with `{x}` the operand (for `Reduce`
/// and `Map`, the operand with its lane axis: a scalar is given one).
#[derive(Debug, Clone, Copy)]
pub enum UnaryHow {
    /// `eval` on each lane; `py` applies to the whole array.
    Lane { eval: fn(f64) -> f64, py: Spelling },
    /// Each lane through the shared libm ([`crate::ops::Libm`]: its
    /// evaluation, symbol and spellings).
    Libm(crate::ops::Libm),
    /// A bool to a bool.
    Logic {
        eval: fn(bool) -> bool,
        py: Spelling,
    },
    /// The operand's lanes to one f64.
    Reduce {
        eval: fn(&[f64]) -> f64,
        py: Spelling,
    },
    /// The operand's lanes to the result's lanes.
    Map {
        eval: fn(&[f64], &mut [f64]),
        py: Spelling,
    },
}

/// How a two-operand op applies to its operands' types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinaryKind {
    /// Lane by lane with scalar broadcasting (`+ - * /`, `min`, `max`, `atan2`).
    Arithmetic,
    /// Two scalars to a bool, ordered (false when either is NaN).
    Comparison,
    /// Its own typing rule (in `validate`).
    Other,
}

/// How a two-operand op is computed; `py` spells it over `{a}` and `{b}`.
#[derive(Debug, Clone, Copy)]
pub enum BinaryHow {
    /// `eval` on each pair of lanes (a scalar broadcasting).
    Lane {
        eval: fn(f64, f64) -> f64,
        py: Spelling,
    },
    /// Each pair of lanes through the shared libm.
    Libm(crate::ops::Libm),
    /// Two scalars to a bool.
    Compare {
        eval: fn(f64, f64) -> bool,
        py: Spelling,
    },
    /// Two bools to a bool.
    Logic {
        eval: fn(bool, bool) -> bool,
        py: Spelling,
    },
    /// Both operands' lanes to the result's lanes.
    Map {
        eval: fn(&[f64], &[f64], &mut [f64]),
        py: Spelling,
    },
}

/// Declares an op enum from rows `Name { kind: K, how: H }`: the enum (its
/// attributes and each row's doc comment kept), `ALL` in row order,
/// `const fn kind()` and `const fn how()`.
#[macro_export]
macro_rules! op_table {
    (
        $(#[$meta:meta])*
        pub enum $Enum:ident : $Kind:ty => $How:ty {
            $(
                $(#[$doc:meta])*
                $Var:ident { kind: $kind:expr, how: $how:expr $(,)? }
            ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        pub enum $Enum {
            $( $(#[$doc])* $Var, )*
        }

        impl $Enum {
            /// Every op, in the table's order.
            pub const ALL: &'static [$Enum] = &[ $( $Enum::$Var, )* ];

            /// How the op applies to its operands' types.
            pub const fn kind(self) -> $Kind {
                match self {
                    $( $Enum::$Var => $kind, )*
                }
            }

            /// How each backend computes it.
            pub const fn how(self) -> $How {
                match self {
                    $( $Enum::$Var => $how, )*
                }
            }
        }
    };
}
