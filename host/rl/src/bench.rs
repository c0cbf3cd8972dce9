//! The update benchmark behind `explorllm bench sac`: gradient updates of
//! the full paper network on random data of the real shapes.

use crate::error::RlError;
use crate::sac::Sac;
use crate::{PolicyKind, SacConfig};
use explorllm_api::{
    ACTION_DIM, AgentObservation, Algorithm, CROP_CHANNELS, CROP_SIZE, Transition,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::time::Instant;

/// A random observation of the real shapes: random crops, centres and
/// flags, every object present.
pub fn random_observation(rng: &mut ChaCha8Rng, objects: usize) -> AgentObservation {
    let n = objects;
    AgentObservation {
        num_objects: n as u32,
        crop_size: CROP_SIZE as u32,
        crops: (0..n * CROP_SIZE * CROP_SIZE * CROP_CHANNELS)
            .map(|_| rng.random::<f32>())
            .collect(),
        centres: (0..2 * n).map(|_| rng.random::<f32>()).collect(),
        in_hand: (0..n).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect(),
        goal: (0..2 * n)
            .map(|i| if i == 1 || i == 8 { 1.0 } else { 0.0 })
            .collect(),
        index: (0..n).map(|i| i as f32 / (n - 1).max(1) as f32).collect(),
        present: vec![1.0; n],
        missed: Vec::new(),
    }
}

/// Result of [`run`].
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    /// Gradient updates per second.
    pub updates_per_s: f64,
    /// Milliseconds per update.
    pub ms_per_update: f64,
    /// CPU milliseconds per update, all threads of the process together
    /// (Linux `schedstat`; `None` elsewhere). On a loaded machine this moves
    /// less than the wall-clock figures.
    pub cpu_ms_per_update: Option<f64>,
    /// Threads of the rayon pool it ran in.
    pub threads: usize,
    /// Batch size.
    pub batch: usize,
    /// Updates timed.
    pub updates: usize,
    /// Whether the encoders had the crop keypoints ([`SacConfig::crop_keypoints`]).
    pub crop_keypoints: bool,
    /// Whether the learner had a grasp critic ([`SacConfig::grasp_critic_coef`] = 1).
    pub grasp_critic: bool,
}

/// What [`run`] times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BenchSpec {
    /// Minibatch size (the paper's authors: 256).
    pub batch: usize,
    /// Updates timed.
    pub updates: usize,
    /// Untimed updates first.
    pub warmup: usize,
    /// Random transitions in the buffer.
    pub fill: usize,
    /// Seed of the data and the networks.
    pub seed: u64,
    /// The paper network with [`SacConfig::crop_keypoints`] (false: the paper's).
    pub crop_keypoints: bool,
    /// The paper's learner with a grasp critic beside it
    /// ([`SacConfig::grasp_critic_coef`] = 1; false: the paper's).
    pub grasp_critic: bool,
}

impl Default for BenchSpec {
    /// The paper network, batch 256, 50 updates after 3, 1 000 transitions.
    fn default() -> Self {
        BenchSpec {
            batch: 256,
            updates: 50,
            warmup: 3,
            fill: 1000,
            seed: 0,
            crop_keypoints: false,
            grasp_critic: false,
        }
    }
}

/// [`run`] inside a fresh rayon pool of `threads` threads (0 = rayon's default).
pub fn run_with_threads(threads: usize, spec: &BenchSpec) -> Result<BenchResult, RlError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| RlError::Config(format!("cannot start {threads} threads: {e}")))?;
    pool.install(|| run(spec))
}

/// Fills a buffer with `fill` random transitions (10-step episodes), runs
/// `warmup` untimed updates, then times `updates` updates. Run it inside
/// the rayon pool whose size should be reported.
pub fn run(spec: &BenchSpec) -> Result<BenchResult, RlError> {
    let &BenchSpec {
        batch,
        updates,
        warmup,
        fill,
        seed,
        crop_keypoints,
        grasp_critic,
    } = spec;
    let cfg = SacConfig {
        crop_keypoints,
        grasp_critic_coef: if grasp_critic { 1.0 } else { 0.0 },
        policy: PolicyKind::Attention { objects: 6 },
        batch_size: batch,
        buffer_size: fill.max(batch),
        learning_starts: 0,
        ..SacConfig::default()
    };
    let mut sac = Sac::new(cfg, seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // The grasp critic learns from picks only (an empty gripper): with it,
    // every other observation has nothing in hand, as in a pick-and-place
    // run, so that its update does the work it does in training. Without
    // it the data are as they always were.
    let mut drawn = 0usize;
    let mut draw = |rng: &mut ChaCha8Rng| {
        let mut o = random_observation(rng, 6);
        if grasp_critic && drawn.is_multiple_of(2) {
            o.in_hand.iter_mut().for_each(|h| *h = 0.0);
        }
        drawn += 1;
        o
    };
    let mut obs = draw(&mut rng);
    for i in 0..fill {
        let next = draw(&mut rng);
        let t = Transition {
            observation: obs.clone(),
            action: (0..ACTION_DIM)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect(),
            reward: rng.random_range(-0.3..1.0),
            next_observation: next.clone(),
            terminated: i % 10 == 9,
            truncated: false,
        };
        sac.observe(&t).map_err(|e| RlError::Input(e.to_string()))?;
        obs = if i % 10 == 9 { draw(&mut rng) } else { next };
    }
    sac.train(warmup.max(1))?;
    let cpu0 = process_cpu_ns();
    let t0 = Instant::now();
    sac.train(updates)?;
    let dt = t0.elapsed().as_secs_f64();
    let cpu1 = process_cpu_ns();
    Ok(BenchResult {
        updates_per_s: updates as f64 / dt,
        ms_per_update: 1e3 * dt / updates as f64,
        cpu_ms_per_update: cpu0
            .zip(cpu1)
            .map(|(a, b)| b.saturating_sub(a) as f64 / 1e6 / updates as f64),
        threads: rayon::current_num_threads(),
        batch,
        updates,
        crop_keypoints,
        grasp_critic,
    })
}

/// CPU time of every thread of this process so far, in nanoseconds: the
/// first field of each `/proc/self/task/*/schedstat`. `None` where that
/// does not exist (not Linux, or schedstat disabled).
pub fn process_cpu_ns() -> Option<u64> {
    let mut total = 0u64;
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let path = entry.ok()?.path().join("schedstat");
        let text = std::fs::read_to_string(path).ok()?;
        total += text.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}
