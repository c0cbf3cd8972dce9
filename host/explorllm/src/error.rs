//! The crate's error type.

use std::path::PathBuf;

use explorllm_api::PluginError;

use crate::config::ConfigError;
use crate::plugins::RegistryError;

/// Anything that stops training, evaluation, a sweep or a report.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The config was refused.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A plugin could not be created or configured.
    #[error(transparent)]
    Registry(#[from] RegistryError),
    /// A plugin call failed; `what` says which call.
    #[error("{what}: {source}")]
    Plugin {
        /// The call, e.g. `sim.step at training step 412`.
        what: String,
        /// The plugin's error.
        source: PluginError,
    },
    /// Reading or writing a file failed.
    #[error("{action} {path}: {source}")]
    Io {
        /// What was being done, e.g. `cannot write`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A checkpoint is missing, corrupt or from another run.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The checkpoint folder.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// Arguments that do not fit together (e.g. a baseline on the wrong task).
    #[error("{0}")]
    Usage(String),
}

impl Error {
    /// Wraps a plugin error with the call that produced it.
    pub fn plugin(what: impl Into<String>, source: PluginError) -> Self {
        Error::Plugin {
            what: what.into(),
            source,
        }
    }

    /// Wraps an I/O error with the action and path.
    pub fn io(action: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            action,
            path: path.into(),
            source,
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
