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
    /// List everything a config can name: every built-in (`builtin:NAME`)
    /// and every component (`wasm:PATH`) in the plugin folders, with its
    /// kind, the config section that takes it, its version and its source.
    List {
        /// Folder to scan for `.wasm` components; repeat for several (default:
        /// the built plugins of this checkout, plugins/target/wasm32-wasip2/release).
        #[arg(long)]
        dir: Vec<PathBuf>,
        /// Print one JSON object per line instead of the table.
        #[arg(long)]
        json: bool,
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
        PluginsCommand::List { dir, json } => list(dir, json),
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

/// One row of `plugins list`.
#[derive(serde::Serialize)]
struct ListRow {
    /// What a config writes: `builtin:NAME` or `wasm:PATH`.
    spec: String,
    /// The plugin kind.
    kind: String,
    /// The config section(s) that take it.
    section: String,
    /// The plugin's own name (from `info`).
    name: String,
    /// Its version.
    version: String,
    /// `built in` or the component file.
    source: String,
    /// Its description, or why it is refused.
    description: String,
    /// False when the host refuses it.
    ok: bool,
}

fn section_of(kind: explorllm_api::PluginKind) -> &'static str {
    use explorllm_api::PluginKind as K;
    match kind {
        K::SimBackend => "[sim]",
        K::ObjectDetector => "[detector] or [eval.detector]",
        K::ExplorationPolicy => "[policy]",
        K::RlAlgorithm => "[algorithm]",
    }
}

fn list(dirs: Vec<PathBuf>, json: bool) -> Result<ExitCode> {
    let mut rows = Vec::new();
    // The registry of the method crate holds the built-ins (`builtin:NAME`).
    let registry = explorllm::plugins::Registry::with_builtins();
    let source = format!("built in (explorllm {})", env!("CARGO_PKG_VERSION"));
    for b in registry.describe_builtins() {
        let (name, version, description) = match (&b.info, &b.error) {
            (Some(i), _) => (i.name.clone(), i.version.clone(), i.description.clone()),
            (None, Some(e)) => (
                b.name.clone(),
                "-".into(),
                format!("cannot be made with empty settings: {e}"),
            ),
            (None, None) => (b.name.clone(), env!("CARGO_PKG_VERSION").into(), "-".into()),
        };
        // The same kind names as the components' worlds.
        let kind = match b.kind {
            "simulator backend" => "sim-backend",
            "detector" => "object-detector",
            "exploration policy" => "exploration-policy",
            "algorithm" => "rl-algorithm",
            other => other,
        };
        rows.push(ListRow {
            spec: format!("builtin:{}", b.name),
            kind: kind.into(),
            section: b.section.into(),
            name,
            version,
            source: source.clone(),
            description,
            ok: true,
        });
    }
    let dirs = if dirs.is_empty() {
        vec![plugins_build::wasm_dir()]
    } else {
        dirs
    };
    let host = PluginHost::new(SandboxLimits::default())?;
    let mut unreadable = Vec::new();
    for dir in &dirs {
        let mut files: Vec<PathBuf> = match std::fs::read_dir(dir) {
            Ok(entries) => entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "wasm"))
                .collect(),
            Err(e) => {
                unreadable.push(format!(
                    "cannot read {}: {e} (build the plugins with `cargo build --manifest-path plugins/Cargo.toml --target wasm32-wasip2 --release`)",
                    dir.display()
                ));
                continue;
            }
        };
        files.sort();
        for file in files {
            let spec = format!("wasm:{}", file.display());
            rows.push(match host.open(&file) {
                Ok(plugin) => {
                    let info = info_of(&plugin);
                    ListRow {
                        spec,
                        kind: plugin.kind().to_string(),
                        section: section_of(plugin.kind()).into(),
                        name: info.name,
                        version: info.version,
                        source: file.display().to_string(),
                        description: info.description,
                        ok: true,
                    }
                }
                Err(e) => ListRow {
                    spec,
                    kind: "-".into(),
                    section: "-".into(),
                    name: "-".into(),
                    version: "-".into(),
                    source: file.display().to_string(),
                    description: format!(
                        "refused [{}]: {e}",
                        e.limit().map_or("error", |l| l.as_str())
                    ),
                    ok: false,
                },
            });
        }
    }
    if json {
        for r in &rows {
            println!("{}", serde_json::to_string(r)?);
        }
    } else {
        println!(
            "{:<36} {:<19} {:<30} {:<24} {:<8} {:<7} description",
            "config value", "kind", "section", "name", "version", "source"
        );
        for r in &rows {
            // Components are shown by file name; the folders follow the table.
            let shown = if r.spec.starts_with("wasm:") {
                format!(
                    "wasm:{}",
                    Path::new(&r.source)
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default()
                )
            } else {
                r.spec.clone()
            };
            let source = if r.spec.starts_with("wasm:") {
                "wasm"
            } else {
                "native"
            };
            println!(
                "{shown:<36} {:<19} {:<30} {:<24} {:<8} {source:<7} {}",
                r.kind, r.section, r.name, r.version, r.description
            );
        }
        println!();
        println!("source: native = {source}; wasm = a component in:");
        for d in &dirs {
            println!("  {}", d.display());
        }
        println!("(a wasm: path in a config is relative to the config file's folder)");
    }
    for u in unreadable {
        eprintln!("{u}");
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
