//! Running a register program over one chunk of lanes: each instruction is a
//! tight loop per output component, which the compiler vectorises.

use super::codegen::{CHUNK, Code, Col, OpKind};
use super::fastmath;
use super::history::HistoryView;
use pbrsc_lang::ir::{BinOp, ReduceOp, UnOp};

/// The instruction set the kernels are compiled for. The evaluator picks
/// the widest the CPU has when it is built; the kernels use no fused
/// multiply-add and no approximate instruction, so every choice computes
/// bit-identical results (tested).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// What the crate is compiled for (on x86-64: SSE2, 4 lanes).
    Baseline,
    /// AVX2 (8 lanes), chosen at run time.
    Avx2,
}

impl Isa {
    pub(crate) fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Isa::Avx2;
        }
        Isa::Baseline
    }

    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline target",
            Isa::Avx2 => "AVX2",
        }
    }
}

/// What a chunk reads besides its registers.
///
/// A frame is a task's hold on lanes `start..start + len` (the rule of
/// `lanes.rs`): its history reads are of those lanes only, and whoever makes
/// one promises that no other thread touches them while it lives.
#[derive(Clone, Copy)]
pub struct Frame<'a> {
    /// Signal columns, `stride` lanes each (the batch, or a gathered copy).
    pub signals: &'a [f32],
    pub stride: usize,
    pub history: HistoryView<'a>,
    /// First lane of the chunk and number of lanes.
    pub start: usize,
    pub len: usize,
}

/// One operand column over the chunk.
#[derive(Clone, Copy)]
pub(crate) enum Src<'a> {
    Slice(&'a [f32]),
    Splat(f32),
}

impl<'a> Frame<'a> {
    /// A column that is not a register.
    #[inline(always)]
    fn outside(&self, col: Col) -> Src<'a> {
        match col {
            Col::Signal(k) => {
                let at = k as usize * self.stride + self.start;
                Src::Slice(&self.signals[at..at + self.len])
            }
            Col::Hist { slot, comp, lag } => {
                let at = (slot as usize, comp as usize, lag as usize);
                // SAFETY: the frame's lanes are its task's (above), and a
                // push of them comes after the chunk's reads.
                Src::Slice(unsafe { self.history.lanes(at, self.start, self.len) })
            }
            Col::Const(c) => Src::Splat(c),
            Col::Reg(_) => unreachable!("registers are resolved by the caller"),
        }
    }

    /// Any column, with the registers readable.
    #[inline(always)]
    pub fn read(&self, col: Col, regs: &'a [f32]) -> Src<'a> {
        match col {
            Col::Reg(r) => Src::Slice(&regs[r as usize * CHUNK..][..self.len]),
            other => self.outside(other),
        }
    }
}

/// The register file split around one output register, so operands can be
/// read while the output is written. The allocator guarantees an output is
/// never one of its own operands.
struct Split<'r> {
    below: &'r [f32],
    above: &'r [f32],
    out_reg: usize,
}

impl<'r> Split<'r> {
    #[inline(always)]
    fn new(regs: &'r mut [f32], out_reg: usize) -> (Split<'r>, &'r mut [f32]) {
        let (below, rest) = regs.split_at_mut(out_reg * CHUNK);
        let (out, above) = rest.split_at_mut(CHUNK);
        (
            Split {
                below,
                above,
                out_reg,
            },
            out,
        )
    }

    #[inline(always)]
    fn src<'s>(&'s self, col: Col, frame: &Frame<'s>) -> Src<'s> {
        match col {
            Col::Reg(r) => {
                let r = r as usize;
                let column = match r.cmp(&self.out_reg) {
                    std::cmp::Ordering::Less => &self.below[r * CHUNK..],
                    std::cmp::Ordering::Greater => &self.above[(r - self.out_reg - 1) * CHUNK..],
                    std::cmp::Ordering::Equal => unreachable!("an output is never its own operand"),
                };
                Src::Slice(&column[..frame.len])
            }
            other => frame.outside(other),
        }
    }
}

/// Runs every instruction of `code` over the chunk described by `frame`.
/// Inlined, with every kernel, into the evaluator's per-instruction-set loops.
#[inline(always)]
pub fn run(code: &Code, regs: &mut [f32], frame: &Frame) {
    for instr in &code.instrs {
        for (c, &out_reg) in instr.out.iter().enumerate() {
            let (split, out) = Split::new(regs, out_reg as usize);
            let out = &mut out[..frame.len];
            let arg = |i: usize| split.src(instr.args[i][c], frame);
            match instr.op {
                OpKind::Unary(op) => unary(op, out, arg(0)),
                OpKind::Binary(op) => binary(op, out, arg(0), arg(1)),
                OpKind::Select => select(out, arg(0), arg(1), arg(2)),
                OpKind::Reduce(op) => {
                    let operands: &[Col] = &instr.args[0];
                    reduce(op, out, operands.iter().map(|&col| split.src(col, frame)));
                }
            }
        }
    }
}

#[inline(always)]
fn map(out: &mut [f32], a: Src, f: impl Fn(f32) -> f32) {
    match a {
        Src::Slice(a) => {
            for (o, &x) in out.iter_mut().zip(a) {
                *o = f(x);
            }
        }
        Src::Splat(x) => out.fill(f(x)),
    }
}

#[inline(always)]
fn zip(out: &mut [f32], a: Src, b: Src, f: impl Fn(f32, f32) -> f32) {
    match (a, b) {
        (Src::Slice(a), Src::Slice(b)) => {
            for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
                *o = f(x, y);
            }
        }
        (Src::Slice(a), Src::Splat(y)) => {
            for (o, &x) in out.iter_mut().zip(a) {
                *o = f(x, y);
            }
        }
        (Src::Splat(x), Src::Slice(b)) => {
            for (o, &y) in out.iter_mut().zip(b) {
                *o = f(x, y);
            }
        }
        (Src::Splat(x), Src::Splat(y)) => out.fill(f(x, y)),
    }
}

#[inline(always)]
fn flag(b: bool) -> f32 {
    if b { 1.0 } else { 0.0 }
}

/// The language's `sign` in f32 (see `check::builtins::sign`).
#[inline(always)]
fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0
    }
}

#[inline(always)]
fn unary(op: UnOp, out: &mut [f32], a: Src) {
    match op {
        UnOp::Neg => map(out, a, |x| -x),
        UnOp::Not => map(out, a, |x| flag(x == 0.0)),
        UnOp::Abs => map(out, a, f32::abs),
        UnOp::Sqrt => map(out, a, f32::sqrt),
        UnOp::Exp => map(out, a, fastmath::exp),
        UnOp::Log => map(out, a, f32::ln),
        UnOp::Sign => map(out, a, sign),
        UnOp::Sin => map(out, a, f32::sin),
        UnOp::Cos => map(out, a, f32::cos),
        UnOp::Tan => map(out, a, f32::tan),
        UnOp::Asin => map(out, a, f32::asin),
        UnOp::Acos => map(out, a, f32::acos),
        UnOp::Tanh => map(out, a, f32::tanh),
        UnOp::Floor => map(out, a, f32::floor),
        UnOp::Erf => map(out, a, fastmath::erf),
        UnOp::Wrap => map(out, a, fastmath::wrap),
        UnOp::Square => map(out, a, |x| x * x),
    }
}

#[inline(always)]
fn binary(op: BinOp, out: &mut [f32], a: Src, b: Src) {
    match op {
        BinOp::Add => zip(out, a, b, |x, y| x + y),
        BinOp::Sub => zip(out, a, b, |x, y| x - y),
        BinOp::Mul => zip(out, a, b, |x, y| x * y),
        BinOp::Div => zip(out, a, b, |x, y| x / y),
        BinOp::Pow => zip(out, a, b, f32::powf),
        BinOp::Min => zip(out, a, b, f32::min),
        BinOp::Max => zip(out, a, b, f32::max),
        BinOp::Lt => zip(out, a, b, |x, y| flag(x < y)),
        BinOp::Le => zip(out, a, b, |x, y| flag(x <= y)),
        BinOp::Eq => zip(out, a, b, |x, y| flag(x == y)),
        BinOp::Ne => zip(out, a, b, |x, y| flag(x != y)),
        BinOp::And => zip(out, a, b, |x, y| flag(x != 0.0 && y != 0.0)),
        BinOp::Or => zip(out, a, b, |x, y| flag(x != 0.0 || y != 0.0)),
        BinOp::Atan2 => zip(out, a, b, f32::atan2),
        BinOp::Mod => zip(out, a, b, floored_mod),
    }
}

#[inline(always)]
fn at(src: Src, i: usize) -> f32 {
    match src {
        Src::Slice(s) => s[i],
        Src::Splat(x) => x,
    }
}

/// `select` is rare in rewards; one generic loop serves every operand kind.
#[inline(always)]
fn select(out: &mut [f32], cond: Src, a: Src, b: Src) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = if at(cond, i) != 0.0 {
            at(a, i)
        } else {
            at(b, i)
        };
    }
}

#[inline(always)]
fn reduce<'a>(op: ReduceOp, out: &mut [f32], mut operands: impl Iterator<Item = Src<'a>>) {
    let first = operands.next().expect("a reduction has operands");
    map(out, first, |x| x);
    for src in operands {
        match op {
            ReduceOp::Sum => accumulate(out, src, |acc, x| acc + x),
            ReduceOp::Prod => accumulate(out, src, |acc, x| acc * x),
            ReduceOp::Min => accumulate(out, src, f32::min),
            ReduceOp::Max => accumulate(out, src, f32::max),
        }
    }
}

#[inline(always)]
fn accumulate(out: &mut [f32], src: Src, f: impl Fn(f32, f32) -> f32) {
    match src {
        Src::Slice(s) => {
            for (o, &x) in out.iter_mut().zip(s) {
                *o = f(*o, x);
            }
        }
        Src::Splat(x) => {
            for o in out.iter_mut() {
                *o = f(*o, x);
            }
        }
    }
}

/// The floored remainder, as `pbrsc_lang::check::floored_mod` in f32.
#[inline(always)]
fn floored_mod(a: f32, b: f32) -> f32 {
    let r = a % b;
    if r != 0.0 && (r < 0.0) != (b < 0.0) {
        r + b
    } else {
        r
    }
}
