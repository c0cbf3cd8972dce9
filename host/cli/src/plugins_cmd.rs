//! `explorllm plugins ...` and `explorllm bench plugin`.
// Scaffolding: the foundation work replaces this file.

use std::process::ExitCode;

/// Plugin subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum PluginsCommand {
    /// List built-in plugins and the components found in a plugin folder.
    List,
}

/// Arguments of `explorllm bench plugin`.
#[derive(clap::Args, Debug)]
pub struct BenchPluginArgs {}

pub fn run(_cmd: PluginsCommand) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`plugins` is not built yet")
}

pub fn bench_plugin(_args: BenchPluginArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`bench plugin` is not built yet")
}
