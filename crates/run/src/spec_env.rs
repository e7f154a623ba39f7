//! The humanoid whose reward is a compiled spec: [`LeggedEnv`] joined with
//! an [`Evaluator`] behind the [`VecEnv`] interface the trainer drives.
//!
//! The order inside one step is the contract between the two (ARCHITECTURE.md,
//! "Data flow of one training step"): physics, then the reward on the
//! post-step signals (`done` set where an episode ended), then the resets,
//! then the evaluator is told the reset envs' fresh signals so that their
//! previous potential and history start from the new episode.

use pbrsc_env::{EnvError, EnvStateError, LeggedEnv, Step, TermInfo, VecEnv};
use pbrsc_eval::Evaluator;
use pbrsc_lang::ir::Program;
use pbrsc_schema::SignalId;

pub struct SpecEnv {
    env: LeggedEnv,
    evaluator: Evaluator,
    terms: Vec<TermInfo>,
    reward: Vec<f32>,
    term_rewards: Vec<f32>,
    failed: Vec<bool>,
    timeout: Vec<bool>,
    /// The envs the last step reset (reused buffer).
    reset_ids: Vec<usize>,
    failed_id: SignalId,
    timeout_id: SignalId,
}

impl SpecEnv {
    /// Joins `env` with `program`'s evaluator; the program must be compiled
    /// for the env's schema.
    pub fn new(env: LeggedEnv, program: &Program) -> Result<Self, EnvError> {
        let schema = env.schema();
        // A spec's joint and body selections are indices into its robot's
        // schema: another robot of the same sizes would read other parts.
        if program.env() != schema.env {
            return Err(EnvError::Schema(format!(
                "the reward spec is for `{}`, the env's robot is `{}`",
                program.env(),
                schema.env
            )));
        }
        let mut evaluator = Evaluator::new(program, schema, env.n_envs())
            .map_err(|e| EnvError::Schema(format!("the reward spec does not fit the env: {e}")))?;
        // The reward's lanes split over the physics' threads (the same results).
        evaluator.set_threads(env.threads());
        let lookup = |name: &str| {
            schema
                .lookup(name)
                .ok_or_else(|| EnvError::Schema(format!("the env's schema lacks `{name}`")))
        };
        let (failed_id, timeout_id) = (lookup("failed")?, lookup("timeout")?);
        let terms = program
            .terms()
            .iter()
            .map(|t| TermInfo {
                name: t.name.clone(),
                baseline: t.baseline,
            })
            .collect::<Vec<_>>();
        let n_envs = env.n_envs();
        let mut joined = SpecEnv {
            reward: vec![0.0; n_envs],
            term_rewards: vec![0.0; terms.len() * n_envs],
            failed: vec![false; n_envs],
            timeout: vec![false; n_envs],
            reset_ids: Vec::with_capacity(n_envs),
            env,
            evaluator,
            terms,
            failed_id,
            timeout_id,
        };
        joined.evaluator.reset_all(joined.env.signals());
        Ok(joined)
    }

    /// The simulated robots (for play: fixed commands, poses, base states).
    pub fn humanoid(&self) -> &LeggedEnv {
        &self.env
    }

    pub(crate) fn humanoid_mut(&mut self) -> &mut LeggedEnv {
        &mut self.env
    }

    /// Keeps the step's failure and time-out flags before the resets clear them.
    fn copy_flags(&mut self) {
        let signals = self.env.signals();
        for (flag, v) in self
            .failed
            .iter_mut()
            .zip(signals.column(self.failed_id, 0))
        {
            *flag = *v != 0.0;
        }
        for (flag, v) in self
            .timeout
            .iter_mut()
            .zip(signals.column(self.timeout_id, 0))
        {
            *flag = *v != 0.0;
        }
    }

    /// Like [`VecEnv::step`], and also hands the post-step signals (before any
    /// reset) to `record`: for logging trajectories.
    pub fn step_recording(
        &mut self,
        actions: &[f32],
        record: &mut dyn FnMut(&pbrsc_schema::SignalBatch),
    ) -> Step<'_> {
        self.step_observing(actions, &mut |env| record(env.signals()))
    }

    /// Like [`VecEnv::step`], and also shows `observe` the robots right
    /// after the physics, before any reset: signals and poses of the step's
    /// outcome (a robot that fell is seen fallen, not at its reset pose).
    pub(crate) fn step_observing(
        &mut self,
        actions: &[f32],
        observe: &mut dyn FnMut(&LeggedEnv),
    ) -> Step<'_> {
        self.env.step(actions);
        observe(&self.env);
        self.finish_step()
    }

    fn finish_step(&mut self) -> Step<'_> {
        let (env, evaluator) = (&self.env, &mut self.evaluator);
        let rewards = env.in_pool(|| evaluator.eval(env.signals()));
        self.reward.copy_from_slice(rewards.total);
        self.term_rewards.copy_from_slice(rewards.terms);
        self.copy_flags();
        self.reset_ids.clear();
        self.reset_ids.extend_from_slice(self.env.reset_done());
        if !self.reset_ids.is_empty() {
            self.evaluator.reset(&self.reset_ids, self.env.signals());
        }
        Step {
            obs: self.env.observations(),
            reward: &self.reward,
            failed: &self.failed,
            timeout: &self.timeout,
            terms: &self.term_rewards,
        }
    }
}

/// Saved state: the env's bytes and the evaluator's, each behind its length.
fn split_state(state: &[u8]) -> Option<(&[u8], &[u8])> {
    let len = u64::from_le_bytes(state.get(..8)?.try_into().ok()?) as usize;
    let env = state.get(8..8usize.checked_add(len)?)?;
    Some((env, &state[8 + len..]))
}

impl VecEnv for SpecEnv {
    fn n_envs(&self) -> usize {
        self.env.n_envs()
    }

    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }

    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }

    fn terms(&self) -> &[TermInfo] {
        &self.terms
    }

    fn reset(&mut self) -> &[f32] {
        self.env.reset_all();
        self.evaluator.reset_all(self.env.signals());
        self.env.observations()
    }

    fn step(&mut self, actions: &[f32]) -> Step<'_> {
        self.env.step(actions);
        self.finish_step()
    }

    fn save_state(&self) -> Result<Vec<u8>, EnvStateError> {
        let env = self
            .env
            .save_state()
            .map_err(|e| EnvStateError::Humanoid(Box::new(e)))?;
        let evaluator = self.evaluator.save_state();
        let mut out = Vec::with_capacity(8 + env.len() + evaluator.len());
        out.extend_from_slice(&(env.len() as u64).to_le_bytes());
        out.extend_from_slice(&env);
        out.extend_from_slice(&evaluator);
        Ok(out)
    }

    fn set_progress(&mut self, iterations: u64, env_steps: u64) {
        self.evaluator.set_progress(pbrsc_lang::check::Progress {
            iterations,
            env_steps,
        });
    }

    fn scheduled_weights(&self) -> Vec<(usize, f64)> {
        let weights = self.evaluator.weights();
        let scheduled = self.evaluator.scheduled_terms().into_iter();
        scheduled.map(|t| (t, f64::from(weights[t]))).collect()
    }

    fn scheduled_constants(&self) -> Vec<(String, f64)> {
        let names = self.evaluator.constant_names();
        let values = self.evaluator.constants().into_iter();
        names.zip(values).map(|(n, v)| (n, f64::from(v))).collect()
    }

    fn load_state(&mut self, state: &[u8]) -> Result<(), EnvStateError> {
        let (env, evaluator) = split_state(state).ok_or(EnvStateError::Truncated)?;
        self.env
            .load_state(env)
            .map_err(|e| EnvStateError::Humanoid(Box::new(e)))?;
        self.evaluator
            .load_state(evaluator)
            .map_err(|e| EnvStateError::Reward(Box::new(e)))
    }
}
