//! The per-instance host state: an empty WASI context and the resource limiter.

use crate::SandboxLimits;
use wasmtime::ResourceLimiter;
use wasmtime::component::ResourceTable;
use wasmtime_wasi::p2::pipe::MemoryOutputPipe;
use wasmtime_wasi::{WasiCtx, WasiCtxView, WasiView};

/// What one store holds: the WASI context (which grants nothing), the
/// guest's captured stderr, and the memory/table caps with a note of
/// whether one was hit (so a trap after a refused growth reads as
/// [`explorllm_api::Limit::Memory`]).
pub(crate) struct HostState {
    wasi: WasiCtx,
    table: ResourceTable,
    stderr: MemoryOutputPipe,
    max_memory_bytes: usize,
    max_table_elements: usize,
    max_instances: usize,
    /// Set when a memory or table growth was refused during the current call.
    pub(crate) growth_refused: Option<String>,
}

impl HostState {
    pub(crate) fn new(limits: &SandboxLimits) -> Self {
        let stderr = MemoryOutputPipe::new(limits.stderr_capture_bytes);
        // No environment, arguments, preopens or network; stdin closed and
        // stdout discarded (the builder's defaults), stderr captured.
        let wasi = WasiCtx::builder()
            .stderr(stderr.clone())
            .allow_tcp(false)
            .allow_udp(false)
            .allow_ip_name_lookup(false)
            .build();
        HostState {
            wasi,
            table: ResourceTable::new(),
            stderr,
            max_memory_bytes: limits.max_memory_bytes,
            max_table_elements: limits.max_table_elements,
            max_instances: limits.max_instances,
            growth_refused: None,
        }
    }

    /// The last line the guest wrote to stderr (a panic message), if any.
    pub(crate) fn stderr_tail(&self) -> Option<String> {
        let bytes = self.stderr.contents();
        let text = String::from_utf8_lossy(&bytes);
        let line = text
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty() && !l.starts_with("note:"))?;
        Some(line.trim().chars().take(300).collect())
    }
}

impl HostState {
    /// The resource table (streams, errors, pollables).
    pub(crate) fn table(&mut self) -> &mut ResourceTable {
        &mut self.table
    }
}

impl WasiView for HostState {
    fn ctx(&mut self) -> WasiCtxView<'_> {
        WasiCtxView {
            ctx: &mut self.wasi,
            table: &mut self.table,
        }
    }
}

impl ResourceLimiter for HostState {
    fn memory_growing(
        &mut self,
        current: usize,
        desired: usize,
        _maximum: Option<usize>,
    ) -> wasmtime::Result<bool> {
        if desired > self.max_memory_bytes {
            self.growth_refused = Some(format!(
                "the guest asked to grow its memory from {current} to {desired} bytes, the cap is {}",
                self.max_memory_bytes
            ));
            return Ok(false);
        }
        Ok(true)
    }

    fn table_growing(
        &mut self,
        current: usize,
        desired: usize,
        _maximum: Option<usize>,
    ) -> wasmtime::Result<bool> {
        if desired > self.max_table_elements {
            self.growth_refused = Some(format!(
                "the guest asked to grow a table from {current} to {desired} elements, the cap is {}",
                self.max_table_elements
            ));
            return Ok(false);
        }
        Ok(true)
    }

    fn instances(&self) -> usize {
        self.max_instances
    }

    fn tables(&self) -> usize {
        self.max_instances
    }

    fn memories(&self) -> usize {
        self.max_instances
    }
}
