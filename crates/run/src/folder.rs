//! The layout of a run folder, its lock, its checkpoints, and its log.

use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use super::RunError;
use pbrsc_files::{self, FileLock};

use super::owned::{self, LOCK_FILE, START_DIRS, START_FILES, START_MARK};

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
    /// that was killed before it wrote `config.toml` is cleared first (only
    /// what its marker names); a folder holding anything else is an error,
    /// found before anything is written (not even the lock).
    pub fn create(root: &Path) -> Result<(RunFolder, FileLock), RunError> {
        let folder = RunFolder {
            root: root.to_path_buf(),
        };
        // Checked before anything is written (the lock file included), unless
        // the lock exists: then who holds it is said first (a start running).
        let has_lock = fs::symlink_metadata(root.join(LOCK_FILE)).is_ok_and(|m| m.is_file());
        if !has_lock {
            folder.check_startable()?;
        }
        fs::create_dir_all(root)
            .map_err(|e| RunError::io(format!("cannot create {}", root.display()), e))?;
        let lock = folder.lock()?;
        // Again under the lock: another process may have written since.
        folder.check_startable()?;
        owned::clear_claims(root)?;
        folder.claim(&[], &[])?;
        for dir in START_DIRS {
            let dir = root.join(dir);
            fs::create_dir_all(&dir)
                .map_err(|e| RunError::io(format!("cannot create {}", dir.display()), e))?;
        }
        Ok((folder, lock))
    }

    /// Whether a start may use the folder: absent, empty, or a killed start.
    fn check_startable(&self) -> Result<(), RunError> {
        match fs::metadata(&self.root) {
            Ok(meta) if !meta.is_dir() => {
                return Err(RunError::NotARun {
                    root: self.root.clone(),
                    why: format!("it is {}", pbrsc_files::kind_of(meta.file_type())),
                });
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => {
                return Err(RunError::io(
                    format!("cannot read {}", self.root.display()),
                    e,
                ));
            }
        }
        if self.config_path().exists() {
            return Err(RunError::RunExists(self.root.clone()));
        }
        let foreign = foreign_entries(&self.root)?;
        if foreign.is_empty() {
            return Ok(());
        }
        let shown: Vec<&str> = foreign.iter().take(5).map(String::as_str).collect();
        let more = match foreign.len() - shown.len() {
            0 => String::new(),
            n => format!(" and {n} more"),
        };
        Err(RunError::NotARun {
            root: self.root.clone(),
            why: format!(
                "it has no config.toml, and holds files not made by a start of pbrsc ({}{more}); \
                 nothing was removed: choose another --out, or move them away",
                shown.join(", ")
            ),
        })
    }

    /// Records in the start's marker that the start writes the fixed start
    /// files, `spec_files` (relative to `spec/`) and `others` (relative to
    /// the folder: the robot's copy), before it writes them.
    pub(crate) fn claim(&self, spec_files: &[PathBuf], others: &[PathBuf]) -> Result<(), RunError> {
        let mut claims: Vec<PathBuf> = START_FILES.iter().map(PathBuf::from).collect();
        claims.push(PathBuf::from("spec/manifest.json"));
        claims.extend(spec_files.iter().map(|f| Path::new("spec").join(f)));
        claims.extend(others.iter().cloned());
        let path = self.root.join(START_MARK);
        pbrsc_files::write_atomic(&path, owned::marker_text(&claims).as_bytes())
            .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))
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

pub use owned::foreign_entries;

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
