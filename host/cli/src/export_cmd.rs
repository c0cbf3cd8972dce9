//! `explorllm export CHECKPOINT --out DIR`: a small checkpoint for
//! evaluation only, to keep an agent beside its figures.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `explorllm export`.
///
/// The new folder holds the networks (actor, critic, target, batch-norm
/// statistics), entropy coefficients, counters, loop state and config of
/// the checkpoint, without its replay buffer and optimiser moments: a few
/// megabytes instead of gigabytes. `eval`, `qmap` and `frames` read it like
/// any checkpoint and the agent acts exactly as in the source; training
/// cannot continue from it. Built-in SAC only.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
    explorllm export runs/lh --out results/lh-agent-100k\n  \
    explorllm eval results/lh-agent-100k --task lh --init no --episodes 50 --detector pixel")]
pub struct ExportArgs {
    /// A checkpoint folder, or a run folder (its final or latest checkpoint).
    pub checkpoint: PathBuf,
    /// The new checkpoint folder (must not exist).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `explorllm export`; prints one JSON line.
pub fn run(args: ExportArgs) -> anyhow::Result<ExitCode> {
    let rep = explorllm::export::export(&args.checkpoint, &args.out)?;
    eprintln!(
        "exported step {} of {} into {} ({:.1} MB of learner state, was {:.1} MB)",
        rep.step,
        rep.source,
        rep.out,
        rep.bytes as f64 / 1e6,
        rep.source_bytes as f64 / 1e6
    );
    println!("{}", serde_json::to_string(&rep)?);
    Ok(ExitCode::SUCCESS)
}
