//! Which declarations a reward uses, from the names its expressions mention.
//!
//! A name is used when a term, `shaping` term or `success` mentions it, or a
//! used declaration does (a let's value, a param's value, an input's range).
//! This is done on the AST, not the IR: a `let` that only renames another
//! value shares its IR node, and a param used in an input's range leaves no
//! trace in the IR (the range is evaluated during checking).

use rewardc_syntax::ast::{self, DeclKind, Expr, ExprKind};
use std::collections::{BTreeSet, HashMap};

/// The key under which `success` is recorded.
pub const SUCCESS: &str = "success";

#[derive(Debug, Clone, Default)]
pub struct Usage {
    /// Names used, transitively, by a term or `success`.
    pub used: BTreeSet<String>,
    /// For each name, the declarations that mention it (by name; `success`
    /// for the success declaration).
    pub mentioned_by: HashMap<String, Vec<String>>,
}

impl Usage {
    pub fn of(file: &ast::File) -> Usage {
        let mut refs: HashMap<String, BTreeSet<String>> = HashMap::new();
        let mut roots = Vec::new();
        for decl in &file.decls {
            let (name, exprs): (String, Vec<&Expr>) = match &decl.kind {
                DeclKind::Input { name, .. } => (name.name.clone(), decl.kind.exprs()),
                DeclKind::Param { name, value } | DeclKind::Let { name, value } => {
                    (name.name.clone(), vec![value])
                }
                DeclKind::Term { name, value } => {
                    roots.push(name.name.clone());
                    (name.name.clone(), vec![value])
                }
                DeclKind::Shaping { name, value } => {
                    // `gamma * PHI(next) - PHI(prev)` reads the param `gamma`.
                    roots.push(name.name.clone());
                    roots.push("gamma".to_string());
                    (name.name.clone(), vec![value])
                }
                DeclKind::Success { value } => {
                    roots.push(SUCCESS.to_string());
                    (SUCCESS.to_string(), vec![value])
                }
                DeclKind::State { name, .. } => (name.name.clone(), decl.kind.exprs()),
                DeclKind::Machine { name, .. } => {
                    // A machine is a term: its reward.
                    roots.push(name.name.clone());
                    (name.name.clone(), decl.kind.exprs())
                }
            };
            let entry = refs.entry(name).or_default();
            for e in exprs {
                names_in(e, entry);
            }
        }
        let mut mentioned_by: HashMap<String, Vec<String>> = HashMap::new();
        for (user, names) in &refs {
            for n in names {
                mentioned_by
                    .entry(n.clone())
                    .or_default()
                    .push(user.clone());
            }
        }
        for users in mentioned_by.values_mut() {
            users.sort();
        }
        let mut used = BTreeSet::new();
        let mut stack = roots;
        while let Some(n) = stack.pop() {
            if used.insert(n.clone()) {
                if let Some(r) = refs.get(&n) {
                    stack.extend(r.iter().cloned());
                }
            }
        }
        Usage { used, mentioned_by }
    }

    pub fn is_used(&self, name: &str) -> bool {
        self.used.contains(name)
    }

    /// The declarations mentioning `name` (all of them unused when `name` is).
    pub fn users(&self, name: &str) -> &[String] {
        self.mentioned_by
            .get(name)
            .map(Vec::as_slice)
            .unwrap_or(&[])
    }
}

/// Every name `e` mentions (`success` included).
fn names_in(e: &Expr, out: &mut BTreeSet<String>) {
    e.walk(&mut |e| match &e.kind {
        ExprKind::Name(id)
        | ExprKind::Member { base: id, .. }
        | ExprKind::Next { name: id, .. } => {
            out.insert(id.name.clone());
        }
        ExprKind::Success => {
            out.insert(SUCCESS.to_string());
        }
        _ => {}
    });
}
