//! `explorllm eval CHECKPOINT... ...`: the agent or a baseline, one JSON
//! line per checkpoint, in the order given (the last line is the last
//! checkpoint's).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use explorllm::config::{InitName, SplitName, TaskName};
use explorllm::eval::{DetectorChoice, EvalRequest, EvalSource, Method, eval_request};
use explorllm::{PluginSpec, Registry};

/// Arguments of `explorllm eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// A run folder or checkpoint folder; for `--mode cap`, a config file
    /// works too. Several are evaluated in turn, e.g. every kept checkpoint
    /// of a sweep: `sweep/runs/*/checkpoints/step-*`.
    #[arg(required = true, num_args = 1..)]
    pub checkpoint: Vec<PathBuf>,
    /// agent | cap | socratic | inner-monologue.
    #[arg(long, default_value = "agent", value_parser = Method::parse)]
    pub mode: Method,
    /// sh | lh.
    #[arg(long, default_value = "sh", value_parser = parse_task)]
    pub task: TaskName,
    /// no | ao.
    #[arg(long, default_value = "no", value_parser = parse_init)]
    pub init: InitName,
    /// seen | unseen.
    #[arg(long, default_value = "seen", value_parser = parse_split)]
    pub colors: SplitName,
    /// seen | unseen.
    #[arg(long, default_value = "seen", value_parser = parse_split)]
    pub letters: SplitName,
    /// Episodes (paper: 50).
    #[arg(long, default_value_t = 50)]
    pub episodes: u32,
    /// gt (the training detector) | pixel (the config's [eval.detector]).
    #[arg(long, default_value = "pixel", value_parser = parse_detector)]
    pub detector: DetectorChoice,
    /// Seed of the evaluation episodes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Step cap per episode (default: the config's evaluation cap).
    #[arg(long)]
    pub max_steps: Option<u32>,
    /// Sample the agent's actions instead of taking the mode (default: the
    /// mode, as the paper); separates a mean that misses from an unlearned task.
    #[arg(long)]
    pub stochastic: bool,
    /// Take the mode, but sample the action of each step that follows a pick
    /// which did not hold (agent, socratic and inner-monologue modes: the
    /// SH agent the planners call is sampled after its miss the same way).
    /// Not the paper's protocol: after a
    /// missed pick the scene is unchanged and the mode repeats it; this
    /// measures how much of the mode's failure is that repeat.
    #[arg(long, conflicts_with_all = ["stochastic", "critic_grid", "critic_samples"])]
    pub sample_after_miss: bool,
    /// Keep the agent's primitive and object but take the residual with the
    /// highest critic value, min(Q1, Q2), over an N x N grid of the residual
    /// range (and the mode); built-in SAC only, e.g. 29. Not the paper's
    /// protocol: tells whether the critic knows a grasp the actor's mean misses.
    #[arg(long, value_name = "N", conflicts_with = "critic_samples")]
    pub critic_grid: Option<u32>,
    /// Keep the agent's primitive and object but take the residual with the
    /// highest min(Q1, Q2) among N samples of the actor's own Gaussian in
    /// this state (one fixed set of draws, so still a function of the
    /// observation) and its mode; built-in SAC only, e.g. 32. Not the
    /// paper's protocol: the critic asked only where the actor puts mass.
    #[arg(long, value_name = "N")]
    pub critic_samples: Option<u32>,
    /// Simulator settings for this evaluation only, a TOML table as text,
    /// set over the run config's [sim.settings] key by key; keys in
    /// host/sim/src/config.rs. E.g. camera noise: `--sim-settings
    /// $'depth_noise_m = 0.001\ncolour_noise = 2.0'`. Recorded in the JSON
    /// line as `sim_settings`. Not the paper's protocol.
    #[arg(long, value_name = "TOML", default_value = "")]
    pub sim_settings: String,
    /// The exploration policy for this evaluation, in place of the run
    /// config's [policy] plugin: `wasm:PATH` (relative to the working
    /// directory) or `builtin:NAME`. For an agent kept on another machine,
    /// whose config names the policy by its absolute path there, e.g.
    /// `--mode cap --policy wasm:runs/policies/sh/selected.wasm`. Recorded
    /// in the JSON line as `policy`.
    #[arg(long, value_name = "PLUGIN", value_parser = parse_policy)]
    pub policy: Option<PluginSpec>,
    /// Print the JSON line (always printed last; this flag drops the table).
    /// With several checkpoints, one line each.
    #[arg(long)]
    pub json: bool,
    /// Also append the JSON line(s) to this file (e.g. SWEEP/evals/cap.jsonl
    /// for `report`; SWEEP/evals/checkpoints.jsonl for its checkpoint table).
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Write every step of every episode to this file as JSON lines
    /// (written afresh): the checkpoint and split, then episode, step,
    /// primitive, object slot and label, residual, position, reward, error
    /// class, whether the pick attached and the suction share. Takes a
    /// failed episode apart.
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
}

pub(crate) fn parse_task(s: &str) -> Result<TaskName, String> {
    match s {
        "sh" => Ok(TaskName::Sh),
        "lh" => Ok(TaskName::Lh),
        _ => Err("use sh or lh".into()),
    }
}
pub(crate) fn parse_init(s: &str) -> Result<InitName, String> {
    match s {
        "no" => Ok(InitName::No),
        "ao" => Ok(InitName::Ao),
        _ => Err("use no or ao".into()),
    }
}
fn parse_split(s: &str) -> Result<SplitName, String> {
    match s {
        "seen" => Ok(SplitName::Seen),
        "unseen" => Ok(SplitName::Unseen),
        _ => Err("use seen or unseen".into()),
    }
}
/// A plugin named on the command line; a relative `wasm:` path is made
/// absolute against the working directory (in a config it is relative to
/// the config file).
fn parse_policy(s: &str) -> Result<PluginSpec, String> {
    match PluginSpec::parse(s)? {
        PluginSpec::Wasm(p) if p.is_relative() => std::env::current_dir()
            .map(|d| PluginSpec::Wasm(d.join(p)))
            .map_err(|e| format!("cannot read the working directory: {e}")),
        spec => Ok(spec),
    }
}
pub(crate) fn parse_detector(s: &str) -> Result<DetectorChoice, String> {
    match s {
        "gt" => Ok(DetectorChoice::Gt),
        "pixel" => Ok(DetectorChoice::Pixel),
        _ => Err("use gt or pixel".into()),
    }
}

/// Runs `explorllm eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    let req = EvalRequest {
        method: args.mode,
        task: args.task,
        init: args.init,
        colors: args.colors,
        letters: args.letters,
        episodes: args.episodes,
        detector: args.detector,
        seed: args.seed,
        max_steps: args.max_steps,
        stochastic: args.stochastic,
        sample_after_miss: args.sample_after_miss,
        critic_grid: args.critic_grid,
        critic_samples: args.critic_samples,
        sim_settings: toml::from_str(&args.sim_settings)
            .context("parsing --sim-settings as a TOML table (e.g. 'depth_noise_m = 0.001')")?,
        policy: args.policy.clone(),
    };
    let registry = Registry::with_builtins();
    let mut trace = match &args.trace {
        Some(p) => {
            if let Some(d) = p.parent() {
                std::fs::create_dir_all(d)?;
            }
            let f = std::fs::File::create(p)
                .with_context(|| format!("cannot create the trace file {}", p.display()))?;
            Some(std::io::BufWriter::new(f))
        }
        None => None,
    };
    for path in &args.checkpoint {
        let source = if path.extension().is_some_and(|e| e == "toml") {
            EvalSource::Config(path)
        } else {
            EvalSource::Checkpoint(path)
        };
        let rep = eval_request(source, &registry, &req)
            .with_context(|| format!("evaluating {}", path.display()))?;
        if !args.json {
            print!("{}", rep.markdown());
        }
        if let Some(w) = trace.as_mut() {
            write_trace(w, &rep)?;
        }
        let line = serde_json::to_string(&rep)?;
        if let Some(p) = &args.save {
            use std::io::Write;
            if let Some(d) = p.parent() {
                std::fs::create_dir_all(d)?;
            }
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)?;
            writeln!(f, "{line}")?;
        }
        println!("{line}");
    }
    if let Some(mut w) = trace {
        use std::io::Write;
        w.flush()?;
    }
    Ok(ExitCode::SUCCESS)
}

/// One JSON line per step of `rep`, each with what was evaluated.
fn write_trace(
    w: &mut impl std::io::Write,
    rep: &explorllm::eval::EvalReport,
) -> anyhow::Result<()> {
    for s in &rep.trace {
        let mut v = serde_json::json!({
            "checkpoint": rep.checkpoint,
            "method": rep.method,
            "task": rep.task,
            "init": rep.init,
            "colors": rep.colors,
            "letters": rep.letters,
            "stochastic": rep.stochastic,
        });
        if let (Some(m), serde_json::Value::Object(step)) =
            (v.as_object_mut(), serde_json::to_value(s)?)
        {
            m.extend(step);
        }
        writeln!(w, "{v}")?;
    }
    Ok(())
}
