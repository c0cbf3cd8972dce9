//! The plugin contract of explorllm, in plain Rust.
//!
//! explorllm has four kinds of plugins — simulation backends, object
//! detectors, exploration policies and RL algorithms — and each kind is one
//! trait here: [`SimBackend`], [`Detector`], [`ExplorationPolicy`],
//! [`Algorithm`]. Native built-ins implement them directly; WebAssembly
//! components implement the worlds of `wit/explorllm-plugin.wit`, and the
//! runtime crate adapts them to the same traits. The trainer only ever sees
//! the traits.
//!
//! The types mirror the WIT records one to one (same names in `kebab-case`
//! there); where this file and the WIT disagree, the WIT is the contract.
//! This crate has no heavy dependencies on purpose: it must build in seconds.
//!
//! Conventions used throughout:
//! - Image coordinates are pixels of the top-down orthographic camera, `x`
//!   the column (left to right) and `y` the row (top to bottom), as floats so
//!   that sub-pixel centres survive. Pixel `(c, r)` covers `[c, c+1) × [r, r+1)`.
//! - Depth is the height above the table surface in metres (a heightmap, as
//!   in Ravens), not the distance from the camera.
//! - Objects are addressed by their index in the observation's object list,
//!   which has a fixed order per task (letters first, then bowls).

#![forbid(unsafe_code)]

mod error;
mod types;

pub use error::{Limit, PluginError};
pub use types::*;

/// The WIT package and version every plugin must target.
pub const WIT_PACKAGE: &str = "explorllm:plugin";
/// The version of [`WIT_PACKAGE`] this host speaks.
pub const WIT_VERSION: &str = "0.1.0";

/// Number of object slots in an observation: 3 letters and 3 bowls (paper §III).
pub const NUM_OBJECTS: usize = 6;
/// Side of the square RGB-D crop around each object, in pixels (paper §III).
pub const CROP_SIZE: usize = 28;
/// Channels of a crop: red, green, blue, height.
pub const CROP_CHANNELS: usize = 4;
/// Dimension of SAC's action: primitive, one score per object slot, residual x and y.
pub const ACTION_DIM: usize = 1 + NUM_OBJECTS + 2;
/// Largest residual offset from an object's centre, in pixels (paper §III).
pub const RESIDUAL_PX: f32 = 14.0;
/// The action's primitive component above which it is a place, at or below
/// which a pick. The research code's action box is `[0, 1]` with `> 0.5` =
/// place; on this project's `[-1, 1]` box that midpoint is 0.
pub const PLACE_THRESHOLD: f32 = 0.0;

/// A simulation backend: owns a scene, executes pick and place primitives,
/// and reports observations and rewards (WIT world `sim-backend`).
///
/// Implementations must be deterministic: the same seed, task and actions
/// give bit-identical observations and rewards.
pub trait SimBackend: Send {
    /// Name and version of this backend.
    fn info(&self) -> PluginInfo;

    /// Applies backend-specific settings, given as a TOML table serialised to
    /// a string (empty string = defaults). Called before the first reset.
    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        no_settings(&self.info(), settings)
    }

    /// Starts a new episode of `task` from `seed` and returns the first observation.
    fn reset(&mut self, seed: u64, task: &TaskConfig) -> Result<SimObservation, PluginError>;

    /// Executes one primitive until the scene is at rest (or a time cap) and
    /// returns the next observation with the rewards. A NaN or out-of-range
    /// action is an error, never a panic.
    fn step(&mut self, action: &SimAction) -> Result<StepResult, PluginError>;
}

/// An object detector: finds the wanted objects in an RGB-D frame (WIT world
/// `object-detector`).
pub trait Detector: Send {
    /// Name and version of this detector.
    fn info(&self) -> PluginInfo;

    /// Applies plugin-specific settings, given as a TOML table serialised to
    /// a string (empty string = defaults). Called once, before any other call.
    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        no_settings(&self.info(), settings)
    }

    /// Detects the objects named by `labels` (e.g. `"yellow bowl"`,
    /// `"letter O"`, `"blue letter V"`) in the frame. Detectors that see
    /// pixels only must read `observation.image` and nothing else; the
    /// ground-truth detector may read `observation.objects`. A label that is
    /// not found is simply absent from the result.
    fn detect(
        &mut self,
        observation: &SimObservation,
        labels: &[String],
    ) -> Result<Vec<Detection>, PluginError>;
}

/// An exploration policy, as the LLM writes it: a high-level program that
/// picks the primitive and the object, and a low-level program that turns
/// the object's RGB-D crop into an affordance map (WIT world
/// `exploration-policy`).
pub trait ExplorationPolicy: Send {
    /// Name and version of this policy.
    fn info(&self) -> PluginInfo;

    /// Applies plugin-specific settings, given as a TOML table serialised to
    /// a string (empty string = defaults). Called once, before any other call.
    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        no_settings(&self.info(), settings)
    }

    /// High level: chooses the primitive and the object index to act on.
    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError>;

    /// Low level: an affordance map over `crop` (the chosen object's
    /// [`CROP_SIZE`]² RGB-D crop) for the chosen primitive. The host samples
    /// the residual from it; it need not be normalised.
    fn low_level(
        &mut self,
        state: &PolicyState,
        action: HighLevelAction,
        crop: &RgbdImage,
    ) -> Result<AffordanceMap, PluginError>;
}

/// A reinforcement-learning algorithm acting in the object-centric action
/// space (WIT world `rl-algorithm`).
pub trait Algorithm: Send {
    /// Name and version of this algorithm.
    fn info(&self) -> PluginInfo;

    /// Applies plugin-specific settings, given as a TOML table serialised to
    /// a string (empty string = defaults). Called once, before any other call.
    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        no_settings(&self.info(), settings)
    }

    /// Chooses an [`ACTION_DIM`]-dimensional action in `[-1, 1]`.
    /// `deterministic` asks for the mode of the policy (evaluation).
    fn act(
        &mut self,
        observation: &AgentObservation,
        deterministic: bool,
    ) -> Result<Vec<f32>, PluginError>;

    /// Stores one transition (e.g. in a replay buffer).
    fn observe(&mut self, transition: &Transition) -> Result<(), PluginError>;

    /// Runs one learning update and reports its metrics (losses, entropy
    /// coefficient, ...). An algorithm with nothing to learn yet returns an
    /// empty list.
    fn update(&mut self) -> Result<Vec<Metric>, PluginError>;

    /// Serialises the complete learner state (parameters, optimiser, buffer,
    /// RNG, counters) so that [`Algorithm::load_state`] resumes the same run.
    fn save_state(&mut self) -> Result<Vec<u8>, PluginError> {
        Err(PluginError::Unsupported(format!(
            "{} cannot save its state",
            self.info().name
        )))
    }

    /// Restores a state written by [`Algorithm::save_state`].
    fn load_state(&mut self, state: &[u8]) -> Result<(), PluginError> {
        let _ = state;
        Err(PluginError::Unsupported(format!(
            "{} cannot load a saved state",
            self.info().name
        )))
    }

    /// Restores a state written by [`Algorithm::save_state`] of a learner
    /// that may have been configured with other settings, for a run that
    /// branches from another's checkpoint: everything the state holds
    /// (parameters, optimiser moments, buffer, counters, generators) is
    /// kept, and this learner's own settings steer it from then on. An
    /// algorithm refuses settings that would change what the state holds
    /// or means (a network's shape, the buffer's capacity), naming them.
    /// Returns the names of the settings that differ from the state's.
    /// [`Algorithm::load_state`] is the same for an algorithm whose state
    /// holds no settings; the default refuses (a WebAssembly component's
    /// contract has no branch call).
    fn branch_state(&mut self, state: &[u8]) -> Result<Vec<String>, PluginError> {
        let _ = state;
        Err(PluginError::Unsupported(format!(
            "{} cannot branch from a saved state with other settings; continue the run with \
             --resume, or train the branch from the start",
            self.info().name
        )))
    }
}

/// The default `configure`: accepts empty settings and refuses anything else,
/// naming the plugin, so a typo in a config never passes silently.
pub fn no_settings(info: &PluginInfo, settings: &str) -> Result<(), PluginError> {
    if settings.trim().is_empty() {
        Ok(())
    } else {
        Err(PluginError::InvalidInput(format!(
            "plugin {} takes no settings, but the config gave: {}",
            info.name,
            settings.trim()
        )))
    }
}
