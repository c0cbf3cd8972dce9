//! Times guarded calls into the reference exploration policy, without the
//! CLI (so only this crate's dependencies need a release build):
//!
//! ```sh
//! cargo run --release -p explorllm-runtime --example bench_plugin [ITERS]
//! ```
//!
//! Prints one JSON line, the same as `explorllm bench plugin --json`.

fn main() -> anyhow::Result<()> {
    let iters = std::env::args()
        .nth(1)
        .map(|a| a.parse())
        .transpose()?
        .unwrap_or(2000);
    explorllm_runtime::plugins_build::ensure_built()?;
    let path = explorllm_runtime::plugins_build::artifact("policy-scripted");
    let report = explorllm_runtime::bench::bench_policy(&path, iters)?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
