//! `explorllm grasp-fit CONFIG ...`: fits the config's SAC critic to where
//! the suction cup holds, with labelled picks only (no reinforcement
//! learning), and reports held-out hold rates against chance; one JSON
//! line last.

use std::path::PathBuf;
use std::process::ExitCode;

use explorllm::Registry;
use explorllm::config::{ExperimentConfig, InitName};
use explorllm::eval::DetectorChoice;
use explorllm::grasp_fit::{Centre, FitProgress, GraspFitRequest, ResidualDraw, grasp_fit};
use indicatif::{ProgressBar, ProgressStyle};

use crate::eval_cmd::{parse_detector, parse_init};

/// Arguments of `explorllm grasp-fit`.
///
/// Tells the network's capacity from the learning signal: the config's
/// learner, fresh, is trained by its own SAC update on picks of the
/// instruction's letter at random residuals, rewarded 1 where the cup
/// holds and 0 where not, all terminal, so the critic learns the
/// probability of holding. On held-out evaluation scenes it then reports
/// per letter how often the critic's best residual and the actor's mode
/// hold, against chance (a random residual).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
    explorllm grasp-fit examples/sh-paper-research-crop2-resent.toml --out runs/grasp-fit\n  \
    explorllm grasp-fit examples/sh-paper-research-crop2-resent-nopool.toml --scenes 2000 --updates 5000 --out runs/grasp-fit-nopool\n  \
    explorllm grasp-fit examples/sh-paper-research-crop2-resent.toml --spread-px 1.5 --centre random --out runs/grasp-fit-narrow")]
pub struct GraspFitArgs {
    /// Experiment config (TOML) whose [algorithm], [sim], [perception] and detectors are used.
    pub config: PathBuf,
    /// no | ao: the scenes' initialisation.
    #[arg(long, default_value = "no", value_parser = parse_init)]
    pub init: InitName,
    /// pixel (the config's [eval.detector]) | gt (the training detector).
    #[arg(long, default_value = "pixel", value_parser = parse_detector)]
    pub detector: DetectorChoice,
    /// Training scenes (first states of short-task episodes).
    #[arg(long, default_value_t = 4000)]
    pub scenes: u32,
    /// Labelled picks per training scene.
    #[arg(long, default_value_t = 4)]
    pub residuals: u32,
    /// Spread (px, per axis) of each scene's picks around one centre per
    /// scene, as an RL run's picks lie around the actor's residual; left
    /// out, the picks are uniform over the whole ±14 px square.
    #[arg(long)]
    pub spread_px: Option<f32>,
    /// random | crop: with --spread-px, each scene's centre is drawn
    /// uniformly from the square, or is the crop's centre in every scene.
    #[arg(long, default_value = "random", value_parser = parse_centre, requires = "spread_px")]
    pub centre: Centre,
    /// SAC updates (one batch each; the 45 000-step schedule makes about 45 000).
    #[arg(long, default_value_t = 10000)]
    pub updates: u32,
    /// Evaluate on the held-out scenes every this many updates (0: at the end only).
    #[arg(long, default_value_t = 1000)]
    pub every: u32,
    /// Held-out scenes: the first states of this many evaluation episodes.
    #[arg(long, default_value_t = 50)]
    pub test_scenes: u32,
    /// Seed of the held-out scenes (the scenes of `eval --seed`).
    #[arg(long, default_value_t = 0)]
    pub test_seed: u64,
    /// Grid points per residual axis on the held-out scenes, odd (29 = one per pixel).
    #[arg(long, default_value_t = 29)]
    pub grid: u32,
    /// Radius (px) around the actor's mode of the critic's local best
    /// point, reported beside the whole grid's best (as `qmap --local-px`).
    #[arg(long, default_value_t = 3.0)]
    pub local_px: f32,
    /// Output folder (curve.jsonl, curve.png, summary.json).
    #[arg(long, default_value = "runs/grasp-fit")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `explorllm grasp-fit`.
pub fn run(args: GraspFitArgs) -> anyhow::Result<ExitCode> {
    let config = ExperimentConfig::load(&args.config)?;
    let req = GraspFitRequest {
        init: args.init,
        detector: args.detector,
        scenes: args.scenes,
        residuals: args.residuals,
        draw: match args.spread_px {
            None => ResidualDraw::Uniform,
            Some(sigma_px) => ResidualDraw::Around {
                centre: args.centre,
                sigma_px,
            },
        },
        updates: args.updates,
        every: args.every,
        test_scenes: args.test_scenes,
        test_seed: args.test_seed,
        grid: args.grid,
        local_px: args.local_px,
        out: args.out.clone(),
    };
    let bar = (!args.quiet).then(|| {
        let b = ProgressBar::new(u64::from(args.scenes));
        b.set_style(
            ProgressStyle::with_template("{prefix:8} {bar:30} {pos}/{len}  ETA {eta}  {msg}")
                .expect("a valid template"),
        );
        b.set_prefix("scenes");
        b
    });
    let mut updating = false;
    let mut on_progress = |p: FitProgress| match p {
        FitProgress::Collect(k, _) => {
            if let Some(b) = &bar {
                b.set_position(u64::from(k));
            }
        }
        FitProgress::Update(u, n) => {
            if let Some(b) = &bar {
                if !updating {
                    updating = true;
                    b.reset();
                    b.set_length(u64::from(n));
                    b.set_prefix("updates");
                }
                b.set_position(u64::from(u));
            }
        }
        FitProgress::Point(p) => {
            let line = format!(
                "{} updates: best point holds {:.2}, mode {:.2}, local best {:.2} (local chance {:.2}), chance {:.2}, accuracy {:.2}, critic loss {:.4}",
                p.updates,
                p.all.best_holds,
                p.all.mode_holds,
                p.all.local_best_holds,
                p.all.local_chance,
                p.all.chance,
                p.all.accuracy,
                p.critic_loss
            );
            match &bar {
                Some(b) => b.println(line),
                None => eprintln!("{line}"),
            }
        }
    };
    let rep = grasp_fit(
        &config,
        &args.config.display().to_string(),
        &Registry::with_builtins(),
        &req,
        &mut on_progress,
    )?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    println!(
        "{} labelled picks, {} hold; {} ({}); after {} updates:",
        rep.picks, rep.picks_held, rep.network, rep.grasp_source, rep.last.updates
    );
    println!(
        "| letter | scenes | chance | critic's best point holds | actor's mode holds | local best holds | local chance | Q > 0.5 accuracy |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for l in rep.last.per_letter.iter().chain([&rep.last.all]) {
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            l.object,
            l.scenes,
            l.chance,
            l.best_holds,
            l.mode_holds,
            l.local_best_holds,
            l.local_chance,
            l.accuracy
        );
    }
    println!("{}", serde_json::to_string(&rep)?);
    Ok(ExitCode::SUCCESS)
}

/// `--centre`: random | crop.
fn parse_centre(s: &str) -> Result<Centre, String> {
    match s {
        "random" => Ok(Centre::Random),
        "crop" => Ok(Centre::Crop),
        _ => Err(format!("unknown centre {s:?}: random | crop")),
    }
}
