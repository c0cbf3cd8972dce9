//! `explorllm qmap`: what a trained SAC agent believes about the pick
//! residual, drawn over the object's crop.
//!
//! For the first step of each evaluation episode (the same scenes as
//! `explorllm eval` with the same seed), or with `after_places = N` for the
//! scene after the deterministic actor's N-th good place in it (the later
//! grasps of the long task, among moved letters and filled bowls), it takes
//! the actor's deterministic
//! action, keeps its primitive and object, and sweeps the two residual
//! components over a grid covering the whole residual range. At every grid
//! point it records the critic's `min(Q₁, Q₂)` and whether the suction cup
//! would hold there. With the built-in tabletop that answer is exact: a
//! second simulator replays the scene from its seed and runs its own
//! suction probe at the point. Other simulators get an estimate from the
//! crop's height channel with the tabletop's footprint rule
//! (`suction_grid`² samples over `suction_window_m`, more than
//! `suction_threshold` of them within `suction_tolerance_m` of the highest
//! one). One PNG per episode shows the
//! crop, the Q map and the graspable region with the actor's mode, its
//! one-σ box and the critic's best residual marked; the summary says per
//! letter how often the mode and the critic's best point are graspable.
//!
//! The best point over the whole grid can lie where the run never picked,
//! so its Q is an extrapolation (`explorllm grasp-fit --spread-px` shows
//! a critic fitted only near the crop's centre whose whole-grid best never
//! holds). The local measure takes the best grid point within `local_px`
//! of the mode instead, beside the share of those points that hold (the
//! local chance): whether the critic ranks the residuals the actor samples.
//!
//! This is how the O's failure mode shows itself: a ring of high Q around
//! the hole, and the deterministic action in the hole.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use explorllm_api::{CROP_SIZE, NUM_OBJECTS, ObjectKind, Primitive, RESIDUAL_PX, RgbdImage};
use plotters::prelude::*;
use serde::Serialize;

use crate::checkpoint;
use crate::config::{ExperimentConfig, InitName, PluginSection, TaskName};
use crate::error::{Error, Result};
use crate::eval::DetectorChoice;
use crate::plugins::{PluginSpec, Registry};
use crate::rng::derive_seed;
use crate::train::{LoopState, build_env, eval_task};

/// One `explorllm qmap` request.
#[derive(Debug, Clone, PartialEq)]
pub struct QmapRequest {
    /// Task of the scenes.
    pub task: TaskName,
    /// NO or AO.
    pub init: InitName,
    /// Scenes (evaluation episodes) to probe.
    pub episodes: u32,
    /// Detector of the scenes.
    pub detector: DetectorChoice,
    /// Evaluation seed (the scenes of `explorllm eval --seed`).
    pub seed: u64,
    /// Grid points per residual axis (odd, so the centre is on the grid).
    pub grid: u32,
    /// Probe the scene after this many good places of the deterministic
    /// actor in the episode (0: the first scene). Episodes that end or run
    /// out of steps before it are skipped.
    pub after_places: u32,
    /// Radius, px, of the neighbourhood of the mode in which the critic's
    /// local best point is taken (> 0). The whole grid's best point lies
    /// where the run may have no picks at all, so its Q is extrapolated;
    /// the local best says whether the critic ranks the residuals the
    /// actor actually samples.
    pub local_px: f32,
    /// Folder for the PNGs and `qmap.jsonl`.
    pub out: PathBuf,
}

/// What was found in one scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QmapScene {
    /// Evaluation episode index.
    pub episode: u32,
    /// Episode step of the probed scene (0 with `after_places = 0`).
    pub step: u32,
    /// Name of the object the actor picks (its deterministic choice).
    pub object: String,
    /// True when the actor's choice is a pick of the instruction's letter
    /// (SH), or of any letter not yet in its bowl (LH, whose next pick may
    /// be any of those).
    pub right_pick: bool,
    /// The actor's deterministic residual, pixels (x, y).
    pub mode_px: [f32; 2],
    /// The actor's σ on the residual, pixels, linearised at the mode.
    pub sigma_px: [f32; 2],
    /// The grid residual with the highest `min(Q₁, Q₂)`, pixels.
    pub best_q_px: [f32; 2],
    /// `min(Q₁, Q₂)` of the deterministic action.
    pub q_mode: f32,
    /// The highest `min(Q₁, Q₂)` on the grid.
    pub q_best: f32,
    /// The lowest `min(Q₁, Q₂)` on the grid.
    pub q_worst: f32,
    /// Whether the cup would hold at the mode (estimated from the crop).
    pub mode_graspable: bool,
    /// Whether the cup would hold at the critic's best residual.
    pub best_graspable: bool,
    /// The grid residual with the highest `min(Q₁, Q₂)` within
    /// `local_px` of the mode (the nearest grid point when none is that
    /// close), pixels.
    pub local_best_px: [f32; 2],
    /// Whether the cup would hold there.
    pub local_best_graspable: bool,
    /// Fraction of the grid points within `local_px` of the mode where the
    /// cup would hold: what a point drawn near the mode achieves.
    pub local_graspable_fraction: f32,
    /// With a hold head (`pick_hold_coef`) or a grasp critic
    /// (`grasp_critic_coef`): whether the cup would hold at the grid
    /// residual it rates likeliest to hold.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_best_graspable: Option<bool>,
    /// The same within `local_px` of the mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_local_best_graspable: Option<bool>,
    /// Fraction of the grid where the cup would hold.
    pub graspable_fraction: f32,
    /// The PNG written.
    pub png: String,
}

/// Per letter: scenes, and how often the mode and the best point hold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QmapLetter {
    /// Letter (object name).
    pub object: String,
    /// Scenes in which the actor picked it.
    pub scenes: u32,
    /// Fraction of them in which the mode is graspable.
    pub mode_graspable: f64,
    /// Fraction in which the critic's best grid point is graspable.
    pub best_graspable: f64,
    /// Fraction in which the critic's best grid point near the mode is graspable.
    pub local_best_graspable: f64,
    /// Mean share of the grid points near the mode that are graspable (local chance).
    pub local_chance: f64,
    /// With a hold head or a grasp critic: fraction in which its likeliest grid point is graspable.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_best_graspable: Option<f64>,
    /// The same within `local_px` of the mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_local_best_graspable: Option<f64>,
    /// Mean σ of the residual (both axes), pixels.
    pub mean_sigma_px: f64,
    /// Mean distance of the mode from the detected centre, pixels.
    pub mean_mode_radius_px: f64,
    /// Mean distance of the critic's best point from the centre, pixels.
    pub mean_best_radius_px: f64,
}

/// The summary `explorllm qmap` prints as its last line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QmapReport {
    /// The checkpoint probed.
    pub checkpoint: String,
    /// Its training step.
    pub train_step: u64,
    /// Good places of the actor before each probed scene.
    pub after_places: u32,
    /// Scenes probed.
    pub scenes: u32,
    /// Episodes skipped: they ended, or ran out of steps, before
    /// `after_places` good places.
    pub skipped: u32,
    /// Scenes whose first action is a pick of the instruction's letter.
    pub right_picks: u32,
    /// Per letter, over the right picks.
    pub per_letter: Vec<QmapLetter>,
    /// Where "holds" comes from: `simulator` (the built-in tabletop's own
    /// suction probe on a replay of the scene) or `crop-estimate`.
    pub grasp_source: String,
    /// The folder written.
    pub out: String,
}

/// The simulator's suction rule, from its settings (defaults when the
/// simulator is not the built-in tabletop, whose rule this mirrors).
#[derive(Debug, Clone, Copy)]
struct Suction {
    pixel_m: f32,
    window_m: f32,
    grid: u32,
    threshold: f32,
    tolerance_m: f32,
}

/// The run's tabletop settings (defaults for a Wasm simulator, whose
/// settings are its own business).
fn sim_settings(config: &ExperimentConfig) -> Result<explorllm_sim::SimSettings> {
    let text = match &config.sim.plugin {
        PluginSpec::Builtin(_) => config.sim.settings_text(&[]),
        PluginSpec::Wasm(_) => String::new(),
    };
    explorllm_sim::SimSettings::from_toml(&text)
        .map_err(|e| Error::Usage(format!("the run's [sim] settings: {e}")))
}

impl Suction {
    fn of(s: &explorllm_sim::SimSettings) -> Suction {
        Suction {
            pixel_m: explorllm_sim::config::Camera::of(s.preset).pixel,
            window_m: s.suction_window_m,
            grid: s.suction_grid,
            threshold: s.suction_threshold,
            tolerance_m: s.suction_tolerance_m,
        }
    }

    /// Would the cup hold with its centre at crop point `(u, v)` (crop
    /// pixels, fractional)? Samples outside the crop read the table.
    fn holds(&self, crop: &RgbdImage, u: f32, v: f32) -> bool {
        let n = self.grid.max(1) as usize;
        let w_px = self.window_m / self.pixel_m;
        let mut heights = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let x = u + ((i as f32 + 0.5) / n as f32 - 0.5) * w_px;
                let y = v + ((j as f32 + 0.5) / n as f32 - 0.5) * w_px;
                let (cx, cy) = (x.floor() as i64, y.floor() as i64);
                let inside = (0..i64::from(crop.width)).contains(&cx)
                    && (0..i64::from(crop.height)).contains(&cy);
                heights.push(if inside {
                    crop.depth[(cy * i64::from(crop.width) + cx) as usize]
                } else {
                    0.0
                });
            }
        }
        let top = heights.iter().copied().fold(0.0f32, f32::max);
        // Nothing in the footprint stands above the table: the cup meets the table.
        if top <= self.tolerance_m {
            return false;
        }
        let resting = heights
            .iter()
            .filter(|&&h| h >= top - self.tolerance_m)
            .count();
        resting as f32 / (n * n) as f32 > self.threshold
    }
}

/// Answers where the suction cup would hold on a detected object.
///
/// With the built-in tabletop, a second copy of the simulator replays each
/// scene (reset is a function of the seed) and runs its own suction probe:
/// the answer is exact. Other simulators get the estimate from the crop's
/// height channel with the tabletop's footprint rule ([`Suction`]).
pub(crate) struct GraspOracle {
    twin: Option<explorllm_sim::RapierTabletop>,
    suction: Suction,
    what: &'static str,
}

impl GraspOracle {
    /// The oracle for the run's simulator; `what` names the command in errors.
    pub(crate) fn new(config: &ExperimentConfig, what: &'static str) -> Result<GraspOracle> {
        let settings = sim_settings(config)?;
        let suction = Suction::of(&settings);
        let twin = match &config.sim.plugin {
            PluginSpec::Builtin(name) if name == "rapier-tabletop" => Some(
                explorllm_sim::RapierTabletop::with_settings(settings)
                    .map_err(|e| Error::Usage(format!("the simulator for {what}: {e}")))?,
            ),
            _ => None,
        };
        Ok(GraspOracle {
            twin,
            suction,
            what,
        })
    }

    /// Replays the scene of `seed` (call it after the environment's reset
    /// with the same seed and task).
    pub(crate) fn reset(&mut self, seed: u64, task: &explorllm_api::TaskConfig) -> Result<()> {
        if let Some(t) = self.twin.as_mut() {
            t.reset_episode(seed, task)
                .map_err(|e| Error::Usage(format!("the simulator for {}: {e}", self.what)))?;
        }
        Ok(())
    }

    /// Would a pick of slot `obj` at residual `(rx, ry)` px from its
    /// detected centre hold? Suction attaches only to letters.
    pub(crate) fn holds(
        &self,
        perceived: &explorllm_perception::Perceived,
        obj: usize,
        rx: f32,
        ry: f32,
    ) -> bool {
        if perceived.objects[obj].kind != ObjectKind::Letter {
            return false;
        }
        let centre = perceived.objects[obj].centre;
        match self.twin.as_ref() {
            Some(t) => {
                let (wx, wy) = t.camera().to_world(centre.x + rx, centre.y + ry);
                t.probe(wx, wy).is_some_and(|p| {
                    p.object == Some(obj) && p.fraction > t.settings().suction_threshold
                })
            }
            None => {
                let (ox, oy) = perceived.crop_origins[obj];
                self.suction.holds(
                    &perceived.crops[obj],
                    centre.x + rx - ox as f32,
                    centre.y + ry - oy as f32,
                )
            }
        }
    }

    /// Replays one step of the episode on the twin. The twin must reach
    /// the same outcome as the episode's simulator (`seen`); a different
    /// one means the replay diverged and its answers would be wrong.
    pub(crate) fn step(
        &mut self,
        action: &explorllm_api::SimAction,
        seen: &explorllm_api::StepResult,
        step: u32,
    ) -> Result<()> {
        let Some(t) = self.twin.as_mut() else {
            return Ok(());
        };
        let r = t
            .step_episode(action)
            .map_err(|e| Error::Usage(format!("the simulator for {}: {e}", self.what)))?;
        if r.info.attached != seen.info.attached
            || r.info.error != seen.info.error
            || r.observation.holding != seen.observation.holding
        {
            return Err(Error::Usage(format!(
                "{}: the replay of the scene diverged from the episode at step {step} \
                 (attached {} / {}, error {:?} / {:?}); the simulator is not deterministic \
                 across instances, so probe the first scene only (after-places 0)",
                self.what, r.info.attached, seen.info.attached, r.info.error, seen.info.error
            )));
        }
        Ok(())
    }

    /// `simulator` (exact) or `crop-estimate`.
    pub(crate) fn source(&self) -> &'static str {
        if self.twin.is_some() {
            "simulator"
        } else {
            "crop-estimate"
        }
    }
}

fn png_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::io(
        "cannot draw the Q map",
        path,
        std::io::Error::other(e.to_string()),
    )
}

/// Colour of `t ∈ [0, 1]` on a blue–white–red diverging ramp.
fn diverging(t: f32) -> (f32, f32, f32) {
    let t = t.clamp(0.0, 1.0);
    if t < 0.5 {
        let s = t / 0.5;
        (40.0 + 215.0 * s, 70.0 + 185.0 * s, 200.0 + 55.0 * s)
    } else {
        let s = (t - 0.5) / 0.5;
        (255.0, 255.0 - 200.0 * s, 255.0 - 215.0 * s)
    }
}

/// An overlay cell: RGB colour (0–255 each) and opacity.
type Cell = Option<((f32, f32, f32), f32)>;

struct Panel<'a> {
    crop: &'a RgbdImage,
    /// Per grid cell the overlay, if any.
    cells: Vec<Cell>,
    title: String,
}

/// Draws the panels side by side; `to_crop` maps a residual (px) to a crop
/// point, `marks` = (mode, σ box corners, best).
#[allow(clippy::too_many_arguments)]
fn draw(
    path: &Path,
    panels: &[Panel<'_>],
    grid: usize,
    to_crop: &dyn Fn(f32, f32) -> (f32, f32),
    mode: [f32; 2],
    sigma_box: [[f32; 2]; 2],
    best: [f32; 2],
    caption: &str,
) -> Result<()> {
    crate::plot::ensure_font();
    let scale = 10u32;
    let side = CROP_SIZE as u32 * scale;
    let gap = 12u32;
    let top = 46u32;
    let width = panels.len() as u32 * (side + gap) + gap;
    let root = BitMapBackend::new(path, (width, side + top + 8)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| png_err(path, e))?;
    let step = 2.0 * RESIDUAL_PX / (grid - 1) as f32;
    for (k, p) in panels.iter().enumerate() {
        let x0 = (gap + k as u32 * (side + gap)) as i32;
        let y0 = top as i32;
        let s = scale as f32;
        for y in 0..p.crop.height {
            for x in 0..p.crop.width {
                let i = (y * p.crop.width + x) as usize * 3;
                let grey = |c: u8| (f32::from(c) * 0.6 + 40.0) as u8;
                let c = RGBColor(
                    grey(p.crop.rgb[i]),
                    grey(p.crop.rgb[i + 1]),
                    grey(p.crop.rgb[i + 2]),
                );
                let (px, py) = (x0 + (x * scale) as i32, y0 + (y * scale) as i32);
                root.draw(&Rectangle::new(
                    [(px, py), (px + scale as i32, py + scale as i32)],
                    c.filled(),
                ))
                .map_err(|e| png_err(path, e))?;
            }
        }
        for gy in 0..grid {
            for gx in 0..grid {
                let Some(((r, g, b), a)) = p.cells[gy * grid + gx] else {
                    continue;
                };
                let (rx, ry) = (
                    -RESIDUAL_PX + gx as f32 * step,
                    -RESIDUAL_PX + gy as f32 * step,
                );
                let (u, v) = to_crop(rx, ry);
                let half = step * s / 2.0;
                let (cx, cy) = (x0 as f32 + u * s, y0 as f32 + v * s);
                // Cells at the edge of the residual range are cut at the panel.
                let clip = |p: f32, lo: i32| (p as i32).clamp(lo, lo + side as i32);
                let c = RGBColor(r as u8, g as u8, b as u8).mix(f64::from(a));
                root.draw(&Rectangle::new(
                    [
                        (clip(cx - half, x0), clip(cy - half, y0)),
                        (clip(cx + half, x0), clip(cy + half, y0)),
                    ],
                    c.filled(),
                ))
                .map_err(|e| png_err(path, e))?;
            }
        }
        let at = |r: [f32; 2]| {
            let (u, v) = to_crop(r[0], r[1]);
            ((x0 as f32 + u * s) as i32, (y0 as f32 + v * s) as i32)
        };
        let (a, b) = (at(sigma_box[0]), at(sigma_box[1]));
        let cyan = RGBColor(0, 200, 255);
        root.draw(&Rectangle::new([a, b], cyan.stroke_width(2)))
            .map_err(|e| png_err(path, e))?;
        let (mx, my) = at(mode);
        for (p0, p1) in [((mx - 9, my), (mx + 9, my)), ((mx, my - 9), (mx, my + 9))] {
            root.draw(&PathElement::new(vec![p0, p1], cyan.stroke_width(3)))
                .map_err(|e| png_err(path, e))?;
        }
        let magenta = RGBColor(230, 0, 200);
        root.draw(&Circle::new(at(best), 8, magenta.stroke_width(3)))
            .map_err(|e| png_err(path, e))?;
        root.draw(&Rectangle::new(
            [(x0, y0), (x0 + side as i32, y0 + side as i32)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| png_err(path, e))?;
        root.draw(&Text::new(
            p.title.clone(),
            (x0, y0 - 18),
            ("sans-serif", 15).into_font().color(&BLACK),
        ))
        .map_err(|e| png_err(path, e))?;
    }
    root.draw(&Text::new(
        caption.to_string(),
        (gap as i32, 4),
        ("sans-serif", 15).into_font().color(&BLACK),
    ))
    .map_err(|e| png_err(path, e))?;
    root.present().map_err(|e| png_err(path, e))?;
    Ok(())
}

/// Refuses a config whose learner is not the built-in SAC, for `what` (a
/// command or option) that works on that learner's networks.
pub fn require_builtin_sac(config: &ExperimentConfig, what: &str) -> Result<()> {
    if config.algorithm.plugin != PluginSpec::Builtin("sac".into()) {
        return Err(Error::Usage(format!(
            "{what} works on the networks of the built-in SAC; this config's learner is `{}`",
            config.algorithm.plugin
        )));
    }
    Ok(())
}

/// The built-in SAC of a checkpoint, as the concrete type (its critics are
/// read, not only its actor); `what` names the command for the error.
pub fn trained_sac(
    config: &ExperimentConfig,
    c: &checkpoint::Loaded<LoopState>,
    what: &str,
) -> Result<explorllm_rl::Sac> {
    require_builtin_sac(config, what)?;
    let settings = crate::train::learner_settings(config);
    let mut sac = crate::builtins::sac_from_settings(&settings)
        .map_err(|e| Error::plugin(format!("builtin:sac ({what})"), e))?;
    explorllm_api::Algorithm::load_state(&mut sac, &c.learner)
        .map_err(|e| Error::plugin(format!("sac.load_state from {}", c.dir.display()), e))?;
    Ok(sac)
}

/// Probes the run or checkpoint at `source` (its learner must be the
/// built-in SAC) and writes the PNGs and `qmap.jsonl` into `req.out`.
pub fn qmap(source: &Path, registry: &Registry, req: &QmapRequest) -> Result<QmapReport> {
    crate::critic_select::check_grid(req.grid).map_err(|e| Error::Usage(format!("--{e}")))?;
    check_local_px(req.local_px)?;
    let dir = checkpoint::resolve(source)?;
    let c: checkpoint::Loaded<LoopState> = checkpoint::load(&dir)?;
    // The scenes of an evaluation: `[eval.sim_settings]` over the simulator's.
    let config = ExperimentConfig::parse(&c.config_toml, &dir.join(checkpoint::CONFIG_FILE))?
        .for_evaluation();
    let mut sac = trained_sac(&config, &c, "qmap")?;
    let detector: PluginSection = match req.detector {
        DetectorChoice::Gt => config.detector.clone(),
        DetectorChoice::Pixel => config.eval.detector.clone().ok_or_else(|| {
            Error::Usage(
                "--detector pixel needs an [eval.detector] section in the run's config".into(),
            )
        })?,
    };
    let task = eval_task(&config, req.task, req.init);
    let mut oracle = GraspOracle::new(&config, "qmap")?;
    let mut env = build_env(&config, registry, task.clone(), &detector)?;
    std::fs::create_dir_all(&req.out)
        .map_err(|e| Error::io("cannot create", req.out.clone(), e))?;
    let g = req.grid as usize;
    let step = 2.0 / (g - 1) as f32;
    let mut scenes = Vec::new();
    let mut skipped = 0u32;
    for k in 0..req.episodes {
        let scene_seed = derive_seed(req.seed, "eval-episode", u64::from(k));
        env.reset(scene_seed)?;
        oracle.reset(scene_seed, &task)?;
        let Some(at_step) = play_places(&mut sac, &mut env, &mut oracle, req.after_places)? else {
            skipped += 1;
            continue;
        };
        let perceived = env.perceived().clone();
        let goal = env.goal();
        let probe0 = sac
            .probe(&perceived.agent, &[])
            .map_err(|e| Error::plugin("sac.probe", e.into()))?;
        let mode: Vec<f32> = probe0.mu.iter().map(|m| m.tanh()).collect();
        let decoded = explorllm_perception::decode_action(&mode, &perceived)
            .map_err(|e| Error::Usage(format!("the actor's action does not decode: {e}")))?;
        let obj = decoded.object as usize;
        let mut actions = crate::critic_select::residual_grid(&mode, g);
        // The deterministic action rides along as the last row (rows are independent).
        actions.push(mode.clone());
        let p = sac
            .probe(&perceived.agent, &actions)
            .map_err(|e| Error::plugin("sac.probe", e.into()))?;
        let mut q: Vec<f32> = p.q1.iter().zip(&p.q2).map(|(a, b)| a.min(*b)).collect();
        let q_mode = q.pop().unwrap_or(f32::NAN);
        let crop = &perceived.crops[obj];
        let centre = perceived.objects[obj].centre;
        let (ox, oy) = perceived.crop_origins[obj];
        let to_crop = |rx: f32, ry: f32| (centre.x + rx - ox as f32, centre.y + ry - oy as f32);
        let holds = |rx: f32, ry: f32| oracle.holds(&perceived, obj, rx, ry);
        // A grid index's residual, px (row by row, x fastest).
        let px_of = |i: usize| {
            [
                (-1.0 + (i % g) as f32 * step) * RESIDUAL_PX,
                (-1.0 + (i / g) as f32 * step) * RESIDUAL_PX,
            ]
        };
        let grasp: Vec<bool> = (0..g * g)
            .map(|i| {
                let [rx, ry] = px_of(i);
                holds(rx, ry)
            })
            .collect();
        let (best_i, q_best) = q
            .iter()
            .copied()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f32::NAN));
        let q_worst = q.iter().copied().fold(f32::INFINITY, f32::min);
        let best_px = px_of(best_i);
        let (ix, iy) = (1 + NUM_OBJECTS, 2 + NUM_OBJECTS);
        let mode_px = [decoded.residual.x, decoded.residual.y];
        // σ in action units at the mode: d tanh(u)/du · σ.
        let sig = |j: usize| {
            let t = mode[j];
            (1.0 - t * t) * p.log_std[j].exp() * RESIDUAL_PX
        };
        let sigma_px = [sig(ix), sig(iy)];
        let squash_px = |j: usize, s: f32| (p.mu[j] + s * p.log_std[j].exp()).tanh() * RESIDUAL_PX;
        let sigma_box = [
            [squash_px(ix, -1.0), squash_px(iy, -1.0)],
            [squash_px(ix, 1.0), squash_px(iy, 1.0)],
        ];
        let mode_graspable = holds(mode_px[0], mode_px[1]);
        let best_graspable = grasp[best_i];
        let near = Neighbourhood::new(g, mode_px, req.local_px);
        let local_i = near.best(&q);
        let hold_local_best_graspable = (p.hold.len() >= g * g).then(|| grasp[near.best(&p.hold)]);
        let local_graspable_fraction = near.chance(&grasp) as f32;
        // The hold head's or the grasp critic's likeliest grid point (its last row is the mode's).
        let hold_best_graspable = p.hold[..p.hold.len().min(g * g)]
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| grasp[i]);
        let name = perceived.objects[obj].name.clone();
        let label = perceived.objects[obj]
            .label
            .replace(|c: char| !c.is_ascii_alphanumeric(), "-");
        // SH names the letter to pick; LH's next pick may be any letter
        // not yet in its bowl.
        let placed = env.placed_letters();
        let right_pick = decoded.primitive == Primitive::Pick
            && match goal.pick {
                Some(p) => p as usize == obj,
                None => {
                    perceived.objects[obj].kind == ObjectKind::Letter
                        && !placed.get(obj).copied().unwrap_or(false)
                }
            };
        let span = (q_best - q_worst).max(1e-6);
        let (png, at) = if req.after_places == 0 {
            (
                req.out.join(format!("episode{k}-{label}.png")),
                String::new(),
            )
        } else {
            (
                req.out
                    .join(format!("episode{k}-step{at_step}-{label}.png")),
                format!(" step {at_step}"),
            )
        };
        let caption = format!(
            "episode {k}{at}: {} {}; mode ({:+.1}, {:+.1}) px {}; best Q ({:+.1}, {:+.1}) px {}; σ ({:.1}, {:.1}) px",
            if decoded.primitive == Primitive::Pick {
                "pick"
            } else {
                "place on"
            },
            perceived.objects[obj].label,
            mode_px[0],
            mode_px[1],
            if mode_graspable { "holds" } else { "misses" },
            best_px[0],
            best_px[1],
            if best_graspable { "holds" } else { "misses" },
            sigma_px[0],
            sigma_px[1],
        );
        let panels = [
            Panel {
                crop,
                cells: vec![None; g * g],
                title: "crop (cross: mode, box: ±1σ, circle: best Q)".into(),
            },
            Panel {
                crop,
                cells: q
                    .iter()
                    .map(|&x| Some((diverging((x - q_worst) / span), 0.85)))
                    .collect(),
                title: format!("min(Q1, Q2): {q_worst:.2} (blue) to {q_best:.2} (red)"),
            },
            Panel {
                crop,
                cells: grasp
                    .iter()
                    .map(|&h| h.then_some(((40.0, 220.0, 60.0), 0.6)))
                    .collect(),
                title: "suction holds (green)".into(),
            },
        ];
        draw(
            &png, &panels, g, &to_crop, mode_px, sigma_box, best_px, &caption,
        )?;
        scenes.push(QmapScene {
            episode: k,
            step: at_step,
            object: name,
            right_pick,
            mode_px,
            sigma_px,
            best_q_px: best_px,
            q_mode,
            q_best,
            q_worst,
            mode_graspable,
            best_graspable,
            local_best_px: px_of(local_i),
            local_best_graspable: grasp[local_i],
            local_graspable_fraction,
            hold_best_graspable,
            hold_local_best_graspable,
            graspable_fraction: grasp.iter().filter(|&&h| h).count() as f32 / (g * g) as f32,
            png: png.display().to_string(),
        });
    }
    let jsonl = req.out.join("qmap.jsonl");
    let text: String = scenes
        .iter()
        .map(|s| serde_json::to_string(s).map(|l| l + "\n"))
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| Error::Usage(format!("cannot serialise the Q-map scenes: {e}")))?;
    std::fs::write(&jsonl, text).map_err(|e| Error::io("cannot write", jsonl, e))?;
    Ok(QmapReport {
        checkpoint: dir.display().to_string(),
        train_step: c.loop_state.step,
        after_places: req.after_places,
        scenes: scenes.len() as u32,
        skipped,
        right_picks: scenes.iter().filter(|s| s.right_pick).count() as u32,
        per_letter: per_letter(&scenes),
        grasp_source: oracle.source().into(),
        out: req.out.display().to_string(),
    })
}

/// Plays the deterministic actor from the episode's first scene until
/// `places` good places (a place whose step has no error), replaying every
/// step on the oracle's twin. Returns the episode step reached, or `None`
/// when the episode ends or runs out of steps first.
fn play_places(
    sac: &mut explorllm_rl::Sac,
    env: &mut crate::env::Env,
    oracle: &mut GraspOracle,
    places: u32,
) -> Result<Option<u32>> {
    let (mut done, mut step) = (0u32, 0u32);
    let max = env.task().max_steps;
    while done < places {
        if step >= max {
            return Ok(None);
        }
        let a = explorllm_api::Algorithm::act(sac, &env.perceived().agent, true)
            .map_err(|e| Error::plugin("sac.act (qmap)", e))?;
        let s = env.step(&a)?;
        oracle.step(&s.decoded.sim, &s.result, step)?;
        step += 1;
        if s.good_place() {
            done += 1;
        }
        if done < places && (s.result.terminated || s.result.truncated) {
            return Ok(None);
        }
    }
    Ok(Some(step))
}

/// Refuses a `--local-px` that is not a positive number of pixels.
pub(crate) fn check_local_px(radius: f32) -> Result<()> {
    if radius.is_finite() && radius > 0.0 {
        Ok(())
    } else {
        Err(Error::Usage(format!(
            "--local-px must be a positive radius in pixels (got {radius})"
        )))
    }
}

/// The grid points near the actor's mode, where the local measures of
/// `qmap` and `grasp-fit` are taken.
pub(crate) struct Neighbourhood(Vec<usize>);

impl Neighbourhood {
    /// The points of a `g`-point grid within `radius` px of `centre`
    /// ([`local_points`]: never empty).
    pub(crate) fn new(g: usize, centre: [f32; 2], radius: f32) -> Self {
        Self(local_points(g, centre, radius))
    }

    /// The grid index of the highest score among them.
    pub(crate) fn best(&self, scores: &[f32]) -> usize {
        self.0
            .iter()
            .copied()
            .max_by(|&a, &b| scores[a].total_cmp(&scores[b]))
            .expect("a neighbourhood holds at least the nearest grid point")
    }

    /// The share of them where the cup holds (the local chance).
    pub(crate) fn chance(&self, holds: &[bool]) -> f64 {
        self.0.iter().filter(|&&i| holds[i]).count() as f64 / self.0.len() as f64
    }
}

/// The grid indices (row by row, x fastest, over ±[`RESIDUAL_PX`] on `g`
/// points per axis) within `radius` px of `centre`; the nearest one alone
/// when none is that close.
fn local_points(g: usize, centre: [f32; 2], radius: f32) -> Vec<usize> {
    let step = 2.0 * RESIDUAL_PX / (g - 1) as f32;
    let at = |i: usize| {
        (
            -RESIDUAL_PX + (i % g) as f32 * step - centre[0],
            -RESIDUAL_PX + (i / g) as f32 * step - centre[1],
        )
    };
    let near: Vec<usize> = (0..g * g)
        .filter(|&i| {
            let (dx, dy) = at(i);
            dx.hypot(dy) <= radius
        })
        .collect();
    if !near.is_empty() {
        return near;
    }
    (0..g * g)
        .min_by(|&a, &b| {
            let (ax, ay) = at(a);
            let (bx, by) = at(b);
            ax.hypot(ay).total_cmp(&bx.hypot(by))
        })
        .into_iter()
        .collect()
}

/// Aggregates the right picks per letter.
fn per_letter(scenes: &[QmapScene]) -> Vec<QmapLetter> {
    let mut by: BTreeMap<&str, Vec<&QmapScene>> = BTreeMap::new();
    for s in scenes.iter().filter(|s| s.right_pick) {
        by.entry(&s.object).or_default().push(s);
    }
    by.into_iter()
        .map(|(object, v)| {
            let n = v.len() as f64;
            let frac =
                |f: &dyn Fn(&QmapScene) -> bool| v.iter().filter(|s| f(s)).count() as f64 / n;
            let mean = |f: &dyn Fn(&QmapScene) -> f64| v.iter().map(|s| f(s)).sum::<f64>() / n;
            let radius = |p: [f32; 2]| f64::from(p[0].hypot(p[1]));
            QmapLetter {
                object: object.to_string(),
                scenes: v.len() as u32,
                mode_graspable: frac(&|s| s.mode_graspable),
                best_graspable: frac(&|s| s.best_graspable),
                local_best_graspable: frac(&|s| s.local_best_graspable),
                local_chance: mean(&|s| f64::from(s.local_graspable_fraction)),
                hold_best_graspable: v
                    .iter()
                    .all(|s| s.hold_best_graspable.is_some())
                    .then(|| frac(&|s| s.hold_best_graspable == Some(true))),
                hold_local_best_graspable: v
                    .iter()
                    .all(|s| s.hold_local_best_graspable.is_some())
                    .then(|| frac(&|s| s.hold_local_best_graspable == Some(true))),
                mean_sigma_px: mean(&|s| f64::from(s.sigma_px[0] + s.sigma_px[1]) / 2.0),
                mean_mode_radius_px: mean(&|s| radius(s.mode_px)),
                mean_best_radius_px: mean(&|s| radius(s.best_q_px)),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule() -> Suction {
        Suction {
            pixel_m: 0.6 / 224.0,
            window_m: 0.016,
            grid: 6,
            threshold: 0.75,
            tolerance_m: 0.004,
        }
    }

    /// A 28 × 28 crop holding a ring of height 2 cm between radii `r0` and `r1` px.
    fn ring(r0: f32, r1: f32) -> RgbdImage {
        let n = CROP_SIZE as u32;
        let depth = (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f32 + 0.5 - 14.0, (i / n) as f32 + 0.5 - 14.0);
                let r = x.hypot(y);
                if (r0..=r1).contains(&r) { 0.02 } else { 0.0 }
            })
            .collect();
        RgbdImage {
            width: n,
            height: n,
            rgb: vec![128; (n * n * 3) as usize],
            depth,
        }
    }

    #[test]
    fn the_suction_rule_fails_in_the_hole_and_holds_on_the_rim() {
        let s = rule();
        let o = ring(4.7, 11.2);
        assert!(!s.holds(&o, 14.0, 14.0), "the hole of an O must not hold");
        assert!(s.holds(&o, 14.0 + 8.0, 14.0), "the middle of the rim holds");
        assert!(s.holds(&o, 14.0, 14.0 - 8.0), "on every side");
        assert!(!s.holds(&o, 14.0 + 13.5, 14.0), "outside the ring is table");
        // A solid block holds at its centre.
        let block = ring(0.0, 11.2);
        assert!(s.holds(&block, 14.0, 14.0));
        // An empty crop never holds.
        assert!(!s.holds(&ring(100.0, 101.0), 14.0, 14.0));
    }

    #[test]
    fn per_letter_counts_only_right_picks() {
        let scene = |object: &str, right: bool, mode: bool| QmapScene {
            episode: 0,
            step: 0,
            object: object.into(),
            right_pick: right,
            mode_px: [3.0, 4.0],
            sigma_px: [1.0, 3.0],
            best_q_px: [6.0, 8.0],
            q_mode: 0.0,
            q_best: 1.0,
            q_worst: -1.0,
            mode_graspable: mode,
            best_graspable: true,
            local_best_px: [3.0, 4.0],
            local_best_graspable: !mode,
            local_graspable_fraction: 0.5,
            hold_best_graspable: None,
            hold_local_best_graspable: None,
            graspable_fraction: 0.3,
            png: String::new(),
        };
        let v = per_letter(&[
            scene("O", true, false),
            scene("O", true, true),
            scene("O", false, true),
            scene("R", true, true),
        ]);
        assert_eq!(v.len(), 2);
        assert_eq!((v[0].object.as_str(), v[0].scenes), ("O", 2));
        assert_eq!(v[0].mode_graspable, 0.5);
        assert_eq!(v[0].best_graspable, 1.0);
        assert_eq!(v[0].local_best_graspable, 0.5);
        assert_eq!(v[0].local_chance, 0.5);
        assert_eq!(v[0].mean_sigma_px, 2.0);
        assert_eq!(v[0].mean_mode_radius_px, 5.0);
        assert_eq!(v[0].mean_best_radius_px, 10.0);
        assert_eq!(v[1].mode_graspable, 1.0);
    }

    #[test]
    fn local_points_are_the_grid_near_the_mode() {
        // 29 points per axis: one per pixel of ±14 px.
        let near = local_points(29, [0.0, 0.0], 1.0);
        // The centre and its four neighbours one pixel away.
        assert_eq!(near.len(), 5);
        assert!(near.contains(&(14 + 29 * 14)));
        let near = local_points(29, [14.0, 14.0], 2.0);
        // A corner keeps the quarter disc inside the square: (0,0), (1,0),
        // (2,0), (0,1), (1,1), (0,2) back from the corner.
        assert_eq!(near.len(), 6);
        assert!(near.iter().all(|&i| i % 29 >= 26 && i / 29 >= 26));
        // Closer than any point: the nearest grid point alone.
        let near = local_points(3, [5.0, -9.0], 0.5);
        assert_eq!(near, vec![1]);
        assert_eq!(local_points(29, [0.3, 0.2], 3.0).len(), 29);
    }
}
