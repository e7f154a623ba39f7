//! From the IR to a flat register program over columns.
//!
//! Every IR value becomes a list of columns, one per component. Only
//! arithmetic makes instructions: a signal read, a component pick, a pack of
//! parts, a constant or a history read is just a list of columns that point
//! into the signal batch, the history buffers, other registers or a
//! constant. Registers are columns of [`CHUNK`] lanes in one scratch file;
//! they are reused once their last reader has run, which keeps the working
//! set of a chunk small enough to stay in L1.

use pbrsc_lang::ir::{BinOp, Handle, Node, Program, ReduceOp, UnOp};
use std::collections::HashMap;

/// Lanes (envs) evaluated together: each instruction is a loop over this many.
pub const CHUNK: usize = 128;

/// Where one component of a value lives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Col {
    /// A register column.
    Reg(u32),
    /// Column `k` of the signal layout (signal `s`, component `c` is column
    /// `sum of widths before s + c`); it starts at `k * stride` in the batch.
    Signal(u32),
    /// A history buffer: slot, component, lag in steps.
    Hist {
        slot: u32,
        comp: u16,
        lag: u8,
    },
    Const(f32),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum OpKind {
    Unary(UnOp),
    Binary(BinOp),
    Select,
    Reduce(ReduceOp),
}

/// One operation over every component of its output.
#[derive(Clone, Debug)]
pub(crate) struct Instr {
    pub op: OpKind,
    /// Output register columns, one per component.
    pub out: Vec<u32>,
    /// Operand columns, one list per operand, one column per output component
    /// (scalar operands repeated); a reduction's single operand lists every
    /// component it reduces.
    pub args: Vec<Vec<Col>>,
}

/// A history buffer: the last `depth` values of a `width`-wide node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Slot {
    pub width: usize,
    pub depth: usize,
}

#[derive(Clone, Debug)]
pub struct Code {
    pub instrs: Vec<Instr>,
    /// Register columns the program needs.
    pub n_regs: usize,
    /// The column of each requested root (scalar nodes).
    pub roots: Vec<Col>,
    /// History slots and the columns of the value each one records after a step.
    pub slots: Vec<Slot>,
    pub tracked: Vec<Vec<Col>>,
}

/// Compiles the nodes that `roots` need, scheduled constant `k`'s factor
/// being `factors[k]`. With `zero_history`, every `prev` reads 0 (the state
/// right after a reset) and nothing is recorded.
pub(crate) fn generate(
    program: &Program,
    roots: &[Handle],
    zero_history: bool,
    factors: &[f32],
) -> Code {
    let column_of = program.first_columns().iter().map(|&k| k as u32).collect();
    let mut generator = Gen {
        program,
        locs: HashMap::new(),
        instrs: Vec::new(),
        next_virtual: 0,
        slots: Vec::new(),
        slot_nodes: Vec::new(),
        column_of,
        zero_history,
        factors,
    };
    let root_cols: Vec<Col> = roots.iter().map(|&r| generator.value(r)[0]).collect();
    // What each history slot records; generating it may add slots (a
    // recorded value can read history itself), hence the index loop.
    let mut tracked = Vec::new();
    let mut i = 0;
    while i < generator.slot_nodes.len() {
        let of = generator.slot_nodes[i];
        tracked.push(generator.value(of));
        i += 1;
    }
    let (instrs, n_regs, roots, tracked) =
        allocate(generator.instrs, generator.next_virtual, root_cols, tracked);
    Code {
        instrs,
        n_regs,
        roots,
        slots: generator.slots,
        tracked,
    }
}

struct Gen<'p> {
    program: &'p Program,
    locs: HashMap<Handle, Vec<Col>>,
    instrs: Vec<Instr>,
    /// Registers are numbered virtually first, then allocated.
    next_virtual: u32,
    slots: Vec<Slot>,
    /// The node each slot records.
    slot_nodes: Vec<Handle>,
    column_of: Vec<u32>,
    zero_history: bool,
    factors: &'p [f32],
}

impl Gen<'_> {
    fn fresh(&mut self, width: usize) -> Vec<u32> {
        let regs = (self.next_virtual..self.next_virtual + width as u32).collect();
        self.next_virtual += width as u32;
        regs
    }

    fn emit(&mut self, op: OpKind, width: usize, args: Vec<Vec<Col>>) -> Vec<Col> {
        let out = self.fresh(width);
        let cols = out.iter().map(|&r| Col::Reg(r)).collect();
        self.instrs.push(Instr { op, out, args });
        cols
    }

    /// Columns of an operand, repeated to `width` if it is a scalar.
    fn operand(&mut self, h: Handle, width: usize) -> Vec<Col> {
        let cols = self.value(h);
        if cols.len() == 1 && width > 1 {
            vec![cols[0]; width]
        } else {
            cols
        }
    }

    /// The columns of a node, generating its code (and its operands' code,
    /// depth first) on first use. An explicit stack, not recursion: a chain
    /// of `let`s can make the IR arbitrarily deep.
    fn value(&mut self, root: Handle) -> Vec<Col> {
        let mut stack = vec![root];
        while let Some(&h) = stack.last() {
            if self.locs.contains_key(&h) {
                stack.pop();
                continue;
            }
            // A `prev` reads history: its operand is needed only when the
            // step's values are recorded (see `generate`).
            let operands = match self.program.node(h).node {
                Node::Prev { .. } | Node::Recur { .. } => vec![],
                ref node => node.operands(),
            };
            let pending: Vec<Handle> = operands
                .into_iter()
                .filter(|o| !self.locs.contains_key(o))
                .collect();
            if pending.is_empty() {
                stack.pop();
                let cols = self.generate(h);
                self.locs.insert(h, cols);
            } else {
                stack.extend(pending.into_iter().rev());
            }
        }
        self.locs[&root].clone()
    }

    /// The code of one node whose operands have their columns.
    fn generate(&mut self, h: Handle) -> Vec<Col> {
        let data = self.program.node(h).clone();
        let width = data.ty.width();
        match &data.node {
            Node::Const(c) => vec![Col::Const(c.0 as f32)],
            Node::ConstVec(v) => v.iter().map(|c| Col::Const(c.0 as f32)).collect(),
            Node::Load { signal, components } => components
                .iter()
                .map(|&c| Col::Signal(self.column_of[signal.index()] + c as u32))
                .collect(),
            Node::Pick { src, components } => {
                let src = self.value(*src);
                components.iter().map(|&c| src[c as usize]).collect()
            }
            Node::Pack(parts) => parts.iter().flat_map(|&p| self.value(p)).collect(),
            Node::Prev { of, lag } => self.prev(*of, *lag, width),
            Node::Recur { state, lag } => {
                let of = self.program.states()[*state as usize].value;
                self.prev(of, *lag, width)
            }
            Node::Unary(op, x) => {
                let x = self.value(*x);
                self.emit(OpKind::Unary(*op), width, vec![x])
            }
            Node::Binary(op, a, b) => {
                let args = vec![self.operand(*a, width), self.operand(*b, width)];
                self.emit(OpKind::Binary(*op), width, args)
            }
            Node::Select(c, a, b) => {
                let args = vec![
                    self.operand(*c, width),
                    self.operand(*a, width),
                    self.operand(*b, width),
                ];
                self.emit(OpKind::Select, width, args)
            }
            Node::Reduce(op, x) => {
                let x = self.value(*x);
                self.emit(OpKind::Reduce(*op), 1, vec![x])
            }
            // A constant of this compilation: the evaluator compiles again
            // when the factor moves.
            Node::Param(k) => vec![Col::Const(self.factors[*k as usize])],
        }
    }

    fn prev(&mut self, of: Handle, lag: u8, width: usize) -> Vec<Col> {
        if self.zero_history {
            return vec![Col::Const(0.0); width];
        }
        let slot = match self.slot_nodes.iter().position(|&n| n == of) {
            Some(s) => s,
            None => {
                self.slots.push(Slot { width, depth: 0 });
                self.slot_nodes.push(of);
                self.slots.len() - 1
            }
        };
        let depth = &mut self.slots[slot].depth;
        *depth = (*depth).max(lag as usize);
        (0..width)
            .map(|comp| Col::Hist {
                slot: slot as u32,
                comp: comp as u16,
                lag,
            })
            .collect()
    }
}

/// Maps virtual registers to physical ones, reusing a register once the last
/// instruction that reads it has run. An output never shares a register with
/// that instruction's operands (the kernels rely on it).
fn allocate(
    mut instrs: Vec<Instr>,
    n_virtual: u32,
    roots: Vec<Col>,
    tracked: Vec<Vec<Col>>,
) -> (Vec<Instr>, usize, Vec<Col>, Vec<Vec<Col>>) {
    const FOREVER: usize = usize::MAX;
    let mut last_use = vec![0usize; n_virtual as usize];
    for (i, instr) in instrs.iter().enumerate() {
        for col in instr.args.iter().flatten() {
            if let Col::Reg(r) = col {
                last_use[*r as usize] = i;
            }
        }
    }
    for col in roots.iter().chain(tracked.iter().flatten()) {
        if let Col::Reg(r) = col {
            last_use[*r as usize] = FOREVER;
        }
    }
    let mut physical = vec![u32::MAX; n_virtual as usize];
    let mut free: Vec<u32> = Vec::new();
    let mut n_regs = 0u32;
    for (i, instr) in instrs.iter_mut().enumerate() {
        let mut dying: Vec<u32> = Vec::new();
        for col in instr.args.iter_mut().flatten() {
            if let Col::Reg(r) = col {
                if last_use[*r as usize] == i && !dying.contains(r) {
                    dying.push(*r);
                }
                *r = physical[*r as usize];
            }
        }
        for out in instr.out.iter_mut() {
            let reg = free.pop().unwrap_or_else(|| {
                n_regs += 1;
                n_regs - 1
            });
            physical[*out as usize] = reg;
            *out = reg;
        }
        // Operands read for the last time are freed after the outputs were
        // placed, so an output is never one of its own operands.
        free.extend(dying.into_iter().map(|v| physical[v as usize]));
    }
    let remap = |col: Col| match col {
        Col::Reg(r) => Col::Reg(physical[r as usize]),
        other => other,
    };
    let roots = roots.into_iter().map(remap).collect();
    let tracked = tracked
        .into_iter()
        .map(|cols| cols.into_iter().map(remap).collect())
        .collect();
    (instrs, n_regs as usize, roots, tracked)
}
