//! `explorllm render` and `explorllm bench env`.
// Scaffolding: the simulator work replaces this file.

use std::process::ExitCode;

/// Arguments of `explorllm render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {}

/// Arguments of `explorllm bench env`.
#[derive(clap::Args, Debug)]
pub struct BenchEnvArgs {}

pub fn render(_args: RenderArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`render` is not built yet")
}

pub fn bench_env(_args: BenchEnvArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`bench env` is not built yet")
}
