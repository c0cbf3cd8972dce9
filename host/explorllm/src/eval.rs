//! Evaluation in one harness for the agent and the paper's baselines
//! (Table 1 and Table 3 columns: overall success rate and low-level error
//! rate).
//!
//! Methods:
//! - `agent`: the learner's deterministic action at every step.
//! - `cap`: the exploration policy alone (ε = 1; Code as Policies), with
//!   the residual sampled from its affordance map exactly as in training.
//! - `socratic`: the planner splits the LH instruction into SH commands once;
//!   each is executed by the SH agent (goal flags set from the command) for
//!   up to `steps_per_command` steps or until it places (Socratic Models).
//! - `inner-monologue`: the same, with a success check after each command
//!   (is the letter's detected centre inside the bowl's detected box?) and
//!   re-planning over the letters not yet placed (Inner Monologue).
//!
//! Rates: an episode *succeeds* when the simulator reports success; the
//! *low-level error rate* is the fraction of episodes that failed and had at
//! least one low-level error step (right object and primitive, but the pick
//! did not attach or the place missed); the *high-level error rate* is the
//! fraction of failed episodes with high-level but no low-level errors.
//! With these definitions success + low-level + high-level ≤ 1, as in the
//! paper's Table 1.

use std::time::Instant;

use explorllm_api::{Algorithm, ExplorationPolicy, Primitive, StepError, TaskConfig, TaskKind};
use serde::{Deserialize, Serialize};

use crate::affordance::RepairCounts;
use crate::env::Env;
use crate::error::{Error, Result};
use crate::explore::exploration_action;
use crate::planner::Planner;
use crate::rng::{derive_seed, stream};

/// Which method to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The trained agent, deterministic.
    Agent,
    /// The exploration policy alone.
    Cap,
    /// Socratic Models: plan once, SH agent executes.
    Socratic,
    /// Inner Monologue: plan, execute, check, re-plan.
    InnerMonologue,
}

impl Method {
    /// Parses `agent`, `cap`, `socratic` or `inner-monologue`.
    pub fn parse(s: &str) -> std::result::Result<Self, String> {
        match s {
            "agent" => Ok(Method::Agent),
            "cap" => Ok(Method::Cap),
            "socratic" => Ok(Method::Socratic),
            "inner-monologue" | "im" => Ok(Method::InnerMonologue),
            _ => Err(format!(
                "unknown method `{s}`; use agent, cap, socratic or inner-monologue"
            )),
        }
    }

    /// The kebab-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Agent => "agent",
            Method::Cap => "cap",
            Method::Socratic => "socratic",
            Method::InnerMonologue => "inner-monologue",
        }
    }
}

/// What to evaluate on.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalSpec {
    /// The task (its `max_steps` is the evaluation cap: 5 for SH in the paper).
    pub task: TaskConfig,
    /// Episodes (paper: 50).
    pub episodes: u32,
    /// Seed of the evaluation episodes (the same for every method, so all
    /// methods meet the same scenes).
    pub seed: u64,
    /// Steps per SH command for the planner baselines.
    pub steps_per_command: u32,
    /// Sample the learner's action instead of taking its mode (the paper and
    /// SB3's `evaluate_policy` default: the mode). Sampling tells a policy
    /// whose mean misses apart from one that has not learned the task.
    pub stochastic: bool,
    /// Take the mode, but sample the action of a step that follows a pick
    /// which did not hold (the agent and the planner modes, whose SH agent
    /// acts; not the paper's protocol). After a missed pick the scene is
    /// unchanged, so the mode repeats the same pick; this measures how much
    /// of the mode's failure is that repeat.
    pub sample_after_miss: bool,
}

/// One evaluation episode.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EpisodeOutcome {
    /// The simulator reported success.
    pub success: bool,
    /// Steps with a low-level error.
    pub low_level_errors: u32,
    /// Steps with a high-level error.
    pub high_level_errors: u32,
    /// Steps taken.
    pub steps: u32,
    /// Sum of rewards.
    pub ret: f64,
}

/// The result of one evaluation (one JSON line of `explorllm eval --json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// What was evaluated, e.g. `ExploRLLM (20%)`, `CaP`.
    pub method: String,
    /// The harness mode.
    pub mode: Method,
    /// `sh` or `lh`.
    pub task: String,
    /// `no` or `ao`.
    pub init: String,
    /// `seen` or `unseen`.
    pub colors: String,
    /// `seen` or `unseen`.
    pub letters: String,
    /// The detector used.
    pub detector: String,
    /// Episodes run.
    pub episodes: u32,
    /// Overall success rate.
    pub success_rate: f64,
    /// Low-level error rate (see the module docs).
    pub low_level_error_rate: f64,
    /// High-level error rate (see the module docs).
    pub high_level_error_rate: f64,
    /// Mean episode return.
    pub mean_return: f64,
    /// Mean steps per episode.
    pub mean_steps: f64,
    /// Exploration-policy calls that failed (CaP only).
    pub policy_faults: u64,
    /// Affordance maps that needed repair (CaP only).
    pub map_repairs: u64,
    /// Seed of the evaluation episodes.
    pub eval_seed: u64,
    /// The checkpoint evaluated, if any.
    pub checkpoint: Option<String>,
    /// Training steps of that checkpoint.
    pub train_step: Option<u64>,
    /// ε the agent was trained with.
    pub epsilon: Option<f64>,
    /// Training seed of the agent.
    pub train_seed: Option<u64>,
    /// Success by the letter the instruction names first (SH: the letter to
    /// pick), in letter order: which shapes the agent has not mastered.
    #[serde(default)]
    pub per_letter: Vec<LetterOutcome>,
    /// The learner's actions were sampled, not its mode (`--stochastic`).
    #[serde(default)]
    pub stochastic: bool,
    /// The mode, but steps right after a missed pick were sampled
    /// (`--sample-after-miss`; not the paper's protocol); left out of the
    /// JSON line when false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub sample_after_miss: bool,
    /// The residual came from the critic over this `N × N` grid, not from
    /// the actor (`--critic-grid N`; not the paper's protocol).
    #[serde(default)]
    pub critic_grid: Option<u32>,
    /// The residual came from the critic among this many samples of the
    /// actor's own Gaussian (and its mode), not from the mode alone
    /// (`--critic-samples N`; not the paper's protocol).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critic_samples: Option<u32>,
    /// The `[sim.settings]` keys this evaluation set over the run's own:
    /// the run's `[eval.sim_settings]`, then `eval --sim-settings`; left
    /// out of the JSON line when empty.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub sim_settings: toml::Table,
    /// The exploration policy that replaced the run config's `[policy]`
    /// plugin for this evaluation (`eval --policy`); left out of the JSON
    /// line when the run's own was used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<String>,
    /// How the picks went: first attempts against retries after a miss
    /// (from the steps of every episode, see [`GraspStats`]).
    #[serde(default)]
    pub grasps: GraspStats,
    /// Wall time of the evaluation, seconds.
    pub wall_s: f64,
    /// Every step of every episode, in order (`explorllm eval --trace FILE`
    /// writes them); not part of the JSON line.
    #[serde(skip)]
    pub trace: Vec<StepTrace>,
}

/// One evaluation step as the harness saw it: what the agent (or policy)
/// chose, where it acted and what the simulator said. It takes a failed
/// episode apart: which object was picked, how far the residual moved off
/// the detected centre, whether the suction held.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepTrace {
    /// Episode index, from 0 (its scene is `derive_seed(seed, "eval-episode", episode)`).
    pub episode: u32,
    /// Step within the episode, from 0.
    pub step: u32,
    /// The planner's SH command being executed (Socratic Models, Inner Monologue).
    pub command: Option<String>,
    /// Label of the slot the goal says to pick (SH, or a planner's command);
    /// `None` on the LH instruction, which names no letter.
    pub goal_pick: Option<String>,
    /// Label of the slot the goal says to place in.
    pub goal_place: Option<String>,
    /// Pick or place.
    pub primitive: Primitive,
    /// The object slot acted on.
    pub object: u32,
    /// That slot's label, e.g. `"blue letter O"` (as the detector named it).
    pub label: String,
    /// Residual from the slot's detected centre, pixels `[x, y]`.
    pub residual_px: [f32; 2],
    /// Where the simulator acted, image pixels `[x, y]`.
    pub position_px: [f32; 2],
    /// Reward of the step.
    pub reward: f32,
    /// The simulator's error class of the step.
    pub error: StepError,
    /// The pick attached a letter.
    pub attached: bool,
    /// The share of the suction footprint on the object (picks).
    pub suction_fraction: Option<f64>,
    /// The episode succeeded with this step.
    pub success: bool,
}

impl StepTrace {
    fn new(
        episode: u32,
        step: u32,
        command: Option<&str>,
        env: &Env,
        s: &crate::env::EnvStep,
    ) -> Self {
        let d = &s.decoded;
        let r = &s.result;
        let label = |slot: Option<u32>| {
            slot.and_then(|i| env.perceived().objects.get(i as usize))
                .map(|o| o.label.clone())
        };
        StepTrace {
            episode,
            step,
            command: command.map(str::to_string),
            goal_pick: label(env.goal().pick),
            goal_place: label(env.goal().place),
            primitive: d.primitive,
            object: d.object,
            label: label(Some(d.object)).unwrap_or_default(),
            residual_px: [d.residual.x, d.residual.y],
            position_px: [d.sim.position.x, d.sim.position.y],
            reward: r.reward,
            error: r.info.error,
            attached: r.info.attached,
            suction_fraction: r
                .info
                .metrics
                .iter()
                .find(|m| m.name == "suction_fraction")
                .map(|m| m.value),
            success: r.info.success,
        }
    }
}

/// How the picks of an evaluation went.
///
/// A pick is a *retry* when the last pick before it in the same episode, and
/// under the same planner command, did not attach, and a *first attempt*
/// otherwise (the episode's first pick, the first after a letter was held,
/// or the first pick of a planner's next command, whose goal is another
/// letter or bowl). A re-planned command that repeats the one that missed
/// (Inner Monologue) continues its retries. With a deterministic actor and
/// detector a missed pick changes nothing in the scene, so the next
/// observation is the same and so is the action: `retries_same_pixel` counts
/// those, and the success of the mode is then bounded by its first attempts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct GraspStats {
    /// Picks that were first attempts.
    pub first_attempts: u32,
    /// Of those, picks that attached a letter.
    pub first_attempts_held: u32,
    /// Picks that followed a missed pick.
    pub retries: u32,
    /// Of those, picks that attached a letter.
    pub retries_held: u32,
    /// Retries that acted at exactly the pixel of the missed pick before them.
    pub retries_same_pixel: u32,
}

impl GraspStats {
    /// Counts the picks of `trace` (steps in episode order, as
    /// [`EvalReport::trace`] holds them).
    pub fn from_trace(trace: &[StepTrace]) -> Self {
        let mut g = GraspStats::default();
        // The last pick of the current episode: (episode, command, attached,
        // pixel).
        let mut last: Option<(u32, Option<&str>, bool, [f32; 2])> = None;
        for t in trace.iter().filter(|t| t.primitive == Primitive::Pick) {
            match last {
                Some((ep, cmd, false, px)) if ep == t.episode && cmd == t.command.as_deref() => {
                    g.retries += 1;
                    g.retries_held += u32::from(t.attached);
                    g.retries_same_pixel += u32::from(px == t.position_px);
                }
                _ => {
                    g.first_attempts += 1;
                    g.first_attempts_held += u32::from(t.attached);
                }
            }
            last = Some((t.episode, t.command.as_deref(), t.attached, t.position_px));
        }
        g
    }

    /// Share of first attempts that attached (0 when there were none).
    pub fn first_attempt_hold_rate(&self) -> f64 {
        ratio(self.first_attempts_held, self.first_attempts)
    }

    /// Share of retries that attached (0 when there were none).
    pub fn retry_hold_rate(&self) -> f64 {
        ratio(self.retries_held, self.retries)
    }

    /// Share of retries at the missed pick's pixel (0 when there were none).
    pub fn retry_same_pixel_share(&self) -> f64 {
        ratio(self.retries_same_pixel, self.retries)
    }
}

fn ratio(a: u32, b: u32) -> f64 {
    if b == 0 {
        0.0
    } else {
        f64::from(a) / f64::from(b)
    }
}

/// Evaluation episodes that named one letter first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LetterOutcome {
    /// The letter, e.g. `O`.
    pub letter: String,
    /// Episodes whose instruction named it first.
    pub episodes: u32,
    /// Their success rate.
    pub success_rate: f64,
}

impl EvalReport {
    /// A Markdown table of this report, and a line on its picks.
    pub fn markdown(&self) -> String {
        let g = &self.grasps;
        let table = format!(
            "| method | task | init | colours | letters | detector | episodes | success | low-level err | high-level err | mean return |\n\
             |---|---|---|---|---|---|---|---|---|---|---|\n\
             | {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.3} |\n",
            if self.stochastic {
                format!("{} (sampled)", self.method)
            } else {
                self.method.clone()
            },
            self.task.to_uppercase(),
            self.init.to_uppercase(),
            self.colors,
            self.letters,
            self.detector,
            self.episodes,
            self.success_rate,
            self.low_level_error_rate,
            self.high_level_error_rate,
            self.mean_return
        );
        let sim = if self.sim_settings.is_empty() {
            String::new()
        } else {
            let kv: Vec<String> = self
                .sim_settings
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            format!("Simulator settings over the run's: {}.\n", kv.join(", "))
        };
        format!(
            "{table}\n{sim}Picks: {} first attempts, {:.2} held; {} retries after a missed pick, \
             {:.2} held, {:.2} at the missed pixel.\n",
            g.first_attempts,
            g.first_attempt_hold_rate(),
            g.retries,
            g.retry_hold_rate(),
            g.retry_same_pixel_share()
        )
    }
}

/// The parts an evaluation may need besides the environment.
pub struct Actors<'a> {
    /// The learner (agent, socratic, inner-monologue).
    pub learner: Option<&'a mut (dyn Algorithm + 'static)>,
    /// The exploration policy (cap).
    pub policy: Option<&'a mut (dyn ExplorationPolicy + 'static)>,
    /// The planner (socratic, inner-monologue).
    pub planner: Option<&'a mut (dyn Planner + 'static)>,
}

fn task_str(t: &TaskConfig) -> [String; 4] {
    let s = |x: explorllm_api::Split| match x {
        explorllm_api::Split::Seen => "seen",
        explorllm_api::Split::Unseen => "unseen",
    };
    [
        match t.task {
            TaskKind::ShortHorizon => "sh",
            TaskKind::LongHorizon => "lh",
        }
        .into(),
        match t.init {
            explorllm_api::InitMode::NoOverlap => "no",
            explorllm_api::InitMode::AllowOverlap => "ao",
        }
        .into(),
        s(t.colors).into(),
        s(t.letters).into(),
    ]
}

/// Runs `spec.episodes` episodes of `method` and aggregates them.
pub fn evaluate(
    method: Method,
    env: &mut Env,
    actors: Actors<'_>,
    spec: &EvalSpec,
    method_name: &str,
    detector: &str,
) -> Result<EvalReport> {
    let t0 = Instant::now();
    env.set_task(spec.task.clone());
    let Actors {
        mut learner,
        mut policy,
        mut planner,
    } = actors;
    let need = |what: &str| {
        Error::Usage(format!(
            "evaluation mode `{}` needs {what}",
            method.as_str()
        ))
    };
    if matches!(method, Method::Socratic | Method::InnerMonologue)
        && spec.task.task != TaskKind::LongHorizon
    {
        return Err(Error::Usage(format!(
            "`{}` splits the long-horizon instruction; run it with --task lh",
            method.as_str()
        )));
    }
    let mut rng = stream(spec.seed, "eval-cap");
    let mut repairs = RepairCounts::default();
    let mut faults = 0u64;
    let mut outcomes = Vec::with_capacity(spec.episodes as usize);
    let mut first_letters = Vec::with_capacity(spec.episodes as usize);
    let mut trace = Vec::new();
    for k in 0..spec.episodes {
        env.reset(derive_seed(spec.seed, "eval-episode", u64::from(k)))?;
        first_letters.push(
            env.goal()
                .pick
                .and_then(|i| env.perceived().objects.get(i as usize))
                .map(|o| o.name.clone()),
        );
        let mut o = EpisodeOutcome::default();
        let max = spec.task.max_steps;
        let record = |o: &mut EpisodeOutcome, r: &explorllm_api::StepResult| {
            o.steps += 1;
            o.ret += f64::from(r.reward);
            o.success |= r.info.success;
            match r.info.error {
                StepError::LowLevel => o.low_level_errors += 1,
                StepError::HighLevel => o.high_level_errors += 1,
                StepError::None => {}
            }
            r.terminated || r.truncated
        };
        match method {
            Method::Agent => {
                let l = learner
                    .as_deref_mut()
                    .ok_or_else(|| need("a learner checkpoint"))?;
                let mut missed = false;
                while o.steps < max {
                    let sample = spec.stochastic || (spec.sample_after_miss && missed);
                    let a = l
                        .act(&env.perceived().agent, !sample)
                        .map_err(|e| Error::plugin("learner.act (evaluation)", e))?;
                    let s = env.step(&a)?;
                    let t = StepTrace::new(k, o.steps, None, env, &s);
                    missed = t.primitive == Primitive::Pick && !t.attached;
                    trace.push(t);
                    if record(&mut o, &s.result) {
                        break;
                    }
                }
            }
            Method::Cap => {
                let p = policy
                    .as_deref_mut()
                    .ok_or_else(|| need("an exploration policy"))?;
                while o.steps < max {
                    let state = env.policy_state();
                    let a = match exploration_action(
                        p,
                        env.perception(),
                        env.perceived(),
                        &state,
                        &mut rng,
                        &mut repairs,
                    ) {
                        Ok((_, a)) => a,
                        Err(_) => {
                            // A failed policy call ends the episode as a failure.
                            faults += 1;
                            o.high_level_errors += 1;
                            break;
                        }
                    };
                    let s = env.step(&a)?;
                    trace.push(StepTrace::new(k, o.steps, None, env, &s));
                    if record(&mut o, &s.result) {
                        break;
                    }
                }
            }
            Method::Socratic | Method::InnerMonologue => {
                let l = learner
                    .as_deref_mut()
                    .ok_or_else(|| need("a short-horizon agent checkpoint"))?;
                let pl = planner.as_deref_mut().ok_or_else(|| need("a planner"))?;
                let instruction = env.observation().instruction.clone();
                let n = env.perceived().objects.len();
                let mut queue: std::collections::VecDeque<String> = pl
                    .plan(&instruction, &env.perceived().objects, &vec![false; n])
                    .map_err(|e| Error::plugin("planner.plan", e))?
                    .into();
                let mut done = false;
                let mut replans = 0;
                let mut missed = false;
                while !done && o.steps < max {
                    let Some(cmd) = queue.pop_front() else {
                        if method == Method::InnerMonologue && replans < max {
                            replans += 1;
                            let placed = env.placed_letters();
                            queue = pl
                                .plan(&instruction, &env.perceived().objects, &placed)
                                .map_err(|e| Error::plugin("planner.plan (re-plan)", e))?
                                .into();
                            if queue.is_empty() {
                                break;
                            }
                            continue;
                        }
                        break;
                    };
                    let goal = env.interpret(&cmd)?;
                    env.set_goal(goal);
                    for _ in 0..spec.steps_per_command {
                        if o.steps >= max {
                            break;
                        }
                        let sample = spec.stochastic || (spec.sample_after_miss && missed);
                        let a = l
                            .act(&env.perceived().agent, !sample)
                            .map_err(|e| Error::plugin("learner.act (evaluation)", e))?;
                        let s = env.step(&a)?;
                        let t = StepTrace::new(k, o.steps, Some(&cmd), env, &s);
                        missed = t.primitive == Primitive::Pick && !t.attached;
                        trace.push(t);
                        if record(&mut o, &s.result) {
                            done = true;
                            break;
                        }
                        if s.decoded.primitive == Primitive::Place {
                            break;
                        }
                    }
                    if method == Method::InnerMonologue && !done {
                        let ok = match (goal.pick, goal.place) {
                            (Some(p), Some(q)) => env.letter_in_bowl(p, q),
                            _ => false,
                        };
                        if !ok {
                            replans += 1;
                            let placed = env.placed_letters();
                            queue = pl
                                .plan(&instruction, &env.perceived().objects, &placed)
                                .map_err(|e| Error::plugin("planner.plan (re-plan)", e))?
                                .into();
                        }
                    }
                }
            }
        }
        outcomes.push(o);
    }
    let n = outcomes.len().max(1) as f64;
    let rate =
        |f: &dyn Fn(&EpisodeOutcome) -> bool| outcomes.iter().filter(|o| f(o)).count() as f64 / n;
    let [task, init, colors, letters] = task_str(&spec.task);
    let mut by_letter: std::collections::BTreeMap<String, (u32, u32)> = Default::default();
    for (o, l) in outcomes.iter().zip(&first_letters) {
        if let Some(l) = l {
            let e = by_letter.entry(l.clone()).or_default();
            e.0 += 1;
            e.1 += u32::from(o.success);
        }
    }
    let per_letter = by_letter
        .into_iter()
        .map(|(letter, (n, ok))| LetterOutcome {
            letter,
            episodes: n,
            success_rate: f64::from(ok) / f64::from(n),
        })
        .collect();
    Ok(EvalReport {
        method: method_name.to_string(),
        mode: method,
        task,
        init,
        colors,
        letters,
        detector: detector.to_string(),
        episodes: spec.episodes,
        success_rate: rate(&|o| o.success),
        low_level_error_rate: rate(&|o| !o.success && o.low_level_errors > 0),
        high_level_error_rate: rate(&|o| {
            !o.success && o.low_level_errors == 0 && o.high_level_errors > 0
        }),
        mean_return: outcomes.iter().map(|o| o.ret).sum::<f64>() / n,
        mean_steps: outcomes.iter().map(|o| f64::from(o.steps)).sum::<f64>() / n,
        policy_faults: faults,
        map_repairs: repairs.repaired(),
        eval_seed: spec.seed,
        checkpoint: None,
        train_step: None,
        epsilon: None,
        train_seed: None,
        per_letter,
        stochastic: spec.stochastic && method != Method::Cap,
        sample_after_miss: spec.sample_after_miss && method != Method::Cap,
        critic_grid: None,
        critic_samples: None,
        sim_settings: toml::Table::new(),
        policy: None,
        grasps: GraspStats::from_trace(&trace),
        wall_s: t0.elapsed().as_secs_f64(),
        trace,
    })
}

/// Which detector `explorllm eval --detector` means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DetectorChoice {
    /// The config's training detector (`[detector]`: ground truth, with its noise).
    Gt,
    /// The config's evaluation detector (`[eval.detector]`: the pixel detector).
    Pixel,
}

/// One `explorllm eval` request.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalRequest {
    /// The method.
    pub method: Method,
    /// The task to evaluate on.
    pub task: crate::config::TaskName,
    /// NO or AO.
    pub init: crate::config::InitName,
    /// Colour split.
    pub colors: crate::config::SplitName,
    /// Letter split.
    pub letters: crate::config::SplitName,
    /// Episodes.
    pub episodes: u32,
    /// Detector.
    pub detector: DetectorChoice,
    /// Seed of the evaluation episodes.
    pub seed: u64,
    /// Step cap; `None` = the config's evaluation cap for the task.
    pub max_steps: Option<u32>,
    /// Sample the learner's actions instead of taking the mode.
    pub stochastic: bool,
    /// The mode, but sample right after a missed pick (not with `cap`; see
    /// [`EvalSpec::sample_after_miss`]).
    pub sample_after_miss: bool,
    /// Take the residual from the critic over an `N × N` grid instead of the
    /// actor's mean (built-in SAC only; see [`crate::critic_select`]).
    pub critic_grid: Option<u32>,
    /// Take the residual from the critic among this many samples of the
    /// actor's residual and its mode (built-in SAC only; see
    /// [`crate::critic_select`]). Not with `critic_grid`.
    pub critic_samples: Option<u32>,
    /// Simulator settings for this evaluation only, set over the run
    /// config's `[sim.settings]` key by key (e.g. camera noise:
    /// `depth_noise_m`, `colour_noise`); the simulator refuses a key it does
    /// not know. Empty: the run's own simulator. Training is not affected.
    pub sim_settings: toml::Table,
    /// The exploration policy plugin for this evaluation, in place of the
    /// run config's `[policy]` plugin (its settings kept); `None`: the
    /// run's own. A kept agent's config names its policy by the absolute
    /// path it had where it was trained; on another machine CaP and the
    /// planners' fallbacks need it pointed at a policy there. A relative
    /// `wasm:` path is used as given (relative to the working directory).
    pub policy: Option<crate::plugins::PluginSpec>,
}

/// Where `eval` reads its agent and config from.
pub enum EvalSource<'a> {
    /// A checkpoint folder, or a run folder (its final or latest checkpoint).
    Checkpoint(&'a std::path::Path),
    /// A config file only (CaP needs no learner).
    Config(&'a std::path::Path),
}

/// The flags of `req` that do not go together, refused before any config
/// or plugin is loaded.
fn check_flags(req: &EvalRequest) -> Result<()> {
    if req.sample_after_miss
        && (req.method == Method::Cap
            || req.stochastic
            || req.critic_grid.is_some()
            || req.critic_samples.is_some())
    {
        return Err(Error::Usage(
            "--sample-after-miss samples the agent's own actor after a missed pick and takes \
             its mode otherwise: it goes with the agent, socratic and inner-monologue modes \
             (not cap), without --stochastic, --critic-grid or --critic-samples"
                .into(),
        ));
    }
    if req.critic_grid.is_some() || req.critic_samples.is_some() {
        if req.method == Method::Cap || req.stochastic {
            return Err(Error::Usage(
                "--critic-grid and --critic-samples choose the learner's residual \
                 deterministically: they go with the agent, socratic and inner-monologue modes, \
                 without --stochastic"
                    .into(),
            ));
        }
        if req.critic_grid.is_some() && req.critic_samples.is_some() {
            return Err(Error::Usage(
                "--critic-grid and --critic-samples are two candidate sets for the critic: pass one"
                    .into(),
            ));
        }
    }
    if let Some(g) = req.critic_grid {
        crate::critic_select::check_grid(g).map_err(|e| Error::Usage(format!("--critic-{e}")))?;
    }
    if req.critic_samples == Some(0) {
        return Err(Error::Usage("--critic-samples must be at least 1".into()));
    }
    Ok(())
}

/// Evaluates a checkpoint (or, for CaP, just a config's policy).
pub fn eval_request(
    source: EvalSource<'_>,
    registry: &crate::plugins::Registry,
    req: &EvalRequest,
) -> Result<EvalReport> {
    use crate::checkpoint;
    use crate::config::ExperimentConfig;
    use crate::train::{LoopState, build_env, build_learner, method_name};
    check_flags(req)?;
    let (config, config_path, loaded) = match source {
        EvalSource::Checkpoint(p) => {
            let dir = checkpoint::resolve(p)?;
            let c: checkpoint::Loaded<LoopState> = checkpoint::load(&dir)?;
            let path = dir.join(checkpoint::CONFIG_FILE);
            let config = ExperimentConfig::parse(&c.config_toml, &path)?;
            (config, path, Some(c))
        }
        EvalSource::Config(p) => (ExperimentConfig::load(p)?, p.to_path_buf(), None),
    };
    // The run's own evaluation settings first, then this command's.
    let mut config = config.for_evaluation();
    override_sim_settings(&mut config, &req.sim_settings);
    if let Some(p) = &req.policy {
        config.policy.plugin = p.clone();
    }
    let detector = match req.detector {
        DetectorChoice::Gt => config.detector.clone(),
        DetectorChoice::Pixel => config.eval.detector.clone().ok_or_else(|| {
            Error::Usage(
                "--detector pixel needs an [eval.detector] section in the run's config".into(),
            )
        })?,
    };
    // Every plugin this evaluation uses, created once before any episode.
    crate::preflight::check(
        &config,
        &config_path,
        registry,
        &crate::preflight::eval_slots(req.method, req.detector),
    )
    .map_err(|e| name_override(e, req))?;
    let task = explorllm_api::TaskConfig {
        task: req.task.kind(),
        init: req.init.mode(),
        colors: req.colors.split(),
        letters: req.letters.split(),
        max_steps: req
            .max_steps
            .unwrap_or_else(|| config.task.eval_steps(req.task)),
    };
    let mut env = build_env(&config, registry, task.clone(), &detector)?;
    let spec = EvalSpec {
        task,
        episodes: req.episodes,
        seed: req.seed,
        steps_per_command: config.planner.steps_per_command,
        stochastic: req.stochastic,
        sample_after_miss: req.sample_after_miss,
    };
    let mut learner: Option<Box<dyn explorllm_api::Algorithm>> = None;
    if req.method != Method::Cap {
        let c = loaded.as_ref().ok_or_else(|| {
            Error::Usage(format!(
                "mode `{}` needs a checkpoint, not a config file",
                req.method.as_str()
            ))
        })?;
        learner = Some(match (req.critic_grid, req.critic_samples) {
            (Some(g), _) => {
                let sac = crate::qmap::trained_sac(&config, c, "--critic-grid")?;
                Box::new(crate::critic_select::CriticResidual::new(sac, g).map_err(Error::Usage)?)
            }
            (None, Some(n)) => {
                let sac = crate::qmap::trained_sac(&config, c, "--critic-samples")?;
                Box::new(
                    crate::critic_select::CriticResidual::from_samples(sac, n)
                        .map_err(Error::Usage)?,
                )
            }
            (None, None) => {
                let mut l = build_learner(&config, registry)?;
                l.load_state(&c.learner).map_err(|e| {
                    Error::plugin(format!("learner.load_state from {}", c.dir.display()), e)
                })?;
                l
            }
        });
    }
    let mut policy = if req.method == Method::Cap {
        Some(registry.policy(&config.policy.plugin, &config.policy.settings_text(&[]))?)
    } else {
        None
    };
    let mut planner = if matches!(req.method, Method::Socratic | Method::InnerMonologue) {
        Some(registry.planner(&config.planner.plugin)?)
    } else {
        None
    };
    let mut name = match req.method {
        Method::Agent => method_name(config.train.epsilon),
        Method::Cap => "CaP".to_string(),
        // The SH agent's ε in the name, so that a sweep's agents get a row each.
        Method::Socratic => format!("Socratic Models + {}", method_name(config.train.epsilon)),
        Method::InnerMonologue => {
            format!("Inner Monologue + {}", method_name(config.train.epsilon))
        }
    };
    // Every mode that acts through the learner says where its residual came from.
    if let Some(g) = req.critic_grid {
        name.push_str(&format!(" + critic residual ({g}²)"));
    }
    if let Some(n) = req.critic_samples {
        name.push_str(&format!(" + critic over {n} actor samples"));
    }
    if req.sample_after_miss {
        name.push_str(" + sampled after a missed pick");
    }
    let mut rep = evaluate(
        req.method,
        &mut env,
        Actors {
            learner: learner.as_deref_mut(),
            policy: policy.as_deref_mut(),
            planner: planner.as_deref_mut(),
        },
        &spec,
        &name,
        &detector.plugin.to_string(),
    )?;
    if let Some(c) = &loaded
        && req.method != Method::Cap
    {
        rep.checkpoint = Some(c.dir.display().to_string());
        rep.train_step = Some(c.loop_state.step);
        rep.epsilon = Some(config.train.epsilon);
        rep.train_seed = Some(config.train.seed);
    }
    rep.critic_grid = req.critic_grid;
    rep.critic_samples = req.critic_samples;
    let mut set = config.eval.sim_settings.clone();
    set.extend(req.sim_settings.clone());
    rep.sim_settings = set;
    rep.policy = req.policy.as_ref().map(ToString::to_string);
    Ok(rep)
}

/// Sets each of `overrides` over the config's `[sim.settings]`, replacing a
/// key the run set and adding one it left at the simulator's default.
fn override_sim_settings(config: &mut crate::config::ExperimentConfig, overrides: &toml::Table) {
    for (k, v) in overrides {
        config.sim.settings.insert(k.clone(), v.clone());
    }
}

/// A refusal of the simulator's settings when the evaluation set some over
/// them: the error then names `--sim-settings` and its keys rather than the
/// run's config file, which the user did not edit. Other errors pass through.
fn name_sim_override(e: crate::config::ConfigError, overrides: &toml::Table) -> Error {
    use crate::config::ConfigError;
    match e {
        ConfigError::Plugin { path, key, error }
            if !overrides.is_empty()
                && key == format!("{}.settings", crate::preflight::Slot::Sim.section()) =>
        {
            let keys: Vec<&str> = overrides.keys().map(String::as_str).collect();
            Error::Usage(format!(
                "--sim-settings (setting {} over `[sim].settings` of {}): {error}; \
                 fix or drop the key in --sim-settings",
                keys.join(", "),
                path.display()
            ))
        }
        e => e.into(),
    }
}

/// A refusal of a plugin that this command's flags replaced, named by the
/// flag rather than by the run's config file, which the user did not edit:
/// the exploration policy of `--policy`, then the simulator settings of
/// `--sim-settings` ([`name_sim_override`]). Other errors pass through.
fn name_override(e: crate::config::ConfigError, req: &EvalRequest) -> Error {
    use crate::config::ConfigError;
    match (e, &req.policy) {
        (ConfigError::Plugin { key, error, .. }, Some(spec))
            if key.starts_with(crate::preflight::Slot::Policy.section()) =>
        {
            Error::Usage(format!(
                "--policy {spec}: {error}; point it at an exploration policy component \
                 (e.g. wasm:runs/policies/sh/selected.wasm from `explorllm policies generate`)"
            ))
        }
        (e, _) => name_sim_override(e, &req.sim_settings),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pick(episode: u32, step: u32, px: [f32; 2], attached: bool) -> StepTrace {
        StepTrace {
            episode,
            step,
            command: None,
            goal_pick: None,
            goal_place: None,
            primitive: Primitive::Pick,
            object: 0,
            label: "blue letter O".into(),
            residual_px: [0.0, 0.0],
            position_px: px,
            reward: 0.0,
            error: if attached {
                StepError::None
            } else {
                StepError::LowLevel
            },
            attached,
            suction_fraction: None,
            success: false,
        }
    }

    #[test]
    fn grasp_stats_tell_first_attempts_from_retries_and_repeats() {
        let place = |episode, step| StepTrace {
            primitive: Primitive::Place,
            ..pick(episode, step, [9.0, 9.0], false)
        };
        let trace = vec![
            // Episode 0: a miss, the same pixel again, another pixel that
            // holds, a place, then a first attempt that misses.
            pick(0, 0, [10.0, 10.0], false),
            pick(0, 1, [10.0, 10.0], false),
            pick(0, 2, [12.0, 10.0], true),
            place(0, 3),
            pick(0, 4, [50.0, 50.0], false),
            // Episode 1 starts afresh although episode 0 ended on a miss;
            // a place with nothing held does not end the retry.
            pick(1, 0, [50.0, 50.0], false),
            place(1, 1),
            pick(1, 2, [50.0, 50.0], true),
        ];
        let g = GraspStats::from_trace(&trace);
        assert_eq!(
            g,
            GraspStats {
                first_attempts: 3,
                first_attempts_held: 0,
                retries: 3,
                retries_held: 2,
                retries_same_pixel: 2,
            }
        );
        assert_eq!(g.first_attempt_hold_rate(), 0.0);
        assert!((g.retry_hold_rate() - 2.0 / 3.0).abs() < 1e-12);
        assert!((g.retry_same_pixel_share() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(GraspStats::default().retry_hold_rate(), 0.0);
    }

    #[test]
    fn grasp_stats_start_afresh_at_a_planner_command_for_another_goal() {
        let under = |command: &str, t: StepTrace| StepTrace {
            command: Some(command.into()),
            ..t
        };
        let first = "put the blue letter O in the red bowl";
        let second = "put the green letter V in the red bowl";
        let trace = vec![
            // The first command misses twice at one pixel and runs out of
            // steps; the next command's first pick is a first attempt on its
            // own letter, and it misses; that command's next pick, at
            // another pixel, is its retry and holds.
            under(first, pick(0, 0, [10.0, 10.0], false)),
            under(first, pick(0, 1, [10.0, 10.0], false)),
            under(second, pick(0, 2, [30.0, 30.0], false)),
            under(second, pick(0, 3, [31.0, 30.0], true)),
        ];
        assert_eq!(
            GraspStats::from_trace(&trace),
            GraspStats {
                first_attempts: 2,
                first_attempts_held: 0,
                retries: 2,
                retries_held: 1,
                retries_same_pixel: 1,
            }
        );
    }
}
