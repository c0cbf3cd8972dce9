//! `explorllm grasp-fit`: can the run's network learn where a letter holds?
//!
//! A supervised check that tells the network's capacity apart from the
//! reinforcement-learning signal. The trained agents of the short task pick
//! the right letter but hold it only about 0.6 of the time, and their
//! critics' best residual on the R and the V is no better than a random
//! point of the residual square (`explorllm qmap`). Either the network
//! cannot represent where a crop's strokes are, or the reward, the
//! bootstrapped targets and the exploration never teach it.
//!
//! This command removes the second cause. It builds the run's learner with
//! the run's settings, fresh, and fills its replay buffer with labelled
//! picks only: for each of `scenes` first states of short-task episodes
//! (the run's simulator, detector and observation builder), `residuals`
//! picks of the instruction's letter at residuals drawn uniformly from the
//! whole ±[`RESIDUAL_PX`] square, each with reward 1 when the suction cup
//! would hold there and 0 when not, and a terminal flag. With nothing to
//! bootstrap, SAC's critic target is the reward itself, so `min(Q₁, Q₂)`
//! is trained to the probability of holding, by the run's own update (same
//! network, optimiser, batch size and learning rate); the actor follows the
//! critic as in training. Where the cup holds comes from the tabletop's
//! own suction probe on a replay of each scene (see `GraspOracle`).
//!
//! Every `every` updates, and at the end, it looks at the first states of
//! `test_scenes` evaluation episodes (the scenes of `explorllm eval` and
//! `explorllm qmap` with the same seed, none of them used for training)
//! and reports per letter how often the critic's best point on a residual
//! grid holds, how often the actor's mode holds, how often a random point
//! holds (chance), and how well `Q > 0.5` classifies the grid points.
//!
//! [`ResidualDraw`] can narrow the training picks: instead of the whole
//! square, each scene's picks lie in a Gaussian of a few pixels around one
//! centre per scene (drawn uniformly from the square, or the crop's
//! centre), as an RL run's picks lie around the actor's residual. The
//! held-out measures are taken over the whole grid and, as with
//! `explorllm qmap --local-px`, among the grid points near the actor's
//! mode, so the draws tell whether picks spread over the square are what
//! lets the critic rank residuals, far from and near the mode.

use std::collections::BTreeMap;
use std::path::PathBuf;

use explorllm_api::{Algorithm, ObjectKind, Point, Primitive, RESIDUAL_PX, Transition};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::Serialize;

use crate::config::{ExperimentConfig, InitName, PluginSection, TaskName};
use crate::critic_select::{RESIDUAL_X, RESIDUAL_Y};
use crate::error::{Error, Result};
use crate::eval::DetectorChoice;
use crate::plot::{Series, line_chart};
use crate::plugins::Registry;
use crate::qmap::GraspOracle;
use crate::rng::derive_seed;
use crate::train::{build_env, eval_task};

/// Where a training scene's labelled picks lie on the residual square.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ResidualDraw {
    /// Uniformly over the whole ±[`RESIDUAL_PX`] square (the default).
    Uniform,
    /// Around one centre per scene: each axis `centre + σ · N(0, 1)`,
    /// clamped to the square.
    Around {
        /// The centre of each scene's picks.
        centre: Centre,
        /// The spread per axis, px (> 0).
        sigma_px: f32,
    },
}

/// The centre of a scene's picks under [`ResidualDraw::Around`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Centre {
    /// Drawn uniformly from the square, once per scene.
    Random,
    /// The crop's centre (residual 0), in every scene.
    Crop,
}

impl ResidualDraw {
    /// A scene's centre, px: `None` for [`ResidualDraw::Uniform`].
    fn centre(&self, rng: &mut impl Rng) -> Option<(f32, f32)> {
        match self {
            ResidualDraw::Uniform => None,
            ResidualDraw::Around {
                centre: Centre::Crop,
                ..
            } => Some((0.0, 0.0)),
            ResidualDraw::Around {
                centre: Centre::Random,
                ..
            } => Some((
                rng.random_range(-RESIDUAL_PX..=RESIDUAL_PX),
                rng.random_range(-RESIDUAL_PX..=RESIDUAL_PX),
            )),
        }
    }

    /// One pick's residual, px, given its scene's `centre`.
    fn residual(&self, centre: Option<(f32, f32)>, rng: &mut impl Rng) -> (f32, f32) {
        match (self, centre) {
            (ResidualDraw::Around { sigma_px, .. }, Some((cx, cy))) => {
                let (zx, zy): (f32, f32) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
                (
                    (cx + sigma_px * zx).clamp(-RESIDUAL_PX, RESIDUAL_PX),
                    (cy + sigma_px * zy).clamp(-RESIDUAL_PX, RESIDUAL_PX),
                )
            }
            // Drawn on [-1, 1] and scaled, the stream of the fits
            // reported before the draw had a choice.
            _ => {
                let (u, v): (f32, f32) =
                    (rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0));
                (u * RESIDUAL_PX, v * RESIDUAL_PX)
            }
        }
    }

    /// How the summary names it.
    pub fn describe(&self) -> String {
        match self {
            ResidualDraw::Uniform => "uniform over the square".into(),
            ResidualDraw::Around { centre, sigma_px } => format!(
                "sigma {sigma_px} px around {}",
                match centre {
                    Centre::Random => "a random centre per scene",
                    Centre::Crop => "the crop's centre",
                }
            ),
        }
    }
}

/// One `explorllm grasp-fit` request.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspFitRequest {
    /// NO or AO scenes (training and test alike).
    pub init: InitName,
    /// The detector that finds the objects and centres the crops.
    pub detector: DetectorChoice,
    /// Training scenes.
    pub scenes: u32,
    /// Labelled picks per training scene.
    pub residuals: u32,
    /// Where each scene's picks lie on the residual square.
    pub draw: ResidualDraw,
    /// Gradient updates (each one SAC update of one batch).
    pub updates: u32,
    /// Evaluate every this many updates (0: only at the end).
    pub every: u32,
    /// Held-out scenes: the first states of this many evaluation episodes.
    pub test_scenes: u32,
    /// Seed of the held-out scenes (the scenes of `explorllm eval --seed`).
    pub test_seed: u64,
    /// Grid points per residual axis on the held-out scenes (odd).
    pub grid: u32,
    /// Radius, px, around the actor's mode of the critic's local best
    /// point (as `explorllm qmap --local-px`).
    pub local_px: f32,
    /// Folder for `curve.jsonl`, `curve.png` and `summary.json`.
    pub out: PathBuf,
}

/// Per letter, on the held-out scenes after some updates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitLetter {
    /// Letter (object name).
    pub object: String,
    /// Held-out scenes whose instruction names it.
    pub scenes: u32,
    /// Mean share of the residual grid where the cup holds: what a point
    /// drawn at random achieves.
    pub chance: f64,
    /// Share of the scenes in which the critic's best grid point holds.
    pub best_holds: f64,
    /// Share of the scenes in which the actor's mode holds.
    pub mode_holds: f64,
    /// Share of the scenes in which the critic's best grid point within
    /// `local_px` of the mode holds.
    pub local_best_holds: f64,
    /// Mean share of the grid points within `local_px` of the mode where
    /// the cup holds (local chance).
    pub local_chance: f64,
    /// Share of grid points that `min(Q₁, Q₂) > 0.5` classifies right.
    pub accuracy: f64,
}

/// One evaluation of the fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitPoint {
    /// Updates so far.
    pub updates: u32,
    /// Mean critic loss over the updates since the last point.
    pub critic_loss: f64,
    /// Per letter.
    pub per_letter: Vec<FitLetter>,
    /// Over all held-out scenes.
    pub all: FitLetter,
}

/// The summary `explorllm grasp-fit` prints as its last line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspFitReport {
    /// The config whose network was fitted.
    pub config: String,
    /// `final_pool`, `shared_encoder`, `crop_keypoints` and `crop_scale` as the config sets them.
    pub network: String,
    /// Labelled picks in the buffer, and how many of them hold.
    pub picks: u32,
    /// Picks that hold.
    pub picks_held: u32,
    /// Where the training picks lay ([`ResidualDraw::describe`]).
    pub residual_draw: String,
    /// Wall time spent collecting scenes, seconds.
    pub collect_s: f64,
    /// Wall time spent on updates and evaluations, seconds.
    pub fit_s: f64,
    /// Where "holds" comes from: `simulator` or `crop-estimate`.
    pub grasp_source: String,
    /// The last evaluation.
    pub last: FitPoint,
    /// The folder written.
    pub out: String,
}

/// What the progress display is told.
#[derive(Debug, Clone, PartialEq)]
pub enum FitProgress {
    /// Training scenes collected so far, of all.
    Collect(u32, u32),
    /// Updates so far, of all.
    Update(u32, u32),
    /// An evaluation finished.
    Point(FitPoint),
}

/// One held-out scene: the observation, the letter's slot and the grid's
/// labels (row-major, x fastest).
struct TestScene {
    perceived: explorllm_perception::Perceived,
    obj: usize,
    letter: String,
    holds: Vec<bool>,
}

/// Runs the fit described in the module docs; `progress` is told about
/// collection, updates and every evaluation.
pub fn grasp_fit(
    config: &ExperimentConfig,
    config_name: &str,
    registry: &Registry,
    req: &GraspFitRequest,
    progress: &mut dyn FnMut(FitProgress),
) -> Result<GraspFitReport> {
    crate::critic_select::check_grid(req.grid).map_err(|e| Error::Usage(format!("--{e}")))?;
    crate::qmap::require_builtin_sac(config, "grasp-fit")?;
    if req.scenes == 0 || req.residuals == 0 || req.updates == 0 || req.test_scenes == 0 {
        return Err(Error::Usage(
            "--scenes, --residuals, --updates and --test-scenes must all be at least 1".into(),
        ));
    }
    crate::qmap::check_local_px(req.local_px)?;
    if let ResidualDraw::Around { sigma_px, .. } = req.draw
        && !(sigma_px.is_finite() && sigma_px > 0.0)
    {
        return Err(Error::Usage(format!(
            "--spread-px must be a positive number of pixels (got {sigma_px}); leave it out for uniform residuals"
        )));
    }
    let detector: PluginSection = match req.detector {
        DetectorChoice::Gt => config.detector.clone(),
        DetectorChoice::Pixel => config.eval.detector.clone().ok_or_else(|| {
            Error::Usage("--detector pixel needs an [eval.detector] section in the config".into())
        })?,
    };
    let picks = req.scenes * req.residuals;
    let seed = config.train.seed;
    // Each scene's first pick stores two observations (the pick's and its
    // terminal next one); the buffer keeps 1.1 observations per transition,
    // so a capacity of twice the picks keeps every one of them.
    // The run's learner settings otherwise (its seed rule included), as
    // every command that builds a run's SAC.
    let settings = crate::train::learner_settings_over(
        config,
        &[("buffer_size", toml::Value::Integer(2 * i64::from(picks)))],
    );
    let mut sac = crate::builtins::sac_from_settings(&settings)
        .map_err(|e| Error::plugin("builtin:sac (grasp-fit)", e))?;
    let network = format!(
        "final_pool = {}, shared_encoder = {}, crop_keypoints = {}, crop_scale = {}",
        sac.config().final_pool,
        sac.config().shared_encoder,
        sac.config().crop_keypoints,
        config
            .perception
            .settings
            .get("crop_scale")
            .map_or("1 (default)".to_string(), |v| v.to_string())
    );
    let task = eval_task(config, TaskName::Sh, req.init);
    let mut env = build_env(config, registry, task.clone(), &detector)?;
    let mut oracle = GraspOracle::new(config, "grasp-fit")?;
    std::fs::create_dir_all(&req.out)
        .map_err(|e| Error::io("cannot create", req.out.clone(), e))?;

    // The labelled picks.
    let t0 = std::time::Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, "grasp-fit-residual", 0));
    let mut held = 0u32;
    for k in 0..req.scenes {
        let scene_seed = derive_seed(seed, "grasp-fit-scene", u64::from(k));
        let Some((perceived, obj)) = scene(&mut env, &mut oracle, scene_seed, &task)? else {
            continue;
        };
        let centre = req.draw.centre(&mut rng);
        for _ in 0..req.residuals {
            let (rx, ry) = req.draw.residual(centre, &mut rng);
            let hold = oracle.holds(&perceived, obj, rx, ry);
            held += u32::from(hold);
            let action = explorllm_perception::encode_action(
                Primitive::Pick,
                obj as u32,
                Point { x: rx, y: ry },
            )
            .map_err(|e| Error::Usage(format!("a labelled pick does not encode: {e}")))?;
            sac.observe(&labelled_pick(&perceived.agent, obj, action, hold))
                .map_err(|e| Error::plugin("sac.observe", e))?;
        }
        progress(FitProgress::Collect(k + 1, req.scenes));
    }
    let collect_s = t0.elapsed().as_secs_f64();

    // The held-out scenes and their grid labels.
    // The residuals (px) of the grid that `evaluate` probes, in its order.
    let g = req.grid as usize;
    let points: Vec<(f32, f32)> =
        crate::critic_select::residual_grid(&[0.0; explorllm_api::ACTION_DIM], g)
            .iter()
            .map(|a| (a[RESIDUAL_X] * RESIDUAL_PX, a[RESIDUAL_Y] * RESIDUAL_PX))
            .collect();
    let mut tests = Vec::new();
    for k in 0..req.test_scenes {
        let scene_seed = derive_seed(req.test_seed, "eval-episode", u64::from(k));
        if let Some((perceived, obj)) = scene(&mut env, &mut oracle, scene_seed, &task)? {
            let holds = points
                .iter()
                .map(|&(rx, ry)| oracle.holds(&perceived, obj, rx, ry))
                .collect();
            let letter = perceived.objects[obj].name.clone();
            tests.push(TestScene {
                perceived,
                obj,
                letter,
                holds,
            });
        }
    }
    if tests.is_empty() {
        return Err(Error::Usage(
            "no held-out scene names a detected letter; try --detector gt or more --test-scenes"
                .into(),
        ));
    }

    // Fit, evaluating along the way.
    let t1 = std::time::Instant::now();
    let curve_path = req.out.join("curve.jsonl");
    let mut curve: Vec<FitPoint> = Vec::new();
    let mut loss_sum = 0.0;
    let mut loss_n = 0u32;
    for u in 1..=req.updates {
        let metrics = sac
            .train(1)
            .map_err(|e| Error::plugin("sac.train (grasp-fit)", e.into()))?;
        if let Some(m) = metrics.iter().find(|m| m.name == "critic_loss") {
            loss_sum += m.value;
            loss_n += 1;
        }
        progress(FitProgress::Update(u, req.updates));
        if u == req.updates || (req.every > 0 && u % req.every == 0) {
            let point = evaluate(
                &mut sac,
                &tests,
                g,
                req.local_px,
                u,
                loss_sum / f64::from(loss_n.max(1)),
            )?;
            (loss_sum, loss_n) = (0.0, 0);
            progress(FitProgress::Point(point.clone()));
            curve.push(point);
        }
    }
    let fit_s = t1.elapsed().as_secs_f64();
    let text: String = curve
        .iter()
        .map(|p| serde_json::to_string(p).map(|l| l + "\n"))
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| Error::Usage(format!("cannot serialise the fit's curve: {e}")))?;
    std::fs::write(&curve_path, text).map_err(|e| Error::io("cannot write", &curve_path, e))?;
    plot_curve(&req.out.join("curve.png"), &curve, &network)?;
    let last = curve
        .last()
        .cloned()
        .ok_or_else(|| Error::Usage("the fit made no evaluation".into()))?;
    let report = GraspFitReport {
        config: config_name.to_string(),
        network,
        picks: sac.buffer().len() as u32,
        picks_held: held,
        residual_draw: req.draw.describe(),
        collect_s,
        fit_s,
        grasp_source: oracle.source().into(),
        last,
        out: req.out.display().to_string(),
    };
    let summary = req.out.join("summary.json");
    let json = serde_json::to_string_pretty(&report)
        .map_err(|e| Error::Usage(format!("cannot serialise the fit's summary: {e}")))?;
    std::fs::write(&summary, json + "\n").map_err(|e| Error::io("cannot write", &summary, e))?;
    Ok(report)
}

/// Resets to `seed` and returns the observation and the slot of the
/// instruction's letter, or `None` when the detector did not find it.
fn scene(
    env: &mut crate::env::Env,
    oracle: &mut GraspOracle,
    seed: u64,
    task: &explorllm_api::TaskConfig,
) -> Result<Option<(explorllm_perception::Perceived, usize)>> {
    env.reset(seed)?;
    oracle.reset(seed, task)?;
    let perceived = env.perceived().clone();
    Ok(env
        .goal()
        .pick
        .map(|p| p as usize)
        .filter(|&o| {
            o < perceived.objects.len()
                && perceived.objects[o].present
                && perceived.objects[o].kind == ObjectKind::Letter
        })
        .map(|o| (perceived, o)))
}

/// The grid index nearest to a residual of `r` px on a `g`-point axis.
fn nearest(r: f32, g: usize) -> usize {
    let step = 2.0 * RESIDUAL_PX / (g - 1) as f32;
    (((r + RESIDUAL_PX) / step).round().max(0.0) as usize).min(g - 1)
}

/// The held-out measures after `updates` updates. The mode's answer is
/// that of the grid point nearest to it (within half a grid step: 0.5 px
/// with the default grid of 29), since the replayed scene is gone by then.
fn evaluate(
    sac: &mut explorllm_rl::Sac,
    tests: &[TestScene],
    g: usize,
    local_px: f32,
    updates: u32,
    critic_loss: f64,
) -> Result<FitPoint> {
    struct Row {
        chance: f64,
        best: bool,
        mode: bool,
        local_best: bool,
        local_chance: f64,
        accuracy: f64,
    }
    let mut by: BTreeMap<String, Vec<Row>> = BTreeMap::new();
    for t in tests {
        let base = explorllm_perception::encode_action(
            Primitive::Pick,
            t.obj as u32,
            Point { x: 0.0, y: 0.0 },
        )
        .map_err(|e| Error::Usage(format!("a grid pick does not encode: {e}")))?;
        let grid = crate::critic_select::residual_grid(&base, g);
        let p = sac
            .probe(&t.perceived.agent, &grid)
            .map_err(|e| Error::plugin("sac.probe", e.into()))?;
        let q: Vec<f32> = p.q1.iter().zip(&p.q2).map(|(a, b)| a.min(*b)).collect();
        let best_i = q
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i);
        // The actor's mode of the residual, with the letter's pick kept.
        let (mx, my) = (
            p.mu[RESIDUAL_X].tanh() * RESIDUAL_PX,
            p.mu[RESIDUAL_Y].tanh() * RESIDUAL_PX,
        );
        let near = crate::qmap::Neighbourhood::new(g, [mx, my], local_px);
        let n = (g * g) as f64;
        let right = q
            .iter()
            .zip(&t.holds)
            .filter(|&(&qi, &h)| (qi > 0.5) == h)
            .count() as f64;
        by.entry(t.letter.clone()).or_default().push(Row {
            chance: t.holds.iter().filter(|&&h| h).count() as f64 / n,
            best: t.holds[best_i],
            // residual_grid is row by row: y outer, x inner.
            mode: t.holds[nearest(mx, g) + g * nearest(my, g)],
            local_best: t.holds[near.best(&q)],
            local_chance: near.chance(&t.holds),
            accuracy: right / n,
        });
    }
    let summarise = |object: &str, rows: &[&Row]| {
        let n = rows.len().max(1) as f64;
        FitLetter {
            object: object.to_string(),
            scenes: rows.len() as u32,
            chance: rows.iter().map(|r| r.chance).sum::<f64>() / n,
            best_holds: rows.iter().filter(|r| r.best).count() as f64 / n,
            mode_holds: rows.iter().filter(|r| r.mode).count() as f64 / n,
            local_best_holds: rows.iter().filter(|r| r.local_best).count() as f64 / n,
            local_chance: rows.iter().map(|r| r.local_chance).sum::<f64>() / n,
            accuracy: rows.iter().map(|r| r.accuracy).sum::<f64>() / n,
        }
    };
    let per_letter = by
        .iter()
        .map(|(o, rows)| summarise(o, &rows.iter().collect::<Vec<_>>()))
        .collect();
    let all: Vec<&Row> = by.values().flatten().collect();
    Ok(FitPoint {
        updates,
        critic_loss,
        per_letter,
        all: summarise("all", &all),
    })
}

/// Draws the held-out hold rates against updates, with each letter's chance.
fn plot_curve(path: &std::path::Path, curve: &[FitPoint], network: &str) -> Result<()> {
    let mut series = Vec::new();
    let letters: Vec<String> = curve
        .last()
        .map(|p| p.per_letter.iter().map(|l| l.object.clone()).collect())
        .unwrap_or_default();
    for letter in &letters {
        let pick = |f: &dyn Fn(&FitLetter) -> f64| -> Vec<(f64, f64)> {
            curve
                .iter()
                .filter_map(|p| {
                    p.per_letter
                        .iter()
                        .find(|l| &l.object == letter)
                        .map(|l| (f64::from(p.updates), f(l)))
                })
                .collect()
        };
        series.push(Series {
            name: format!("{letter}: critic's best point holds"),
            points: pick(&|l| l.best_holds),
            band: None,
        });
        series.push(Series {
            name: format!("{letter}: actor's mode holds"),
            points: pick(&|l| l.mode_holds),
            band: None,
        });
        series.push(Series {
            name: format!("{letter}: chance (a random point)"),
            points: pick(&|l| l.chance),
            band: None,
        });
    }
    line_chart(
        path,
        &format!("grasp-fit, held-out scenes ({network})"),
        "updates",
        "share of scenes",
        &series,
    )
}

/// The stored transition of one labelled pick of object `obj`: reward 1
/// when the suction holds and 0 when not, terminal, so Q's target is the
/// label and Q never reads the next observation. A hold head
/// (`pick_hold_coef`) does: there the held object is marked in hand, so its
/// label is the same as the reward's.
fn labelled_pick(
    observation: &explorllm_api::AgentObservation,
    obj: usize,
    action: Vec<f32>,
    hold: bool,
) -> Transition {
    let mut next = observation.clone();
    if hold {
        next.in_hand[obj] = 1.0;
    }
    Transition {
        observation: observation.clone(),
        action,
        reward: f32::from(u8::from(hold)),
        next_observation: next,
        terminated: true,
        truncated: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_labelled_pick_marks_the_held_object_in_hand() {
        let observation = explorllm_api::AgentObservation {
            num_objects: 3,
            in_hand: vec![0.0; 3],
            goal: vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0],
            ..Default::default()
        };
        let held = labelled_pick(&observation, 1, vec![0.5; 9], true);
        assert_eq!(held.next_observation.in_hand, vec![0.0, 1.0, 0.0]);
        assert_eq!(
            (held.reward, held.terminated, held.truncated),
            (1.0, true, false)
        );
        assert_eq!(held.observation.in_hand, vec![0.0; 3]);
        assert_eq!(held.action, vec![0.5; 9]);
        let missed = labelled_pick(&observation, 1, vec![0.5; 9], false);
        assert_eq!(missed.next_observation.in_hand, vec![0.0; 3]);
        assert_eq!(missed.reward, 0.0);
        assert!(missed.terminated);
    }

    #[test]
    fn the_nearest_grid_point_covers_the_range() {
        assert_eq!(nearest(-RESIDUAL_PX, 29), 0);
        assert_eq!(nearest(0.0, 29), 14);
        assert_eq!(nearest(0.4, 29), 14);
        assert_eq!(nearest(0.6, 29), 15);
        assert_eq!(nearest(RESIDUAL_PX, 29), 28);
        assert_eq!(nearest(RESIDUAL_PX + 3.0, 29), 28);
        assert_eq!(nearest(-RESIDUAL_PX - 3.0, 29), 0);
        assert_eq!(nearest(0.0, 3), 1);
    }

    /// Per-axis mean and standard deviation.
    fn stats(xs: &[f32]) -> (f32, f32) {
        let n = xs.len() as f32;
        let m = xs.iter().sum::<f32>() / n;
        (
            m,
            (xs.iter().map(|x| (x - m).powi(2)).sum::<f32>() / n).sqrt(),
        )
    }

    #[test]
    fn uniform_draw_covers_the_square_as_before() {
        let mut a = ChaCha8Rng::seed_from_u64(7);
        let mut b = ChaCha8Rng::seed_from_u64(7);
        let draw = ResidualDraw::Uniform;
        let c = draw.centre(&mut a);
        assert_eq!(c, None);
        let xs: Vec<f32> = (0..4000).map(|_| draw.residual(c, &mut a).0).collect();
        // The same stream as the draw before it had a choice.
        let u: f32 = b.random_range(-1.0..=1.0);
        let first = ResidualDraw::Uniform.residual(None, &mut ChaCha8Rng::seed_from_u64(7));
        assert_eq!(first.0, u * RESIDUAL_PX);
        let (m, s) = stats(&xs);
        assert!(m.abs() < 0.5, "mean {m}");
        // Uniform on ±14 px: σ = 14 / √3 ≈ 8.08.
        assert!((s - RESIDUAL_PX / 3f32.sqrt()).abs() < 0.3, "sd {s}");
        assert!(xs.iter().all(|x| x.abs() <= RESIDUAL_PX));
    }

    #[test]
    fn around_draws_stay_near_each_scenes_centre() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let crop = ResidualDraw::Around {
            centre: Centre::Crop,
            sigma_px: 1.5,
        };
        let c = crop.centre(&mut rng);
        assert_eq!(c, Some((0.0, 0.0)));
        let pts: Vec<(f32, f32)> = (0..4000).map(|_| crop.residual(c, &mut rng)).collect();
        for xs in [
            pts.iter().map(|p| p.0).collect::<Vec<_>>(),
            pts.iter().map(|p| p.1).collect::<Vec<_>>(),
        ] {
            let (m, s) = stats(&xs);
            assert!(m.abs() < 0.1 && (s - 1.5).abs() < 0.1, "mean {m}, sd {s}");
        }

        let random = ResidualDraw::Around {
            centre: Centre::Random,
            sigma_px: 1.5,
        };
        let mut centres = Vec::new();
        for _ in 0..400 {
            let (cx, cy) = random.centre(&mut rng).unwrap();
            assert!(cx.abs() <= RESIDUAL_PX && cy.abs() <= RESIDUAL_PX);
            centres.push(cx);
            // A scene's picks lie around its centre, clamped to the square.
            for _ in 0..4 {
                let (x, y) = random.residual(Some((cx, cy)), &mut rng);
                assert!(x.abs() <= RESIDUAL_PX && y.abs() <= RESIDUAL_PX);
                assert!((x - cx).abs() < 8.0 && (y - cy).abs() < 8.0);
            }
        }
        // The centres themselves spread over the square.
        let (m, s) = stats(&centres);
        assert!(
            m.abs() < 1.5 && (s - RESIDUAL_PX / 3f32.sqrt()).abs() < 1.0,
            "{m} {s}"
        );
        assert!(random.describe().contains("random centre"));
        assert!(crop.describe().contains("crop's centre"));
    }
}
