//! The toy plugins of `explorllm-toy` under their built-in names: a 2-D
//! kinematic tabletop with the paper's two tasks and observation contract,
//! a ground-truth detector with Gaussian centre noise, a rule-based
//! exploration policy in the style of the LLM's code, and a tabular
//! Q-learner over the same 9-D action space.
//!
//! They exist so that the method (Algorithm 1, the training loop,
//! evaluation, sweeps) runs end to end in seconds, in tests and when
//! debugging a policy. The plugins workspace builds the same code as Wasm
//! components (`plugins/sim-kinematic`, `plugins/policy-rule`,
//! `plugins/algorithm-tabular`), so each can be swapped for its component.
//!
//! Built-in names: `toy-tabletop` (sim), `toy-ground-truth` (detector),
//! `toy-rule` (exploration policy), `toy-tabular` (algorithm).

use explorllm_api::{Algorithm, Detector, ExplorationPolicy, SimBackend};
pub use explorllm_toy::{
    BOWL_RADIUS_PX, IMAGE_PX, LETTER_HALF_PX, M_PER_PX, RESIDUAL_RANGE_PX, TabularLearner,
    ToyGroundTruth, ToyRulePolicy, ToyTabletop,
};

use crate::plugins::Registry;

/// Registers the toy plugins under their built-in names.
pub fn register(r: &mut Registry) {
    r.add_sim_with_settings("toy-tabletop", |s| {
        let mut p = ToyTabletop::default();
        p.configure(s)?;
        Ok(Box::new(p))
    });
    r.add_detector_with_settings("toy-ground-truth", |s| {
        let mut p = ToyGroundTruth::default();
        p.configure(s)?;
        Ok(Box::new(p))
    });
    r.add_policy_with_settings("toy-rule", |s| {
        let mut p = ToyRulePolicy::default();
        p.configure(s)?;
        Ok(Box::new(p))
    });
    r.add_algorithm_with_settings("toy-tabular", |s| {
        let mut p = TabularLearner::default();
        p.configure(s)?;
        Ok(Box::new(p))
    });
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_toy_learner_decodes_actions_as_the_perception_does() {
        assert_eq!(
            explorllm_toy::PLACE_THRESHOLD,
            explorllm_perception::PLACE_THRESHOLD
        );
    }
}
