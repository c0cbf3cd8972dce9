//! The training loop: rollouts with Algorithm 1, learner updates, logs
//! (CSV + TensorBoard), periodic evaluation, checkpoints and exact resume.
//!
//! A run folder holds `config.toml` (the resolved config), `episodes.csv`
//! (one row per finished episode: its last step, index from 1, return,
//! length, success, exploration steps, low- and high-level error steps and
//! its start, `no` or `ao`, and the letters its opening placed, 0 without
//! one; see `[task] opening_fraction`), `metrics.csv` (`step,name,value` every
//! `train.log_every` steps), `eval.csv` (periodic evaluations), `tb/`
//! (TensorBoard event files), `checkpoints/` and, once finished,
//! `final.json` (the final evaluations), with the built-in SAC `agent/`
//! (an evaluation-only export of the final checkpoint, see
//! [`crate::export`]: a few megabytes to keep once `checkpoints/` and its
//! replay buffers are deleted) and `done.json`.
//!
//! Checkpoints are taken at the first episode boundary after every
//! `train.checkpoint_every` steps. The simulator is reset from a seed
//! derived from (run seed, episode index), Algorithm 1's draws and the
//! random actions come from generators saved in the checkpoint, and the
//! learner saves its own state; so `--resume` after a kill continues the
//! very same run from the checkpoint, and the logs are cut back to it so no
//! completed step is lost or counted twice.
//!
//! A new run can also start from another run's checkpoint: from its
//! warm-up with another ε (`fork_from`, the same run as one trained from
//! step 0), or from any checkpoint with other learner settings
//! (`branch_from`, an ablation that shares the source's steps up to there;
//! the learner says which settings may change). Both copy the source's logs
//! up to the checkpoint.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use explorllm_api::{Algorithm, Transition};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::checkpoint;
use crate::config::{ExperimentConfig, PluginSection};
use crate::env::{DetectorFactory, Env};
use crate::error::{Error, Result};
use crate::eval::{Actors, EvalReport, EvalSpec, Method, evaluate};
use crate::explore::{
    ActionSource, ExploreCounts, Schedule, exploration_action, random_action, with_uniform_residual,
};
use crate::logs::CsvLog;
use crate::plugins::PluginSpec;
use crate::plugins::Registry;
use crate::rng::{SavedRng, derive_seed, stream};
use crate::tfevents::EventWriter;

/// Version of [`LoopState`]'s layout.
pub const LOOP_STATE_VERSION: u32 = 1;
/// Seed of evaluation episodes (the same scenes for every run and method).
pub const EVAL_SEED: u64 = 0;

/// The loop's own state, saved in every checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopState {
    /// Layout version.
    pub version: u32,
    /// Environment steps taken.
    pub step: u64,
    /// Episodes finished.
    pub episode: u64,
    /// Learner updates run.
    pub updates: u64,
    /// Algorithm 1's counters.
    pub counts: ExploreCounts,
    /// Generator of Algorithm 1's draws `j`.
    pub mix_rng: SavedRng,
    /// Generator of random actions and affordance sampling.
    pub action_rng: SavedRng,
    /// Returns of the most recent episodes (the moving window).
    pub recent_returns: Vec<f64>,
    /// Successes of the most recent episodes.
    pub recent_success: Vec<bool>,
    /// Step of the next periodic evaluation.
    pub next_eval: u64,
    /// Step of the next checkpoint.
    pub next_checkpoint: u64,
    /// Step of the next log row.
    pub next_log: u64,
    /// Learner metric sums since the last log row: name → (sum, count).
    pub metric_sums: BTreeMap<String, (f64, u64)>,
    /// Steps since the last log row, and how many were exploration steps.
    pub window_steps: (u64, u64),
    /// Steps since the last log row whose next observation was the
    /// observation bit for bit (nothing the agent sees changed: a missed
    /// pick, a place with nothing in hand). Absent in checkpoints written
    /// before it was counted.
    #[serde(default)]
    pub window_unchanged: u64,
    /// Wall time spent in earlier sessions of this run, seconds.
    pub wall_s: f64,
    /// Success rate of the latest periodic evaluation.
    pub last_eval_success: Option<f64>,
}

/// What the progress display is told after every episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// Steps taken.
    pub step: u64,
    /// Steps in total.
    pub total: u64,
    /// Episodes finished.
    pub episode: u64,
    /// Steps per second in this session.
    pub steps_per_s: f64,
    /// Mean return over the window.
    pub recent_return: f64,
    /// Success rate over the window.
    pub recent_success: f64,
    /// Fraction of all steps so far that came from the exploration policy.
    pub explore_fraction: f64,
    /// The latest periodic evaluation's success rate.
    pub last_eval_success: Option<f64>,
}

/// Receives progress; the CLI draws a bar, tests and sweeps stay quiet.
pub trait TrainObserver {
    /// The run starts (or resumes) at `step` of `total`.
    fn start(&mut self, _step: u64, _total: u64) {}
    /// After every episode.
    fn progress(&mut self, _p: &Progress) {}
    /// A line worth showing (resume, evaluation results).
    fn message(&mut self, _m: &str) {}
    /// The run ended.
    fn finish(&mut self) {}
}

/// An observer that shows nothing.
pub struct Quiet;
impl TrainObserver for Quiet {}

/// Options of one `train` call.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrainOptions {
    /// Continue from the latest checkpoint in the folder, if there is one.
    pub resume: bool,
    /// Stop abruptly once this many steps are taken, writing nothing more
    /// (simulates a kill; used by tests).
    pub stop_at: Option<u64>,
    /// Also keep the state at the end of the warm-up as
    /// `checkpoints/warmup` (see [`checkpoint::WARMUP`]; it appears once
    /// the run has passed W), for runs that start from it with another ε
    /// (`fork_from`).
    pub keep_warmup: bool,
    /// Start a new run from this checkpoint instead of step 0: the warm-up
    /// of a run that differs from this one in ε (and name) alone, taken at
    /// or before step W. Until step W, ε changes nothing (Algorithm 1 draws
    /// `j` at every step but only uses it after W), so the run continues
    /// exactly as if it had been trained from the start with its own ε. The
    /// logs up to the checkpoint are copied from the checkpoint's run
    /// folder. Ignored when the run already has checkpoints of its own
    /// (they are resumed).
    pub fork_from: Option<PathBuf>,
    /// Start a new run from this checkpoint of another run, with other
    /// learner settings: the config may differ from the checkpoint's in
    /// `name`, `train.epsilon`, `train.total_steps` (above the checkpoint's
    /// step) and `[algorithm.settings]`, where the learner decides which of
    /// its settings may change ([`explorllm_api::Algorithm::branch_state`];
    /// the built-in SAC: `explorllm_rl::checkpoint::BRANCH_SETTINGS`).
    /// Everything else must be the checkpoint's. The run continues from the
    /// checkpoint's state (networks, optimiser, buffer, generators, counters)
    /// under the new settings: an ablation that shares its prefix with the
    /// run it branches from instead of retraining it. The logs up to the
    /// checkpoint are copied from the checkpoint's run folder, and
    /// [`BRANCH_FILE`] names the checkpoint and the settings changed.
    /// With unchanged settings the branch is the source run step for step.
    /// Ignored when the run already has checkpoints of its own (they are
    /// resumed); excludes `fork_from`.
    pub branch_from: Option<PathBuf>,
    /// With `keep_warmup`: end the call once `checkpoints/warmup` is
    /// written (at the first episode boundary past W), or at once when it
    /// already is, reporting the run as interrupted. For a folder whose only
    /// job is to give its warm-up to other runs (Slurm sweeps).
    pub stop_after_warmup: bool,
    /// Periodic checkpoints to keep (0 = all; `None` = [`checkpoint::KEEP`]).
    /// Each holds the replay buffer (about 0.9 GB at the paper's 45 000
    /// transitions); kept ones can be evaluated later (`explorllm eval
    /// RUN/checkpoints/step-N`) for a convergence curve finer than the
    /// periodic evaluations. Not part of the run: a resumed run may change it.
    pub keep_checkpoints: Option<usize>,
    /// Steps between periodic checkpoints in this call, in place of the
    /// config's `train.checkpoint_every` (`None` keeps the config's). Not
    /// part of the run: writing a checkpoint changes nothing in the run's
    /// trajectory, so a resumed run may checkpoint more often from where it
    /// stands (e.g. every 1 000 steps over the last 5 000, for `explorllm
    /// average` or a finer convergence curve). On resume the next
    /// checkpoint is the first multiple of the period past the current step.
    pub checkpoint_every: Option<u64>,
}

/// The result of a training call.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainSummary {
    /// The run folder.
    pub out_dir: PathBuf,
    /// Steps taken.
    pub steps: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Learner updates.
    pub updates: u64,
    /// Wall time over all sessions, seconds.
    pub wall_s: f64,
    /// Algorithm 1's counters.
    pub counts: ExploreCounts,
    /// The final evaluations (empty when interrupted).
    pub final_eval: Vec<EvalReport>,
    /// True when `stop_at` ended the call early.
    pub interrupted: bool,
    /// The evaluation-only export of the final agent (`RUN/agent`, built-in
    /// SAC only; absent in runs finished before it was written).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent: Option<PathBuf>,
}

impl TrainSummary {
    /// A call that ended before the run did, at `state`, after `session_s`
    /// seconds of this session.
    fn interrupted(out: &Path, state: &LoopState, session_s: f64) -> Self {
        TrainSummary {
            out_dir: out.to_path_buf(),
            steps: state.step,
            episodes: state.episode,
            updates: state.updates,
            wall_s: state.wall_s + session_s,
            counts: state.counts,
            final_eval: vec![],
            interrupted: true,
            agent: None,
        }
    }
}

/// Builds an environment for `task` with the detector of `detector`.
pub fn build_env(
    config: &ExperimentConfig,
    registry: &Registry,
    task: explorllm_api::TaskConfig,
    detector: &PluginSection,
) -> Result<Env> {
    let sim = registry.sim(&config.sim.plugin, &config.sim.settings_text(&[]))?;
    let perception = registry.perception(
        &config.perception.plugin,
        &config.perception.settings_text(&[]),
    )?;
    let first = registry.detector(&detector.plugin, &detector.settings_text(&[]))?;
    let factory: Option<DetectorFactory> = detector.episode_seed_key.clone().map(|key| {
        let reg = registry.clone();
        let section = detector.clone();
        let f: DetectorFactory = std::sync::Arc::new(move |seed: u64| {
            let text =
                section.settings_text(&[(key.as_str(), toml::Value::Integer((seed >> 1) as i64))]);
            Ok(reg.detector(&section.plugin, &text)?)
        });
        f
    });
    Ok(Env::new(sim, first, factory, perception, task))
}

/// Creates the learner from [`learner_settings`].
pub fn build_learner(config: &ExperimentConfig, registry: &Registry) -> Result<Box<dyn Algorithm>> {
    let a = &config.algorithm;
    Ok(registry.algorithm(&a.plugin, &learner_settings(config))?)
}

/// The settings text the learner is configured with: `[algorithm.settings]`,
/// plus `seed` (the run's) unless they give one. The built-in SAC also gets
/// `[train] learning_starts` as its own `learning_starts` unless its settings
/// give one (validation refuses one that differs): its schedule gates
/// updates by that key too, so without it a `[train] learning_starts` below
/// SAC's default of 100 would leave the first steps without updates and
/// without saying why. Every command that rebuilds a run's learner uses this,
/// so that the rebuilt configuration matches its checkpoints.
pub fn learner_settings(config: &ExperimentConfig) -> String {
    learner_settings_over(config, &[])
}

/// [`learner_settings`] with `overrides` set on top (`grasp-fit` sizes the
/// buffer for its labelled picks this way).
pub fn learner_settings_over(
    config: &ExperimentConfig,
    overrides: &[(&str, toml::Value)],
) -> String {
    let a = &config.algorithm;
    let mut extra: Vec<(&str, toml::Value)> = Vec::new();
    if !a.settings.contains_key("seed") {
        extra.push((
            "seed",
            toml::Value::Integer((config.train.seed & (i64::MAX as u64)) as i64),
        ));
    }
    if a.plugin == PluginSpec::Builtin("sac".into()) && !a.settings.contains_key("learning_starts")
    {
        extra.push((
            "learning_starts",
            toml::Value::Integer((config.train.learning_starts & (i64::MAX as u64)) as i64),
        ));
    }
    extra.extend(overrides.iter().cloned());
    a.settings_text(&extra)
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The evaluation task for `init` (seen splits, the evaluation step cap).
pub fn eval_task(
    config: &ExperimentConfig,
    task: crate::config::TaskName,
    init: crate::config::InitName,
) -> explorllm_api::TaskConfig {
    explorllm_api::TaskConfig {
        task: task.kind(),
        init: init.mode(),
        colors: explorllm_api::Split::Seen,
        letters: explorllm_api::Split::Seen,
        max_steps: config.task.eval_steps(task),
    }
}

/// A short method name for reports: `ExploRLLM (20%)`.
pub fn method_name(epsilon: f64) -> String {
    format!("ExploRLLM ({}%)", (epsilon * 100.0).round())
}

/// The learner's mode on the training task from `init`, over `episodes`
/// of the fixed evaluation scenes ([`EVAL_SEED`]): the periodic and the
/// final evaluation of a run.
fn evaluate_mode(
    config: &ExperimentConfig,
    env: &mut Env,
    learner: &mut (dyn Algorithm + 'static),
    init: crate::config::InitName,
    episodes: u32,
    detector: &str,
) -> Result<EvalReport> {
    let spec = EvalSpec {
        task: eval_task(config, config.task.task, init),
        episodes,
        seed: EVAL_SEED,
        steps_per_command: config.planner.steps_per_command,
        stochastic: false,
        sample_after_miss: false,
    };
    evaluate(
        Method::Agent,
        env,
        Actors {
            learner: Some(learner),
            policy: None,
            planner: None,
        },
        &spec,
        &method_name(config.train.epsilon),
        detector,
    )
}

/// Trains as `config` says into `out`. See the module docs.
pub fn train(
    config: &ExperimentConfig,
    registry: &Registry,
    out: &Path,
    opts: &TrainOptions,
    obs: &mut dyn TrainObserver,
) -> Result<TrainSummary> {
    let session = Instant::now();
    std::fs::create_dir_all(out).map_err(|e| Error::io("cannot create", out, e))?;
    let config_toml = config.to_toml();
    let ckpt_root = out.join("checkpoints");
    let done_path = out.join("done.json");
    if done_path.exists() {
        if !opts.resume {
            return Err(Error::Usage(format!(
                "{} already holds a finished run; pass --resume to skip it or choose another --out",
                out.display()
            )));
        }
        let text = std::fs::read_to_string(&done_path)
            .map_err(|e| Error::io("cannot read", &done_path, e))?;
        obs.message("this run is already finished");
        return serde_json::from_str(&text).map_err(|e| Error::Checkpoint {
            path: done_path.clone(),
            message: format!("done.json is corrupt ({e}); delete it to finish the run again"),
        });
    }
    let previous = checkpoint::latest(&ckpt_root);
    if previous.is_some() && !opts.resume {
        return Err(Error::Usage(format!(
            "{} already holds a run with checkpoints; pass --resume to continue it or choose another --out",
            out.display()
        )));
    }
    if opts.stop_after_warmup {
        if !opts.keep_warmup {
            return Err(Error::Usage(
                "stopping after the warm-up needs keeping it too (--keep-warmup)".into(),
            ));
        }
        let w = config.train.warmup_steps;
        if w == 0 || w >= config.train.total_steps {
            return Err(Error::Usage(format!(
                "{} has no warm-up to keep (train.warmup_steps must be above 0 and below total_steps)",
                out.display()
            )));
        }
        let kept = ckpt_root.join(checkpoint::WARMUP);
        if kept.join(checkpoint::LOOP_FILE).exists() {
            obs.message(&format!(
                "the warm-up is already kept in {}",
                kept.display()
            ));
            let c: checkpoint::Loaded<LoopState> = checkpoint::load(&kept)?;
            return Ok(TrainSummary::interrupted(out, &c.loop_state, 0.0));
        }
    }
    let mut learner = build_learner(config, registry)?;
    let (start, branch) = match (&previous, &opts.fork_from, &opts.branch_from) {
        (_, Some(_), Some(_)) => {
            return Err(Error::Usage(
                "--fork-from and --branch-from exclude each other: fork from a warm-up to change ε \
                 alone, branch from any checkpoint to change learner settings"
                    .into(),
            ));
        }
        (None, Some(from), None) => (Some(load_fork(config, from, out)?), false),
        (None, None, Some(from)) => (Some(load_branch(config, from)?), true),
        _ => (None, false),
    };
    let every = opts
        .checkpoint_every
        .unwrap_or(config.train.checkpoint_every);
    if every == 0 {
        return Err(Error::Usage("--checkpoint-every must be at least 1".into()));
    }
    let mut state = match (&previous, opts.resume) {
        (Some(dir), true) => {
            let c: checkpoint::Loaded<LoopState> = checkpoint::load(dir)?;
            // Compared as this build reads it: a checkpoint written by a
            // build that lacked a key added since (with its default) still
            // resumes; a value that differs does not.
            let theirs =
                ExperimentConfig::parse(&c.config_toml, &dir.join(checkpoint::CONFIG_FILE))
                    .map(|t| t.to_toml())
                    .unwrap_or_else(|_| c.config_toml.clone());
            if theirs != config_toml {
                return Err(Error::Checkpoint {
                    path: dir.clone(),
                    message: "was written with another config; resume with the run's own config.toml (in the --out folder)".into(),
                });
            }
            if c.loop_state.version != LOOP_STATE_VERSION {
                return Err(Error::Checkpoint {
                    path: dir.clone(),
                    message: format!(
                        "has loop-state version {}, this build reads {LOOP_STATE_VERSION}",
                        c.loop_state.version
                    ),
                });
            }
            learner.load_state(&c.learner).map_err(|e| {
                Error::plugin(format!("learner.load_state from {}", dir.display()), e)
            })?;
            obs.message(&format!(
                "resuming from {} at step {}",
                dir.display(),
                c.loop_state.step
            ));
            c.loop_state
        }
        _ if start.is_some() && branch => {
            let c = start.as_ref().expect("matched above");
            let changed = learner.branch_state(&c.learner).map_err(|e| {
                Error::plugin(format!("learner.branch_state from {}", c.dir.display()), e)
            })?;
            write_branch_note(c, &changed, out)?;
            obs.message(&format!(
                "branching from {} at step {} (learner settings changed: {})",
                c.dir.display(),
                c.loop_state.step,
                if changed.is_empty() {
                    "none named".to_string()
                } else {
                    changed.join(", ")
                }
            ));
            c.loop_state.clone()
        }
        _ if start.is_some() => {
            let c = start.as_ref().expect("matched above");
            learner.load_state(&c.learner).map_err(|e| {
                Error::plugin(format!("learner.load_state from {}", c.dir.display()), e)
            })?;
            obs.message(&format!(
                "starting from the warm-up in {} at step {}",
                c.dir.display(),
                c.loop_state.step
            ));
            c.loop_state.clone()
        }
        _ => LoopState {
            version: LOOP_STATE_VERSION,
            step: 0,
            episode: 0,
            updates: 0,
            counts: ExploreCounts::default(),
            mix_rng: SavedRng::save(&stream(config.train.seed, "algorithm-1")),
            action_rng: SavedRng::save(&stream(config.train.seed, "actions")),
            recent_returns: vec![],
            recent_success: vec![],
            next_eval: if config.eval.every > 0 {
                config.eval.every
            } else {
                u64::MAX
            },
            next_checkpoint: every,
            next_log: config.train.log_every,
            metric_sums: BTreeMap::new(),
            window_steps: (0, 0),
            window_unchanged: 0,
            wall_s: 0.0,
            last_eval_success: None,
        },
    };
    if let Some(e) = opts.checkpoint_every {
        state.next_checkpoint = (state.step / e + 1) * e;
    }
    checkpoint::write_atomic(&out.join("config.toml"), config_toml.as_bytes())?;
    let keep = previous
        .as_ref()
        .filter(|_| opts.resume)
        .map(|_| state.step);
    let keep = match &start {
        Some(c) => Some(copy_fork_logs(c, out)?),
        None => {
            if previous.is_none() {
                // A fresh start: a note from an earlier, abandoned fork or
                // branch is stale.
                for note in [out.join(FORK_FILE), out.join(BRANCH_FILE)] {
                    if note.exists() {
                        std::fs::remove_file(&note)
                            .map_err(|e| Error::io("cannot remove", &note, e))?;
                    }
                }
            }
            keep
        }
    };
    let mut episodes_csv = CsvLog::open(
        &out.join("episodes.csv"),
        &[
            "step",
            "episode",
            "return",
            "length",
            "success",
            "explore_steps",
            "low_level_errors",
            "high_level_errors",
            "init",
            "opening_places",
        ],
        keep.or(Some(0)),
    )?;
    let mut metrics_csv = CsvLog::open(
        &out.join("metrics.csv"),
        &["step", "name", "value"],
        keep.or(Some(0)),
    )?;
    let mut eval_csv = CsvLog::open(
        &out.join("eval.csv"),
        &[
            "step",
            "init",
            "episodes",
            "success_rate",
            "low_level_error_rate",
            "mean_return",
        ],
        keep.or(Some(0)),
    )?;
    let tb_dir = out.join("tb");
    let mut tb =
        EventWriter::create(&tb_dir).map_err(|e| Error::io("cannot create", &tb_dir, e))?;
    // A resumed session restarts at the step after its checkpoint.
    tb.session_start(keep.map_or(0, |s| s + 1))
        .map_err(|e| Error::io("cannot write", tb.path(), e))?;

    let mut mix_rng = state.mix_rng.restore().map_err(|m| Error::Checkpoint {
        path: out.into(),
        message: m,
    })?;
    let mut action_rng = state.action_rng.restore().map_err(|m| Error::Checkpoint {
        path: out.into(),
        message: m,
    })?;
    let schedule = Schedule {
        epsilon: config.train.epsilon,
        warmup_steps: config.train.warmup_steps,
        learning_starts: config.train.learning_starts,
    };
    let mut env = build_env(config, registry, config.task.train_task(), &config.detector)?;
    let mut policy = if config.train.epsilon > 0.0 || config.task.opening_fraction.is_some() {
        Some(registry.policy(&config.policy.plugin, &config.policy.settings_text(&[]))?)
    } else {
        None
    };
    // Periodic and final evaluations see `[eval.sim_settings]` over the
    // simulator's settings; training does not.
    let eval_config = config.for_evaluation();
    let eval_detector = config
        .eval
        .detector
        .clone()
        .unwrap_or_else(|| config.detector.clone());
    let mut eval_env: Option<Env> = None;
    let total = config.train.total_steps;
    let session_start_step = state.step;
    let keep = opts.keep_checkpoints.unwrap_or(checkpoint::KEEP);
    obs.start(state.step, total);
    let window = config.train.window;
    if opts.keep_warmup && in_warmup_window(config, state.step) && state.step > 0 {
        // Resumed from a checkpoint at a boundary inside the window: it may
        // be the last one there, so it is the warm-up's end so far.
        save_checkpoint(
            &ckpt_root,
            checkpoint::WARMUP_PENDING,
            learner.as_mut(),
            &mut state,
            &mix_rng,
            &action_rng,
            &config_toml,
            0.0,
            keep,
        )?;
    }

    while state.step < total {
        let ep_seed = derive_seed(config.train.seed, "train-episode", state.episode);
        let init = config.task.train_init(config.train.seed, state.episode);
        if config.task.ao_fraction.is_some() {
            let mut task = env.task().clone();
            task.init = init.mode();
            env.set_task(task);
        }
        env.reset(ep_seed)?;
        let opening = config.task.train_opening(config.train.seed, state.episode);
        // Letters the opening left in their bowls when the agent takes over.
        let mut opened = 0u32;
        if opening > 0 {
            let p = policy
                .as_deref_mut()
                .expect("a policy exists when opening_fraction is set");
            let seed = derive_seed(config.train.seed, "train-opening-actions", state.episode);
            let o = crate::opening::play_opening(
                &mut env,
                p,
                opening,
                seed,
                &mut state.counts.openings,
            )?;
            if o.ended {
                // Nothing is left for the agent: the episode starts afresh.
                env.reset(ep_seed)?;
            } else {
                opened = o.places;
            }
        }
        let (mut ret, mut len, mut explored, mut lle, mut hle, mut success) =
            (0.0f64, 0u32, 0u32, 0u32, 0u32, false);
        loop {
            let source = schedule.draw(state.step, &mut mix_rng);
            let observation = env.perceived().agent.clone();
            let mut action = None;
            let mut used = source;
            if source == ActionSource::Explorer {
                let p = policy
                    .as_deref_mut()
                    .expect("a policy exists when epsilon > 0");
                let ps = env.policy_state();
                match exploration_action(
                    p,
                    env.perception(),
                    env.perceived(),
                    &ps,
                    &mut action_rng,
                    &mut state.counts.repairs,
                ) {
                    Ok((_, a)) => action = Some(a),
                    Err(_) => {
                        state.counts.policy_faults += 1;
                        used = ActionSource::Learner;
                    }
                }
            }
            let action = match (action, used) {
                (Some(a), _) => a,
                (None, ActionSource::Random) => random_action(&mut action_rng),
                (None, _) => learner
                    .act(&observation, false)
                    .map_err(|e| Error::plugin(format!("learner.act at step {}", state.step), e))?,
            };
            let action = match config.train.uniform_residual {
                Some(q) if used != ActionSource::Random => {
                    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(
                        config.train.seed,
                        "uniform-residual",
                        state.step,
                    ));
                    let (a, replaced) = with_uniform_residual(
                        env.perception(),
                        env.perceived(),
                        action,
                        q,
                        &mut rng,
                    );
                    state.counts.uniform_residuals += u64::from(replaced);
                    a
                }
                _ => action,
            };
            match used {
                ActionSource::Random => state.counts.random += 1,
                ActionSource::Learner => state.counts.learner += 1,
                ActionSource::Explorer => {
                    state.counts.explorer += 1;
                    explored += 1;
                }
            }
            let s = env.step(&action)?;
            let r = &s.result;
            let next_observation = env.perceived().agent.clone();
            state.window_unchanged += u64::from(next_observation == observation);
            learner
                .observe(&Transition {
                    observation,
                    action,
                    reward: r.reward,
                    next_observation,
                    terminated: r.terminated,
                    truncated: r.truncated,
                })
                .map_err(|e| Error::plugin(format!("learner.observe at step {}", state.step), e))?;
            state.step += 1;
            state.window_steps.0 += 1;
            state.window_steps.1 += u64::from(used == ActionSource::Explorer);
            ret += f64::from(r.reward);
            len += 1;
            success |= r.info.success;
            match r.info.error {
                explorllm_api::StepError::LowLevel => lle += 1,
                explorllm_api::StepError::HighLevel => hle += 1,
                explorllm_api::StepError::None => {}
            }
            if state.step >= config.train.learning_starts {
                for _ in 0..config.train.gradient_steps {
                    let metrics = learner.update().map_err(|e| {
                        Error::plugin(format!("learner.update at step {}", state.step), e)
                    })?;
                    if !metrics.is_empty() {
                        state.updates += 1;
                    }
                    for m in metrics {
                        let e = state.metric_sums.entry(m.name).or_insert((0.0, 0));
                        e.0 += m.value;
                        e.1 += 1;
                    }
                }
            }
            if state.step >= state.next_log {
                state.next_log += config.train.log_every;
                let elapsed = session.elapsed().as_secs_f64().max(1e-9);
                let mut rows: Vec<(String, f64)> = vec![
                    ("train/recent_return".into(), mean(&state.recent_returns)),
                    (
                        "train/recent_success".into(),
                        mean(
                            &state
                                .recent_success
                                .iter()
                                .map(|&b| f64::from(u8::from(b)))
                                .collect::<Vec<_>>(),
                        ),
                    ),
                    (
                        "train/explore_fraction".into(),
                        state.window_steps.1 as f64 / state.window_steps.0.max(1) as f64,
                    ),
                    (
                        "train/unchanged_fraction".into(),
                        state.window_unchanged as f64 / state.window_steps.0.max(1) as f64,
                    ),
                    ("train/episodes".into(), state.episode as f64),
                    (
                        "train/policy_faults".into(),
                        state.counts.policy_faults as f64,
                    ),
                    (
                        "train/map_repairs".into(),
                        state.counts.repairs.repaired() as f64,
                    ),
                    ("train/updates".into(), state.updates as f64),
                ];
                if config.train.uniform_residual.is_some() {
                    rows.push((
                        "train/uniform_residuals".into(),
                        state.counts.uniform_residuals as f64,
                    ));
                }
                if config.task.opening_fraction.is_some() {
                    let o = state.counts.openings;
                    rows.extend([
                        ("train/opening_episodes".into(), o.episodes as f64),
                        ("train/opening_steps".into(), o.steps as f64),
                        ("train/opening_places".into(), o.places as f64),
                        ("train/opening_short".into(), o.short as f64),
                    ]);
                }
                rows.push((
                    "time/steps_per_s".into(),
                    (state.step - session_start_step) as f64 / elapsed,
                ));
                for (k, (sum, n)) in std::mem::take(&mut state.metric_sums) {
                    rows.push((format!("learner/{k}"), sum / n.max(1) as f64));
                }
                state.window_steps = (0, 0);
                state.window_unchanged = 0;
                for (k, v) in &rows {
                    metrics_csv.row(&[state.step.to_string(), k.clone(), format!("{v}")])?;
                }
                let scalars: Vec<(&str, f32)> =
                    rows.iter().map(|(k, v)| (k.as_str(), *v as f32)).collect();
                tb.scalars(state.step, &scalars)
                    .map_err(|e| Error::io("cannot write", tb.path(), e))?;
                tb.flush()
                    .map_err(|e| Error::io("cannot write", tb.path(), e))?;
                metrics_csv.flush()?;
                // Episodes too, so that a running job can be watched.
                episodes_csv.flush()?;
            }
            if opts.stop_at.is_some_and(|s| state.step >= s) {
                episodes_csv.flush()?;
                eval_csv.flush()?;
                return Ok(TrainSummary::interrupted(
                    out,
                    &state,
                    session.elapsed().as_secs_f64(),
                ));
            }
            if r.terminated || r.truncated || state.step >= total {
                break;
            }
        }
        // The episode is over (or the budget is spent mid-episode).
        state.episode += 1;
        push_window(&mut state.recent_returns, ret, window);
        push_window(&mut state.recent_success, success, window);
        episodes_csv.row(&[
            state.step.to_string(),
            state.episode.to_string(),
            format!("{ret}"),
            len.to_string(),
            u8::from(success).to_string(),
            explored.to_string(),
            lle.to_string(),
            hle.to_string(),
            init.as_str().to_string(),
            opened.to_string(),
        ])?;
        tb.scalars(
            state.step,
            &[
                ("episode/return", ret as f32),
                ("episode/success", f32::from(u8::from(success))),
            ],
        )
        .map_err(|e| Error::io("cannot write", tb.path(), e))?;
        if state.step >= state.next_eval {
            while state.next_eval <= state.step {
                state.next_eval += config.eval.every;
            }
            if eval_env.is_none() {
                eval_env = Some(build_env(
                    &eval_config,
                    registry,
                    config.task.train_task(),
                    &eval_detector,
                )?);
            }
            let rep = evaluate_mode(
                config,
                eval_env.as_mut().expect("built above"),
                learner.as_mut(),
                config.task.init,
                config.eval.periodic_episodes,
                &eval_detector.plugin.to_string(),
            )?;
            eval_csv.row(&[
                state.step.to_string(),
                rep.init.clone(),
                rep.episodes.to_string(),
                format!("{}", rep.success_rate),
                format!("{}", rep.low_level_error_rate),
                format!("{}", rep.mean_return),
            ])?;
            eval_csv.flush()?;
            tb.scalars(
                state.step,
                &[
                    ("eval/success_rate", rep.success_rate as f32),
                    ("eval/low_level_error_rate", rep.low_level_error_rate as f32),
                ],
            )
            .map_err(|e| Error::io("cannot write", tb.path(), e))?;
            state.last_eval_success = Some(rep.success_rate);
            obs.message(&format!(
                "step {}: evaluation success {:.2}, low-level errors {:.2} ({} episodes)",
                state.step, rep.success_rate, rep.low_level_error_rate, rep.episodes
            ));
        }
        let elapsed = session.elapsed().as_secs_f64().max(1e-9);
        obs.progress(&Progress {
            step: state.step,
            total,
            episode: state.episode,
            steps_per_s: (state.step - session_start_step) as f64 / elapsed,
            recent_return: mean(&state.recent_returns),
            recent_success: mean(
                &state
                    .recent_success
                    .iter()
                    .map(|&b| f64::from(u8::from(b)))
                    .collect::<Vec<_>>(),
            ),
            explore_fraction: state.counts.explorer as f64 / state.step.max(1) as f64,
            last_eval_success: state.last_eval_success,
        });
        if opts.keep_warmup && in_warmup_window(config, state.step) {
            // Runs forked from it copy the logs up to here.
            episodes_csv.flush()?;
            metrics_csv.flush()?;
            eval_csv.flush()?;
            tb.flush()
                .map_err(|e| Error::io("cannot write", tb.path(), e))?;
            save_checkpoint(
                &ckpt_root,
                checkpoint::WARMUP_PENDING,
                learner.as_mut(),
                &mut state,
                &mix_rng,
                &action_rng,
                &config_toml,
                session.elapsed().as_secs_f64(),
                keep,
            )?;
        } else if opts.keep_warmup
            && state.step > config.train.warmup_steps
            && ckpt_root.join(checkpoint::WARMUP_PENDING).exists()
        {
            // Past W: the pending one was the last boundary at or before it.
            // Before any later checkpoint, so a resume never skips this.
            checkpoint::promote(&ckpt_root, checkpoint::WARMUP_PENDING, checkpoint::WARMUP)?;
            if opts.stop_after_warmup {
                episodes_csv.flush()?;
                metrics_csv.flush()?;
                eval_csv.flush()?;
                obs.message(&format!(
                    "warm-up kept in {}; stopping as asked",
                    ckpt_root.join(checkpoint::WARMUP).display()
                ));
                return Ok(TrainSummary::interrupted(
                    out,
                    &state,
                    session.elapsed().as_secs_f64(),
                ));
            }
        }
        if state.step >= state.next_checkpoint && state.step < total {
            while state.next_checkpoint <= state.step {
                state.next_checkpoint += every;
            }
            episodes_csv.flush()?;
            metrics_csv.flush()?;
            save_checkpoint(
                &ckpt_root,
                &checkpoint::step_name(state.step),
                learner.as_mut(),
                &mut state,
                &mix_rng,
                &action_rng,
                &config_toml,
                session.elapsed().as_secs_f64(),
                keep,
            )?;
        }
    }
    episodes_csv.flush()?;
    metrics_csv.flush()?;
    save_checkpoint(
        &ckpt_root,
        "final",
        learner.as_mut(),
        &mut state,
        &mix_rng,
        &action_rng,
        &config_toml,
        session.elapsed().as_secs_f64(),
        keep,
    )?;

    // Final evaluation: the training task in every configured init, 50 episodes.
    let mut final_eval = Vec::new();
    let e = match eval_env.as_mut() {
        Some(e) => e,
        None => eval_env.insert(build_env(
            &eval_config,
            registry,
            config.task.train_task(),
            &eval_detector,
        )?),
    };
    for &init in &config.eval.inits {
        let mut rep = evaluate_mode(
            config,
            e,
            learner.as_mut(),
            init,
            config.eval.episodes,
            &eval_detector.plugin.to_string(),
        )?;
        rep.checkpoint = Some(ckpt_root.join("final").display().to_string());
        rep.train_step = Some(state.step);
        rep.epsilon = Some(config.train.epsilon);
        rep.train_seed = Some(config.train.seed);
        rep.sim_settings = config.eval.sim_settings.clone();
        obs.message(&format!(
            "final evaluation {}-{}: success {:.2}, low-level errors {:.2} over {} episodes",
            rep.task.to_uppercase(),
            rep.init.to_uppercase(),
            rep.success_rate,
            rep.low_level_error_rate,
            rep.episodes
        ));
        final_eval.push(rep);
    }
    let final_json = serde_json::to_vec_pretty(&final_eval).expect("reports serialise");
    checkpoint::write_atomic(&out.join("final.json"), &final_json)?;
    let agent = keep_agent(config, &ckpt_root.join("final"), out)?;
    if let Some(a) = &agent {
        obs.message(&format!(
            "final agent exported to {} (evaluation only; `checkpoints/` is needed only to \
             --resume or --extend-to this run)",
            a.display()
        ));
    }
    let summary = TrainSummary {
        out_dir: out.to_path_buf(),
        steps: state.step,
        episodes: state.episode,
        updates: state.updates,
        wall_s: state.wall_s,
        counts: state.counts,
        final_eval,
        interrupted: false,
        agent,
    };
    checkpoint::write_atomic(
        &done_path,
        &serde_json::to_vec_pretty(&summary).expect("summary serialises"),
    )?;
    obs.finish();
    Ok(summary)
}

/// Folder of a finished run that holds its final agent, evaluation only.
pub const AGENT_DIR: &str = "agent";

/// Exports the final checkpoint `final_dir` of the run in `out` to
/// `out/agent` ([`AGENT_DIR`]) when the learner is the built-in SAC (the
/// only one `export` knows); a folder left there by a finish that was cut
/// short is replaced. Runs before `done.json`, so a finished run has it.
fn keep_agent(config: &ExperimentConfig, final_dir: &Path, out: &Path) -> Result<Option<PathBuf>> {
    if crate::qmap::require_builtin_sac(config, "export").is_err() {
        return Ok(None);
    }
    let dir = out.join(AGENT_DIR);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(|e| Error::io("cannot remove", &dir, e))?;
    }
    crate::export::export(final_dir, &dir)?;
    Ok(Some(dir))
}

/// Whether an episode boundary at `step` may be the last one at or before
/// the warm-up's end W: it is at most W and within one episode's step cap
/// of it. Every such boundary overwrites `checkpoints/warmup-pending`, and
/// the first boundary past W renames it to `checkpoints/warmup`.
pub fn in_warmup_window(config: &ExperimentConfig, step: u64) -> bool {
    let w = config.train.warmup_steps;
    w > 0
        && w < config.train.total_steps
        && step <= w
        && step + u64::from(config.task.train_task().max_steps) > w
}

/// File in a forked run's folder naming the checkpoint it started from.
pub const FORK_FILE: &str = "fork.json";

/// Opens `from`, the checkpoint of another run that a new run is to start
/// from ([`TrainOptions::fork_from`], [`TrainOptions::branch_from`]): a
/// checkpoint folder of this build's loop-state version with its replay
/// buffer (not an export), and the config it was written with. `instead`
/// says what to pass in a refusal.
fn open_start(
    from: &Path,
    instead: &str,
) -> Result<(checkpoint::Loaded<LoopState>, ExperimentConfig)> {
    let refuse = |message: String| Error::Checkpoint {
        path: from.to_path_buf(),
        message,
    };
    if !from.join(checkpoint::LOOP_FILE).exists() {
        return Err(refuse(format!(
            "is not a checkpoint folder (no {}); pass {instead}",
            checkpoint::LOOP_FILE
        )));
    }
    if crate::export::is_export(from) {
        return Err(refuse(format!(
            "is an exported checkpoint ({}): it has no replay buffer or optimiser moments, so a run \
             cannot start from it; pass {instead}",
            crate::export::EXPORT_FILE
        )));
    }
    let c: checkpoint::Loaded<LoopState> = checkpoint::load(from)?;
    if c.loop_state.version != LOOP_STATE_VERSION {
        return Err(refuse(format!(
            "has loop-state version {}, this build reads {LOOP_STATE_VERSION}",
            c.loop_state.version
        )));
    }
    let theirs = ExperimentConfig::parse(&c.config_toml, &from.join(checkpoint::CONFIG_FILE))
        .map_err(|e| refuse(format!("holds a config this build cannot read: {e}")))?;
    Ok((c, theirs))
}

/// The first line in which two resolved configs differ, for a refusal.
fn first_difference(theirs: &str, ours: &str) -> String {
    theirs
        .lines()
        .zip(ours.lines())
        .find(|(x, y)| x != y)
        .map(|(x, y)| format!("`{x}` there, `{y}` here"))
        .unwrap_or_else(|| "the configs differ in length".into())
}

/// Refuses a start checkpoint taken at or beyond `config`'s budget.
fn check_budget(config: &ExperimentConfig, from: &Path, step: u64) -> Result<()> {
    if step >= config.train.total_steps {
        return Err(Error::Checkpoint {
            path: from.to_path_buf(),
            message: format!(
                "was taken at step {step}, at or beyond this run's total_steps {}",
                config.train.total_steps
            ),
        });
    }
    Ok(())
}

/// Loads `from` for [`TrainOptions::fork_from`] and checks that forking is
/// exact: same config but for ε and name, taken within the warm-up.
fn load_fork(
    config: &ExperimentConfig,
    from: &Path,
    out: &Path,
) -> Result<checkpoint::Loaded<LoopState>> {
    let refuse = |message: String| Error::Checkpoint {
        path: from.to_path_buf(),
        message,
    };
    let (c, mut theirs) = open_start(
        from,
        &format!(
            "a run's checkpoints/{} (written with --keep-warmup)",
            checkpoint::WARMUP
        ),
    )?;
    theirs.name = config.name.clone();
    theirs.train.epsilon = config.train.epsilon;
    let (a, b) = (theirs.to_toml(), config.to_toml());
    if a != b {
        return Err(refuse(format!(
            "was written with a config that differs in more than train.epsilon and name ({}); a run can only start from the warm-up of its own config",
            first_difference(&a, &b)
        )));
    }
    let w = config.train.warmup_steps;
    if c.loop_state.step > w {
        return Err(refuse(format!(
            "was taken at step {}, after the warm-up's {w} steps, where ε already chose actions; use the run's checkpoints/{}",
            c.loop_state.step,
            checkpoint::WARMUP
        )));
    }
    check_budget(config, from, c.loop_state.step)?;
    let note = serde_json::json!({
        "from": std::path::absolute(from).unwrap_or_else(|_| from.to_path_buf()),
        "step": c.loop_state.step,
        "from_epsilon": c.config_toml.lines().find(|l| l.starts_with("epsilon")).map(str::to_string),
    });
    std::fs::create_dir_all(out).map_err(|e| Error::io("cannot create", out, e))?;
    checkpoint::write_atomic(
        &out.join(FORK_FILE),
        &serde_json::to_vec_pretty(&note).expect("a note serialises"),
    )?;
    Ok(c)
}

/// File in a branched run's folder naming the checkpoint it started from
/// and the learner settings it changed ([`TrainOptions::branch_from`]).
pub const BRANCH_FILE: &str = "branch.json";

/// Loads `from` for [`TrainOptions::branch_from`] and checks the parts of
/// the config the host owns: the same but for `name`, `train.epsilon`,
/// `train.total_steps` and `[algorithm.settings]` (the learner checks those
/// when it takes the state).
fn load_branch(config: &ExperimentConfig, from: &Path) -> Result<checkpoint::Loaded<LoopState>> {
    let (c, mut theirs) = open_start(
        from,
        "a run's checkpoints/step-N, checkpoints/latest or checkpoints/final",
    )?;
    theirs.name = config.name.clone();
    theirs.train.epsilon = config.train.epsilon;
    theirs.train.total_steps = config.train.total_steps;
    theirs.algorithm.settings = config.algorithm.settings.clone();
    let (a, b) = (theirs.to_toml(), config.to_toml());
    if a != b {
        return Err(Error::Checkpoint {
            path: from.to_path_buf(),
            message: format!(
                "was written with a config that differs in more than name, train.epsilon, \
                 train.total_steps and [algorithm.settings] ({}); a branch keeps the task, the \
                 plugins and the schedule of the run it starts from",
                first_difference(&a, &b)
            ),
        });
    }
    check_budget(config, from, c.loop_state.step)?;
    Ok(c)
}

/// Writes [`BRANCH_FILE`] for a branch from `c` that changed the learner
/// settings `changed`.
fn write_branch_note(
    c: &checkpoint::Loaded<LoopState>,
    changed: &[String],
    out: &Path,
) -> Result<()> {
    let note = serde_json::json!({
        "from": std::fs::canonicalize(&c.dir)
            .or_else(|_| std::path::absolute(&c.dir))
            .unwrap_or_else(|_| c.dir.clone()),
        "step": c.loop_state.step,
        "changed_learner_settings": changed,
    });
    checkpoint::write_atomic(
        &out.join(BRANCH_FILE),
        &serde_json::to_vec_pretty(&note).expect("a note serialises"),
    )
}

/// Copies the logs of the run that wrote the fork's checkpoint (its
/// folder holds `checkpoints/<name>`) into `out`; `CsvLog::open` then cuts
/// them back to the checkpoint's step, which is returned. TensorBoard files
/// are copied up to their last whole record (the other run may be writing
/// them); the session start written after them discards their later events.
fn copy_fork_logs(c: &checkpoint::Loaded<LoopState>, out: &Path) -> Result<u64> {
    let Some(run) = c.dir.parent().and_then(Path::parent) else {
        return Ok(c.loop_state.step);
    };
    for f in ["episodes.csv", "metrics.csv", "eval.csv"] {
        let src = run.join(f);
        if src.exists() {
            let bytes = std::fs::read(&src).map_err(|e| Error::io("cannot read", &src, e))?;
            checkpoint::write_atomic(&out.join(f), &bytes)?;
        }
    }
    let tb = run.join("tb");
    if let Ok(entries) = std::fs::read_dir(&tb) {
        let to = out.join("tb");
        std::fs::create_dir_all(&to).map_err(|e| Error::io("cannot create", &to, e))?;
        for e in entries.filter_map(|e| e.ok()) {
            let name = e.file_name();
            if !name.to_string_lossy().starts_with("events.out.tfevents.") {
                continue;
            }
            let bytes =
                std::fs::read(e.path()).map_err(|er| Error::io("cannot read", e.path(), er))?;
            let whole = crate::tfevents::whole_records_len(&bytes);
            checkpoint::write_atomic(&to.join(&name), &bytes[..whole])?;
        }
    }
    Ok(c.loop_state.step)
}

fn push_window<T>(v: &mut Vec<T>, x: T, window: usize) {
    v.push(x);
    if v.len() > window {
        let extra = v.len() - window;
        v.drain(..extra);
    }
}

#[allow(clippy::too_many_arguments)]
fn save_checkpoint(
    root: &Path,
    name: &str,
    learner: &mut dyn Algorithm,
    state: &mut LoopState,
    mix_rng: &rand_chacha::ChaCha8Rng,
    action_rng: &rand_chacha::ChaCha8Rng,
    config_toml: &str,
    session_s: f64,
    keep: usize,
) -> Result<()> {
    let bytes = learner
        .save_state()
        .map_err(|e| Error::plugin("learner.save_state", e))?;
    state.mix_rng = SavedRng::save(mix_rng);
    state.action_rng = SavedRng::save(action_rng);
    let mut saved = state.clone();
    saved.wall_s += session_s;
    checkpoint::save(root, name, &bytes, &saved, config_toml, keep)?;
    if name == "final" {
        state.wall_s = saved.wall_s;
    }
    Ok(())
}
