//! Files written whole or not at all (write to a sibling temporary, sync,
//! rename), the temporaries a killed writer leaves, exclusive OS file locks,
//! and the test hook that stops a writer at a named point.
//!
//! Every file pbrsc produces (checkpoints, CSVs, reports, plots) goes through
//! here, so an interrupted run never leaves a truncated file behind and a
//! failed write never clobbers the previous version.

mod bounded;

pub use bounded::{
    DATA_LIMIT, FileError, LOG_LIMIT, TEXT_LIMIT, check_output, kind_of, open_input, read_input,
    read_text,
};

use std::fs::{self, File, TryLockError};
use std::io::{self, BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes to `path` atomically through `fill`. If `fill` fails, `path` is
/// left as it was and the temporary file is removed. Only a regular file or
/// a new path is written: the rename would replace anything else (a device,
/// a FIFO, a directory, a symbolic link) with a file, so that is refused.
pub fn write_atomic_with<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    check_output(path)?;
    let tmp = temporary_sibling(path);
    let result = (|| {
        let mut w = BufWriter::new(File::create(&tmp)?);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        test_hook(&format!("rename:{}", file_name(path)));
        fs::rename(&tmp, path)?;
        // The rename is durable once the directory entry is.
        sync_dir(path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

/// Syncs the directory holding `path`, so that a file created or renamed in
/// it survives a power loss.
pub fn sync_dir(path: &Path) -> io::Result<()> {
    File::open(parent_dir(path))?.sync_all()
}

/// `dir/.name.tmp-<pid>`: same directory, so the rename cannot cross file systems.
fn temporary_sibling(path: &Path) -> PathBuf {
    parent_dir(path).join(format!(".{}.tmp-{}", file_name(path), std::process::id()))
}

/// Whether `name` is a temporary of [`write_atomic`] (`.name.tmp-<pid>`).
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.')
        && name
            .rsplit_once(".tmp-")
            .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
}

/// Removes the temporaries that writers killed before their rename left in
/// `dir`; returns them. Only for a directory no other process is writing
/// (its owner holds the lock).
pub fn remove_temporaries(dir: &Path) -> io::Result<Vec<PathBuf>> {
    let mut removed = Vec::new();
    let entries = match fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(removed),
        Err(e) => return Err(e),
    };
    for entry in entries {
        let entry = entry?;
        if entry.file_name().to_str().is_some_and(is_temporary) && entry.file_type()?.is_file() {
            fs::remove_file(entry.path())?;
            removed.push(entry.path());
        }
    }
    removed.sort();
    Ok(removed)
}

/// An exclusive OS lock on a file (`flock` on Unix), held while this value
/// lives. The kernel releases it when the process ends in any way, SIGKILL
/// included, so a lock is never stale. The file holds the holder's pid, for
/// messages only; it is never removed (a removed lock file would let two
/// processes lock two different files of the same name).
#[derive(Debug)]
pub struct FileLock {
    _file: File,
}

/// Who holds a lock that could not be taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LockHolder {
    /// As the holder wrote it (absent while it is still writing it).
    pub pid: Option<u32>,
}

impl std::fmt::Display for LockHolder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.pid {
            Some(pid) => write!(f, "another pbrsc (pid {pid})"),
            None => f.write_str("another pbrsc"),
        }
    }
}

impl FileLock {
    /// Takes the lock on `path` (created if absent) if no process holds it.
    pub fn try_acquire(path: &Path) -> io::Result<Result<FileLock, LockHolder>> {
        let mut file = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                return Ok(Err(LockHolder {
                    pid: text.trim().parse().ok(),
                }));
            }
            Err(TryLockError::Error(e)) => return Err(e),
        }
        file.set_len(0)?;
        file.rewind()?;
        write!(file, "{}", std::process::id())?;
        Ok(Ok(FileLock { _file: file }))
    }
}

/// Debug and test builds only: `PBRSC_TEST_HOOK=<point>` makes the process
/// stop at that point (it prints `pbrsc test hook: paused at <point>` and
/// sleeps until killed), so that tests can kill it exactly there;
/// `<point>@<seconds>` pauses that long and goes on. Points:
/// `rename:<file name>` (an atomic write, synced, before its rename),
/// `mid-append:<file name>` (half a metrics line written) and `interrupted`
/// (a training has seen its interrupt, before its checkpoint; so that a test's
/// second signal surely comes first). Release builds ignore the variable.
pub fn test_hook(point: &str) {
    #[cfg(debug_assertions)]
    if let Some(pause) = test_hook_pause(point) {
        eprintln!("pbrsc test hook: paused at {point}");
        match pause {
            Some(seconds) => std::thread::sleep(std::time::Duration::from_secs(seconds)),
            None => loop {
                std::thread::sleep(std::time::Duration::from_secs(1));
            },
        }
    }
    #[cfg(not(debug_assertions))]
    let _ = point;
}

/// Whether the test hook is set to `point`, and for how long it pauses
/// (`None`: until killed). Always `None` in release builds.
pub fn test_hook_pause(point: &str) -> Option<Option<u64>> {
    if !cfg!(debug_assertions) {
        return None;
    }
    let hook = std::env::var("PBRSC_TEST_HOOK").ok()?;
    match hook.split_once('@') {
        Some((at, seconds)) if at == point => Some(seconds.parse().ok()),
        None if hook == point => Some(None),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch_dir(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("pbrsc-fsutil-{tag}-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = scratch_dir("fail");
        let path = dir.join("out.txt");
        write_atomic(&path, b"old").unwrap();
        let err = write_atomic_with(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temporaries_are_recognised_and_removed() {
        let dir = scratch_dir("tmp");
        let path = dir.join("iter_000002.ckpt");
        let tmp = temporary_sibling(&path);
        fs::write(&tmp, b"half").unwrap();
        fs::write(&path, b"whole").unwrap();
        fs::write(dir.join(".notes.tmp-x"), b"mine").unwrap();
        assert!(is_temporary(&file_name(&tmp)));
        assert!(!is_temporary("iter_000002.ckpt") && !is_temporary(".notes.tmp-x"));
        assert_eq!(remove_temporaries(&dir).unwrap(), vec![tmp]);
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 2);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_lock_is_exclusive_until_dropped() {
        let dir = scratch_dir("lock");
        let path = dir.join(".lock");
        let held = FileLock::try_acquire(&path).unwrap().expect("free");
        let holder = FileLock::try_acquire(&path).unwrap().unwrap_err();
        assert_eq!(holder.pid, Some(std::process::id()));
        drop(held);
        assert!(FileLock::try_acquire(&path).unwrap().is_ok());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_a_regular_file_or_a_new_path_is_written() {
        let dir = scratch_dir("kinds");
        let link = dir.join("link");
        std::os::unix::fs::symlink(dir.join("target"), &link).unwrap();
        let err = write_atomic(&link, b"x").unwrap_err().to_string();
        assert!(err.starts_with("it is a symbolic link;"), "{err}");
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert!(write_atomic(&dir, b"x").is_err() && dir.is_dir());
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn write_replaces_the_file() {
        let dir = scratch_dir("ok");
        let path = dir.join("out.txt");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        fs::remove_dir_all(&dir).unwrap();
    }
}
