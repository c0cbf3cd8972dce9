//! The object-centric observation (paper §III): per object slot a
//! 28 × 28 × 4 RGB-D crop centred on its detection, the normalised centre,
//! the in-hand flag, the goal flags and the object index, with a present
//! mask for objects the detector missed; and the exploration policy's view
//! of the same objects.

use explorllm_api::{
    AgentObservation, BBox, CROP_CHANNELS, CROP_SIZE, Detection, Goal, LastAction, NUM_OBJECTS,
    ObjectKind, Point, PolicyObject, PolicyState, RgbdImage, SimObservation, TaskKind,
};

use serde::Deserialize;

use crate::error::PerceptionError;

/// Largest accepted [`ObservationSettings::crop_scale`]: at 4 a crop covers
/// 112 × 112 image pixels, half the 224-pixel frame.
pub const MAX_CROP_SCALE: u32 = 4;

/// How the learner's observation is built: the `[perception.settings]`
/// table of an experiment config.
///
/// The exploration policy's crops are not affected: they stay
/// [`CROP_SIZE`]² image pixels, as the WIT contract's `affordance-map`
/// documents, and residuals stay in image pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObservationSettings {
    /// `crop_scale`: image pixels per crop pixel along each axis (default 1).
    /// With `s` the learner's [`CROP_SIZE`]² crop covers `CROP_SIZE · s`
    /// image pixels around the detection, each crop pixel the mean of an
    /// `s × s` block. The authors' research code halves the 224 × 224 frame
    /// before it cuts its 28 × 28 crops, which is `crop_scale = 2`: a crop then
    /// shows a whole 10 cm letter (about 37 px) instead of its middle.
    pub crop_scale: u32,
    /// `miss_memory`: the observation carries the miss memory
    /// ([`AgentObservation::missed`], `NUM_OBJECTS × 3` values) instead of
    /// leaving it empty (default false: the paper's observation). One frame
    /// does not say which pick missed, so [`build_observation_with`] writes
    /// zeros and the host's environment, which sees the actions and whether
    /// they attached, fills them in. Not the paper's observation; a learner
    /// must be built for it (`[algorithm.settings] miss_memory = true` for
    /// the built-in SAC).
    pub miss_memory: bool,
}

impl Default for ObservationSettings {
    fn default() -> Self {
        ObservationSettings {
            crop_scale: 1,
            miss_memory: false,
        }
    }
}

impl ObservationSettings {
    /// Parses and checks a settings table (TOML text; empty = defaults).
    pub fn from_toml(text: &str) -> Result<Self, PerceptionError> {
        let s: ObservationSettings = toml::from_str(text)
            .map_err(|e| PerceptionError::BadSetting(format!("perception: {}", e.message())))?;
        if !(1..=MAX_CROP_SCALE).contains(&s.crop_scale) {
            return Err(PerceptionError::BadSetting(format!(
                "perception: crop_scale = {} is outside 1..={MAX_CROP_SCALE}; \
                 use 1 for crops of image pixels or 2 for the research code's half-resolution crops",
                s.crop_scale
            )));
        }
        Ok(s)
    }
}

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
    origin_around(centre, (CROP_SIZE / 2) as i64)
}

/// `centre`'s pixel less `half` in each axis. Saturating: a detector may
/// report any finite centre (the cast saturates too), and a crop far
/// outside the frame is all padding wherever it lies.
fn origin_around(centre: Point, half: i64) -> (i64, i64) {
    (
        (centre.x.floor() as i64).saturating_sub(half),
        (centre.y.floor() as i64).saturating_sub(half),
    )
}

/// Cuts a `CROP_SIZE`² crop whose top-left pixel is `(x0, y0)`; pixels
/// outside the frame are padded black at height 0 (as a zero-padded image).
pub fn crop_image(image: &RgbdImage, x0: i64, y0: i64) -> RgbdImage {
    cut(image, x0, y0, CROP_SIZE)
}

/// [`crop_image`] with side `s`.
fn cut(image: &RgbdImage, x0: i64, y0: i64, s: usize) -> RgbdImage {
    let mut rgb = vec![0u8; s * s * 3];
    let mut depth = vec![0.0f32; s * s];
    let (w, h) = (image.width as i64, image.height as i64);
    // An origin beyond these bounds overlaps the frame no more than the
    // bound itself does; clamped, no sum below can overflow.
    let x0 = x0.clamp(-(s as i64), w);
    let y0 = y0.clamp(-(s as i64), h);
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

/// Writes the learner's crop of the `scale · CROP_SIZE` image pixels
/// centred like [`crop_origin`] around `centre` into `dst`
/// ([row][col][channel], RGB in [0, 1], height / [`DEPTH_SCALE_M`]), each
/// crop pixel the mean of a `scale × scale` block (padding counts as black
/// at height 0). At scale 1 it is `crop` itself, which is passed in so that
/// it is cut only once.
fn write_agent_crop(
    image: &RgbdImage,
    centre: Point,
    crop: &RgbdImage,
    scale: usize,
    dst: &mut [f32],
) {
    let n = CROP_SIZE;
    let big;
    let src = if scale == 1 {
        crop
    } else {
        let (x0, y0) = origin_around(centre, (n * scale / 2) as i64);
        big = cut(image, x0, y0, n * scale);
        &big
    };
    let side = n * scale;
    let inv = 1.0 / (scale * scale) as f32;
    for r in 0..n {
        for c in 0..n {
            let mut acc = [0.0f32; 4];
            for j in 0..scale {
                let row = (r * scale + j) * side + c * scale;
                for i in 0..scale {
                    let p = row + i;
                    acc[0] += src.rgb[p * 3] as f32;
                    acc[1] += src.rgb[p * 3 + 1] as f32;
                    acc[2] += src.rgb[p * 3 + 2] as f32;
                    acc[3] += src.depth[p];
                }
            }
            let d = &mut dst[(r * n + c) * CROP_CHANNELS..(r * n + c + 1) * CROP_CHANNELS];
            d[0] = acc[0] * inv / 255.0;
            d[1] = acc[1] * inv / 255.0;
            d[2] = acc[2] * inv / 255.0;
            d[3] = (acc[3] * inv / DEPTH_SCALE_M).clamp(0.0, 1.0);
        }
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
    build_observation_with(obs, detections, goal, &ObservationSettings::default())
}

/// [`build_observation`] with the learner's crops cut as `settings` say.
pub fn build_observation_with(
    obs: &SimObservation,
    detections: &[Detection],
    goal: Goal,
    settings: &ObservationSettings,
) -> Result<Perceived, PerceptionError> {
    let scale = settings.crop_scale.clamp(1, MAX_CROP_SCALE) as usize;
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
        missed: if settings.miss_memory {
            vec![0.0; n * 3]
        } else {
            Vec::new()
        },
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
        write_agent_crop(&obs.image, centre, &crop, scale, dst);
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

    /// Regression (found by the integration tests' fuzzing of guest
    /// outputs): a detector's centre far outside the frame made the crop's
    /// row arithmetic overflow and the host panic. Any finite centre now
    /// gives an all-padding crop, at scale 1 and 2.
    #[test]
    fn centres_far_outside_the_frame_give_padding_not_a_panic() {
        let img = frame();
        for (cx, cy) in [
            (1e30f32, 1e30f32),
            (-1e30, -1e30),
            (f32::MAX, f32::MIN),
            (9.3e18, -9.3e18),
            (20.0, 1e30),
        ] {
            let centre = Point { x: cx, y: cy };
            let (x0, y0) = crop_origin(centre);
            let crop = crop_image(&img, x0, y0);
            assert!(crop.rgb.iter().all(|&v| v == 0), "{cx}, {cy}");
            assert!(crop.depth.iter().all(|&v| v == 0.0));
            let mut dst = vec![1.0f32; CROP_SIZE * CROP_SIZE * 4];
            write_agent_crop(&img, centre, &crop, 2, &mut dst);
            assert!(dst.iter().all(|&v| v == 0.0), "{cx}, {cy}");
        }
        for (x0, y0) in [
            (i64::MAX, i64::MAX),
            (i64::MIN, i64::MIN),
            (i64::MAX - 3, 0),
        ] {
            assert!(crop_image(&img, x0, y0).rgb.iter().all(|&v| v == 0));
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
    fn a_crop_scale_averages_blocks_and_leaves_the_policy_crop_alone() {
        let obs = SimObservation {
            image: frame(),
            objects: vec![truth("blue letter O", ObjectKind::Letter)],
            ..Default::default()
        };
        let dets = [det("blue letter O", 20.5, 15.5, 1.0)];
        let one = build_observation(&obs, &dets, Goal::default()).unwrap();
        let settings = ObservationSettings::from_toml("crop_scale = 2").unwrap();
        let two = build_observation_with(&obs, &dets, Goal::default(), &settings).unwrap();
        // The policy's crop, its origin and the residual mapping do not change.
        assert_eq!(one.crops, two.crops);
        assert_eq!(one.crop_origins, two.crop_origins);
        assert_eq!(one.objects, two.objects);
        let px = CROP_SIZE * CROP_SIZE * 4;
        let at = |r: usize, c: usize, ch: usize| two.agent.crops[(r * CROP_SIZE + c) * 4 + ch];
        // Crop pixel (c, r) covers image columns 20 - 28 + 2c .. +1, rows 15 - 28 + 2r .. +1;
        // red = column + 1, so inside the frame its mean is 20 - 28 + 2c + 1.5.
        for (r, c) in [(14usize, 14usize), (10, 20), (20, 5)] {
            let (x, y) = (20 - 28 + 2 * c as i64, 15 - 28 + 2 * r as i64);
            assert!((0..39).contains(&x) && (0..29).contains(&y));
            assert!(
                (at(r, c, 0) - (x as f32 + 1.5) / 255.0).abs() < 1e-6,
                "{r} {c}"
            );
            assert!((at(r, c, 1) - (y as f32 + 1.5) / 255.0).abs() < 1e-6);
            let h = (x as f32 + 0.5) / 1000.0 / DEPTH_SCALE_M;
            assert!((at(r, c, 3) - h).abs() < 1e-6);
        }
        // Wider than the frame: the corner crop pixel is all padding, and a
        // block half outside is averaged with black.
        assert_eq!(at(0, 0, 0), 0.0);
        assert_eq!(at(14, 24, 0), 0.0); // columns 40, 41: outside the 40-pixel frame
        assert!((at(14, 23, 0) - 39.5 / 255.0).abs() < 1e-6); // columns 38, 39
        // Rows -1 and 0 (crop row 6): one padded, one of green 1.
        assert!((at(6, 14, 1) - 0.5 / 255.0).abs() < 1e-6);
        assert!(two.agent.crops.len() == NUM_OBJECTS * px && one.agent.crops != two.agent.crops);
        // Bad settings are refused with what to do.
        for bad in ["crop_scale = 0", "crop_scale = 9", "scale = 2"] {
            assert!(ObservationSettings::from_toml(bad).is_err(), "{bad}");
        }
        assert_eq!(
            ObservationSettings::from_toml("").unwrap(),
            ObservationSettings::default()
        );
    }

    /// The miss memory is off by default (an empty field: the paper's
    /// observation) and, on, a zeroed slot of three values per object that
    /// the environment fills; nothing else changes.
    #[test]
    fn the_miss_memory_setting_adds_zeroed_slots_and_nothing_else() {
        let obs = SimObservation {
            image: frame(),
            objects: vec![truth("blue letter O", ObjectKind::Letter)],
            ..Default::default()
        };
        let dets = [det("blue letter O", 20.5, 15.5, 1.0)];
        let off = build_observation(&obs, &dets, Goal::default()).unwrap();
        assert!(off.agent.missed.is_empty());
        let settings = ObservationSettings::from_toml("miss_memory = true").unwrap();
        assert!(settings.miss_memory && settings.crop_scale == 1);
        let on = build_observation_with(&obs, &dets, Goal::default(), &settings).unwrap();
        assert_eq!(on.agent.missed, vec![0.0; NUM_OBJECTS * 3]);
        let mut same = on.clone();
        same.agent.missed.clear();
        assert_eq!(same, off);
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
