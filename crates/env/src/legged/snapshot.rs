//! Saving and restoring a humanoid env exactly: rapier worlds (contact caches
//! included), every env's generator, counters, commands and action history.

use serde::{Deserialize, Serialize};

use super::LeggedEnv;
use super::task::Shard;
use crate::EnvError;

/// Bumped whenever the saved layout changes.
const FORMAT_VERSION: u32 = 1;

#[derive(Serialize)]
struct SavedRef<'a> {
    version: u32,
    /// The configuration as TOML: a state only loads on an env built the same way.
    config: String,
    n_envs: usize,
    common_step: u64,
    fixed_command: Option<[f32; 3]>,
    noise: bool,
    pushes: bool,
    /// Saved rather than recomputed: recomputing would draw new noise.
    observations: &'a [f32],
    shards: &'a [Shard],
}

#[derive(Deserialize)]
struct Saved {
    version: u32,
    config: String,
    n_envs: usize,
    common_step: u64,
    fixed_command: Option<[f32; 3]>,
    noise: bool,
    pushes: bool,
    observations: Vec<f32>,
    shards: Vec<Shard>,
}

fn config_text(env: &LeggedEnv) -> String {
    toml::to_string(&env.config).expect("a config always serializes")
}

/// Whether a saved configuration is this env's, but for the thread count
/// (which changes no bit of a step, so a resume may change it).
fn same_config(saved: &str, env: &LeggedEnv) -> bool {
    let Ok(mut config) = toml::from_str::<super::EnvConfig>(saved) else {
        return false;
    };
    config.threads = env.config.threads;
    toml::to_string(&config).is_ok_and(|text| text == config_text(env))
}

impl LeggedEnv {
    /// Everything that determines future steps, as bytes (CBOR).
    pub fn save_state(&self) -> Result<Vec<u8>, EnvError> {
        let saved = SavedRef {
            version: FORMAT_VERSION,
            config: config_text(self),
            n_envs: self.n_envs,
            common_step: self.common_step,
            fixed_command: self.fixed_command,
            noise: self.noise,
            pushes: self.pushes,
            observations: &self.observations,
            shards: &self.shards,
        };
        let mut out = Vec::new();
        ciborium::into_writer(&saved, &mut out)
            .map_err(|e| EnvError::State(format!("cannot encode: {e}")))?;
        Ok(out)
    }

    /// Restores a state saved by [`LeggedEnv::save_state`] on an env with the
    /// same configuration and size; on error the env is left as it was.
    pub fn load_state(&mut self, bytes: &[u8]) -> Result<(), EnvError> {
        let saved: Saved = ciborium::from_reader(bytes)
            .map_err(|e| EnvError::State(format!("not a humanoid env state: {e}")))?;
        if saved.version != FORMAT_VERSION {
            return Err(EnvError::State(format!(
                "saved with format {}, this build reads format {FORMAT_VERSION}",
                saved.version
            )));
        }
        if saved.n_envs != self.n_envs || saved.shards.len() != self.shards.len() {
            return Err(EnvError::State(format!(
                "saved with {} envs, this env has {}",
                saved.n_envs, self.n_envs
            )));
        }
        if saved.observations.len() != self.observations.len() {
            return Err(EnvError::State(
                "saved observations do not match this env".into(),
            ));
        }
        if !same_config(&saved.config, self) {
            return Err(EnvError::State(
                "saved with a different env configuration".into(),
            ));
        }
        let sizes_match =
            saved.shards.iter().zip(&self.shards).all(|(a, b)| {
                a.envs.len() == b.envs.len() && a.world.n_robots() == b.world.n_robots()
            });
        if !sizes_match {
            return Err(EnvError::State(
                "saved worlds do not match this env's worlds".into(),
            ));
        }
        self.shards = saved.shards;
        self.common_step = saved.common_step;
        self.fixed_command = saved.fixed_command;
        self.noise = saved.noise;
        self.pushes = saved.pushes;
        self.observations = saved.observations;
        // Signals are a pure function of the task state: rewrite them.
        for e in 0..self.n_envs {
            let (s, i) = self.locate(e);
            let env = &self.shards[s].envs[i];
            super::observe::write_signals(
                &mut self.signals,
                &self.ids,
                e,
                env,
                &self.robot,
                self.task.control_dt,
            );
        }
        Ok(())
    }
}
