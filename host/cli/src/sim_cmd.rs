//! `explorllm render` and `explorllm bench env`: the tabletop simulator from
//! the command line.

use anyhow::Context;
use explorllm_api::{InitMode, Split, TaskConfig, TaskKind};
use explorllm_sim::bench::{self, BenchConfig};
use explorllm_sim::{Preset, RapierTabletop, SimSettings, png_io};
use std::path::PathBuf;
use std::process::ExitCode;

/// Which task, on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum TaskArg {
    /// Short horizon: "Pick the letter X and place it in the Y bowl".
    Sh,
    /// Long horizon: "Put all letters in the bowl of the corresponding color".
    Lh,
}

impl From<TaskArg> for TaskKind {
    fn from(t: TaskArg) -> TaskKind {
        match t {
            TaskArg::Sh => TaskKind::ShortHorizon,
            TaskArg::Lh => TaskKind::LongHorizon,
        }
    }
}

/// Which initialisation, on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum InitArg {
    /// No overlap between letters and bowls.
    No,
    /// Overlaps allowed: letters may start on or in bowls.
    Ao,
}

impl From<InitArg> for InitMode {
    fn from(i: InitArg) -> InitMode {
        match i {
            InitArg::No => InitMode::NoOverlap,
            InitArg::Ao => InitMode::AllowOverlap,
        }
    }
}

/// Seen or unseen split, on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum SplitArg {
    /// The training split.
    Seen,
    /// The held-out split.
    Unseen,
}

impl From<SplitArg> for Split {
    fn from(s: SplitArg) -> Split {
        match s {
            SplitArg::Seen => Split::Seen,
            SplitArg::Unseen => Split::Unseen,
        }
    }
}

/// Scene preset, on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum PresetArg {
    /// 0.6 × 0.6 m, 224 × 224 at 2.679 mm/px (the paper authors' scene).
    Explorllm,
    /// 0.5 × 1.0 m, 160 × 320 at 3.125 mm/px (Ravens / CLIPort).
    Ravens,
}

impl From<PresetArg> for Preset {
    fn from(p: PresetArg) -> Preset {
        match p {
            PresetArg::Explorllm => Preset::Explorllm,
            PresetArg::Ravens => Preset::Ravens,
        }
    }
}

/// Arguments of `explorllm render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Task of the episode.
    #[arg(long, value_enum, default_value = "sh")]
    task: TaskArg,
    /// Initialisation mode.
    #[arg(long, value_enum, default_value = "no")]
    init: InitArg,
    /// Episode seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Scene preset.
    #[arg(long, value_enum, default_value = "explorllm")]
    preset: PresetArg,
    /// Colour split.
    #[arg(long, value_enum, default_value = "seen")]
    colors: SplitArg,
    /// Letter split.
    #[arg(long, value_enum, default_value = "seen")]
    letters: SplitArg,
    /// Where to write the RGB image (PNG).
    #[arg(long)]
    out: PathBuf,
    /// Also write the depth (height above the table; white = 5 cm) as PNG.
    #[arg(long)]
    depth: Option<PathBuf>,
    /// Also write the object-id mask (grey level 40 per id) as PNG.
    #[arg(long)]
    mask: Option<PathBuf>,
}

/// Arguments of `explorllm bench env`.
#[derive(clap::Args, Debug)]
pub struct BenchEnvArgs {
    /// Task to run.
    #[arg(long, value_enum, default_value = "sh")]
    task: TaskArg,
    /// Initialisation mode.
    #[arg(long, value_enum, default_value = "no")]
    init: InitArg,
    /// Steps on the single environment, and per environment in the batch.
    #[arg(long, default_value_t = 500)]
    steps: usize,
    /// Environments in the batch, one worker thread each.
    #[arg(long, default_value_t = 2)]
    envs: usize,
    /// Seed of the episodes and of the random actions.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print only the JSON line.
    #[arg(long)]
    json: bool,
}

/// `explorllm render`: one reset, written to PNG files.
pub fn render(args: RenderArgs) -> anyhow::Result<ExitCode> {
    let settings = SimSettings {
        preset: args.preset.into(),
        ..SimSettings::default()
    };
    let mut sim = RapierTabletop::with_settings(settings)?;
    let task = TaskConfig {
        task: args.task.into(),
        init: args.init.into(),
        colors: args.colors.into(),
        letters: args.letters.into(),
        max_steps: explorllm_sim::task::default_max_steps(args.task.into(), false),
    };
    let obs = sim.reset_episode(args.seed, &task)?;
    png_io::write_rgb(&args.out, &obs.image).context("writing the RGB image")?;
    println!("{}", obs.instruction);
    for (i, o) in obs.objects.iter().enumerate() {
        println!(
            "{i}: {:<18} centre ({:6.1}, {:6.1}) px  position ({:.3}, {:.3}, {:.3}) m",
            o.label, o.centre.x, o.centre.y, o.position[0], o.position[1], o.position[2]
        );
    }
    println!("wrote {}", args.out.display());
    if let Some(p) = &args.depth {
        png_io::write_depth(p, &obs.image).context("writing the depth image")?;
        println!("wrote {}", p.display());
    }
    if let Some(p) = &args.mask {
        png_io::write_mask(p, obs.image.width, obs.image.height, &obs.mask)
            .context("writing the mask")?;
        println!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `explorllm bench env`: times steps and resets; prints one JSON line last.
pub fn bench_env(args: BenchEnvArgs) -> anyhow::Result<ExitCode> {
    if args.steps == 0 {
        anyhow::bail!("--steps must be at least 1");
    }
    let cfg = BenchConfig {
        task: args.task.into(),
        init: args.init.into(),
        steps: args.steps,
        envs: args.envs,
        seed: args.seed,
        settings: SimSettings::default(),
    };
    let report = bench::run(&cfg)?;
    if !args.json {
        println!(
            "one env, one thread: median step {:.3} ms, p95 {:.3} ms, reset {:.3} ms, {:.0} steps/s, {:.0} substeps/step",
            report.median_step_ms,
            report.p95_step_ms,
            report.reset_ms,
            report.single_steps_per_s,
            report.mean_substeps
        );
        println!(
            "batch of {} envs on {} threads: {:.0} steps/s; peak RSS {:.0} MiB",
            report.batch_envs, report.batch_threads, report.steps_per_s, report.peak_rss_mb
        );
    }
    println!("{}", serde_json::to_string(&report)?);
    Ok(ExitCode::SUCCESS)
}
