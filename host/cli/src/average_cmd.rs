//! `explorllm average CHECKPOINT... --out DIR`: one checkpoint whose
//! networks are the mean of several checkpoints of one run.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `explorllm average`.
///
/// The networks (actor, critic, target, batch-norm statistics) of the new
/// checkpoint are the mean of the given checkpoints'; its loop state,
/// config, optimiser moments and replay buffer are those of the checkpoint
/// with the most steps. `eval`, `qmap` and `frames` read it like any
/// checkpoint. Built-in SAC only; all checkpoints must come from one run.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
    explorllm train examples/sh-paper.toml --out runs/sh --keep-checkpoints 0\n  \
    explorllm average runs/sh/checkpoints/step-000000040007 runs/sh/checkpoints/final --out runs/sh/avg-40k-45k\n  \
    explorllm eval runs/sh/avg-40k-45k --init no --episodes 50 --detector pixel")]
pub struct AverageArgs {
    /// Checkpoint folders (or run folders: their final or latest checkpoint), two or more.
    #[arg(required = true, num_args = 2..)]
    pub checkpoints: Vec<PathBuf>,
    /// The new checkpoint folder (must not exist).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `explorllm average`; prints one JSON line.
pub fn run(args: AverageArgs) -> anyhow::Result<ExitCode> {
    let rep = explorllm::average::average(&args.checkpoints, &args.out)?;
    for s in &rep.sources {
        eprintln!("  step {:>7}  {}", s.step, s.checkpoint);
    }
    eprintln!(
        "averaged {} checkpoints into {} (loop state and buffer from {})",
        rep.sources.len(),
        rep.out,
        rep.base
    );
    println!("{}", serde_json::to_string(&rep)?);
    Ok(ExitCode::SUCCESS)
}
