//! `explorllm qmap RUN ...`: the critic's Q over the pick residual, drawn
//! over the crop with the actor's mode; one JSON line last.

use std::path::PathBuf;
use std::process::ExitCode;

use explorllm::Registry;
use explorllm::config::{InitName, TaskName};
use explorllm::eval::DetectorChoice;
use explorllm::qmap::{QmapRequest, qmap};

use crate::eval_cmd::{parse_detector, parse_init, parse_task};

/// Arguments of `explorllm qmap`.
///
/// Example: `explorllm qmap runs/sh-paper --init no --episodes 12 --out runs/sh-paper/qmap`
/// writes one PNG per scene (crop; min(Q1, Q2) over the residual grid;
/// where the suction cup holds) with the actor's mode, its ±1σ box and the
/// critic's best residual marked, `qmap.jsonl` with one line per scene, and
/// prints per letter how often the mode and the best point hold.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
    explorllm qmap runs/sh-paper --episodes 12\n  \
    explorllm qmap runs/lh-paper/checkpoints/step-000000055007 --task lh --episodes 50 --out qmap-55k\n  \
    explorllm qmap runs/lh-paper --task lh --episodes 50 --after-places 1 --out qmap-second-letter")]
pub struct QmapArgs {
    /// A run folder or checkpoint folder of a built-in SAC agent.
    pub checkpoint: PathBuf,
    /// sh | lh.
    #[arg(long, default_value = "sh", value_parser = parse_task)]
    pub task: TaskName,
    /// no | ao.
    #[arg(long, default_value = "no", value_parser = parse_init)]
    pub init: InitName,
    /// Scenes: the first states of this many evaluation episodes.
    #[arg(long, default_value_t = 12)]
    pub episodes: u32,
    /// gt (the training detector) | pixel (the config's [eval.detector]).
    #[arg(long, default_value = "pixel", value_parser = parse_detector)]
    pub detector: DetectorChoice,
    /// Seed of the evaluation episodes (the scenes of `eval --seed`).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Grid points per residual axis, odd (29 = one per pixel of ±14 px).
    #[arg(long, default_value_t = 29)]
    pub grid: u32,
    /// Probe the scene after the deterministic actor's N-th good place in
    /// each episode instead of the first scene (LH: 1 and 2 show the second
    /// and third letter's grasp). Episodes that end first are skipped.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub after_places: u32,
    /// Radius (px) around the mode of the critic's local best point: the
    /// whole grid's best lies where the run may never have picked, so its
    /// Q is extrapolated; the local best ranks what the actor samples.
    #[arg(long, default_value_t = 3.0)]
    pub local_px: f32,
    /// Output folder (default: CHECKPOINT/qmap).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `explorllm qmap`.
pub fn run(args: QmapArgs) -> anyhow::Result<ExitCode> {
    let req = QmapRequest {
        task: args.task,
        init: args.init,
        episodes: args.episodes,
        detector: args.detector,
        seed: args.seed,
        grid: args.grid,
        after_places: args.after_places,
        local_px: args.local_px,
        out: args.out.unwrap_or_else(|| args.checkpoint.join("qmap")),
    };
    let rep = qmap(&args.checkpoint, &Registry::with_builtins(), &req)?;
    println!(
        "| letter | scenes | mode holds | best-Q point holds | local best holds | local chance | σ (px) | |mode| (px) | |best| (px) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for l in &rep.per_letter {
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} |",
            l.object,
            l.scenes,
            l.mode_graspable,
            l.best_graspable,
            l.local_best_graspable,
            l.local_chance,
            l.mean_sigma_px,
            l.mean_mode_radius_px,
            l.mean_best_radius_px
        );
    }
    println!("{}", serde_json::to_string(&rep)?);
    Ok(ExitCode::SUCCESS)
}
