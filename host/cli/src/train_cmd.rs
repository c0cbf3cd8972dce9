//! `explorllm train CONFIG.toml [--out DIR] [--resume] [--quiet]
//! [--keep-warmup] [--fork-from CHECKPOINT | --branch-from CHECKPOINT]`.

use std::path::PathBuf;
use std::process::ExitCode;

use explorllm::train::{Progress, TrainObserver, TrainOptions, train};
use explorllm::{ExperimentConfig, PluginSpec, Registry};
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments of `explorllm train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// The experiment config (see examples/).
    pub config: PathBuf,
    /// Run folder (default: runs/<config name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in --out from its latest checkpoint (a finished run is skipped).
    #[arg(long)]
    pub resume: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Also keep the state at the end of the warm-up (the last episode
    /// boundary at or before train.warmup_steps) as checkpoints/warmup, so
    /// that runs with another ε can start from it with --fork-from.
    #[arg(long)]
    pub keep_warmup: bool,
    /// Start from another run's warm-up instead of step 0, e.g.
    /// `--fork-from runs/eps0/checkpoints/warmup`. That run's config must
    /// equal this one but for train.epsilon and name; the result is the
    /// same as training this config from the start (ε acts only after the
    /// warm-up), W steps sooner. Its logs up to there are copied. Ignored
    /// when --out already holds checkpoints (use --resume for those).
    #[arg(long, value_name = "CHECKPOINT")]
    pub fork_from: Option<PathBuf>,
    /// Start from a checkpoint of another run with other learner settings,
    /// e.g. `--branch-from runs/a/checkpoints/step-000000035002` with a
    /// config that turns an auxiliary loss off: an ablation that shares the
    /// run's first 35 000 steps instead of retraining them. The config must
    /// equal that run's but for name, train.epsilon, train.total_steps
    /// (above the checkpoint's step) and [algorithm.settings], where the
    /// learner refuses any setting that would change what the checkpoint
    /// holds (the built-in SAC names the ones it accepts). The logs up to
    /// the checkpoint are copied and RUN/branch.json names the checkpoint
    /// and the settings changed. Ignored when --out already holds
    /// checkpoints (use --resume for those).
    #[arg(long, value_name = "CHECKPOINT", conflicts_with = "fork_from")]
    pub branch_from: Option<PathBuf>,
    /// With --keep-warmup: stop once checkpoints/warmup is written (the
    /// first episode boundary past the warm-up), e.g. for a folder that only
    /// gives its warm-up to other runs. Exits at once when it is there.
    #[arg(long, requires = "keep_warmup")]
    pub stop_after_warmup: bool,
    /// Periodic checkpoints to keep, newest first (0 = all). Each holds the
    /// replay buffer (about 0.9 GB at the paper's 45 000 transitions). Kept
    /// ones can be evaluated afterwards (`explorllm eval
    /// RUN/checkpoints/step-N --save SWEEP/evals/checkpoints.jsonl`) for the
    /// report's checkpoint table. May change between sessions of a run.
    #[arg(long, value_name = "N", default_value_t = explorllm::checkpoint::KEEP)]
    pub keep_checkpoints: usize,
    /// Steps between periodic checkpoints from here on, in place of the
    /// config's train.checkpoint_every. Not part of the run (checkpoints do
    /// not change its trajectory), so `--resume` may use it: e.g.
    /// `--resume --checkpoint-every 1000 --keep-checkpoints 0` on a copy of
    /// a run stopped at 40k keeps 41k, 42k, ... for `explorllm average`.
    #[arg(long, value_name = "STEPS")]
    pub checkpoint_every: Option<u64>,
    /// Continue the finished run in --out to N steps in all (its
    /// train.total_steps raised to N; the config given must be the run's own
    /// but for that key, e.g. RUN/config.toml). The final checkpoint becomes
    /// the periodic one of its step, the shorter run's final.json, agent/
    /// and done.json move to RUN/extended/, and training resumes from there; a
    /// repeated call resumes. Not bit-identical to a run trained to N from
    /// the start: the shorter run cut its last episode at its budget.
    #[arg(long, value_name = "N", conflicts_with_all = ["fork_from", "branch_from", "stop_after_warmup"])]
    pub extend_to: Option<u64>,
    /// Swap one plugin of the config without editing it: `SECTION=SPEC`,
    /// e.g. `--plugin sim=wasm:plugins/target/wasm32-wasip2/release/sim_kinematic.wasm`
    /// (SECTION: sim, detector, eval.detector, policy, algorithm; a relative
    /// wasm: path is relative to the current folder). The section keeps its
    /// settings table. Repeat for several.
    #[arg(long = "plugin", value_name = "SECTION=SPEC")]
    pub plugins: Vec<String>,
}

/// Applies one `--plugin SECTION=SPEC` to `config`.
fn swap_plugin(config: &mut ExperimentConfig, arg: &str) -> anyhow::Result<()> {
    let (section, spec) = arg.split_once('=').ok_or_else(|| {
        anyhow::anyhow!("--plugin {arg}: write SECTION=SPEC, e.g. sim=builtin:toy-tabletop")
    })?;
    let spec = PluginSpec::parse(spec)
        .map_err(|e| anyhow::anyhow!("--plugin {arg}: {e}"))?
        .resolved(&std::env::current_dir()?);
    let slot = match section.trim() {
        "sim" => &mut config.sim,
        "detector" => &mut config.detector,
        "eval.detector" => config
            .eval
            .detector
            .get_or_insert_with(|| explorllm::config::PluginSection::new(spec.clone())),
        "policy" => &mut config.policy,
        "algorithm" => &mut config.algorithm,
        other => anyhow::bail!(
            "--plugin {arg}: no section `{other}`; use sim, detector, eval.detector, policy or algorithm"
        ),
    };
    slot.plugin = spec;
    Ok(())
}

struct Bar(Option<ProgressBar>);

impl TrainObserver for Bar {
    fn start(&mut self, step: u64, total: u64) {
        if let Some(b) = &self.0 {
            b.set_length(total);
            b.set_position(step);
            b.reset_eta();
        }
    }
    fn progress(&mut self, p: &Progress) {
        if let Some(b) = &self.0 {
            b.set_position(p.step);
            b.set_message(format!(
                "{:.1} steps/s | return {:.2} | success {:.2} | explore {:.2}{}",
                p.steps_per_s,
                p.recent_return,
                p.recent_success,
                p.explore_fraction,
                p.last_eval_success
                    .map(|s| format!(" | eval {s:.2}"))
                    .unwrap_or_default()
            ));
        }
    }
    fn message(&mut self, m: &str) {
        match &self.0 {
            Some(b) => b.println(m),
            None => eprintln!("{m}"),
        }
    }
    fn finish(&mut self) {
        if let Some(b) = &self.0 {
            b.finish();
        }
    }
}

/// Runs `explorllm train`.
pub fn run(args: TrainArgs) -> anyhow::Result<ExitCode> {
    let mut config = ExperimentConfig::load(&args.config)?;
    for p in &args.plugins {
        swap_plugin(&mut config, p)?;
    }
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(&config.name));
    if let Some(n) = args.extend_to {
        config.train.total_steps = n;
    }
    let bar = (!args.quiet).then(|| {
        let b = ProgressBar::new(config.train.total_steps);
        b.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} steps  ETA {eta}  {msg}")
                .expect("a valid template"),
        );
        b
    });
    let registry = Registry::with_builtins();
    // Every plugin the run uses, created once before any folder is written.
    explorllm::preflight::check(
        &config,
        &args.config,
        &registry,
        &explorllm::preflight::training_slots(&config),
    )?;
    let mut resume = args.resume;
    if args.extend_to.is_some() {
        match explorllm::extend::prepare(&config, &out)? {
            explorllm::extend::Prepared::Extended {
                from_step,
                from_total,
                kept_final,
            } => eprintln!(
                "extending {} from {from_total} to {} steps: resuming at step {from_step}; \
                 the {from_total}-step final evaluation is kept in {}",
                out.display(),
                config.train.total_steps,
                kept_final.display()
            ),
            explorllm::extend::Prepared::AlreadyPrepared => {}
        }
        resume = true;
    }
    let summary = train(
        &config,
        &registry,
        &out,
        &TrainOptions {
            resume,
            stop_at: None,
            keep_warmup: args.keep_warmup,
            fork_from: args.fork_from,
            branch_from: args.branch_from,
            stop_after_warmup: args.stop_after_warmup,
            keep_checkpoints: Some(args.keep_checkpoints),
            checkpoint_every: args.checkpoint_every,
        },
        &mut Bar(bar),
    )?;
    for r in &summary.final_eval {
        print!("{}", r.markdown());
    }
    println!("{}", serde_json::to_string(&summary)?);
    Ok(ExitCode::SUCCESS)
}
