//! Hostile fixture: panics in high-level (stopped as a trap, with its message).
//!
//! An `exploration-policy` the sandbox must stop; the host's tests and
//! `explorllm plugins check` expect it to. Do not use it for anything else.

use explorllm_sdk::api::{
    AffordanceMap, ExplorationPolicy, HighLevelAction, PluginError, PluginInfo, PolicyState,
    RgbdImage,
};

/// The fixture's policy.
#[derive(Default)]
pub struct Hostile;

impl ExplorationPolicy for Hostile {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "hostile-panic".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "panics in high-level (stopped as a trap, with its message).".into(),
        }
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let _ = state;
        panic!("hostile fixture panics on purpose in high-level")
    }

    fn low_level(
        &mut self,
        state: &PolicyState,
        action: HighLevelAction,
        crop: &RgbdImage,
    ) -> Result<AffordanceMap, PluginError> {
        let _ = (state, action);
        Ok(AffordanceMap {
            width: crop.width,
            height: crop.height,
            values: vec![1.0; crop.len()],
        })
    }
}

explorllm_sdk::export_exploration_policy!(Hostile);
