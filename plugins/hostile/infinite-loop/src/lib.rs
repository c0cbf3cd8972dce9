//! Hostile fixture: spins forever in high-level (stopped by fuel, or by the deadline when fuel is plentiful).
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
            name: "hostile-infinite-loop".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "spins forever in high-level (stopped by fuel, or by the deadline when fuel is plentiful).".into(),
        }
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let _ = state;
        let mut x: u64 = 1;
        loop {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
            if x == 0 {
                break;
            }
        }
        Ok(HighLevelAction {
            primitive: Primitive::Pick,
            object: x as u32,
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
