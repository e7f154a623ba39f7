//! x86-64 AVX2 machine code for a flattened program: one loop over blocks of
//! 8 or 16 lanes (one or two ymm registers per value), every value in
//! registers, spilled by farthest next use.
//!
//! Register use of the generated function (System V; every register it
//! touches is caller-saved, so it saves none):
//!
//! | register | holds |
//! |---|---|
//! | rdi | `&Args` |
//! | r8 | the signal batch; column `k` at `k * stride` floats |
//! | r9 | the table of history column pointers |
//! | r10 | the register file, less the chunk's first lane |
//! | rdx | the spill area of one block |
//! | rsi | the constant pool, 8 copies of each constant |
//! | rax, rcx | the lane offset in bytes and its end |
//! | r11 | a history column's pointer |
//! | ymm0-10 | values (with two vectors per value, ymm0-4 and ymm5-9) |
//! | ymm11-15 | operands loaded from memory and temporaries |
//!
//! With two vectors per value every operation is emitted twice, once per
//! vector (memory operands 32 bytes apart): two independent chains of the
//! same instructions, so that more work is in flight in code whose terms
//! are long chains of dependent operations.
//!
//! Operands that are not in a register are loaded into one (ymm13-15) just
//! before their use: folding them into the arithmetic as memory operands
//! was measured slower (249-259 us against 204-210 us for the study's reward
//! over 4096 envs, before chains were interleaved), and so was a single
//! `vmaxps` for `max(x, constant)` (233 us; 190-198 us against 185-188 us
//! when measured again with the constant in a register).
//!
//! Every operation is the kernels' (`kernels.rs`) without fused
//! multiply-add: the same IEEE operations in the same order, so the same
//! results (min and max follow Rust's NaN rule the way LLVM lowers it).

// `dynasm!` converts every dynamic register number with `.into()`.
#![allow(clippy::useless_conversion)]

use super::flat::{Flat, Id, Op};
use crate::codegen::{CHUNK, Col};
use dynasmrt::x64::Assembler;
use dynasmrt::{AssemblyOffset, DynasmApi, DynasmLabelApi, ExecutableBuffer, dynasm};
use pbrsc_lang::ir::{BinOp, UnOp};
use std::collections::HashMap;

/// What the generated function reads; its layout is the prologue's.
#[repr(C)]
pub(crate) struct Args {
    pub signals: *const f32,
    pub history: *const *const f32,
    pub regs: *mut f32,
    pub spill: *mut f32,
    pub consts: *const u32,
    pub begin: usize,
    pub end: usize,
}

/// Generated code with the tables it reads.
pub(crate) struct Machine {
    pub buffer: ExecutableBuffer,
    pub entry: AssemblyOffset,
    /// 8 copies of each constant's bits.
    pub consts: Vec<u32>,
    /// The history columns, in the order of the pointer table.
    pub history: Vec<Col>,
    /// Floats of the spill area (8 per vector of a slot).
    pub spill_len: usize,
    /// Lanes of one block: 8 per vector of a value.
    pub lanes: usize,
}

/// Values live in ymm0..ALLOCATABLE.
const ALLOCATABLE: u8 = 11;
/// Bytes of one vector.
const VECTOR: i32 = 32;
/// Where operands that are not in a register are loaded, per operand.
const OPERAND: [u8; 3] = [15, 14, 13];
/// Temporaries of multi-instruction operations (exp also uses 13 and 14: it
/// has one operand).
const T0: u8 = 11;
const T1: u8 = 12;

const SIGN: u32 = 0x8000_0000;
const ABS: u32 = 0x7fff_ffff;

/// vroundps: toward minus infinity, no precision exception.
const FLOOR: i8 = 0x09;

/// Whether the generator has a native form of `op` (the others keep a
/// program on the kernels).
pub(crate) fn supports(op: &Op) -> bool {
    match op {
        Op::Input(_) | Op::Select(..) => true,
        Op::Unary(op, _) => !matches!(
            op,
            UnOp::Log
                | UnOp::Sin
                | UnOp::Cos
                | UnOp::Tan
                | UnOp::Asin
                | UnOp::Acos
                | UnOp::Tanh
                | UnOp::Erf
        ),
        Op::Binary(op, _, _) => !matches!(op, BinOp::Pow | BinOp::Atan2 | BinOp::Mod),
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Loc {
    /// Not computed yet, or read for the last time.
    Nowhere,
    Reg(u8),
    Spilled(u32),
}

struct Gen<'f> {
    flat: &'f Flat,
    asm: Assembler,
    consts: Vec<u32>,
    const_at: HashMap<u32, i32>,
    history: Vec<Col>,
    history_at: HashMap<(u32, u16, u8), i32>,
    /// Byte distance between signal columns.
    column_bytes: i64,
    /// Vectors per value: 1 (blocks of 8 lanes) or 2 (16).
    vectors: u8,
    /// Register places for values, `ALLOCATABLE / vectors`; place `p` is
    /// ymm `p + h * places` in vector `h`.
    places: u8,
    loc: Vec<Loc>,
    /// Spill slot of each value once it has one (a value is stored once).
    slot: Vec<Option<u32>>,
    n_slots: u32,
    /// What each register place holds.
    holder: Vec<Option<Id>>,
    /// Positions in the order where each value is an operand, ascending.
    uses: Vec<Vec<u32>>,
    /// Register columns each value is written to.
    outputs: HashMap<Id, Vec<u32>>,
}

/// Generates the loop for `flat` over signal columns `stride` lanes apart,
/// in blocks of `vectors` (1 or 2) vectors of 8 lanes; `None` when an
/// operation has no native form or an offset does not fit.
pub(crate) fn generate(flat: &Flat, stride: usize, vectors: u8) -> Option<Machine> {
    assert!(matches!(vectors, 1 | 2), "{vectors} vectors per value");
    if !flat.ops.iter().all(supports) {
        return None;
    }
    let places = ALLOCATABLE / vectors;
    let mut uses = vec![Vec::new(); flat.ops.len()];
    for (at, &id) in flat.order.iter().enumerate() {
        for operand in flat.ops[id as usize].operands() {
            uses[operand as usize].push(at as u32);
        }
    }
    let mut outputs: HashMap<Id, Vec<u32>> = HashMap::new();
    for &(reg, id) in &flat.outputs {
        outputs.entry(id).or_default().push(reg);
    }
    let mut g = Gen {
        flat,
        asm: Assembler::new().ok()?,
        consts: Vec::new(),
        const_at: HashMap::new(),
        history: Vec::new(),
        history_at: HashMap::new(),
        column_bytes: (stride * 4) as i64,
        vectors,
        places,
        loc: vec![Loc::Nowhere; flat.ops.len()],
        slot: vec![None; flat.ops.len()],
        n_slots: 0,
        holder: vec![None; places as usize],
        uses,
        outputs,
    };
    let entry = g.asm.offset();
    g.prologue();
    for at in 0..flat.order.len() {
        g.operation(at)?;
    }
    // Outputs that are inputs (a one-column reduction of a signal, say).
    for &(reg, id) in &flat.outputs {
        if let Op::Input(col) = flat.ops[id as usize] {
            for h in 0..vectors {
                g.load_input(OPERAND[0], col, h)?;
                g.store_output(OPERAND[0], reg, h)?;
            }
        }
    }
    g.epilogue();
    let buffer = g.asm.finalize().ok()?;
    Some(Machine {
        buffer,
        entry,
        consts: g.consts,
        history: g.history,
        spill_len: g.n_slots as usize * 8 * vectors as usize,
        lanes: 8 * vectors as usize,
    })
}

impl Gen<'_> {
    fn prologue(&mut self) {
        dynasm!(self.asm
            ; .arch x64
            ; mov r8, QWORD [rdi]
            ; mov r9, QWORD [rdi + 8]
            ; mov r10, QWORD [rdi + 16]
            ; mov rdx, QWORD [rdi + 24]
            ; mov rsi, QWORD [rdi + 32]
            ; mov rax, QWORD [rdi + 40]
            ; mov rcx, QWORD [rdi + 48]
            ; ->block:
        );
    }

    fn epilogue(&mut self) {
        let block = VECTOR * self.vectors as i32;
        dynasm!(self.asm
            ; .arch x64
            ; add rax, block
            ; cmp rax, rcx
            ; jb ->block
            ; vzeroupper
            ; ret
        );
    }

    /// Byte offset of a constant's 8 copies in the pool.
    fn constant(&mut self, bits: u32) -> i32 {
        if let Some(&at) = self.const_at.get(&bits) {
            return at;
        }
        let at = (self.consts.len() * 4) as i32;
        self.consts.extend([bits; 8]);
        self.const_at.insert(bits, at);
        at
    }

    fn c(&mut self, x: f32) -> i32 {
        self.constant(x.to_bits())
    }

    /// Vector `h` of input `col` into `dst`.
    fn load_input(&mut self, dst: u8, col: Col, h: u8) -> Option<()> {
        let vector_at = VECTOR * h as i32;
        match col {
            Col::Signal(k) => {
                let at = self.signal_offset(k)?.checked_add(vector_at)?;
                dynasm!(self.asm ; .arch x64 ; vmovups Ry(dst), [r8 + rax + at]);
            }
            Col::Hist { .. } => {
                let at = self.history_entry(col);
                dynasm!(self.asm
                    ; .arch x64
                    ; mov r11, QWORD [r9 + at]
                    ; vmovups Ry(dst), [r11 + rax + vector_at]
                );
            }
            Col::Const(x) => {
                let at = self.c(x);
                dynasm!(self.asm ; .arch x64 ; vmovups Ry(dst), [rsi + at]);
            }
            Col::Reg(_) => unreachable!("registers are flattened away"),
        }
        Some(())
    }

    /// Byte offset of a history column's pointer in the table.
    fn history_entry(&mut self, col: Col) -> i32 {
        let Col::Hist { slot, comp, lag } = col else {
            unreachable!("a history column")
        };
        let next = (self.history.len() * 8) as i32;
        let at = *self.history_at.entry((slot, comp, lag)).or_insert(next);
        if at == next {
            self.history.push(col);
        }
        at
    }

    fn signal_offset(&self, k: u32) -> Option<i32> {
        i32::try_from(k as i64 * self.column_bytes).ok()
    }

    /// Vector `h` of `src` into register column `reg`.
    fn store_output(&mut self, src: u8, reg: u32, h: u8) -> Option<()> {
        let at = i32::try_from(reg as usize * CHUNK * 4)
            .ok()?
            .checked_add(VECTOR * h as i32)?;
        dynasm!(self.asm ; .arch x64 ; vmovups [r10 + rax + at], Ry(src));
        Some(())
    }

    /// The register of vector `h` of the value in place `p`.
    fn reg(&self, p: u8, h: u8) -> u8 {
        p + h * self.places
    }

    /// Byte offset of vector `h` of spill slot `s`.
    fn spill_offset(&self, s: u32, h: u8) -> i32 {
        ((s * self.vectors as u32 + h as u32) * VECTOR as u32) as i32
    }

    fn next_use(&self, id: Id, after: u32) -> u32 {
        let uses = &self.uses[id as usize];
        let i = uses.partition_point(|&u| u <= after);
        uses.get(i).copied().unwrap_or(u32::MAX)
    }

    /// A register holding vector `h` of operand `k`, which is at `loc`
    /// (where it was when its operation began).
    fn operand(&mut self, id: Id, loc: Loc, k: usize, h: u8) -> Option<u8> {
        match self.flat.ops[id as usize] {
            Op::Input(col) => {
                self.load_input(OPERAND[k], col, h)?;
                Some(OPERAND[k])
            }
            _ => match loc {
                Loc::Reg(p) => Some(self.reg(p, h)),
                Loc::Spilled(s) => {
                    let at = self.spill_offset(s, h);
                    let dst = OPERAND[k];
                    dynasm!(self.asm ; .arch x64 ; vmovups Ry(dst), [rdx + at]);
                    Some(dst)
                }
                Loc::Nowhere => unreachable!("operands are scheduled first"),
            },
        }
    }

    /// A free register place, spilling the value needed farthest ahead.
    fn destination(&mut self, at: u32) -> u8 {
        if let Some(p) = self.holder.iter().position(Option::is_none) {
            return p as u8;
        }
        let (p, victim) = (0..self.places)
            .map(|p| {
                (
                    p,
                    self.holder[p as usize].expect("every place holds a value"),
                )
            })
            .max_by_key(|&(_, v)| self.next_use(v, at))
            .expect("places to choose from");
        let slot = match self.slot[victim as usize] {
            Some(s) => s,
            None => {
                let s = self.n_slots;
                self.n_slots += 1;
                self.slot[victim as usize] = Some(s);
                for h in 0..self.vectors {
                    let (offset, r) = (self.spill_offset(s, h), self.reg(p, h));
                    dynasm!(self.asm ; .arch x64 ; vmovups [rdx + offset], Ry(r));
                }
                s
            }
        };
        self.loc[victim as usize] = Loc::Spilled(slot);
        self.holder[p as usize] = None;
        p
    }

    /// Computes the value at position `at` of the order.
    fn operation(&mut self, at: usize) -> Option<()> {
        let id = self.flat.order[at];
        let op = self.flat.ops[id as usize];
        let operands = op.operands();
        let locs: Vec<Loc> = operands.iter().map(|&o| self.loc[o as usize]).collect();
        // Operands read here for the last time give up their places first;
        // the destination may be one of them, or a place whose value is
        // spilled here and read from its register: the last instruction of
        // an operation is the only one that writes it, and a vector's
        // instructions touch only that vector's registers.
        for &o in &operands {
            if self.uses[o as usize].last() == Some(&(at as u32))
                && let Loc::Reg(p) = self.loc[o as usize]
            {
                self.holder[p as usize] = None;
                self.loc[o as usize] = Loc::Nowhere;
            }
        }
        let p = self.destination(at as u32);
        for h in 0..self.vectors {
            let mut regs = [0u8; 3];
            for (k, (&o, &loc)) in operands.iter().zip(&locs).enumerate() {
                regs[k] = self.operand(o, loc, k, h)?;
            }
            self.emit(op, self.reg(p, h), regs);
        }
        self.loc[id as usize] = Loc::Reg(p);
        self.holder[p as usize] = Some(id);
        for reg in self.outputs.get(&id).cloned().unwrap_or_default() {
            for h in 0..self.vectors {
                self.store_output(self.reg(p, h), reg, h)?;
            }
        }
        if self.uses[id as usize].is_empty() {
            self.holder[p as usize] = None;
            self.loc[id as usize] = Loc::Nowhere;
        }
        Some(())
    }

    /// The instructions of `op` on one vector: operands in `regs`, result in `d`.
    fn emit(&mut self, op: Op, d: u8, regs: [u8; 3]) {
        match op {
            Op::Unary(u, _) => self.unary(u, d, regs[0]),
            Op::Binary(b, _, _) => self.binary(b, d, regs[0], regs[1]),
            Op::Select(..) => {
                let (c, a, b) = (regs[0], regs[1], regs[2]);
                self.zero(T0);
                dynasm!(self.asm
                    ; .arch x64
                    ; vcmpneqps Ry(T0), Ry(c), Ry(T0)
                    ; vblendvps Ry(d), Ry(b), Ry(a), Ry(T0)
                );
            }
            Op::Input(_) => unreachable!("inputs are not scheduled"),
        }
    }

    /// Zero in every lane of `r`. Comparisons are the predicate mnemonics
    /// (`vcmpltps`) on registers: dynasm 5.1 encodes `vcmpps` with an
    /// immediate predicate with its two sources swapped, and with a memory
    /// operand without its displacement.
    fn zero(&mut self, r: u8) {
        dynasm!(self.asm ; .arch x64 ; vxorps Ry(r), Ry(r), Ry(r));
    }

    fn flag(&mut self, d: u8, mask: u8) {
        let one = self.c(1.0);
        dynasm!(self.asm ; .arch x64 ; vandps Ry(d), Ry(mask), [rsi + one]);
    }

    fn compare(&mut self, d: u8, a: u8, b: u8, op: BinOp) {
        match op {
            BinOp::Lt => dynasm!(self.asm ; .arch x64 ; vcmpltps Ry(T0), Ry(a), Ry(b)),
            BinOp::Le => dynasm!(self.asm ; .arch x64 ; vcmpleps Ry(T0), Ry(a), Ry(b)),
            BinOp::Eq => dynasm!(self.asm ; .arch x64 ; vcmpeqps Ry(T0), Ry(a), Ry(b)),
            _ => dynasm!(self.asm ; .arch x64 ; vcmpneqps Ry(T0), Ry(a), Ry(b)),
        }
        self.flag(d, T0);
    }

    /// Rust's `f32::min`/`max` as LLVM lowers them: the x86 instruction on
    /// (b, a), then `b` where `a` is NaN.
    fn min_max(&mut self, d: u8, a: u8, b: u8, max: bool) {
        if max {
            dynasm!(self.asm ; .arch x64 ; vmaxps Ry(T0), Ry(b), Ry(a));
        } else {
            dynasm!(self.asm ; .arch x64 ; vminps Ry(T0), Ry(b), Ry(a));
        }
        dynasm!(self.asm
            ; .arch x64
            ; vcmpunordps Ry(T1), Ry(a), Ry(a)
            ; vblendvps Ry(d), Ry(T0), Ry(b), Ry(T1)
        );
    }

    fn binary(&mut self, op: BinOp, d: u8, a: u8, b: u8) {
        match op {
            BinOp::Add => dynasm!(self.asm ; .arch x64 ; vaddps Ry(d), Ry(a), Ry(b)),
            BinOp::Sub => dynasm!(self.asm ; .arch x64 ; vsubps Ry(d), Ry(a), Ry(b)),
            BinOp::Mul => dynasm!(self.asm ; .arch x64 ; vmulps Ry(d), Ry(a), Ry(b)),
            BinOp::Div => dynasm!(self.asm ; .arch x64 ; vdivps Ry(d), Ry(a), Ry(b)),
            BinOp::Min => self.min_max(d, a, b, false),
            BinOp::Max => self.min_max(d, a, b, true),
            BinOp::Lt => self.compare(d, a, b, op),
            BinOp::Le => self.compare(d, a, b, op),
            BinOp::Eq => self.compare(d, a, b, op),
            BinOp::Ne => self.compare(d, a, b, op),
            BinOp::And | BinOp::Or => {
                self.zero(T1);
                dynasm!(self.asm
                    ; .arch x64
                    ; vcmpneqps Ry(T0), Ry(a), Ry(T1)
                    ; vcmpneqps Ry(T1), Ry(b), Ry(T1)
                );
                if op == BinOp::And {
                    dynasm!(self.asm ; .arch x64 ; vandps Ry(T0), Ry(T0), Ry(T1));
                } else {
                    dynasm!(self.asm ; .arch x64 ; vorps Ry(T0), Ry(T0), Ry(T1));
                }
                self.flag(d, T0);
            }
            BinOp::Pow | BinOp::Atan2 | BinOp::Mod => {
                unreachable!("not generated (see `supports`)")
            }
        }
    }

    fn unary(&mut self, op: UnOp, d: u8, a: u8) {
        match op {
            UnOp::Neg => {
                let sign = self.constant(SIGN);
                dynasm!(self.asm ; .arch x64 ; vxorps Ry(d), Ry(a), [rsi + sign]);
            }
            UnOp::Abs => {
                let abs = self.constant(ABS);
                dynasm!(self.asm ; .arch x64 ; vandps Ry(d), Ry(a), [rsi + abs]);
            }
            UnOp::Not => {
                self.zero(T0);
                dynasm!(self.asm ; .arch x64 ; vcmpeqps Ry(T0), Ry(a), Ry(T0));
                self.flag(d, T0);
            }
            UnOp::Sqrt => dynasm!(self.asm ; .arch x64 ; vsqrtps Ry(d), Ry(a)),
            UnOp::Square => dynasm!(self.asm ; .arch x64 ; vmulps Ry(d), Ry(a), Ry(a)),
            UnOp::Floor => dynasm!(self.asm ; .arch x64 ; vroundps Ry(d), Ry(a), FLOOR),
            UnOp::Sign => {
                // 1 above zero, -1 below, x * 0 otherwise (keeps ±0 and NaN).
                let (one, minus) = (self.c(1.0), self.c(-1.0));
                self.zero(T1);
                dynasm!(self.asm
                    ; .arch x64
                    ; vmulps Ry(T0), Ry(a), Ry(T1)
                    ; vcmpgtps Ry(T1), Ry(a), Ry(T1)
                    ; vblendvps Ry(T0), Ry(T0), [rsi + one], Ry(T1)
                );
                self.zero(T1);
                dynasm!(self.asm
                    ; .arch x64
                    ; vcmpltps Ry(T1), Ry(a), Ry(T1)
                    ; vblendvps Ry(d), Ry(T0), [rsi + minus], Ry(T1)
                );
            }
            UnOp::Exp => self.exp(d, a),
            UnOp::Wrap => self.wrap(d, a),
            UnOp::Log
            | UnOp::Sin
            | UnOp::Cos
            | UnOp::Tan
            | UnOp::Asin
            | UnOp::Acos
            | UnOp::Tanh
            | UnOp::Erf => {
                unreachable!("not generated (see `supports`)")
            }
        }
    }

    /// `fastmath::exp`, operation for operation.
    fn exp(&mut self, d: u8, x: u8) {
        use crate::fastmath::exp_constants as k;
        let (lo, hi) = (self.c(k::LOWEST), self.c(k::HIGHEST));
        let (log2e, rounder, ln2_hi, ln2_lo) = (
            self.c(k::LOG2E),
            self.c(k::ROUNDER),
            self.c(k::LN2_HI),
            self.c(k::LN2_LO),
        );
        let bias = self.constant(127);
        let taylor: Vec<i32> = k::TAYLOR.iter().map(|&t| self.c(t)).collect();
        let (a, b, c, e) = (T0, T1, OPERAND[2], OPERAND[1]);
        dynasm!(self.asm
            ; .arch x64
            // xc = clamp(x, -104, 89): max then min (NaN is restored at the end)
            ; vmaxps Ry(a), Ry(x), [rsi + lo]
            ; vminps Ry(a), Ry(a), [rsi + hi]
            // t = xc * log2(e) + rounder; n_float = t - rounder; n = bits(t) - bits(rounder)
            ; vmulps Ry(b), Ry(a), [rsi + log2e]
            ; vaddps Ry(b), Ry(b), [rsi + rounder]
            ; vsubps Ry(c), Ry(b), [rsi + rounder]
            ; vpsubd Ry(b), Ry(b), [rsi + rounder]
            // r = (xc - n_float * ln2_hi) - n_float * ln2_lo
            ; vmulps Ry(e), Ry(c), [rsi + ln2_hi]
            ; vsubps Ry(a), Ry(a), Ry(e)
            ; vmulps Ry(e), Ry(c), [rsi + ln2_lo]
            ; vsubps Ry(a), Ry(a), Ry(e)
        );
        // Horner from the innermost coefficient: p = k0 + r * (k1 + r * (...))
        let last = taylor.len() - 1;
        let top = taylor[last];
        dynasm!(self.asm ; .arch x64 ; vmulps Ry(c), Ry(a), [rsi + top]);
        for i in (0..last).rev() {
            let coefficient = taylor[i];
            dynasm!(self.asm ; .arch x64 ; vaddps Ry(c), Ry(c), [rsi + coefficient]);
            if i > 0 {
                dynasm!(self.asm ; .arch x64 ; vmulps Ry(c), Ry(c), Ry(a));
            }
        }
        dynasm!(self.asm
            ; .arch x64
            // 2^n = 2^(n >> 1) * 2^(n - (n >> 1)), each from exponent bits
            ; vpsrad Ry(e), Ry(b), 1
            ; vpsubd Ry(b), Ry(b), Ry(e)
            ; vpaddd Ry(e), Ry(e), [rsi + bias]
            ; vpslld Ry(e), Ry(e), 23
            ; vpaddd Ry(b), Ry(b), [rsi + bias]
            ; vpslld Ry(b), Ry(b), 23
            ; vmulps Ry(c), Ry(c), Ry(e)
            ; vmulps Ry(c), Ry(c), Ry(b)
            // NaN in, NaN out
            ; vcmpunordps Ry(a), Ry(x), Ry(x)
            ; vblendvps Ry(d), Ry(c), Ry(x), Ry(a)
        );
    }

    /// `fastmath::wrap`: `x - 2pi floor((x + pi) / 2pi)`, then one turn up
    /// where that is at or below -pi.
    fn wrap(&mut self, d: u8, x: u8) {
        use std::f32::consts::{PI, TAU};
        let (pi, tau, minus_pi) = (self.c(PI), self.c(TAU), self.c(-PI));
        dynasm!(self.asm
            ; .arch x64
            ; vaddps Ry(T0), Ry(x), [rsi + pi]
            ; vdivps Ry(T0), Ry(T0), [rsi + tau]
            ; vroundps Ry(T0), Ry(T0), FLOOR
            ; vmulps Ry(T0), Ry(T0), [rsi + tau]
            ; vsubps Ry(T0), Ry(x), Ry(T0)
            ; vmovups Ry(T1), [rsi + minus_pi]
            ; vcmpleps Ry(T1), Ry(T0), Ry(T1)
            ; vaddps Ry(OPERAND[1]), Ry(T0), [rsi + tau]
            ; vblendvps Ry(d), Ry(T0), Ry(OPERAND[1]), Ry(T1)
        );
    }
}
