//! The experiment config: one TOML file says which task, which plugins, and
//! every number of the schedule. Unknown keys are refused, every value is
//! range-checked, and errors name the file and the field.

use std::path::{Path, PathBuf};

use explorllm_api::{InitMode, Split, TaskConfig, TaskKind};
use explorllm_rl::{ArgmaxPicks, HoldLabel};
use serde::{Deserialize, Serialize};

use crate::plugins::PluginSpec;

/// Why a config was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML did not parse or did not match the schema.
    #[error("config {path} is not valid: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser said (names the key and line).
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("config {path}: `{field}` {message}")]
    Invalid {
        /// The file (or `<memory>` for a config built in code).
        path: PathBuf,
        /// The dotted field name, e.g. `train.epsilon`.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A plugin the config names cannot be created: an unknown built-in, a
    /// missing component, one of another world or WIT version, or settings
    /// the plugin refuses (see [`crate::preflight`]).
    #[error("config {path}: `{key}`: {error}")]
    Plugin {
        /// The config file.
        path: PathBuf,
        /// The key, e.g. `[sim].plugin` or `[algorithm].settings`.
        key: String,
        /// What the registry or the plugin said (in the message, not a
        /// separate source, so that a reported chain says it once).
        error: crate::plugins::RegistryError,
    },
}

/// Short or long horizon, as written in configs and on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskName {
    /// "Pick the {letter} and place it in the {color} bowl".
    Sh,
    /// "Put all letters in the bowl of the corresponding color".
    Lh,
}

impl TaskName {
    /// The API's task kind.
    pub fn kind(self) -> TaskKind {
        match self {
            TaskName::Sh => TaskKind::ShortHorizon,
            TaskName::Lh => TaskKind::LongHorizon,
        }
    }

    /// `"sh"` or `"lh"`.
    pub fn as_str(self) -> &'static str {
        match self {
            TaskName::Sh => "sh",
            TaskName::Lh => "lh",
        }
    }
}

/// NO or AO initialisation, as written in configs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InitName {
    /// No overlap between letters and bowls.
    No,
    /// Overlaps allowed.
    Ao,
}

impl InitName {
    /// The API's init mode.
    pub fn mode(self) -> InitMode {
        match self {
            InitName::No => InitMode::NoOverlap,
            InitName::Ao => InitMode::AllowOverlap,
        }
    }

    /// `"no"` or `"ao"`.
    pub fn as_str(self) -> &'static str {
        match self {
            InitName::No => "no",
            InitName::Ao => "ao",
        }
    }
}

/// Seen or unseen split, as written in configs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SplitName {
    /// Training split.
    Seen,
    /// Held-out split.
    Unseen,
}

impl SplitName {
    /// The API's split.
    pub fn split(self) -> Split {
        match self {
            SplitName::Seen => Split::Seen,
            SplitName::Unseen => Split::Unseen,
        }
    }

    /// `"seen"` or `"unseen"`.
    pub fn as_str(self) -> &'static str {
        match self {
            SplitName::Seen => "seen",
            SplitName::Unseen => "unseen",
        }
    }
}

/// `[task]`: which task the agent trains on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSection {
    /// `"sh"` or `"lh"`; the LH agent trains on the LH instruction (paper §V).
    pub task: TaskName,
    /// `"no"` or `"ao"` initialisation during training (paper trains on NO).
    #[serde(default = "default_init")]
    pub init: InitName,
    /// `ao_fraction`: when set, each training episode starts AO with this
    /// probability and NO otherwise, instead of every one starting as
    /// `init` (which must then be `"no"`). The draw is a function of the run
    /// seed and the episode index, so a resumed run draws the same starts.
    /// Not the paper's protocol (it trains on NO); for agents that are also
    /// evaluated on AO. Periodic evaluations stay on `init`. Measured at 0.5
    /// (one seed each, `docs/results/lh-paper` and `docs/results/sh-research`):
    /// on LH the sampled AO success rose (0.34 to 0.68) and the mode did
    /// not; on SH with the instructed hold head both fell on AO (mode 0.70
    /// to 0.48).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ao_fraction: Option<f64>,
    /// `opening_fraction`: long-horizon training only. When set, each
    /// training episode begins with this probability with an opening: the
    /// exploration policy (`[policy]`) acts alone until it has made a
    /// number of good places drawn uniformly from `1..=opening_places`,
    /// then Algorithm 1 goes on from that scene as usual. Nothing of the
    /// opening reaches the learner and its steps are not training steps
    /// (metrics.csv counts them as `train/opening_*`), but they use the
    /// episode's step cap (`max_steps`), of which an opening leaves at
    /// least 2. So the agent starts more often among moved letters and
    /// filled bowls, where `explorllm qmap --after-places` found the LH
    /// actor's residual unlearned (docs/results/lh-paper). The draw is a
    /// function of the run seed and the episode index. Not the paper's
    /// protocol. Measured at 0.5 (LH, seed 0, docs/results/lh-paper): the
    /// later grasps were learned (0.92 and 0.77 held), the first fell
    /// (0.48), and the mode rose from 0.30 to 0.34 on NO and fell on AO.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opening_fraction: Option<f64>,
    /// `opening_places`: the most good places an opening makes (default 2,
    /// one short of the tabletop's three letters).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opening_places: Option<u32>,
    /// Colour split during training (paper: seen).
    #[serde(default = "default_split")]
    pub colors: SplitName,
    /// Letter split during training (paper: seen).
    #[serde(default = "default_split")]
    pub letters: SplitName,
    /// Step cap of a training episode (paper/research code: 10).
    #[serde(default = "default_train_max_steps")]
    pub max_steps: u32,
    /// Step cap of an evaluation episode (paper: 5 for SH; LH default 15,
    /// three letters at five steps each).
    #[serde(default)]
    pub eval_max_steps: Option<u32>,
}

fn default_init() -> InitName {
    InitName::No
}
fn default_split() -> SplitName {
    SplitName::Seen
}
fn default_train_max_steps() -> u32 {
    10
}

impl TaskSection {
    /// The training task in the API's terms.
    pub fn train_task(&self) -> TaskConfig {
        TaskConfig {
            task: self.task.kind(),
            init: self.init.mode(),
            colors: self.colors.split(),
            letters: self.letters.split(),
            max_steps: self.max_steps,
        }
    }

    /// The good places the opening of training episode `episode` of the run
    /// seeded `seed` is to make: 0 (no opening) unless `opening_fraction`
    /// is set, then with that probability one drawn uniformly from
    /// `1..=opening_places`.
    pub fn train_opening(&self, seed: u64, episode: u64) -> u32 {
        let Some(p) = self.opening_fraction else {
            return 0;
        };
        let u = crate::rng::derive_seed(seed, "train-opening", episode) >> 11;
        if (u as f64) * (1.0 / (1u64 << 53) as f64) >= p {
            return 0;
        }
        let max = u64::from(self.opening_places.unwrap_or(2).max(1));
        1 + (crate::rng::derive_seed(seed, "train-opening-places", episode) % max) as u32
    }

    /// The initialisation of training episode `episode` of the run seeded
    /// `seed`: `init`, or with `ao_fraction` set AO with that probability.
    pub fn train_init(&self, seed: u64, episode: u64) -> InitName {
        match self.ao_fraction {
            None => self.init,
            Some(p) => {
                let u = crate::rng::derive_seed(seed, "train-init", episode) >> 11;
                if (u as f64) * (1.0 / (1u64 << 53) as f64) < p {
                    InitName::Ao
                } else {
                    InitName::No
                }
            }
        }
    }

    /// The evaluation step cap of `task`: the configured one when `task` is
    /// the task trained on, else 5 (SH) or 15 (LH). An SH agent evaluated on
    /// the LH task through a planner (Socratic Models, Inner Monologue) gets
    /// the LH cap, not the SH `eval_max_steps`: three letters need at least
    /// six steps.
    pub fn eval_steps(&self, task: TaskName) -> u32 {
        let default = match task {
            TaskName::Sh => 5,
            TaskName::Lh => 15,
        };
        if task == self.task {
            self.eval_max_steps.unwrap_or(default)
        } else {
            default
        }
    }
}

/// `[train]`: the schedule of Algorithm 1 and the loop around it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainSection {
    /// Seed of the run: episode seeds, Algorithm 1's draws, the learner's seed.
    #[serde(default)]
    pub seed: u64,
    /// Environment steps in total, warm-up included (paper SH: 20 000 + 25 000).
    pub total_steps: u64,
    /// W: steps at the start without LLM exploration (paper: 20 000).
    #[serde(default)]
    pub warmup_steps: u64,
    /// ε: probability of taking the exploration policy's action after the
    /// warm-up (paper default 0.2; 0 = plain SAC).
    pub epsilon: f64,
    /// Steps at the start with uniformly random actions before the learner
    /// acts (Stable-Baselines3's `learning_starts`, default 100). The learner
    /// is updated only once this many transitions are stored. The built-in
    /// SAC takes this value as its own `learning_starts` (setting a different
    /// one in `[algorithm.settings]` is refused).
    #[serde(default = "default_learning_starts")]
    pub learning_starts: u64,
    /// Gradient updates per environment step (SB3 SAC: `gradient_steps = 1`).
    #[serde(default = "default_gradient_steps")]
    pub gradient_steps: u32,
    /// Steps between two rows of the metrics log and TensorBoard scalars.
    #[serde(default = "default_log_every")]
    pub log_every: u64,
    /// Steps between two checkpoints (taken at the next episode boundary).
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
    /// Episodes in the moving window behind "recent return" and "recent success".
    #[serde(default = "default_window")]
    pub window: usize,
    /// `uniform_residual`: with this probability a training pick of the
    /// learner or of the exploration policy (not the uniformly random
    /// actions before `learning_starts`) keeps its object and takes its
    /// residual uniformly from the residual square (±14 px per axis), and
    /// is stored as an exploration action in the learner's encoding. The
    /// draw is a function of the run seed and the step, so `--resume`
    /// stays exact. Why: the critic fitted to picks at uniform residuals
    /// (`explorllm grasp-fit`) finds where a letter holds in 0.94–0.98 of
    /// scenes, the same network in RL, and a hold head fitted to the run's
    /// own picks, no better than a random point (0.53): the run's picks lie
    /// where the actor and the exploration policy put them. Measured at 0.3
    /// (SH, seeds 0 and 1, with and without `rotation_augment`,
    /// docs/results/sh-research): the mode stayed level and the critic's
    /// best point on the R and the V held in 0.58–0.72 of scenes (grasp-fit
    /// 0.92). With the residual grasp critic as well (seed 0) the critics
    /// ranked the R and the V near the mode and the mode fell to 0.61 /
    /// 0.54 (0.71 / 0.60 without). Not the paper's method; absent = 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uniform_residual: Option<f64>,
}

fn default_learning_starts() -> u64 {
    100
}
fn default_gradient_steps() -> u32 {
    1
}
fn default_log_every() -> u64 {
    100
}
fn default_checkpoint_every() -> u64 {
    5000
}
fn default_window() -> usize {
    100
}

/// `[eval]`: periodic and final evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSection {
    /// Steps between two periodic evaluations (0 = none).
    #[serde(default = "default_eval_every")]
    pub every: u64,
    /// Episodes per periodic evaluation.
    #[serde(default = "default_periodic_episodes")]
    pub periodic_episodes: u32,
    /// Episodes of the final evaluation (paper: 50).
    #[serde(default = "default_final_episodes")]
    pub episodes: u32,
    /// Initialisations of the final evaluation, e.g. `["no", "ao"]` (paper Table 1).
    #[serde(default = "default_final_inits")]
    pub inits: Vec<InitName>,
    /// The detector at evaluation time (paper: ViLD; here the pixel
    /// detector). When absent, the training detector is used.
    #[serde(default)]
    pub detector: Option<PluginSection>,
    /// `[eval.sim_settings]`: simulator settings of every evaluation
    /// (periodic, final, `explorllm eval`, `frames`, `qmap`), set over
    /// `[sim.settings]` key by key; training does not see them. E.g.
    /// `colour_jitter = 0.0`, so that a lighting jitter trained with (the
    /// paper adds "noise to … image inputs, … including lighting
    /// variations") is not in the scenes the agent is scored on. Empty (the
    /// default): evaluations use `[sim.settings]`.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub sim_settings: toml::Table,
}

fn default_eval_every() -> u64 {
    5000
}
fn default_periodic_episodes() -> u32 {
    20
}
fn default_final_episodes() -> u32 {
    50
}
fn default_final_inits() -> Vec<InitName> {
    vec![InitName::No, InitName::Ao]
}

impl Default for EvalSection {
    fn default() -> Self {
        EvalSection {
            every: default_eval_every(),
            periodic_episodes: default_periodic_episodes(),
            episodes: default_final_episodes(),
            inits: default_final_inits(),
            detector: None,
            sim_settings: toml::Table::new(),
        }
    }
}

/// One plugin choice: `plugin = "builtin:NAME"` or `"wasm:PATH"`, and its
/// own settings table, passed to the plugin's `configure` as TOML text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PluginSection {
    /// `builtin:NAME` or `wasm:PATH` (a relative path is relative to the config file).
    pub plugin: PluginSpec,
    /// Settings of this plugin; what keys it takes is the plugin's business.
    #[serde(default)]
    pub settings: toml::Table,
    /// When set, the plugin is re-created at every episode start with this
    /// settings key set to the episode's seed. Use it for a noisy detector so
    /// that its noise is a function of (run seed, episode) and `--resume`
    /// continues bit for bit.
    #[serde(default)]
    pub episode_seed_key: Option<String>,
}

impl PluginSection {
    /// A section with no settings.
    pub fn new(plugin: PluginSpec) -> Self {
        PluginSection {
            plugin,
            settings: toml::Table::new(),
            episode_seed_key: None,
        }
    }

    /// The settings as the TOML text `configure` receives, with `extra`
    /// keys set on top.
    pub fn settings_text(&self, extra: &[(&str, toml::Value)]) -> String {
        let mut table = self.settings.clone();
        for (k, v) in extra {
            table.insert((*k).to_string(), v.clone());
        }
        if table.is_empty() {
            String::new()
        } else {
            toml::to_string(&table).unwrap_or_default()
        }
    }
}

/// `[planner]`: how the long-horizon instruction is split into short-horizon
/// commands for the Socratic Models and Inner Monologue baselines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerSection {
    /// `builtin:NAME` of the planner (`builtin:template` is built in).
    #[serde(default = "default_planner")]
    pub plugin: PluginSpec,
    /// Steps a short-horizon command may take before the plan moves on.
    #[serde(default = "default_sub_steps")]
    pub steps_per_command: u32,
}

fn default_planner() -> PluginSpec {
    PluginSpec::Builtin("template".into())
}
fn default_sub_steps() -> u32 {
    4
}

impl Default for PlannerSection {
    fn default() -> Self {
        PlannerSection {
            plugin: default_planner(),
            steps_per_command: default_sub_steps(),
        }
    }
}

/// A whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// A name for logs and reports.
    pub name: String,
    /// The task.
    pub task: TaskSection,
    /// The schedule.
    pub train: TrainSection,
    /// Evaluation.
    #[serde(default)]
    pub eval: EvalSection,
    /// The simulator backend.
    pub sim: PluginSection,
    /// The training detector (paper: ground truth with centre noise).
    pub detector: PluginSection,
    /// The observation builder and action mapping (`builtin:` only; default
    /// `builtin:default`, whose settings table is
    /// `explorllm_perception::ObservationSettings`: `crop_scale`, and
    /// `miss_memory`, which puts the last missed pick of each object into
    /// the learner's observation, filled by the environment: not the
    /// paper's observation, and the built-in SAC must be told too, with
    /// `[algorithm.settings] miss_memory = true`; [`ExperimentConfig::validate`]
    /// refuses one without the other).
    #[serde(default = "default_perception")]
    pub perception: PluginSection,
    /// The exploration policy (LLM code, normally `wasm:`).
    pub policy: PluginSection,
    /// The learner; its settings table is the SAC config.
    pub algorithm: PluginSection,
    /// The long-horizon planner of the baselines.
    #[serde(default)]
    pub planner: PlannerSection,
}

fn default_perception() -> PluginSection {
    PluginSection::new(PluginSpec::Builtin("default".into()))
}

/// A TOML error on one line: its line, the dotted key it points at (the
/// table header above it and the key on its line), and the parser's
/// message without the source excerpt toml draws below it.
fn one_line(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    let Some(span) = e.span() else {
        return message;
    };
    let start = span.start.min(text.len());
    let line_no = text[..start].matches('\n').count() + 1;
    let mut table = String::new();
    for l in text.lines().take(line_no) {
        let l = l.trim();
        if l.starts_with('[') {
            // `[name]` or `[[name]]`, possibly followed by a `# comment`.
            let inner = l.trim_start_matches('[');
            table = inner.split(']').next().unwrap_or("").trim().to_string();
        }
    }
    let line = text.lines().nth(line_no - 1).unwrap_or("").trim();
    let key = match line.split_once('=') {
        Some((k, _)) if !line.starts_with('[') => {
            let k = k.trim().trim_matches('"');
            if table.is_empty() {
                k.to_string()
            } else {
                format!("{table}.{k}")
            }
        }
        _ => table,
    };
    if key.is_empty() {
        format!("line {line_no}: {message}")
    } else {
        format!("line {line_no}, `{key}`: {message}")
    }
}

impl ExperimentConfig {
    /// Reads, parses and validates a config file. Relative `wasm:` paths are
    /// resolved against the file's folder.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut config = Self::parse(&text, path)?;
        // Resolve against an absolute folder, so that the run's own copy of
        // the config (written elsewhere) still names the same files.
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let dir = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
        config.resolve_paths(&dir);
        Ok(config)
    }

    /// Parses and validates TOML text; `path` is only used in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let config: ExperimentConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: one_line(text, &e),
        })?;
        config.validate(path)?;
        Ok(config)
    }

    /// The config evaluations run with: `[eval.sim_settings]` set over
    /// `[sim.settings]` key by key (the same config when it is empty).
    pub fn for_evaluation(&self) -> ExperimentConfig {
        let mut c = self.clone();
        for (k, v) in &self.eval.sim_settings {
            c.sim.settings.insert(k.clone(), v.clone());
        }
        c
    }

    /// Serialises to TOML (used to write a run's resolved config).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("an experiment config always serialises")
    }

    /// Makes relative `wasm:` paths absolute against `dir`.
    pub fn resolve_paths(&mut self, dir: &Path) {
        let mut sections: Vec<&mut PluginSection> = vec![
            &mut self.sim,
            &mut self.detector,
            &mut self.perception,
            &mut self.policy,
            &mut self.algorithm,
        ];
        if let Some(d) = self.eval.detector.as_mut() {
            sections.push(d);
        }
        for s in sections {
            s.plugin = s.plugin.resolved(dir);
        }
    }

    /// Checks every range; the error names the field.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let bad = |field: &str, message: String| ConfigError::Invalid {
            path: path.to_path_buf(),
            field: field.to_string(),
            message,
        };
        let t = &self.train;
        if !(0.0..=1.0).contains(&t.epsilon) || t.epsilon.is_nan() {
            return Err(bad(
                "train.epsilon",
                format!("= {} is outside [0, 1]", t.epsilon),
            ));
        }
        if t.total_steps == 0 {
            return Err(bad("train.total_steps", "must be at least 1".into()));
        }
        if let Some(q) = t.uniform_residual
            && !(0.0..=1.0).contains(&q)
        {
            return Err(bad(
                "train.uniform_residual",
                format!("= {q} is outside [0, 1]"),
            ));
        }
        if t.warmup_steps > t.total_steps {
            return Err(bad(
                "train.warmup_steps",
                format!(
                    "= {} exceeds train.total_steps = {}; the warm-up is part of the total",
                    t.warmup_steps, t.total_steps
                ),
            ));
        }
        if t.gradient_steps > 64 {
            return Err(bad(
                "train.gradient_steps",
                format!("= {} is above 64; use 0..=64", t.gradient_steps),
            ));
        }
        if t.log_every == 0 {
            return Err(bad("train.log_every", "must be at least 1".into()));
        }
        if t.checkpoint_every == 0 {
            return Err(bad("train.checkpoint_every", "must be at least 1".into()));
        }
        if t.window == 0 || t.window > 100_000 {
            return Err(bad("train.window", "must be in 1..=100000".into()));
        }
        let task = &self.task;
        if task.max_steps == 0 || task.max_steps > 1000 {
            return Err(bad(
                "task.max_steps",
                format!("= {} is outside 1..=1000", task.max_steps),
            ));
        }
        if let Some(p) = task.ao_fraction {
            if !(0.0..=1.0).contains(&p) {
                return Err(bad("task.ao_fraction", format!("= {p} is outside [0, 1]")));
            }
            if task.init != InitName::No {
                return Err(bad(
                    "task.ao_fraction",
                    format!(
                        "is set with task.init = \"{}\"; with ao_fraction the episodes \
                         not drawn AO start NO, so set init = \"no\" or remove ao_fraction",
                        task.init.as_str()
                    ),
                ));
            }
        }
        if let Some(p) = task.opening_fraction {
            if !(0.0..=1.0).contains(&p) {
                return Err(bad(
                    "task.opening_fraction",
                    format!("= {p} is outside [0, 1]"),
                ));
            }
            if task.task != TaskName::Lh {
                return Err(bad(
                    "task.opening_fraction",
                    "is for the long-horizon task (task = \"lh\"): a short-horizon \
                     episode ends with its one good place, so it has no later scene to open to"
                        .into(),
                ));
            }
            if task.max_steps <= crate::opening::STEPS_LEFT {
                return Err(bad(
                    "task.opening_fraction",
                    format!(
                        "needs task.max_steps above {}: an opening leaves that many steps \
                         of the episode to the agent",
                        crate::opening::STEPS_LEFT
                    ),
                ));
            }
        }
        if let Some(n) = task.opening_places {
            if task.opening_fraction.is_none() {
                return Err(bad(
                    "task.opening_places",
                    "is set without task.opening_fraction; set both or neither".into(),
                ));
            }
            if !(1..=8).contains(&n) {
                return Err(bad(
                    "task.opening_places",
                    format!("= {n} is outside 1..=8"),
                ));
            }
        }
        if let Some(e) = task.eval_max_steps
            && (e == 0 || e > 1000)
        {
            return Err(bad(
                "task.eval_max_steps",
                format!("= {e} is outside 1..=1000"),
            ));
        }
        // Two options of the built-in SAC read the observation's goal-pick
        // flags, which the long-horizon task leaves at 0 (the instruction
        // names a sequence, not one letter): the instructed hold label, whose
        // every label would be 0 (the head would learn that no pick holds),
        // and the search of `residual_argmax_coef` on the batch's picks of the
        // instructed object, which would find none (a 100 000-step LH run
        // with it was the run without it bit for bit); its `letters` rows
        // are the long task's.
        if task.task == TaskName::Lh && self.algorithm.plugin == PluginSpec::Builtin("sac".into()) {
            let settings = &self.algorithm.settings;
            if settings
                .get("pick_hold_label")
                .and_then(|v| v.clone().try_into::<HoldLabel>().ok())
                == Some(HoldLabel::Instructed)
            {
                return Err(bad(
                    "algorithm.settings.pick_hold_label",
                    "= \"instructed\" with task.task = \"lh\": the long-horizon goal flags \
                     are all 0, so every label would be 0; use \"any\" or leave the key out"
                        .into(),
                ));
            }
            let kappa = settings
                .get("residual_argmax_coef")
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .unwrap_or(0.0);
            let picks = settings
                .get("residual_argmax_picks")
                .and_then(|v| v.clone().try_into::<ArgmaxPicks>().ok())
                .unwrap_or_default();
            if kappa > 0.0 && picks == ArgmaxPicks::Instructed {
                return Err(bad(
                    "algorithm.settings.residual_argmax_coef",
                    "> 0 with task.task = \"lh\" searches the batch's picks of the \
                     instructed letter (residual_argmax_picks = \"instructed\", the default), \
                     and the long-horizon goal flags name none, so it would never act; set \
                     residual_argmax_picks = \"letters\" or leave the residual_argmax_* keys out"
                        .into(),
                ));
            }
        }
        // The miss memory is written by the environment into the perception's
        // observation and read by the learner: the built-in SAC refuses an
        // observation whose memory does not match its own setting, so say so
        // when the config loads, not at the first step.
        let flag = |section: &PluginSection| {
            section
                .settings
                .get("miss_memory")
                .and_then(toml::Value::as_bool)
                .unwrap_or(false)
        };
        if self.algorithm.plugin == PluginSpec::Builtin("sac".into()) {
            match (flag(&self.perception), flag(&self.algorithm)) {
                (true, false) => {
                    return Err(bad(
                        "algorithm.settings.miss_memory",
                        "is not true but perception.settings.miss_memory is: the observations \
                         carry the miss memory and a learner built without it refuses them; \
                         set both to true, or remove both"
                            .into(),
                    ));
                }
                (false, true) => {
                    return Err(bad(
                        "perception.settings.miss_memory",
                        "is not true but algorithm.settings.miss_memory is: the learner needs \
                         the miss memory in its observations, which the environment fills only \
                         with the perception's setting; set both to true, or remove both"
                            .into(),
                    ));
                }
                _ => {}
            }
        }
        // The built-in SAC gates its updates by its own `learning_starts`,
        // which the trainer sets from `[train]`; a second, different value
        // would silently move the first update.
        if self.algorithm.plugin == PluginSpec::Builtin("sac".into())
            && let Some(v) = self.algorithm.settings.get("learning_starts")
            && v.as_integer() != Some(self.train.learning_starts as i64)
        {
            return Err(bad(
                "algorithm.settings.learning_starts",
                format!(
                    "= {v} but train.learning_starts = {}: the built-in SAC takes its \
                     learning_starts from [train]; remove the key from [algorithm.settings] \
                     or give both the same value",
                    self.train.learning_starts
                ),
            ));
        }
        let e = &self.eval;
        if e.episodes == 0 || e.episodes > 100_000 {
            return Err(bad("eval.episodes", "must be in 1..=100000".into()));
        }
        if e.every > 0 && e.periodic_episodes == 0 {
            return Err(bad(
                "eval.periodic_episodes",
                "must be at least 1 when eval.every > 0".into(),
            ));
        }
        if self.planner.steps_per_command == 0 {
            return Err(bad(
                "planner.steps_per_command",
                "must be at least 1".into(),
            ));
        }
        if !matches!(self.perception.plugin, PluginSpec::Builtin(_)) {
            return Err(bad(
                "perception.plugin",
                "must be `builtin:NAME`: the observation builder is native".into(),
            ));
        }
        for (field, section) in [
            ("sim", &self.sim),
            ("detector", &self.detector),
            ("policy", &self.policy),
            ("algorithm", &self.algorithm),
        ] {
            if let Some(key) = &section.episode_seed_key
                && key.trim().is_empty()
            {
                return Err(bad(
                    &format!("{field}.episode_seed_key"),
                    "is empty; name a settings key or leave it out".into(),
                ));
            }
        }
        Ok(())
    }
}
