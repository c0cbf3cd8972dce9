//! `explorllm sweep CONFIG.toml --eps ... --seeds ...` and `explorllm report SWEEP_DIR`.

use std::path::PathBuf;
use std::process::ExitCode;

use explorllm::sweep::{parse_eps, parse_seeds, plan, run_local, write_slurm};
use explorllm::{ExperimentConfig, Registry};

/// Arguments of `explorllm sweep`.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// The base config; each run overrides train.epsilon and train.seed.
    pub config: PathBuf,
    /// ε values, comma-separated.
    #[arg(long, default_value = "0,0.1,0.2,0.3,0.5,0.7,0.9")]
    pub eps: String,
    /// Seeds: `0..6` (end exclusive) or `0,1,2`.
    #[arg(long, default_value = "0..6")]
    pub seeds: String,
    /// Sweep folder (default: sweeps/<config name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Local worker threads.
    #[arg(long, default_value_t = 1)]
    pub workers: usize,
    /// Write the Slurm job arrays, manifests and submit.sh into this folder
    /// instead of running.
    #[arg(long)]
    pub slurm: Option<PathBuf>,
    /// Train every run's warm-up on its own. By default the warm-up is
    /// trained once per seed (the runs of a seed are identical up to
    /// train.warmup_steps) and the seed's other runs start from it; the
    /// results are the same either way. With --slurm, the warm-ups are an
    /// array of their own that submit.sh submits first.
    #[arg(long)]
    pub no_share_warmup: bool,
    /// Periodic checkpoints each run keeps (`train --keep-checkpoints`;
    /// 0 = all, default 2). Evaluating them afterwards gives the report's
    /// checkpoint table; each holds the replay buffer (about 0.9 GB at the
    /// paper's 45 000 transitions).
    #[arg(long, value_name = "N")]
    pub keep_checkpoints: Option<usize>,
}

/// Runs `explorllm sweep`.
pub fn run(args: SweepArgs) -> anyhow::Result<ExitCode> {
    let base = ExperimentConfig::load(&args.config)?;
    let eps = parse_eps(&args.eps).map_err(anyhow::Error::msg)?;
    let seeds = parse_seeds(&args.seeds).map_err(anyhow::Error::msg)?;
    let dir = args
        .out
        .unwrap_or_else(|| PathBuf::from("sweeps").join(&base.name));
    // Every plugin the runs use (the policy when any ε > 0), before any run starts.
    let mut widest = base.clone();
    widest.train.epsilon = eps.iter().copied().fold(0.0, f64::max);
    explorllm::preflight::check(
        &widest,
        &args.config,
        &Registry::with_builtins(),
        &explorllm::preflight::training_slots(&widest),
    )?;
    let mut p = plan(&base, &eps, &seeds, &dir, !args.no_share_warmup)?;
    p.keep_checkpoints = args.keep_checkpoints;
    if let Some(s) = &args.slurm {
        let bin = std::env::current_exe()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|_| "explorllm".into());
        let f = write_slurm(&dir, &p, s, &bin, !args.no_share_warmup)?;
        println!(
            "{}",
            serde_json::json!({
                "runs": p.runs.len(),
                "manifest": f.manifest,
                "script": f.script,
                "warmups": f.warmups.as_ref().map(|w| &w.1),
                "submit": f.submit,
            })
        );
        return Ok(ExitCode::SUCCESS);
    }
    let results = run_local(
        &dir,
        &p,
        &Registry::with_builtins(),
        args.workers,
        &|d, n, r, res| match res {
            Ok(s) => eprintln!(
                "[{d}/{n}] {} done: {} steps in {:.0} s",
                r.dir.display(),
                s.steps,
                s.wall_s
            ),
            Err(e) => eprintln!("[{d}/{n}] {} failed: {e}", r.dir.display()),
        },
    );
    let failed = results.iter().filter(|(_, r)| r.is_err()).count();
    println!(
        "{}",
        serde_json::json!({"runs": results.len(), "failed": failed, "dir": dir})
    );
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// Arguments of `explorllm report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// A folder written by `explorllm sweep`.
    pub sweep_dir: PathBuf,
}

/// Runs `explorllm report`.
pub fn report(args: ReportArgs) -> anyhow::Result<ExitCode> {
    let rep = explorllm::report::report(&args.sweep_dir)?;
    print!(
        "{}",
        explorllm::report::markdown(&rep, &args.sweep_dir.display().to_string())
    );
    println!(
        "{}",
        serde_json::json!({"runs": rep.runs.0, "finished": rep.runs.1, "report": args.sweep_dir.join("report")})
    );
    Ok(ExitCode::SUCCESS)
}
