//! Grammar-aware `.reward` sources: well-formed, well-typed programs (every
//! declaration kind, states and reward machines among them, `next.` reads,
//! the previous action and the episode's sources, every operator and
//! built-in, keyword-prefixed names,
//! edge-value literals, comments and odd whitespace) and near-well-formed
//! ones (the same with a few token-level mutations).

use arbitrary::{Result, Unstructured};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ty {
    Scalar,
    Bool,
    Vec3,
}

const TYS: [Ty; 3] = [Ty::Scalar, Ty::Bool, Ty::Vec3];

/// What an expression may read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scope {
    /// A param's value or a range bound: literals and params.
    Const,
    /// A shaping potential: no input from `action` or `info`, nor anything
    /// computed from one.
    State,
    /// A let, term or success: anything declared before.
    Any,
}

struct Name {
    name: String,
    ty: Ty,
    constant: bool,
    /// Computed from the state only (may be read by a potential).
    state: bool,
}

/// A generated source and what the generator knows about it.
#[derive(Debug, Clone)]
pub struct Generated {
    pub text: String,
    /// The generator kept to the language's rules: the program must check.
    pub well_formed: bool,
    /// The declared `term` and `shaping` names, in order.
    pub terms: Vec<String>,
    pub success: bool,
}

/// Binding strength of an expression's outermost form, loosest first, as
/// in the grammar: an operand looser than its position needs parentheses.
const P_IF: u8 = 0;
const P_OR: u8 = 1;
const P_AND: u8 = 2;
const P_NOT: u8 = 3;
const P_CMP: u8 = 4;
const P_ADD: u8 = 5;
const P_MUL: u8 = 6;
const P_NEG: u8 = 7;
const P_POW: u8 = 8;
/// Literals: primary, but `1.x` is not a component access.
const P_LIT: u8 = 9;
/// Names, calls and parenthesized expressions.
const P_ATOM: u8 = 10;

struct Expr {
    text: String,
    prec: u8,
}

/// Literal spellings with edge values: huge, the largest finite, tiny
/// (rounds to 0), denormal, the smallest normal, many digits, leading zeros.
const LITERALS: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "0.5",
    "0.05",
    "10",
    "1e-3",
    "2.5E+2",
    "007",
    "1e308",
    "1.7976931348623157e308",
    "1e-400",
    "5e-324",
    "2.5e-310",
    "2.2250738585072014e-308",
    "123456789012345678901234567890",
    "0.1000000000000000055511151231257827",
    "710",
    "745.5",
];

const CALL1: &[&str] = &["abs", "sqrt", "exp", "log", "tanh", "step"];
const REDUCE1: &[&str] = &["norm", "norm1", "sum"];
const REDUCE2: &[&str] = &["dist", "dist1", "dot"];
const CMP: &[&str] = &["<", "<=", ">", ">=", "==", "!="];
/// Name stems, some starting with a keyword or spelled like a built-in or
/// an axis (all legal names).
const STEMS: &[&str] = &[
    "v",
    "iffy",
    "notx",
    "order",
    "android",
    "norm",
    "x",
    "_t",
    "then_",
    "in_",
    "successful",
];

/// Fragments the mutator inserts: keywords, punctuation, bad literals.
const TOKENS: &[&str] = &[
    "reward ",
    "input ",
    "param ",
    "let ",
    "success",
    "term ",
    "shaping ",
    " in ",
    " from ",
    "if ",
    " then ",
    " else ",
    " and ",
    " or ",
    "not ",
    "true",
    "false",
    "(",
    ")",
    ",",
    "+",
    "-",
    "*",
    "/",
    "^",
    "<",
    "==",
    "=",
    ":",
    "..",
    ".",
    ".x",
    "[",
    "]",
    "1e999",
    "1.",
    ".5",
    "vec3(",
    "clamp(",
    "undeclared",
    "scalar",
    "bool",
    "vec3",
    "gamma",
    "#",
    "\n",
    "\u{e9}",
    "\0",
    "achieved_goal",
    "action[0:3]",
    "info.k",
    "observation[2:1]",
    "state ",
    "machine ",
    "stage ",
    " init ",
    " next ",
    "next.",
    " when ",
    " pays ",
    "->",
    "{",
    "}",
    "prev.action[0:1]",
    "episode.step",
];

/// A state or machine declared so far, for `next.NAME` and `MACHINE.STAGE`.
struct Memory {
    name: String,
    /// A state's type; `None` for a machine.
    ty: Option<Ty>,
    stages: Vec<String>,
    /// Its update is being generated: `next.NAME` would be a cycle.
    updating: bool,
}

struct Gen<'a, 'b> {
    u: &'a mut Unstructured<'b>,
    names: Vec<Name>,
    memory: Vec<Memory>,
    success: bool,
    /// Set when an expression reads something that is not state.
    read_non_state: bool,
    /// Expression nodes left for the whole program.
    budget: usize,
    count: usize,
}

impl Gen<'_, '_> {
    fn fresh(&mut self) -> Result<String> {
        self.count += 1;
        Ok(format!("{}{}", self.u.choose(STEMS)?, self.count))
    }

    fn literal(&mut self) -> Result<String> {
        Ok(match self.u.int_in_range(0u8..=3)? {
            0 => self.u.int_in_range(0u32..=1000)?.to_string(),
            1 => format!(
                "{}.{}e{}",
                self.u.int_in_range(1u8..=9)?,
                self.u.int_in_range(0u32..=9999)?,
                self.u.int_in_range(-330i32..=307)?
            ),
            _ => (*self.u.choose(LITERALS)?).to_string(),
        })
    }

    /// A signed literal of `ty` for a range bound, as text and value.
    fn bound(&mut self) -> Result<(String, f64)> {
        let text = self.literal()?;
        let value: f64 = text.parse().expect("a literal parses as f64");
        Ok(if self.u.arbitrary()? {
            (format!("-{text}"), -value)
        } else {
            (text, value)
        })
    }

    /// `expr` in a position that binds at least as tightly as `prec`;
    /// sometimes in redundant parentheses.
    fn operand(&mut self, ty: Ty, depth: u8, scope: Scope, prec: u8) -> Result<String> {
        let e = self.expr(ty, depth, scope)?;
        Ok(if e.prec < prec || self.u.ratio(1, 10)? {
            format!("({})", e.text)
        } else {
            e.text
        })
    }

    /// `next.NAME` of a state of type `ty`, `MACHINE.STAGE` or
    /// `next.MACHINE.STAGE` (for a bool): a read of what persists across steps.
    fn memory_read(&mut self, ty: Ty) -> Result<Option<Expr>> {
        let fits: Vec<usize> = (0..self.memory.len())
            .filter(|&i| {
                let m = &self.memory[i];
                m.ty == Some(ty) || (m.ty.is_none() && ty == Ty::Bool)
            })
            .collect();
        if fits.is_empty() || !self.u.ratio(1, 3)? {
            return Ok(None);
        }
        let m = &self.memory[*self.u.choose(&fits)?];
        let next = !m.updating && self.u.arbitrary()?;
        let text = match (&m.ty, next) {
            (Some(_), _) if m.updating => return Ok(None),
            (Some(_), _) => format!("next.{}", m.name),
            (None, next) => {
                let stage = self.u.choose(&m.stages)?;
                let prefix = if next { "next." } else { "" };
                format!("{prefix}{}.{stage}", m.name)
            }
        };
        self.read_non_state = true;
        Ok(Some(Expr { text, prec: P_ATOM }))
    }

    fn leaf(&mut self, ty: Ty, scope: Scope) -> Result<Expr> {
        if scope == Scope::Any {
            if let Some(e) = self.memory_read(ty)? {
                return Ok(e);
            }
        }
        let visible: Vec<usize> = (0..self.names.len())
            .filter(|&i| {
                let n = &self.names[i];
                n.ty == ty
                    && match scope {
                        Scope::Const => n.constant,
                        Scope::State => n.state,
                        Scope::Any => true,
                    }
            })
            .collect();
        if !visible.is_empty() && self.u.ratio(2, 3)? {
            let n = &self.names[*self.u.choose(&visible)?];
            self.read_non_state |= !n.state;
            return Ok(Expr {
                text: n.name.clone(),
                prec: P_ATOM,
            });
        }
        Ok(match ty {
            Ty::Scalar => Expr {
                text: self.literal()?,
                prec: P_LIT,
            },
            Ty::Bool if scope == Scope::Any && self.success && self.u.arbitrary()? => {
                self.read_non_state = true;
                Expr {
                    text: "success".into(),
                    prec: P_ATOM,
                }
            }
            Ty::Bool => Expr {
                text: (if self.u.arbitrary()? { "true" } else { "false" }).into(),
                prec: P_ATOM,
            },
            Ty::Vec3 => Expr {
                text: format!(
                    "vec3({}, {}, {})",
                    self.literal()?,
                    self.literal()?,
                    self.literal()?
                ),
                prec: P_ATOM,
            },
        })
    }

    fn numeric(&mut self) -> Result<Ty> {
        Ok(if self.u.arbitrary()? {
            Ty::Vec3
        } else {
            Ty::Scalar
        })
    }

    fn expr(&mut self, ty: Ty, depth: u8, scope: Scope) -> Result<Expr> {
        if depth == 0 || self.budget == 0 || self.u.ratio(1, 3)? {
            return self.leaf(ty, scope);
        }
        self.budget -= 1;
        let d = depth - 1;
        let call = |text: String| Expr { text, prec: P_ATOM };
        Ok(match (ty, self.u.int_in_range(0u8..=8)?) {
            (_, 0) => {
                let c = self.expr(Ty::Bool, d, scope)?.text;
                let a = self.expr(ty, d, scope)?.text;
                let b = self.expr(ty, d, scope)?.text;
                Expr {
                    text: format!("if {c} then {a} else {b}"),
                    prec: P_IF,
                }
            }
            (_, 1) => call(format!("({})", self.expr(ty, d, scope)?.text)),
            (Ty::Scalar | Ty::Vec3, 2) => {
                // `+ -` and `* /`: the result is vec3 when either side is.
                let (lt, rt) = if ty == Ty::Vec3 {
                    match self.u.int_in_range(0u8..=2)? {
                        0 => (Ty::Vec3, Ty::Vec3),
                        1 => (Ty::Vec3, Ty::Scalar),
                        _ => (Ty::Scalar, Ty::Vec3),
                    }
                } else {
                    (Ty::Scalar, Ty::Scalar)
                };
                let (op, prec) =
                    *self
                        .u
                        .choose(&[("+", P_ADD), ("-", P_ADD), ("*", P_MUL), ("/", P_MUL)])?;
                let a = self.operand(lt, d, scope, prec)?;
                let b = self.operand(rt, d, scope, prec + 1)?;
                Expr {
                    text: format!("{a} {op} {b}"),
                    prec,
                }
            }
            (Ty::Scalar | Ty::Vec3, 3) => Expr {
                text: format!("-{}", self.operand(ty, d, scope, P_NEG)?),
                prec: P_NEG,
            },
            (Ty::Scalar | Ty::Vec3, 4) => {
                let f = *self.u.choose(CALL1)?;
                call(format!("{f}({})", self.expr(ty, d, scope)?.text))
            }
            (Ty::Scalar | Ty::Vec3, 5) => {
                // min, max, clamp: vec3 when any argument is.
                let three = self.u.arbitrary()?;
                let n = if three { 3 } else { 2 };
                let vec_at = if ty == Ty::Vec3 {
                    self.u.int_in_range(0..=n - 1)?
                } else {
                    usize::MAX
                };
                let mut args = Vec::new();
                for i in 0..n {
                    let t = if i == vec_at {
                        Ty::Vec3
                    } else if ty == Ty::Vec3 {
                        self.numeric()?
                    } else {
                        Ty::Scalar
                    };
                    args.push(self.expr(t, d, scope)?.text);
                }
                let f = if three {
                    "clamp"
                } else {
                    *self.u.choose(&["min", "max"])?
                };
                call(format!("{f}({})", args.join(", ")))
            }
            (Ty::Scalar, 6) => {
                if self.u.arbitrary()? {
                    let f = *self.u.choose(REDUCE1)?;
                    call(format!("{f}({})", self.expr(Ty::Vec3, d, scope)?.text))
                } else {
                    let f = *self.u.choose(REDUCE2)?;
                    let a = self.expr(Ty::Vec3, d, scope)?.text;
                    let b = self.expr(Ty::Vec3, d, scope)?.text;
                    call(format!("{f}({a}, {b})"))
                }
            }
            (Ty::Scalar, 7) => {
                let v = self.operand(Ty::Vec3, d, scope, P_ATOM)?;
                let axis = *self.u.choose(&["x", "y", "z"])?;
                call(format!("{v}.{axis}"))
            }
            (Ty::Scalar, _) => {
                // `^` is right associative.
                let a = self.operand(Ty::Scalar, d, scope, P_LIT)?;
                let b = self.operand(Ty::Scalar, d, scope, P_POW)?;
                Expr {
                    text: format!("{a} ^ {b}"),
                    prec: P_POW,
                }
            }
            (Ty::Vec3, _) => {
                let x = self.expr(Ty::Scalar, d, scope)?.text;
                let y = self.expr(Ty::Scalar, d, scope)?.text;
                let z = self.expr(Ty::Scalar, d, scope)?.text;
                call(format!("vec3({x}, {y}, {z})"))
            }
            (Ty::Bool, 2 | 3) => {
                let a = self.operand(Ty::Scalar, d, scope, P_ADD)?;
                let b = self.operand(Ty::Scalar, d, scope, P_ADD)?;
                let op = *self.u.choose(CMP)?;
                Expr {
                    text: format!("{a} {op} {b}"),
                    prec: P_CMP,
                }
            }
            (Ty::Bool, 4 | 5) => {
                let (op, prec) = *self.u.choose(&[("and", P_AND), ("or", P_OR)])?;
                let a = self.operand(Ty::Bool, d, scope, prec)?;
                let b = self.operand(Ty::Bool, d, scope, prec + 1)?;
                Expr {
                    text: format!("{a} {op} {b}"),
                    prec,
                }
            }
            (Ty::Bool, _) => Expr {
                text: format!("not {}", self.operand(Ty::Bool, d, scope, P_NOT)?),
                prec: P_NOT,
            },
        })
    }

    /// A top-level expression and whether it read only state.
    fn value(&mut self, ty: Ty, scope: Scope) -> Result<(String, bool)> {
        self.read_non_state = false;
        let depth = self.u.int_in_range(0u8..=6)?;
        let e = self.expr(ty, depth, scope)?;
        Ok((e.text, !self.read_non_state))
    }

    fn separator(&mut self) -> Result<&'static str> {
        Ok(*self.u.choose(&[
            "\n",
            "\n",
            "\n",
            " ",
            "\r\n",
            "\n\t",
            "\n# a comment \u{e9}\u{1d360}\n",
            "  # trailing\n",
        ])?)
    }

    fn input(&mut self, out: &mut String) -> Result<()> {
        let name = self.fresh()?;
        let ty = *self.u.choose(&TYS)?;
        out.push_str(&format!("input {name}: {}", type_name(ty)));
        if ty != Ty::Bool && self.u.arbitrary()? {
            let mut lo = Vec::new();
            let mut hi = Vec::new();
            let lanes = if ty == Ty::Vec3 { 3 } else { 1 };
            for _ in 0..lanes {
                let (mut a, mut b) = (self.bound()?, self.bound()?);
                if a.1 > b.1 {
                    std::mem::swap(&mut a, &mut b);
                }
                lo.push(a.0);
                hi.push(b.0);
            }
            if ty == Ty::Vec3 {
                out.push_str(&format!(
                    " in vec3({}) .. vec3({})",
                    lo.join(", "),
                    hi.join(", ")
                ));
            } else {
                out.push_str(&format!(" in {} .. {}", lo[0], hi[0]));
            }
        }
        let mut state = true;
        if self.u.arbitrary()? {
            let at = self.u.int_in_range(0u8..=20)?;
            let width = if ty == Ty::Vec3 { 3 } else { 1 };
            let choice = self.u.int_in_range(0u8..=5)?;
            let source = match (ty, choice) {
                (Ty::Vec3, 0) => "achieved_goal".to_string(),
                (Ty::Vec3, 1) => "desired_goal".to_string(),
                (Ty::Bool, 4) => "episode.terminated".to_string(),
                (Ty::Bool, 5) => "episode.truncated".to_string(),
                (Ty::Bool, _) | (Ty::Scalar, 0 | 1) => "info.is_success".to_string(),
                (Ty::Scalar, 5) => "episode.step".to_string(),
                (_, 2) => format!("observation[{at}:{}]", at + width),
                (_, 4) => format!("prev.action[{at}:{}]", at + width),
                _ => format!("action[{at}:{}]", at + width),
            };
            state = !["action", "info", "prev.action", "episode"]
                .iter()
                .any(|p| source.starts_with(p));
            out.push_str(&format!(" from {source}"));
            if source.starts_with("prev.action") && self.u.arbitrary()? {
                let (init, _) = self.value(ty, Scope::Const)?;
                out.push_str(&format!(" init {init}"));
            }
        }
        self.names.push(Name {
            name,
            ty,
            constant: false,
            state,
        });
        Ok(())
    }

    /// `state NAME: TYPE init EXPR next EXPR`, its update reading its old value.
    fn state(&mut self, out: &mut String) -> Result<()> {
        let name = self.fresh()?;
        let ty = *self.u.choose(&TYS)?;
        let (init, _) = self.value(ty, Scope::Const)?;
        self.names.push(Name {
            name: name.clone(),
            ty,
            constant: false,
            state: false,
        });
        self.memory.push(Memory {
            name: name.clone(),
            ty: Some(ty),
            stages: Vec::new(),
            updating: true,
        });
        let (next, _) = self.value(ty, Scope::Any)?;
        self.memory.last_mut().expect("just pushed").updating = false;
        out.push_str(&format!(
            "state {name}: {} init {init} next {next}",
            type_name(ty)
        ));
        Ok(())
    }

    /// `machine NAME { ... }` with one to three stages and edges between
    /// them (no two with the same ends); returns its name (its term's).
    fn machine(&mut self, out: &mut String) -> Result<String> {
        let name = self.fresh()?;
        let stages: Vec<String> = (0..self.u.int_in_range(1..=3)?)
            .map(|k| format!("s{k}"))
            .collect();
        self.memory.push(Memory {
            name: name.clone(),
            ty: None,
            stages: stages.clone(),
            updating: true,
        });
        out.push_str(&format!("machine {name} {{"));
        for stage in &stages {
            out.push_str(self.separator()?);
            out.push_str(&format!("stage {stage}"));
            if self.u.arbitrary()? {
                let (pays, _) = self.value(Ty::Scalar, Scope::Any)?;
                out.push_str(&format!(" pays {pays}"));
            }
        }
        let mut ends = Vec::new();
        for _ in 0..self.u.int_in_range(0..=3)? {
            let (from, to) = (
                self.u.choose(&stages)?.clone(),
                self.u.choose(&stages)?.clone(),
            );
            if ends.contains(&(from.clone(), to.clone())) {
                continue;
            }
            ends.push((from.clone(), to.clone()));
            let (guard, _) = self.value(Ty::Bool, Scope::Any)?;
            out.push_str(self.separator()?);
            out.push_str(&format!("{from} -> {to} when {guard}"));
            if self.u.arbitrary()? {
                let (pays, _) = self.value(Ty::Scalar, Scope::Any)?;
                out.push_str(&format!(" pays {pays}"));
            }
        }
        out.push_str(self.separator()?);
        out.push('}');
        self.memory.last_mut().expect("just pushed").updating = false;
        Ok(name)
    }
}

fn type_name(ty: Ty) -> &'static str {
    match ty {
        Ty::Scalar => "scalar",
        Ty::Bool => "bool",
        Ty::Vec3 => "vec3",
    }
}

/// A program: well-formed, or (when `mutate`) with a few mutations.
pub fn program(u: &mut Unstructured<'_>, mutate: bool) -> Result<Generated> {
    let mut g = Gen {
        u,
        names: Vec::new(),
        memory: Vec::new(),
        success: false,
        read_non_state: false,
        budget: 120,
        count: 0,
    };
    let mut out = format!("reward {}", g.fresh()?);
    for _ in 0..g.u.int_in_range(0..=4)? {
        out.push_str(g.separator()?);
        g.input(&mut out)?;
    }
    let shaping = g.u.ratio(1, 3)?;
    if shaping {
        out.push_str(g.separator()?);
        out.push_str(&format!(
            "param gamma = 0.{}",
            g.u.int_in_range(0u32..=999)?
        ));
        g.names.push(Name {
            name: "gamma".into(),
            ty: Ty::Scalar,
            constant: true,
            state: true,
        });
    }
    for _ in 0..g.u.int_in_range(0..=3)? {
        let name = g.fresh()?;
        let ty = *g.u.choose(&TYS)?;
        let (value, _) = g.value(ty, Scope::Const)?;
        out.push_str(g.separator()?);
        out.push_str(&format!("param {name} = {value}"));
        g.names.push(Name {
            name,
            ty,
            constant: true,
            state: true,
        });
    }
    let mut terms = Vec::new();
    let decls = g.u.int_in_range(1..=8)?;
    for i in 0..decls {
        out.push_str(g.separator()?);
        // The last declaration is a term if there is none yet.
        let kind = if i + 1 == decls && terms.is_empty() {
            0
        } else {
            g.u.int_in_range(0u8..=6)?
        };
        match kind {
            0 | 1 => {
                let name = g.fresh()?;
                let (value, state) = g.value(Ty::Scalar, Scope::Any)?;
                out.push_str(&format!("term {name} = {value}"));
                terms.push(name.clone());
                g.names.push(Name {
                    name,
                    ty: Ty::Scalar,
                    constant: false,
                    state,
                });
            }
            2 if shaping => {
                // A potential reads state only; no other name reads it.
                let name = g.fresh()?;
                let (value, _) = g.value(Ty::Scalar, Scope::State)?;
                out.push_str(&format!("shaping {name} = {value}"));
                terms.push(name);
            }
            3 if !g.success => {
                let (value, _) = g.value(Ty::Bool, Scope::Any)?;
                out.push_str(&format!("success {value}"));
                g.success = true;
            }
            5 => g.state(&mut out)?,
            6 => {
                let name = g.machine(&mut out)?;
                terms.push(name);
            }
            _ => {
                let name = g.fresh()?;
                let ty = *g.u.choose(&TYS)?;
                let (value, state) = g.value(ty, Scope::Any)?;
                out.push_str(&format!("let {name} = {value}"));
                g.names.push(Name {
                    name,
                    ty,
                    constant: false,
                    state,
                });
            }
        }
    }
    out.push_str(g.separator()?);
    let success = g.success;
    let well_formed = !mutate;
    if mutate {
        for _ in 0..g.u.int_in_range(1..=3)? {
            mutate_text(g.u, &mut out)?;
        }
    }
    Ok(Generated {
        text: out,
        well_formed,
        terms,
        success,
    })
}

/// The char boundary at or before `at`.
fn floor(text: &str, mut at: usize) -> usize {
    at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

/// A char boundary of `text` chosen by `u`.
fn boundary(u: &mut Unstructured<'_>, text: &str) -> Result<usize> {
    Ok(floor(text, u.int_in_range(0..=text.len())?))
}

/// One token-level mutation: delete, insert, duplicate or move a piece.
fn mutate_text(u: &mut Unstructured<'_>, text: &mut String) -> Result<()> {
    let a = boundary(u, text)?;
    let b = boundary(u, text)?;
    let (lo, hi) = (a.min(b), a.max(b));
    match u.int_in_range(0u8..=3)? {
        0 => {
            let end = floor(text, hi.min(lo + 12));
            text.replace_range(lo..end, "");
        }
        1 => text.insert_str(a, u.choose(TOKENS)?),
        2 => {
            let piece = text[lo..hi].to_string();
            let at = boundary(u, text)?;
            text.insert_str(at, &piece);
        }
        _ => {
            // Swap two lines: declarations out of order.
            let mut lines: Vec<&str> = text.split('\n').collect();
            let (i, j) = (u.choose_index(lines.len())?, u.choose_index(lines.len())?);
            lines.swap(i, j);
            *text = lines.join("\n");
        }
    }
    Ok(())
}
