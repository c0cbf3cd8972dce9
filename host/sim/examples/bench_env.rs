//! The environment benchmark without the CLI (same code as `explorllm bench env`).
//!
//! ```text
//! cargo run -p explorllm-sim --release --example bench_env -- [STEPS] [ENVS] [sh|lh]
//! ```

use explorllm_api::{InitMode, TaskKind};
use explorllm_sim::SimSettings;
use explorllm_sim::bench::{BenchConfig, run};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let steps = args.next().map(|s| s.parse()).transpose()?.unwrap_or(500);
    let envs = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2);
    let task = match args.next().as_deref() {
        Some("lh") => TaskKind::LongHorizon,
        _ => TaskKind::ShortHorizon,
    };
    let report = run(&BenchConfig {
        task,
        init: InitMode::NoOverlap,
        steps,
        envs,
        seed: 0,
        settings: SimSettings::default(),
    })?;
    println!("{report:?}");
    Ok(())
}
