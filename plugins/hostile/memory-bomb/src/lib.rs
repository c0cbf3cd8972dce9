//! Hostile fixture: allocates and touches memory without end in high-level (stopped by the memory cap).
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
            name: "hostile-memory-bomb".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "allocates and touches memory without end in high-level (stopped by the memory cap).".into(),
        }
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let _ = state;
        let mut hoard: Vec<Vec<u8>> = Vec::new();
        loop {
            hoard.push(vec![std::hint::black_box(7u8); 1 << 20]);
            if std::hint::black_box(hoard.len()) == usize::MAX {
                break;
            }
        }
        Ok(HighLevelAction {
            primitive: Primitive::Pick,
            object: hoard.len() as u32,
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
