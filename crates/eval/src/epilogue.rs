//! The step from term values to rewards: weights, `dt`, potential differences, clipping, the total.

use super::codegen::{CHUNK, Code, Col};
use super::kernels::{Frame, Src};
use super::lanes::Lanes;
use pbrsc_lang::check::{Form, Progress, Schedule};
use pbrsc_lang::ir::{Handle, Program};

/// What the epilogue writes, shared by the tasks of one evaluation (each
/// writes its own lanes; see `lanes.rs`).
pub(crate) struct Outputs<'a> {
    /// `[term][env]`
    pub terms: Lanes<'a>,
    /// `[env]`
    pub total: Lanes<'a>,
    /// `[potential][env]`: each potential's value at the last signals seen.
    pub potentials: Lanes<'a>,
}

/// How one term turns its value column into reward.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TermRun {
    form: Form,
    /// The weight applied: the program's, times its curriculum's factor.
    weight: f32,
    /// The program's weight, and the schedule of its factor, if any.
    program_weight: f64,
    curriculum: Option<Schedule>,
    value: Col,
    /// Index among the potential terms, for their previous values.
    potential: Option<usize>,
    clipped: bool,
}

/// The step from term values to rewards and the total.
pub(crate) struct Epilogue {
    pub runs: Vec<TermRun>,
    pub gamma_s: f32,
    pub dt: Option<Col>,
    pub done: Option<Col>,
    pub only_positive: bool,
}

/// Each term's run, and the value nodes of the potential terms in order.
pub(crate) fn term_runs(program: &Program, code: &Code) -> (Vec<TermRun>, Vec<Handle>) {
    let mut potentials = Vec::new();
    let runs = program
        .terms()
        .iter()
        .zip(program.term_defs())
        .enumerate()
        .map(|(t, (meta, def))| {
            let potential = (meta.form == Form::Potential).then(|| {
                potentials.push(def.value);
                potentials.len() - 1
            });
            TermRun {
                form: meta.form,
                weight: def.weight as f32,
                program_weight: def.weight,
                curriculum: def.curriculum,
                value: code.roots[t],
                potential,
                clipped: def.clipped,
            }
        })
        .collect();
    (runs, potentials)
}

/// The lanes of a column as a slice (a constant is spread into `buf`).
#[inline(always)]
pub(crate) fn materialize<'a>(src: Src<'a>, buf: &'a mut [f32; CHUNK], len: usize) -> &'a [f32] {
    match src {
        Src::Slice(s) => s,
        Src::Splat(x) => {
            buf[..len].fill(x);
            &buf[..len]
        }
    }
}

impl TermRun {
    /// The weight it applies now.
    pub fn weight(&self) -> f32 {
        self.weight
    }

    /// Whether a curriculum moves its weight.
    pub fn scheduled(&self) -> bool {
        self.curriculum.is_some()
    }
}

impl Epilogue {
    /// Sets every scheduled weight to its value at `progress` (in f64, then
    /// rounded once, so a factor of 1 gives the program's weight exactly).
    pub(crate) fn set_progress(&mut self, progress: Progress) {
        for run in &mut self.runs {
            if let Some(s) = run.curriculum {
                run.weight = (run.program_weight * s.factor(progress)) as f32;
            }
        }
    }

    /// Term rewards and the total for the frame's lanes (`[term][env]` and
    /// `[env]` of `n` envs); updates previous potentials (`[potential][env]`).
    #[inline(always)]
    pub(crate) fn apply(&self, regs: &[f32], frame: &Frame, out: &Outputs, n: usize) {
        let (start, len) = (frame.start, frame.len);
        // SAFETY (here and below): the frame's lanes are its task's, and
        // each output slice is made once per chunk.
        let total = unsafe { out.total.slice_mut(start, len) };
        total.fill(0.0);
        let mut value_buf = [0.0f32; CHUNK];
        let mut dt_buf = [0.0f32; CHUNK];
        let mut done_buf = [0.0f32; CHUNK];
        let dt = self
            .dt
            .map(|c| materialize(frame.read(c, regs), &mut dt_buf, len));
        let done = self
            .done
            .map(|c| materialize(frame.read(c, regs), &mut done_buf, len));
        // Clipped terms first, then the clip, then the terms added after it.
        for pass_clipped in [true, false] {
            for (t, run) in self.runs.iter().enumerate() {
                let in_pass = if self.only_positive {
                    run.clipped == pass_clipped
                } else {
                    pass_clipped
                };
                if !in_pass {
                    continue;
                }
                let value = materialize(frame.read(run.value, regs), &mut value_buf, len);
                let term = unsafe { out.terms.slice_mut(t * n + start, len) };
                match (run.form, run.potential) {
                    (Form::Potential, Some(p)) => {
                        let previous = unsafe { out.potentials.slice_mut(p * n + start, len) };
                        let done = done.expect("a program with potentials reads `done`");
                        potential_rewards(term, value, previous, done, run.weight, self.gamma_s);
                    }
                    _ => direct_rewards(term, value, dt, run.weight),
                }
                for (s, &o) in total.iter_mut().zip(term.iter()) {
                    *s += o;
                }
            }
            if self.only_positive && pass_clipped {
                for s in total.iter_mut() {
                    *s = s.max(0.0);
                }
            }
        }
    }
}

/// `w * f(s')`, times `dt` when weights are scaled.
#[inline(always)]
fn direct_rewards(out: &mut [f32], value: &[f32], dt: Option<&[f32]>, weight: f32) {
    match dt {
        Some(dt) => {
            for ((o, &v), &d) in out.iter_mut().zip(value).zip(dt) {
                *o = weight * d * v + 0.0; // `+ 0.0` turns -0 into 0
            }
        }
        None => {
            for (o, &v) in out.iter_mut().zip(value) {
                *o = weight * v + 0.0;
            }
        }
    }
}

/// `w * (gamma_s * Phi(s') - Phi(s))`, 0 where the step ended an episode;
/// `Phi(s')` becomes the previous potential.
#[inline(always)]
fn potential_rewards(
    out: &mut [f32],
    value: &[f32],
    previous: &mut [f32],
    done: &[f32],
    weight: f32,
    gamma_s: f32,
) {
    for (((o, &v), p), &d) in out.iter_mut().zip(value).zip(previous.iter_mut()).zip(done) {
        let difference = weight * (gamma_s * v - *p) + 0.0;
        *o = if d != 0.0 { 0.0 } else { difference };
        *p = v;
    }
}
