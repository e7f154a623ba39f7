//! The layout of a run folder, its lock, its checkpoints, and its log.

use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use super::RunError;
use pbrsc_files::{self, FileLock};

/// What a start writes before `config.toml`, the file that makes a folder a
/// run folder (written last): a folder holding only these is a start that
/// was killed, and is cleared by the next start.
const START_FILES: [&str; 8] = [
    "program.ir",
    "metrics.csv",
    "metrics.jsonl",
    super::EVENTS_FILE,
    "log.txt",
    "spec",
    super::robots::ROBOT_DIR,
    "checkpoints",
];
const LOCK_FILE: &str = ".lock";

/// A run folder on disk.
#[derive(Clone, Debug)]
pub struct RunFolder {
    root: PathBuf,
}

/// See [`RunFolder::label`].
pub fn run_label(root: &Path) -> String {
    if root.is_relative() {
        return root.display().to_string();
    }
    let below_cwd = std::env::current_dir()
        .ok()
        .and_then(|cwd| root.strip_prefix(cwd).ok().map(Path::to_path_buf));
    match below_cwd {
        Some(rel) if !rel.as_os_str().is_empty() => rel.display().to_string(),
        _ => root
            .file_name()
            .map_or_else(|| "run".to_string(), |n| n.to_string_lossy().into_owned()),
    }
}

/// `iter_000050.ckpt`: sorts by iteration as text.
pub fn checkpoint_name(iteration: u64) -> String {
    format!("iter_{iteration:06}.ckpt")
}

fn parse_checkpoint_name(name: &str) -> Option<u64> {
    name.strip_prefix("iter_")?
        .strip_suffix(".ckpt")?
        .parse()
        .ok()
}

/// Which checkpoint of a run to use: the one rule every command follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Which {
    /// The newest (`play`, `--resume`).
    Newest,
    /// That iteration's, or an error (`play --checkpoint N`).
    Exactly(u64),
    /// The newest at or before the iteration (a study's report of a run
    /// trained past it).
    AtOrBefore(u64),
}

impl RunFolder {
    /// Makes a new run folder and locks it; an existing run folder is an
    /// error, so a run never overwrites another. A folder left by a start
    /// that was killed before it wrote `config.toml` is cleared first.
    pub fn create(root: &Path) -> Result<(RunFolder, FileLock), RunError> {
        fs::create_dir_all(root)
            .map_err(|e| RunError::io(format!("cannot create {}", root.display()), e))?;
        let folder = RunFolder {
            root: root.to_path_buf(),
        };
        let lock = folder.lock()?;
        if folder.config_path().exists() {
            return Err(RunError::RunExists(root.to_path_buf()));
        }
        folder.clear_killed_start()?;
        for dir in [folder.checkpoints_dir(), folder.spec_dir()] {
            fs::create_dir_all(&dir)
                .map_err(|e| RunError::io(format!("cannot create {}", dir.display()), e))?;
        }
        Ok((folder, lock))
    }

    /// Takes the folder's lock: one process writes a run folder at a time.
    /// The kernel releases it when the process ends, however it ends.
    pub fn lock(&self) -> Result<FileLock, RunError> {
        let path = self.root.join(LOCK_FILE);
        match FileLock::try_acquire(&path) {
            Ok(Ok(lock)) => Ok(lock),
            Ok(Err(holder)) => Err(RunError::Busy {
                folder: self.root.clone(),
                holder,
            }),
            Err(e) => Err(RunError::io(format!("cannot lock {}", path.display()), e)),
        }
    }

    /// Removes what a killed start left (only [`START_FILES`] and
    /// temporaries; anything else is an error, and nothing is removed).
    /// The caller holds the lock.
    fn clear_killed_start(&self) -> Result<(), RunError> {
        let foreign = foreign_entries(&self.root)?;
        if !foreign.is_empty() {
            return Err(RunError::NotARun {
                root: self.root.clone(),
                why: format!(
                    "it has no config.toml, and holds {}; choose another --out, or move it away",
                    foreign.join(", ")
                ),
            });
        }
        let fail = |p: &Path, e| RunError::io(format!("cannot remove {}", p.display()), e);
        for name in START_FILES {
            let path = self.root.join(name);
            if path.is_dir() {
                fs::remove_dir_all(&path).map_err(|e| fail(&path, e))?;
            } else if path.exists() {
                fs::remove_file(&path).map_err(|e| fail(&path, e))?;
            }
        }
        pbrsc_files::remove_temporaries(&self.root).map_err(|e| fail(&self.root, e))?;
        Ok(())
    }

    /// Removes the temporaries of writes that were killed before their
    /// rename (in the folder and its checkpoints); returns how many. The
    /// caller holds the lock.
    pub(crate) fn remove_temporaries(&self) -> Result<usize, RunError> {
        let mut removed = 0;
        for dir in [self.root.clone(), self.checkpoints_dir(), self.spec_dir()] {
            removed += pbrsc_files::remove_temporaries(&dir)
                .map_err(|e| RunError::io(format!("cannot clean {}", dir.display()), e))?
                .len();
        }
        Ok(removed)
    }

    /// Opens an existing run folder (one with a `config.toml`).
    pub fn open(root: &Path) -> Result<RunFolder, RunError> {
        let folder = RunFolder {
            root: root.to_path_buf(),
        };
        if !root.is_dir() {
            return Err(RunError::NoSuchRun(root.to_path_buf()));
        }
        if !folder.config_path().is_file() {
            // A start killed before its config.toml: the way out is a new start.
            let killed_start = foreign_entries(root).is_ok_and(|f| f.is_empty())
                && fs::read_dir(root).is_ok_and(|mut d| d.next().is_some());
            let why = if killed_start {
                format!(
                    "it has no config.toml: a start that was stopped before it wrote one; \
                     start it again with `pbrsc train SPEC --out {}` (which clears what it left)",
                    root.display()
                )
            } else {
                "it has no config.toml".to_string()
            };
            return Err(RunError::NotARun {
                root: root.to_path_buf(),
                why,
            });
        }
        Ok(folder)
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// How figures and reports name the run: its path relative to the
    /// current directory when it lies below it, else the folder's own name,
    /// so that no machine's absolute path ends up inside an image.
    pub fn label(&self) -> String {
        run_label(&self.root)
    }

    pub fn config_path(&self) -> PathBuf {
        self.root.join("config.toml")
    }

    pub fn spec_dir(&self) -> PathBuf {
        self.root.join("spec")
    }

    pub(crate) fn program_path(&self) -> PathBuf {
        self.root.join("program.ir")
    }

    pub(crate) fn metrics_csv(&self) -> PathBuf {
        self.root.join("metrics.csv")
    }

    pub fn metrics_jsonl(&self) -> PathBuf {
        self.root.join("metrics.jsonl")
    }

    pub fn log_path(&self) -> PathBuf {
        self.root.join("log.txt")
    }

    pub(crate) fn checkpoints_dir(&self) -> PathBuf {
        self.root.join("checkpoints")
    }

    pub fn checkpoint_path(&self, iteration: u64) -> PathBuf {
        self.checkpoints_dir().join(checkpoint_name(iteration))
    }

    /// Every checkpoint, oldest first.
    pub fn checkpoints(&self) -> Vec<(u64, PathBuf)> {
        let mut found: Vec<(u64, PathBuf)> = fs::read_dir(self.checkpoints_dir())
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|entry| {
                let name = entry.file_name();
                parse_checkpoint_name(name.to_str()?).map(|it| (it, entry.path()))
            })
            .collect();
        found.sort();
        found
    }

    pub fn latest_checkpoint(&self) -> Option<(u64, PathBuf)> {
        self.checkpoints().pop()
    }

    /// The checkpoint `which` names, or an error that says which ones exist.
    pub fn checkpoint(&self, which: Which) -> Result<(u64, PathBuf), RunError> {
        let all = self.checkpoints();
        let found = match which {
            Which::Newest => all.last(),
            Which::Exactly(n) => all.iter().find(|(it, _)| *it == n),
            Which::AtOrBefore(n) => all.iter().rev().find(|(it, _)| *it <= n),
        };
        if let Some(found) = found {
            return Ok(found.clone());
        }
        let have: Vec<String> = all.iter().map(|(it, _)| it.to_string()).collect();
        let have = if have.is_empty() {
            "none".to_string()
        } else {
            have.join(", ")
        };
        let (wanted, have) = match which {
            Which::Newest => ("yet".to_string(), None),
            Which::Exactly(n) => (format!("of iteration {n}"), Some(have)),
            Which::AtOrBefore(n) => (format!("at or before iteration {n}"), Some(have)),
        };
        Err(RunError::NoCheckpoint {
            root: self.root.clone(),
            wanted,
            have,
        })
    }

    /// Deletes all but the newest `keep` checkpoints (0 keeps all).
    pub(crate) fn prune_checkpoints(&self, keep: usize) -> Result<(), RunError> {
        if keep == 0 {
            return Ok(());
        }
        let all = self.checkpoints();
        for (_, path) in all.iter().take(all.len().saturating_sub(keep)) {
            fs::remove_file(path)
                .map_err(|e| RunError::io(format!("cannot remove {}", path.display()), e))?;
        }
        Ok(())
    }

    /// Appends a line to `log.txt`, stamped with UTC time.
    pub fn log(&self, line: &str) -> Result<(), RunError> {
        let path = self.log_path();
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| RunError::io(format!("cannot open {}", path.display()), e))?;
        writeln!(file, "{} {line}", utc_now())
            .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))
    }
}

/// What a folder without `config.toml` holds that no start of a run writes
/// (a checkpoint counts: a start writes none); empty for a killed start.
pub fn foreign_entries(root: &Path) -> Result<Vec<String>, RunError> {
    let names = |dir: &Path| -> Result<Vec<String>, RunError> {
        match fs::read_dir(dir) {
            Ok(entries) => Ok(entries
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
            Err(e) => Err(RunError::io(format!("cannot read {}", dir.display()), e)),
        }
    };
    let mut foreign: Vec<String> = names(root)?
        .into_iter()
        .filter(|n| n != LOCK_FILE && !START_FILES.contains(&n.as_str()))
        .filter(|n| !pbrsc_files::is_temporary(n))
        .collect();
    let checkpoints = root.join("checkpoints");
    foreign.extend(
        names(&checkpoints)?
            .into_iter()
            .filter(|n| !pbrsc_files::is_temporary(n))
            .map(|n| format!("checkpoints/{n}")),
    );
    foreign.sort();
    Ok(foreign)
}

/// `2026-12-12T14:03:09Z`.
pub fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// Days since 1970-01-01 to (year, month, day), proleptic Gregorian.
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_is_labelled_without_the_machine_s_absolute_path() {
        assert_eq!(run_label(Path::new("runs/pbrs-seed1")), "runs/pbrs-seed1");
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(run_label(&cwd.join("runs/a")), "runs/a");
        assert_eq!(run_label(Path::new("/elsewhere/studies/cpu1")), "cpu1");
    }

    #[test]
    fn civil_dates_are_right() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_799), (2026, 12, 12));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn checkpoints_are_listed_in_order_and_pruned_oldest_first() {
        let dir = std::env::temp_dir().join(format!("pbrsc-folder-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let (folder, _lock) = RunFolder::create(&dir).unwrap();
        for it in [100, 5, 50] {
            fs::write(folder.checkpoint_path(it), b"x").unwrap();
        }
        fs::write(folder.checkpoints_dir().join("notes.txt"), b"x").unwrap();
        let its: Vec<u64> = folder.checkpoints().into_iter().map(|c| c.0).collect();
        assert_eq!(its, vec![5, 50, 100]);
        assert_eq!(folder.checkpoint(Which::AtOrBefore(60)).unwrap().0, 50);
        folder.prune_checkpoints(2).unwrap();
        let its: Vec<u64> = folder.checkpoints().into_iter().map(|c| c.0).collect();
        assert_eq!(its, vec![50, 100]);
        // A run never writes into another run's folder, nor starts in a
        // locked one.
        assert!(matches!(
            RunFolder::create(&dir).unwrap_err(),
            RunError::Busy { .. }
        ));
        drop(_lock);
        fs::write(folder.config_path(), b"").unwrap();
        assert!(
            RunFolder::create(&dir)
                .unwrap_err()
                .to_string()
                .contains("--resume")
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_killed_start_is_cleared_and_a_foreign_folder_is_kept() {
        let dir = std::env::temp_dir().join(format!("pbrsc-start-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let (folder, lock) = RunFolder::create(&dir).unwrap();
        fs::write(folder.log_path(), "start").unwrap();
        fs::write(
            folder.checkpoints_dir().join(".iter_000001.ckpt.tmp-7"),
            "x",
        )
        .unwrap();
        drop(lock);
        let (folder, lock) = RunFolder::create(&dir).unwrap();
        assert!(!folder.log_path().exists());
        assert!(
            fs::read_dir(folder.checkpoints_dir())
                .unwrap()
                .next()
                .is_none()
        );
        drop(lock);
        fs::write(dir.join("notes.md"), "mine").unwrap();
        let err = RunFolder::create(&dir).unwrap_err().to_string();
        assert!(err.contains("notes.md"), "{err}");
        assert!(dir.join("notes.md").exists() && folder.spec_dir().exists());
        fs::remove_dir_all(&dir).unwrap();
    }
}
