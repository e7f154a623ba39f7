//! The reference interpreter: a spec's checked tree walked env by env, in f64.
//!
//! It shares nothing with the compiled path but the checked spec and the
//! language's scalar semantics: no IR, no folding, no registers, its own
//! history, states and potentials. Tests use it as the oracle for the optimiser and
//! the evaluator; the benchmark uses it as the slow baseline.

use pbrsc_lang::check::{
    CheckedSpec, ExprId, Form, HKind, Leaves, LetId, Progress, Shaping, Ty, Value, VariantTerm,
    evaluate,
};
use pbrsc_schema::{SignalBatch, SignalId};
use std::collections::{HashMap, VecDeque};

/// The rewards of one step, as the reference computes them.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkRewards {
    pub total: Vec<f64>,
    /// Term-major, `n_terms x n_envs`.
    pub terms: Vec<f64>,
}

pub struct TreeWalker<'s> {
    spec: &'s CheckedSpec,
    terms: Vec<VariantTerm>,
    n_envs: usize,
    /// Every `prev` node, and for each, per env, past operand values (newest first).
    prev_nodes: Vec<ExprId>,
    prev_index: HashMap<ExprId, usize>,
    history: Vec<Vec<VecDeque<Value>>>,
    /// Per `state` let (by let index), per env, its past values (newest first).
    state_history: HashMap<LetId, Vec<VecDeque<Value>>>,
    /// `[term][env]`, used by potential terms only.
    potentials: Vec<f64>,
    /// Each scheduled constant's factor at the progress last set.
    factors: Vec<f64>,
}

/// The leaves of one env at one step.
struct EnvLeaves<'w> {
    signals: &'w SignalBatch,
    env: usize,
    lets: Vec<Option<Value>>,
    prev_index: &'w HashMap<ExprId, usize>,
    history: &'w [Vec<VecDeque<Value>>],
    state_history: &'w HashMap<LetId, Vec<VecDeque<Value>>>,
    factors: &'w [f64],
}

impl Leaves for EnvLeaves<'_> {
    fn signal(&mut self, signal: SignalId, components: &[u16], ty: Ty) -> Value {
        let read = |c: u16| self.signals.get(signal, c as usize, self.env) as f64;
        match ty {
            Ty::Scalar => Value::Scalar(read(components[0])),
            Ty::Vector(_) => Value::Vector(components.iter().map(|&c| read(c)).collect()),
        }
    }

    fn let_value(&mut self, id: LetId) -> Value {
        self.lets[id.0 as usize]
            .clone()
            .expect("lets are evaluated in order")
    }

    fn prev(&mut self, node: ExprId, lag: u32, ty: Ty) -> Value {
        let past = &self.history[self.prev_index[&node]][self.env];
        past.get(lag as usize - 1)
            .cloned()
            .unwrap_or_else(|| Value::zero(ty))
    }

    fn recur(&mut self, state: LetId, lag: u32, ty: Ty) -> Value {
        self.state_history[&state][self.env]
            .get(lag as usize - 1)
            .cloned()
            .unwrap_or_else(|| Value::zero(ty))
    }

    fn param(&mut self, k: u16) -> f64 {
        self.factors[k as usize]
    }
}

impl<'s> TreeWalker<'s> {
    /// Scheduled constants take their values at `progress` from the next
    /// step on (term weights are the program's: their curricula are the
    /// evaluator's epilogue's, tested there).
    pub fn set_progress(&mut self, progress: Progress) {
        self.factors = (self.spec.params.iter())
            .map(|p| p.schedule.factor(progress))
            .collect();
    }

    pub fn new(spec: &'s CheckedSpec, shaping: Option<Shaping>, n_envs: usize) -> Self {
        let terms = spec.variant(shaping).terms;
        let prev_nodes: Vec<ExprId> = spec
            .hir
            .iter()
            .filter(|(_, e)| matches!(e.kind, HKind::Prev(..)))
            .map(|(id, _)| id)
            .collect();
        let prev_index = prev_nodes
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect();
        let state_history = spec
            .lets
            .iter()
            .enumerate()
            .filter(|(_, l)| l.state)
            .map(|(i, _)| (LetId(i as u32), vec![VecDeque::new(); n_envs]))
            .collect();
        TreeWalker {
            spec,
            n_envs,
            state_history,
            history: vec![vec![VecDeque::new(); n_envs]; prev_nodes.len()],
            prev_nodes,
            prev_index,
            potentials: vec![0.0; terms.len() * n_envs],
            terms,
            factors: (spec.params.iter())
                .map(|p| p.schedule.factor(Progress::default()))
                .collect(),
        }
    }

    fn leaves<'w>(&'w self, signals: &'w SignalBatch, env: usize) -> EnvLeaves<'w> {
        let mut leaves = EnvLeaves {
            signals,
            env,
            lets: vec![None; self.spec.lets.len()],
            prev_index: &self.prev_index,
            history: &self.history,
            state_history: &self.state_history,
            factors: &self.factors,
        };
        for (i, l) in self.spec.lets.iter().enumerate() {
            let v = evaluate(&self.spec.hir, l.expr, &mut leaves);
            leaves.lets[i] = Some(v);
        }
        leaves
    }

    fn scalar(&self, id: ExprId, leaves: &mut EnvLeaves) -> f64 {
        evaluate(&self.spec.hir, id, leaves)
            .as_scalar()
            .expect("terms are scalars")
    }

    pub fn eval(&mut self, signals: &SignalBatch) -> WalkRewards {
        let n = self.n_envs;
        let mut out = WalkRewards {
            total: vec![0.0; n],
            terms: vec![0.0; self.terms.len() * n],
        };
        let settings = &self.spec.settings;
        let read = |s: Option<SignalId>, env: usize| s.map(|s| signals.get(s, 0, env) as f64);
        for env in 0..n {
            let mut leaves = self.leaves(signals, env);
            let dt = read(self.spec.dt_signal.filter(|_| settings.scale_by_dt), env);
            let done = read(self.spec.done_signal, env).is_some_and(|d| d != 0.0);
            let (mut clipped, mut exempt) = (0.0, 0.0);
            let mut new_potentials = Vec::new();
            for (t, term) in self.terms.iter().enumerate() {
                let value = self.scalar(term.expr, &mut leaves);
                let reward = match term.form {
                    Form::Reward => term.weight * value * dt.unwrap_or(1.0),
                    Form::Potential => {
                        new_potentials.push((t, value));
                        let previous = self.potentials[t * n + env];
                        if done {
                            0.0
                        } else {
                            term.weight * (settings.gamma_s * value - previous)
                        }
                    }
                };
                out.terms[t * n + env] = reward;
                if settings.only_positive && !term.clipped {
                    exempt += reward;
                } else {
                    clipped += reward;
                }
            }
            if settings.only_positive {
                clipped = clipped.max(0.0);
            }
            out.total[env] = clipped + exempt;
            // This step's operand of every `prev`, to read on the next steps.
            let pushed: Vec<Value> = self
                .prev_nodes
                .iter()
                .map(|&p| match self.spec.hir.get(p).kind {
                    HKind::Prev(x, _) => evaluate(&self.spec.hir, x, &mut leaves),
                    _ => unreachable!("prev nodes only"),
                })
                .collect();
            let states: Vec<(LetId, Value)> = self
                .state_history
                .keys()
                .map(|&id| (id, leaves.lets[id.0 as usize].clone().expect("evaluated")))
                .collect();
            for (t, v) in new_potentials {
                self.potentials[t * n + env] = v;
            }
            for (id, v) in states {
                let past = &mut self.state_history.get_mut(&id).expect("a state")[env];
                past.push_front(v);
                past.truncate(pbrsc_lang::check::MAX_LAG as usize);
            }
            for (i, v) in pushed.into_iter().enumerate() {
                let past = &mut self.history[i][env];
                past.push_front(v);
                past.truncate(pbrsc_lang::check::MAX_LAG as usize);
            }
        }
        out
    }

    /// New episodes for `env_ids`: history cleared, potentials from `signals`.
    pub fn reset(&mut self, env_ids: &[usize], signals: &SignalBatch) {
        let n = self.n_envs;
        for &env in env_ids {
            for past in &mut self.history {
                past[env].clear();
            }
            for past in self.state_history.values_mut() {
                past[env].clear();
            }
            let mut leaves = self.leaves(signals, env);
            let values: Vec<(usize, f64)> = self
                .terms
                .iter()
                .enumerate()
                .filter(|(_, t)| t.form == Form::Potential)
                .map(|(i, t)| (i, self.scalar(t.expr, &mut leaves)))
                .collect();
            for (t, v) in values {
                self.potentials[t * n + env] = v;
            }
        }
    }

    pub fn reset_all(&mut self, signals: &SignalBatch) {
        let all: Vec<usize> = (0..self.n_envs).collect();
        self.reset(&all, signals);
    }
}
