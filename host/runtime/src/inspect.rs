//! What a component is: its world, package version and imports, read from
//! its type before anything is instantiated, and the allow-list it must fit.

use explorllm_api::{Limit, PluginError, PluginKind, WIT_PACKAGE, WIT_VERSION};
use serde::Serialize;
use wasmtime::Engine;
use wasmtime::component::Component;

/// WASI interfaces a plugin may import, all at version 0.2.x. These are the
/// ones Rust's `std` for `wasm32-wasip2` links in (measured: a wit-bindgen
/// cdylib imports the `cli` and `io` ones; one that uses a `HashMap` adds
/// `wasi:random/insecure-seed`). They are backed by an empty context: no
/// environment, no arguments, stdin closed, stdout discarded, stderr
/// captured into a small buffer, `exit` ends the call as a trap, and the
/// random interfaces return a fixed deterministic stream. Clocks,
/// filesystem, sockets and HTTP are not on the list: a component importing
/// them is refused before instantiation.
pub const ALLOWED_WASI: [&str; 16] = [
    "wasi:cli/environment",
    "wasi:cli/exit",
    "wasi:cli/stdin",
    "wasi:cli/stdout",
    "wasi:cli/stderr",
    "wasi:cli/terminal-input",
    "wasi:cli/terminal-output",
    "wasi:cli/terminal-stdin",
    "wasi:cli/terminal-stdout",
    "wasi:cli/terminal-stderr",
    "wasi:io/error",
    "wasi:io/poll",
    "wasi:io/streams",
    "wasi:random/random",
    "wasi:random/insecure",
    "wasi:random/insecure-seed",
];

/// The only WASI version line accepted (any patch release).
const WASI_VERSION_PREFIX: &str = "0.2.";

/// The interface of this package a plugin imports (types only).
const TYPES_INTERFACE: &str = "types";

/// The exports of each world, as function names in the component.
fn world_exports(kind: PluginKind) -> &'static [&'static str] {
    match kind {
        PluginKind::SimBackend => &["configure", "info", "reset", "step"],
        PluginKind::ObjectDetector => &["configure", "detect", "info"],
        PluginKind::ExplorationPolicy => &["configure", "high-level", "info", "low-level"],
        PluginKind::RlAlgorithm => &[
            "act",
            "configure",
            "info",
            "load-state",
            "observe",
            "save-state",
            "update",
        ],
    }
}

/// What `inspect` found out about a component.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComponentReport {
    /// The world it targets.
    pub kind: PluginKind,
    /// The version of `explorllm:plugin` it was built against.
    pub wit_version: String,
    /// Every import, as the component names it.
    pub imports: Vec<String>,
    /// Every export, as the component names it.
    pub exports: Vec<String>,
}

/// Splits `ns:pkg/iface@version` into (`ns:pkg/iface`, version).
fn split_version(name: &str) -> (&str, Option<&str>) {
    match name.split_once('@') {
        Some((n, v)) => (n, Some(v)),
        None => (name, None),
    }
}

/// Checks a component's imports and exports; refuses it with
/// [`Limit::Version`] when it targets another package version or no world
/// of this one, and with [`Limit::Import`] when it imports anything outside
/// the allow-list.
pub fn inspect(engine: &Engine, component: &Component) -> Result<ComponentReport, PluginError> {
    let ty = component.component_type();
    let imports: Vec<String> = ty.imports(engine).map(|(n, _)| n.to_string()).collect();
    let mut exports: Vec<String> = ty.exports(engine).map(|(n, _)| n.to_string()).collect();
    exports.sort();

    let ours = format!("{WIT_PACKAGE}/");
    let mut wit_version = None;
    let mut refused = Vec::new();
    for name in &imports {
        let (bare, version) = split_version(name);
        if let Some(iface) = bare.strip_prefix(&ours) {
            if version != Some(WIT_VERSION) {
                return Err(PluginError::Sandbox {
                    limit: Limit::Version,
                    detail: format!(
                        "the component was built against {WIT_PACKAGE}@{}, this host speaks \
                         {WIT_PACKAGE}@{WIT_VERSION}: rebuild it against ../wit",
                        version.unwrap_or("(no version)")
                    ),
                });
            }
            if iface == TYPES_INTERFACE {
                wit_version = version.map(str::to_string);
            } else {
                refused.push(name.as_str());
            }
        } else {
            let allowed = ALLOWED_WASI.contains(&bare)
                && version.is_some_and(|v| v.starts_with(WASI_VERSION_PREFIX));
            if !allowed {
                refused.push(name.as_str());
            }
        }
    }
    if !refused.is_empty() {
        return Err(PluginError::Sandbox {
            limit: Limit::Import,
            detail: format!(
                "the component imports {}, which plugins may not use (allowed: \
                 {WIT_PACKAGE}/types@{WIT_VERSION} and WASI 0.2's stdio, exit, environment and \
                 random interfaces, backed by nothing or by fixed values); remove the code \
                 that needs them",
                refused
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }

    let names: Vec<&str> = exports.iter().map(String::as_str).collect();
    let Some(kind) = PluginKind::ALL
        .into_iter()
        .find(|&k| world_exports(k) == names.as_slice())
    else {
        return Err(PluginError::Sandbox {
            limit: Limit::Version,
            detail: format!(
                "the component exports [{}], which is no world of {WIT_PACKAGE}@{WIT_VERSION} \
                 (sim-backend, object-detector, exploration-policy, rl-algorithm)",
                names.join(", ")
            ),
        });
    };
    let Some(wit_version) = wit_version else {
        return Err(PluginError::Sandbox {
            limit: Limit::Version,
            detail: format!(
                "the component does not use {WIT_PACKAGE}/types@{WIT_VERSION}: it was not built \
                 against this package"
            ),
        });
    };
    Ok(ComponentReport {
        kind,
        wit_version,
        imports,
        exports,
    })
}
