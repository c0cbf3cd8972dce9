//! Host bindings of the four worlds of `wit/explorllm-plugin.wit`, generated
//! by wasmtime's `bindgen!`. The shared types are generated once (in
//! [`sim`]) and reused by the other worlds.
#![allow(missing_docs)]

/// World `sim-backend`; also home of the shared `types` interface.
pub mod sim {
    wasmtime::component::bindgen!({
        path: "../../wit",
        world: "sim-backend",
    });
}

/// World `object-detector`.
pub mod detector {
    wasmtime::component::bindgen!({
        path: "../../wit",
        world: "object-detector",
        with: { "explorllm:plugin/types": crate::bindings::sim::explorllm::plugin::types },
    });
}

/// World `exploration-policy`.
pub mod policy {
    wasmtime::component::bindgen!({
        path: "../../wit",
        world: "exploration-policy",
        with: { "explorllm:plugin/types": crate::bindings::sim::explorllm::plugin::types },
    });
}

/// World `rl-algorithm`.
pub mod algorithm {
    wasmtime::component::bindgen!({
        path: "../../wit",
        world: "rl-algorithm",
        with: { "explorllm:plugin/types": crate::bindings::sim::explorllm::plugin::types },
    });
}

/// The shared WIT types.
pub use sim::explorllm::plugin::types as wit;

impl wit::Host for crate::state::HostState {}
