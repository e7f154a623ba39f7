//! A compiled reward as a self-contained Python module for NumPy and PyTorch (`pbrsc compile --emit python`).
//!
//! The module is written from the IR, so the program's folding and shared
//! subexpressions carry over: every node a term, a potential or a recorded
//! history value needs becomes one line `vN = ...` of a straight-line
//! function, in arena order (operands before users). Two functions are
//! generated, as the evaluator generates two codes: `_values` (every term's
//! value and every value the history records, `prev` reading the ring) and
//! `_reset_values` (the potentials with `prev` = 0, the state right after a
//! reset). The rest of the module is fixed text: `runtime.py` (the array
//! operations of NumPy and PyTorch and the `Reward` class with the
//! evaluator's epilogue) and `adapters.py` (legged_gym and Isaac Lab).
//!
//! Every IR node has a Python form with the evaluator's meaning (see
//! `runtime.py`); the match below is exhaustive, so a node added to the IR
//! cannot be emitted before its Python form is written.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use pbrsc_lang::check::{Form, Schedule};
use pbrsc_lang::ir::{BinOp, Handle, Node, Program, ReduceOp, UnOp};

const RUNTIME: &str = include_str!("runtime.py");
const ADAPTERS: &str = include_str!("adapters.py");

/// The end of every module's docstring: the interface and how to wire it in.
const USAGE: &str = r#"
Interface (NumPy arrays or PyTorch tensors, CPU or CUDA; the computation runs
in the inputs' namespace, dtype and device):

    import reward
    r = reward.Reward(n_envs)
    r.reset(None, signals)             # once: every env starts an episode
    total, terms = r.step(signals)     # signals: dict name -> [n_envs] or [n_envs, k]
    r.reset(env_ids, signals)          # after those envs were reset

`signals` holds the signals after the env step (`done`, `failed`, `timeout`
set where the episode ended), vector signals as [n_envs, k] in the schema's
component order (per-body signals body-major, [n_envs, bodies, 3] also
accepted). A potential term is w (gamma_s Phi(s') - Phi(s)), 0 on a step
that ends the episode; `prev` and states are 0 until the episode is old
enough, exactly as pbrsc's evaluator computes them.

legged_gym: in your LeggedRobot subclass, create `self.pbrsc = reward.Reward(
self.num_envs)` after `_prepare_reward_function`, and

    def compute_reward(self):
        reward.legged_gym_compute_reward(self, self.pbrsc)

and at the end of `reset_idx(env_ids)`: `reward.legged_gym_reset(self, self.pbrsc,
env_ids)`. mjlab: `reward.mjlab_wire(env_cfg, command="twist")` before
building the env; Isaac Lab: `reward.isaaclab_wire(env_cfg, command="base_velocity")`.
Each adds one reward term per pbrsc term (logged as `Episode_Reward/<term>`),
maps the framework's joints onto the spec's robot by name (`JOINTS`), and
starts episodes once the framework's reset is complete (commands resampled,
state written), so that a potential starts from the state the agent does;
call `env.reset()` before the first step (rsl_rl's wrappers do). The
adapters are at the end of this module.
"""
"#;

/// What the module says about where it came from.
#[derive(Clone, Debug)]
pub struct ModuleInfo {
    /// How the spec is named in the header (a relative path or a file name).
    pub spec: String,
    /// The robot's joints (the URDF's names) in the order of per-joint
    /// signals, and its bodies in the order of per-body ones: the adapters
    /// map a framework's joints and bodies onto these by name.
    pub joints: Vec<String>,
    pub bodies: Vec<String>,
}

impl ModuleInfo {
    /// The module of a spec for `schema`'s robot.
    pub fn new(spec: String, schema: &pbrsc_schema::Schema) -> Self {
        let names =
            |parts: &[pbrsc_schema::PartName]| parts.iter().map(|p| p.full.to_string()).collect();
        ModuleInfo {
            spec,
            joints: names(&schema.joints),
            bodies: names(&schema.bodies),
        }
    }
}

/// A history slot: the node whose value is recorded and how many steps are kept.
struct Slot {
    node: Handle,
    width: usize,
    depth: u8,
}

/// The nodes one generated function evaluates, and the history it records.
struct Plan {
    needed: Vec<bool>,
    slots: Vec<Slot>,
}

/// Which nodes `roots` need; with history, `prev` and state reads add their
/// recorded node as a root of its own (its value is recorded every step).
fn plan(program: &Program, roots: &[Handle], with_history: bool) -> Plan {
    let mut needed = vec![false; program.nodes.len()];
    let mut slots: Vec<Slot> = Vec::new();
    let mut stack: Vec<Handle> = roots.to_vec();
    while let Some(h) = stack.pop() {
        if needed[h.index()] {
            continue;
        }
        needed[h.index()] = true;
        let data = program.node(h);
        let recorded = match data.node {
            Node::Prev { of, lag } => Some((of, lag)),
            Node::Recur { state, lag } => Some((program.states()[state as usize].value, lag)),
            _ => None,
        };
        match recorded {
            Some((of, lag)) if with_history => {
                match slots.iter_mut().find(|s| s.node == of) {
                    Some(slot) => slot.depth = slot.depth.max(lag),
                    None => slots.push(Slot {
                        node: of,
                        width: data.ty.width(),
                        depth: lag,
                    }),
                }
                stack.push(of);
            }
            Some(_) => {}
            None => stack.extend(data.node.operands()),
        }
    }
    Plan { needed, slots }
}

/// A Python float literal of `x`.
fn number(x: f64) -> String {
    if x.is_nan() {
        "_math.nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "_math.inf" } else { "(-_math.inf)" }.into()
    } else if x < 0.0 || x.to_bits() == (-0.0f64).to_bits() {
        format!("({x:?})")
    } else {
        format!("{x:?}")
    }
}

/// `[:, a:b]` for a contiguous run of components, else a list of them.
fn components(of: &str, comps: &[u16], width: usize) -> String {
    let contiguous = comps.windows(2).all(|w| w[1] == w[0] + 1);
    if contiguous && comps.first() == Some(&0) && comps.len() == width {
        of.to_owned()
    } else if contiguous && !comps.is_empty() {
        format!("{of}[:, {}:{}]", comps[0], comps[comps.len() - 1] + 1)
    } else {
        let list: Vec<String> = comps.iter().map(u16::to_string).collect();
        format!("{of}[:, [{}]]", list.join(", "))
    }
}

fn unary(op: UnOp, x: &str) -> String {
    match op {
        UnOp::Neg => format!("(-{x})"),
        UnOp::Not => format!("o.flag({x} == 0)"),
        UnOp::Square => format!("({x} * {x})"),
        UnOp::Abs
        | UnOp::Sqrt
        | UnOp::Exp
        | UnOp::Log
        | UnOp::Sign
        | UnOp::Sin
        | UnOp::Cos
        | UnOp::Tan
        | UnOp::Asin
        | UnOp::Acos
        | UnOp::Tanh
        | UnOp::Floor
        | UnOp::Erf
        | UnOp::Wrap => format!("o.{}({x})", op.name()),
    }
}

fn binary(op: BinOp, a: &str, b: &str) -> String {
    let infix = |sym: &str| format!("({a} {sym} {b})");
    let compare = |sym: &str| format!("o.flag({a} {sym} {b})");
    match op {
        BinOp::Add => infix("+"),
        BinOp::Sub => infix("-"),
        BinOp::Mul => infix("*"),
        BinOp::Div => infix("/"),
        BinOp::Pow => format!("o.pow({a}, {b})"),
        BinOp::Min => format!("o.fmin({a}, {b})"),
        BinOp::Max => format!("o.fmax({a}, {b})"),
        BinOp::Lt => compare("<"),
        BinOp::Le => compare("<="),
        BinOp::Eq => compare("=="),
        BinOp::Ne => compare("!="),
        BinOp::And => format!("o.and_({a}, {b})"),
        BinOp::Or => format!("o.or_({a}, {b})"),
        BinOp::Atan2 => format!("o.atan2({a}, {b})"),
        BinOp::Mod => format!("o.mod({a}, {b})"),
    }
}

fn reduce(op: ReduceOp, x: &str) -> String {
    let name = match op {
        ReduceOp::Sum => "sum",
        ReduceOp::Prod => "prod",
        ReduceOp::Min => "min",
        ReduceOp::Max => "max",
    };
    format!("o.{name}({x})")
}

/// The Python expression of node `h`, its operands named `v<index>`.
fn expression(program: &Program, h: Handle, slots: Option<&[Slot]>) -> String {
    let v = |h: Handle| format!("v{}", h.index());
    let data = program.node(h);
    let width = data.ty.width();
    let history = |of: Handle, lag: u8| match slots {
        Some(slots) => {
            let slot = slots.iter().position(|s| s.node == of).expect("planned");
            format!("h[{slot}][{}]", lag - 1)
        }
        None => format!("o.zeros(o.n, {width})"),
    };
    match &data.node {
        Node::Const(c) => number(c.0),
        Node::ConstVec(values) => {
            let list: Vec<String> = values.iter().map(|c| number(c.0)).collect();
            format!("o.const([{}])", list.join(", "))
        }
        Node::Load {
            signal,
            components: comps,
        } => {
            let info = &program.signals()[signal.index()];
            components(&format!("s[{}]", py_str(&info.name)), comps, info.width)
        }
        Node::Pick {
            src,
            components: comps,
        } => components(&v(*src), comps, program.node(*src).ty.width()),
        Node::Pack(parts) => {
            let parts: Vec<String> = parts.iter().map(|&p| v(p)).collect();
            format!("o.cat([{}])", parts.join(", "))
        }
        Node::Unary(op, x) => unary(*op, &v(*x)),
        Node::Binary(op, a, b) => binary(*op, &v(*a), &v(*b)),
        Node::Select(c, a, b) => format!("o.where({}, {}, {})", v(*c), v(*a), v(*b)),
        Node::Reduce(op, x) => reduce(*op, &v(*x)),
        Node::Prev { of, lag } => history(*of, *lag),
        Node::Recur { state, lag } => history(program.states()[*state as usize].value, *lag),
        Node::Param(k) => format!("o.factors[{k}]"),
    }
}

/// A schedule as `Reward.set_progress` reads it: `(kind, measure, figures...)`.
fn curriculum(s: &Schedule) -> String {
    let (kind, figures) = match *s {
        Schedule::Ramp {
            start,
            end,
            from,
            to,
            ..
        } => ("ramp", vec![start, end, from, to]),
        Schedule::Step {
            at, before, after, ..
        } => ("step", vec![at, before, after]),
    };
    let mut items = vec![py_str(kind), py_str(s.measure().name())];
    items.extend(figures.into_iter().map(number));
    tuple(&items)
}

fn tuple(items: &[String]) -> String {
    match items {
        [] => "()".into(),
        [one] => format!("({one},)"),
        _ => format!("({})", items.join(", ")),
    }
}

/// A generated function: the planned nodes in arena order, then `ret`.
/// With `history`, `prev` and state reads index the rings `h`; without, they are 0.
fn function(
    out: &mut String,
    name: &str,
    history: bool,
    program: &Program,
    plan: &Plan,
    ret: &str,
) {
    let args = if history { "o, s, h" } else { "o, s" };
    let _ = writeln!(out, "def {name}({args}):");
    for (i, needed) in plan.needed.iter().enumerate() {
        if *needed {
            let h = Handle(i as u32);
            let slots = history.then_some(plan.slots.as_slice());
            let _ = writeln!(out, "    v{i} = {}", expression(program, h, slots));
        }
    }
    let _ = writeln!(out, "    return {ret}\n\n");
}

fn python_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

/// `text` as a Python string literal: ASCII only, every other character
/// escaped as Python writes it (`"q\u0307_pen"`), never Rust's `\u{307}`.
fn py_str(text: &str) -> String {
    let mut out = String::from("\"");
    for c in text.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            ' '..='~' => out.push(c),
            _ if (c as u32) < 0x100 => out.push_str(&format!("\\x{:02x}", c as u32)),
            _ if (c as u32) < 0x10000 => out.push_str(&format!("\\u{:04x}", c as u32)),
            _ => out.push_str(&format!("\\U{:08x}", c as u32)),
        }
    }
    out.push('"');
    out
}

/// `text` safe inside the module's docstring: backslashes doubled (`\N`
/// would start an escape), quotes and control characters (DEL among them)
/// written as escapes, so the docstring reads back as the text.
fn doc_text(text: &str) -> String {
    let mut out = String::new();
    for c in text.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push('\''),
            _ if c.is_control() => out.push_str(&format!("\\x{:02x}", c as u32 & 0xff)),
            _ => out.push(c),
        }
    }
    out
}

/// The docstring: what the module computes, from what, and how to use it.
fn header(program: &Program, info: &ModuleInfo) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\"\"\"The reward of `{}` ({} variant), generated by pbrsc {} from its IR.\n",
        doc_text(&info.spec),
        program.variant().label(),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        s,
        "Program fingerprint {} (as `pbrsc compile` prints it); env `{}`; gamma_s {}; \
         weights scaled by dt: {}; only_positive: {}.\n",
        program.fingerprint(),
        program.env(),
        program.gamma_s(),
        program.dt_signal().is_some(),
        program.only_positive()
    );
    let _ = writeln!(s, "Terms (form, weight, baseline):");
    for (meta, def) in program.terms().iter().zip(program.term_defs()) {
        let weight = format!("{:?}", def.weight);
        let _ = writeln!(
            s,
            "    {:<24} {:<9} {weight:>12} {}",
            doc_text(&meta.name),
            meta.form.name(),
            if meta.baseline { "baseline" } else { "shaping" }
        );
    }
    let _ = writeln!(
        s,
        "\nSignals read (name: width; `pbrsc signals` describes them):"
    );
    for id in program.signals_read() {
        let signal = &program.signals()[id.index()];
        let _ = writeln!(s, "    {}: {}", signal.name, signal.width);
    }
    s.push_str(USAGE);
    s
}

/// The program's tables, which `Reward` reads: signals, terms, weights,
/// which terms are potentials and clipped, history slots, settings.
fn tables(
    out: &mut String,
    program: &Program,
    info: &ModuleInfo,
    potentials: &[usize],
    slots: &[Slot],
) {
    let n_terms = program.terms().len();
    let _ = writeln!(out, "SPEC = {}", py_str(&info.spec));
    let _ = writeln!(out, "FINGERPRINT = {}", py_str(&program.fingerprint()));
    let _ = writeln!(out, "VARIANT = {}", py_str(program.variant().label()));
    let _ = writeln!(out, "ROBOT = {}", py_str(program.env()));
    let quoted_all = |names: &[String]| names.iter().map(|n| py_str(n)).collect::<Vec<_>>();
    let _ = writeln!(out, "JOINTS = {}", tuple(&quoted_all(&info.joints)));
    let _ = writeln!(out, "BODIES = {}", tuple(&quoted_all(&info.bodies)));
    let signals: BTreeMap<usize, String> = program
        .signals_read()
        .iter()
        .map(|id| {
            let s = &program.signals()[id.index()];
            (id.index(), format!("{}: {}", py_str(&s.name), s.width))
        })
        .collect();
    let signals: Vec<String> = signals.into_values().collect();
    let _ = writeln!(out, "SIGNALS = {{{}}}", signals.join(", "));
    let quoted = py_str;
    let terms: Vec<String> = program.terms().iter().map(|t| quoted(&t.name)).collect();
    let _ = writeln!(out, "TERMS = {}", tuple(&terms));
    let weights: Vec<String> = program
        .term_defs()
        .iter()
        .map(|d| number(d.weight))
        .collect();
    let _ = writeln!(out, "_WEIGHTS = {}", tuple(&weights));
    let curricula: Vec<String> = program
        .term_defs()
        .iter()
        .map(|d| d.curriculum.map_or("None".to_owned(), |s| curriculum(&s)))
        .collect();
    let _ = writeln!(out, "_CURRICULA = {}", tuple(&curricula));
    let constants: Vec<String> = program
        .params()
        .iter()
        .map(|p| curriculum(&p.schedule))
        .collect();
    let _ = writeln!(out, "_CONSTANT_CURRICULA = {}", tuple(&constants));
    let clipped: Vec<String> = program
        .term_defs()
        .iter()
        .map(|d| python_bool(d.clipped).to_owned())
        .collect();
    let _ = writeln!(out, "_CLIPPED = {}", tuple(&clipped));
    let potential_of: Vec<String> = (0..n_terms)
        .map(|t| {
            potentials
                .iter()
                .position(|&p| p == t)
                .map_or("None".to_owned(), |p| p.to_string())
        })
        .collect();
    let _ = writeln!(out, "_POTENTIAL_OF = {}", tuple(&potential_of));
    let potential_terms: Vec<String> = potentials.iter().map(usize::to_string).collect();
    let _ = writeln!(out, "_POTENTIALS = {}", tuple(&potential_terms));
    let slots: Vec<String> = slots
        .iter()
        .map(|s| format!("({}, {})", s.width, s.depth))
        .collect();
    let _ = writeln!(out, "_SLOTS = {}", tuple(&slots));
    let _ = writeln!(
        out,
        "_ONLY_POSITIVE = {}",
        python_bool(program.only_positive())
    );
    let _ = writeln!(out, "_GAMMA_S = {}", number(program.gamma_s()));
    let signal_name = |id: Option<pbrsc_schema::SignalId>| {
        id.map_or("None".to_owned(), |id| {
            quoted(&program.signals()[id.index()].name)
        })
    };
    let _ = writeln!(out, "_DT = {}", signal_name(program.dt_signal()));
    let _ = writeln!(out, "_DONE = {}\n\n", signal_name(program.done_signal()));
}

/// The Python module of `program` (see the module documentation).
pub fn emit_python(program: &Program, info: &ModuleInfo) -> String {
    let values: Vec<Handle> = program.term_defs().iter().map(|d| d.value).collect();
    let step = plan(program, &values, true);
    let potentials: Vec<usize> = (0..values.len())
        .filter(|&t| program.terms()[t].form == Form::Potential)
        .collect();
    let potential_values: Vec<Handle> = potentials.iter().map(|&t| values[t]).collect();
    let reset = plan(program, &potential_values, false);

    let mut out = header(program, info);
    out.push('\n');
    out.push_str(RUNTIME);
    out.push_str("\n\n# The generated part: the program's tables and code.\n\n");
    tables(&mut out, program, info, &potentials, &step.slots);
    let v = |h: &Handle| format!("v{}", h.index());
    let step_ret = format!(
        "{}, {}",
        tuple(&values.iter().map(v).collect::<Vec<_>>()),
        tuple(&step.slots.iter().map(|s| v(&s.node)).collect::<Vec<_>>())
    );
    function(&mut out, "_values", true, program, &step, &step_ret);
    let reset_ret = tuple(&potential_values.iter().map(v).collect::<Vec<_>>());
    function(
        &mut out,
        "_reset_values",
        false,
        program,
        &reset,
        &reset_ret,
    );
    out.push_str(ADAPTERS);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_python_literals() {
        assert_eq!(number(0.5), "0.5");
        assert_eq!(number(-2.0), "(-2.0)");
        assert_eq!(number(1e-7), "1e-7");
        assert_eq!(number(f64::INFINITY), "_math.inf");
        assert_eq!(number(f64::NEG_INFINITY), "(-_math.inf)");
        assert_eq!(number(f64::NAN), "_math.nan");
    }

    #[test]
    fn components_are_sliced_when_contiguous() {
        assert_eq!(components("x", &[0, 1, 2], 3), "x");
        assert_eq!(components("x", &[1, 2], 3), "x[:, 1:3]");
        assert_eq!(components("x", &[2, 0], 3), "x[:, [2, 0]]");
        assert_eq!(components("x", &[5], 10), "x[:, 5:6]");
    }
}
