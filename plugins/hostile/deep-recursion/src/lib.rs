//! Hostile fixture: recurses without end in high-level (stopped by the stack limit).
//!
//! An `exploration-policy` the sandbox must stop; the host's tests and
//! `explorllm plugins check` expect it to. Do not use it for anything else.

use explorllm_sdk::api::{
    AffordanceMap, ExplorationPolicy, HighLevelAction, PluginError, PluginInfo, PolicyState,
    Primitive, RgbdImage,
};

/// Recursion the optimiser cannot turn into a loop: work after the call, a frame that matters.
#[inline(never)]
#[allow(unconditional_recursion)]
fn descend(n: u64) -> u64 {
    let frame = std::hint::black_box([n; 16]);
    let below = descend(std::hint::black_box(n + 1));
    below.wrapping_add(frame[(n % 16) as usize])
}

/// The fixture's policy.
#[derive(Default)]
pub struct Hostile;

impl ExplorationPolicy for Hostile {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "hostile-deep-recursion".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "recurses without end in high-level (stopped by the stack limit).".into(),
        }
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let _ = state;
        let depth = descend(std::hint::black_box(1));
        Ok(HighLevelAction {
            primitive: Primitive::Pick,
            object: depth as u32,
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
