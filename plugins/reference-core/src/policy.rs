//! `ScriptedPolicy`: the hand-written exploration policy, as an LLM would write it.
//!
//! High level: holding nothing, pick the goal letter (short task) or the
//! first letter not yet in its colour's bowl (long task); holding a letter,
//! place it in the goal bowl or the bowl of its colour. Low level: for a
//! pick, favour material (pixels above the table) near the crop's centre;
//! for a place, a bump at the centre of the crop.

use explorllm_api::{
    AffordanceMap, ExplorationPolicy, HighLevelAction, ObjectKind, PluginError, PluginInfo,
    PolicyState, Primitive, RgbdImage, TaskKind,
};

/// Pixels higher than this above the table are material a suction cup can hold, metres.
const MATERIAL_HEIGHT_M: f32 = 0.005;

/// The scripted policy. It keeps no state.
#[derive(Debug, Clone, Copy, Default)]
pub struct ScriptedPolicy;

fn inside(state: &PolicyState, letter: usize, bowl: usize) -> bool {
    let c = state.objects[letter].centre;
    let b = state.objects[bowl].bbox;
    c.x >= b.min.x && c.x < b.max.x && c.y >= b.min.y && c.y < b.max.y
}

fn bowl_of(state: &PolicyState, letter: usize) -> Option<usize> {
    let colour = &state.objects[letter].color;
    state
        .objects
        .iter()
        .position(|o| o.kind == ObjectKind::Bowl && o.present && &o.color == colour)
}

impl ExplorationPolicy for ScriptedPolicy {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "scripted-policy".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "pick the goal letter, place it in the goal bowl".into(),
        }
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let n = state.objects.len() as u32;
        let valid = |i: Option<u32>| i.filter(|&i| i < n);
        let letters = || {
            (0..state.objects.len()).filter(|&i| {
                state.objects[i].kind == ObjectKind::Letter && state.objects[i].present
            })
        };
        if let Some(h) = valid(state.holding) {
            let target = match state.task {
                TaskKind::ShortHorizon => valid(state.goal.place).map(|b| b as usize),
                TaskKind::LongHorizon => bowl_of(state, h as usize),
            }
            .or_else(|| {
                state
                    .objects
                    .iter()
                    .position(|o| o.kind == ObjectKind::Bowl)
            });
            return match target {
                Some(b) => Ok(HighLevelAction {
                    primitive: Primitive::Place,
                    object: b as u32,
                }),
                None => Err(PluginError::Guest(
                    "no bowl in the scene to place into".into(),
                )),
            };
        }
        let target = match state.task {
            TaskKind::ShortHorizon => valid(state.goal.pick).map(|p| p as usize),
            TaskKind::LongHorizon => {
                letters().find(|&l| bowl_of(state, l).is_none_or(|b| !inside(state, l, b)))
            }
        }
        .or_else(|| letters().next());
        match target {
            Some(l) => Ok(HighLevelAction {
                primitive: Primitive::Pick,
                object: l as u32,
            }),
            None => Err(PluginError::Guest("no letter in the scene to pick".into())),
        }
    }

    fn low_level(
        &mut self,
        _state: &PolicyState,
        action: HighLevelAction,
        crop: &RgbdImage,
    ) -> Result<AffordanceMap, PluginError> {
        crop.validate().map_err(PluginError::InvalidInput)?;
        let (w, h) = (crop.width as usize, crop.height as usize);
        let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
        let scale = (w.max(h) as f32 / 4.0).max(1.0);
        let mut values = Vec::with_capacity(w * h);
        for r in 0..h {
            for c in 0..w {
                let d2 = ((c as f32 + 0.5 - cx).powi(2) + (r as f32 + 0.5 - cy).powi(2))
                    / (scale * scale);
                let near = 1.0 / (1.0 + d2);
                let v = match action.primitive {
                    Primitive::Pick => {
                        if crop.depth[r * w + c] > MATERIAL_HEIGHT_M {
                            near
                        } else {
                            0.0
                        }
                    }
                    Primitive::Place => near,
                };
                values.push(v);
            }
        }
        if values.iter().all(|&v| v == 0.0) {
            values.fill(1.0);
        }
        Ok(AffordanceMap {
            width: crop.width,
            height: crop.height,
            values,
        })
    }
}
