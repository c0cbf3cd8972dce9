//! The simulator's error type.

use explorllm_api::PluginError;

/// What went wrong in the simulator. Converts into [`PluginError`] at the
/// [`explorllm_api::SimBackend`] boundary.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The settings string was not valid TOML or named an unknown key.
    #[error("invalid simulator settings: {0} (see the keys documented on `SimSettings`)")]
    Settings(String),
    /// An action had a NaN or infinite coordinate.
    #[error(
        "invalid action: position ({x}, {y}) is not finite; pass pixel coordinates as finite numbers"
    )]
    NonFiniteAction {
        /// The column given.
        x: f32,
        /// The row given.
        y: f32,
    },
    /// `step` was called before `reset`, or after the episode ended.
    #[error("{0}")]
    NoEpisode(String),
    /// The task cannot be set up (e.g. zero max steps).
    #[error("invalid task: {0}")]
    Task(String),
    /// A shipped asset is malformed (a bug in the build, not in the caller).
    #[error("simulator asset is malformed: {0}")]
    Asset(String),
    /// Writing an output file failed.
    #[error("{0}")]
    Io(String),
    /// Reset could not place the objects without overlap.
    #[error("could not place the objects: {0}")]
    Placement(String),
}

impl From<SimError> for PluginError {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Asset(_) => PluginError::Host(e.to_string()),
            _ => PluginError::InvalidInput(e.to_string()),
        }
    }
}
