//! Hostile fixture: reads a file in high-level, so the component imports wasi:filesystem (refused before instantiation).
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
            name: "hostile-capability".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "reads a file in high-level, so the component imports wasi:filesystem (refused before instantiation).".into(),
        }
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let text = std::fs::read_to_string("/etc/passwd")
            .map_err(|e| PluginError::Guest(e.to_string()))?;
        Ok(HighLevelAction {
            primitive: Primitive::Pick,
            object: (text.len() % state.objects.len().max(1)) as u32,
        })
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
