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

use pbrsc_config::{SettingError, count};
use pbrsc_env::{EnvConfig, EnvError};
use pbrsc_ppo::{ConfigError, PpoConfig, Precision};
use pbrsc_sim::Engine;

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
    pub env: EnvConfig,
    pub ppo: PpoConfig,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig::for_profile(Profile::Cpu)
    }
}

impl RunConfig {
    /// The embedded defaults of a profile.
    pub fn for_profile(profile: Profile) -> RunConfig {
        match profile {
            Profile::Paper => RunConfig {
                profile,
                seed: 1,
                n_envs: 4096,
                iterations: 1000,
                checkpoint_every: 50,
                keep_checkpoints: 3,
                env: EnvConfig::default(),
                ppo: PpoConfig::default(),
            },
            Profile::Cpu => cpu_profile(),
        }
    }

    /// Checks every value against its range. Every size has an upper bound,
    /// so that no product of sizes can wrap.
    pub fn validate(&self) -> Result<(), RunError> {
        let counts = [
            ("n_envs", self.n_envs as u64, MAX_ENVS as u64),
            ("iterations", self.iterations, MAX_ITERATIONS),
            ("checkpoint_every", self.checkpoint_every, MAX_ITERATIONS),
        ];
        for (key, value, max) in counts {
            count(key, value as usize, 1, max as usize)?;
        }
        self.env.validate().map_err(|e| match e {
            EnvError::Setting(e) => RunError::Setting(e.within("env")),
            source => RunError::Env {
                what: "invalid env setting".into(),
                source: Box::new(source),
            },
        })?;
        self.ppo.validate().map_err(|e| match e {
            ConfigError::Setting(e) => RunError::Setting(e.within("ppo")),
            other => RunError::Ppo(other),
        })?;
        // Bounded above: n_envs <= 2^16, steps <= 10^4, iterations <= 10^8.
        let rows = self.n_envs * self.ppo.num_steps_per_env;
        if rows < self.ppo.num_mini_batches {
            return Err(SettingError::rule(
                "ppo.num_mini_batches",
                format!(
                    "{} minibatches need at least as many rows; a rollout has {rows}",
                    self.ppo.num_mini_batches
                ),
            )
            .into());
        }
        Ok(())
    }

    /// The run's settings as TOML, as written to the run folder.
    pub(crate) fn to_toml(&self) -> String {
        toml::to_string(self).expect("a run config is always representable in TOML")
    }

    /// Reads a resolved config back (a run folder's `config.toml`, or the
    /// copy in a checkpoint). Strict: such a file is complete when written,
    /// so every key is required, and a missing one (a truncated or edited
    /// file) is an error naming it, never a default.
    pub fn from_toml(text: &str, origin: &str) -> Result<RunConfig, RunError> {
        if text.trim().is_empty() {
            return Err(RunError::settings(
                origin,
                "is empty; a run's config holds every one of its settings: restore it",
            ));
        }
        let mut written: toml::Table = text.parse().map_err(|e| RunError::settings(origin, e))?;
        pbrsc_config::table_numbers("", &written)?;
        let config: RunConfig = if fill_added_keys(&mut written) {
            toml::Value::Table(written.clone())
                .try_into()
                .map_err(|e| RunError::settings(origin, e))?
        } else {
            // Straight from the text, so that a bad value's error shows its line.
            toml::from_str(text).map_err(|e| RunError::settings(origin, e))?
        };
        let complete = toml::Table::try_from(&config).expect("a run config serialises");
        let mut missing = Vec::new();
        missing_keys("", &complete, &written, &mut missing);
        if !missing.is_empty() {
            let shown: Vec<&str> = missing.iter().take(6).map(String::as_str).collect();
            let more = missing.len() - shown.len();
            return Err(RunError::settings(
                origin,
                format!(
                    "lacks {}{}: a run's config is complete when written, so this one was \
                     truncated or edited (or written by an older pbrsc that did not have the key: \
                     then add it with the value the run used); restore it",
                    shown.join(", "),
                    if more > 0 {
                        format!(" and {more} more")
                    } else {
                        String::new()
                    }
                ),
            ));
        }
        config.validate()?;
        Ok(config)
    }

    /// How `other` differs from `self`, key by key (`ppo.gamma: 0.99 here,
    /// 0.5 there`), leaving out the iteration count (a run may be continued
    /// past it) and the thread count (which never changes a result).
    pub fn differences(&self, other: &RunConfig) -> Vec<(String, String, String)> {
        let comparable = |c: &RunConfig| {
            let mut c = c.clone();
            c.iterations = 0;
            c.env.threads = 0;
            toml::Table::try_from(c).expect("a run config serialises")
        };
        let mut out = Vec::new();
        diff_tables("", &comparable(self), &comparable(other), &mut out);
        out
    }

    /// Bytes a run of this config needs, roughly (at most 1.5x the peak
    /// measured at 512 and 2048 envs on the humanoid, and above it): per env
    /// its physics (by engine) and saved states, and its rollout rows; per
    /// parameter the model, its gradients (one copy per row group), Adam and
    /// snapshots.
    pub fn memory_estimate(&self) -> u64 {
        let env_bytes = match self.env.sim.engine {
            Engine::Articulated => ARTICULATED_ENV_BYTES,
            Engine::RapierMultibody | Engine::RapierImpulse => RAPIER_ENV_BYTES,
        };
        let per_env = env_bytes + ROW_BYTES * self.ppo.num_steps_per_env as u64;
        let params = |hidden: &[usize]| -> u64 {
            let widths: Vec<u64> = std::iter::once(OBS_WIDTH)
                .chain(hidden.iter().map(|&w| w as u64))
                .chain(std::iter::once(ACTION_WIDTH))
                .collect();
            widths.windows(2).map(|w| (w[0] + 1) * w[1]).sum()
        };
        let params = params(&self.ppo.actor_hidden_dims) + params(&self.ppo.critic_hidden_dims);
        BASE_BYTES + self.n_envs as u64 * per_env + params * PARAM_BYTES
    }

    /// Fails, before any work, when `copies` runs of this config at once
    /// need more memory than the machine has available now.
    pub fn check_memory(&self, copies: usize) -> Result<(), RunError> {
        let Some(available) = available_memory() else {
            return Ok(());
        };
        let need = self.memory_estimate().saturating_mul(copies.max(1) as u64);
        if need <= available {
            return Ok(());
        }
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        let what = if copies > 1 {
            format!("{copies} runs at once of {} envs", self.n_envs)
        } else {
            format!("a run of {} envs", self.n_envs)
        };
        Err(RunError::Memory {
            what,
            need_gib: gib(need),
            available_gib: gib(available),
            many: copies > 1,
        })
    }
}

/// The most envs of a run (16x the study's 4096).
pub const MAX_ENVS: usize = 65_536;
/// The most iterations of a run.
pub const MAX_ITERATIONS: u64 = 100_000_000;
/// Memory model of [`RunConfig::memory_estimate`], from the peak resident
/// sizes of one-iteration cpu-profile runs (24 steps): the articulated
/// engine 28 MiB at 4 envs, 65 MiB at 512, 117 MiB at 2048 (about 35 KiB
/// per env); rapier multibody 238 MiB at 512, 738 MiB at 2048 (about 330
/// KiB per env); rapier impulse 175 MiB at 512. Rounded up.
const BASE_BYTES: u64 = 32 << 20;
const ARTICULATED_ENV_BYTES: u64 = 16 << 10;
const RAPIER_ENV_BYTES: u64 = 352 << 10;
const ROW_BYTES: u64 = 1 << 10;
const OBS_WIDTH: u64 = 64;
const ACTION_WIDTH: u64 = 16;
const PARAM_BYTES: u64 = 4 * 16;

/// `MemAvailable` of `/proc/meminfo`; `None` where there is none (the check is skipped).
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Keys that pbrsc gained after run folders existed, each with the value
/// (a TOML literal) that every run written before it used: such a run's
/// config lacks the key and reads on with that value, while any other
/// missing key is an error.
const ADDED_KEYS: &[(&[&str], &str)] = &[
    (&["ppo", "backward_precision"], "\"f32\""),
    (&["ppo", "forward_precision"], "\"f32\""),
    // The gait clock always started at random before a spec could say.
    (&["env", "reset", "random_phase"], "true"),
];

/// Puts the historical value of each of [`ADDED_KEYS`] that `written` lacks
/// (where its table is there); whether any was put.
fn fill_added_keys(written: &mut toml::Table) -> bool {
    let mut filled = false;
    for (path, literal) in ADDED_KEYS {
        let (key, tables) = path.split_last().expect("a key path is not empty");
        let mut table = Some(&mut *written);
        for name in tables {
            table = table
                .and_then(|t| t.get_mut(*name))
                .and_then(|v| v.as_table_mut());
        }
        if let Some(table) = table
            && !table.contains_key(*key)
        {
            let value = toml::from_str::<toml::Table>(&format!("v = {literal}"))
                .expect("the historical values are TOML")
                .remove("v")
                .expect("one value");
            table.insert((*key).to_owned(), value);
            filled = true;
        }
    }
    filled
}

/// Keys of `complete` that `written` lacks, dotted.
fn missing_keys(
    prefix: &str,
    complete: &toml::Table,
    written: &toml::Table,
    out: &mut Vec<String>,
) {
    for (key, value) in complete {
        let path = format!("{prefix}{key}");
        match (value, written.get(key)) {
            (_, None) => out.push(path),
            (toml::Value::Table(c), Some(toml::Value::Table(w))) => {
                missing_keys(&format!("{path}."), c, w, out)
            }
            _ => {}
        }
    }
}

fn diff_tables(
    prefix: &str,
    here: &toml::Table,
    there: &toml::Table,
    out: &mut Vec<(String, String, String)>,
) {
    let mut keys: Vec<&String> = here.keys().chain(there.keys()).collect();
    keys.sort();
    keys.dedup();
    for key in keys {
        let path = format!("{prefix}{key}");
        match (here.get(key), there.get(key)) {
            (Some(toml::Value::Table(a)), Some(toml::Value::Table(b))) => {
                diff_tables(&format!("{path}."), a, b, out)
            }
            (a, b) if a != b => {
                let show = |v: Option<&toml::Value>| v.map_or("nothing".into(), show_value);
                out.push((path, show(a), show(b)));
            }
            _ => {}
        }
    }
}

/// A setting as the user wrote it: an `f32` setting widened to a TOML float
/// reads `0.99`, not `0.9900000095367432`.
fn show_value(value: &toml::Value) -> String {
    match value {
        toml::Value::Float(f) if f64::from(*f as f32) == *f => (*f as f32).to_string(),
        other => other.to_string(),
    }
}

/// The `cpu` profile: the study's task and reward on fewer robots, with the
/// physics and learner settings chosen from measurements on a 2-core machine
/// (README, "Training on a CPU", gives the figures behind each choice).
fn cpu_profile() -> RunConfig {
    // The study's physics (1 kHz, decimation 10) on the articulated engine,
    // the default of `EnvConfig`.
    let mut env = EnvConfig::default();
    // Walking first: forward commands up to 2 m/s, as the anchor run did.
    env.commands.vx = [0.0, 2.0];
    // Both passes' products in bfloat16 where the CPU has them: the update
    // 1.5x faster, its gradient within 0.5 % of f32's, the PPO ratio still
    // exact (README, "Profiles"). `paper` keeps the study's f32.
    let ppo = PpoConfig {
        forward_precision: Precision::Auto,
        backward_precision: Precision::Auto,
        ..PpoConfig::default()
    };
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
    /// The env settings of the robot file the spec names, in place of the
    /// profile's (which are the built-in humanoid's); `None`: the humanoid.
    pub robot: Option<EnvConfig>,
    /// The gait clock the spec declares: the env's phase runs at its
    /// period, starts as it says, and the policy observes it.
    pub clock: Option<pbrsc_lang::Clock>,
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
    let mut defaults = RunConfig::for_profile(profile);
    if let Some(robot) = &overrides.robot {
        // A robot file's commands, gains and rates are its own: the profile's
        // choices for the humanoid (the cpu profile's walking range) do not apply.
        defaults.env = robot.clone();
    }
    if let Some(clock) = overrides.clock {
        apply_clock(&mut defaults.env, clock);
    }
    let mut merged = toml::Table::try_from(defaults).expect("defaults serialise");
    if let Some(path) = &overrides.config_file {
        let layer = read_layer(path)?;
        merge(&mut merged, layer);
    }
    for pair in &overrides.set {
        let layer = parse_set(pair)?;
        merge(&mut merged, layer);
    }
    pbrsc_config::table_numbers("", &merged)?;
    let mut config: RunConfig = merged
        .try_into()
        .map_err(|e: toml::de::Error| RunError::settings("invalid settings", e))?;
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

/// A spec's gait clock on the env: its frequency, its start, and the clock
/// block in the observations (appended when the layout lacks it).
fn apply_clock(env: &mut EnvConfig, clock: pbrsc_lang::Clock) {
    env.observations.phase_frequency = 1.0 / clock.period;
    env.reset.random_phase = clock.random_start;
    let block = pbrsc_env::legged::ObservationBlock::Clock;
    if !env.observations.layout.contains(&block) {
        env.observations.layout.push(block);
    }
}

/// A `--config` file, checked on its own so that errors point into it.
fn read_layer(path: &Path) -> Result<toml::Table, RunError> {
    let origin = path.display().to_string();
    let text = pbrsc_files::read_text(path, pbrsc_files::TEXT_LIMIT, "a config file")
        .map_err(|e| RunError::io(format!("cannot read the config file {origin}"), e.into()))?;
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
        return Err(RunError::settings(
            &origin,
            "expected KEY=VALUE, e.g. ppo.gamma=0.98",
        ));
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
        return Err(RunError::settings(
            &origin,
            format!("`{key}` is not a dotted key such as ppo.gamma"),
        ));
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
    fn a_spec_clock_sets_the_phase_its_start_and_the_observed_block() {
        use pbrsc_env::legged::ObservationBlock;
        let plain = resolve(Profile::Cpu, &Overrides::default()).unwrap();
        let clock = pbrsc_lang::Clock {
            period: 0.8,
            random_start: false,
        };
        // A layout without the clock gets it appended; one with it keeps one.
        let mut robot = plain.env.clone();
        robot
            .observations
            .layout
            .retain(|b| *b != ObservationBlock::Clock);
        for env in [robot, plain.env.clone()] {
            let overrides = Overrides {
                robot: Some(env),
                clock: Some(clock),
                ..Overrides::default()
            };
            let config = resolve(Profile::Cpu, &overrides).unwrap();
            let o = &config.env.observations;
            assert_eq!(o.phase_frequency, 1.25);
            assert!(!config.env.reset.random_phase);
            let clocks = o
                .layout
                .iter()
                .filter(|b| **b == ObservationBlock::Clock)
                .count();
            assert_eq!(clocks, 1);
        }
        // `--set` still has the last word.
        let overrides = Overrides {
            clock: Some(clock),
            set: vec!["env.reset.random_phase=true".into()],
            ..Overrides::default()
        };
        assert!(
            resolve(Profile::Cpu, &overrides)
                .unwrap()
                .env
                .reset
                .random_phase
        );
        assert!(plain.env.reset.random_phase, "without a clock: as before");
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
    fn the_cpu_profile_takes_bf16_where_it_runs_and_paper_keeps_the_studys_f32() {
        let precisions = |p| {
            let ppo = RunConfig::for_profile(p).ppo;
            (ppo.forward_precision, ppo.backward_precision)
        };
        assert_eq!(precisions(Profile::Cpu), (Precision::Auto, Precision::Auto));
        assert_eq!(precisions(Profile::Paper), (Precision::F32, Precision::F32));
        let f32 = with_set(&["ppo.forward_precision=f32", "ppo.backward_precision=f32"]).unwrap();
        assert_eq!(f32.ppo.forward_precision, Precision::F32);
        assert_eq!(f32.ppo.backward_precision, Precision::F32);
    }

    #[test]
    fn a_run_config_is_read_strictly() {
        let config = RunConfig::for_profile(Profile::Cpu);
        let text = config.to_toml();
        let err = RunConfig::from_toml("", "c.toml").unwrap_err().to_string();
        assert!(err.contains("c.toml: is empty"), "{err}");
        let cut = &text[..text.find("[env.commands]").unwrap()];
        let err = RunConfig::from_toml(cut, "c.toml").unwrap_err().to_string();
        assert!(
            err.contains("lacks env.commands, ") && err.contains("env.pushes"),
            "{err}"
        );
        let edited = text.replace("friction = 1.0\n", "");
        let err = RunConfig::from_toml(&edited, "c.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("lacks env.sim.friction:"), "{err}");
    }

    #[test]
    fn a_run_from_before_a_key_existed_reads_on_with_the_value_it_used() {
        let mut config = RunConfig::for_profile(Profile::Cpu);
        config.ppo.forward_precision = Precision::Bf16;
        config.ppo.backward_precision = Precision::Bf16;
        let text = config.to_toml();
        let old = text
            .replace("forward_precision = \"bf16\"\n", "")
            .replace("backward_precision = \"bf16\"\n", "");
        assert!(!old.contains("_precision"), "{old}");
        let read = RunConfig::from_toml(&old, "c.toml").unwrap();
        assert_eq!(read.ppo.forward_precision, Precision::F32);
        assert_eq!(read.ppo.backward_precision, Precision::F32);
        // A run from before a spec could start its clock at 0 started it at random.
        config.env.reset.random_phase = false;
        let clocked = config.to_toml();
        let older = clocked.replace("random_phase = false\n", "");
        assert!(!older.contains("random_phase"), "{older}");
        assert!(
            RunConfig::from_toml(&older, "c.toml")
                .unwrap()
                .env
                .reset
                .random_phase
        );
        assert!(
            !RunConfig::from_toml(&clocked, "c.toml")
                .unwrap()
                .env
                .reset
                .random_phase
        );
        // The keys, once written, are read as written.
        let read = RunConfig::from_toml(&text, "c.toml").unwrap();
        assert_eq!(read.ppo.forward_precision, Precision::Bf16);
        assert_eq!(read.ppo.backward_precision, Precision::Bf16);
        // A bad value still names its line.
        let bad = text.replace("\"bf16\"", "\"fp8\"");
        let err = RunConfig::from_toml(&bad, "c.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("fp8") && err.contains("line"), "{err}");
    }

    #[test]
    fn sizes_are_bounded_and_memory_is_estimated_before_any_work() {
        let err = with_set(&["n_envs=100000000"]).unwrap_err().to_string();
        assert!(err.contains("n_envs") && err.contains("1..=65536"), "{err}");
        let err = with_set(&["ppo.actor_hidden_dims=[100000]"])
            .unwrap_err()
            .to_string();
        assert!(err.contains("at most 16384"), "{err}");
        let mut config = RunConfig::for_profile(Profile::Cpu);
        // The measured peaks (in KiB) lie under the estimate, and within 1.5x of it.
        for (engine, n_envs, measured) in [
            (Engine::Articulated, 512usize, 66_384u64),
            (Engine::Articulated, 2048, 120_052),
            (Engine::RapierMultibody, 512, 244_148),
            (Engine::RapierMultibody, 2048, 738 << 10),
            (Engine::RapierImpulse, 512, 178_820),
        ] {
            config.env.sim.engine = engine;
            config.n_envs = n_envs;
            let estimate = config.memory_estimate();
            let measured = measured << 10;
            assert!(
                estimate >= measured && estimate <= measured * 3 / 2,
                "{engine:?} at {n_envs} envs: {estimate}"
            );
        }
        config.env.sim.engine = Engine::default();
        config.n_envs = MAX_ENVS;
        if available_memory().is_some_and(|a| a < config.memory_estimate() * 100) {
            let err = config.check_memory(100).unwrap_err().to_string();
            assert!(
                err.contains("GiB of memory") && err.contains("--jobs"),
                "{err}"
            );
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
