//! The seam between the simulator's frame and the agent: observation
//! building, the object-centric action mapping and its inverse, and the
//! command interpreter, behind one trait so the trainer does not care whose
//! implementation it runs.
//!
//! [`BasicPerception`] is this crate's own implementation of the paper's
//! observation (§III): 28 × 28 × 4 crops around detected centres (zero
//! padded at the borders), normalised centres, in-hand flag, goal flags,
//! object index and a present mask; the 9-D action mapping
//! `[primitive, 6 scores, residual x, y]` ↔ `(k, i, x_r)` with
//! `x = centre(i) + x_r`; and a template parser for the two task
//! instructions.

use explorllm_api::{
    AgentObservation, BBox, CROP_CHANNELS, CROP_SIZE, Detection, Goal, NUM_OBJECTS, ObjectKind,
    PluginError, Point, PolicyObject, Primitive, RESIDUAL_PX, RgbdImage, SimAction, SimObservation,
};

/// Height that maps to 1.0 in a crop's depth channel: the workspace height
/// (DESIGN.md §3, z ∈ [0, 0.15] m).
pub const DEPTH_SCALE_M: f32 = 0.15;

/// Everything perceived from one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Perceived {
    /// What the learner sees.
    pub agent: AgentObservation,
    /// What the exploration policy sees (same slot order).
    pub objects: Vec<PolicyObject>,
    /// Per slot, the RGB-D crop the low-level policy receives (heights in metres).
    pub crops: Vec<RgbdImage>,
    /// Per slot, the image pixel of the crop's top-left corner.
    pub crop_origins: Vec<(i64, i64)>,
    /// The goal the observation's flags encode.
    pub goal: Goal,
}

impl Perceived {
    /// The residual (pixels, relative to the detected centre of `slot`) of
    /// the point `(u, v)` inside that slot's crop (column, row; fractional
    /// values address sub-pixel points).
    pub fn crop_point_to_residual(&self, slot: usize, u: f32, v: f32) -> Point {
        let (x0, y0) = self.crop_origins[slot];
        let c = self.objects[slot].centre;
        Point {
            x: (x0 as f32 + u - c.x).clamp(-RESIDUAL_PX, RESIDUAL_PX),
            y: (y0 as f32 + v - c.y).clamp(-RESIDUAL_PX, RESIDUAL_PX),
        }
    }
}

/// A 9-D action decoded into the object-centric form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodedAction {
    /// Pick or place.
    pub primitive: Primitive,
    /// The object slot acted on.
    pub object: u32,
    /// The residual offset from the object's detected centre, pixels.
    pub residual: Point,
    /// What the simulator executes: `centre(object) + residual`.
    pub sim: SimAction,
}

/// Observation building, action mapping and instruction interpretation.
pub trait Perception: Send {
    /// Applies settings (TOML text); the default accepts none.
    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        if settings.trim().is_empty() {
            Ok(())
        } else {
            Err(PluginError::InvalidInput(format!(
                "this perception takes no settings, but the config gave: {}",
                settings.trim()
            )))
        }
    }

    /// The labels the detector must look for in `obs`, in slot order. The
    /// names of the task's objects are known to the system, as the object
    /// names are given to ViLD in the paper.
    fn labels(&self, obs: &SimObservation) -> Vec<String> {
        obs.objects.iter().map(|o| o.label.clone()).collect()
    }

    /// Interprets an instruction into a goal over the objects in view.
    fn interpret(
        &mut self,
        instruction: &str,
        objects: &[PolicyObject],
    ) -> Result<Goal, PluginError>;

    /// Builds the observation from a frame, its detections and the goal.
    fn perceive(
        &mut self,
        obs: &SimObservation,
        detections: &[Detection],
        goal: Goal,
    ) -> Result<Perceived, PluginError>;

    /// Decodes a 9-D learner action against the current perception.
    fn decode(&self, action: &[f32], perceived: &Perceived) -> Result<DecodedAction, PluginError>;

    /// The inverse mapping: `(k, i, x_r)` → 9-D, so that an exploration
    /// action can be stored in the learner's encoding.
    fn encode(&self, primitive: Primitive, object: u32, residual: Point) -> Vec<f32>;
}

/// The paper's observation and action mapping, native (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct BasicPerception;

/// Threshold on the primitive component above which the action is a place
/// (DESIGN.md §3: "primitive (>0.5 = place)").
pub const PLACE_THRESHOLD: f32 = 0.5;

impl Perception for BasicPerception {
    fn interpret(
        &mut self,
        instruction: &str,
        objects: &[PolicyObject],
    ) -> Result<Goal, PluginError> {
        interpret_template(instruction, objects)
    }

    fn perceive(
        &mut self,
        obs: &SimObservation,
        detections: &[Detection],
        goal: Goal,
    ) -> Result<Perceived, PluginError> {
        obs.image.validate().map_err(PluginError::InvalidInput)?;
        let n = NUM_OBJECTS;
        if obs.objects.len() > n {
            return Err(PluginError::InvalidInput(format!(
                "the scene has {} objects, the observation has {n} slots",
                obs.objects.len()
            )));
        }
        let px = CROP_SIZE * CROP_SIZE * CROP_CHANNELS;
        let mut agent = AgentObservation {
            num_objects: n as u32,
            crop_size: CROP_SIZE as u32,
            crops: vec![0.0; n * px],
            centres: vec![0.0; n * 2],
            in_hand: vec![0.0; n],
            goal: vec![0.0; n * 2],
            index: (0..n).map(|i| i as f32 / (n - 1) as f32).collect(),
            present: vec![0.0; n],
        };
        let mut objects = Vec::with_capacity(n);
        let mut crops = Vec::with_capacity(n);
        let mut origins = Vec::with_capacity(n);
        let (w, h) = (obs.image.width as f32, obs.image.height as f32);
        for slot in 0..n {
            let truth = obs.objects.get(slot);
            let det = truth.and_then(|t| {
                detections
                    .iter()
                    .filter(|d| {
                        d.label == t.label && d.centre.x.is_finite() && d.centre.y.is_finite()
                    })
                    .max_by(|a, b| a.score.total_cmp(&b.score))
            });
            let (centre, bbox, present) = match det {
                Some(d) => (d.centre, d.bbox, true),
                None => (Point::default(), BBox::default(), false),
            };
            objects.push(PolicyObject {
                label: truth.map(|t| t.label.clone()).unwrap_or_default(),
                kind: truth.map(|t| t.kind).unwrap_or(ObjectKind::Letter),
                name: truth.map(|t| t.name.clone()).unwrap_or_default(),
                color: truth.map(|t| t.color.clone()).unwrap_or_default(),
                centre,
                bbox,
                present,
            });
            let x0 = (centre.x - CROP_SIZE as f32 / 2.0).round() as i64;
            let y0 = (centre.y - CROP_SIZE as f32 / 2.0).round() as i64;
            origins.push((x0, y0));
            let crop = crop_image(&obs.image, x0, y0);
            if present {
                let dst = &mut agent.crops[slot * px..(slot + 1) * px];
                for (p, d) in dst.chunks_exact_mut(CROP_CHANNELS).enumerate() {
                    d[0] = crop.rgb[p * 3] as f32 / 255.0;
                    d[1] = crop.rgb[p * 3 + 1] as f32 / 255.0;
                    d[2] = crop.rgb[p * 3 + 2] as f32 / 255.0;
                    d[3] = (crop.depth[p] / DEPTH_SCALE_M).clamp(0.0, 1.0);
                }
                agent.centres[slot * 2] = (centre.x / w).clamp(0.0, 1.0);
                agent.centres[slot * 2 + 1] = (centre.y / h).clamp(0.0, 1.0);
                agent.present[slot] = 1.0;
                agent.goal[slot * 2] = f32::from(goal.pick == Some(slot as u32));
                agent.goal[slot * 2 + 1] = f32::from(goal.place == Some(slot as u32));
            }
            if obs.holding == Some(slot as u32) {
                agent.in_hand[slot] = 1.0;
            }
            crops.push(crop);
        }
        Ok(Perceived {
            agent,
            objects,
            crops,
            crop_origins: origins,
            goal,
        })
    }

    fn decode(&self, action: &[f32], perceived: &Perceived) -> Result<DecodedAction, PluginError> {
        decode_action(action, perceived)
    }

    fn encode(&self, primitive: Primitive, object: u32, residual: Point) -> Vec<f32> {
        encode_action(primitive, object, residual)
    }
}

/// Cuts a `CROP_SIZE`² crop with top-left pixel `(x0, y0)`; pixels outside
/// the image are black at height 0.
pub fn crop_image(image: &RgbdImage, x0: i64, y0: i64) -> RgbdImage {
    let s = CROP_SIZE;
    let mut rgb = vec![0u8; s * s * 3];
    let mut depth = vec![0.0f32; s * s];
    let (w, h) = (image.width as i64, image.height as i64);
    for r in 0..s {
        let y = y0 + r as i64;
        if y < 0 || y >= h {
            continue;
        }
        for c in 0..s {
            let x = x0 + c as i64;
            if x < 0 || x >= w {
                continue;
            }
            let src = (y * w + x) as usize;
            let dst = r * s + c;
            rgb[dst * 3..dst * 3 + 3].copy_from_slice(&image.rgb[src * 3..src * 3 + 3]);
            depth[dst] = image.depth[src];
        }
    }
    RgbdImage {
        width: s as u32,
        height: s as u32,
        rgb,
        depth,
    }
}

/// The 9-D → `(k, i, x_r)` mapping: primitive above [`PLACE_THRESHOLD`] is
/// a place; the object is the arg-max score among present slots; the
/// residual is the last two components (clipped to [-1, 1]) times
/// [`RESIDUAL_PX`].
pub fn decode_action(action: &[f32], perceived: &Perceived) -> Result<DecodedAction, PluginError> {
    if action.len() != explorllm_api::ACTION_DIM {
        return Err(PluginError::InvalidInput(format!(
            "an action has {} components, not {}",
            explorllm_api::ACTION_DIM,
            action.len()
        )));
    }
    if let Some(bad) = action.iter().find(|v| !v.is_finite()) {
        return Err(PluginError::InvalidInput(format!(
            "the action contains {bad}: {action:?}"
        )));
    }
    let primitive = if action[0] > PLACE_THRESHOLD {
        Primitive::Place
    } else {
        Primitive::Pick
    };
    let present: Vec<usize> = (0..perceived.objects.len())
        .filter(|&i| perceived.objects[i].present)
        .collect();
    let object = present
        .iter()
        .copied()
        .max_by(|&a, &b| action[1 + a].total_cmp(&action[1 + b]).then(b.cmp(&a)))
        .ok_or_else(|| {
            PluginError::InvalidInput("no object was detected, so no action can be mapped".into())
        })?;
    let residual = Point {
        x: action[7].clamp(-1.0, 1.0) * RESIDUAL_PX,
        y: action[8].clamp(-1.0, 1.0) * RESIDUAL_PX,
    };
    let c = perceived.objects[object].centre;
    Ok(DecodedAction {
        primitive,
        object: object as u32,
        residual,
        sim: SimAction {
            primitive,
            position: Point {
                x: c.x + residual.x,
                y: c.y + residual.y,
            },
        },
    })
}

/// The inverse of [`decode_action`]: primitive ±1, score +1 on the chosen
/// slot and −1 elsewhere, residual divided by [`RESIDUAL_PX`].
pub fn encode_action(primitive: Primitive, object: u32, residual: Point) -> Vec<f32> {
    let mut a = vec![-1.0f32; explorllm_api::ACTION_DIM];
    a[0] = match primitive {
        Primitive::Place => 1.0,
        Primitive::Pick => -1.0,
    };
    if (object as usize) < NUM_OBJECTS {
        a[1 + object as usize] = 1.0;
    }
    a[7] = (residual.x / RESIDUAL_PX).clamp(-1.0, 1.0);
    a[8] = (residual.y / RESIDUAL_PX).clamp(-1.0, 1.0);
    a
}

/// Parses the two task templates and close paraphrases: a letter named as
/// a single capital (or `letter X`) and a `{colour} bowl`, or "all letters".
pub fn interpret_template(
    instruction: &str,
    objects: &[PolicyObject],
) -> Result<Goal, PluginError> {
    let lower = instruction.to_lowercase();
    if lower.contains("all letters")
        || lower.contains("all the letters")
        || lower.contains("every letter")
    {
        return Ok(Goal::default());
    }
    let words: Vec<String> = instruction
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect();
    let pick = objects
        .iter()
        .position(|o| o.kind == ObjectKind::Letter && words.iter().any(|w| w == &o.name));
    let place = objects.iter().position(|o| {
        o.kind == ObjectKind::Bowl
            && words.windows(2).any(|p| {
                p[0].to_lowercase() == o.color.to_lowercase()
                    && p[1].to_lowercase().starts_with("bowl")
            })
    });
    match (pick, place) {
        (Some(p), Some(q)) => Ok(Goal {
            pick: Some(p as u32),
            place: Some(q as u32),
        }),
        _ => Err(PluginError::InvalidInput(format!(
            "cannot find {} of the instruction `{instruction}` in the scene; the scene has: {}",
            if pick.is_none() {
                "the letter"
            } else {
                "the bowl"
            },
            objects
                .iter()
                .map(|o| o.label.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn perceived_with_centres() -> Perceived {
        let objects = (0..NUM_OBJECTS)
            .map(|i| PolicyObject {
                label: format!("o{i}"),
                kind: if i < 3 {
                    ObjectKind::Letter
                } else {
                    ObjectKind::Bowl
                },
                name: ["O", "R", "V", "bowl", "bowl", "bowl"][i].into(),
                color: ["blue", "green", "yellow", "blue", "green", "yellow"][i].into(),
                centre: Point {
                    x: 20.0 + 30.0 * i as f32,
                    y: 50.0,
                },
                bbox: BBox::default(),
                present: i != 4,
            })
            .collect();
        Perceived {
            objects,
            crop_origins: vec![(0, 0); NUM_OBJECTS],
            ..Default::default()
        }
    }

    #[test]
    fn encode_then_decode_is_the_identity_on_present_slots() {
        let p = perceived_with_centres();
        let mut rng = 1u64;
        for _ in 0..500 {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let k = if rng >> 63 == 1 {
                Primitive::Place
            } else {
                Primitive::Pick
            };
            let i = [0u32, 1, 2, 3, 5][(rng >> 20) as usize % 5];
            let r = Point {
                x: ((rng >> 8) % 2801) as f32 / 100.0 - 14.0,
                y: ((rng >> 30) % 2801) as f32 / 100.0 - 14.0,
            };
            let d = decode_action(&encode_action(k, i, r), &p).unwrap();
            assert_eq!((d.primitive, d.object), (k, i));
            assert!((d.residual.x - r.x).abs() < 1e-4 && (d.residual.y - r.y).abs() < 1e-4);
            let c = p.objects[i as usize].centre;
            assert!((d.sim.position.x - c.x - r.x).abs() < 1e-3);
        }
    }

    #[test]
    fn decode_skips_masked_slots_and_refuses_nan() {
        let p = perceived_with_centres();
        let mut a = encode_action(Primitive::Pick, 4, Point::default());
        a[1 + 2] = 0.5;
        assert_eq!(decode_action(&a, &p).unwrap().object, 2);
        a[3] = f32::NAN;
        assert!(decode_action(&a, &p).is_err());
        assert!(decode_action(&[0.0; 3], &p).is_err());
    }

    #[test]
    fn interpreter_reads_both_templates_and_refuses_absent_objects() {
        let p = perceived_with_centres();
        let g =
            interpret_template("Pick the R and place it in the yellow bowl", &p.objects).unwrap();
        assert_eq!(
            g,
            Goal {
                pick: Some(1),
                place: Some(5)
            }
        );
        let g = interpret_template("put the letter V into the blue bowl.", &p.objects).unwrap();
        assert_eq!(
            g,
            Goal {
                pick: Some(2),
                place: Some(3)
            }
        );
        let g = interpret_template(
            "Put all letters in the bowl of the corresponding color",
            &p.objects,
        )
        .unwrap();
        assert_eq!(g, Goal::default());
        let e =
            interpret_template("Pick the T and place it in the blue bowl", &p.objects).unwrap_err();
        assert!(e.to_string().contains("o0"), "{e}");
    }

    #[test]
    fn crops_pad_outside_the_image() {
        let img = RgbdImage {
            width: 4,
            height: 4,
            rgb: vec![200; 48],
            depth: vec![0.05; 16],
        };
        let c = crop_image(&img, -26, -26);
        // only the bottom-right 2x2 of the crop overlaps the image
        assert_eq!(c.depth.iter().filter(|&&d| d > 0.0).count(), 4);
        assert_eq!(c.depth[CROP_SIZE * CROP_SIZE - 1], 0.05);
        assert_eq!(c.rgb[0], 0);
    }
}
