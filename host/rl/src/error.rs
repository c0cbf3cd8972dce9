//! Errors of the learner.

use explorllm_api::PluginError;

/// What went wrong in the learner.
#[derive(Debug, thiserror::Error)]
pub enum RlError {
    /// A setting is out of range.
    #[error("invalid SAC config: {0}")]
    Config(String),
    /// An observation, action or transition has the wrong shape or values.
    #[error("invalid input: {0}")]
    Input(String),
    /// A tensor operation failed (a bug, or out of memory).
    #[error("tensor error: {0}")]
    Tensor(#[from] candle_core::Error),
    /// A checkpoint could not be read or does not fit this learner.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// Reading or writing a checkpoint file failed.
    #[error("checkpoint file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

impl From<RlError> for PluginError {
    fn from(e: RlError) -> Self {
        match e {
            RlError::Input(m) => PluginError::InvalidInput(m),
            other => PluginError::Host(other.to_string()),
        }
    }
}
