//! Hostile fixture: returns NaN and infinite values in its affordance map (refused as invalid values).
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
            name: "hostile-nan-affordance".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description:
                "returns NaN and infinite values in its affordance map (refused as invalid values)."
                    .into(),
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
        let _ = (state, action);
        let mut values = vec![1.0; crop.len()];
        if values.len() >= 2 {
            values[0] = f32::NAN;
            values[1] = f32::INFINITY;
        }
        Ok(AffordanceMap {
            width: crop.width,
            height: crop.height,
            values,
        })
    }
}

explorllm_sdk::export_exploration_policy!(Hostile);
