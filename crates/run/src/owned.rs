//! What a start of a run owns in its folder before `config.toml` makes it a
//! run folder: the files its marker, `.pbrsc-start`, names. A start writes
//! the marker, naming each file, before it writes that file; so a folder
//! without `config.toml` is a killed start only if every entry in it is the
//! lock, the marker, a file the marker names, a directory on the way to one,
//! or a temporary of such a file (at the top and in `checkpoints/`, a
//! temporary of any write: `config.toml`'s, a checkpoint's). Anything else
//! is the user's, and then nothing at all is removed.

use std::fs;
use std::path::{Path, PathBuf};

use super::RunError;

/// The marker a start writes first (after taking the lock).
pub(crate) const START_MARK: &str = ".pbrsc-start";
pub(crate) const LOCK_FILE: &str = ".lock";
const HEADER: &str = "pbrsc start: the files below are pbrsc's, written before config.toml";

/// The files a start writes at the folder's top, before the spec's copies.
pub(crate) const START_FILES: [&str; 5] = [
    "program.ir",
    "metrics.csv",
    "metrics.jsonl",
    super::EVENTS_FILE,
    "log.txt",
];
/// The directories a start makes (`robot/` only for a robot file's run).
pub(crate) const START_DIRS: [&str; 3] = ["spec", "checkpoints", super::robots::ROBOT_DIR];

/// The marker's text for `claims` (paths relative to the folder).
pub(crate) fn marker_text(claims: &[PathBuf]) -> String {
    let mut text = format!("{HEADER}\n");
    for claim in claims {
        text.push_str(&claim.to_string_lossy());
        text.push('\n');
    }
    text
}

/// The files a start's marker in `root` names; `None` without a marker (or
/// with one pbrsc did not write).
pub(crate) fn read_claims(root: &Path) -> Option<Vec<PathBuf>> {
    let path = root.join(START_MARK);
    let meta = fs::symlink_metadata(&path).ok()?;
    if !meta.is_file() || meta.len() > pbrsc_files::TEXT_LIMIT {
        return None;
    }
    let text = fs::read_to_string(&path).ok()?;
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return None;
    }
    Some(lines.filter(|l| !l.is_empty()).map(PathBuf::from).collect())
}

/// What the folder `root` (without `config.toml`) holds that its start's
/// marker does not account for; empty for a killed start, an empty folder
/// or one that does not exist.
pub fn foreign_entries(root: &Path) -> Result<Vec<String>, RunError> {
    let mut foreign = Vec::new();
    let top = entries(root)?;
    let Some(claims) = read_claims(root) else {
        // No marker: nothing here is a start's (the lock aside, never removed).
        foreign.extend(
            top.into_iter()
                .filter(|(n, ty)| !is_lock(n, ty))
                .map(|e| e.0),
        );
        foreign.sort();
        return Ok(foreign);
    };
    for (name, ty) in top {
        let ok = match name.as_str() {
            LOCK_FILE | START_MARK => ty.is_file(),
            "spec" | "checkpoints" | super::robots::ROBOT_DIR => ty.is_dir(),
            // A temporary of a write cut short: of config.toml, say.
            _ if pbrsc_files::is_temporary(&name) => ty.is_file(),
            _ => ty.is_file() && owned_file(&claims, Path::new(&name)),
        };
        if !ok {
            foreign.push(name);
        }
    }
    walk(root, Path::new("spec"), &claims, false, &mut foreign)?;
    walk(
        root,
        Path::new(super::robots::ROBOT_DIR),
        &claims,
        false,
        &mut foreign,
    )?;
    // A start writes no checkpoint, but a killed write of one leaves a temporary.
    walk(root, Path::new("checkpoints"), &[], true, &mut foreign)?;
    foreign.sort();
    Ok(foreign)
}

fn is_lock(name: &str, ty: &fs::FileType) -> bool {
    name == LOCK_FILE && ty.is_file()
}

/// Whether `rel` is a claimed file or a temporary of one.
fn owned_file(claims: &[PathBuf], rel: &Path) -> bool {
    if claims.iter().any(|c| c == rel) {
        return true;
    }
    let name = rel.file_name().map(|n| n.to_string_lossy().into_owned());
    let Some(name) = name.filter(|n| pbrsc_files::is_temporary(n)) else {
        return false;
    };
    // `.NAME.tmp-PID` is a temporary of NAME.
    let target = name[1..].rsplit_once(".tmp-").map(|(t, _)| t.to_string());
    target.is_some_and(|t| claims.iter().any(|c| *c == rel.with_file_name(&t)))
}

/// Adds what the directory `rel` holds that `claims` does not account for
/// (with `temporaries`, any temporary is accounted for).
fn walk(
    root: &Path,
    rel: &Path,
    claims: &[PathBuf],
    temporaries: bool,
    foreign: &mut Vec<String>,
) -> Result<(), RunError> {
    for (name, ty) in entries(&root.join(rel))? {
        let path = rel.join(&name);
        let temporary = temporaries && pbrsc_files::is_temporary(&name);
        if ty.is_dir() && claims.iter().any(|c| c.starts_with(&path)) {
            walk(root, &path, claims, temporaries, foreign)?;
        } else if !(ty.is_file() && (temporary || owned_file(claims, &path))) {
            foreign.push(path.to_string_lossy().into_owned());
        }
    }
    Ok(())
}

/// The entries of `dir` (none when it does not exist), symbolic links as such.
fn entries(dir: &Path) -> Result<Vec<(String, fs::FileType)>, RunError> {
    let read = match fs::read_dir(dir) {
        Ok(read) => read,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(RunError::io(format!("cannot read {}", dir.display()), e)),
    };
    let mut out = Vec::new();
    for entry in read {
        let entry = entry.map_err(|e| RunError::io(format!("cannot read {}", dir.display()), e))?;
        let ty = entry
            .file_type()
            .map_err(|e| RunError::io(format!("cannot read {}", dir.display()), e))?;
        out.push((entry.file_name().to_string_lossy().into_owned(), ty));
    }
    Ok(out)
}

/// Removes what the killed start in `root` left: the files its marker names
/// and their temporaries, then the directories they leave empty. The caller
/// holds the lock and has found nothing foreign ([`foreign_entries`]).
pub(crate) fn clear_claims(root: &Path) -> Result<(), RunError> {
    let claims = read_claims(root).unwrap_or_default();
    let fail = |p: &Path, e| RunError::io(format!("cannot remove {}", p.display()), e);
    for claim in &claims {
        let path = root.join(claim);
        match fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(fail(&path, e)),
            _ => {}
        }
    }
    let mut dirs: Vec<PathBuf> = START_DIRS.iter().map(PathBuf::from).collect();
    for claim in &claims {
        dirs.extend(claim.ancestors().skip(1).map(Path::to_path_buf));
    }
    for dir in std::iter::once(PathBuf::new()).chain(dirs.iter().cloned()) {
        pbrsc_files::remove_temporaries(&root.join(&dir)).map_err(|e| fail(&root.join(&dir), e))?;
    }
    // Deepest first; only directories left empty go (never one with anything in it).
    dirs.retain(|d| !d.as_os_str().is_empty());
    dirs.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
    dirs.dedup();
    for dir in dirs {
        let path = root.join(&dir);
        if fs::read_dir(&path).is_ok_and(|mut d| d.next().is_none()) {
            fs::remove_dir(&path).map_err(|e| fail(&path, e))?;
        }
    }
    Ok(())
}
