//! Where a study's runs stand on disk: finished, part-way (a checkpoint to
//! resume from), started but without a checkpoint, or not started; whether
//! an existing run is the one the study asks for; and the study folder's lock.

use std::fs;
use std::path::{Path, PathBuf};

use super::StudyError;
use super::plan::PlannedRun;
use crate::run::{RunConfig, RunFolder, SpecRecord};

/// A run folder's progress towards `target` iterations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunState {
    /// No folder yet.
    New,
    /// A folder without a checkpoint (stopped before its first): started again.
    Unstarted,
    /// Its newest checkpoint is before the target: resumed from it.
    Partial { iteration: u64 },
    /// A checkpoint at (or past) the target: kept as it is.
    Finished { iteration: u64 },
}

impl RunState {
    pub fn of(folder: &Path, target: u64) -> RunState {
        if !folder.join("config.toml").is_file() {
            return RunState::New;
        }
        let Ok(run) = RunFolder::open(folder) else {
            return RunState::New;
        };
        match run.latest_checkpoint() {
            None => RunState::Unstarted,
            Some((iteration, _)) if iteration >= target => RunState::Finished { iteration },
            Some((iteration, _)) => RunState::Partial { iteration },
        }
    }

    pub(crate) fn describe(self) -> String {
        match self {
            RunState::New => "new".into(),
            RunState::Unstarted => "started again (no checkpoint yet)".into(),
            RunState::Partial { iteration } => format!("resumed from iteration {iteration}"),
            RunState::Finished { iteration } => format!("finished at iteration {iteration}, kept"),
        }
    }
}

/// An existing run must be the run the study asks for: the same program and
/// the same settings, except the iteration count (which may be raised) and
/// the thread count (which never changes a result).
pub(crate) fn check_consistent(run: &PlannedRun) -> Result<(), StudyError> {
    let config_path = run.folder.join("config.toml");
    if !config_path.exists() {
        if run.folder.exists() && fs::read_dir(&run.folder).is_ok_and(|mut d| d.next().is_some()) {
            return Err(StudyError::invalid(format!(
                "{} exists but is not a run folder; move it away",
                run.folder.display()
            )));
        }
        return Ok(());
    }
    let text = read(&config_path)?;
    let found = RunConfig::from_toml(&text, &config_path.display().to_string())
        .map_err(StudyError::Settings)?;
    let differences = config_differences(&run.config, &found);
    if !differences.is_empty() {
        return Err(StudyError::invalid(format!(
            "{} was trained with other settings ({}); give the same settings, or another --out",
            run.folder.display(),
            differences.join(", ")
        )));
    }
    let manifest_path = run.folder.join("spec").join("manifest.json");
    let manifest: SpecRecord =
        serde_json::from_str(&read(&manifest_path)?).map_err(|source| StudyError::Json {
            what: format!("{} is not a spec manifest", manifest_path.display()),
            source,
        })?;
    if manifest.fingerprint != run.fingerprint {
        return Err(StudyError::invalid(format!(
            "{} was trained on another program ({}; the spec compiles to {} now): the spec or \
             its includes changed since; restore them, or use another --out",
            run.folder.display(),
            manifest.fingerprint,
            run.fingerprint
        )));
    }
    Ok(())
}

fn read(path: &Path) -> Result<String, StudyError> {
    fs::read_to_string(path)
        .map_err(|e| StudyError::io(format!("cannot read {}", path.display()), e))
}

/// `ppo.gamma: 0.99 asked, 0.98 found`, key by key.
fn config_differences(asked: &RunConfig, found: &RunConfig) -> Vec<String> {
    let comparable = |c: &RunConfig| {
        let mut c = c.clone();
        c.iterations = 0;
        c.env.threads = 0;
        toml::Table::try_from(c).expect("a run config serialises")
    };
    let mut out = Vec::new();
    diff_tables("", &comparable(asked), &comparable(found), &mut out);
    out
}

fn diff_tables(prefix: &str, asked: &toml::Table, found: &toml::Table, out: &mut Vec<String>) {
    let mut keys: Vec<&String> = asked.keys().chain(found.keys()).collect();
    keys.sort();
    keys.dedup();
    for key in keys {
        let path = format!("{prefix}{key}");
        match (asked.get(key), found.get(key)) {
            (Some(toml::Value::Table(a)), Some(toml::Value::Table(f))) => {
                diff_tables(&format!("{path}."), a, f, out)
            }
            (a, f) if a != f => {
                let show = |v: Option<&toml::Value>| v.map_or("nothing".into(), show_value);
                out.push(format!("{path}: {} asked, {} found", show(a), show(f)));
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

/// The files `pbrsc train` puts in a run folder before its first checkpoint.
const RUN_FILES: [&str; 5] = [
    "config.toml",
    "program.ir",
    "metrics.csv",
    "metrics.jsonl",
    "log.txt",
];

/// Empties a run folder that has no checkpoint, so the run can start again.
/// Only what `pbrsc train` writes is removed; anything else is an error.
pub(crate) fn clear_unstarted(folder: &Path) -> Result<(), StudyError> {
    if RunState::of(folder, u64::MAX) != RunState::Unstarted {
        return Err(StudyError::invalid(format!(
            "{} is not a run folder without checkpoints; it is left as it is",
            folder.display()
        )));
    }
    let fail = |what: &Path, e| StudyError::io(format!("cannot remove {}", what.display()), e);
    for name in RUN_FILES {
        let path = folder.join(name);
        if path.exists() {
            fs::remove_file(&path).map_err(|e| fail(&path, e))?;
        }
    }
    // `spec/` holds copies of the spec; `checkpoints/` no checkpoint (checked
    // above), at most a temporary file of one being written.
    for name in ["spec", "checkpoints"] {
        let path = folder.join(name);
        if path.is_dir() {
            fs::remove_dir_all(&path).map_err(|e| fail(&path, e))?;
        }
    }
    fs::remove_dir(folder).map_err(|e| {
        let what = format!(
            "cannot start {} again: it holds files pbrsc did not write",
            folder.display()
        );
        StudyError::io(what, e)
    })
}

/// One bench or sweep at a time per study folder: `OUT/.lock` holds the pid.
#[derive(Debug)]
pub(crate) struct StudyLock {
    path: PathBuf,
}

impl StudyLock {
    pub(crate) fn acquire(out: &Path) -> Result<StudyLock, StudyError> {
        fs::create_dir_all(out)
            .map_err(|e| StudyError::io(format!("cannot create {}", out.display()), e))?;
        let path = out.join(".lock");
        if let Ok(text) = fs::read_to_string(&path)
            && let Ok(pid) = text.trim().parse::<u32>()
            && pid != std::process::id()
            && Path::new(&format!("/proc/{pid}")).exists()
        {
            return Err(StudyError::invalid(format!(
                "another pbrsc (pid {pid}) is working on {}; wait for it, or stop it",
                out.display()
            )));
        }
        // Absent, or left by a process that is gone.
        crate::fsutil::write_atomic(&path, std::process::id().to_string().as_bytes())
            .map_err(|e| StudyError::io(format!("cannot write {}", path.display()), e))?;
        Ok(StudyLock { path })
    }
}

impl Drop for StudyLock {
    fn drop(&mut self) {
        let _ = fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::Profile;

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("pbrsc-state-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn states_follow_the_checkpoints() {
        let dir = scratch("states");
        assert_eq!(RunState::of(&dir, 4), RunState::New);
        let folder = RunFolder::create(&dir).unwrap();
        fs::write(folder.config_path(), "").unwrap();
        fs::write(folder.log_path(), "started").unwrap();
        assert_eq!(RunState::of(&dir, 4), RunState::Unstarted);
        fs::write(folder.checkpoint_path(2), b"x").unwrap();
        assert_eq!(RunState::of(&dir, 4), RunState::Partial { iteration: 2 });
        fs::write(folder.checkpoint_path(4), b"x").unwrap();
        assert_eq!(RunState::of(&dir, 4), RunState::Finished { iteration: 4 });
        // A run with checkpoints is never cleared.
        assert!(clear_unstarted(&dir).is_err());
        fs::remove_file(folder.checkpoint_path(2)).unwrap();
        fs::remove_file(folder.checkpoint_path(4)).unwrap();
        clear_unstarted(&dir).unwrap();
        assert!(!dir.exists());
    }

    #[test]
    fn clearing_keeps_files_pbrsc_did_not_write() {
        let dir = scratch("foreign");
        let folder = RunFolder::create(&dir).unwrap();
        fs::write(folder.config_path(), "").unwrap();
        fs::write(dir.join("notes.md"), "mine").unwrap();
        assert!(
            clear_unstarted(&dir)
                .unwrap_err()
                .to_string()
                .contains("did not write")
        );
        assert_eq!(fs::read_to_string(dir.join("notes.md")).unwrap(), "mine");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn differences_name_the_keys_but_not_iterations_or_threads() {
        let asked = RunConfig::for_profile(Profile::Cpu);
        let mut found = asked.clone();
        found.iterations += 10;
        found.env.threads = 7;
        assert!(config_differences(&asked, &found).is_empty());
        found.ppo.gamma = 0.5;
        found.n_envs = 3;
        let diffs = config_differences(&asked, &found);
        assert_eq!(diffs.len(), 2, "{diffs:?}");
        assert!(
            diffs
                .iter()
                .any(|d| d.starts_with("ppo.gamma: 0.99 asked, 0.5 found"))
        );
        assert!(
            diffs
                .iter()
                .any(|d| d.starts_with("n_envs: 512 asked, 3 found"))
        );
    }

    #[test]
    fn a_live_lock_refuses_and_a_stale_one_is_taken_over() {
        let dir = scratch("lock");
        fs::create_dir_all(&dir).unwrap();
        // pid 1 is always alive.
        fs::write(dir.join(".lock"), "1").unwrap();
        assert!(
            StudyLock::acquire(&dir)
                .unwrap_err()
                .to_string()
                .contains("pid 1")
        );
        fs::write(dir.join(".lock"), u32::MAX.to_string()).unwrap();
        {
            let _lock = StudyLock::acquire(&dir).unwrap();
            let held = fs::read_to_string(dir.join(".lock")).unwrap();
            assert_eq!(held, std::process::id().to_string());
        }
        assert!(!dir.join(".lock").exists());
        fs::remove_dir_all(&dir).unwrap();
    }
}
