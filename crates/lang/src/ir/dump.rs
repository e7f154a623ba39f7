//! The IR's text form: a header of settings, one line per computed node, one per term.
//!
//! Constants are written inline where they are used rather than as lines of
//! their own, so the dump reads like the formulas it came from.

use super::node::{Handle, Node, NodeData};
use super::{Program, ShapingOrigin, TermDef};
use crate::check::{Form, Ty};
use std::fmt::Write;

/// A number as the dump shows it: shortest round-trip form, exponent for
/// very large or very small magnitudes.
pub fn number(x: f64) -> String {
    let magnitude = x.abs();
    if x == 0.0 || (1e-4..1e15).contains(&magnitude) || !x.is_finite() {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn ty(t: Ty) -> String {
    match t {
        Ty::Scalar => "scalar".into(),
        Ty::Vector(n) => format!("vec{n}"),
    }
}

/// Display numbers: computed nodes are numbered from 0 in order, constants
/// are not numbered (they are written where they are used).
struct Names<'p> {
    nodes: &'p [NodeData],
    display: Vec<u32>,
}

impl<'p> Names<'p> {
    fn new(nodes: &'p [NodeData]) -> Self {
        let mut next = 0;
        let display = nodes
            .iter()
            .map(|n| {
                let this = next;
                if !matches!(n.node, Node::Const(_) | Node::ConstVec(_)) {
                    next += 1;
                }
                this
            })
            .collect();
        Names { nodes, display }
    }

    /// How an operand is written: `%3`, or the constant itself.
    fn operand(&self, h: Handle) -> String {
        match &self.nodes[h.index()].node {
            Node::Const(c) => number(c.0),
            Node::ConstVec(v) => {
                let parts: Vec<String> = v.iter().map(|c| number(c.0)).collect();
                format!("[{}]", parts.join(", "))
            }
            _ => format!("%{}", self.display[h.index()]),
        }
    }
}

fn components(list: &[u16], names: Option<&Vec<String>>) -> String {
    let parts: Vec<String> = list
        .iter()
        .map(|&c| match names {
            Some(names) => names[c as usize].clone(),
            None => c.to_string(),
        })
        .collect();
    parts.join(", ")
}

fn node_text(program: &Program, names: &Names, data: &NodeData) -> Option<String> {
    let op = |h: Handle| names.operand(h);
    Some(match &data.node {
        Node::Const(_) | Node::ConstVec(_) => return None,
        Node::Load {
            signal,
            components: list,
        } => {
            let info = &program.signals[signal.index()];
            let whole =
                list.len() == info.width && list.iter().enumerate().all(|(i, &c)| c as usize == i);
            if whole {
                format!("load {}", info.name)
            } else {
                format!(
                    "load {}[{}]",
                    info.name,
                    components(list, info.component_names.as_ref())
                )
            }
        }
        Node::Pick {
            src,
            components: list,
        } => format!("pick {}[{}]", op(*src), components(list, None)),
        Node::Pack(parts) => {
            let parts: Vec<String> = parts.iter().map(|&p| op(p)).collect();
            format!("pack {}", parts.join(", "))
        }
        Node::Unary(u, x) => format!("{} {}", u.name(), op(*x)),
        Node::Binary(b, x, y) => format!("{} {}, {}", b.name(), op(*x), op(*y)),
        Node::Select(c, a, b) => format!("select {}, {}, {}", op(*c), op(*a), op(*b)),
        Node::Reduce(r, x) => format!("{} {}", r.name(), op(*x)),
        Node::Prev { of, lag } => format!("prev {}, {lag}", op(*of)),
        Node::Recur { state, lag } => {
            format!("recur {}, {lag}", program.states[*state as usize].name)
        }
        Node::Param(k) => match program.params.get(*k as usize) {
            Some(p) => format!("factor {}", p.name),
            None => format!("factor #{k}"),
        },
    })
}

fn header(program: &Program, out: &mut String) {
    let origin = match program.shaping_origin {
        ShapingOrigin::Default => "default",
        ShapingOrigin::Spec => "set by the spec",
        ShapingOrigin::Override => "set on the command line",
    };
    let _ = writeln!(out, "env {}", program.env);
    let _ = writeln!(out, "shaping {} ({origin})", program.shaping.keyword());
    let _ = writeln!(out, "gamma_s {}", number(program.gamma_s));
    match program.dt {
        Some(dt) => {
            let name = &program.signals[dt.index()].name;
            let _ = writeln!(out, "reward weights scaled by {name}");
        }
        None => {
            let _ = writeln!(out, "reward weights not scaled");
        }
    }
    if let Some(done) = program.done {
        let name = &program.signals[done.index()].name;
        let _ = writeln!(out, "potentials zero when {name}");
    }
    let _ = writeln!(out, "only_positive {}", program.only_positive);
    for p in &program.params {
        let _ = writeln!(
            out,
            "constant {} = {}, times {}",
            p.name,
            number(p.value),
            p.schedule.text()
        );
    }
}

/// A scaled weight says so: the program differs from the spec's.
fn weight_text(def: &TermDef) -> String {
    if def.scale == 1.0 {
        number(def.weight)
    } else {
        format!("{} (scaled x{})", number(def.weight), number(def.scale))
    }
}

pub fn dump(program: &Program) -> String {
    let mut out = String::new();
    header(program, &mut out);
    out.push('\n');
    let names = Names::new(&program.nodes);
    for (i, data) in program.nodes.iter().enumerate() {
        if let Some(text) = node_text(program, &names, data) {
            let _ = writeln!(out, "%{} = {text} : {}", names.display[i], ty(data.ty));
        }
    }
    for state in &program.states {
        let _ = writeln!(out, "state {} = {}", state.name, names.operand(state.value));
    }
    out.push('\n');
    let name_width = program
        .terms
        .iter()
        .map(|t| t.name.len())
        .max()
        .unwrap_or(0);
    let weights: Vec<String> = program.defs.iter().map(weight_text).collect();
    let weight_width = weights.iter().map(String::len).max().unwrap_or(0).max(8);
    for ((meta, def), weight) in program.terms.iter().zip(&program.defs).zip(&weights) {
        let form = match meta.form {
            Form::Reward => "reward",
            Form::Potential => "potential",
        };
        let role = if meta.baseline { "baseline" } else { "shaping" };
        let clip = match (program.only_positive, def.clipped) {
            (false, _) => "",
            (true, true) => ", clipped",
            (true, false) => ", after the clip",
        };
        let schedule = def
            .curriculum
            .map_or(String::new(), |s| format!(", times {}", s.text()));
        let _ = writeln!(
            out,
            "term {:<name_width$}  {form:<9}  weight {weight:<weight_width$}  value {:<6}  {role}{clip}{schedule}",
            meta.name,
            names.operand(def.value),
        );
    }
    out
}
