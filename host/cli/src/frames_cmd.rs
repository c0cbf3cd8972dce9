//! `explorllm frames CONFIG ...`: episodes of the config's exploration
//! policy rendered to PNG, with its affordance maps overlaid, and beside
//! each frame the learner's crops of the same step (`-learner.png`).

use std::path::PathBuf;
use std::process::ExitCode;

use explorllm::ExperimentConfig;
use explorllm::frames::render_from_config;

/// Arguments of `explorllm frames`.
///
/// Example: `explorllm frames examples/sh-quick.toml --episodes 2 --out runs/frames`
#[derive(clap::Args, Debug)]
pub struct FramesArgs {
    /// The experiment config whose simulator, evaluation detector and policy are used.
    pub config: PathBuf,
    /// Episodes to render.
    #[arg(long, default_value_t = 2)]
    pub episodes: u32,
    /// Seed of the episodes and of the residual sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Upscaling of the frame (nearest neighbour), so crops are easy to see.
    #[arg(long, default_value_t = 3)]
    pub scale: u32,
    /// Folder the PNGs are written to.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `explorllm frames`.
pub fn run(args: FramesArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        (1..=8).contains(&args.scale),
        "--scale must be 1 to 8, not {}",
        args.scale
    );
    let config = ExperimentConfig::load(&args.config)?;
    let registry = explorllm::Registry::with_builtins();
    let steps = render_from_config(
        &config,
        &registry,
        args.episodes,
        args.seed,
        args.scale,
        &args.out,
    )?;
    for s in &steps {
        println!("{}  {}", s.path.display(), s.caption);
    }
    println!(
        "wrote {} frames to {}, each with the learner's crops beside it (*-learner.png)",
        steps.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
