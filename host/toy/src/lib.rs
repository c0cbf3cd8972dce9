//! A small, fast, fully working family of plugins: a 2-D kinematic
//! tabletop with the paper's two tasks, a ground-truth detector with
//! Gaussian centre noise, a rule-based exploration policy in the style of
//! the LLM's code, and a tabular Q-learner over the same 9-D action space.
//!
//! They exist so that the method (Algorithm 1, the training loop,
//! evaluation, sweeps) can be exercised end to end in seconds, in tests and
//! when debugging a policy. They implement the same traits as the rapier3d
//! simulator and SAC and follow the same contract (DESIGN.md §3): 224 × 224
//! top-down RGB-D at 2.679 mm/px, 3 letters + 3 bowls, the O is a ring that
//! cannot be picked at its centre, the shaped reward of the research code,
//! low- and high-level error classification.
//!
//! The host registers them as `builtin:toy-tabletop` (sim),
//! `builtin:toy-ground-truth` (detector), `builtin:toy-rule` (exploration
//! policy) and `builtin:toy-tabular` (algorithm). The plugins workspace
//! compiles the simulator, the policy and the learner into components
//! (`plugins/sim-kinematic`, `plugins/policy-rule`, `plugins/algorithm-tabular`),
//! which is what makes a native-versus-Wasm comparison of one plugin fair:
//! same code, same seeds, same numbers; only the call boundary differs. (The
//! ground-truth detector has no component: a detector component is handed
//! the pixels only, by design of the WIT world.)
//! Nothing here reads a clock, a file or OS randomness.

use explorllm_api::{
    ACTION_DIM, AffordanceMap, AgentObservation, Algorithm, BBox, CROP_SIZE, Detection, Detector,
    ExplorationPolicy, Goal, HighLevelAction, InitMode, Metric, NUM_OBJECTS, ObjectKind,
    ObjectTruth, PluginError, PluginInfo, Point, PolicyState, Primitive, RESIDUAL_PX, RgbdImage,
    SimAction, SimBackend, SimObservation, Split, StepError, StepInfo, StepResult, TaskConfig,
    TaskKind, Transition,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

mod saved_rng;
pub use saved_rng::SavedRng;

/// Image side in pixels (DESIGN.md §3: 224 × 224).
pub const IMAGE_PX: usize = 224;
/// Metres per pixel (DESIGN.md §3: 0.6 m / 224 px = 2.679 mm).
pub const M_PER_PX: f32 = 0.6 / IMAGE_PX as f32;
/// Half side of a letter's square footprint, pixels (≈ 5 cm letters, which
/// fit a 28-px crop).
pub const LETTER_HALF_PX: i32 = 9;
/// Half side of the O's hole, pixels: the suction cup centred on it finds no material.
pub const O_HOLE_HALF_PX: i32 = 4;
/// Outer radius of a bowl, pixels (≈ 11.5 cm bowls, DESIGN.md §3).
pub const BOWL_RADIUS_PX: f32 = 21.5;
/// Width of a bowl's rim, pixels.
pub const BOWL_RIM_PX: f32 = 4.0;
/// SH success radius: 5 cm in the xy plane (DESIGN.md §3).
pub const SH_SUCCESS_PX: f32 = 0.05 / M_PER_PX;
/// LH success radius: 7 cm (DESIGN.md §3).
pub const LH_SUCCESS_PX: f32 = 0.07 / M_PER_PX;
/// Heights, metres: letter thickness, bowl floor, bowl rim.
const LETTER_H: f32 = 0.02;
const BOWL_FLOOR_H: f32 = 0.01;
const BOWL_RIM_H: f32 = 0.05;
/// Suction window: 3 × 3 pixels, of which 7 (≈ 75 %, as the research code's
/// 6 × 6 window test) must rest on material.
const SUCTION_MIN: usize = 7;

const SEEN_COLORS: [(&str, [u8; 3]); 3] = [
    ("yellow", [230, 200, 20]),
    ("green", [30, 170, 60]),
    ("blue", [30, 90, 230]),
];
const UNSEEN_COLORS: [(&str, [u8; 3]); 3] = [
    ("cyan", [20, 210, 210]),
    ("orange", [240, 130, 20]),
    ("pink", [240, 110, 180]),
];
const SEEN_LETTERS: [&str; 3] = ["O", "R", "V"];
const UNSEEN_LETTERS: [&str; 3] = ["T", "G", "E"];
const TABLE_RGB: [u8; 3] = [110, 105, 100];
/// The first action component above which the primitive is a place (the
/// host's `explorllm_perception::PLACE_THRESHOLD`; a host test checks they agree).
pub const PLACE_THRESHOLD: f32 = 0.0;

fn parse_settings<T: for<'de> Deserialize<'de> + Default>(
    name: &str,
    settings: &str,
) -> Result<T, PluginError> {
    if settings.trim().is_empty() {
        return Ok(T::default());
    }
    // The message only: the parser's display draws the offending line
    // under it, which does not fit the one-line errors of a config check.
    toml::from_str(settings)
        .map_err(|e| PluginError::InvalidInput(format!("{name} settings: {}", e.message())))
}

#[derive(Debug, Clone)]
struct Obj {
    kind: ObjectKind,
    name: String,
    color: String,
    rgb: [u8; 3],
    pos: Point,
}

impl Obj {
    fn label(&self) -> String {
        match self.kind {
            ObjectKind::Letter => format!("{} letter {}", self.color, self.name),
            ObjectKind::Bowl => format!("{} bowl", self.color),
        }
    }

    /// True when pixel offset (dx, dy) from the centre is letter material.
    fn letter_material(&self, dx: i32, dy: i32) -> bool {
        let (ax, ay) = (dx.abs(), dy.abs());
        if ax > LETTER_HALF_PX || ay > LETTER_HALF_PX {
            return false;
        }
        match self.name.as_str() {
            "O" => ax.max(ay) > O_HOLE_HALF_PX,
            "V" => dy >= -LETTER_HALF_PX + (ax * 2 - LETTER_HALF_PX).max(0) - 4 || ax <= 5,
            "T" => dy <= -4 || ax <= 3,
            _ => true,
        }
    }
}

/// Settings of [`ToyTabletop`].
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct TabletopSettings {}

/// The 2-D kinematic tabletop (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct ToyTabletop {
    objects: Vec<Obj>,
    holding: Option<usize>,
    in_bowl: Vec<Option<usize>>,
    task: Option<TaskConfig>,
    goal: Goal,
    step: u32,
    instruction: String,
}

impl ToyTabletop {
    fn bowls(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.objects.len()).filter(|&i| self.objects[i].kind == ObjectKind::Bowl)
    }

    fn letters(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.objects.len()).filter(|&i| self.objects[i].kind == ObjectKind::Letter)
    }

    fn dist(a: Point, b: Point) -> f32 {
        ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
    }

    /// The bowl whose floor contains `p`, if any.
    fn bowl_at(&self, p: Point) -> Option<usize> {
        self.bowls()
            .find(|&b| Self::dist(self.objects[b].pos, p) <= BOWL_RADIUS_PX - BOWL_RIM_PX)
    }

    fn success(&self) -> bool {
        let task = self.task.as_ref().map(|t| t.task);
        match task {
            Some(TaskKind::ShortHorizon) => {
                let (Some(l), Some(b)) = (self.goal.pick, self.goal.place) else {
                    return false;
                };
                let (l, b) = (l as usize, b as usize);
                self.holding != Some(l)
                    && Self::dist(self.objects[l].pos, self.objects[b].pos) <= SH_SUCCESS_PX
            }
            Some(TaskKind::LongHorizon) => self.letters().all(|l| self.letter_home(l)),
            None => false,
        }
    }

    /// True when letter `l` lies in the bowl of its colour (LH success).
    fn letter_home(&self, l: usize) -> bool {
        self.holding != Some(l)
            && self.bowls().any(|b| {
                self.objects[b].color == self.objects[l].color
                    && Self::dist(self.objects[l].pos, self.objects[b].pos) <= LH_SUCCESS_PX
            })
    }

    fn render(&self) -> SimObservation {
        let n = IMAGE_PX * IMAGE_PX;
        let mut rgb = Vec::with_capacity(n * 3);
        for _ in 0..n {
            rgb.extend_from_slice(&TABLE_RGB);
        }
        let mut depth = vec![0.0f32; n];
        let mut mask = vec![0u8; n];
        let mut truths = Vec::with_capacity(self.objects.len());
        // Bowls first, then letters on top (a letter in a bowl rests on its floor).
        let order: Vec<usize> = self.bowls().chain(self.letters()).collect();
        let mut boxes = vec![BBox::default(); self.objects.len()];
        for &i in &order {
            let o = &self.objects[i];
            if self.holding == Some(i) {
                continue;
            }
            let (cx, cy) = (o.pos.x.round() as i32, o.pos.y.round() as i32);
            let reach = match o.kind {
                ObjectKind::Bowl => BOWL_RADIUS_PX.ceil() as i32,
                ObjectKind::Letter => LETTER_HALF_PX,
            };
            let base = match o.kind {
                ObjectKind::Letter if self.in_bowl[i].is_some() => BOWL_FLOOR_H,
                _ => 0.0,
            };
            let (mut x0, mut y0, mut x1, mut y1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
            for y in (cy - reach).max(0)..=(cy + reach).min(IMAGE_PX as i32 - 1) {
                for x in (cx - reach).max(0)..=(cx + reach).min(IMAGE_PX as i32 - 1) {
                    let (dx, dy) = (x - cx, y - cy);
                    let h = match o.kind {
                        ObjectKind::Bowl => {
                            let r = ((x as f32 + 0.5 - o.pos.x).powi(2)
                                + (y as f32 + 0.5 - o.pos.y).powi(2))
                            .sqrt();
                            if r > BOWL_RADIUS_PX {
                                continue;
                            }
                            if r > BOWL_RADIUS_PX - BOWL_RIM_PX {
                                BOWL_RIM_H
                            } else {
                                BOWL_FLOOR_H
                            }
                        }
                        ObjectKind::Letter => {
                            if !o.letter_material(dx, dy) {
                                continue;
                            }
                            base + LETTER_H
                        }
                    };
                    let p = y as usize * IMAGE_PX + x as usize;
                    if o.kind == ObjectKind::Letter && depth[p] > h {
                        continue; // under a bowl rim
                    }
                    depth[p] = h;
                    rgb[p * 3..p * 3 + 3].copy_from_slice(&o.rgb);
                    mask[p] = i as u8 + 1;
                    x0 = x0.min(x);
                    y0 = y0.min(y);
                    x1 = x1.max(x);
                    y1 = y1.max(y);
                }
            }
            if x0 <= x1 {
                boxes[i] = BBox {
                    min: Point {
                        x: x0 as f32,
                        y: y0 as f32,
                    },
                    max: Point {
                        x: x1 as f32 + 1.0,
                        y: y1 as f32 + 1.0,
                    },
                };
            }
        }
        for (i, o) in self.objects.iter().enumerate() {
            let bbox = if self.holding == Some(i) {
                let h = LETTER_HALF_PX as f32;
                BBox {
                    min: Point {
                        x: o.pos.x - h,
                        y: o.pos.y - h,
                    },
                    max: Point {
                        x: o.pos.x + h + 1.0,
                        y: o.pos.y + h + 1.0,
                    },
                }
            } else {
                boxes[i]
            };
            truths.push(ObjectTruth {
                label: o.label(),
                kind: o.kind,
                name: o.name.clone(),
                color: o.color.clone(),
                centre: o.pos,
                bbox,
                position: [
                    (o.pos.x - IMAGE_PX as f32 / 2.0) * M_PER_PX,
                    -0.2 - o.pos.y * M_PER_PX,
                    if self.holding == Some(i) { 0.1 } else { 0.0 },
                ],
                in_hand: self.holding == Some(i),
            });
        }
        SimObservation {
            image: RgbdImage {
                width: IMAGE_PX as u32,
                height: IMAGE_PX as u32,
                rgb,
                depth,
            },
            mask,
            objects: truths,
            holding: self.holding.map(|h| h as u32),
            instruction: self.instruction.clone(),
            goal: self.goal,
            step: self.step,
        }
    }

    fn place_objects(&mut self, rng: &mut ChaCha8Rng, init: InitMode) {
        let margin = BOWL_RADIUS_PX + 2.0;
        let lo = margin;
        let hi = IMAGE_PX as f32 - margin;
        let n = self.objects.len();
        for _attempt in 0..1000 {
            let pos: Vec<Point> = (0..n)
                .map(|_| Point {
                    x: rng.random_range(lo..hi),
                    y: rng.random_range(lo..hi),
                })
                .collect();
            let mut ok = true;
            'pairs: for i in 0..n {
                for j in 0..i {
                    let d = Self::dist(pos[i], pos[j]);
                    let (ki, kj) = (self.objects[i].kind, self.objects[j].kind);
                    let need = match (ki, kj) {
                        (ObjectKind::Bowl, ObjectKind::Bowl) => 2.0 * BOWL_RADIUS_PX + 2.0,
                        (ObjectKind::Letter, ObjectKind::Letter) => {
                            2.0 * LETTER_HALF_PX as f32 * 1.5
                        }
                        _ if init == InitMode::AllowOverlap => 0.0,
                        _ => BOWL_RADIUS_PX + LETTER_HALF_PX as f32 * 1.5,
                    };
                    if d < need {
                        ok = false;
                        break 'pairs;
                    }
                }
            }
            if ok {
                for (o, p) in self.objects.iter_mut().zip(pos) {
                    o.pos = p;
                }
                break;
            }
        }
        if init == InitMode::AllowOverlap {
            // AO: each letter starts in a random bowl with probability 0.3,
            // never in the one that would already complete the task.
            let letters: Vec<usize> = self.letters().collect();
            let bowls: Vec<usize> = self.bowls().collect();
            for l in letters {
                if rng.random::<f32>() < 0.3 {
                    let b = bowls[rng.random_range(0..bowls.len())];
                    let forbidden = match self.task.as_ref().map(|t| t.task) {
                        Some(TaskKind::ShortHorizon) => {
                            self.goal.pick == Some(l as u32) && self.goal.place == Some(b as u32)
                        }
                        _ => self.objects[b].color == self.objects[l].color,
                    };
                    if !forbidden {
                        let c = self.objects[b].pos;
                        self.objects[l].pos = Point {
                            x: c.x + rng.random_range(-5.0..5.0),
                            y: c.y + rng.random_range(-5.0..5.0),
                        };
                    }
                }
            }
        }
        self.in_bowl = (0..n)
            .map(|i| match self.objects[i].kind {
                ObjectKind::Letter => self.bowl_at(self.objects[i].pos),
                ObjectKind::Bowl => None,
            })
            .collect();
    }

    fn material_count(&self, letter: usize, p: Point) -> usize {
        let o = &self.objects[letter];
        let (cx, cy) = (o.pos.x.round() as i32, o.pos.y.round() as i32);
        let (px, py) = (p.x.floor() as i32, p.y.floor() as i32);
        let mut n = 0;
        for dy in -1..=1 {
            for dx in -1..=1 {
                n += usize::from(o.letter_material(px + dx - cx, py + dy - cy));
            }
        }
        n
    }

    fn nearest(&self, p: Point) -> usize {
        (0..self.objects.len())
            .min_by(|&a, &b| {
                Self::dist(self.objects[a].pos, p).total_cmp(&Self::dist(self.objects[b].pos, p))
            })
            .unwrap_or(0)
    }
}

impl SimBackend for ToyTabletop {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "toy-tabletop".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description:
                "2-D kinematic tabletop with the SH and LH tasks (fast, for tests and debugging)"
                    .into(),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        let _: TabletopSettings = parse_settings("toy-tabletop", settings)?;
        Ok(())
    }

    fn reset(&mut self, seed: u64, task: &TaskConfig) -> Result<SimObservation, PluginError> {
        if task.max_steps == 0 {
            return Err(PluginError::InvalidInput(
                "max_steps must be at least 1".into(),
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let colors = match task.colors {
            Split::Seen => SEEN_COLORS,
            Split::Unseen => UNSEEN_COLORS,
        };
        let letters = match task.letters {
            Split::Seen => SEEN_LETTERS,
            Split::Unseen => UNSEEN_LETTERS,
        };
        let mut letter_colors = [0usize, 1, 2];
        for i in (1..3).rev() {
            letter_colors.swap(i, rng.random_range(0..=i));
        }
        self.objects.clear();
        for (k, name) in letters.iter().enumerate() {
            let (c, rgb) = colors[letter_colors[k]];
            self.objects.push(Obj {
                kind: ObjectKind::Letter,
                name: (*name).into(),
                color: c.into(),
                rgb,
                pos: Point::default(),
            });
        }
        for (c, rgb) in colors {
            self.objects.push(Obj {
                kind: ObjectKind::Bowl,
                name: "bowl".into(),
                color: c.into(),
                rgb,
                pos: Point::default(),
            });
        }
        self.task = Some(task.clone());
        self.holding = None;
        self.step = 0;
        match task.task {
            TaskKind::ShortHorizon => {
                let l = rng.random_range(0..3u32);
                let b = 3 + rng.random_range(0..3u32);
                self.goal = Goal {
                    pick: Some(l),
                    place: Some(b),
                };
                self.instruction = format!(
                    "Pick the {} and place it in the {} bowl",
                    self.objects[l as usize].name, self.objects[b as usize].color
                );
            }
            TaskKind::LongHorizon => {
                self.goal = Goal::default();
                self.instruction = "Put all letters in the bowl of the corresponding color".into();
            }
        }
        self.place_objects(&mut rng, task.init);
        Ok(self.render())
    }

    fn step(&mut self, action: &SimAction) -> Result<StepResult, PluginError> {
        let Some(task) = self.task.clone() else {
            return Err(PluginError::InvalidInput("step before reset".into()));
        };
        let p0 = action.position;
        if !p0.x.is_finite() || !p0.y.is_finite() {
            return Err(PluginError::InvalidInput(format!(
                "the action position ({}, {}) is not finite",
                p0.x, p0.y
            )));
        }
        let max = IMAGE_PX as f32 - 0.001;
        let p = Point {
            x: p0.x.clamp(0.0, max),
            y: p0.y.clamp(0.0, max),
        };
        let clipped = p != p0;
        let was_success = self.success();
        let mut info = StepInfo {
            clipped,
            ..Default::default()
        };
        let mut shaped = 0.0f32;
        let sh = task.task == TaskKind::ShortHorizon;
        match (action.primitive, self.holding) {
            (Primitive::Pick, Some(_)) | (Primitive::Place, None) => {
                shaped -= 0.2;
                info.error = StepError::HighLevel;
            }
            (Primitive::Pick, None) => {
                // The topmost letter with enough material under the cup.
                let hit = self
                    .letters()
                    .filter(|&l| self.material_count(l, p) >= SUCTION_MIN)
                    .max_by_key(|&l| self.in_bowl[l].is_some());
                let near = self.nearest(p);
                if sh {
                    let target = self.goal.pick.unwrap_or(0) as usize;
                    if Self::dist(p, self.objects[target].pos) > 20.0 {
                        shaped -= 0.1;
                    }
                }
                match hit {
                    Some(l) => {
                        self.holding = Some(l);
                        self.in_bowl[l] = None;
                        self.objects[l].pos = p;
                        info.attached = true;
                        let right = if sh {
                            self.goal.pick == Some(l as u32)
                        } else {
                            !self.letter_home(l)
                        };
                        if !right {
                            info.error = StepError::HighLevel;
                        }
                    }
                    None => {
                        shaped -= 0.1;
                        let right_object = self.objects[near].kind == ObjectKind::Letter
                            && if sh {
                                self.goal.pick == Some(near as u32)
                            } else {
                                !self.letter_home(near)
                            };
                        info.error = if right_object {
                            StepError::LowLevel
                        } else {
                            StepError::HighLevel
                        };
                    }
                }
            }
            (Primitive::Place, Some(l)) => {
                self.holding = None;
                let q = Point {
                    x: p.x.clamp(
                        LETTER_HALF_PX as f32,
                        IMAGE_PX as f32 - LETTER_HALF_PX as f32,
                    ),
                    y: p.y.clamp(
                        LETTER_HALF_PX as f32,
                        IMAGE_PX as f32 - LETTER_HALF_PX as f32,
                    ),
                };
                self.objects[l].pos = q;
                self.in_bowl[l] = self.bowl_at(q);
                let target_bowl = if sh {
                    self.goal.place.map(|b| b as usize)
                } else {
                    self.bowls()
                        .find(|&b| self.objects[b].color == self.objects[l].color)
                };
                if let Some(b) = target_bowl {
                    let d = Self::dist(q, self.objects[b].pos);
                    if sh {
                        shaped -= 0.2 * (d / 100.0).min(1.0).powi(2);
                    }
                    let right_letter = !sh || self.goal.pick == Some(l as u32);
                    let nearest_bowl = self.bowls().min_by(|&a, &c| {
                        Self::dist(self.objects[a].pos, q)
                            .total_cmp(&Self::dist(self.objects[c].pos, q))
                    });
                    let ok = if sh {
                        d <= SH_SUCCESS_PX
                    } else {
                        d <= LH_SUCCESS_PX
                    };
                    info.error = if !right_letter || nearest_bowl != Some(b) {
                        StepError::HighLevel
                    } else if ok {
                        StepError::None
                    } else {
                        StepError::LowLevel
                    };
                }
            }
        }
        self.step += 1;
        let success = self.success();
        if !sh {
            shaped -= 0.1 * self.letters().filter(|&l| !self.letter_home(l)).count() as f32;
        }
        if success && !was_success {
            shaped += 1.0;
            info.sparse_reward = 1.0;
        }
        info.success = success;
        info.shaped_reward = shaped;
        info.metrics = vec![Metric::new("kinematic_steps", 1.0)];
        let truncated = !success && self.step >= task.max_steps;
        Ok(StepResult {
            observation: self.render(),
            reward: shaped,
            terminated: success,
            truncated,
            info,
        })
    }
}

/// Settings of [`ToyGroundTruth`].
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct GroundTruthSettings {
    /// σ of the Gaussian noise on each centre, pixels (paper: half the crop
    /// radius, 7 px; default 0).
    #[serde(default)]
    noise_px: f32,
    /// Seed of the noise.
    #[serde(default)]
    seed: u64,
}

/// Ground-truth detector with Gaussian centre noise.
#[derive(Debug, Clone)]
pub struct ToyGroundTruth {
    noise_px: f32,
    rng: ChaCha8Rng,
}

impl Default for ToyGroundTruth {
    fn default() -> Self {
        ToyGroundTruth {
            noise_px: 0.0,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl Detector for ToyGroundTruth {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "toy-ground-truth".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "ground-truth boxes with Gaussian centre noise".into(),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        let s: GroundTruthSettings = parse_settings("toy-ground-truth", settings)?;
        if !(0.0..=50.0).contains(&s.noise_px) {
            return Err(PluginError::InvalidInput(format!(
                "noise_px = {} is outside [0, 50]",
                s.noise_px
            )));
        }
        self.noise_px = s.noise_px;
        self.rng = ChaCha8Rng::seed_from_u64(s.seed);
        Ok(())
    }

    fn detect(
        &mut self,
        observation: &SimObservation,
        labels: &[String],
    ) -> Result<Vec<Detection>, PluginError> {
        let mut out = Vec::new();
        for label in labels {
            let Some(o) = observation.objects.iter().find(|o| &o.label == label) else {
                continue;
            };
            let (dx, dy) = if self.noise_px > 0.0 {
                let n = rand_distr::Normal::new(0.0f32, self.noise_px)
                    .map_err(|e| PluginError::Host(e.to_string()))?;
                (self.rng.sample(n), self.rng.sample(n))
            } else {
                (0.0, 0.0)
            };
            let shift = |p: Point| Point {
                x: p.x + dx,
                y: p.y + dy,
            };
            out.push(Detection {
                label: label.clone(),
                bbox: BBox {
                    min: shift(o.bbox.min),
                    max: shift(o.bbox.max),
                },
                centre: shift(o.centre),
                score: 1.0,
            });
        }
        Ok(out)
    }
}

/// Settings of [`ToyRulePolicy`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleSettings {
    /// Low-level pick map: `"material"` (raised pixels, near the centre) or
    /// `"centre"` (a blob at the crop centre: the O-picked-at-its-centre defect).
    #[serde(default = "default_pick_map")]
    pick_map: String,
    /// σ of the Gaussian blobs, pixels.
    #[serde(default = "default_blob")]
    blob_px: f32,
}

fn default_pick_map() -> String {
    "material".into()
}
fn default_blob() -> f32 {
    3.0
}

impl Default for RuleSettings {
    fn default() -> Self {
        RuleSettings {
            pick_map: default_pick_map(),
            blob_px: default_blob(),
        }
    }
}

/// A rule-based exploration policy of the kind the LLM writes: the high
/// level follows the goal (SH) or takes letters to their colour's bowl
/// (LH); the low level scores crop pixels.
#[derive(Debug, Clone, Default)]
pub struct ToyRulePolicy {
    settings: RuleSettings,
}

impl ExplorationPolicy for ToyRulePolicy {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "toy-rule".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description:
                "rule-based exploration policy (pick the goal letter, place it in the goal bowl)"
                    .into(),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        let s: RuleSettings = parse_settings("toy-rule", settings)?;
        if s.pick_map != "material" && s.pick_map != "centre" {
            return Err(PluginError::InvalidInput(format!(
                "pick_map = `{}`; use `material` or `centre`",
                s.pick_map
            )));
        }
        if !(s.blob_px > 0.0 && s.blob_px <= 28.0) {
            return Err(PluginError::InvalidInput(
                "blob_px must be in (0, 28]".into(),
            ));
        }
        self.settings = s;
        Ok(())
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let objs = &state.objects;
        let inside = |l: &explorllm_api::PolicyObject, b: &explorllm_api::PolicyObject| {
            l.centre.x >= b.bbox.min.x
                && l.centre.x < b.bbox.max.x
                && l.centre.y >= b.bbox.min.y
                && l.centre.y < b.bbox.max.y
        };
        match state.task {
            TaskKind::ShortHorizon => {
                let (Some(l), Some(b)) = (state.goal.pick, state.goal.place) else {
                    return Err(PluginError::Guest(
                        "the short-horizon goal is missing".into(),
                    ));
                };
                Ok(match state.holding {
                    Some(_) => HighLevelAction {
                        primitive: Primitive::Place,
                        object: b,
                    },
                    None => HighLevelAction {
                        primitive: Primitive::Pick,
                        object: l,
                    },
                })
            }
            TaskKind::LongHorizon => {
                let bowl_of = |color: &str| {
                    objs.iter()
                        .position(|o| o.kind == ObjectKind::Bowl && o.color == color && o.present)
                };
                if let Some(h) = state.holding {
                    let color = &objs[h as usize].color;
                    let b = bowl_of(color)
                        .ok_or_else(|| PluginError::Guest(format!("no {color} bowl")))?;
                    return Ok(HighLevelAction {
                        primitive: Primitive::Place,
                        object: b as u32,
                    });
                }
                let l = objs
                    .iter()
                    .enumerate()
                    .find(|(_, o)| {
                        o.kind == ObjectKind::Letter
                            && o.present
                            && !bowl_of(&o.color).is_some_and(|b| inside(o, &objs[b]))
                    })
                    .map(|(i, _)| i)
                    .ok_or_else(|| {
                        PluginError::Guest("every letter is already in its bowl".into())
                    })?;
                Ok(HighLevelAction {
                    primitive: Primitive::Pick,
                    object: l as u32,
                })
            }
        }
    }

    fn low_level(
        &mut self,
        _state: &PolicyState,
        action: HighLevelAction,
        crop: &RgbdImage,
    ) -> Result<AffordanceMap, PluginError> {
        let s = CROP_SIZE;
        if crop.width as usize != s || crop.height as usize != s || crop.depth.len() != s * s {
            return Err(PluginError::InvalidInput("the crop is not 28 x 28".into()));
        }
        let sigma = self.settings.blob_px;
        let c = s as f32 / 2.0;
        let blob = |u: usize, v: usize, sg: f32| {
            let (dx, dy) = (u as f32 + 0.5 - c, v as f32 + 0.5 - c);
            (-(dx * dx + dy * dy) / (2.0 * sg * sg)).exp()
        };
        let mut values = vec![0.0f32; s * s];
        for v in 0..s {
            for u in 0..s {
                let i = v * s + u;
                values[i] = match (action.primitive, self.settings.pick_map.as_str()) {
                    (Primitive::Pick, "material") => {
                        // Raised pixels that are not a bowl rim, favouring the centre.
                        let h = crop.depth[i];
                        if h > 0.012 && h < 0.045 {
                            blob(u, v, 3.0 * sigma)
                        } else {
                            0.0
                        }
                    }
                    _ => blob(u, v, sigma),
                };
            }
        }
        Ok(AffordanceMap {
            width: s as u32,
            height: s as u32,
            values,
        })
    }
}

/// Settings of [`TabularLearner`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TabularSettings {
    /// Seed of exploration and replay sampling.
    #[serde(default)]
    seed: u64,
    /// Q-learning step size.
    #[serde(default = "default_alpha")]
    alpha: f32,
    /// Discount (paper SAC: γ = 0.9).
    #[serde(default = "default_gamma")]
    gamma: f32,
    /// Probability of a random discrete action when acting stochastically.
    #[serde(default = "default_greedy_eps")]
    explore: f32,
    /// σ of the Gaussian residual noise when acting stochastically, in units of the ±1 residual.
    #[serde(default = "default_res_sigma")]
    residual_sigma: f32,
    /// Transitions replayed per update.
    #[serde(default = "default_batch")]
    batch: usize,
}

fn default_alpha() -> f32 {
    0.3
}
fn default_gamma() -> f32 {
    0.9
}
fn default_greedy_eps() -> f32 {
    0.3
}
fn default_res_sigma() -> f32 {
    0.4
}
fn default_batch() -> usize {
    16
}

impl Default for TabularSettings {
    fn default() -> Self {
        TabularSettings {
            seed: 0,
            alpha: default_alpha(),
            gamma: default_gamma(),
            explore: default_greedy_eps(),
            residual_sigma: default_res_sigma(),
            batch: default_batch(),
        }
    }
}

const KEYS: usize = 7 * 7 * 7;
const DISCRETE: usize = 2 * NUM_OBJECTS;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
struct TabRecord {
    s: u16,
    a: u8,
    r: f32,
    s2: u16,
    done: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
struct TabState {
    q: Vec<f32>,
    best_residual: Vec<[f32; 2]>,
    best_reward: Vec<f32>,
    buffer: Vec<TabRecord>,
    rng: SavedRng,
    updates: u64,
}

/// A tabular Q-learner over the discrete part of the action (primitive ×
/// object) keyed by (held object, goal letter, goal bowl); the residual is
/// the best one seen for each key and discrete action, with Gaussian noise
/// when acting stochastically. Off-policy with a replay buffer, so it
/// learns from exploration actions like SAC does.
#[derive(Debug, Clone)]
pub struct TabularLearner {
    settings: TabularSettings,
    q: Vec<f32>,
    best_residual: Vec<[f32; 2]>,
    best_reward: Vec<f32>,
    buffer: Vec<TabRecord>,
    rng: ChaCha8Rng,
    updates: u64,
}

impl Default for TabularLearner {
    fn default() -> Self {
        TabularLearner {
            settings: TabularSettings::default(),
            q: vec![0.0; KEYS * DISCRETE],
            best_residual: vec![[0.0; 2]; KEYS * DISCRETE],
            best_reward: vec![f32::NEG_INFINITY; KEYS * DISCRETE],
            buffer: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(0),
            updates: 0,
        }
    }
}

fn argmax_or(v: &[f32], stride: usize, offset: usize, n: usize, none: usize) -> usize {
    (0..n)
        .find(|&i| v.get(i * stride + offset).copied().unwrap_or(0.0) > 0.5)
        .unwrap_or(none)
}

impl TabularLearner {
    fn key(obs: &AgentObservation) -> usize {
        let n = NUM_OBJECTS;
        let h = argmax_or(&obs.in_hand, 1, 0, n, n);
        let p = argmax_or(&obs.goal, 2, 0, n, n);
        let q = argmax_or(&obs.goal, 2, 1, n, n);
        (h * 7 + p) * 7 + q
    }

    fn discrete(action: &[f32], obs: &AgentObservation) -> usize {
        let place = action[0] > PLACE_THRESHOLD;
        let obj = (0..NUM_OBJECTS)
            .filter(|&i| obs.present.get(i).copied().unwrap_or(0.0) > 0.5)
            .max_by(|&a, &b| action[1 + a].total_cmp(&action[1 + b]).then(b.cmp(&a)))
            .unwrap_or(0);
        usize::from(place) * NUM_OBJECTS + obj
    }

    fn encode(&self, d: usize, residual: [f32; 2]) -> Vec<f32> {
        let mut a = vec![-1.0f32; ACTION_DIM];
        a[0] = if d >= NUM_OBJECTS { 1.0 } else { -1.0 };
        a[1 + d % NUM_OBJECTS] = 1.0;
        a[7] = residual[0].clamp(-1.0, 1.0);
        a[8] = residual[1].clamp(-1.0, 1.0);
        a
    }

    fn greedy(&self, key: usize, obs: &AgentObservation) -> usize {
        let row = &self.q[key * DISCRETE..(key + 1) * DISCRETE];
        (0..DISCRETE)
            .filter(|&d| obs.present.get(d % NUM_OBJECTS).copied().unwrap_or(0.0) > 0.5)
            .max_by(|&a, &b| row[a].total_cmp(&row[b]).then(b.cmp(&a)))
            .unwrap_or(0)
    }
}

impl Algorithm for TabularLearner {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "toy-tabular".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "tabular Q-learning over (primitive, object) with a best-residual memory"
                .into(),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        let s: TabularSettings = parse_settings("toy-tabular", settings)?;
        if !(0.0..=1.0).contains(&s.alpha)
            || !(0.0..=1.0).contains(&s.gamma)
            || !(0.0..=1.0).contains(&s.explore)
        {
            return Err(PluginError::InvalidInput(
                "alpha, gamma and explore must be in [0, 1]".into(),
            ));
        }
        if s.batch == 0 || s.batch > 4096 {
            return Err(PluginError::InvalidInput(
                "batch must be in 1..=4096".into(),
            ));
        }
        self.rng = ChaCha8Rng::seed_from_u64(s.seed);
        self.settings = s;
        Ok(())
    }

    fn act(
        &mut self,
        observation: &AgentObservation,
        deterministic: bool,
    ) -> Result<Vec<f32>, PluginError> {
        let key = Self::key(observation);
        if deterministic {
            let d = self.greedy(key, observation);
            return Ok(self.encode(d, self.best_residual[key * DISCRETE + d]));
        }
        let d = if self.rng.random::<f32>() < self.settings.explore {
            self.rng.random_range(0..DISCRETE)
        } else {
            self.greedy(key, observation)
        };
        let base = self.best_residual[key * DISCRETE + d];
        let n = rand_distr::Normal::new(0.0f32, self.settings.residual_sigma.max(1e-6))
            .map_err(|e| PluginError::Host(e.to_string()))?;
        let r = [base[0] + self.rng.sample(n), base[1] + self.rng.sample(n)];
        Ok(self.encode(d, r))
    }

    fn observe(&mut self, t: &Transition) -> Result<(), PluginError> {
        if t.action.len() != ACTION_DIM || t.action.iter().any(|v| !v.is_finite()) {
            return Err(PluginError::InvalidInput(format!(
                "bad action {:?}",
                t.action
            )));
        }
        let s = Self::key(&t.observation);
        let a = Self::discrete(&t.action, &t.observation);
        let cell = s * DISCRETE + a;
        if t.reward > self.best_reward[cell] {
            self.best_reward[cell] = t.reward;
            self.best_residual[cell] = [t.action[7].clamp(-1.0, 1.0), t.action[8].clamp(-1.0, 1.0)];
        }
        self.buffer.push(TabRecord {
            s: s as u16,
            a: a as u8,
            r: t.reward,
            s2: Self::key(&t.next_observation) as u16,
            done: t.terminated,
        });
        Ok(())
    }

    fn update(&mut self) -> Result<Vec<Metric>, PluginError> {
        if self.buffer.is_empty() {
            return Ok(Vec::new());
        }
        let mut td_sum = 0.0f64;
        for _ in 0..self.settings.batch {
            let rec = &self.buffer[self.rng.random_range(0..self.buffer.len())];
            let next = if rec.done {
                0.0
            } else {
                let row = &self.q[rec.s2 as usize * DISCRETE..(rec.s2 as usize + 1) * DISCRETE];
                row.iter().copied().fold(f32::NEG_INFINITY, f32::max)
            };
            let cell = rec.s as usize * DISCRETE + rec.a as usize;
            let td = rec.r + self.settings.gamma * next - self.q[cell];
            self.q[cell] += self.settings.alpha * td;
            td_sum += f64::from(td.abs());
        }
        self.updates += 1;
        Ok(vec![
            Metric::new("td_error", td_sum / self.settings.batch as f64),
            Metric::new("buffer", self.buffer.len() as f64),
        ])
    }

    fn save_state(&mut self) -> Result<Vec<u8>, PluginError> {
        let st = TabState {
            q: self.q.clone(),
            best_residual: self.best_residual.clone(),
            best_reward: self
                .best_reward
                .iter()
                .map(|&r| if r.is_finite() { r } else { -1e30 })
                .collect(),
            buffer: self.buffer.clone(),
            rng: SavedRng::save(&self.rng),
            updates: self.updates,
        };
        serde_json::to_vec(&st).map_err(|e| PluginError::Host(e.to_string()))
    }

    fn load_state(&mut self, state: &[u8]) -> Result<(), PluginError> {
        let st: TabState = serde_json::from_slice(state)
            .map_err(|e| PluginError::InvalidInput(format!("not a toy-tabular state: {e}")))?;
        if st.q.len() != KEYS * DISCRETE {
            return Err(PluginError::InvalidInput(
                "toy-tabular state of the wrong size".into(),
            ));
        }
        self.q = st.q;
        self.best_residual = st.best_residual;
        self.best_reward = st
            .best_reward
            .iter()
            .map(|&r| if r <= -1e29 { f32::NEG_INFINITY } else { r })
            .collect();
        self.buffer = st.buffer;
        self.rng = st.rng.restore().map_err(PluginError::InvalidInput)?;
        self.updates = st.updates;
        Ok(())
    }

    /// The state holds no settings (they steer updates and exploration,
    /// not the table's layout), so a branch is a load; which settings
    /// differ from the source run's is not known here.
    fn branch_state(&mut self, state: &[u8]) -> Result<Vec<String>, PluginError> {
        self.load_state(state)?;
        Ok(Vec::new())
    }
}

/// Half-width of the residual range, re-exported for tests of the toy plugins.
pub const RESIDUAL_RANGE_PX: f32 = RESIDUAL_PX;

#[cfg(test)]
mod tests {
    use super::*;

    fn sh() -> TaskConfig {
        TaskConfig {
            task: TaskKind::ShortHorizon,
            init: InitMode::NoOverlap,
            colors: Split::Seen,
            letters: Split::Seen,
            max_steps: 10,
        }
    }

    #[test]
    fn o_fails_at_its_centre_and_succeeds_on_its_rim() {
        let mut sim = ToyTabletop::default();
        let obs = sim.reset(3, &sh()).unwrap();
        let o = obs.objects.iter().position(|o| o.name == "O").unwrap();
        let c = obs.objects[o].centre;
        let r = sim
            .step(&SimAction {
                primitive: Primitive::Pick,
                position: c,
            })
            .unwrap();
        assert!(!r.info.attached);
        let rim = Point {
            x: c.x + 7.0,
            y: c.y,
        };
        let r = sim
            .step(&SimAction {
                primitive: Primitive::Pick,
                position: rim,
            })
            .unwrap();
        assert!(r.info.attached);
        assert_eq!(r.observation.holding, Some(o as u32));
    }

    #[test]
    fn goal_letter_into_goal_bowl_succeeds_and_seeds_repeat() {
        let mut sim = ToyTabletop::default();
        let obs = sim.reset(11, &sh()).unwrap();
        let again = ToyTabletop::default().reset(11, &sh()).unwrap();
        assert_eq!(obs, again);
        let (l, b) = (
            obs.goal.pick.unwrap() as usize,
            obs.goal.place.unwrap() as usize,
        );
        let c = obs.objects[l].centre;
        let r = sim
            .step(&SimAction {
                primitive: Primitive::Pick,
                position: Point {
                    x: c.x + 6.5,
                    y: c.y,
                },
            })
            .unwrap();
        assert!(r.info.attached, "{:?}", r.info);
        let r = sim
            .step(&SimAction {
                primitive: Primitive::Place,
                position: obs.objects[b].centre,
            })
            .unwrap();
        assert!(
            r.info.success && r.terminated && r.reward > 0.5,
            "{:?}",
            r.info
        );
        assert!(
            sim.step(&SimAction {
                primitive: Primitive::Pick,
                position: Point {
                    x: f32::NAN,
                    y: 0.0
                }
            })
            .is_err()
        );
    }

    #[test]
    fn tabular_state_round_trips() {
        let mut a = TabularLearner::default();
        a.configure("seed = 3").unwrap();
        let obs = AgentObservation {
            present: vec![1.0; 6],
            in_hand: vec![0.0; 6],
            goal: vec![0.0; 12],
            ..Default::default()
        };
        for _ in 0..5 {
            let act = a.act(&obs, false).unwrap();
            a.observe(&Transition {
                observation: obs.clone(),
                action: act,
                reward: -0.1,
                next_observation: obs.clone(),
                terminated: false,
                truncated: false,
            })
            .unwrap();
            a.update().unwrap();
        }
        let s = a.save_state().unwrap();
        let mut b = TabularLearner::default();
        b.load_state(&s).unwrap();
        assert_eq!(a.act(&obs, false).unwrap(), b.act(&obs, false).unwrap());
        assert_eq!(a.save_state().unwrap(), b.save_state().unwrap());
    }
}
