//! The error type of this crate.

use explorllm_api::PluginError;

/// What went wrong while perceiving or interpreting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    /// The frame's buffers do not match its size.
    #[error("bad frame: {0}")]
    BadFrame(String),
    /// A wanted label cannot be parsed.
    #[error("bad label: {0}")]
    BadLabel(String),
    /// A setting is unknown or out of range.
    #[error("bad setting: {0}; fix the detector's settings table")]
    BadSetting(String),
    /// An action vector cannot be mapped.
    #[error("bad action: {0}")]
    BadAction(String),
    /// The scene has more objects than the observation has slots.
    #[error("the scene has {got} objects but the observation has {slots} slots")]
    TooManyObjects {
        /// Objects in the scene.
        got: usize,
        /// Slots of the observation.
        slots: usize,
    },
}

impl From<explorllm_vision::VisionError> for PerceptionError {
    fn from(e: explorllm_vision::VisionError) -> Self {
        use explorllm_vision::VisionError as V;
        match e {
            V::BadImage(s) => PerceptionError::BadFrame(s),
            V::BadLabel(s) => PerceptionError::BadLabel(s),
            V::BadSetting(s) => PerceptionError::BadSetting(s),
        }
    }
}

impl From<PerceptionError> for PluginError {
    fn from(e: PerceptionError) -> Self {
        PluginError::InvalidInput(e.to_string())
    }
}
