//! `explorllm policies generate`: ask the LLM (or replay its cassettes) for
//! candidate exploration policies, build each into a Wasm component,
//! evaluate each as the exploration policy alone (ε = 1), select the best,
//! and write the components, `selection.json` and `selection.md`.
//!
//! Offline by default: `--llm-mode replay` answers from the cassettes
//! shipped in `prompts/cassettes/` (hand-written for the offline mode, not
//! recordings of a hosted model). `--llm-mode record --llm live` asks the
//! server at `OPENAI_BASE_URL` (key `OPENAI_API_KEY`) and records.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use explorllm::eval::{Actors, EvalSpec, Method, evaluate};
use explorllm::{PluginSpec, Registry};
use explorllm_api::{InitMode, Split, TaskConfig, TaskKind};
use explorllm_llm::authored::AuthoredBackend;
use explorllm_llm::cassette::{CassetteStore, Mode};
use explorllm_llm::client::{ChatClient, ClientConfig};
use explorllm_llm::codegen::compile::{BuildConfig, Builder};
use explorllm_llm::codegen::{DEFAULT_REPAIR_ROUNDS, Generator};
use explorllm_llm::llm::{Backend, Llm};
use explorllm_llm::prompts::{Prompts, task_tag};
use explorllm_llm::select::{Row, Score, Selection, choose};
use explorllm_runtime::{PluginHost, SandboxLimits};

/// The model named in the shipped cassettes' requests: it names the
/// hand-written offline answers, not any hosted model.
pub const OFFLINE_MODEL: &str = "offline-authored";

/// Policy subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum PoliciesCommand {
    /// Generate, build, evaluate and select exploration-policy candidates.
    Generate(Box<GenerateArgs>),
    /// Render the example images of the low-level prompts (`prompts/images/`)
    /// with the simulator. Changing them changes every low-level request key:
    /// re-record the cassettes afterwards.
    PromptImages(PromptImagesArgs),
}

/// Arguments of `explorllm policies prompt-images`.
#[derive(clap::Args, Debug)]
pub struct PromptImagesArgs {
    /// Scene seed.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Repository root (default: the one this binary was built from).
    #[arg(long)]
    pub repo: Option<PathBuf>,
}

/// Crops are 28 px; shown to a vision model at 8x (nearest neighbour) so
/// that their shapes are visible, as GPT-4V got enlarged patches.
const CROP_ZOOM: usize = 8;

/// Arguments of `explorllm policies generate`.
#[derive(clap::Args, Debug)]
pub struct GenerateArgs {
    /// Task: `sh` (short horizon) or `lh` (long horizon).
    #[arg(long)]
    pub task: String,
    /// Candidates to generate (seeds 0..N).
    #[arg(long, default_value_t = 5)]
    pub candidates: u64,
    /// Evaluation episodes per candidate.
    #[arg(long, default_value_t = 20)]
    pub episodes: u32,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// `replay` (cassettes only), `record` (ask and record) or `off` (ask, keep nothing).
    #[arg(long, default_value = "replay")]
    pub llm_mode: String,
    /// What answers in `record`/`off`: `live` (the OpenAI-compatible server) or
    /// `authored` (the hand-written offline answers, to rebuild the shipped cassettes).
    #[arg(long, default_value = "live")]
    pub llm: String,
    /// Base URL of the OpenAI-compatible server (default: `$OPENAI_BASE_URL`,
    /// else OpenAI's); the key always comes from `$OPENAI_API_KEY`.
    #[arg(long)]
    pub base_url: Option<String>,
    /// Whole-request timeout of live calls, seconds.
    #[arg(long, default_value_t = 120)]
    pub timeout_s: u64,
    /// Model name (default: `$OPENAI_MODEL`, else the offline answers' name).
    #[arg(long)]
    pub model: Option<String>,
    /// Cassette file `record` writes (default: `prompts/cassettes/{task}.json`
    /// for authored answers, `OUT/recorded.json` for live ones).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Folder of cassettes `replay` reads (default: `prompts/cassettes`).
    #[arg(long)]
    pub cassettes: Option<PathBuf>,
    /// Repository root (default: the one this binary was built from).
    #[arg(long)]
    pub repo: Option<PathBuf>,
    /// Repair rounds after a compile error.
    #[arg(long, default_value_t = DEFAULT_REPAIR_ROUNDS)]
    pub repair_rounds: u32,
    /// Seed of the evaluation episodes.
    #[arg(long, default_value_t = 2024)]
    pub eval_seed: u64,
    /// Evaluation step cap (default: 5 for sh, 10 for lh).
    #[arg(long)]
    pub max_steps: Option<u32>,
    /// Simulator plugin for the evaluation.
    #[arg(long, default_value = DEFAULT_SIM)]
    pub sim: String,
    /// Detector plugin for the evaluation.
    #[arg(long, default_value = DEFAULT_DETECTOR)]
    pub detector: String,
    /// Observation builder and action mapping of the evaluation.
    #[arg(long, default_value = "builtin:default")]
    pub perception: String,
    /// Settings of the evaluation detector, as TOML text (e.g.
    /// `sigma_px = 7.0` for `builtin:ground-truth`).
    #[arg(long, default_value = "")]
    pub detector_settings: String,
}

/// The simulator of the evaluation by default.
const DEFAULT_SIM: &str = "builtin:rapier-tabletop";
/// The detector of the evaluation by default: the pixel detector, which
/// sees only the image, as ViLD did in the paper's evaluation.
const DEFAULT_DETECTOR: &str = "builtin:pixel";

fn repo_root(arg: &Option<PathBuf>) -> PathBuf {
    arg.clone()
        .unwrap_or_else(explorllm_runtime::plugins_build::repo_root)
}

/// Runs a `policies` subcommand.
pub fn run(cmd: PoliciesCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        PoliciesCommand::Generate(args) => generate(*args),
        PoliciesCommand::PromptImages(args) => prompt_images(args),
    }
}

fn prompt_images(args: PromptImagesArgs) -> anyhow::Result<ExitCode> {
    use explorllm_api::{CROP_SIZE, ObjectKind, RgbdImage, SimBackend};
    let dir = repo_root(&args.repo).join("prompts/images");
    std::fs::create_dir_all(&dir)?;
    let mut sim = explorllm_sim::RapierTabletop::new()?;
    let task = TaskConfig {
        task: TaskKind::ShortHorizon,
        init: InitMode::NoOverlap,
        colors: Split::Seen,
        letters: Split::Seen,
        max_steps: 5,
    };
    let obs = sim.reset(args.seed, &task)?;
    let write = |name: &str, img: &RgbdImage| -> anyhow::Result<()> {
        explorllm_sim::png_io::write_rgb(&dir.join(name), img)?;
        println!("wrote {}", dir.join(name).display());
        Ok(())
    };
    write("scene.png", &obs.image)?;
    let zoom = |c: &RgbdImage| {
        let s = CROP_SIZE * CROP_ZOOM;
        let mut rgb = vec![0u8; s * s * 3];
        for y in 0..s {
            for x in 0..s {
                let src = ((y / CROP_ZOOM) * CROP_SIZE + x / CROP_ZOOM) * 3;
                rgb[(y * s + x) * 3..(y * s + x) * 3 + 3].copy_from_slice(&c.rgb[src..src + 3]);
            }
        }
        RgbdImage {
            width: s as u32,
            height: s as u32,
            rgb,
            depth: vec![0.0; s * s],
        }
    };
    let half = (CROP_SIZE / 2) as i64;
    let mut bowl_done = false;
    for o in &obs.objects {
        let (x0, y0) = (
            o.centre.x.floor() as i64 - half,
            o.centre.y.floor() as i64 - half,
        );
        let crop = explorllm::perception::crop_image(&obs.image, x0, y0);
        match o.kind {
            ObjectKind::Letter => write(&format!("crop-letter-{}.png", o.name), &zoom(&crop))?,
            ObjectKind::Bowl if !bowl_done => {
                write("crop-bowl.png", &zoom(&crop))?;
                bowl_done = true;
            }
            ObjectKind::Bowl => {}
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn generate(args: GenerateArgs) -> anyhow::Result<ExitCode> {
    let task = match args.task.as_str() {
        "sh" => TaskKind::ShortHorizon,
        "lh" => TaskKind::LongHorizon,
        other => bail!("unknown task {other:?}: use sh or lh"),
    };
    let repo = repo_root(&args.repo);
    let prompts = Prompts::open(&repo.join("prompts"))?;
    let mode: Mode = args.llm_mode.parse().map_err(anyhow::Error::msg)?;
    let model = args
        .model
        .clone()
        .or_else(|| std::env::var("OPENAI_MODEL").ok().filter(|m| !m.is_empty()))
        .unwrap_or_else(|| OFFLINE_MODEL.to_string());
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;

    let backend = || -> anyhow::Result<Box<dyn Backend>> {
        Ok(match args.llm.as_str() {
            "live" => {
                let mut cfg = ClientConfig::from_env();
                if let Some(url) = &args.base_url {
                    cfg.base_url = url.clone();
                }
                cfg.timeout = std::time::Duration::from_secs(args.timeout_s);
                Box::new(ChatClient::new(cfg)?)
            }
            "authored" => Box::new(AuthoredBackend::new(
                &prompts.dir().join("cassettes/authored"),
                task,
            )),
            other => bail!("unknown --llm {other:?}: use live or authored"),
        })
    };
    let (mut llm, provenance) = match mode {
        Mode::Replay => {
            let dir = args
                .cassettes
                .clone()
                .unwrap_or_else(|| prompts.dir().join("cassettes"));
            let mut store = CassetteStore::new();
            let files = store.load_dir(&dir)?;
            (
                Llm::replay(store),
                format!(
                    "Answers replayed from {files} cassette file(s) in {}. The shipped cassettes were \
                     written by hand for the offline mode; they are not recordings of a hosted model.",
                    dir.display()
                ),
            )
        }
        Mode::Off => (
            Llm::live(backend()?),
            "Answers asked live, not recorded.".into(),
        ),
        Mode::Record => {
            let path = args.record.clone().unwrap_or_else(|| {
                if args.llm == "authored" {
                    prompts
                        .dir()
                        .join(format!("cassettes/{}.json", task_tag(task)))
                } else {
                    args.out.join("recorded.json")
                }
            });
            let note = if args.llm == "authored" {
                "Written by hand for the offline mode to cover good candidates and the defects the \
                 paper names (the O picked at its centre; a place map that ignores the held letter's \
                 shape). These are NOT recordings of a hosted model."
            } else {
                "Recorded from a live OpenAI-compatible server."
            };
            let provenance = format!("Answers asked and recorded to {}. {note}", path.display());
            (Llm::record(backend()?, path, note)?, provenance)
        }
    };

    let builder = Builder::new(BuildConfig::for_repo(&repo))?;
    eprintln!(
        "generating {} {} candidate(s) with {} (model {model})",
        args.candidates,
        task_tag(task),
        llm.describe()
    );
    let mut candidates = Vec::new();
    {
        let mut generator = Generator {
            llm: &mut llm,
            prompts: &prompts,
            builder: &builder,
            model: model.clone(),
            repair_rounds: args.repair_rounds,
        };
        for seed in 0..args.candidates {
            let c = generator.candidate(task, seed)?;
            eprintln!("  candidate {seed}: {}", c.outcome.word());
            candidates.push(c);
        }
    }

    // Evaluation: every built candidate on the same episodes.
    let mut registry = Registry::with_builtins();
    explorllm::builtins::register(&mut registry);
    let sim = PluginSpec::parse(&args.sim).map_err(anyhow::Error::msg)?;
    let detector = PluginSpec::parse(&args.detector).map_err(anyhow::Error::msg)?;
    let task_cfg = TaskConfig {
        task,
        init: InitMode::NoOverlap,
        colors: Split::Seen,
        letters: Split::Seen,
        max_steps: args.max_steps.unwrap_or(match task {
            TaskKind::ShortHorizon => 5,
            TaskKind::LongHorizon => 10,
        }),
    };
    let sim_box = registry.sim(&sim, "")?;
    let perception = registry.perception(
        &PluginSpec::parse(&args.perception).map_err(anyhow::Error::msg)?,
        "",
    )?;
    let det_box = registry.detector(&detector, &args.detector_settings)?;
    let mut env = explorllm::env::Env::new(sim_box, det_box, None, perception, task_cfg.clone());
    let spec = EvalSpec {
        task: task_cfg,
        episodes: args.episodes,
        seed: args.eval_seed,
        steps_per_command: 4,
        stochastic: false,
        sample_after_miss: false,
    };
    let host = PluginHost::new(SandboxLimits::default())?;
    let mut rows = Vec::new();
    for c in candidates {
        let mut row = Row {
            candidate: c,
            score: None,
            eval_error: None,
            component: None,
        };
        if let Some(wasm) = row.candidate.outcome.wasm().map(PathBuf::from) {
            let dest = args
                .out
                .join(format!("candidate-{}.wasm", row.candidate.seed));
            std::fs::copy(&wasm, &dest)
                .with_context(|| format!("cannot copy {} to {}", wasm.display(), dest.display()))?;
            row.component = Some(dest.display().to_string());
            match evaluate_one(&host, &dest, &mut env, &spec, &args.detector) {
                Ok(s) => row.score = Some(s),
                Err(e) => row.eval_error = Some(format!("{e:#}")),
            }
            eprintln!(
                "  candidate {} evaluated: {}",
                row.candidate.seed,
                row.score
                    .as_ref()
                    .map(|s| format!("success {:.2}", s.success_rate))
                    .unwrap_or_else(|| row.eval_error.clone().unwrap_or_default())
            );
        }
        let src_dir = args.out.join(format!("candidate-{}", row.candidate.seed));
        std::fs::create_dir_all(&src_dir)?;
        for p in &row.candidate.programs {
            let file = match p.program {
                explorllm_llm::prompts::Program::HighLevel => "high_level.rs",
                explorllm_llm::prompts::Program::Pick => "pick.rs",
                explorllm_llm::prompts::Program::Place => "place.rs",
            };
            std::fs::write(src_dir.join(file), &p.source)?;
        }
        rows.push(row);
    }

    let best = choose(&rows);
    let mut selection = Selection {
        task: task_tag(task).to_string(),
        model,
        llm: llm.describe(),
        provenance,
        episodes: args.episodes,
        eval_seed: args.eval_seed,
        detector: args.detector.clone(),
        selected: best.map(|i| rows[i].candidate.seed),
        selected_component: None,
        rows,
    };
    if let Some(i) = best
        && let Some(src) = &selection.rows[i].component
    {
        let dest = args.out.join("selected.wasm");
        std::fs::copy(src, &dest)?;
        selection.selected_component = Some(dest.display().to_string());
    }
    std::fs::write(
        args.out.join("selection.json"),
        serde_json::to_string_pretty(&selection)? + "\n",
    )?;
    std::fs::write(args.out.join("selection.md"), selection.markdown())?;
    print!("{}", selection.table());
    println!(
        "wrote {}, {} and the components to {}",
        args.out.join("selection.json").display(),
        args.out.join("selection.md").display(),
        args.out.display()
    );
    Ok(if selection.selected.is_some() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn evaluate_one(
    host: &PluginHost,
    wasm: &Path,
    env: &mut explorllm::env::Env,
    spec: &EvalSpec,
    detector: &str,
) -> anyhow::Result<Score> {
    let mut policy = host.open(wasm)?.into_policy()?;
    let report = evaluate(
        Method::Cap,
        env,
        Actors {
            learner: None,
            policy: Some(&mut policy),
            planner: None,
        },
        spec,
        "CaP",
        detector,
    )?;
    Ok(Score {
        episodes: report.episodes,
        success_rate: report.success_rate,
        low_level_error_rate: report.low_level_error_rate,
        high_level_error_rate: report.high_level_error_rate,
        sandbox_faults: report.policy_faults,
        map_repairs: report.map_repairs,
        mean_steps: report.mean_steps,
        wall_s: report.wall_s,
    })
}
