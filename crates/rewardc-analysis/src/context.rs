//! What every lint pass sees: the program, its spans and source, the
//! interval analysis and the dependency facts, computed once.

use crate::analysis::{analyze_with, ParamValues, Ranges};
use crate::deps::Deps;
use crate::fmt;
use crate::interval::Interval;
use crate::machines::MachineFacts;
use crate::usage::Usage;
use crate::LintConfig;
use rewardc_check::{Checked, SourceMap};
use rewardc_diagnostics::{SourceFile, Span};
use rewardc_ir::{NodeId, Program, Source};
use rewardc_syntax::ast;
use std::collections::HashMap;

pub struct Context<'a> {
    pub file: &'a ast::File,
    pub program: &'a Program,
    pub map: &'a SourceMap,
    pub source: &'a SourceFile,
    pub config: &'a LintConfig,
    /// The analysis with every param at its default.
    pub ranges: Ranges,
    /// The analysis with every param unknown: what holds for any override.
    pub any_params: Ranges,
    pub deps: Deps,
    pub usage: Usage,
    /// Every reward machine, with its sites and what the analysis says of it.
    pub machines: Vec<MachineFacts<'a>>,
    /// Every expression of the AST by its span, to find where a node's
    /// operands are written (an IR operand that is a name has the span of
    /// its declaration, not of its use).
    exprs: HashMap<(usize, usize), Vec<&'a ast::Expr>>,
}

/// Where and how an operand of a node is written.
#[derive(Debug, Clone)]
pub struct Operand {
    pub span: Span,
    /// The source text, e.g. `(h - 0.6)`.
    pub text: String,
    /// The same without one pair of enclosing parentheses, to quote inside
    /// a call: `abs(h - 0.6)`.
    pub bare: String,
}

/// The longest excerpt of source a message quotes.
const SNIPPET: usize = 40;

impl<'a> Context<'a> {
    pub fn new(
        file: &'a ast::File,
        checked: &'a Checked,
        source: &'a SourceFile,
        config: &'a LintConfig,
    ) -> Context<'a> {
        let program = checked.program.program();
        let ranges = analyze_with(&checked.program, ParamValues::Defaults);
        Context {
            file,
            program,
            map: &checked.source_map,
            source,
            config,
            machines: MachineFacts::of(program, file, &ranges),
            ranges,
            any_params: analyze_with(&checked.program, ParamValues::Unknown),
            deps: Deps::of(program),
            usage: Usage::of(file),
            exprs: index_exprs(file),
        }
    }

    /// Operand `k` of node `id`, as written at the node (falling back to
    /// the node itself when the source does not show it).
    pub fn operand(&self, id: NodeId, k: usize) -> Operand {
        use rewardc_ir::Op;
        let node = &self.program.nodes[id as usize];
        let span = self.node_span(id);
        let at = self
            .exprs
            .get(&(span.start, span.end))
            .into_iter()
            .flatten()
            .find_map(|e| {
                use ast::ExprKind as K;
                match (&node.op, &e.kind) {
                    (Op::Unary { .. }, K::Call { args, .. }) if args.len() == 1 && k == 0 => {
                        Some(args[0].span)
                    }
                    (Op::Unary { .. }, K::Unary { arg, .. }) if k == 0 => Some(arg.span),
                    (Op::Binary { .. }, K::Binary { lhs, rhs, .. }) => {
                        [lhs.span, rhs.span].get(k).copied()
                    }
                    (
                        Op::Select { .. },
                        K::If {
                            cond,
                            then,
                            otherwise,
                        },
                    ) => [cond.span, then.span, otherwise.span].get(k).copied(),
                    _ => None,
                }
            });
        let span = at.unwrap_or_else(|| {
            // An operand written inside the node is shown where it is.
            let own = node
                .op
                .operands()
                .get(k)
                .map(|&o| self.node_span(o))
                .unwrap_or(span);
            if span.start <= own.start && own.end <= span.end {
                own
            } else {
                span
            }
        });
        let text = self.snippet(span);
        let bare = match text.strip_prefix('(').and_then(|r| r.strip_suffix(')')) {
            // Only when the two parentheses match each other: not `(a) * (b)`.
            Some(inner) if balanced(inner) => inner.to_string(),
            _ => text.clone(),
        };
        Operand { span, text, bare }
    }

    /// The source text of `span` on one line, shortened to a readable excerpt.
    pub fn snippet(&self, span: Span) -> String {
        let text = self.source.text.get(span.start..span.end).unwrap_or("");
        let one_line: String = text.split_whitespace().collect::<Vec<_>>().join(" ");
        if one_line.chars().count() > SNIPPET {
            let cut: String = one_line.chars().take(SNIPPET - 3).collect();
            format!("{}...", cut.trim_end())
        } else {
            one_line
        }
    }

    /// Whether node `id` is one the checker made to lower a machine (its
    /// stage tests, the selects of its next stage and of its reward), which
    /// the source shows only as the machine's name.
    pub fn is_machine_internal(&self, id: NodeId) -> bool {
        let span = self.node_span(id);
        self.machines.iter().any(|m| m.name_span == span)
    }

    pub fn node_span(&self, id: NodeId) -> Span {
        self.map.nodes.get(id as usize).copied().unwrap_or_default()
    }

    /// The source text a node came from, e.g. `dist(achieved, goal)`.
    pub fn node_text(&self, id: NodeId) -> String {
        self.snippet(self.node_span(id))
    }

    /// The name under which a user knows input `index` (a previous-state
    /// copy made for a `shaping` potential is named after its original).
    pub fn input_name(&self, index: u32) -> &str {
        let input = &self.program.inputs[index as usize];
        match input.prev_of {
            Some(of) => &self.program.inputs[of as usize].name,
            None => &input.name,
        }
    }

    pub fn input_source(&self, index: u32) -> Option<&Source> {
        self.program.inputs[index as usize].source.as_ref()
    }

    /// Inputs of a program read from the desired goal: a goal-conditioned
    /// reward, the kind HER relabels.
    pub fn is_goal_conditioned(&self) -> bool {
        self.program
            .inputs
            .iter()
            .any(|i| i.source == Some(Source::DesiredGoal))
    }

    /// The terms that read `success`: the success signal, e.g. the sparse
    /// `if success then 0 else -1`.
    pub fn success_terms(&self) -> Vec<usize> {
        (0..self.program.terms.len())
            .filter(|&k| self.deps.node(self.program.terms[k].value).success)
            .collect()
    }

    /// Whether term `k` is a `shaping` term (potential-based by construction).
    pub fn is_shaping(&self, k: usize) -> bool {
        self.program.terms[k].potential.is_some()
    }

    pub fn term_range(&self, k: usize) -> Interval {
        self.ranges.terms[k]
    }

    /// "`name` = 0.05, `w` = vec3(10, 5, 1)": the default values of the
    /// params node `id` reads, for messages that hold only with them.
    pub fn param_defaults(&self, id: NodeId) -> Option<String> {
        let params = &self.deps.node(id).params;
        if params.is_empty() {
            return None;
        }
        let list: Vec<String> = params
            .iter()
            .map(|&p| {
                let p = &self.program.params[p as usize];
                format!("`{}` = {}", p.name, value(&p.default))
            })
            .collect();
        Some(list.join(", "))
    }

    /// A note that a finding depends on default param values, if it does.
    pub fn defaults_note(&self, id: NodeId) -> Option<String> {
        self.param_defaults(id)
            .map(|d| format!("this holds with the default params ({d}); an override may change it"))
    }

    /// "`d` is in [0, 1.208]": the range of operand `k` of node `id`.
    pub fn describe(&self, id: NodeId, k: usize) -> String {
        let o = self.program.nodes[id as usize].op.operands()[k];
        format!("`{}` is {}", self.operand(id, k).bare, self.value_text(o))
    }

    /// "in [0, 1.208]", "always 0.05", "x in [..], y in [..], z in [..]".
    pub fn value_text(&self, id: NodeId) -> String {
        use crate::analysis::AbstractValue as A;
        match self.ranges.node(id) {
            A::Scalar(i) if i.is_empty() => (if i.nan {
                "always NaN"
            } else {
                "never computed"
            })
            .to_string(),
            A::Scalar(i) if i.is_point() && !i.nan => format!("always {}", fmt::num(i.lo)),
            A::Scalar(i) => format!("in {}", fmt::range(i)),
            A::Bool(b) => match b.constant() {
                Some(c) => format!("always {c}"),
                None => "either true or false".into(),
            },
            A::Vec(l) => {
                // A vec3 by its axes, wider vectors by index.
                let lanes: Vec<String> = l
                    .iter()
                    .enumerate()
                    .map(|(k, i)| match (l.len(), k) {
                        (3, _) => format!("{} in {}", ["x", "y", "z"][k], fmt::range(i)),
                        _ => format!("[{k}] in {}", fmt::range(i)),
                    })
                    .collect();
                lanes.join(", ")
            }
        }
    }

    /// The primary span of term `k`: its name.
    pub fn term_span(&self, k: usize) -> Span {
        self.map.terms[k]
    }

    pub fn term_name(&self, k: usize) -> &str {
        &self.program.terms[k].name
    }

    /// The declaration span of input `index` (its name).
    pub fn input_span(&self, index: u32) -> Span {
        self.map
            .inputs
            .get(index as usize)
            .copied()
            .unwrap_or_default()
    }
}

/// A constant as the language writes it.
pub fn value(v: &rewardc_ir::Value) -> String {
    match v {
        rewardc_ir::Value::Scalar(x) => fmt::num(*x),
        rewardc_ir::Value::Bool(b) => b.to_string(),
        rewardc_ir::Value::Vec(l) => {
            let lanes: Vec<String> = l.iter().map(|&x| fmt::num(x)).collect();
            format!("vec{}({})", l.len(), lanes.join(", "))
        }
    }
}

impl Context<'_> {
    /// Notes on why a condition has the value it has: the ranges of the two
    /// sides of each comparison in it (through `not`, `and`, `or`).
    pub fn explain_condition(&self, id: NodeId) -> Vec<String> {
        use rewardc_ir::{BinaryOp, Op, UnaryOp};
        let mut notes = Vec::new();
        let mut stack = vec![id];
        while let Some(n) = stack.pop() {
            if notes.len() >= 4 {
                break;
            }
            match self.program.nodes[n as usize].op {
                Op::Binary { op, lhs, rhs } if op.is_comparison() => {
                    // A literal needs no description.
                    let mut sides: Vec<String> = Vec::new();
                    for (k, side) in [lhs, rhs].into_iter().enumerate() {
                        let d = self.describe(n, k);
                        if !matches!(self.program.nodes[side as usize].op, Op::Const { .. })
                            && !sides.contains(&d)
                        {
                            sides.push(d);
                        }
                    }
                    let note = sides.join(", and ");
                    if !sides.is_empty() && !notes.contains(&note) {
                        notes.push(note);
                    }
                }
                Op::Binary {
                    op: BinaryOp::And | BinaryOp::Or,
                    lhs,
                    rhs,
                } => {
                    stack.push(rhs);
                    stack.push(lhs);
                }
                Op::Unary {
                    op: UnaryOp::Not,
                    arg,
                } => stack.push(arg),
                _ => {}
            }
        }
        notes
    }
}

/// Whether every `)` in `s` closes a `(` in `s`.
fn balanced(s: &str) -> bool {
    let mut depth = 0i32;
    for c in s.chars() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            _ => {}
        }
        if depth < 0 {
            return false;
        }
    }
    depth == 0
}

/// Every expression in `file`, by span.
fn index_exprs(file: &ast::File) -> HashMap<(usize, usize), Vec<&ast::Expr>> {
    use ast::ExprKind as K;
    let mut map: HashMap<(usize, usize), Vec<&ast::Expr>> = HashMap::new();
    let mut stack: Vec<&ast::Expr> = Vec::new();
    for decl in &file.decls {
        stack.extend(decl.kind.exprs());
    }
    while let Some(e) = stack.pop() {
        map.entry((e.span.start, e.span.end)).or_default().push(e);
        match &e.kind {
            K::Number { .. }
            | K::Bool(_)
            | K::Name(_)
            | K::Success
            | K::Member { .. }
            | K::Next { .. } => {}
            K::Unary { arg, .. } | K::Component { arg, .. } | K::Index { arg, .. } => {
                stack.push(arg)
            }
            K::Binary { lhs, rhs, .. } => stack.extend([&**lhs, &**rhs]),
            K::If {
                cond,
                then,
                otherwise,
            } => stack.extend([&**cond, &**then, &**otherwise]),
            K::Call { args, .. } => stack.extend(args.iter()),
        }
    }
    map
}
