//! The fixed component around an LLM-written policy: converts the host's
//! plain types to the policy SDK's, calls `high_level`, `pick_affordance`
//! or `place_affordance` of the generated crate, and converts back.
//!
//! Nothing here changes per candidate; only `generated/src/*.rs` does.

use explorllm_api as api;
use explorllm_policy_generated::{high_level, pick, place};
use explorllm_policy_sdk as sdk;

/// The policy component: stateless, every call is a pure function of its input.
#[derive(Debug, Default)]
pub struct GeneratedPolicy;

fn point(p: api::Point) -> sdk::Point {
    sdk::Point { x: p.x, y: p.y }
}

/// The SDK's view of the host's policy state.
fn state(s: &api::PolicyState) -> sdk::State {
    let index = |i: Option<u32>| i.map(|i| i as usize).filter(|&i| i < s.objects.len());
    sdk::State {
        task: match s.task {
            api::TaskKind::ShortHorizon => sdk::Task::ShortHorizon,
            api::TaskKind::LongHorizon => sdk::Task::LongHorizon,
        },
        instruction: s.instruction.clone(),
        goal_pick: index(s.goal.pick),
        goal_place: index(s.goal.place),
        objects: s
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| sdk::Object {
                index: i,
                label: o.label.clone(),
                kind: match o.kind {
                    api::ObjectKind::Letter => sdk::Kind::Letter,
                    api::ObjectKind::Bowl => sdk::Kind::Bowl,
                },
                name: o.name.clone(),
                color: o.color.clone(),
                centre: point(o.centre),
                bbox: sdk::BBox {
                    min: point(o.bbox.min),
                    max: point(o.bbox.max),
                },
                present: o.present,
            })
            .collect(),
        holding: index(s.holding),
        last_action: s.last_action.map(|a| sdk::LastAction {
            primitive: primitive(a.primitive),
            object: a.object as usize,
            succeeded: a.succeeded,
        }),
        step: s.step,
    }
}

fn primitive(p: api::Primitive) -> sdk::Primitive {
    match p {
        api::Primitive::Pick => sdk::Primitive::Pick,
        api::Primitive::Place => sdk::Primitive::Place,
    }
}

impl api::ExplorationPolicy for GeneratedPolicy {
    fn info(&self) -> api::PluginInfo {
        api::PluginInfo {
            name: "llm-policy".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "an LLM-written exploration policy built from the policy template".into(),
        }
    }

    fn high_level(
        &mut self,
        s: &api::PolicyState,
    ) -> Result<api::HighLevelAction, api::PluginError> {
        let st = state(s);
        let a = high_level::high_level(&st).map_err(api::PluginError::Guest)?;
        if a.object >= s.objects.len() {
            return Err(api::PluginError::Guest(format!(
                "high_level chose object {} but the scene has {}",
                a.object,
                s.objects.len()
            )));
        }
        Ok(api::HighLevelAction {
            primitive: match a.primitive {
                sdk::Primitive::Pick => api::Primitive::Pick,
                sdk::Primitive::Place => api::Primitive::Place,
            },
            object: a.object as u32,
        })
    }

    fn low_level(
        &mut self,
        s: &api::PolicyState,
        action: api::HighLevelAction,
        crop: &api::RgbdImage,
    ) -> Result<api::AffordanceMap, api::PluginError> {
        crop.validate().map_err(api::PluginError::InvalidInput)?;
        let st = state(s);
        let target = st
            .objects
            .get(action.object as usize)
            .cloned()
            .ok_or_else(|| {
                api::PluginError::InvalidInput(format!("no object {}", action.object))
            })?;
        let c = sdk::Crop {
            width: crop.width as usize,
            height: crop.height as usize,
            rgb: crop.rgb.clone(),
            depth: crop.depth.clone(),
        };
        let map = match action.primitive {
            api::Primitive::Pick => pick::pick_affordance(&st, &target, &c),
            api::Primitive::Place => place::place_affordance(&st, &target, &c),
        };
        if map.width != c.width || map.height != c.height || map.values.len() != c.len() {
            return Err(api::PluginError::Guest(format!(
                "the affordance map is {}x{} with {} values; the crop is {}x{}",
                map.width,
                map.height,
                map.values.len(),
                c.width,
                c.height
            )));
        }
        // Values are passed on as they are: the host validates and repairs
        // (negative, NaN, all-zero) and counts what it had to do.
        Ok(api::AffordanceMap {
            width: crop.width,
            height: crop.height,
            values: map.values,
        })
    }
}

explorllm_sdk::export_exploration_policy!(GeneratedPolicy);
