//! The wasmtime host of explorllm: loads plugin components, checks their
//! world, version and imports before instantiating anything, and runs every
//! guest call under the sandbox limits.
//!
//! ```no_run
//! use explorllm_api::ExplorationPolicy;
//! use explorllm_runtime::{PluginHost, SandboxLimits};
//!
//! let host = PluginHost::new(SandboxLimits::default())?;
//! let mut policy = host.open("policy.wasm".as_ref())?.into_policy()?;
//! println!("{}", policy.info().name);
//! # Ok::<(), explorllm_api::PluginError>(())
//! ```
//!
//! - [`inspect`]: world, version and import allow-list, from the component's type.
//! - [`SandboxLimits`]: fuel, deadline, memory, stack, output caps — one config.
//! - `sandbox`: the one guarded call path; traps become [`explorllm_api::Limit`]s.
//! - [`adapters`]: one `explorllm-api` trait implementation per world.
//! - [`validate`]: checks of returned values, shared with the conformance checks.
//! - [`conformance`]: the checks every implementation of a kind must pass.
//! - [`bench`](mod@bench): timing of guarded calls (`explorllm bench plugin`).
//! - [`plugins_build`]: builds the `plugins/` workspace (used by tests and the CLI).

pub mod adapters;
pub mod bench;
mod bindings;
pub mod conformance;
mod conv;
mod host;
pub mod inspect;
mod limits;
mod output;
pub mod plugins_build;
mod sandbox;
mod state;
mod stderr;
pub mod validate;

pub use adapters::{WasmAlgorithm, WasmDetector, WasmExplorationPolicy, WasmSimBackend};
pub use host::{LoadedPlugin, PluginHost, WasmPlugin};
pub use inspect::{ALLOWED_WASI, ComponentReport};
pub use limits::SandboxLimits;
