//! Perception for explorllm: what the paper's foundation models extract
//! from the frame (paper §III, DESIGN.md §1).
//!
//! - [`GroundTruthDetector`]: simulator centres plus seeded Gaussian noise
//!   (σ = half the crop radius), the training-time detector;
//!   [`PixelDetector`]: sees only the RGB-D frame and the wanted labels, the
//!   evaluation-time detector (its algorithm is `explorllm-vision`, also
//!   built as the `detector-pixel` Wasm plugin).
//! - [`build_observation`]: 28 × 28 × 4 crops around the detections,
//!   normalised centres, in-hand, goal flags, object index and a present
//!   mask → [`explorllm_api::AgentObservation`]; [`policy_state`] for the
//!   exploration policies.
//! - [`decode_action`] / [`encode_action`]: SAC's 9-D action ↔
//!   `(primitive, object, residual)`.
//! - [`interpret()`]: instruction → template + object indices, with an LLM
//!   hook ([`InterpretWithLlm`]) for free text.

#![forbid(unsafe_code)]

pub mod action;
pub mod draw;
pub mod error;
pub mod ground_truth;
pub mod interpret;
pub mod observation;
pub mod pixel;

pub use action::{DecodedAction, PLACE_THRESHOLD, decode_action, encode_action};
pub use error::PerceptionError;
pub use ground_truth::{DEFAULT_SIGMA_PX, GroundTruthDetector};
pub use interpret::{
    INTERPRETATION_SCHEMA, InterpretError, InterpretWithLlm, Interpretation, SceneObject,
    interpret, interpret_or_ask, llm_prompt, parse_llm_reply,
};
pub use observation::{
    DEPTH_SCALE_M, MAX_CROP_SCALE, ObservationSettings, Perceived, build_observation,
    build_observation_with, crop_image, crop_origin, policy_state,
};
pub use pixel::PixelDetector;

/// The labels a detector is asked for in a frame, in slot order: the names
/// of the task's objects, which the system knows (the paper gives the
/// object names to its detector the same way).
pub fn labels_of(obs: &explorllm_api::SimObservation) -> Vec<String> {
    obs.objects.iter().map(|o| o.label.clone()).collect()
}
