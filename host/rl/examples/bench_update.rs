//! Times SAC updates of the paper network on random data.
//!
//! Run: `cargo run --release -p explorllm-rl --example bench_update -- [UPDATES] [THREADS]`

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let updates: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(20);
    let threads: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let spec = explorllm_rl::bench::BenchSpec {
        updates,
        ..Default::default()
    };
    let r = pool.install(|| explorllm_rl::bench::run(&spec))?;
    println!("{}", serde_json::to_string(&r)?);
    Ok(())
}
