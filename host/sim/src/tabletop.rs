//! [`RapierTabletop`]: the scene, the suction tool, one episode at a time.

use crate::catalog::{Colour, colour, colours_of, letters_of};
use crate::config::{Camera, RewardMode, SimSettings};
use crate::error::SimError;
use crate::render::Frame;
use crate::shapes::{Models, ObjectModel};
use crate::task;
use explorllm_api::{
    Goal, InitMode, Metric, ObjectKind, ObjectTruth, PluginError, PluginInfo, Point, Primitive,
    SimAction, SimBackend, SimObservation, StepError, StepInfo, StepResult, TaskConfig, TaskKind,
};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::query::ShapeCastOptions;
use rapier3d::prelude::*;
use std::sync::Arc;

/// Collider user data of the table (objects carry their index).
const TABLE_ID: u128 = u128::MAX;
/// Gravity, m/s².
const GRAVITY: f32 = 9.81;
/// Gap left between a spawned or placed letter and what it rests on, metres.
const DROP_GAP: f32 = 0.001;
/// Linear speed below which a letter counts as at rest, m/s.
const REST_LINEAR: f32 = 0.005;
/// Angular speed below which a letter counts as at rest, rad/s.
const REST_ANGULAR: f32 = 0.05;
/// Substeps every letter must stay at rest before the scene counts as
/// resting (50 ms at 240 Hz: long enough that a letter starting to tip off
/// a rim is caught moving).
const REST_SUBSTEPS: u32 = 12;
/// Height the footprint rays start from, metres (above anything in the scene).
const RAY_TOP: f32 = 1.0;
/// Extra clearance between objects when placing them at reset, metres.
const SPAWN_MARGIN: f32 = 0.005;
/// AO: probability that a letter starts over a bowl.
const AO_ON_BOWL: f64 = 0.5;
/// AO: largest horizontal offset of a letter from the bowl it starts over, metres.
const AO_BOWL_OFFSET: f32 = 0.04;
/// Reset gives up after this many rejected layouts.
const PLACEMENT_ATTEMPTS: usize = 2000;

/// One object of the scene.
#[derive(Debug, Clone)]
struct SceneObject {
    kind: ObjectKind,
    colour: Colour,
    model: Arc<ObjectModel>,
    body: RigidBodyHandle,
    collider: ColliderHandle,
}

impl SceneObject {
    fn label(&self) -> String {
        match self.kind {
            ObjectKind::Letter => format!("{} letter {}", self.colour.name, self.model.name),
            ObjectKind::Bowl => format!("{} bowl", self.colour.name),
        }
    }
}

/// What the suction cup holds and how.
#[derive(Debug, Clone, Copy)]
struct Held {
    index: usize,
    /// Pose of the letter relative to the suction tip (tip frame = world
    /// axes, origin at the tip).
    offset: Pose,
}

/// The state of one episode.
struct Episode {
    world: PhysicsWorld,
    task: TaskConfig,
    objects: Vec<SceneObject>,
    goal: Goal,
    instruction: String,
    held: Option<Held>,
    step: u32,
    done: bool,
    noise: ChaCha8Rng,
    gain: [f32; 3],
    /// Centres and mask of the last observation (what the agent acted on).
    centres: Vec<Point>,
    mask: Vec<u8>,
}

/// What a suction probe found under the footprint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuctionProbe {
    /// The object the highest footprint point belongs to, if it is one.
    pub object: Option<usize>,
    /// Height of the first contact, metres.
    pub contact_z: f32,
    /// Fraction of footprint rays resting on that object at the contact height.
    pub fraction: f32,
}

/// The native rapier3d tabletop, a [`SimBackend`].
///
/// Object order is fixed: the three letters, then the three bowls. Letters
/// take the three colours of the bowls in a random order, so every letter
/// has a same-colour bowl (the long task).
///
/// A step executes one primitive with a floating suction tool:
/// - pick: rays over the suction footprint find the first contact; suction
///   attaches only to a letter and only if more than `suction_threshold` of
///   the footprint rests on it there (so the O's hole fails); the letter is
///   lifted to `lift_height_m` and the rest of the scene settles;
/// - place: the held letter moves above the point (keeping its offset from
///   the tip), is lowered by a shape cast until it would touch something,
///   released, and the scene settles.
///
/// A pick while holding or a place with an empty cup does nothing (wrong
/// primitive). The action aims at the object under the point in the last
/// mask, or at the nearest object centre (pick) / bowl centre (place).
///
/// Rewards (DESIGN.md §3, constants in [`crate::task`]): short task — pick:
/// −0.1 if more than 20 px from the goal letter, −0.1 if it did not attach;
/// place: −0.2·min(d/100 px, 1)² for distance d to the goal bowl; wrong
/// primitive −0.2; +1 on success. Long task: −0.1 per letter not in its bowl
/// after the step, +1 on success. Errors: high-level for the wrong primitive
/// or object (wrong letter, wrong bowl colour, picking a bowl); low-level for
/// the right primitive and object that failed (no attach, missed the bowl).
///
/// After success (terminated) or the step limit (truncated) `step` refuses
/// until the next `reset`.
pub struct RapierTabletop {
    settings: SimSettings,
    camera: Camera,
    models: Models,
    episode: Option<Episode>,
}

impl std::fmt::Debug for RapierTabletop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierTabletop")
            .field("settings", &self.settings)
            .field("episode", &self.episode.as_ref().map(|e| e.step))
            .finish()
    }
}

impl RapierTabletop {
    /// A simulator with default settings.
    pub fn new() -> Result<RapierTabletop, SimError> {
        RapierTabletop::with_settings(SimSettings::default())
    }

    /// A simulator with the given settings.
    pub fn with_settings(settings: SimSettings) -> Result<RapierTabletop, SimError> {
        settings.check()?;
        Ok(RapierTabletop {
            camera: Camera::of(settings.preset),
            models: Models::build(&settings)?,
            settings,
            episode: None,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// The camera of the preset in use.
    pub fn camera(&self) -> Camera {
        self.camera
    }

    /// Starts an episode (see [`SimBackend::reset`]).
    pub fn reset_episode(
        &mut self,
        seed: u64,
        task: &TaskConfig,
    ) -> Result<SimObservation, SimError> {
        if task.max_steps == 0 {
            return Err(SimError::Task("max_steps is 0; give at least 1".into()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut letter_names: Vec<&str> = letters_of(task.letters).to_vec();
        letter_names.shuffle(&mut rng);
        letter_names.truncate(3);
        let mut bowl_colours: Vec<&str> = colours_of(task.colors).to_vec();
        bowl_colours.shuffle(&mut rng);
        let mut letter_colours = bowl_colours.clone();
        letter_colours.shuffle(&mut rng);
        let goal = match task.task {
            TaskKind::ShortHorizon => Goal {
                pick: Some(rng.random_range(0..3)),
                place: Some(3 + rng.random_range(0..3)),
            },
            TaskKind::LongHorizon => Goal::default(),
        };
        let instruction = match task.task {
            TaskKind::ShortHorizon => task::sh_instruction(
                letter_names[goal.pick.unwrap_or(0) as usize],
                bowl_colours[goal.place.unwrap_or(3) as usize - 3],
            ),
            TaskKind::LongHorizon => task::LH_INSTRUCTION.to_string(),
        };
        let letter_models: Vec<Arc<ObjectModel>> = letter_names
            .iter()
            .map(|n| {
                self.models
                    .letter(n)
                    .cloned()
                    .ok_or_else(|| SimError::Asset(format!("no model for letter {n}")))
            })
            .collect::<Result<_, _>>()?;
        let layout = self.layout(
            &mut rng,
            task,
            &goal,
            &letter_models,
            &letter_colours,
            &bowl_colours,
        )?;

        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -GRAVITY);
        world.integration_parameters.dt = 1.0 / self.settings.physics_hz;
        world.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.05)),
            ColliderBuilder::cuboid(2.0, 2.0, 0.05)
                .friction(self.settings.table_friction)
                .user_data(TABLE_ID),
        );
        let mut objects = Vec::with_capacity(6);
        for (i, (xy, yaw)) in layout.letters.iter().enumerate() {
            let m = &letter_models[i];
            let z = layout.letter_z[i] - m.z_min + DROP_GAP;
            let (body, collider) = world.insert(
                RigidBodyBuilder::dynamic()
                    .pose(Pose::from_parts(
                        Vector::new(xy[0], xy[1], z),
                        Rotation::from_rotation_z(*yaw),
                    ))
                    .can_sleep(true),
                ColliderBuilder::new(m.shape.clone())
                    .mass(self.settings.letter_mass_kg)
                    .friction(self.settings.friction)
                    .user_data(i as u128),
            );
            objects.push(SceneObject {
                kind: ObjectKind::Letter,
                colour: colour(letter_colours[i])
                    .ok_or_else(|| SimError::Asset("unknown colour".into()))?,
                model: m.clone(),
                body,
                collider,
            });
        }
        for (j, (xy, yaw)) in layout.bowls.iter().enumerate() {
            let (body, collider) = world.insert(
                RigidBodyBuilder::fixed().pose(Pose::from_parts(
                    Vector::new(xy[0], xy[1], 0.0),
                    Rotation::from_rotation_z(*yaw),
                )),
                ColliderBuilder::new(self.models.bowl.shape.clone())
                    .friction(self.settings.friction)
                    .user_data((3 + j) as u128),
            );
            objects.push(SceneObject {
                kind: ObjectKind::Bowl,
                colour: colour(bowl_colours[j])
                    .ok_or_else(|| SimError::Asset("unknown colour".into()))?,
                model: self.models.bowl.clone(),
                body,
                collider,
            });
        }
        let mut noise = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let j = self.settings.colour_jitter;
        let gain = if j > 0.0 {
            [0; 3].map(|_| 1.0 + noise.random_range(-j..=j))
        } else {
            [1.0; 3]
        };
        let mut ep = Episode {
            world,
            task: task.clone(),
            objects,
            goal,
            instruction,
            held: None,
            step: 0,
            done: false,
            noise,
            gain,
            centres: Vec::new(),
            mask: Vec::new(),
        };
        settle(&mut ep, self.settle_cap());
        let obs = self.observe(&mut ep);
        self.episode = Some(ep);
        Ok(obs)
    }

    fn settle_cap(&self) -> u32 {
        (self.settings.settle_cap_s * self.settings.physics_hz).ceil() as u32
    }

    /// Chooses where letters and bowls start.
    fn layout(
        &self,
        rng: &mut ChaCha8Rng,
        task: &TaskConfig,
        goal: &Goal,
        letters: &[Arc<ObjectModel>],
        letter_colours: &[&str],
        bowl_colours: &[&str],
    ) -> Result<Layout, SimError> {
        let cam = self.camera;
        let rb = self.models.bowl.radius_xy;
        let bowl_top = self.models.bowl.half_extents.z * 2.0 + self.models.bowl.z_min;
        let in_range = |rng: &mut ChaCha8Rng, r: f32| {
            [
                rng.random_range(cam.x_min + r..cam.x_max() - r),
                rng.random_range(cam.y_min() + r..cam.y_max - r),
            ]
        };
        let dist =
            |a: [f32; 2], b: [f32; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        for _ in 0..PLACEMENT_ATTEMPTS {
            let mut bowls: Vec<[f32; 2]> = Vec::new();
            let mut ok = true;
            for _ in 0..3 {
                let p = in_range(rng, rb);
                if bowls.iter().any(|q| dist(p, *q) < 2.0 * rb + SPAWN_MARGIN) {
                    ok = false;
                    break;
                }
                bowls.push(p);
            }
            if !ok {
                continue;
            }
            let mut placed: Vec<([f32; 2], f32)> = Vec::new();
            let mut letter_z = Vec::new();
            for m in letters {
                let rl = m.radius_xy;
                let on_bowl = task.init == InitMode::AllowOverlap && rng.random_bool(AO_ON_BOWL);
                let (p, z) = if on_bowl {
                    let b = bowls[rng.random_range(0..3)];
                    let a = rng.random_range(0.0..std::f32::consts::TAU);
                    let r = rng.random_range(0.0..AO_BOWL_OFFSET);
                    ([b[0] + r * a.cos(), b[1] + r * a.sin()], bowl_top)
                } else {
                    (in_range(rng, rl), 0.0)
                };
                let inside = p[0] > cam.x_min + rl
                    && p[0] < cam.x_max() - rl
                    && p[1] > cam.y_min() + rl
                    && p[1] < cam.y_max - rl;
                let clear_of_letters = placed
                    .iter()
                    .all(|(q, rq)| dist(p, *q) >= rl + rq + SPAWN_MARGIN);
                // A letter on the table must not start inside a (fixed) bowl;
                // one over a bowl starts above every rim and falls.
                let clear_of_bowls =
                    on_bowl || bowls.iter().all(|q| dist(p, *q) >= rl + rb + SPAWN_MARGIN);
                if !(inside && clear_of_letters && clear_of_bowls) {
                    ok = false;
                    break;
                }
                placed.push((p, rl));
                letter_z.push(z);
            }
            if !ok {
                continue;
            }
            // Never start with the task already (nearly) done.
            let near = |l: usize, b: usize, r: f32| dist(placed[l].0, bowls[b]) < r + 0.02;
            let done = match task.task {
                TaskKind::ShortHorizon => {
                    let (l, b) = (
                        goal.pick.unwrap_or(0) as usize,
                        goal.place.unwrap_or(3) as usize - 3,
                    );
                    near(l, b, self.settings.sh_success_radius_m)
                }
                TaskKind::LongHorizon => (0..3).all(|l| {
                    let b = bowl_colours
                        .iter()
                        .position(|c| *c == letter_colours[l])
                        .unwrap_or(l);
                    near(l, b, self.settings.lh_success_radius_m)
                }),
            };
            if done {
                continue;
            }
            let mut yaw = || rng.random_range(0.0..std::f32::consts::TAU);
            return Ok(Layout {
                letters: placed.iter().map(|(p, _)| (*p, yaw())).collect(),
                bowls: bowls.iter().map(|p| (*p, yaw())).collect(),
                letter_z,
            });
        }
        Err(SimError::Placement(format!(
            "no layout found in {PLACEMENT_ATTEMPTS} tries; the workspace is too small for the objects at these scales"
        )))
    }

    /// Renders the scene and collects the ground truth.
    fn observe(&self, ep: &mut Episode) -> SimObservation {
        let mut frame = Frame::new(self.camera);
        for (i, o) in ep.objects.iter().enumerate() {
            let pose = *ep.world.bodies[o.body].position();
            frame.draw(&o.model, &pose, o.colour.rgb, (i + 1) as u8);
        }
        let mut objects = Vec::with_capacity(ep.objects.len());
        let mut centres = Vec::with_capacity(ep.objects.len());
        let footprints = frame.footprints(ep.objects.len());
        for (i, o) in ep.objects.iter().enumerate() {
            let t = ep.world.bodies[o.body].translation();
            let (centre, bbox) = footprints[i].unwrap_or_else(|| {
                let (u, v) = self.camera.to_pixel(t.x, t.y);
                let p = Point { x: u, y: v };
                (p, explorllm_api::BBox { min: p, max: p })
            });
            centres.push(centre);
            objects.push(ObjectTruth {
                label: o.label(),
                kind: o.kind,
                name: match o.kind {
                    ObjectKind::Letter => o.model.name.to_string(),
                    ObjectKind::Bowl => "bowl".to_string(),
                },
                color: o.colour.name.to_string(),
                centre,
                bbox,
                position: [t.x, t.y, t.z],
                in_hand: ep.held.map(|h| h.index) == Some(i),
            });
        }
        ep.centres = centres;
        ep.mask = frame.mask.clone();
        self.add_noise(ep, &mut frame);
        let (image, mask) = frame.into_image();
        SimObservation {
            image,
            mask,
            objects,
            holding: ep.held.map(|h| h.index as u32),
            instruction: ep.instruction.clone(),
            goal: ep.goal,
            step: ep.step,
        }
    }

    fn add_noise(&self, ep: &mut Episode, frame: &mut Frame) {
        let s = &self.settings;
        if s.depth_noise_m > 0.0
            && let Ok(n) = Normal::new(0.0f32, s.depth_noise_m)
        {
            for d in &mut frame.depth {
                *d += n.sample(&mut ep.noise);
            }
        }
        if s.colour_jitter > 0.0 || s.colour_noise > 0.0 {
            let n = Normal::new(0.0f32, s.colour_noise.max(f32::MIN_POSITIVE)).ok();
            for px in frame.rgb.chunks_exact_mut(3) {
                for (k, c) in px.iter_mut().enumerate() {
                    let mut v = *c as f32 * ep.gain[k];
                    if s.colour_noise > 0.0
                        && let Some(n) = &n
                    {
                        v += n.sample(&mut ep.noise);
                    }
                    *c = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }

    /// Looks under a footprint centred at world `(x, y)` the way the
    /// suction cup would: one downward ray per footprint cell.
    pub fn probe(&self, x: f32, y: f32) -> Option<SuctionProbe> {
        let ep = self.episode.as_ref()?;
        Some(probe(ep, &self.settings, x, y))
    }

    /// Executes one primitive (see [`SimBackend::step`]).
    pub fn step_episode(&mut self, action: &SimAction) -> Result<StepResult, SimError> {
        let (x_px, y_px) = (action.position.x, action.position.y);
        if !x_px.is_finite() || !y_px.is_finite() {
            return Err(SimError::NonFiniteAction { x: x_px, y: y_px });
        }
        let cap = self.settle_cap();
        let settings = self.settings.clone();
        let cam = self.camera;
        let ep = self.episode.as_mut().ok_or_else(|| {
            SimError::NoEpisode("step called before reset; call reset first".into())
        })?;
        if ep.done {
            return Err(SimError::NoEpisode(
                "the episode is over (success or step limit); call reset to start another".into(),
            ));
        }
        let (w, h) = (cam.width as f32, cam.height as f32);
        let px = Point {
            x: x_px.clamp(0.0, w),
            y: y_px.clamp(0.0, h),
        };
        let clipped = px.x != x_px || px.y != y_px;
        let (wx, wy) = cam.to_world(px.x, px.y);

        // The object the action aims at, as the agent saw the scene.
        let under = {
            let c = (px.x.floor() as usize).min(cam.width as usize - 1);
            let r = (px.y.floor() as usize).min(cam.height as usize - 1);
            ep.mask
                .get(r * cam.width as usize + c)
                .copied()
                .unwrap_or(0)
        };
        let nearest = |filter: &dyn Fn(usize) -> bool| {
            (0..ep.objects.len())
                .filter(|i| filter(*i))
                .min_by(|a, b| {
                    let d = |i: usize| {
                        (ep.centres[i].x - px.x).powi(2) + (ep.centres[i].y - px.y).powi(2)
                    };
                    d(*a).total_cmp(&d(*b))
                })
                .unwrap_or(0)
        };
        let pick_target = if under > 0 {
            under as usize - 1
        } else {
            nearest(&|_| true)
        };
        let place_target = nearest(&|i| ep.objects[i].kind == ObjectKind::Bowl);
        let dist_to =
            |i: usize| ((ep.centres[i].x - px.x).powi(2) + (ep.centres[i].y - px.y).powi(2)).sqrt();
        let dist_pick = ep.goal.pick.map(|i| dist_to(i as usize)).unwrap_or(0.0);
        let dist_place = ep.goal.place.map(|i| dist_to(i as usize)).unwrap_or(0.0);

        let held_before = ep.held;
        let mut attached = false;
        let mut substeps = 0u32;
        let mut fraction = 0.0f32;
        let wrong_primitive = match action.primitive {
            Primitive::Pick => held_before.is_some(),
            Primitive::Place => held_before.is_none(),
        };
        if !wrong_primitive {
            match action.primitive {
                Primitive::Pick => {
                    let p = probe(ep, &settings, wx, wy);
                    fraction = p.fraction;
                    if let Some(i) = p.object
                        && ep.objects[i].kind == ObjectKind::Letter
                        && p.fraction > settings.suction_threshold
                    {
                        attach(
                            ep,
                            i,
                            Vector::new(wx, wy, p.contact_z),
                            settings.lift_height_m,
                        );
                        attached = true;
                        substeps = settle(ep, cap);
                    }
                }
                Primitive::Place => {
                    release(ep, wx, wy, settings.lift_height_m);
                    substeps = settle(ep, cap);
                }
            }
        }
        ep.step += 1;

        // Task state after the step.
        let in_bowl = |ep: &Episode, l: usize, b: usize, r: f32| {
            if ep.held.map(|h| h.index) == Some(l) {
                return false;
            }
            let a = ep.world.bodies[ep.objects[l].body].translation();
            let c = ep.world.bodies[ep.objects[b].body].translation();
            ((a.x - c.x).powi(2) + (a.y - c.y).powi(2)).sqrt() < r
        };
        let own_bowl = |ep: &Episode, l: usize| {
            (3..ep.objects.len())
                .find(|b| ep.objects[*b].colour.name == ep.objects[l].colour.name)
                .unwrap_or(3)
        };
        let kind = ep.task.task;
        let (success, letters_out) = match kind {
            TaskKind::ShortHorizon => {
                let (l, b) = (
                    ep.goal.pick.unwrap_or(0) as usize,
                    ep.goal.place.unwrap_or(3) as usize,
                );
                (in_bowl(ep, l, b, settings.sh_success_radius_m), 0)
            }
            TaskKind::LongHorizon => {
                let out = (0..3)
                    .filter(|l| !in_bowl(ep, *l, own_bowl(ep, *l), settings.lh_success_radius_m))
                    .count();
                (out == 0, out)
            }
        };

        // Reward and error classification.
        let mut shaped;
        let error;
        match kind {
            TaskKind::ShortHorizon => {
                let goal_letter = ep.goal.pick.unwrap_or(0) as usize;
                let goal_bowl = ep.goal.place.unwrap_or(3) as usize;
                if wrong_primitive {
                    shaped = task::WRONG_PRIMITIVE_PENALTY;
                    error = StepError::HighLevel;
                } else if action.primitive == Primitive::Pick {
                    shaped =
                        task::sh_pick_reward(dist_pick, attached, settings.failed_pick_penalty);
                    error = if pick_target != goal_letter {
                        StepError::HighLevel
                    } else if !attached {
                        StepError::LowLevel
                    } else {
                        StepError::None
                    };
                } else {
                    shaped = task::sh_place_reward(dist_place);
                    let held_letter = held_before.map(|h| h.index).unwrap_or(usize::MAX);
                    error = if held_letter != goal_letter || place_target != goal_bowl {
                        StepError::HighLevel
                    } else if !success {
                        StepError::LowLevel
                    } else {
                        StepError::None
                    };
                }
            }
            TaskKind::LongHorizon => {
                shaped = task::lh_reward(letters_out);
                error = if wrong_primitive {
                    StepError::HighLevel
                } else if action.primitive == Primitive::Pick {
                    let t = pick_target;
                    if ep.objects[t].kind != ObjectKind::Letter {
                        StepError::HighLevel
                    } else if !attached {
                        StepError::LowLevel
                    } else {
                        StepError::None
                    }
                } else {
                    let l = held_before.map(|h| h.index).unwrap_or(0);
                    if ep.objects[place_target].colour.name != ep.objects[l].colour.name {
                        StepError::HighLevel
                    } else if !in_bowl(ep, l, place_target, settings.lh_success_radius_m) {
                        StepError::LowLevel
                    } else {
                        StepError::None
                    }
                };
            }
        }
        let sparse = if success { task::SUCCESS_REWARD } else { 0.0 };
        if success {
            shaped += task::SUCCESS_REWARD;
        }
        let truncated = !success && ep.step >= ep.task.max_steps;
        ep.done = success || truncated;
        let observation = self.observe_current();
        let reward = match settings.reward {
            RewardMode::Shaped => shaped,
            RewardMode::Sparse => sparse,
        };
        Ok(StepResult {
            observation,
            reward,
            terminated: success,
            truncated,
            info: StepInfo {
                shaped_reward: shaped,
                sparse_reward: sparse,
                success,
                error,
                clipped,
                attached,
                metrics: vec![
                    Metric::new("substeps", substeps as f64),
                    Metric::new("suction_fraction", fraction as f64),
                ],
            },
        })
    }

    fn observe_current(&mut self) -> SimObservation {
        let mut ep = self.episode.take().expect("an episode is running");
        let obs = self.observe(&mut ep);
        self.episode = Some(ep);
        obs
    }
}

/// Where reset puts things: letters (xy, yaw), bowls (xy, yaw), and the
/// height each letter's bottom starts at.
struct Layout {
    letters: Vec<([f32; 2], f32)>,
    bowls: Vec<([f32; 2], f32)>,
    letter_z: Vec<f32>,
}

fn probe(ep: &Episode, s: &SimSettings, x: f32, y: f32) -> SuctionProbe {
    let n = s.suction_grid as usize;
    let w = s.suction_window_m;
    let mut hits: Vec<(u128, f32)> = Vec::with_capacity(n * n);
    let exclude = ep.held.map(|h| ep.objects[h.index].body);
    let mut filter = QueryFilter::default();
    if let Some(b) = exclude {
        filter = filter.exclude_rigid_body(b);
    }
    let qp = ep.world.query_pipeline_with_filter(filter);
    for i in 0..n {
        for j in 0..n {
            let px = x + ((i as f32 + 0.5) / n as f32 - 0.5) * w;
            let py = y + ((j as f32 + 0.5) / n as f32 - 0.5) * w;
            let ray = Ray::new(Vector::new(px, py, RAY_TOP), Vector::new(0.0, 0.0, -1.0));
            if let Some((c, toi)) = qp.cast_ray(&ray, 2.0 * RAY_TOP, true) {
                hits.push((ep.world.colliders[c].user_data, RAY_TOP - toi));
            }
        }
    }
    let Some(&(owner, top)) = hits.iter().max_by(|a, b| a.1.total_cmp(&b.1)) else {
        return SuctionProbe {
            object: None,
            contact_z: 0.0,
            fraction: 0.0,
        };
    };
    let resting = hits
        .iter()
        .filter(|(o, z)| *o == owner && *z >= top - s.suction_tolerance_m)
        .count();
    SuctionProbe {
        object: (owner != TABLE_ID).then_some(owner as usize),
        contact_z: top,
        fraction: resting as f32 / (n * n) as f32,
    }
}

/// Suction on: the letter becomes kinematic and is lifted with the tip.
fn attach(ep: &mut Episode, index: usize, tip: Vector, lift: f32) {
    let body = ep.objects[index].body;
    let b = &mut ep.world.bodies[body];
    let pose = *b.position();
    let offset = Pose::from_parts(pose.translation - tip, pose.rotation);
    b.set_body_type(RigidBodyType::KinematicPositionBased, true);
    b.set_linvel(Vector::ZERO, false);
    b.set_angvel(Vector::ZERO, false);
    let lifted = Pose::from_parts(
        Vector::new(tip.x, tip.y, lift) + offset.translation,
        offset.rotation,
    );
    b.set_position(lifted, true);
    ep.held = Some(Held { index, offset });
    wake_near(ep, index, pose.translation);
}

/// Wakes the letters that may touch letter `index` at (or coming from)
/// `at`: those whose footprints overlap its own. Everything else stays
/// asleep, so settling costs only what moves.
fn wake_near(ep: &mut Episode, index: usize, at: Vector) {
    let r = ep.objects[index].model.radius_xy;
    for (i, o) in ep.objects.iter().enumerate() {
        if i == index || o.kind != ObjectKind::Letter {
            continue;
        }
        let b = &mut ep.world.bodies[o.body];
        let t = b.translation();
        if ((t.x - at.x).powi(2) + (t.y - at.y).powi(2)).sqrt()
            < r + o.model.radius_xy + SPAWN_MARGIN
        {
            b.wake_up(true);
        }
    }
}

/// Moves the held letter above `(x, y)`, lowers it until it touches
/// something (or the floor), releases it.
fn release(ep: &mut Episode, x: f32, y: f32, lift: f32) {
    let Some(held) = ep.held.take() else { return };
    let o = &ep.objects[held.index];
    let (body, collider) = (o.body, o.collider);
    let above = Pose::from_parts(
        Vector::new(x, y, lift) + held.offset.translation,
        held.offset.rotation,
    );
    ep.world.bodies[body].set_position(above, false);
    ep.world.colliders[collider].set_position(above);
    let shape = ep.world.colliders[collider].shared_shape().clone();
    let filter = QueryFilter::default().exclude_rigid_body(body);
    let drop = ep
        .world
        .cast_shape(
            &above,
            Vector::new(0.0, 0.0, -1.0),
            shape.as_ref(),
            ShapeCastOptions::with_max_time_of_impact(2.0 * lift),
            filter,
        )
        .map(|(_, hit)| hit.time_of_impact)
        .unwrap_or(0.0);
    let placed = Pose::from_parts(
        above.translation - Vector::new(0.0, 0.0, (drop - DROP_GAP).max(0.0)),
        above.rotation,
    );
    let b = &mut ep.world.bodies[body];
    b.set_body_type(RigidBodyType::Dynamic, true);
    b.set_position(placed, true);
    b.set_linvel(Vector::ZERO, true);
    b.set_angvel(Vector::ZERO, true);
    wake_near(ep, held.index, placed.translation);
}

/// Steps physics until every letter rests (or `cap` substeps); returns the
/// substeps taken. Resting letters are put to sleep.
fn settle(ep: &mut Episode, cap: u32) -> u32 {
    let letters: Vec<RigidBodyHandle> = ep
        .objects
        .iter()
        .filter(|o| o.kind == ObjectKind::Letter)
        .map(|o| o.body)
        .collect();
    let mut calm = 0;
    for n in 1..=cap {
        ep.world.step();
        let moving = letters.iter().any(|h| {
            let b = &ep.world.bodies[*h];
            b.is_dynamic()
                && !b.is_sleeping()
                && (b.linvel().length() > REST_LINEAR || b.angvel().length() > REST_ANGULAR)
        });
        if moving {
            calm = 0;
        } else {
            calm += 1;
            if calm >= REST_SUBSTEPS {
                for h in &letters {
                    let b = &mut ep.world.bodies[*h];
                    if b.is_dynamic() {
                        b.sleep();
                    }
                }
                return n;
            }
        }
    }
    cap
}

impl SimBackend for RapierTabletop {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "rapier-tabletop".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description:
                "Native rapier3d tabletop: Ravens letters and bowls, suction tool, rasterised RGB-D"
                    .into(),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        let s = SimSettings::from_toml(settings)?;
        *self = RapierTabletop::with_settings(s)?;
        Ok(())
    }

    fn reset(&mut self, seed: u64, task: &TaskConfig) -> Result<SimObservation, PluginError> {
        Ok(self.reset_episode(seed, task)?)
    }

    fn step(&mut self, action: &SimAction) -> Result<StepResult, PluginError> {
        Ok(self.step_episode(action)?)
    }
}
