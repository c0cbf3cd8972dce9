//! `SandboxLimits`: every bound a guest call runs under, in one config.

use serde::{Deserialize, Serialize};

/// The limits every plugin call runs under. One value configures a
/// [`crate::PluginHost`]; all its plugins share it. The defaults are sized
/// for the largest legitimate call of this project (a simulator step that
/// returns a 224 × 224 RGB-D frame with its mask, about 0.4 MB) with an
/// order of magnitude to spare, and stop a runaway guest within seconds.
///
/// In a TOML config (all fields optional):
///
/// ```toml
/// [sandbox]
/// fuel_per_call = 2_000_000_000
/// deadline_ms = 5000
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SandboxLimits {
    /// Fuel (wasmtime's deterministic instruction budget, about one unit per
    /// Wasm instruction) for one call, instantiation included. Default
    /// 2·10⁹: measured at about 0.4 s of guest work on this machine (a
    /// spinning guest), far above the ~10⁴–10⁵ units an exploration call needs.
    pub fuel_per_call: u64,
    /// Wall-clock deadline of one call, milliseconds: the backstop for
    /// anything fuel does not count (slow host calls). Default 5000.
    pub deadline_ms: u64,
    /// Period of the epoch ticker that enforces the deadline, milliseconds.
    /// The deadline is honoured to within one period. Default 10.
    pub epoch_tick_ms: u64,
    /// Largest size of one linear memory, bytes. Default 128 MiB.
    pub max_memory_bytes: usize,
    /// Largest number of elements of one table. Default 100 000.
    pub max_table_elements: usize,
    /// Most core instances, tables and memories one component may create.
    /// Default 32 each (a Rust plugin uses 2–4 instances, 1 memory).
    pub max_instances: usize,
    /// Largest Wasm stack, bytes (wasmtime `max_wasm_stack`). Default 512 KiB.
    pub max_stack_bytes: usize,
    /// Largest total of strings and lists one call may return, bytes.
    /// Default 8 MiB (20× the largest legitimate observation).
    pub max_output_bytes: usize,
    /// Bytes of the guest's stderr kept per instance (the most recent
    /// ones), to report a panic message. Older output is dropped; writing
    /// never fails. Default 16 KiB.
    pub stderr_capture_bytes: usize,
}

impl Default for SandboxLimits {
    fn default() -> Self {
        SandboxLimits {
            fuel_per_call: 2_000_000_000,
            deadline_ms: 5_000,
            epoch_tick_ms: 10,
            max_memory_bytes: 128 << 20,
            max_table_elements: 100_000,
            max_instances: 32,
            max_stack_bytes: 512 << 10,
            max_output_bytes: 8 << 20,
            stderr_capture_bytes: 16 << 10,
        }
    }
}

impl SandboxLimits {
    /// Epoch ticks that make up the deadline (at least one).
    pub(crate) fn deadline_ticks(&self) -> u64 {
        self.deadline_ms.div_ceil(self.epoch_tick_ms.max(1)).max(1)
    }
}
