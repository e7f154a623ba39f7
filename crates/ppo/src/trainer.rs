//! The PPO training loop over a `VecEnv`: rollout, returns, update, stats, checkpoints, rollback.
//!
//! One [`Trainer::iteration`] is rsl_rl's `learn` loop body: `num_steps_per_env`
//! steps of every env under the current policy, GAE on the rollout, then
//! `num_learning_epochs x num_mini_batches` gradient steps. Before each
//! iteration the trainer keeps a [`Snapshot`] of everything that determines
//! the run (env included); when a NaN or infinity appears, it rolls back to
//! that snapshot and returns an error naming where the value came from, so
//! [`Trainer::save_checkpoint`] afterwards writes the last good state and a
//! bad state never reaches disk.

use std::path::Path;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use pbrsc_env::{Step, TermInfo, VecEnv};

use super::checkpoint::{self, Checkpoint, Snapshot};
use super::config::{ConfigError, PpoConfig};
use super::error::{CheckpointError, NonFinite, Site, TrainError};
use super::learner::{Learner, Packing, StepFault};
use super::loss::{self, Minibatch};
use super::model::ActorCritic;
use super::policy::Policy;
use super::rollout::Rollout;
use super::stats::{EpisodeTracker, IterationStats};
use pbrsc_config::SettingError;
use pbrsc_nn::adam::Adam;
use pbrsc_nn::bf16::Bf16;
use pbrsc_nn::mlp::WorkspacePool;

/// RNG streams derived from the run's seed (stream 0 is the weight init).
const SAMPLE_STREAM: u64 = 1;
const SHUFFLE_STREAM: u64 = 2;

/// Why an iteration stopped, before the trainer rolled back.
enum Fault {
    NonFinite(Site, f32),
    Env(String),
}

/// Means over the gradient steps of one update.
#[derive(Default)]
struct UpdateMeans {
    surrogate: f64,
    value: f64,
    entropy: f64,
    kl: f64,
}

/// PPO on a batched env.
pub struct Trainer<E: VecEnv> {
    env: E,
    config: PpoConfig,
    seed: u64,
    spec_hash: String,
    /// The run layer's whole config, kept in every checkpoint.
    run_config: Option<String>,
    learner: Learner,
    rollout: Rollout,
    minibatch: Minibatch,
    tracker: EpisodeTracker,
    obs: Vec<f32>,
    sample_rng: ChaCha8Rng,
    shuffle_rng: ChaCha8Rng,
    iteration: u64,
    total_env_steps: u64,
    actor_pool: WorkspacePool,
    critic_pool: WorkspacePool,
    /// The rollout's weights, packed for the forward products at its start.
    packing: Packing,
    /// Policy mean and value of the current observations.
    mean: Vec<f32>,
    values: Vec<f32>,
    /// The env's terms, kept so they can be named while a `Step` borrows the env.
    terms: Vec<TermInfo>,
}

fn first_non_finite(values: &[f32]) -> Option<(usize, f32)> {
    values
        .iter()
        .position(|v| !v.is_finite())
        .map(|i| (i, values[i]))
}

/// A run that asks for bfloat16 products on a CPU without them stops here,
/// rather than training in f32 under a config that says bf16.
fn check_precision(config: &PpoConfig) -> Result<(), TrainError> {
    for (key, precision) in [
        ("forward_precision", config.forward_precision),
        ("backward_precision", config.backward_precision),
    ] {
        Bf16::for_precision(precision)
            .map_err(|e| ConfigError::Setting(SettingError::rule(key, e.to_string())))?;
    }
    Ok(())
}

fn check_env_sizes(env: &impl VecEnv, config: &PpoConfig) -> Result<(), TrainError> {
    let (n, obs, act) = (env.n_envs(), env.obs_dim(), env.action_dim());
    if n == 0 || obs == 0 || act == 0 {
        return Err(TrainError::Env(format!(
            "needs at least one env, observation and action (has {n} envs, {obs} observations, {act} actions)"
        )));
    }
    let rows = n * config.num_steps_per_env;
    if rows < config.num_mini_batches {
        return Err(TrainError::Config(ConfigError::Setting(
            SettingError::rule(
                "num_mini_batches",
                format!(
                    "a rollout of {n} envs x {} steps has {rows} rows, fewer than {} minibatches",
                    config.num_steps_per_env, config.num_mini_batches
                ),
            ),
        )));
    }
    Ok(())
}

impl<E: VecEnv> Trainer<E> {
    /// A fresh run on `env`: resets it and initializes the model from `seed`.
    pub fn new(mut env: E, config: &PpoConfig, seed: u64) -> Result<Self, TrainError> {
        config.validate()?;
        check_precision(config)?;
        check_env_sizes(&env, config)?;
        let (n, obs_dim, action_dim) = (env.n_envs(), env.obs_dim(), env.action_dim());
        let obs = env.reset().to_vec();
        if obs.len() != n * obs_dim {
            return Err(TrainError::Env(format!(
                "reset returned {} values, expected {n} x {obs_dim}",
                obs.len()
            )));
        }
        if let Some((at, value)) = first_non_finite(&obs) {
            let site = Site::Observation {
                step: None,
                env: at / obs_dim,
                component: at % obs_dim,
            };
            return Err(TrainError::NonFinite(NonFinite {
                iteration: 0,
                site,
                value,
                rolled_back: false,
            }));
        }
        let stream = |s| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(s);
            rng
        };
        let model = ActorCritic::new(obs_dim, action_dim, config, seed);
        let start = Snapshot {
            adam: Adam::new(model.n_params()),
            model,
            learning_rate: config.learning_rate,
            obs,
            tracker: EpisodeTracker::new(n, env.terms()),
            sample_rng: stream(SAMPLE_STREAM),
            shuffle_rng: stream(SHUFFLE_STREAM),
            iteration: 0,
            total_env_steps: 0,
            env_state: Vec::new(),
        };
        Ok(Trainer::assemble(
            env,
            config.clone(),
            seed,
            String::new(),
            start,
        ))
    }

    /// A trainer in the state `snapshot` describes (its env state aside:
    /// `env` is already in it).
    fn assemble(
        env: E,
        config: PpoConfig,
        seed: u64,
        spec_hash: String,
        snapshot: Snapshot,
    ) -> Self {
        let (n, obs_dim, action_dim) = (env.n_envs(), env.obs_dim(), env.action_dim());
        let mut trainer = Trainer {
            learner: Learner::from_model(snapshot.model.clone(), &config),
            rollout: Rollout::new(n, config.num_steps_per_env, obs_dim, action_dim),
            minibatch: Minibatch::default(),
            tracker: snapshot.tracker.clone(),
            obs: Vec::new(),
            sample_rng: snapshot.sample_rng.clone(),
            shuffle_rng: snapshot.shuffle_rng.clone(),
            iteration: 0,
            total_env_steps: 0,
            actor_pool: WorkspacePool::default(),
            critic_pool: WorkspacePool::default(),
            packing: Packing::default(),
            mean: Vec::new(),
            values: Vec::new(),
            terms: env.terms().to_vec(),
            config,
            seed,
            spec_hash,
            run_config: None,
            env,
        };
        trainer.restore_own_state(snapshot);
        trainer
    }

    /// Records the hash of the reward spec this run trains on (saved in checkpoints).
    pub fn with_spec_hash(mut self, spec_hash: impl Into<String>) -> Self {
        self.spec_hash = spec_hash.into();
        self
    }

    /// Records the run's whole config (the caller's text, saved in every
    /// checkpoint and covered by its checksum).
    pub fn with_run_config(mut self, run_config: impl Into<String>) -> Self {
        self.run_config = Some(run_config.into());
        self
    }

    /// Continues the run saved at `path` on `env` (built with the same
    /// configuration and size), exactly where it stopped. `spec_hash` must be
    /// the hash the run was started with.
    pub fn resume(mut env: E, path: &Path, spec_hash: &str) -> Result<Self, TrainError> {
        let saved = checkpoint::read(path)?;
        check_fits(&env, &saved, path, spec_hash)?;
        check_precision(&saved.config)?;
        env.load_state(&saved.snapshot.env_state)
            .map_err(|e| CheckpointError::Mismatch {
                path: path.to_owned(),
                reason: format!("the env rejected its saved state ({})", causes(&e)),
            })?;
        let mut trainer = Trainer::assemble(
            env,
            saved.config,
            saved.seed,
            saved.spec_hash,
            saved.snapshot,
        );
        trainer.run_config = saved.run_config;
        Ok(trainer)
    }

    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn spec_hash(&self) -> &str {
        &self.spec_hash
    }

    /// Iterations completed.
    pub fn iterations_done(&self) -> u64 {
        self.iteration
    }

    pub fn total_env_steps(&self) -> u64 {
        self.total_env_steps
    }

    pub fn env(&self) -> &E {
        &self.env
    }

    /// The reward terms of `IterationStats::episodes.mean_term_returns`, in order.
    pub fn terms(&self) -> &[TermInfo] {
        &self.terms
    }

    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// A copy of the current policy, for inference.
    pub fn policy(&self, seed: u64) -> Policy {
        Policy::from_model(self.learner.model(), seed)
    }

    /// Writes the current state (after the last completed iteration, or the
    /// state rolled back to after a fault) to `path`, atomically.
    pub fn save_checkpoint(&self, path: &Path) -> Result<(), TrainError> {
        let checkpoint = Checkpoint {
            config: self.config.clone(),
            seed: self.seed,
            spec_hash: self.spec_hash.clone(),
            n_envs: self.env.n_envs(),
            terms: self.terms.clone(),
            run_config: self.run_config.clone(),
            snapshot: self.snapshot()?,
        };
        checkpoint::write(path, &checkpoint)?;
        Ok(())
    }

    fn snapshot(&self) -> Result<Snapshot, TrainError> {
        Ok(Snapshot {
            model: self.learner.model.clone(),
            adam: self.learner.adam.clone(),
            learning_rate: self.learner.learning_rate,
            obs: self.obs.clone(),
            tracker: self.tracker.clone(),
            sample_rng: self.sample_rng.clone(),
            shuffle_rng: self.shuffle_rng.clone(),
            iteration: self.iteration,
            total_env_steps: self.total_env_steps,
            env_state: self.env.save_state()?,
        })
    }

    fn restore_own_state(&mut self, snapshot: Snapshot) {
        self.learner.model = snapshot.model;
        self.learner.adam = snapshot.adam;
        self.learner.learning_rate = snapshot.learning_rate;
        self.obs = snapshot.obs;
        self.tracker = snapshot.tracker;
        self.sample_rng = snapshot.sample_rng;
        self.shuffle_rng = snapshot.shuffle_rng;
        self.iteration = snapshot.iteration;
        self.total_env_steps = snapshot.total_env_steps;
    }

    /// One rollout of `num_steps_per_env` steps and one PPO update. On a
    /// non-finite value (or an env breaking its contract) the trainer rolls
    /// back to its state before the call and returns the error.
    pub fn iteration(&mut self) -> Result<IterationStats, TrainError> {
        let start = Instant::now();
        let snapshot = self.snapshot()?;
        let snapshot_seconds = start.elapsed().as_secs_f64();
        match self.run_iteration(snapshot_seconds) {
            Ok(stats) => Ok(stats),
            Err(fault) => {
                let env_state = snapshot.env_state.clone();
                self.restore_own_state(snapshot);
                let restored = self.env.load_state(&env_state);
                let error = match fault {
                    Fault::NonFinite(site, value) => TrainError::NonFinite(NonFinite {
                        iteration: self.iteration + 1,
                        site,
                        value,
                        rolled_back: true,
                    }),
                    Fault::Env(message) => TrainError::Env(message),
                };
                match restored {
                    Ok(()) => Err(error),
                    Err(e) => Err(TrainError::EnvState(
                        pbrsc_env::EnvStateError::RestoreFailed {
                            failure: error.to_string(),
                            source: Box::new(e),
                        },
                    )),
                }
            }
        }
    }

    fn run_iteration(&mut self, snapshot_seconds: f64) -> Result<IterationStats, Fault> {
        // A pure function of the counters a checkpoint keeps: a resumed run
        // sets the weights the uninterrupted one would have.
        self.env.set_progress(self.iteration, self.total_env_steps);
        let weights = self.env.scheduled_weights();
        let constants = self.env.scheduled_constants();
        let rollout_start = Instant::now();
        let env_seconds = self.collect_rollout()?;
        let rollout_seconds = rollout_start.elapsed().as_secs_f64();
        let learn_start = Instant::now();
        let means = self.learn()?;
        let learn_seconds = learn_start.elapsed().as_secs_f64();
        let steps = (self.env.n_envs() * self.config.num_steps_per_env) as u64;
        self.iteration += 1;
        self.total_env_steps += steps;
        let std = self.learner.model().action_std();
        Ok(IterationStats {
            iteration: self.iteration,
            total_env_steps: self.total_env_steps,
            episodes: self.tracker.take_period(),
            step_terms: self.tracker.take_steps(),
            weights,
            constants,
            rollout_seconds,
            env_seconds,
            learn_seconds,
            snapshot_seconds,
            env_steps_per_second: steps as f64
                / (snapshot_seconds + rollout_seconds + learn_seconds),
            surrogate_loss: means.surrogate,
            value_loss: means.value,
            entropy: means.entropy,
            kl: means.kl,
            learning_rate: self.learner.learning_rate(),
            mean_action_std: std.iter().map(|&s| f64::from(s)).sum::<f64>() / std.len() as f64,
        })
    }

    /// Runs the policy on the current observations: fills the rollout's
    /// obs, mean, value, action and log-prob rows of `step`.
    fn act(&mut self, step: usize) -> Result<(), Fault> {
        let n = self.env.n_envs();
        let model = &self.learner.model;
        let (obs_dim, action_dim) = (model.obs_dim(), model.action_dim());
        let rows = self.rollout.step_rows(step);
        let (mean, values) = (&mut self.mean, &mut self.values);
        let weights = &self.packing;
        model.actor.forward_batch(
            model.actor_params(),
            &weights.actor,
            &self.obs,
            n,
            &mut self.actor_pool,
            mean,
        );
        if let Some((at, value)) = first_non_finite(mean) {
            let site = Site::ActionMean {
                step,
                env: at / action_dim,
                component: at % action_dim,
            };
            return Err(Fault::NonFinite(site, value));
        }
        model.critic.forward_batch(
            model.critic_params(),
            &weights.critic,
            &self.obs,
            n,
            &mut self.critic_pool,
            values,
        );
        if let Some((env, value)) = first_non_finite(values) {
            return Err(Fault::NonFinite(Site::Value { step, env }, value));
        }
        let r = &mut self.rollout;
        r.values[rows.clone()].copy_from_slice(values);
        r.obs[rows.start * obs_dim..rows.end * obs_dim].copy_from_slice(&self.obs);
        let action_rows = rows.start * action_dim..rows.end * action_dim;
        r.mean[action_rows.clone()].copy_from_slice(mean);
        let actions = &mut r.actions[action_rows];
        for (i, (a, &m)) in actions.iter_mut().zip(mean.iter()).enumerate() {
            let noise: f32 = StandardNormal.sample(&mut self.sample_rng);
            *a = m + r.std[i % action_dim] * noise;
        }
        loss::log_prob_rows(actions, mean, &r.std, &mut r.log_prob[rows]);
        Ok(())
    }

    /// `num_steps_per_env` steps of every env; returns the time spent in the env.
    fn collect_rollout(&mut self) -> Result<f64, Fault> {
        self.rollout.std = self.learner.model().action_std();
        // The parameters stay as they are until the update: one packing
        // serves every step and `learn`'s last values.
        self.packing
            .pack(&self.learner.model, self.learner.forward_bf16());
        let (n, obs_dim) = (self.env.n_envs(), self.env.obs_dim());
        let n_terms = self.terms.len();
        let gamma = self.config.gamma;
        let mut env_seconds = 0.0;
        for step in 0..self.config.num_steps_per_env {
            self.act(step)?;
            let rows = self.rollout.step_rows(step);
            let a = self.env.action_dim();
            let env_start = Instant::now();
            let out = self
                .env
                .step(&self.rollout.actions[rows.start * a..rows.end * a]);
            env_seconds += env_start.elapsed().as_secs_f64();
            check_step_shape(&out, n, obs_dim, n_terms)?;
            check_step_values(&out, step, n, obs_dim, &self.terms)?;
            for (env, row) in rows.enumerate() {
                let bootstrap = if out.timeout[env] {
                    gamma * self.rollout.values[row]
                } else {
                    0.0
                };
                self.rollout.rewards[row] = out.reward[env] + bootstrap;
                self.rollout.dones[row] = out.failed[env] || out.timeout[env];
            }
            self.tracker
                .record(out.reward, out.terms, out.failed, out.timeout);
            self.obs.copy_from_slice(out.obs);
        }
        Ok(env_seconds)
    }

    /// Returns and advantages, then the PPO update over the rollout.
    fn learn(&mut self) -> Result<UpdateMeans, Fault> {
        let n = self.env.n_envs();
        let model = &self.learner.model;
        let last_values = &mut self.values;
        // Packed by `collect_rollout`, from the parameters as they still are.
        model.critic.forward_batch(
            model.critic_params(),
            &self.packing.critic,
            &self.obs,
            n,
            &mut self.critic_pool,
            last_values,
        );
        if let Some((env, value)) = first_non_finite(last_values) {
            let site = Site::Value {
                step: self.config.num_steps_per_env,
                env,
            };
            return Err(Fault::NonFinite(site, value));
        }
        let per_batch = !self.config.normalize_advantage_per_mini_batch;
        self.rollout
            .compute_returns(last_values, self.config.gamma, self.config.lam, per_batch);
        self.update()
    }

    /// Where a gradient step's fault lies, and the offending value when known.
    fn site_of(&self, fault: StepFault, epoch: usize, mini_batch: usize) -> (Site, f32) {
        match fault {
            StepFault::Loss(term, value) => {
                let site = Site::Loss {
                    epoch,
                    mini_batch,
                    term,
                };
                (site, value as f32)
            }
            StepFault::GradientNorm(norm) => {
                (Site::GradientNorm { epoch, mini_batch }, norm as f32)
            }
            StepFault::ActionStd { action } => {
                let value = self.learner.model().action_std()[action];
                (
                    Site::ActionStd {
                        epoch,
                        mini_batch,
                        action,
                    },
                    value,
                )
            }
        }
    }

    /// `num_learning_epochs x num_mini_batches` gradient steps.
    fn update(&mut self) -> Result<UpdateMeans, Fault> {
        let batches = self.config.num_mini_batches;
        let rows = self.rollout.rows() / batches;
        let mut order = self.rollout.permutation(batches, &mut self.shuffle_rng);
        let mut means = UpdateMeans::default();
        for epoch in 0..self.config.num_learning_epochs {
            if self.config.reshuffle_each_epoch && epoch > 0 {
                order = self.rollout.permutation(batches, &mut self.shuffle_rng);
            }
            for mini_batch in 0..batches {
                self.rollout.gather(
                    &order[mini_batch * rows..(mini_batch + 1) * rows],
                    &mut self.minibatch,
                );
                if self.config.normalize_advantage_per_mini_batch {
                    loss::normalize(&mut self.minibatch.advantages);
                }
                let step = self
                    .learner
                    .gradient_step(&self.minibatch)
                    .map_err(|fault| {
                        let (site, value) = self.site_of(fault, epoch, mini_batch);
                        Fault::NonFinite(site, value)
                    })?;
                means.surrogate += step.losses.surrogate;
                means.value += step.losses.value;
                means.entropy += step.losses.entropy;
                means.kl += step.losses.kl;
            }
        }
        let count = (self.config.num_learning_epochs * batches) as f64;
        means.surrogate /= count;
        means.value /= count;
        means.entropy /= count;
        means.kl /= count;
        Ok(means)
    }
}

/// The `VecEnv` contract on the sizes of a step's output.
fn check_step_shape(out: &Step<'_>, n: usize, obs_dim: usize, n_terms: usize) -> Result<(), Fault> {
    let sizes = [
        ("obs", out.obs.len(), n * obs_dim),
        ("reward", out.reward.len(), n),
        ("failed", out.failed.len(), n),
        ("timeout", out.timeout.len(), n),
        ("terms", out.terms.len(), n * n_terms),
    ];
    for (name, got, want) in sizes {
        if got != want {
            return Err(Fault::Env(format!(
                "step returned {got} `{name}` values, expected {want}"
            )));
        }
    }
    Ok(())
}

/// Finds the first NaN or infinity of a step: observations first, then each
/// env's reward terms (a term can vanish from a clipped total), then totals.
/// The largest magnitude a reward term may reach in one step: returns sum
/// about 1 / (1 - gamma) steps of it and the value loss squares them, so a
/// larger one overflows `f32` there (and no sensible reward comes near it).
pub const REWARD_LIMIT: f32 = 1e15;

fn check_step_values(
    out: &Step<'_>,
    step: usize,
    n: usize,
    obs_dim: usize,
    terms: &[TermInfo],
) -> Result<(), Fault> {
    if let Some((at, value)) = first_non_finite(out.obs) {
        let site = Site::Observation {
            step: Some(step),
            env: at / obs_dim,
            component: at % obs_dim,
        };
        return Err(Fault::NonFinite(site, value));
    }
    // A term beyond REWARD_LIMIT is blamed here, on the term that made it,
    // rather than later on the value loss its square overflows.
    let bad = |x: f32| !x.is_finite() || x.abs() > REWARD_LIMIT;
    if let Some(at) = out.terms.iter().position(|&x| bad(x)) {
        // Report the first env with a bad term, and its first bad term.
        let env = (0..n)
            .find(|&e| (0..terms.len()).any(|t| bad(out.terms[t * n + e])))
            .unwrap_or(at % n);
        let term = (0..terms.len())
            .find(|&t| bad(out.terms[t * n + env]))
            .unwrap_or(at / n);
        let value = out.terms[term * n + env];
        return Err(Fault::NonFinite(
            Site::RewardTerm {
                step,
                env,
                term: terms[term].name.clone(),
            },
            value,
        ));
    }
    if let Some((env, value)) = first_non_finite(out.reward) {
        return Err(Fault::NonFinite(Site::Reward { step, env }, value));
    }
    Ok(())
}

/// A checkpoint resumes only on an env of the same shape and terms, for the same spec.
fn check_fits(
    env: &impl VecEnv,
    saved: &Checkpoint,
    path: &Path,
    spec_hash: &str,
) -> Result<(), CheckpointError> {
    let mismatch = |reason: String| CheckpointError::Mismatch {
        path: path.to_owned(),
        reason,
    };
    let model = &saved.snapshot.model;
    let sizes = [
        ("envs", saved.n_envs, env.n_envs()),
        ("observations", model.obs_dim(), env.obs_dim()),
        ("actions", model.action_dim(), env.action_dim()),
    ];
    for (what, saved_size, env_size) in sizes {
        if saved_size != env_size {
            return Err(mismatch(format!(
                "it was saved with {saved_size} {what}, the env has {env_size}"
            )));
        }
    }
    if saved.terms != env.terms() {
        let names = |t: &[TermInfo]| {
            t.iter()
                .map(|t| t.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        return Err(mismatch(format!(
            "its reward terms [{}] differ from the env's [{}]",
            names(&saved.terms),
            names(env.terms())
        )));
    }
    if saved.spec_hash != spec_hash {
        return Err(mismatch(format!(
            "it was trained on spec hash `{}`, this run has `{spec_hash}`",
            saved.spec_hash
        )));
    }
    Ok(())
}

/// An error and its causes, innermost last: `a: b: c`.
fn causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        let more = cause.to_string();
        if !text.contains(&more) {
            text = format!("{text}: {more}");
        }
        source = cause.source();
    }
    text
}
