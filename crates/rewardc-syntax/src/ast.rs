//! The abstract syntax tree. Every node carries the span of its source text.

use rewardc_diagnostics::Span;

#[derive(Debug, Clone, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A parsed `.reward` file.
#[derive(Debug, Clone, PartialEq)]
pub struct File {
    /// The name after `reward`.
    pub name: Ident,
    pub decls: Vec<Decl>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Decl {
    pub kind: DeclKind,
    /// The whole declaration.
    pub span: Span,
    /// The leading keyword.
    pub keyword_span: Span,
}

#[derive(Debug, Clone, PartialEq)]
#[allow(
    clippy::large_enum_variant,
    reason = "a file holds few declarations, built once, so the bytes `Input`'s inline range adds do not matter"
)]
pub enum DeclKind {
    Input {
        name: Ident,
        ty: Ident,
        range: Option<(Expr, Expr)>,
        source: Option<SourceRef>,
        /// `init EXPR` after the source: a `prev.action` input's value
        /// before an episode's first step.
        init: Option<Expr>,
    },
    Param {
        name: Ident,
        value: Expr,
    },
    Let {
        name: Ident,
        value: Expr,
    },
    Success {
        value: Expr,
    },
    Term {
        name: Ident,
        value: Expr,
    },
    /// `shaping NAME = PHI`: contributes `gamma * PHI(next) - PHI(prev)`.
    Shaping {
        name: Ident,
        value: Expr,
    },
    /// `state NAME: TYPE init EXPR next EXPR`.
    State {
        name: Ident,
        ty: Ident,
        init: Expr,
        next: Expr,
    },
    /// `machine NAME { ... }`: its stages and edges in file order.
    Machine {
        name: Ident,
        items: Vec<MachineItem>,
        /// The closing `}`.
        end: Span,
    },
}

/// A stage or an edge of a machine.
#[derive(Debug, Clone, PartialEq)]
pub enum MachineItem {
    /// `stage NAME [pays EXPR]`
    Stage {
        name: Ident,
        pays: Option<Expr>,
        /// The `stage` keyword.
        keyword_span: Span,
    },
    /// `FROM -> TO when GUARD [pays EXPR]`
    Edge {
        from: Ident,
        to: Ident,
        guard: Expr,
        pays: Option<Expr>,
    },
}

impl DeclKind {
    /// The declared name, if the declaration has one (`success` has none).
    pub fn name(&self) -> Option<&Ident> {
        match self {
            DeclKind::Input { name, .. }
            | DeclKind::Param { name, .. }
            | DeclKind::Let { name, .. }
            | DeclKind::Term { name, .. }
            | DeclKind::Shaping { name, .. }
            | DeclKind::State { name, .. }
            | DeclKind::Machine { name, .. } => Some(name),
            DeclKind::Success { .. } => None,
        }
    }

    /// Every expression the declaration holds, in source order (an input's
    /// range bounds and `init`, a state's `init` and `next`, a machine's
    /// rewards and guards).
    pub fn exprs(&self) -> Vec<&Expr> {
        match self {
            DeclKind::Input { range, init, .. } => range
                .iter()
                .flat_map(|(lo, hi)| [lo, hi])
                .chain(init.as_ref())
                .collect(),
            DeclKind::Param { value, .. }
            | DeclKind::Let { value, .. }
            | DeclKind::Success { value }
            | DeclKind::Term { value, .. }
            | DeclKind::Shaping { value, .. } => vec![value],
            DeclKind::State { init, next, .. } => vec![init, next],
            DeclKind::Machine { items, .. } => items
                .iter()
                .flat_map(|item| match item {
                    MachineItem::Stage { pays, .. } => pays.iter().collect::<Vec<_>>(),
                    MachineItem::Edge { guard, pays, .. } => {
                        std::iter::once(guard).chain(pays.iter()).collect()
                    }
                })
                .collect(),
        }
    }

    pub fn keyword(&self) -> &'static str {
        match self {
            DeclKind::Input { .. } => "input",
            DeclKind::Param { .. } => "param",
            DeclKind::Let { .. } => "let",
            DeclKind::Success { .. } => "success",
            DeclKind::Term { .. } => "term",
            DeclKind::Shaping { .. } => "shaping",
            DeclKind::State { .. } => "state",
            DeclKind::Machine { .. } => "machine",
        }
    }
}

/// The text of a `from` clause: `base`, `base.field` or `base[start:end]`,
/// each optionally after `prev.` (the observation before the step).
#[derive(Debug, Clone, PartialEq)]
pub struct SourceRef {
    /// The span of `prev.`, when the source is read before the step.
    pub prev: Option<Span>,
    pub base: Ident,
    pub field: Option<Ident>,
    pub slice: Option<(u64, u64)>,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnaryOp {
    Neg,
    Not,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinaryOp {
    Or,
    And,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinaryOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinaryOp::Or => "or",
            BinaryOp::And => "and",
            BinaryOp::Lt => "<",
            BinaryOp::Le => "<=",
            BinaryOp::Gt => ">",
            BinaryOp::Ge => ">=",
            BinaryOp::Eq => "==",
            BinaryOp::Ne => "!=",
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::Pow => "^",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    /// A number literal; `value` is infinite when the text overflows f64.
    Number {
        value: f64,
        text: String,
    },
    Bool(bool),
    Name(Ident),
    /// The name `success`, denoting the success predicate.
    Success,
    /// `base.member` with a member other than `x`, `y`, `z`: a machine's
    /// stage (`reach.grasped`, true while the machine is in it before the step).
    Member {
        base: Ident,
        member: Ident,
    },
    /// `next.NAME`, a state's value after the step, or `next.MACHINE.STAGE`.
    Next {
        name: Ident,
        member: Option<Ident>,
    },
    Unary {
        op: UnaryOp,
        arg: Box<Expr>,
    },
    Binary {
        op: BinaryOp,
        op_span: Span,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    If {
        cond: Box<Expr>,
        then: Box<Expr>,
        otherwise: Box<Expr>,
    },
    Call {
        func: Ident,
        args: Vec<Expr>,
    },
    Component {
        arg: Box<Expr>,
        axis: u8,
        axis_span: Span,
    },
    /// `arg[start]` (`end` is `None`) or the slice `arg[start:end]`; the
    /// integers as written (checked against the width by the checker).
    Index {
        arg: Box<Expr>,
        start: u64,
        end: Option<u64>,
        /// The brackets and what is between them.
        index_span: Span,
    },
}

impl Expr {
    /// Calls `f` on this expression and every expression inside it, parents
    /// before children, in source order. The recursion is as deep as the
    /// expression, which the parser bounds ([`crate::MAX_NESTING`]).
    pub fn walk<'e>(&'e self, f: &mut impl FnMut(&'e Expr)) {
        f(self);
        match &self.kind {
            ExprKind::Number { .. }
            | ExprKind::Bool(_)
            | ExprKind::Name(_)
            | ExprKind::Success
            | ExprKind::Member { .. }
            | ExprKind::Next { .. } => {}
            ExprKind::Unary { arg, .. }
            | ExprKind::Component { arg, .. }
            | ExprKind::Index { arg, .. } => arg.walk(f),
            ExprKind::Binary { lhs, rhs, .. } => {
                lhs.walk(f);
                rhs.walk(f);
            }
            ExprKind::If {
                cond,
                then,
                otherwise,
            } => {
                cond.walk(f);
                then.walk(f);
                otherwise.walk(f);
            }
            ExprKind::Call { args, .. } => args.iter().for_each(|a| a.walk(f)),
        }
    }
}
