//! `explorllm bench sac`.
// Scaffolding: the SAC work replaces this file.

use std::process::ExitCode;

/// Arguments of `explorllm bench sac`.
#[derive(clap::Args, Debug)]
pub struct BenchSacArgs {}

pub fn bench_sac(_args: BenchSacArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`bench sac` is not built yet")
}
