//! What a command may read and what it may replace: an input is a regular
//! file no larger than its kind's limit (never a FIFO or a device that may
//! never end, like `/dev/zero`), read no further than that limit even if it
//! grows; an output is a regular file or a new path (never a device, a FIFO,
//! a socket, a directory or a symbolic link, which a rename would replace).

use std::fs::{self, File, FileType};
use std::io::{self, Read};
use std::os::unix::fs::FileTypeExt;
use std::path::Path;

/// Spec files, configuration files, manifests: small text.
pub const TEXT_LIMIT: u64 = 4 << 20;
/// Metrics logs and study records: a long run's rows.
pub const LOG_LIMIT: u64 = 256 << 20;
/// Checkpoints and logged trajectories (which are streamed).
pub const DATA_LIMIT: u64 = 1 << 30;

/// Why a file cannot be read or written as it is. Messages leave the path
/// out: the caller names it (``cannot read `PATH`: ...``).
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("it is {kind}, not a regular file")]
    NotRegular { kind: &'static str },
    #[error("it is larger than {limit} bytes ({size} bytes), the limit for {what}")]
    TooLarge {
        size: u64,
        limit: u64,
        what: &'static str,
    },
    #[error(
        "it is {kind}; pbrsc writes only a regular file or a new path, so that it never \
         replaces anything else"
    )]
    NotAnOutput { kind: &'static str },
    #[error("{0}")]
    Io(#[from] io::Error),
}

impl From<FileError> for io::Error {
    fn from(e: FileError) -> io::Error {
        match e {
            FileError::Io(e) => e,
            other => io::Error::other(other.to_string()),
        }
    }
}

/// What a file type is, in words: `a directory`, `a FIFO`, ...
pub fn kind_of(file_type: FileType) -> &'static str {
    if file_type.is_dir() {
        "a directory"
    } else if file_type.is_symlink() {
        "a symbolic link"
    } else if file_type.is_fifo() {
        "a FIFO"
    } else if file_type.is_char_device() || file_type.is_block_device() {
        "a device"
    } else if file_type.is_socket() {
        "a socket"
    } else if file_type.is_file() {
        "a regular file"
    } else {
        "not a file pbrsc reads"
    }
}

/// Opens `path` (symbolic links followed) if it is a regular file of at most
/// `limit` bytes; `what` names the kind of file in the message.
pub fn open_input(path: &Path, limit: u64, what: &'static str) -> Result<File, FileError> {
    let meta = fs::metadata(path)?;
    if !meta.is_file() {
        // Checked before opening: opening a FIFO waits for a writer.
        return Err(FileError::NotRegular {
            kind: kind_of(meta.file_type()),
        });
    }
    let file = File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(FileError::NotRegular {
            kind: kind_of(meta.file_type()),
        });
    }
    if meta.len() > limit {
        return Err(FileError::TooLarge {
            size: meta.len(),
            limit,
            what,
        });
    }
    Ok(file)
}

/// The bytes of `path`, a regular file of at most `limit` bytes.
pub fn read_input(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, FileError> {
    let file = open_input(path, limit, what)?;
    let mut bytes = Vec::new();
    // `take`: a file that grows after the check is still read no further.
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(FileError::TooLarge {
            size: bytes.len() as u64,
            limit,
            what,
        });
    }
    Ok(bytes)
}

/// The text of `path`, as [`read_input`] reads it, if it is UTF-8.
pub fn read_text(path: &Path, limit: u64, what: &'static str) -> Result<String, FileError> {
    let bytes = read_input(path, limit, what)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        FileError::Io(io::Error::other(format!(
            "it is not valid UTF-8 (the first bad byte is byte {at})"
        )))
    })
}

/// Whether `path` may be written (replaced by a rename): a regular file, or
/// nothing yet.
pub fn check_output(path: &Path) -> Result<(), FileError> {
    match fs::symlink_metadata(path) {
        Ok(meta) if meta.is_file() => Ok(()),
        Ok(meta) => Err(FileError::NotAnOutput {
            kind: kind_of(meta.file_type()),
        }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(FileError::Io(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_within_their_limit_are_read() {
        let dir = std::env::temp_dir().join(format!("pbrsc-bounded-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let file = dir.join("a.toml");
        fs::write(&file, "12345").unwrap();
        assert_eq!(read_input(&file, 5, "a test").unwrap(), b"12345");
        let err = read_input(&file, 4, "a test").unwrap_err().to_string();
        assert_eq!(
            err,
            "it is larger than 4 bytes (5 bytes), the limit for a test"
        );
        let err = read_input(&dir, 4, "a test").unwrap_err().to_string();
        assert_eq!(err, "it is a directory, not a regular file");
        let err = read_input(Path::new("/dev/zero"), 4, "x").unwrap_err();
        assert!(err.to_string().contains("a device"), "{err}");
        assert!(check_output(&file).is_ok() && check_output(&dir.join("new")).is_ok());
        let err = check_output(Path::new("/dev/null"))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("it is a device;"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
