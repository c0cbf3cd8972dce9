//! The seam between the simulator's frame and the agent: observation
//! building, the object-centric action mapping and its inverse, and the
//! command interpreter, behind one trait so the trainer does not care whose
//! implementation it runs.
//!
//! [`DefaultPerception`] runs the project's perception crate (the paper's
//! observation of §III and the 9-D action mapping); another implementation
//! can be registered under another name.

use explorllm_api::{Detection, Goal, PluginError, Point, PolicyObject, Primitive, SimObservation};

pub use explorllm_perception::{DecodedAction, Perceived, crop_image};

/// Observation building, action mapping and instruction interpretation.
pub trait Perception: Send {
    /// Applies settings (TOML text); the default accepts none.
    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        if settings.trim().is_empty() {
            Ok(())
        } else {
            Err(PluginError::InvalidInput(format!(
                "this perception takes no settings, but the config gave: {}",
                settings.trim()
            )))
        }
    }

    /// The labels the detector must look for in `obs`, in slot order. The
    /// names of the task's objects are known to the system, as the object
    /// names are given to ViLD in the paper.
    fn labels(&self, obs: &SimObservation) -> Vec<String> {
        obs.objects.iter().map(|o| o.label.clone()).collect()
    }

    /// Interprets an instruction into a goal over the objects in view.
    fn interpret(
        &mut self,
        instruction: &str,
        objects: &[PolicyObject],
    ) -> Result<Goal, PluginError>;

    /// Builds the observation from a frame, its detections and the goal.
    fn perceive(
        &mut self,
        obs: &SimObservation,
        detections: &[Detection],
        goal: Goal,
    ) -> Result<Perceived, PluginError>;

    /// Decodes a 9-D learner action against the current perception.
    fn decode(&self, action: &[f32], perceived: &Perceived) -> Result<DecodedAction, PluginError>;

    /// The inverse mapping: `(k, i, x_r)` → 9-D, so that an exploration
    /// action can be stored in the learner's encoding.
    fn encode(&self, primitive: Primitive, object: u32, residual: Point) -> Vec<f32>;
}

/// The project's perception crate behind the trait: `build_observation`,
/// `decode_action` / `encode_action` and the deterministic instruction
/// parser of `explorllm-perception` (built-in name `default`).
///
/// Settings (`[perception.settings]`): those of
/// [`explorllm_perception::ObservationSettings`], e.g. `crop_scale = 2`.
#[derive(Debug, Clone, Copy, Default)]
pub struct DefaultPerception {
    settings: explorllm_perception::ObservationSettings,
}

impl DefaultPerception {
    /// A perception that cuts the learner's crops as `settings` say.
    pub fn new(settings: explorllm_perception::ObservationSettings) -> Self {
        DefaultPerception { settings }
    }
}

fn perr(e: impl std::fmt::Display) -> PluginError {
    PluginError::InvalidInput(e.to_string())
}

impl Perception for DefaultPerception {
    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        self.settings =
            explorllm_perception::ObservationSettings::from_toml(settings).map_err(perr)?;
        Ok(())
    }

    fn labels(&self, obs: &SimObservation) -> Vec<String> {
        explorllm_perception::labels_of(obs)
    }

    fn interpret(
        &mut self,
        instruction: &str,
        objects: &[PolicyObject],
    ) -> Result<Goal, PluginError> {
        let scene: Vec<explorllm_perception::SceneObject> =
            objects.iter().map(Into::into).collect();
        explorllm_perception::interpret(instruction, &scene)
            .map(|i| i.goal)
            .map_err(perr)
    }

    fn perceive(
        &mut self,
        obs: &SimObservation,
        detections: &[Detection],
        goal: Goal,
    ) -> Result<Perceived, PluginError> {
        explorllm_perception::build_observation_with(obs, detections, goal, &self.settings)
            .map_err(perr)
    }

    fn decode(&self, action: &[f32], perceived: &Perceived) -> Result<DecodedAction, PluginError> {
        explorllm_perception::decode_action(action, perceived).map_err(perr)
    }

    fn encode(&self, primitive: Primitive, object: u32, residual: Point) -> Vec<f32> {
        explorllm_perception::encode_action(primitive, object, residual).unwrap_or_else(|_| {
            explorllm_perception::encode_action(primitive, 0, Point::default())
                .expect("slot 0 exists")
        })
    }
}
