//! The batched evaluator: a compiled program run over columns of N envs, with per-env state.
//!
//! ```text
//!  Program ─ codegen ─▶ register code ─ run per chunk of CHUNK lanes ─▶ term columns ─▶ total
//!                                          ▲ SignalBatch, history           │
//!                                          └────── push history, potentials ┘
//! ```
//!
//! The env calls [`Evaluator::eval`] once per control step with the signals
//! after the step (`failed`, `timeout`, `done` set for envs whose episode
//! ended), then resets those envs and calls [`Evaluator::reset`] with their
//! fresh signals. So a potential's previous value is its value at the last
//! signals the evaluator saw for that env, and a potential term is 0 on a step
//! with `done` set. History (`prev`) is zero after a reset and pushed after
//! each `eval`. Call [`Evaluator::reset_all`] with the first signals before
//! the first `eval`. Nothing is allocated per call.
//!
//! With [`Evaluator::set_threads`] an `eval` runs as tasks over disjoint
//! ranges of chunks, each with its own registers, writing only its own lanes
//! of the shared outputs, potentials and history (`lanes.rs`); every lane is
//! computed as on one thread, so the results are the same bits.

mod codegen;
mod epilogue;
mod fastmath;
mod history;
mod kernels;
mod lanes;
mod native;
pub mod reference;
mod trajectory;

#[cfg(test)]
mod tests;

pub use codegen::CHUNK;
pub use fastmath::exp as fast_exp;
pub use trajectory::{
    Trajectory, TrajectoryError, for_each_row, read_trajectory, rewards_along, rewards_of_csv,
    write_trajectory,
};

pub use kernels::Isa;

/// The instruction set this machine's evaluators run their kernels on.
pub fn kernel_isa() -> &'static str {
    Isa::detect().name()
}

use codegen::{Code, Col};
use epilogue::{Epilogue, Outputs, materialize, term_runs};
use history::{History, Reader, Writer};
use kernels::Frame;
use lanes::Lanes;
use pbrsc_lang::check::Progress;
use pbrsc_lang::ir::{Program, TermMeta};
use pbrsc_schema::{Schema, SignalBatch, SignalId};
use rayon::prelude::*;

/// A program that cannot run against a schema, or a saved state that cannot be restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("the program was compiled for `{program}`, not `{schema}`")]
    WrongEnv { program: String, schema: String },
    #[error("the program's signal layout differs from the `{0}` schema's")]
    Layout(String),
    /// Saved bytes that are not this evaluator's state; says why.
    #[error("cannot restore the reward state: {0}")]
    State(String),
}

/// The rewards of one step, borrowed from the evaluator.
#[derive(Debug, Clone, Copy)]
pub struct Rewards<'a> {
    /// Total reward per env.
    pub total: &'a [f32],
    /// Every term's reward, term-major (`n_terms x n_envs`), in `Program::terms` order.
    pub terms: &'a [f32],
    n_envs: usize,
}

impl<'a> Rewards<'a> {
    /// Term `t`'s reward for every env.
    pub fn term(&self, t: usize) -> &'a [f32] {
        &self.terms[t * self.n_envs..(t + 1) * self.n_envs]
    }
}

const STATE_MAGIC: &[u8] = b"pbrsc-eval-state";
const STATE_VERSION: u64 = 1;

pub struct Evaluator {
    n_envs: usize,
    terms: Vec<TermMeta>,
    code: Code,
    /// Potentials only, with zero history: run on envs just reset.
    reset_code: Code,
    /// Signal columns `reset_code` reads, to gather for a partial reset.
    reset_columns: Vec<u32>,
    epilogue: Epilogue,
    /// One per task of an `eval` (the first also serves resets).
    workers: Vec<Worker>,
    history: History,
    /// `[potential term][env]`: each potential's value at the last signals seen.
    potentials: Vec<f32>,
    n_potentials: usize,
    out_terms: Vec<f32>,
    out_total: Vec<f32>,
    /// Gathered signals of envs being reset, `CHUNK` lanes per column.
    scratch: Vec<f32>,
    widths: Vec<usize>,
    fingerprint: String,
    /// What `eval` runs on; every choice gives bit-identical results.
    isa: Isa,
    /// `code` as machine code, where there is a native form of it.
    native: Option<native::Native>,
    /// Register columns of the larger program (`code` or `reset_code`).
    n_regs: usize,
    /// The program, kept to compile again when a scheduled constant moves.
    program: Program,
    /// Each scheduled constant's factor, as `code` has it.
    factors: Vec<f32>,
    /// `use_kernels` was called: a new compilation makes no machine code.
    kernels_only: bool,
}

/// What compiling a program at given factors of its scheduled constants
/// makes: everything of an evaluator that depends on their values.
struct Compiled {
    code: Code,
    reset_code: Code,
    reset_columns: Vec<u32>,
    runs: Vec<epilogue::TermRun>,
    n_potentials: usize,
    n_regs: usize,
}

fn compile(program: &Program, factors: &[f32]) -> Compiled {
    let values: Vec<_> = program.term_defs().iter().map(|d| d.value).collect();
    let code = codegen::generate(program, &values, false, factors);
    let (runs, potential_values) = term_runs(program, &code);
    // Root `p` of the reset code is potential `p`.
    let reset_code = codegen::generate(program, &potential_values, true, factors);
    Compiled {
        reset_columns: signal_columns_read(&reset_code),
        n_potentials: potential_values.len(),
        n_regs: code.n_regs.max(reset_code.n_regs),
        code,
        reset_code,
        runs,
    }
}

/// Each scheduled constant's factor at `progress`, as the code multiplies by it.
fn factors_at(program: &Program, progress: Progress) -> Vec<f32> {
    let params = program.params().iter();
    params.map(|p| p.schedule.factor(progress) as f32).collect()
}

/// What one task of an evaluation writes besides the outputs.
struct Worker {
    /// `n_regs` columns of `CHUNK` lanes.
    regs: Vec<f32>,
    /// The generated code's spill area and pointer table, if there is code.
    native: Option<native::Scratch>,
}

/// Signal columns a program reads (to gather for a partial reset).
fn signal_columns_read(code: &Code) -> Vec<u32> {
    let mut columns: Vec<u32> = code
        .instrs
        .iter()
        .flat_map(|i| i.args.iter().flatten())
        .chain(&code.roots)
        .filter_map(|c| match c {
            Col::Signal(k) => Some(*k),
            _ => None,
        })
        .collect();
    columns.sort();
    columns.dedup();
    columns
}

fn signal_column(program: &Program, signal: SignalId) -> Col {
    Col::Signal(program.first_columns()[signal.index()] as u32)
}

fn check_schema(program: &Program, schema: &Schema) -> Result<Vec<usize>, EvalError> {
    if program.env() != schema.env {
        return Err(EvalError::WrongEnv {
            program: program.env().to_string(),
            schema: schema.env.to_string(),
        });
    }
    let widths: Vec<usize> = (0..schema.signals.len())
        .map(|i| schema.width(SignalId(i as u32)))
        .collect();
    let same = program.signals().len() == widths.len()
        && program
            .signals()
            .iter()
            .zip(schema.signals.iter().zip(&widths))
            .all(|(p, (s, &w))| p.name == s.name && p.width == w);
    if !same {
        return Err(EvalError::Layout(schema.env.to_string()));
    }
    Ok(widths)
}

impl Evaluator {
    /// An evaluator of `program` for `n_envs` envs whose signals `schema` lays out.
    pub fn new(program: &Program, schema: &Schema, n_envs: usize) -> Result<Evaluator, EvalError> {
        let widths = check_schema(program, schema)?;
        let factors = factors_at(program, Progress::default());
        let Compiled {
            code,
            reset_code,
            reset_columns,
            runs,
            n_potentials,
            n_regs,
        } = compile(program, &factors);
        let n_columns: usize = widths.iter().sum();
        let mut evaluator = Evaluator {
            n_envs,
            native: native::Native::new(&code, n_envs),
            terms: program.terms().to_vec(),
            history: History::new(&code.slots, n_envs),
            code,
            reset_code,
            reset_columns,
            epilogue: Epilogue {
                runs,
                gamma_s: program.gamma_s() as f32,
                dt: program.dt_signal().map(|s| signal_column(program, s)),
                done: program.done_signal().map(|s| signal_column(program, s)),
                only_positive: program.only_positive(),
            },
            workers: Vec::new(),
            potentials: vec![0.0; n_potentials * n_envs],
            n_potentials,
            out_terms: vec![0.0; program.terms().len() * n_envs],
            out_total: vec![0.0; n_envs],
            scratch: vec![0.0; n_columns * codegen::CHUNK],
            widths,
            fingerprint: program.fingerprint(),
            isa: Isa::detect(),
            n_regs,
            program: program.clone(),
            factors,
            kernels_only: false,
        };
        evaluator.set_threads(1);
        // Scheduled weights start where their schedules start.
        evaluator.set_progress(Progress::default());
        Ok(evaluator)
    }

    /// Splits each [`Evaluator::eval`] into `threads` tasks over disjoint
    /// ranges of whole chunks of envs (at most one per chunk), run in the
    /// rayon pool `eval` is called from; 1 (the default) runs it on the
    /// calling thread. Every setting computes the same results.
    pub fn set_threads(&mut self, threads: usize) {
        let tasks = threads.clamp(1, self.n_envs.div_ceil(codegen::CHUNK).max(1));
        let (n_regs, native) = (self.n_regs, self.native.as_ref());
        self.workers.resize_with(tasks, || Worker {
            regs: vec![0.0; n_regs * codegen::CHUNK],
            native: native.map(native::Native::scratch),
        });
    }

    /// Tasks per `eval` (see [`Evaluator::set_threads`]).
    pub fn threads(&self) -> usize {
        self.workers.len()
    }

    pub fn n_envs(&self) -> usize {
        self.n_envs
    }

    /// What `eval` runs the program on.
    pub fn backend(&self) -> &'static str {
        match (&self.native, self.isa) {
            (Some(_), _) => "generated AVX2 code",
            (None, Isa::Avx2) => "AVX2 kernels",
            (None, Isa::Baseline) => "baseline-target kernels",
        }
    }

    /// Runs the program on the kernels from now on, not on generated code
    /// (the same results; for comparisons).
    pub fn use_kernels(&mut self) {
        self.native = None;
        self.kernels_only = true;
        for worker in &mut self.workers {
            worker.native = None;
        }
    }

    pub fn terms(&self) -> &[TermMeta] {
        &self.terms
    }

    /// Tells the evaluator how far training has gone: every term with a
    /// curriculum takes its weight at that progress from the next `eval` on,
    /// and every scheduled constant its value (the code is compiled again
    /// when one moves: once per change of progress, never per step).
    pub fn set_progress(&mut self, progress: Progress) {
        let factors = factors_at(&self.program, progress);
        if factors != self.factors {
            self.recompile(factors);
        }
        self.epilogue.set_progress(progress);
    }

    /// The code at new factors of the scheduled constants; the history,
    /// potentials and outputs carry on (the program's shape is the same).
    fn recompile(&mut self, factors: Vec<f32>) {
        let c = compile(&self.program, &factors);
        debug_assert_eq!(c.code.slots, self.code.slots, "one history layout");
        self.native = if self.kernels_only {
            None
        } else {
            native::Native::new(&c.code, self.n_envs)
        };
        self.epilogue.runs = c.runs;
        (self.code, self.reset_code, self.reset_columns) = (c.code, c.reset_code, c.reset_columns);
        self.n_regs = c.n_regs;
        self.factors = factors;
        let (n_regs, native) = (self.n_regs, self.native.as_ref());
        for worker in &mut self.workers {
            worker.regs.resize(n_regs * codegen::CHUNK, 0.0);
            worker.native = native.map(native::Native::scratch);
        }
    }

    /// The scheduled constants' names, in `Program::params` order.
    pub fn constant_names(&self) -> impl Iterator<Item = String> + '_ {
        self.program.params().iter().map(|p| p.name.clone())
    }

    /// Each scheduled constant's value now (the `let`'s number times its
    /// factor), in `Program::params` order.
    pub fn constants(&self) -> Vec<f32> {
        let params = self.program.params().iter().zip(&self.factors);
        params.map(|(p, &f)| p.value as f32 * f).collect()
    }

    /// The weight each term applies now, in term order (the program's,
    /// times its curriculum's factor at the last progress set).
    pub fn weights(&self) -> Vec<f32> {
        self.epilogue.runs.iter().map(|r| r.weight()).collect()
    }

    /// The indices of the terms a curriculum moves.
    pub fn scheduled_terms(&self) -> Vec<usize> {
        let runs = self.epilogue.runs.iter().enumerate();
        runs.filter(|(_, r)| r.scheduled())
            .map(|(t, _)| t)
            .collect()
    }

    fn check_batch(&self, signals: &SignalBatch) {
        assert_eq!(
            signals.n_envs(),
            self.n_envs,
            "the signal batch is for a different number of envs"
        );
        let same_layout = signals.n_signals() == self.widths.len()
            && (0..self.widths.len()).all(|i| signals.width(SignalId(i as u32)) == self.widths[i]);
        assert!(
            same_layout,
            "the signal batch is laid out for a different schema"
        );
    }

    /// The rewards of the step whose resulting signals are `signals`.
    pub fn eval(&mut self, signals: &SignalBatch) -> Rewards<'_> {
        self.check_batch(signals);
        let n = self.n_envs;
        let pass = Pass {
            code: &self.code,
            epilogue: &self.epilogue,
            native: self.native.as_ref(),
            isa: self.isa,
            signals: signals.as_slice(),
            n,
            history: self.history.view(),
            out: Outputs {
                terms: Lanes::new(&mut self.out_terms),
                total: Lanes::new(&mut self.out_total),
                potentials: Lanes::new(&mut self.potentials),
            },
        };
        let n_chunks = n.div_ceil(codegen::CHUNK);
        let tasks = self.workers.len();
        match &mut self.workers[..] {
            [worker] => pass.run(worker, 0..n_chunks),
            // Lane ownership (`lanes.rs`): task `w`'s chunks are its own.
            workers => workers.par_iter_mut().enumerate().for_each(|(w, worker)| {
                pass.run(worker, w * n_chunks / tasks..(w + 1) * n_chunks / tasks)
            }),
        }
        self.history.advance();
        Rewards {
            total: &self.out_total,
            terms: &self.out_terms,
            n_envs: self.n_envs,
        }
    }

    /// Starts new episodes for `env_ids`: their history is zeroed and their
    /// potentials taken from `signals` (the states they were reset to).
    pub fn reset(&mut self, env_ids: &[usize], signals: &SignalBatch) {
        self.check_batch(signals);
        for &env in env_ids {
            assert!(env < self.n_envs, "env {env} of {}", self.n_envs);
            self.history.reset_env(env);
        }
        if self.n_potentials == 0 {
            return;
        }
        let (n, data) = (self.n_envs, signals.as_slice());
        for group in env_ids.chunks(codegen::CHUNK) {
            for &k in &self.reset_columns {
                let column = &mut self.scratch[k as usize * codegen::CHUNK..][..group.len()];
                for (lane, &env) in column.iter_mut().zip(group) {
                    *lane = data[k as usize * n + env];
                }
            }
            // One thread: every lane is this one's.
            let frame = Frame {
                signals: &self.scratch,
                stride: codegen::CHUNK,
                history: self.history.view(),
                start: 0,
                len: group.len(),
            };
            let regs = &mut self.workers[0].regs;
            kernels::run(&self.reset_code, regs, &frame);
            for (p, &root) in self.reset_code.roots.iter().enumerate() {
                let mut buf = [0.0f32; codegen::CHUNK];
                let values = materialize(frame.read(root, regs), &mut buf, group.len());
                for (&env, &v) in group.iter().zip(values) {
                    self.potentials[p * n + env] = v;
                }
            }
        }
    }

    /// Starts new episodes for every env (see [`Evaluator::reset`]).
    pub fn reset_all(&mut self, signals: &SignalBatch) {
        self.check_batch(signals);
        self.history.reset_all();
        let n = self.n_envs;
        for start in (0..n).step_by(codegen::CHUNK) {
            let len = codegen::CHUNK.min(n - start);
            // One thread: every lane is this one's.
            let frame = Frame {
                signals: signals.as_slice(),
                stride: n,
                history: self.history.view(),
                start,
                len,
            };
            let regs = &mut self.workers[0].regs;
            kernels::run(&self.reset_code, regs, &frame);
            for (p, &root) in self.reset_code.roots.iter().enumerate() {
                let mut buf = [0.0f32; codegen::CHUNK];
                let values = materialize(frame.read(root, regs), &mut buf, len);
                self.potentials[p * n + start..][..len].copy_from_slice(values);
            }
        }
    }

    /// The per-env state (history, previous potentials), for checkpoints.
    pub fn save_state(&self) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.bytes(STATE_MAGIC);
        w.u64(STATE_VERSION);
        w.bytes(self.fingerprint.as_bytes());
        w.u64(self.n_envs as u64);
        let mut history = Vec::with_capacity(self.history.saved_len());
        self.history.save(&mut history);
        w.floats(&history);
        w.floats(&self.potentials);
        w.0
    }

    /// Restores what [`Evaluator::save_state`] saved, from an evaluator of the
    /// same program and number of envs. On error nothing changes.
    pub fn load_state(&mut self, bytes: &[u8]) -> Result<(), EvalError> {
        let fail = EvalError::State;
        let mut r = Reader { bytes };
        if r.bytes().map_err(fail)? != STATE_MAGIC {
            return Err(fail("it is not a reward state".into()));
        }
        let version = r.u64().map_err(fail)?;
        if version != STATE_VERSION {
            return Err(fail(format!(
                "it has version {version}, this pbrsc reads {STATE_VERSION}"
            )));
        }
        if r.bytes().map_err(fail)? != self.fingerprint.as_bytes() {
            return Err(fail("it was saved by a different reward program".into()));
        }
        let n_envs = r.u64().map_err(fail)?;
        if n_envs != self.n_envs as u64 {
            return Err(fail(format!("it holds {n_envs} envs, not {}", self.n_envs)));
        }
        let history = r.floats(self.history.saved_len()).map_err(fail)?;
        let potentials = r.floats(self.potentials.len()).map_err(fail)?;
        if !r.bytes.is_empty() {
            return Err(fail("it has trailing bytes".into()));
        }
        self.history.load(&history);
        self.potentials.copy_from_slice(&potentials);
        Ok(())
    }
}

/// One evaluation's program, inputs and outputs, shared by its tasks.
struct Pass<'a> {
    code: &'a Code,
    epilogue: &'a Epilogue,
    native: Option<&'a native::Native>,
    isa: Isa,
    signals: &'a [f32],
    n: usize,
    history: history::HistoryView<'a>,
    out: Outputs<'a>,
}

impl Pass<'_> {
    /// Evaluates chunks `chunks`, whose lanes the calling task owns.
    fn run(&self, worker: &mut Worker, chunks: std::ops::Range<usize>) {
        match self.isa {
            Isa::Baseline => self.run_chunks(worker, chunks),
            // SAFETY: `Isa::detect` returns `Avx2` only where the CPU has AVX2.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.run_chunks_avx2(worker, chunks) },
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx2 => self.run_chunks(worker, chunks),
        }
    }

    /// [`Pass::run_chunks`] compiled for AVX2: the same code on 8 lanes per
    /// instruction instead of 4 (no FMA contraction, so the same results).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_chunks_avx2(&self, worker: &mut Worker, chunks: std::ops::Range<usize>) {
        self.run_chunks(worker, chunks)
    }

    /// Every chunk of the range: the code, the epilogue, the history push.
    /// Inlined (with everything it calls) into each instruction-set variant.
    #[inline(always)]
    fn run_chunks(&self, worker: &mut Worker, chunks: std::ops::Range<usize>) {
        for chunk in chunks {
            let start = chunk * codegen::CHUNK;
            let len = codegen::CHUNK.min(self.n - start);
            // The chunk's lanes are the calling task's (`run`'s promise).
            let frame = Frame {
                signals: self.signals,
                stride: self.n,
                history: self.history,
                start,
                len,
            };
            let ran = match (self.native, &mut worker.native) {
                (Some(native), Some(scratch)) => native.run(scratch, &mut worker.regs, &frame),
                _ => false,
            };
            if !ran {
                kernels::run(self.code, &mut worker.regs, &frame);
            }
            self.epilogue.apply(&worker.regs, &frame, &self.out, self.n);
            push_history(self.code, &worker.regs, &frame);
        }
    }
}

/// Records this step's value of every history slot for the frame's lanes,
/// after every read of them.
#[inline(always)]
fn push_history(code: &Code, regs: &[f32], frame: &Frame) {
    let (start, len, history) = (frame.start, frame.len, &frame.history);
    for (slot, cols) in code.tracked.iter().enumerate() {
        for (comp, &col) in cols.iter().enumerate() {
            if let Col::Hist {
                slot: s,
                comp: c,
                lag,
            } = col
            {
                let from = (s as usize, c as usize, lag as usize);
                // SAFETY: the frame's lanes are its task's; no slice of them lives.
                unsafe { history.push_from(from, (slot, comp), start, len) };
                continue;
            }
            // SAFETY: as above.
            let next = unsafe { history.next_lanes(slot, comp, start, len) };
            match col {
                Col::Reg(r) => next.copy_from_slice(&regs[r as usize * codegen::CHUNK..][..len]),
                Col::Signal(k) => {
                    next.copy_from_slice(&frame.signals[k as usize * frame.stride + start..][..len])
                }
                Col::Const(c) => next.fill(c),
                Col::Hist { .. } => unreachable!("pushed above"),
            }
        }
    }
}
