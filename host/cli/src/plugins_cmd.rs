//! `explorllm plugins check|list` and `explorllm bench plugin`.

use anyhow::{Context, Result};
use explorllm_runtime::conformance::{self, info_of};
use explorllm_runtime::{PluginHost, SandboxLimits, plugins_build};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Plugin subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum PluginsCommand {
    /// Load a component, make one smoke call of each export under the
    /// sandbox limits, and print its kind, version, imports and a verdict.
    /// Exits non-zero, with a one-line reason, when the plugin is refused.
    Check {
        /// The component (`.wasm`).
        file: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// List the built-in plugins and the components found in a plugin folder.
    List {
        /// Folder to scan for `.wasm` components (default: the built plugins
        /// of this checkout, plugins/target/wasm32-wasip2/release).
        #[arg(long)]
        dir: Option<PathBuf>,
    },
}

/// Arguments of `explorllm bench plugin`.
#[derive(clap::Args, Debug)]
pub struct BenchPluginArgs {
    /// The exploration-policy component to time (default: the reference
    /// scripted policy, built from plugins/ if needed).
    #[arg(long)]
    wasm: Option<PathBuf>,
    /// Calls timed per export.
    #[arg(long, default_value_t = 2000)]
    iters: usize,
    /// Print only the JSON line.
    #[arg(long)]
    json: bool,
}

/// Runs a `plugins` subcommand.
pub fn run(cmd: PluginsCommand) -> Result<ExitCode> {
    match cmd {
        PluginsCommand::Check { file, json } => check(&file, json),
        PluginsCommand::List { dir } => list(dir),
    }
}

fn check(file: &Path, json: bool) -> Result<ExitCode> {
    let host = PluginHost::new(SandboxLimits::default())?;
    let out = conformance::check_component(&host, file);
    if json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!("file:     {}", out.file);
        if let Some(r) = &out.report {
            println!("kind:     {}", r.kind);
            println!("wit:      explorllm:plugin@{}", r.wit_version);
            println!("imports:  {}", r.imports.join(", "));
        }
        if let Some(p) = &out.plugin {
            println!("plugin:   {} {} — {}", p.name, p.version, p.description);
        }
        for c in &out.calls {
            println!("  {:<11} {}", c.export, c.summary);
        }
        match &out.reason {
            None => println!("verdict:  ok"),
            Some(reason) => println!(
                "verdict:  refused [{}]: {reason}",
                out.limit.as_deref().unwrap_or("error")
            ),
        }
    }
    Ok(if out.ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn list(dir: Option<PathBuf>) -> Result<ExitCode> {
    // The registry of the method crate holds the built-ins (`builtin:NAME`).
    let registry = explorllm::plugins::Registry::with_builtins();
    println!("built in (use as builtin:NAME):");
    for (kind, names) in registry.builtin_names() {
        println!(
            "  {kind:<20} {}",
            if names.is_empty() {
                "-".to_string()
            } else {
                names.join(", ")
            }
        );
    }
    let dir = dir.unwrap_or_else(plugins_build::wasm_dir);
    println!("components in {}:", dir.display());
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "wasm"))
            .collect(),
        Err(e) => {
            println!("  (cannot read the folder: {e}; build the plugins with scripts/main.sh)");
            return Ok(ExitCode::SUCCESS);
        }
    };
    files.sort();
    let host = PluginHost::new(SandboxLimits::default())?;
    for file in files {
        let name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        match host.open(&file) {
            Ok(plugin) => {
                let info = info_of(&plugin);
                println!(
                    "  wasm:{name:<30} {:<19} {} {} — {}",
                    plugin.kind().to_string(),
                    info.name,
                    info.version,
                    info.description
                );
            }
            Err(e) => println!(
                "  wasm:{name:<30} refused [{}]",
                e.limit().map_or("error", |l| l.as_str())
            ),
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Times guarded calls into an exploration-policy component.
pub fn bench_plugin(args: BenchPluginArgs) -> Result<ExitCode> {
    let file = match args.wasm {
        Some(f) => f,
        None => {
            plugins_build::ensure_built().context("building the reference plugins")?;
            plugins_build::artifact("policy-scripted")
        }
    };
    let b = explorllm_runtime::bench::bench_policy(&file, args.iters)?;
    if !args.json {
        println!("plugin:      {}", b.plugin);
        println!(
            "high-level:  median {:.2} µs, p90 {:.2} µs over {} calls ({} objects, {} fuel); budget {} µs",
            b.high_level_median_us,
            b.high_level_p90_us,
            b.iters,
            b.objects,
            b.high_level_fuel,
            b.high_level_budget_us
        );
        println!(
            "low-level:   median {:.2} µs, p90 {:.2} µs over {} calls ({side}x{side} map, {} fuel); budget {} µs",
            b.low_level_median_us,
            b.low_level_p90_us,
            b.iters,
            b.low_level_fuel,
            b.low_level_budget_us,
            side = b.crop,
        );
    }
    println!("{}", serde_json::to_string(&b)?);
    Ok(ExitCode::SUCCESS)
}
