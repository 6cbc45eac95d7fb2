//! IR validation: the only way to obtain a [`ValidProgram`].
//!
//! Whatever produced a [`Program`] (the checker, or JSON from a pickle or a
//! file), a backend may rely on: node operands precede their users and are
//! in bounds, every node's type follows from its op and operands, input and
//! param indices exist, params depend only on constants and earlier params,
//! terms are scalar and success is bool; each state's old value is an input
//! of its name and type, its `init` is constant and its `next` of its type;
//! a machine's stages, edges, state and term fit together.

use crate::{
    BinaryOp, Node, NodeId, Op, Program, Source, Type, UnaryOp, Value, IR_VERSION, MAX_WIDTH,
};

/// What the backends need besides the program itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Offset of each param's lanes in the flat params array.
    pub param_offsets: Vec<usize>,
    /// Length of the flat params array.
    pub param_len: usize,
    /// Nodes needed per transition (reachable from a term, success or a
    /// state's `next`).
    pub live: Vec<bool>,
}

/// A program that passed [`validate`]. Immutable: it can only be read.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidProgram {
    program: Program,
    layout: Layout,
}

impl ValidProgram {
    pub fn program(&self) -> &Program {
        &self.program
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    pub fn into_program(self) -> Program {
        self.program
    }

    /// The default params as a flat array (see [`Layout::param_offsets`]).
    pub fn default_params(&self) -> Vec<f64> {
        self.program
            .params
            .iter()
            .flat_map(|p| p.default.lanes())
            .collect()
    }
}

/// The result type of a componentwise op over `types`: every vector among
/// them of one width (the result's), scalars broadcast.
fn broadcast(types: &[Type]) -> Option<Type> {
    let mut out = Type::Scalar;
    for &t in types {
        match (out, t) {
            (_, Type::Bool) => return None,
            (_, Type::Scalar) => {}
            (Type::Scalar, v) => out = v,
            (a, b) if a == b => {}
            _ => return None,
        }
    }
    Some(out)
}

/// The type a node must have given its op and its operands' types, or why it is ill-formed.
fn node_type(program: &Program, nodes: &[Node], node: &Node) -> Result<Type, String> {
    let ty = |id: NodeId| nodes[id as usize].ty;
    Ok(match &node.op {
        Op::Const { value } => value.ty(),
        Op::Input { index } => {
            program
                .inputs
                .get(*index as usize)
                .ok_or_else(|| format!("input {index} does not exist"))?
                .ty
        }
        Op::Param { index } => {
            program
                .params
                .get(*index as usize)
                .ok_or_else(|| format!("param {index} does not exist"))?
                .ty
        }
        Op::Unary { op, arg } => {
            let a = ty(*arg);
            match (op, a) {
                (UnaryOp::Not, Type::Bool) => Type::Bool,
                (_, _) if op.is_componentwise() && a.is_numeric() => a,
                (_, Type::Vec(_)) if op.is_reduction() => Type::Scalar,
                (UnaryOp::Finite, t) if t.is_numeric() => Type::Bool,
                (UnaryOp::QuatConj, Type::VEC4) => Type::VEC4,
                _ => return Err(format!("{op:?} of {a}")),
            }
        }
        Op::Binary { op, lhs, rhs } => {
            let (a, b) = (ty(*lhs), ty(*rhs));
            match op {
                _ if op.is_arithmetic() => {
                    broadcast(&[a, b]).ok_or_else(|| format!("{op:?} of {a} and {b}"))?
                }
                BinaryOp::Pow if (a, b) == (Type::Scalar, Type::Scalar) => Type::Scalar,
                _ if op.is_comparison() && (a, b) == (Type::Scalar, Type::Scalar) => Type::Bool,
                BinaryOp::And | BinaryOp::Or if (a, b) == (Type::Bool, Type::Bool) => Type::Bool,
                BinaryOp::Dot if a.is_vec() && a == b => Type::Scalar,
                BinaryOp::QuatMul if (a, b) == (Type::VEC4, Type::VEC4) => Type::VEC4,
                BinaryOp::QuatRotate if (a, b) == (Type::VEC4, Type::VEC3) => Type::VEC3,
                BinaryOp::QuatAngle if (a, b) == (Type::VEC4, Type::VEC4) => Type::Scalar,
                _ => return Err(format!("{op:?} of {a} and {b}")),
            }
        }
        Op::Select {
            cond,
            then,
            otherwise,
        } => {
            if ty(*cond) != Type::Bool || ty(*then) != ty(*otherwise) {
                return Err(format!(
                    "select of {} with arms {} and {}",
                    ty(*cond),
                    ty(*then),
                    ty(*otherwise)
                ));
            }
            ty(*then)
        }
        Op::Component { arg, axis } => {
            if !ty(*arg).is_vec() || *axis as usize >= ty(*arg).width() {
                return Err(format!("component {axis} of {}", ty(*arg)));
            }
            Type::Scalar
        }
        Op::MakeVec3 { x, y, z } => {
            if [ty(*x), ty(*y), ty(*z)] != [Type::Scalar; 3] {
                return Err("vec3 of non-scalars".into());
            }
            Type::VEC3
        }
        Op::Slice { arg, start, end } => {
            let a = ty(*arg);
            if !a.is_vec() || start >= end || *end as usize > a.width() {
                return Err(format!("slice {start}:{end} of {a}"));
            }
            Type::Vec(end - start)
        }
        Op::Concat { parts } => {
            let mut width = 0;
            for &p in parts {
                if !ty(p).is_numeric() {
                    return Err(format!("concatenation of {}", ty(p)));
                }
                width += ty(p).width();
            }
            Type::vec(width).ok_or_else(|| format!("concatenation of width {width}"))?
        }
        Op::Tolerance {
            x,
            lo,
            hi,
            margin,
            value_at_margin,
            ..
        } => {
            let (m, v) = (ty(*margin), ty(*value_at_margin));
            if (m, v) != (Type::Scalar, Type::Scalar) {
                return Err(format!("tolerance with margin {m} and value_at_margin {v}"));
            }
            let t = [ty(*x), ty(*lo), ty(*hi)];
            broadcast(&t).ok_or_else(|| format!("tolerance of {}, {} and {}", t[0], t[1], t[2]))?
        }
        Op::Norm { norm, arg, params } => {
            if !ty(*arg).is_numeric()
                || params.len() != norm.param_count()
                || params.iter().any(|&p| ty(p) != Type::Scalar)
            {
                return Err(format!(
                    "{norm:?} norm of {} with {} params",
                    ty(*arg),
                    params.len()
                ));
            }
            Type::Scalar
        }
    })
}

/// Whether `t` is a type a program may hold (a vector's width in range).
fn check_width(t: Type, what: &dyn Fn() -> String) -> Result<(), String> {
    match t {
        Type::Vec(n) if n == 0 || n as usize > MAX_WIDTH => Err(format!(
            "{} has width {n}; vectors have 1 to {MAX_WIDTH} components",
            what()
        )),
        _ => Ok(()),
    }
}

/// Checks `program` and computes its [`Layout`]. The error says what is malformed.
pub fn validate(program: Program) -> Result<ValidProgram, String> {
    if program.version != IR_VERSION {
        return Err(format!(
            "IR version {} is not supported (this build reads version {IR_VERSION})",
            program.version
        ));
    }
    let nodes = &program.nodes;
    // `constant[i]`: node i depends only on constants and params.
    let mut constant = Vec::with_capacity(nodes.len());
    for (i, node) in nodes.iter().enumerate() {
        let operands = node.op.operands();
        if let Some(&bad) = operands.iter().find(|&&o| o as usize >= i) {
            return Err(format!(
                "node {i} uses node {bad}, which does not precede it"
            ));
        }
        check_width(node.ty, &|| format!("node {i}"))?;
        if let Op::Const { value } = &node.op {
            check_width(value.ty(), &|| format!("the constant of node {i}"))?;
        }
        let want = node_type(&program, nodes, node).map_err(|e| format!("node {i}: {e}"))?;
        if want != node.ty {
            return Err(format!(
                "node {i} is declared {} but computes {want}",
                node.ty
            ));
        }
        let is_const = match node.op {
            Op::Input { .. } => false,
            _ => operands.iter().all(|&o| constant[o as usize]),
        };
        constant.push(is_const);
    }
    let in_bounds = |id: NodeId, what: &str| -> Result<&Node, String> {
        nodes
            .get(id as usize)
            .ok_or_else(|| format!("{what} refers to node {id}, which does not exist"))
    };
    let mut names = std::collections::HashSet::new();
    for input in &program.inputs {
        if !names.insert(input.name.as_str()) {
            return Err(format!("name `{}` is declared twice", input.name));
        }
        check_width(input.ty, &|| format!("input `{}`", input.name))?;
        if let Some(of) = input.prev_of {
            // A copy one step earlier of an input that is itself read one step
            // earlier would need the observation two steps back, which no host keeps.
            let ok = program.inputs.get(of as usize).is_some_and(|i| {
                i.ty == input.ty
                    && i.prev_of.is_none()
                    && !i.source.as_ref().is_some_and(Source::is_prev)
            });
            if !ok {
                return Err(format!(
                    "input `{}` is the previous state of input {of}, which does not fit",
                    input.name
                ));
            }
        }
        match &input.source {
            Some(Source::State) if !program.states.iter().any(|s| s.name == input.name) => {
                return Err(format!(
                    "input `{}` reads a state, but no state is named `{}`",
                    input.name, input.name
                ));
            }
            Some(Source::Episode { field }) if field.ty() != input.ty => {
                return Err(format!(
                    "input `{}` is {} but `episode.{}` is {}",
                    input.name,
                    input.ty,
                    field.name(),
                    field.ty()
                ));
            }
            _ => {}
        }
        if let Some(init) = input.init {
            if !matches!(input.source, Some(Source::Action { prev: true, .. })) {
                return Err(format!(
                    "input `{}` has an initial value but does not read `prev.action`",
                    input.name
                ));
            }
            let node = in_bounds(init, &format!("the init of input `{}`", input.name))?;
            if node.ty != input.ty || !constant[init as usize] {
                return Err(format!(
                    "the init of input `{}` is not a constant {}",
                    input.name, input.ty
                ));
            }
        }
        if let Some(r) = &input.range {
            // A vector's bounds may be scalars, the same for every component.
            let fits =
                |v: &Value| v.ty() == input.ty || (input.ty.is_vec() && v.ty() == Type::Scalar);
            if !fits(&r.lo) || !fits(&r.hi) {
                return Err(format!(
                    "range of input `{}` is not of its type",
                    input.name
                ));
            }
        }
    }
    let mut param_offsets = Vec::with_capacity(program.params.len());
    let mut param_len = 0;
    for (pi, p) in program.params.iter().enumerate() {
        if !names.insert(p.name.as_str()) {
            return Err(format!("name `{}` is declared twice", p.name));
        }
        check_width(p.ty, &|| format!("param `{}`", p.name))?;
        let node = in_bounds(p.value, &format!("param `{}`", p.name))?;
        if node.ty != p.ty || p.default.ty() != p.ty {
            return Err(format!(
                "param `{}` is declared {} but its value is not",
                p.name, p.ty
            ));
        }
        if !constant[p.value as usize] {
            return Err(format!("param `{}` depends on an input", p.name));
        }
        // A param's value may read only earlier params.
        let mut stack = vec![p.value];
        while let Some(id) = stack.pop() {
            if let Op::Param { index } = nodes[id as usize].op {
                if index as usize >= pi {
                    return Err(format!("param `{}` depends on a later param", p.name));
                }
            }
            stack.extend(nodes[id as usize].op.operands());
        }
        param_offsets.push(param_len);
        param_len += p.ty.width();
    }
    for l in &program.lets {
        if !names.insert(l.name.as_str()) {
            return Err(format!("name `{}` is declared twice", l.name));
        }
        if in_bounds(l.value, &format!("let `{}`", l.name))?.ty != l.ty {
            return Err(format!(
                "let `{}` is declared {} but its value is not",
                l.name, l.ty
            ));
        }
    }
    if let Some(s) = program.success {
        if in_bounds(s, "success")?.ty != Type::Bool {
            return Err("success is not bool".into());
        }
    }
    if program.terms.is_empty() {
        return Err("a program needs at least one term".into());
    }
    let mut term_names = std::collections::HashSet::new();
    for t in &program.terms {
        if !term_names.insert(t.name.as_str()) {
            return Err(format!("term `{}` is declared twice", t.name));
        }
        if let Some(phi) = t.potential {
            if in_bounds(phi, &format!("potential of term `{}`", t.name))?.ty != Type::Scalar {
                return Err(format!("potential of term `{}` is not scalar", t.name));
            }
        }
        if in_bounds(t.value, &format!("term `{}`", t.name))?.ty != Type::Scalar {
            return Err(format!("term `{}` is not scalar", t.name));
        }
    }
    validate_states(&program, &constant)?;
    validate_machines(&program)?;
    let mut live = vec![false; nodes.len()];
    let mut stack: Vec<NodeId> = program
        .terms
        .iter()
        .map(|t| t.value)
        .chain(program.success)
        .chain(program.states.iter().map(|s| s.next))
        .collect();
    while let Some(id) = stack.pop() {
        if !std::mem::replace(&mut live[id as usize], true) {
            stack.extend(nodes[id as usize].op.operands());
        }
    }
    Ok(ValidProgram {
        layout: Layout {
            param_offsets,
            param_len,
            live,
        },
        program,
    })
}

/// Each state: a name of its own, its old value an input of its name, type
/// and [`Source::State`] (so no two states share one), a constant `init`
/// and a `next` of its type.
fn validate_states(program: &Program, constant: &[bool]) -> Result<(), String> {
    let nodes = &program.nodes;
    for (k, s) in program.states.iter().enumerate() {
        if program.states[..k].iter().any(|o| o.name == s.name) {
            return Err(format!("state `{}` is declared twice", s.name));
        }
        check_width(s.ty, &|| format!("state `{}`", s.name))?;
        let slot = program.inputs.get(s.slot as usize).ok_or_else(|| {
            format!(
                "state `{}` reads input {}, which does not exist",
                s.name, s.slot
            )
        })?;
        if slot.name != s.name || slot.ty != s.ty || slot.source != Some(Source::State) {
            return Err(format!(
                "state `{}` reads input `{}`, which is not its old value (an input of its name and type from a state)",
                s.name, slot.name
            ));
        }
        for (what, id) in [("init", s.init), ("next", s.next)] {
            let node = nodes.get(id as usize).ok_or_else(|| {
                format!(
                    "the {what} of state `{}` refers to node {id}, which does not exist",
                    s.name
                )
            })?;
            if node.ty != s.ty {
                return Err(format!(
                    "the {what} of state `{}` is {}, but the state is {}",
                    s.name, node.ty, s.ty
                ));
            }
        }
        if !constant[s.init as usize] {
            return Err(format!(
                "the init of state `{}` depends on an input",
                s.name
            ));
        }
    }
    Ok(())
}

/// Each machine: stages (at least one, names unique), edges between them
/// with a bool guard and a scalar reward, a scalar state that starts at
/// stage 0, and a term named like the machine.
fn validate_machines(program: &Program) -> Result<(), String> {
    let nodes = &program.nodes;
    let ty = |id: NodeId, what: &dyn Fn() -> String| -> Result<Type, String> {
        nodes
            .get(id as usize)
            .map(|n| n.ty)
            .ok_or_else(|| format!("{} refers to node {id}, which does not exist", what()))
    };
    for (k, m) in program.machines.iter().enumerate() {
        if program.machines[..k].iter().any(|o| o.name == m.name) {
            return Err(format!("machine `{}` is declared twice", m.name));
        }
        if m.stages.is_empty() {
            return Err(format!("machine `{}` has no stage", m.name));
        }
        for (i, stage) in m.stages.iter().enumerate() {
            if m.stages[..i].iter().any(|o| o.name == stage.name) {
                return Err(format!(
                    "machine `{}` has two stages named `{}`",
                    m.name, stage.name
                ));
            }
            if let Some(p) = stage.pays {
                if ty(p, &|| format!("the reward of stage `{}`", stage.name))? != Type::Scalar {
                    return Err(format!(
                        "the reward of stage `{}` is not scalar",
                        stage.name
                    ));
                }
            }
        }
        for (i, e) in m.edges.iter().enumerate() {
            let stages = m.stages.len() as u32;
            if e.from >= stages || e.to >= stages {
                return Err(format!(
                    "edge {i} of machine `{}` joins stages {} and {}, of {stages}",
                    m.name, e.from, e.to
                ));
            }
            if ty(e.guard, &|| format!("the guard of edge {i}"))? != Type::Bool {
                return Err(format!(
                    "the guard of edge {i} of machine `{}` is not bool",
                    m.name
                ));
            }
            if let Some(p) = e.pays {
                if ty(p, &|| format!("the reward of edge {i}"))? != Type::Scalar {
                    return Err(format!(
                        "the reward of edge {i} of machine `{}` is not scalar",
                        m.name
                    ));
                }
            }
        }
        let state = program.states.get(m.state as usize).ok_or_else(|| {
            format!(
                "machine `{}` keeps its stage in state {}, which does not exist",
                m.name, m.state
            )
        })?;
        let starts_at_zero = matches!(
            &nodes[state.init as usize].op,
            Op::Const { value: Value::Scalar(x) } if x.to_bits() == 0
        );
        if state.ty != Type::Scalar || !starts_at_zero {
            return Err(format!(
                "machine `{}` keeps its stage in state `{}`, which is not a scalar starting at 0",
                m.name, state.name
            ));
        }
        if program
            .terms
            .get(m.term as usize)
            .is_none_or(|t| t.name != m.name)
        {
            return Err(format!(
                "machine `{}` pays through term {}, which is not named `{}`",
                m.name, m.term, m.name
            ));
        }
    }
    Ok(())
}

impl ValidProgram {
    /// Writes `value` into the lanes of param `index` in a flat params array.
    pub fn set_param(&self, params: &mut [f64], index: usize, value: &Value) {
        let off = self.layout.param_offsets[index];
        for (k, lane) in value.lanes().into_iter().enumerate() {
            params[off + k] = lane;
        }
    }
}
