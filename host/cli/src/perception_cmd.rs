//! `explorllm detect` and `explorllm eval-detector`: the detectors of
//! `explorllm-perception` on frames of the tabletop simulator.

use crate::sim_cmd::{InitArg, SplitArg, TaskArg};
use anyhow::Context;
use explorllm_api::{Detector, ObjectKind, SimObservation, TaskConfig};
use explorllm_perception::{GroundTruthDetector, PixelDetector, draw::draw_detections, labels_of};
use explorllm_sim::{RapierTabletop, SimSettings, png_io};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Which detector, on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectorArg {
    /// The pixel detector (sees only the RGB-D frame), native.
    Pixel,
    /// Ground truth plus Gaussian centre noise (the training detector).
    Gt,
}

/// Arguments shared by both commands: which detector and how it is built.
#[derive(clap::Args, Debug)]
pub struct DetectorOpts {
    /// The detector to run.
    #[arg(long, value_enum, default_value = "pixel")]
    detector: DetectorArg,
    /// Run this `object-detector` Wasm component under the sandbox instead
    /// of a native detector (e.g. the `detector-pixel` plugin).
    #[arg(long)]
    wasm: Option<PathBuf>,
    /// Detector settings, a TOML table as text (e.g. `sigma_px = 0` for gt).
    #[arg(long, default_value = "")]
    settings: String,
}

impl DetectorOpts {
    fn build(&self) -> anyhow::Result<Box<dyn Detector>> {
        let mut d: Box<dyn Detector> = match (&self.wasm, self.detector) {
            (Some(path), _) => {
                let host = explorllm_runtime::PluginHost::new(
                    explorllm_runtime::SandboxLimits::default(),
                )?;
                Box::new(
                    host.open(path)
                        .with_context(|| format!("loading {}", path.display()))?
                        .into_detector()?,
                )
            }
            (None, DetectorArg::Pixel) => Box::new(PixelDetector::default()),
            (None, DetectorArg::Gt) => Box::new(GroundTruthDetector::default()),
        };
        d.configure(&self.settings)
            .context("configuring the detector")?;
        Ok(d)
    }
}

/// Arguments of `explorllm detect`.
#[derive(clap::Args, Debug)]
pub struct DetectArgs {
    /// Task of the episode.
    #[arg(long, value_enum, default_value = "sh")]
    task: TaskArg,
    /// Initialisation mode.
    #[arg(long, value_enum, default_value = "no")]
    init: InitArg,
    /// Episode seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Colour split.
    #[arg(long, value_enum, default_value = "seen")]
    colors: SplitArg,
    /// Letter split.
    #[arg(long, value_enum, default_value = "seen")]
    letters: SplitArg,
    /// Where to write the frame with the detections drawn (PNG): white boxes
    /// and crosses are detections, small red crosses the true centres.
    #[arg(long)]
    out: PathBuf,
    /// Print the detections as one JSON line.
    #[arg(long)]
    json: bool,
    /// Simulator settings, a TOML table as text (e.g. camera noise:
    /// `depth_noise_m = 0.001`).
    #[arg(long, default_value = "")]
    sim_settings: String,
    #[command(flatten)]
    detector: DetectorOpts,
}

/// Arguments of `explorllm eval-detector`.
#[derive(clap::Args, Debug)]
pub struct EvalDetectorArgs {
    /// Number of generated scenes (seeds `seed .. seed + scenes`).
    #[arg(long, default_value_t = 500)]
    scenes: u64,
    /// Colour split.
    #[arg(long, value_enum, default_value = "seen")]
    colors: SplitArg,
    /// Initialisation mode.
    #[arg(long, value_enum, default_value = "no")]
    init: InitArg,
    /// Task whose scenes are generated.
    #[arg(long, value_enum, default_value = "sh")]
    task: TaskArg,
    /// Letter split.
    #[arg(long, value_enum, default_value = "seen")]
    letters: SplitArg,
    /// First scene seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A detection counts only within this distance of its object's true
    /// centre (px; default: the residual range, half a crop).
    #[arg(long, default_value_t = explorllm_api::RESIDUAL_PX)]
    match_px: f32,
    /// Print the failures, one line each.
    #[arg(long)]
    failures: bool,
    /// Print only the JSON line.
    #[arg(long)]
    json: bool,
    /// Simulator settings, a TOML table as text (e.g. camera noise:
    /// `colour_noise = 4.0`).
    #[arg(long, default_value = "")]
    sim_settings: String,
    #[command(flatten)]
    detector: DetectorOpts,
}

fn simulator(settings: &str) -> anyhow::Result<RapierTabletop> {
    let settings = SimSettings::from_toml(settings).context("parsing --sim-settings")?;
    Ok(RapierTabletop::with_settings(settings)?)
}

fn task_config(task: TaskArg, init: InitArg, colors: SplitArg, letters: SplitArg) -> TaskConfig {
    TaskConfig {
        task: task.into(),
        init: init.into(),
        colors: colors.into(),
        letters: letters.into(),
        max_steps: explorllm_sim::task::default_max_steps(task.into(), false),
    }
}

/// `explorllm detect`: one frame, its detections drawn to PNG.
pub fn detect(args: DetectArgs) -> anyhow::Result<ExitCode> {
    let mut sim = simulator(&args.sim_settings)?;
    let obs = sim.reset_episode(
        args.seed,
        &task_config(args.task, args.init, args.colors, args.letters),
    )?;
    let mut det = args.detector.build()?;
    let labels = labels_of(&obs);
    let t = Instant::now();
    let found = det.detect(&obs, &labels)?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let truth: Vec<_> = obs.objects.iter().map(|o| o.centre).collect();
    let mut image = obs.image.clone();
    image.rgb = draw_detections(&obs.image, &found, &truth);
    png_io::write_rgb(&args.out, &image).context("writing the PNG")?;
    if args.json {
        println!(
            "{}",
            serde_json::json!({"seed": args.seed, "detector": det.info().name, "ms": ms, "detections": found})
        );
    } else {
        println!("{}", obs.instruction);
        for o in &obs.objects {
            match found.iter().find(|d| d.label == o.label) {
                Some(d) => println!(
                    "{:<18} found at ({:6.1}, {:6.1}), truth ({:6.1}, {:6.1}), score {:.2}",
                    o.label, d.centre.x, d.centre.y, o.centre.x, o.centre.y, d.score
                ),
                None => println!(
                    "{:<18} not found (truth at ({:6.1}, {:6.1}))",
                    o.label, o.centre.x, o.centre.y
                ),
            }
        }
        println!(
            "{} in {ms:.2} ms; wrote {}",
            det.info().name,
            args.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Counts of one kind of object.
#[derive(Debug, Default, Clone, Serialize)]
pub struct KindCounts {
    /// Visible objects (a non-empty footprint).
    pub objects: u64,
    /// Detections returned.
    pub detections: u64,
    /// Detections within `match_px` of their object.
    pub true_positives: u64,
}

impl KindCounts {
    fn precision(&self) -> f64 {
        if self.detections == 0 {
            1.0
        } else {
            self.true_positives as f64 / self.detections as f64
        }
    }
    fn recall(&self) -> f64 {
        if self.objects == 0 {
            1.0
        } else {
            self.true_positives as f64 / self.objects as f64
        }
    }
}

/// Result of one evaluation: what `eval-detector --json` prints.
#[derive(Debug, Serialize)]
pub struct DetectorReport {
    /// Detector name.
    pub detector: String,
    /// Scenes evaluated.
    pub scenes: u64,
    /// Colour split.
    pub colors: String,
    /// Initialisation.
    pub init: String,
    /// Precision over all objects.
    pub precision: f64,
    /// Recall over all visible objects.
    pub recall: f64,
    /// Median centre error of true positives, px.
    pub median_err_px: f64,
    /// 95th percentile centre error of true positives, px.
    pub p95_err_px: f64,
    /// Letter precision / recall.
    pub letter_precision: f64,
    /// Letter recall.
    pub letter_recall: f64,
    /// Bowl precision.
    pub bowl_precision: f64,
    /// Bowl recall.
    pub bowl_recall: f64,
    /// Objects the camera did not see at all (not counted).
    pub invisible: u64,
    /// Median detection time per frame, ms.
    pub median_ms_per_frame: f64,
    /// 95th percentile detection time per frame, ms.
    pub p95_ms_per_frame: f64,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

fn visible(o: &explorllm_api::ObjectTruth) -> bool {
    o.bbox.max.x > o.bbox.min.x && o.bbox.max.y > o.bbox.min.y
}

/// Scores one frame's detections against the truth; returns centre errors
/// of the matches and failure lines.
fn score_frame(
    obs: &SimObservation,
    found: &[explorllm_api::Detection],
    match_px: f32,
    counts: &mut [KindCounts; 2],
    invisible: &mut u64,
) -> (Vec<f64>, Vec<String>) {
    let mut errs = Vec::new();
    let mut fails = Vec::new();
    for o in &obs.objects {
        let k = usize::from(o.kind == ObjectKind::Bowl);
        let dets: Vec<_> = found.iter().filter(|d| d.label == o.label).collect();
        counts[k].detections += dets.len() as u64;
        if !visible(o) {
            *invisible += 1;
            continue;
        }
        counts[k].objects += 1;
        let best = dets
            .iter()
            .map(|d| ((d.centre.x - o.centre.x).hypot(d.centre.y - o.centre.y), d))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        match best {
            Some((e, _)) if e <= match_px => {
                counts[k].true_positives += 1;
                errs.push(e as f64);
            }
            Some((e, d)) => fails.push(format!(
                "{}: found {:.1} px away at ({:.1}, {:.1}), truth ({:.1}, {:.1})",
                o.label, e, d.centre.x, d.centre.y, o.centre.x, o.centre.y
            )),
            None => fails.push(format!(
                "{}: missed at ({:.1}, {:.1})",
                o.label, o.centre.x, o.centre.y
            )),
        }
    }
    (errs, fails)
}

/// `explorllm eval-detector`: precision, recall and centre error over
/// generated scenes; one JSON line last.
pub fn eval_detector(args: EvalDetectorArgs) -> anyhow::Result<ExitCode> {
    if args.scenes == 0 {
        anyhow::bail!("--scenes must be at least 1");
    }
    let mut sim = simulator(&args.sim_settings)?;
    let task = task_config(args.task, args.init, args.colors, args.letters);
    let mut det = args.detector.build()?;
    let mut counts: [KindCounts; 2] = Default::default();
    let (mut errs, mut times) = (Vec::new(), Vec::new());
    let mut invisible = 0;
    for seed in args.seed..args.seed + args.scenes {
        let obs = sim.reset_episode(seed, &task)?;
        let labels = labels_of(&obs);
        let t = Instant::now();
        let found = det.detect(&obs, &labels)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        let (e, fails) = score_frame(&obs, &found, args.match_px, &mut counts, &mut invisible);
        errs.extend(e);
        if args.failures {
            for f in fails {
                println!("seed {seed}: {f}");
            }
        }
    }
    errs.sort_by(f64::total_cmp);
    times.sort_by(f64::total_cmp);
    let all = KindCounts {
        objects: counts[0].objects + counts[1].objects,
        detections: counts[0].detections + counts[1].detections,
        true_positives: counts[0].true_positives + counts[1].true_positives,
    };
    let name = |s: SplitArg| format!("{s:?}").to_lowercase();
    let report = DetectorReport {
        detector: det.info().name,
        scenes: args.scenes,
        colors: name(args.colors),
        init: format!("{:?}", args.init).to_lowercase(),
        precision: all.precision(),
        recall: all.recall(),
        median_err_px: percentile(&errs, 0.5),
        p95_err_px: percentile(&errs, 0.95),
        letter_precision: counts[0].precision(),
        letter_recall: counts[0].recall(),
        bowl_precision: counts[1].precision(),
        bowl_recall: counts[1].recall(),
        invisible,
        median_ms_per_frame: percentile(&times, 0.5),
        p95_ms_per_frame: percentile(&times, 0.95),
    };
    if !args.json {
        println!(
            "{} on {} scenes ({} colours, {}): precision {:.4}, recall {:.4}, centre error median {:.2} px, p95 {:.2} px; {:.2} ms/frame",
            report.detector,
            report.scenes,
            report.colors,
            report.init,
            report.precision,
            report.recall,
            report.median_err_px,
            report.p95_err_px,
            report.median_ms_per_frame
        );
    }
    println!("{}", serde_json::to_string(&report)?);
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use explorllm_api::{InitMode, Split, TaskKind};

    fn task(init: InitMode, colors: Split) -> TaskConfig {
        TaskConfig {
            task: TaskKind::ShortHorizon,
            init,
            colors,
            letters: Split::Seen,
            max_steps: 5,
        }
    }

    /// Precision, recall and median centre error over `n` scenes.
    fn evaluate(det: &mut dyn Detector, t: &TaskConfig, n: u64) -> (f64, f64, f64) {
        let mut sim = simulator("").unwrap();
        let mut counts: [KindCounts; 2] = Default::default();
        let (mut errs, mut invisible) = (Vec::new(), 0);
        for seed in 1000..1000 + n {
            let obs = sim.reset_episode(seed, t).unwrap();
            let found = det.detect(&obs, &labels_of(&obs)).unwrap();
            errs.extend(score_frame(&obs, &found, 14.0, &mut counts, &mut invisible).0);
        }
        errs.sort_by(f64::total_cmp);
        let tp = (counts[0].true_positives + counts[1].true_positives) as f64;
        let dets = (counts[0].detections + counts[1].detections) as f64;
        let objs = (counts[0].objects + counts[1].objects) as f64;
        (tp / dets, tp / objs, percentile(&errs, 0.5))
    }

    /// The bar on a small sample of each setting (the full 500-scene
    /// table comes from `eval-detector`).
    #[test]
    fn pixel_detector_meets_the_bar_on_simulated_scenes() {
        let mut det = PixelDetector::default();
        for (init, colors, bar) in [
            (InitMode::NoOverlap, Split::Seen, 0.98),
            (InitMode::AllowOverlap, Split::Seen, 0.98),
            (InitMode::NoOverlap, Split::Unseen, 0.95),
            (InitMode::AllowOverlap, Split::Unseen, 0.95),
        ] {
            let (p, r, med) = evaluate(&mut det, &task(init, colors), 25);
            assert!(
                p >= bar && r >= bar && med <= 2.0,
                "{init:?} {colors:?}: precision {p}, recall {r}, median {med}"
            );
        }
    }

    /// The bowl envelope of the vision crate was measured on this
    /// simulator's bowl: an empty bowl must come out whole (nothing raised),
    /// so its box is exactly the true footprint's.
    #[test]
    fn empty_bowls_are_not_cut_by_the_height_envelope() {
        let mut sim = simulator("").unwrap();
        let det = PixelDetector::default();
        for seed in 0..15 {
            let obs = sim
                .reset_episode(seed, &task(InitMode::NoOverlap, Split::Seen))
                .unwrap();
            let found = det.detect_image(&obs.image, &labels_of(&obs)).unwrap();
            for o in obs.objects.iter().filter(|o| o.kind == ObjectKind::Bowl) {
                let d = found
                    .iter()
                    .find(|d| d.label == o.label)
                    .expect("bowl found");
                assert_eq!(d.bbox, o.bbox, "seed {seed}: {}", o.label);
            }
        }
    }

    /// The Wasm plugin runs the same code: same detections as the native
    /// build on simulated frames, and the runtime's conformance checks pass.
    #[test]
    fn wasm_plugin_agrees_with_the_native_detector() {
        explorllm_runtime::plugins_build::ensure_built().expect("plugins build");
        let path = explorllm_runtime::plugins_build::artifact("detector-pixel");
        let host = explorllm_runtime::PluginHost::new(explorllm_runtime::SandboxLimits::default())
            .unwrap();
        let mut wasm = host.open(&path).unwrap().into_detector().unwrap();
        let mut native = PixelDetector::default();
        explorllm_runtime::conformance::check_detector_sample(&mut wasm).unwrap();
        explorllm_runtime::conformance::check_detector_sample(&mut native).unwrap();
        let mut sim = simulator("").unwrap();
        for seed in 0..8 {
            let obs = sim
                .reset_episode(seed, &task(InitMode::AllowOverlap, Split::Unseen))
                .unwrap();
            let labels = labels_of(&obs);
            let a = native.detect(&obs, &labels).unwrap();
            let b = wasm.detect(&obs, &labels).unwrap();
            assert_eq!(a, b, "seed {seed}");
            assert_eq!(a.len(), labels.len(), "seed {seed}");
        }
        // Bad settings are refused by both, naming the key.
        assert!(
            wasm.configure("no_such_key = 1")
                .unwrap_err()
                .to_string()
                .contains("no_such_key")
        );
        assert!(native.configure("no_such_key = 1").is_err());
    }
}
