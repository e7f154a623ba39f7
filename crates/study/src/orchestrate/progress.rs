//! Where a study's runs stand on disk: finished, part-way (a checkpoint to
//! resume from), started but without a checkpoint, or not started; whether
//! an existing run is the one the study asks for; and the study folder's lock.

use std::fs;
use std::path::Path;

use super::plan::PlannedRun;
use crate::StudyError;
use pbrsc_files::FileLock;
use pbrsc_run::{RunConfig, RunFolder, SpecRecord, foreign_entries};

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
        // Empty, or a start that was killed (the job's start clears it).
        let foreign = foreign_entries(&run.folder).map_err(StudyError::Settings)?;
        if !foreign.is_empty() {
            return Err(StudyError::NotARunFolder {
                folder: run.folder.clone(),
                foreign,
            });
        }
        return Ok(());
    }
    let text = read(&config_path)?;
    let found = RunConfig::from_toml(&text, &config_path.display().to_string())
        .map_err(StudyError::Settings)?;
    if let Some(mismatch) = run.settings_mismatch(&found, "found") {
        return Err(StudyError::OtherSettings {
            folder: run.folder.clone(),
            mismatch,
        });
    }
    let manifest_path = run.folder.join("spec").join("manifest.json");
    let manifest: SpecRecord =
        serde_json::from_str(&read(&manifest_path)?).map_err(|source| StudyError::Json {
            what: format!("{} is not a spec manifest", manifest_path.display()),
            source,
        })?;
    if manifest.fingerprint != run.fingerprint {
        return Err(StudyError::OtherProgram {
            folder: run.folder.clone(),
            found: manifest.fingerprint,
            planned: run.fingerprint.clone(),
        });
    }
    Ok(())
}

/// A run's config.toml or manifest: a regular file within the text limit.
fn read(path: &Path) -> Result<String, StudyError> {
    pbrsc_files::read_text(path, pbrsc_files::TEXT_LIMIT, "a run's settings")
        .map_err(|e| StudyError::io(format!("cannot read {}", path.display()), e.into()))
}

/// One bench or sweep at a time per study folder: an OS lock on `OUT/.lock`
/// (released by the kernel when the process ends, however it ends).
#[derive(Debug)]
pub(crate) struct StudyLock {
    _lock: FileLock,
}

impl StudyLock {
    pub(crate) fn acquire(out: &Path) -> Result<StudyLock, StudyError> {
        fs::create_dir_all(out)
            .map_err(|e| StudyError::io(format!("cannot create {}", out.display()), e))?;
        let path = out.join(".lock");
        match FileLock::try_acquire(&path) {
            Ok(Ok(lock)) => Ok(StudyLock { _lock: lock }),
            Ok(Err(holder)) => Err(StudyError::StudyBusy {
                holder: holder.to_string(),
                out: out.to_path_buf(),
            }),
            Err(e) => Err(StudyError::io(format!("cannot lock {}", path.display()), e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("pbrsc-state-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn states_follow_the_checkpoints() {
        let dir = scratch("states");
        assert_eq!(RunState::of(&dir, 4), RunState::New);
        let (folder, _lock) = RunFolder::create(&dir).unwrap();
        fs::write(folder.log_path(), "started").unwrap();
        assert_eq!(
            RunState::of(&dir, 4),
            RunState::New,
            "a start without config.toml"
        );
        fs::write(folder.config_path(), "").unwrap();
        assert_eq!(RunState::of(&dir, 4), RunState::Unstarted);
        fs::write(folder.checkpoint_path(2), b"x").unwrap();
        assert_eq!(RunState::of(&dir, 4), RunState::Partial { iteration: 2 });
        fs::write(folder.checkpoint_path(4), b"x").unwrap();
        assert_eq!(RunState::of(&dir, 4), RunState::Finished { iteration: 4 });
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_held_lock_refuses_and_is_free_once_dropped() {
        let dir = scratch("lock");
        {
            let _held = StudyLock::acquire(&dir).unwrap();
            let err = StudyLock::acquire(&dir).unwrap_err().to_string();
            assert!(
                err.contains(&format!("pid {}", std::process::id())),
                "{err}"
            );
        }
        StudyLock::acquire(&dir).unwrap();
        fs::remove_dir_all(&dir).unwrap();
    }
}
