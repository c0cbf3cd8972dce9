//! `explorllm bench sac`: SAC gradient updates of the full paper network
//! (attention encoder, twin critics, target, batch 256) on random data of
//! the real shapes.

use std::process::ExitCode;

/// Arguments of `explorllm bench sac`.
#[derive(clap::Args, Debug)]
pub struct BenchSacArgs {
    /// Minibatch size (the paper's authors: 256).
    #[arg(long, default_value_t = 256)]
    batch: usize,
    /// Gradient updates to time.
    #[arg(long, default_value_t = 50)]
    updates: usize,
    /// Untimed updates first (allocations, caches).
    #[arg(long, default_value_t = 3)]
    warmup: usize,
    /// Random transitions in the replay buffer.
    #[arg(long, default_value_t = 1000)]
    fill: usize,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Seed of the random data and the networks.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Time the paper network with the crop keypoints of
    /// `[algorithm.settings] crop_keypoints` (not the paper's network).
    #[arg(long)]
    keypoints: bool,
    /// Time the learner with the grasp critic of `[algorithm.settings]
    /// grasp_critic_coef` beside it (not the paper's learner).
    #[arg(long)]
    grasp_critic: bool,
    /// Print only the JSON line.
    #[arg(long)]
    json: bool,
}

/// Runs the benchmark; the last line printed is one JSON object.
pub fn bench_sac(args: BenchSacArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(args.batch > 0, "--batch must be at least 1");
    anyhow::ensure!(args.updates > 0, "--updates must be at least 1");
    let spec = explorllm_rl::bench::BenchSpec {
        batch: args.batch,
        updates: args.updates,
        warmup: args.warmup,
        fill: args.fill.max(args.batch),
        seed: args.seed,
        crop_keypoints: args.keypoints,
        grasp_critic: args.grasp_critic,
    };
    let r = explorllm_rl::bench::run_with_threads(args.threads, &spec)?;
    if !args.json {
        let network = match (r.crop_keypoints, r.grasp_critic) {
            (false, false) => "paper network",
            (true, false) => "paper network with crop keypoints",
            (false, true) => "paper network with a grasp critic",
            (true, true) => "paper network with crop keypoints and a grasp critic",
        };
        println!(
            "SAC updates, {network}, batch {}: {:.2} updates/s ({:.1} ms each) on {} threads",
            r.batch, r.updates_per_s, r.ms_per_update, r.threads
        );
        if let Some(cpu) = r.cpu_ms_per_update {
            println!("CPU time per update, all threads: {cpu:.1} ms");
        }
    }
    println!(
        "{}",
        serde_json::json!({
            "updates_per_s": r.updates_per_s,
            "ms_per_update": r.ms_per_update,
            "cpu_ms_per_update": r.cpu_ms_per_update,
            "threads": r.threads,
            "batch": r.batch,
            "updates": r.updates,
            "crop_keypoints": r.crop_keypoints,
            "grasp_critic": r.grasp_critic,
        })
    );
    Ok(ExitCode::SUCCESS)
}
