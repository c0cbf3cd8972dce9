//! The object-centric observation (paper §III): per object slot a
//! 28 × 28 × 4 RGB-D crop centred on its detection, the normalised centre,
//! the in-hand flag, the goal flags and the object index, with a present
//! mask for objects the detector missed; and the exploration policy's view
//! of the same objects.

use explorllm_api::{
    AgentObservation, BBox, CROP_CHANNELS, CROP_SIZE, Detection, Goal, LastAction, NUM_OBJECTS,
    ObjectKind, Point, PolicyObject, PolicyState, RgbdImage, SimObservation, TaskKind,
};

use crate::error::PerceptionError;

/// Height that maps to 1.0 in a crop's depth channel: the workspace height
/// (DESIGN.md §3, z ∈ [0, 0.15] m; `AgentObservation::crops` docs).
pub const DEPTH_SCALE_M: f32 = 0.15;

/// Everything perceived from one frame, slot `i` = object `i` of the task's
/// fixed order (the simulator's `objects` order: letters, then bowls).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Perceived {
    /// What the learner sees.
    pub agent: AgentObservation,
    /// What the exploration policy sees (same slots; `present` false when missed).
    pub objects: Vec<PolicyObject>,
    /// Per slot the raw RGB-D crop (heights in metres), for the low-level
    /// policy; an all-zero crop for a masked slot.
    pub crops: Vec<RgbdImage>,
    /// Per slot the image pixel `(column, row)` of the crop's top-left corner.
    pub crop_origins: Vec<(i64, i64)>,
    /// The goal the observation's flags encode.
    pub goal: Goal,
}

impl Perceived {
    /// The residual (pixels from the detected centre of `slot`) of the point
    /// `(u, v)` of that slot's crop (column, row; fractional values address
    /// sub-pixel points; the centre of crop pixel `(c, r)` is `(c + 0.5, r + 0.5)`).
    /// Clipped to the residual range.
    pub fn crop_point_to_residual(&self, slot: usize, u: f32, v: f32) -> Point {
        let (x0, y0) = self.crop_origins[slot];
        let c = self.objects[slot].centre;
        let r = explorllm_api::RESIDUAL_PX;
        Point {
            x: (x0 as f32 + u - c.x).clamp(-r, r),
            y: (y0 as f32 + v - c.y).clamp(-r, r),
        }
    }
}

/// Top-left pixel of the crop around `centre`: the pixel containing the
/// centre lands on crop pixel `(CROP_SIZE / 2, CROP_SIZE / 2)`.
pub fn crop_origin(centre: Point) -> (i64, i64) {
    let half = (CROP_SIZE / 2) as i64;
    (
        centre.x.floor() as i64 - half,
        centre.y.floor() as i64 - half,
    )
}

/// Cuts a `CROP_SIZE`² crop whose top-left pixel is `(x0, y0)`; pixels
/// outside the frame are padded black at height 0 (as a zero-padded image).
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
        // Copy the row's overlap with the frame in one piece.
        let c0 = (-x0).clamp(0, s as i64) as usize;
        let c1 = (w - x0).clamp(0, s as i64) as usize;
        if c0 >= c1 {
            continue;
        }
        let src = (y * w + x0 + c0 as i64) as usize;
        let dst = r * s + c0;
        let n = c1 - c0;
        rgb[dst * 3..(dst + n) * 3].copy_from_slice(&image.rgb[src * 3..(src + n) * 3]);
        depth[dst..dst + n].copy_from_slice(&image.depth[src..src + n]);
    }
    RgbdImage {
        width: s as u32,
        height: s as u32,
        rgb,
        depth,
    }
}

/// The best detection answering `label` (highest score, finite centre).
fn best_detection<'a>(detections: &'a [Detection], label: &str) -> Option<&'a Detection> {
    detections
        .iter()
        .filter(|d| d.label == label && d.centre.x.is_finite() && d.centre.y.is_finite())
        .max_by(|a, b| a.score.total_cmp(&b.score))
}

/// Builds the learner's and the exploration policy's observations from a
/// frame, its detections and the goal.
///
/// A slot whose object was not detected is masked: `present = 0` and every
/// other field of that slot zero (crop, centre, in-hand, goal, index), as
/// `AgentObservation::present` documents; its [`PolicyObject`] keeps the
/// label but has `present = false`. Slots past the scene's objects are
/// masked the same way.
pub fn build_observation(
    obs: &SimObservation,
    detections: &[Detection],
    goal: Goal,
) -> Result<Perceived, PerceptionError> {
    obs.image.validate().map_err(PerceptionError::BadFrame)?;
    let n = NUM_OBJECTS;
    if obs.objects.len() > n {
        return Err(PerceptionError::TooManyObjects {
            got: obs.objects.len(),
            slots: n,
        });
    }
    let px = CROP_SIZE * CROP_SIZE * CROP_CHANNELS;
    let mut agent = AgentObservation {
        num_objects: n as u32,
        crop_size: CROP_SIZE as u32,
        crops: vec![0.0; n * px],
        centres: vec![0.0; n * 2],
        in_hand: vec![0.0; n],
        goal: vec![0.0; n * 2],
        index: vec![0.0; n],
        present: vec![0.0; n],
    };
    let (w, h) = (obs.image.width as f32, obs.image.height as f32);
    let mut out = Perceived {
        goal,
        ..Default::default()
    };
    for slot in 0..n {
        let truth = obs.objects.get(slot);
        let det = truth.and_then(|t| best_detection(detections, &t.label));
        let (centre, bbox) =
            det.map_or((Point::default(), BBox::default()), |d| (d.centre, d.bbox));
        out.objects.push(PolicyObject {
            label: truth.map(|t| t.label.clone()).unwrap_or_default(),
            kind: truth.map_or(ObjectKind::Letter, |t| t.kind),
            name: truth.map(|t| t.name.clone()).unwrap_or_default(),
            color: truth.map(|t| t.color.clone()).unwrap_or_default(),
            centre,
            bbox,
            present: det.is_some(),
        });
        let origin = crop_origin(centre);
        out.crop_origins.push(origin);
        if det.is_none() {
            out.crops.push(RgbdImage {
                width: CROP_SIZE as u32,
                height: CROP_SIZE as u32,
                rgb: vec![0; CROP_SIZE * CROP_SIZE * 3],
                depth: vec![0.0; CROP_SIZE * CROP_SIZE],
            });
            continue;
        }
        let crop = crop_image(&obs.image, origin.0, origin.1);
        let dst = &mut agent.crops[slot * px..(slot + 1) * px];
        for (p, d) in dst.chunks_exact_mut(CROP_CHANNELS).enumerate() {
            d[0] = crop.rgb[p * 3] as f32 / 255.0;
            d[1] = crop.rgb[p * 3 + 1] as f32 / 255.0;
            d[2] = crop.rgb[p * 3 + 2] as f32 / 255.0;
            d[3] = (crop.depth[p] / DEPTH_SCALE_M).clamp(0.0, 1.0);
        }
        out.crops.push(crop);
        agent.centres[slot * 2] = (centre.x / w).clamp(0.0, 1.0);
        agent.centres[slot * 2 + 1] = (centre.y / h).clamp(0.0, 1.0);
        agent.in_hand[slot] = f32::from(obs.holding == Some(slot as u32));
        agent.goal[slot * 2] = f32::from(goal.pick == Some(slot as u32));
        agent.goal[slot * 2 + 1] = f32::from(goal.place == Some(slot as u32));
        agent.index[slot] = slot as f32 / (n - 1) as f32;
        agent.present[slot] = 1.0;
    }
    out.agent = agent;
    Ok(out)
}

/// The exploration policy's state from a perception of the frame.
pub fn policy_state(
    task: TaskKind,
    obs: &SimObservation,
    perceived: &Perceived,
    last_action: Option<LastAction>,
) -> PolicyState {
    PolicyState {
        task,
        instruction: obs.instruction.clone(),
        goal: perceived.goal,
        objects: perceived.objects.clone(),
        holding: obs.holding,
        last_action,
        step: obs.step,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use explorllm_api::ObjectTruth;

    /// A 40 × 30 frame whose pixel (c, r) has red = c, green = r, height = c / 1000.
    fn frame() -> RgbdImage {
        let (w, h) = (40usize, 30usize);
        let mut rgb = vec![0u8; w * h * 3];
        let mut depth = vec![0.0f32; w * h];
        for r in 0..h {
            for c in 0..w {
                let i = r * w + c;
                rgb[3 * i] = c as u8 + 1;
                rgb[3 * i + 1] = r as u8 + 1;
                rgb[3 * i + 2] = 7;
                depth[i] = c as f32 / 1000.0;
            }
        }
        RgbdImage {
            width: w as u32,
            height: h as u32,
            rgb,
            depth,
        }
    }

    fn truth(label: &str, kind: ObjectKind) -> ObjectTruth {
        ObjectTruth {
            label: label.into(),
            kind,
            name: if kind == ObjectKind::Bowl {
                "bowl".into()
            } else {
                "O".into()
            },
            color: "blue".into(),
            centre: Point::default(),
            bbox: BBox::default(),
            position: [0.0; 3],
            in_hand: false,
        }
    }

    fn det(label: &str, x: f32, y: f32, score: f32) -> Detection {
        Detection {
            label: label.into(),
            bbox: BBox::default(),
            centre: Point { x, y },
            score,
        }
    }

    #[test]
    fn crop_is_centred_and_padded_at_every_border() {
        let img = frame();
        for (cx, cy) in [
            (20.5f32, 15.5f32),
            (0.2, 0.7),
            (39.9, 29.9),
            (0.5, 29.0),
            (39.0, 0.0),
        ] {
            let (x0, y0) = crop_origin(Point { x: cx, y: cy });
            let crop = crop_image(&img, x0, y0);
            // The detected pixel sits at crop pixel (14, 14).
            let mid = 14 * CROP_SIZE + 14;
            assert_eq!(crop.rgb[3 * mid] as f32, cx.floor() + 1.0);
            assert_eq!(crop.rgb[3 * mid + 1] as f32, cy.floor() + 1.0);
            for r in 0..CROP_SIZE {
                for c in 0..CROP_SIZE {
                    let (x, y) = (x0 + c as i64, y0 + r as i64);
                    let p = r * CROP_SIZE + c;
                    let inside = (0..40).contains(&x) && (0..30).contains(&y);
                    if inside {
                        assert_eq!(crop.rgb[3 * p], x as u8 + 1);
                        assert_eq!(crop.rgb[3 * p + 1], y as u8 + 1);
                        assert_eq!(crop.depth[p], x as f32 / 1000.0);
                    } else {
                        assert_eq!(&crop.rgb[3 * p..3 * p + 3], &[0, 0, 0]);
                        assert_eq!(crop.depth[p], 0.0);
                    }
                }
            }
        }
        // Entirely outside: all padding.
        let crop = crop_image(&img, 100, -100);
        assert!(crop.rgb.iter().all(|&v| v == 0));
    }

    #[test]
    fn observation_layout_flags_and_masked_slots() {
        let obs = SimObservation {
            image: frame(),
            objects: vec![
                truth("blue letter O", ObjectKind::Letter),
                truth("green letter R", ObjectKind::Letter),
                truth("blue bowl", ObjectKind::Bowl),
            ],
            holding: Some(1),
            ..Default::default()
        };
        let dets = [
            det("blue letter O", 10.5, 12.5, 0.4),
            det("blue letter O", 30.5, 5.5, 0.9), // the better one wins
            det("blue bowl", 39.5, 29.5, 0.8),
            det("not in the scene", 1.0, 1.0, 1.0),
            det("green letter R", f32::NAN, 3.0, 1.0), // refused: NaN centre
        ];
        let goal = Goal {
            pick: Some(0),
            place: Some(2),
        };
        let p = build_observation(&obs, &dets, goal).unwrap();
        let a = &p.agent;
        assert_eq!(a.present, vec![1.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(a.crops.len(), NUM_OBJECTS * CROP_SIZE * CROP_SIZE * 4);
        assert!(
            (a.centres[0] - 30.5 / 40.0).abs() < 1e-6 && (a.centres[1] - 5.5 / 30.0).abs() < 1e-6
        );
        assert_eq!(&a.goal[..6], &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(a.index[0], 0.0);
        assert_eq!(a.index[2], 0.4);
        // Slot 1 is held but undetected: masked, every field zero.
        assert_eq!(a.in_hand, vec![0.0; 6]);
        let px = CROP_SIZE * CROP_SIZE * 4;
        assert!(a.crops[px..2 * px].iter().all(|&v| v == 0.0));
        assert!(!p.objects[1].present && p.objects[1].label == "green letter R");
        // Layout [object][row][col][channel]: slot 0, crop pixel (14, 14) = image (30, 5).
        let at = |slot: usize, r: usize, c: usize, ch: usize| {
            a.crops[slot * px + (r * CROP_SIZE + c) * 4 + ch]
        };
        assert_eq!(at(0, 14, 14, 0), 31.0 / 255.0);
        assert_eq!(at(0, 14, 14, 1), 6.0 / 255.0);
        assert!((at(0, 14, 14, 3) - 0.030 / DEPTH_SCALE_M).abs() < 1e-6);
        // Slot 2 at the bottom-right corner: the lower-right of its crop is padding.
        assert_eq!(at(2, 27, 27, 0), 0.0);
        assert_eq!(at(2, 14, 14, 0), 40.0 / 255.0);
        // Residuals from crop points.
        let r = p.crop_point_to_residual(0, 14.5, 14.5);
        assert!(r.x.abs() < 1e-5 && r.y.abs() < 1e-5, "{r:?}");
        let ps = policy_state(TaskKind::ShortHorizon, &obs, &p, None);
        assert_eq!(ps.objects.len(), NUM_OBJECTS);
        assert_eq!(ps.holding, Some(1));
    }

    #[test]
    fn no_detections_at_all_is_a_fully_masked_observation() {
        let obs = SimObservation {
            image: frame(),
            ..Default::default()
        };
        let p = build_observation(&obs, &[], Goal::default()).unwrap();
        assert!(p.agent.present.iter().all(|&v| v == 0.0));
        let bad = SimObservation {
            image: RgbdImage {
                width: 3,
                height: 3,
                rgb: vec![],
                depth: vec![],
            },
            ..Default::default()
        };
        assert!(build_observation(&bad, &[], Goal::default()).is_err());
    }
}
