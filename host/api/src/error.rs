//! The one error type every plugin call returns.

use serde::{Deserialize, Serialize};

/// A sandbox limit that stopped a plugin. Every refusal or trap of a Wasm
/// plugin names exactly one of these, so tests and users can tell *why*.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Limit {
    /// The deterministic instruction budget (wasmtime fuel) ran out.
    Fuel,
    /// The wall-clock deadline (wasmtime epoch) passed.
    Deadline,
    /// The guest tried to grow its memory (or tables) past the cap.
    Memory,
    /// The guest's stack overflowed (deep or endless recursion).
    Stack,
    /// The component imports something outside the world's allow-list.
    Import,
    /// The component targets another WIT package, version or world.
    Version,
    /// The guest returned more data than the output cap allows.
    OutputSize,
    /// The guest returned values the host refuses (NaN, infinities, wrong shapes).
    InvalidValue,
    /// The guest panicked or hit `unreachable`.
    Trap,
}

impl Limit {
    /// A short lower-case name, as used in reports and `--json` output.
    pub fn as_str(self) -> &'static str {
        match self {
            Limit::Fuel => "fuel",
            Limit::Deadline => "deadline",
            Limit::Memory => "memory",
            Limit::Stack => "stack",
            Limit::Import => "import",
            Limit::Version => "version",
            Limit::OutputSize => "output-size",
            Limit::InvalidValue => "invalid-value",
            Limit::Trap => "trap",
        }
    }
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a plugin call failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PluginError {
    /// The sandbox stopped the plugin; `detail` says what it was doing.
    #[error("plugin stopped by the {limit} limit: {detail}")]
    Sandbox {
        /// The limit that stopped it.
        limit: Limit,
        /// What happened, for a person.
        detail: String,
    },
    /// The plugin ran and returned an error of its own.
    #[error("plugin reported an error: {0}")]
    Guest(String),
    /// The host passed something the plugin (or a native implementation) refuses.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The plugin cannot do what was asked.
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// Loading or talking to the plugin failed for another reason.
    #[error("{0}")]
    Host(String),
}

impl PluginError {
    /// The sandbox limit behind this error, if it was one.
    pub fn limit(&self) -> Option<Limit> {
        match self {
            PluginError::Sandbox { limit, .. } => Some(*limit),
            _ => None,
        }
    }
}
