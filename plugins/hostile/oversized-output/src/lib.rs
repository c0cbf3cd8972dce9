//! Hostile fixture: returns a 16 MiB affordance map from low-level (stopped by the output cap).
//!
//! An `exploration-policy` the sandbox must stop; the host's tests and
//! `explorllm plugins check` expect it to. Do not use it for anything else.

use explorllm_sdk::api::{
    AffordanceMap, ExplorationPolicy, HighLevelAction, PluginError, PluginInfo, PolicyState,
    Primitive, RgbdImage,
};

/// The fixture's policy.
#[derive(Default)]
pub struct Hostile;

impl ExplorationPolicy for Hostile {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "hostile-oversized-output".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description:
                "returns a 16 MiB affordance map from low-level (stopped by the output cap).".into(),
        }
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let _ = state;
        Ok(HighLevelAction {
            primitive: Primitive::Pick,
            object: 0,
        })
    }

    fn low_level(
        &mut self,
        state: &PolicyState,
        action: HighLevelAction,
        crop: &RgbdImage,
    ) -> Result<AffordanceMap, PluginError> {
        let _ = (state, action, crop);
        let side = 2048u32;
        Ok(AffordanceMap {
            width: side,
            height: side,
            values: vec![1.0; (side * side) as usize],
        })
    }
}

explorllm_sdk::export_exploration_policy!(Hostile);
