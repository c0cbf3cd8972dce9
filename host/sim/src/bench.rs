//! The environment benchmark behind `explorllm bench env`: random pick and
//! place actions on object centres, each step timed from the action to the
//! rendered next observation (RGB-D frame and mask).

use crate::batch::TabletopBatch;
use crate::config::SimSettings;
use crate::error::SimError;
use crate::tabletop::RapierTabletop;
use explorllm_api::{InitMode, Primitive, SimAction, SimObservation, Split, TaskConfig, TaskKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::time::Instant;

/// What to run.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// Short or long horizon.
    pub task: TaskKind,
    /// NO or AO start.
    pub init: InitMode,
    /// Steps timed on the single environment, and per environment in the batch.
    pub steps: usize,
    /// Environments in the batch (each on its own worker thread).
    pub envs: usize,
    /// Seed of the first episode and of the action choice.
    pub seed: u64,
    /// Simulator settings.
    pub settings: SimSettings,
}

/// What was measured. The first five fields are the JSON line.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Median step time, one environment on one thread, milliseconds.
    pub median_step_ms: f64,
    /// 95th percentile step time, one environment on one thread, milliseconds.
    pub p95_step_ms: f64,
    /// Median reset time (scene build + settle + first frame), milliseconds.
    pub reset_ms: f64,
    /// Steps per second of the batch of `batch_envs` environments on `batch_threads` threads.
    pub steps_per_s: f64,
    /// Peak resident memory of the process, MiB (Linux `VmHWM`; 0 elsewhere).
    pub peak_rss_mb: f64,
    /// Steps per second of the single environment (including its resets).
    pub single_steps_per_s: f64,
    /// Environments in the batch.
    pub batch_envs: usize,
    /// Worker threads of the batch.
    pub batch_threads: usize,
    /// Mean physics substeps per step (single environment).
    pub mean_substeps: f64,
    /// Steps timed on the single environment.
    pub steps: usize,
}

/// Picks a random letter's centre with an empty cup, a random bowl's centre when holding.
fn random_action(rng: &mut ChaCha8Rng, obs: &SimObservation) -> SimAction {
    let (primitive, i) = match obs.holding {
        None => (Primitive::Pick, rng.random_range(0..3)),
        Some(_) => (Primitive::Place, 3 + rng.random_range(0..3)),
    };
    SimAction {
        primitive,
        position: obs.objects[i].centre,
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k]
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(0.0)
}

/// Runs the benchmark.
pub fn run(cfg: &BenchConfig) -> Result<BenchReport, SimError> {
    let task = TaskConfig {
        task: cfg.task,
        init: cfg.init,
        colors: Split::Seen,
        letters: Split::Seen,
        max_steps: crate::task::default_max_steps(cfg.task, false),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);

    // Single environment, this thread.
    let mut sim = RapierTabletop::with_settings(cfg.settings.clone())?;
    let mut seed = cfg.seed;
    let mut resets = Vec::new();
    let t = Instant::now();
    let mut obs = sim.reset_episode(seed, &task)?;
    resets.push(t.elapsed().as_secs_f64() * 1e3);
    let mut steps = Vec::with_capacity(cfg.steps);
    let mut substeps = 0.0;
    let wall = Instant::now();
    for _ in 0..cfg.steps {
        let a = random_action(&mut rng, &obs);
        let t = Instant::now();
        let r = sim.step_episode(&a)?;
        steps.push(t.elapsed().as_secs_f64() * 1e3);
        substeps += r
            .info
            .metrics
            .iter()
            .find(|m| m.name == "substeps")
            .map(|m| m.value)
            .unwrap_or(0.0);
        obs = r.observation;
        if r.terminated || r.truncated {
            seed += 1;
            let t = Instant::now();
            obs = sim.reset_episode(seed, &task)?;
            resets.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    let single_wall = wall.elapsed().as_secs_f64();
    // Enough resets for a stable median even when episodes are long.
    while resets.len() < 30 {
        seed += 1;
        let t = Instant::now();
        sim.reset_episode(seed, &task)?;
        resets.push(t.elapsed().as_secs_f64() * 1e3);
    }
    steps.sort_by(f64::total_cmp);
    resets.sort_by(f64::total_cmp);

    // The batch: one worker thread per environment.
    let n = cfg.envs.max(1);
    let mut batch = TabletopBatch::new(n, n, &cfg.settings)?;
    let seeds: Vec<u64> = (0..n as u64).map(|k| cfg.seed + 1000 * (k + 1)).collect();
    let mut next_seed: Vec<u64> = seeds.clone();
    let mut obs: Vec<SimObservation> = batch
        .reset_all(&seeds, &task)
        .into_iter()
        .collect::<Result<_, _>>()?;
    let wall = Instant::now();
    for _ in 0..cfg.steps {
        let actions: Vec<SimAction> = obs.iter().map(|o| random_action(&mut rng, o)).collect();
        let results = batch.step_all(&actions);
        for (k, r) in results.into_iter().enumerate() {
            let r = r?;
            obs[k] = r.observation;
            if r.terminated || r.truncated {
                next_seed[k] += 1;
                obs[k] = batch.reset_one(k, next_seed[k], &task)?;
            }
        }
    }
    let batch_wall = wall.elapsed().as_secs_f64();

    Ok(BenchReport {
        median_step_ms: percentile(&steps, 0.5),
        p95_step_ms: percentile(&steps, 0.95),
        reset_ms: percentile(&resets, 0.5),
        steps_per_s: (n * cfg.steps) as f64 / batch_wall.max(1e-9),
        peak_rss_mb: peak_rss_mb(),
        single_steps_per_s: cfg.steps as f64 / single_wall.max(1e-9),
        batch_envs: n,
        batch_threads: n,
        mean_substeps: substeps / cfg.steps.max(1) as f64,
        steps: cfg.steps,
    })
}
