//! SAC with an MLP policy on the native `Pendulum-v1` (same dynamics as
//! gymnasium's), with RL Zoo's hyperparameters; prints the learning curve
//! (mean return of 5 deterministic episodes every `EVERY` steps) as JSON.
//!
//! Run: `cargo run --release -p explorllm-rl --example pendulum -- [STEPS] [EVERY] [SEED]`

use explorllm_rl::Sac;
use explorllm_rl::tasks::{self, Pendulum};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let steps: usize = args
        .next()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(20_000);
    let every: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2_000);
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0);
    let mut sac = Sac::new(tasks::pendulum_config(), seed)?;
    let t = Instant::now();
    let curve = tasks::train(&mut sac, &mut Pendulum::default(), steps, every, seed)?;
    println!(
        "{}",
        serde_json::json!({"seed": seed, "wall_s": t.elapsed().as_secs_f64(), "curve": curve})
    );
    Ok(())
}
