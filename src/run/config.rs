//! The resolved settings of a training run, and how they are layered:
//! embedded defaults of a profile, then a `--config` file, then `--set`
//! pairs, then the dedicated flags (`--seed`, `--envs`, `--iterations`).
//!
//! Every layer is checked on its own before it is merged, so an unknown key
//! or a wrong type is reported against the text the user wrote (file and
//! line, or the `--set` pair), and the merged result is validated once more
//! for ranges.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

use crate::env::HumanoidConfig;
use crate::train::PpoConfig;

use super::RunError;

/// A named set of defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Sized for a 2-core CPU: visible progress in minutes, walking within about an hour.
    Cpu,
    /// The study exactly: 4096 envs, 1 kHz physics, 1000 iterations.
    Paper,
}

impl Profile {
    pub fn name(self) -> &'static str {
        match self {
            Profile::Cpu => "cpu",
            Profile::Paper => "paper",
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Everything a run is made of except the spec, as written to `config.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// The profile the defaults came from (a record; changing it here changes nothing).
    pub profile: Profile,
    pub seed: u64,
    /// Parallel simulated robots.
    pub n_envs: usize,
    /// PPO iterations of the whole run.
    pub iterations: u64,
    /// A checkpoint every this many iterations (and at the end).
    pub checkpoint_every: u64,
    /// Checkpoints kept on disk (the newest ones); 0 keeps all.
    pub keep_checkpoints: usize,
    pub env: HumanoidConfig,
    pub ppo: PpoConfig,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig::for_profile(Profile::Cpu)
    }
}

impl RunConfig {
    /// The embedded defaults of a profile.
    pub(crate) fn for_profile(profile: Profile) -> RunConfig {
        match profile {
            Profile::Paper => RunConfig {
                profile,
                seed: 1,
                n_envs: 4096,
                iterations: 1000,
                checkpoint_every: 50,
                keep_checkpoints: 3,
                env: HumanoidConfig::default(),
                ppo: PpoConfig::default(),
            },
            Profile::Cpu => cpu_profile(),
        }
    }

    /// Checks every value against its range.
    pub fn validate(&self) -> Result<(), RunError> {
        if self.n_envs == 0 {
            return Err(RunError::config("n_envs", "must be at least 1"));
        }
        if self.iterations == 0 {
            return Err(RunError::config("iterations", "must be at least 1"));
        }
        if self.checkpoint_every == 0 {
            return Err(RunError::config("checkpoint_every", "must be at least 1"));
        }
        self.env.validate().map_err(|source| RunError::Env {
            what: "invalid env setting".into(),
            source,
        })?;
        self.ppo.validate()?;
        let rows = self.n_envs * self.ppo.num_steps_per_env;
        if rows < self.ppo.num_mini_batches {
            return Err(RunError::config(
                "ppo.num_mini_batches",
                format!(
                    "{} minibatches need at least as many rows; a rollout has {rows}",
                    self.ppo.num_mini_batches
                ),
            ));
        }
        Ok(())
    }

    /// The run's settings as TOML, as written to the run folder.
    pub(crate) fn to_toml(&self) -> String {
        toml::to_string(self).expect("a run config is always representable in TOML")
    }

    /// Reads a resolved config back (a run folder's `config.toml`).
    pub(crate) fn from_toml(text: &str, origin: &str) -> Result<RunConfig, RunError> {
        let config: RunConfig = toml::from_str(text).map_err(|e| RunError::settings(origin, e))?;
        config.validate()?;
        Ok(config)
    }
}

/// The `cpu` profile: the study's task and reward on fewer robots, with the
/// physics and learner settings chosen from measurements on a 2-core machine
/// (README, "Training on a CPU", gives the figures behind each choice).
fn cpu_profile() -> RunConfig {
    // The study's physics (1 kHz, decimation 10) on the articulated engine,
    // the default of `HumanoidConfig`.
    let mut env = HumanoidConfig::default();
    // Walking first: forward commands up to 2 m/s, as the anchor run did.
    env.commands.vx = [0.0, 2.0];
    let ppo = PpoConfig::default();
    RunConfig {
        profile: Profile::Cpu,
        seed: 1,
        n_envs: 512,
        iterations: 1500,
        checkpoint_every: 50,
        keep_checkpoints: 3,
        env,
        ppo,
    }
}

/// The layers on top of a profile's defaults.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// A TOML file with any subset of the run's keys.
    pub config_file: Option<std::path::PathBuf>,
    /// `key=value` pairs, keys dotted (`ppo.gamma=0.98`), values TOML literals
    /// (bare words are taken as strings).
    pub set: Vec<String>,
    pub seed: Option<u64>,
    pub n_envs: Option<usize>,
    pub iterations: Option<u64>,
}

/// Resolves a run's settings: profile defaults, then the overrides in order.
pub fn resolve(profile: Profile, overrides: &Overrides) -> Result<RunConfig, RunError> {
    let mut merged =
        toml::Table::try_from(RunConfig::for_profile(profile)).expect("defaults serialise");
    if let Some(path) = &overrides.config_file {
        let layer = read_layer(path)?;
        merge(&mut merged, layer);
    }
    for pair in &overrides.set {
        let layer = parse_set(pair)?;
        merge(&mut merged, layer);
    }
    let mut config: RunConfig = merged.try_into().map_err(|e: toml::de::Error| {
        RunError::invalid(format!("invalid settings: {}", e.to_string().trim()))
    })?;
    config.profile = profile;
    if let Some(seed) = overrides.seed {
        config.seed = seed;
    }
    if let Some(n) = overrides.n_envs {
        config.n_envs = n;
    }
    if let Some(n) = overrides.iterations {
        config.iterations = n;
    }
    config.validate()?;
    Ok(config)
}

/// A `--config` file, checked on its own so that errors point into it.
fn read_layer(path: &Path) -> Result<toml::Table, RunError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| RunError::io(format!("cannot read the config file {origin}"), e))?;
    check_layer(&text, &origin)?;
    text.parse::<toml::Table>()
        .map_err(|e| RunError::settings(&origin, e))
}

/// Fails on unknown keys and wrong types, with toml's location in `text`.
fn check_layer(text: &str, origin: &str) -> Result<(), RunError> {
    toml::from_str::<RunConfig>(text)
        .map(|_| ())
        .map_err(|e| RunError::settings(origin, e))
}

/// `ppo.gamma=0.98` -> `{ppo = {gamma = 0.98}}`.
pub fn parse_set(pair: &str) -> Result<toml::Table, RunError> {
    let origin = format!("--set {pair}");
    let Some((key, value)) = pair.split_once('=') else {
        return Err(RunError::invalid(format!(
            "{origin}: expected KEY=VALUE, e.g. ppo.gamma=0.98"
        )));
    };
    let key = key.trim();
    let valid_key = !key.is_empty()
        && key.split('.').all(|part| {
            !part.is_empty()
                && part
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        });
    if !valid_key {
        return Err(RunError::invalid(format!(
            "{origin}: `{key}` is not a dotted key such as ppo.gamma"
        )));
    }
    let value = value.trim();
    // A TOML literal if it is one, else the bare text as a string.
    let literal = format!("{key} = {value}");
    let text = if literal.parse::<toml::Table>().is_ok() {
        literal
    } else {
        format!("{key} = {}", toml::Value::String(value.to_string()))
    };
    check_layer(&text, &origin)?;
    text.parse::<toml::Table>()
        .map_err(|e| RunError::settings(&origin, e))
}

/// Deep merge: tables merge key by key, anything else is replaced.
fn merge(base: &mut toml::Table, layer: toml::Table) {
    for (key, value) in layer {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(layer_inner)) => {
                merge(inner, layer_inner)
            }
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_set(pairs: &[&str]) -> Result<RunConfig, RunError> {
        let overrides = Overrides {
            set: pairs.iter().map(|s| s.to_string()).collect(),
            ..Overrides::default()
        };
        resolve(Profile::Cpu, &overrides)
    }

    #[test]
    fn profiles_validate_and_round_trip_through_toml() {
        for profile in [Profile::Cpu, Profile::Paper] {
            let config = RunConfig::for_profile(profile);
            config.validate().unwrap();
            let back = RunConfig::from_toml(&config.to_toml(), "test").unwrap();
            assert_eq!(back, config);
        }
    }

    #[test]
    fn set_pairs_override_nested_keys_and_keep_the_rest() {
        let config =
            with_set(&["ppo.gamma=0.98", "env.commands.vx=[0.0, 1.0]", "n_envs=64"]).unwrap();
        assert_eq!(config.ppo.gamma, 0.98);
        assert_eq!(config.env.commands.vx, [0.0, 1.0]);
        assert_eq!(config.n_envs, 64);
        // Untouched keys keep the profile's values, not the struct defaults.
        assert_eq!(
            config.env.sim.dt,
            RunConfig::for_profile(Profile::Cpu).env.sim.dt
        );
    }

    #[test]
    fn bad_set_pairs_are_errors_that_name_the_pair() {
        for (pair, needle) in [
            ("ppo.gama=0.9", "unknown field `gama`"),
            ("ppo.gamma=abc", "--set ppo.gamma=abc"),
            ("ppo.gamma=1.5", "gamma"),
            ("n_envs", "expected KEY=VALUE"),
            ("=3", "not a dotted key"),
            ("n_envs=0", "n_envs"),
        ] {
            let err = with_set(&[pair]).unwrap_err().to_string();
            assert!(err.contains(needle), "{pair}: {err}");
        }
    }

    #[test]
    fn a_config_file_error_names_the_file_and_line() {
        let dir = std::env::temp_dir().join(format!("pbrsc-runcfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.toml");
        std::fs::write(&path, "seed = 3\n[ppo]\ngamma = 0.9\nlerning_rate = 1e-3\n").unwrap();
        let overrides = Overrides {
            config_file: Some(path.clone()),
            ..Overrides::default()
        };
        let err = resolve(Profile::Cpu, &overrides).unwrap_err().to_string();
        assert!(
            err.contains("bad.toml") && err.contains("lerning_rate") && err.contains('4'),
            "{err}"
        );
        std::fs::write(&path, "seed = 3\n[ppo]\ngamma = 0.9\n").unwrap();
        let config = resolve(Profile::Cpu, &overrides).unwrap();
        assert_eq!((config.seed, config.ppo.gamma), (3, 0.9));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
