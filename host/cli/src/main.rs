//! `explorllm`: the command-line interface.
//!
//! The binary is thin: it parses arguments, calls into the library crates,
//! prints results and draws progress. Each command family lives in its own
//! module.

mod average_cmd;
mod eval_cmd;
mod export_cmd;
mod frames_cmd;
mod grasp_fit_cmd;
mod perception_cmd;
mod plugins_cmd;
mod policies_cmd;
mod qmap_cmd;
mod sac_cmd;
mod sim_cmd;
mod swap_bench;
mod sweep_cmd;
mod train_cmd;

use clap::{Parser, Subcommand};

/// ExploRLLM: reinforcement learning for pick-and-place, guided by
/// LLM-written exploration code that runs sandboxed as WebAssembly.
#[derive(Parser, Debug)]
#[command(name = "explorllm", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Inspect and check plugins (Wasm components and built-ins).
    #[command(subcommand)]
    Plugins(plugins_cmd::PluginsCommand),
    /// Render a scene of the tabletop simulator to PNG.
    Render(sim_cmd::RenderArgs),
    /// Generate, build, evaluate and select LLM-written exploration policies.
    #[command(subcommand)]
    Policies(policies_cmd::PoliciesCommand),
    /// Detect the objects of one scene and draw the detections to PNG.
    Detect(perception_cmd::DetectArgs),
    /// Precision, recall and centre error of a detector over generated scenes.
    EvalDetector(perception_cmd::EvalDetectorArgs),
    /// Train an ExploRLLM agent (Algorithm 1 over the configured plugins).
    Train(train_cmd::TrainArgs),
    /// Render episodes of the exploration policy with its affordance maps overlaid, and the learner's crops (PNG).
    Frames(frames_cmd::FramesArgs),
    /// Evaluate a checkpoint or a baseline; one JSON line last.
    Eval(eval_cmd::EvalArgs),
    /// Average the networks of several checkpoints of one run into a new checkpoint.
    Average(average_cmd::AverageArgs),
    /// A small evaluation-only copy of a checkpoint (no replay buffer), to keep an agent beside its figures.
    Export(export_cmd::ExportArgs),
    /// The critic's Q over the pick residual against the actor's mode (PNG per scene).
    Qmap(qmap_cmd::QmapArgs),
    /// Fit the config's critic to where the suction cup holds (no RL): capacity against signal.
    GraspFit(grasp_fit_cmd::GraspFitArgs),
    /// Train over a grid of epsilon values and seeds (local workers or Slurm).
    Sweep(sweep_cmd::SweepArgs),
    /// Tables and curves of a sweep folder.
    Report(sweep_cmd::ReportArgs),
    /// Benchmarks; each prints one JSON line last.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// Simulator steps: random pick/place on object centres, with rendering.
    Env(sim_cmd::BenchEnvArgs),
    /// SAC gradient updates of the full paper network on random data
    /// (`--keypoints`: with the crop keypoints; `--grasp-critic`: with a grasp critic).
    Sac(sac_cmd::BenchSacArgs),
    /// Cost of guarded calls into a Wasm plugin.
    Plugin(plugins_cmd::BenchPluginArgs),
    /// Cost of one call of each plugin kind, native against its Wasm component.
    Swap(swap_bench::BenchSwapArgs),
}

/// Fixes the worker-thread count in the environment before any thread
/// starts. candle looks its thread count up on every CPU matrix product,
/// and without `RAYON_NUM_THREADS` that lookup parses `/proc/cpuinfo` each
/// time (measured: ~6 % of the training loop's main thread).
#[allow(unsafe_code)]
fn pin_thread_count() {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let n = std::thread::available_parallelism().map_or(1, |n| n.get());
        // SAFETY: called first thing in `main`, before this process starts
        // any other thread, so nothing can read the environment concurrently.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", n.to_string()) };
    }
}

fn main() -> std::process::ExitCode {
    pin_thread_count();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plugins(cmd) => plugins_cmd::run(cmd),
        Command::Policies(cmd) => policies_cmd::run(cmd),
        Command::Render(args) => sim_cmd::render(args),
        Command::Detect(args) => perception_cmd::detect(args),
        Command::EvalDetector(args) => perception_cmd::eval_detector(args),
        Command::Train(args) => train_cmd::run(args),
        Command::Eval(args) => eval_cmd::run(args),
        Command::Frames(args) => frames_cmd::run(args),
        Command::Average(args) => average_cmd::run(args),
        Command::Export(args) => export_cmd::run(args),
        Command::Qmap(args) => qmap_cmd::run(args),
        Command::GraspFit(args) => grasp_fit_cmd::run(args),
        Command::Sweep(args) => sweep_cmd::run(args),
        Command::Report(args) => sweep_cmd::report(args),
        Command::Bench(BenchCommand::Env(args)) => sim_cmd::bench_env(args),
        Command::Bench(BenchCommand::Sac(args)) => sac_cmd::bench_sac(args),
        Command::Bench(BenchCommand::Plugin(args)) => plugins_cmd::bench_plugin(args),
        Command::Bench(BenchCommand::Swap(args)) => swap_bench::run(args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {}", one_line(&err));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, each cause once: library errors
/// that print their source themselves (`cannot read config X: No such
/// file`) would otherwise repeat it (`...: No such file: No such file`).
fn one_line(err: &anyhow::Error) -> String {
    let mut out = err.to_string();
    for cause in err.chain().skip(1) {
        let c = cause.to_string();
        if !out.contains(&c) {
            out.push_str(": ");
            out.push_str(&c);
        }
    }
    out
}
