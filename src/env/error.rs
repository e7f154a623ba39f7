//! Errors of the environment layer: bad robot files, bad settings, bad saved states.

use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong building, configuring or restoring an env.
#[derive(Debug)]
pub enum EnvError {
    /// A robot description that cannot be turned into a simulated robot.
    Urdf {
        /// The file, when the text came from one.
        path: Option<PathBuf>,
        /// The element at fault, e.g. `joint `left_knee``, or the file itself.
        element: String,
        message: String,
    },
    /// A setting that is unknown, malformed or out of range.
    Config {
        /// The dotted key, e.g. `control.kp`; empty when the file cannot be read at all.
        key: String,
        message: String,
    },
    /// The robot does not match the signal schema the env promises.
    Schema(String),
    /// A saved state that cannot be restored on this env.
    State(String),
}

impl EnvError {
    pub(crate) fn urdf(element: impl Into<String>, message: impl Into<String>) -> Self {
        EnvError::Urdf {
            path: None,
            element: element.into(),
            message: message.into(),
        }
    }

    pub(crate) fn config(key: impl Into<String>, message: impl Into<String>) -> Self {
        EnvError::Config {
            key: key.into(),
            message: message.into(),
        }
    }

    /// Attaches the file a URDF error came from.
    pub(crate) fn in_file(self, file: PathBuf) -> Self {
        match self {
            EnvError::Urdf {
                element, message, ..
            } => EnvError::Urdf {
                path: Some(file),
                element,
                message,
            },
            other => other,
        }
    }
}

impl fmt::Display for EnvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EnvError::Urdf {
                path,
                element,
                message,
            } => {
                write!(f, "invalid robot description")?;
                if let Some(path) = path {
                    write!(f, " `{}`", path.display())?;
                }
                write!(f, ": {element}: {message}")
            }
            EnvError::Config { key, message } if key.is_empty() => {
                write!(f, "invalid env config: {message}")
            }
            EnvError::Config { key, message } => {
                write!(f, "invalid env config: `{key}`: {message}")
            }
            EnvError::Schema(message) => {
                write!(f, "robot does not match the signal schema: {message}")
            }
            EnvError::State(message) => write!(f, "cannot restore env state: {message}"),
        }
    }
}

impl std::error::Error for EnvError {}
