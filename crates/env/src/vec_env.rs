//! The batched-environment interface that the trainer drives.
//!
//! Any task (the humanoid with a compiled reward spec, the small built-in
//! control task) implements [`VecEnv`]. Buffers are owned by the env and lent
//! out per step, so a step allocates nothing.

/// What one reward term is, for logging: its name and whether it belongs to
/// the baseline (the study compares variants by the baseline terms alone).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TermInfo {
    pub name: String,
    pub baseline: bool,
}

/// The outcome of one control step of every env.
///
/// For an env whose episode ended on this step (`failed` or `timeout`), `obs`
/// already holds the first observation of its next episode, while `reward` and
/// `terms` belong to the step that ended the old one.
#[derive(Debug)]
pub struct Step<'a> {
    /// Observations, row-major `n_envs x obs_dim`.
    pub obs: &'a [f32],
    /// Total reward per env.
    pub reward: &'a [f32],
    /// The episode ended by a failure.
    pub failed: &'a [bool],
    /// The episode ended by reaching its length (bootstrapped by the trainer).
    pub timeout: &'a [bool],
    /// Every term's own reward, term-major `n_terms x n_envs`, in the order of
    /// [`VecEnv::terms`]. Their sum over terms is `reward`, up to the spec's
    /// total-level settings (clipping).
    pub terms: &'a [f32],
}

/// A batch of environments stepped together.
pub trait VecEnv {
    fn n_envs(&self) -> usize;
    fn obs_dim(&self) -> usize;
    fn action_dim(&self) -> usize;
    /// The reward terms reported in [`Step::terms`].
    fn terms(&self) -> &[TermInfo];
    /// Resets every env and returns the first observations (row-major).
    fn reset(&mut self) -> &[f32];
    /// Applies `actions` (row-major `n_envs x action_dim`) and advances one
    /// control step; envs whose episode ended are reset before returning.
    fn step(&mut self, actions: &[f32]) -> Step<'_>;
    /// Everything that determines future steps (physics state, random
    /// generators, episode counters, reward history), so that a run resumed
    /// from a checkpoint continues exactly as if it had never stopped.
    fn save_state(&self) -> Result<Vec<u8>, EnvStateError>;
    /// Restores what [`VecEnv::save_state`] saved, on an env built with the
    /// same configuration and size.
    fn load_state(&mut self, state: &[u8]) -> Result<(), EnvStateError>;
    /// Tells the env how far training has gone (iterations and env steps
    /// done) before an iteration's rollout: a reward whose weights follow a
    /// curriculum takes them from it. Envs without one ignore it.
    fn set_progress(&mut self, _iterations: u64, _env_steps: u64) {}
    /// The terms whose weight a curriculum moves, as indices into
    /// [`VecEnv::terms`], with the weight each applies now.
    fn scheduled_weights(&self) -> Vec<(usize, f64)> {
        Vec::new()
    }
    /// The constants a curriculum moves, by name, with the value each has now.
    fn scheduled_constants(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
}

/// A saved env state that cannot be restored (or an env that cannot be saved).
#[derive(Debug, thiserror::Error)]
pub enum EnvStateError {
    /// The bytes end before the state does.
    #[error("env state: the saved state is truncated")]
    Truncated,
    /// The bytes are not a state of this kind of env.
    #[error("env state: not a saved {0} state")]
    NotThisKind(&'static str),
    /// A state of an env built otherwise (its size or settings), and how.
    #[error("env state: {0}")]
    Mismatch(String),
    /// A step failed, and restoring the state from before it failed too.
    #[error("{failure}; then restoring the env's state failed")]
    RestoreFailed {
        failure: String,
        #[source]
        source: Box<EnvStateError>,
    },
    /// The humanoid's part of a `SpecEnv` state.
    #[error("env state: the robots' part")]
    Humanoid(#[source] Box<super::EnvError>),
    /// The reward evaluator's part of a `SpecEnv` state.
    #[error("env state: the reward's part")]
    Reward(#[source] Box<dyn std::error::Error + Send + Sync>),
}
