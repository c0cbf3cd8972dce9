//! The per-instance host state: an empty WASI context and the resource limiter.

use crate::SandboxLimits;
use crate::stderr::TailPipe;
use wasmtime::ResourceLimiter;
use wasmtime::component::ResourceTable;
use wasmtime_wasi::{WasiCtx, WasiCtxView, WasiView};

/// Seed of the random streams a guest sees (`wasi:random/*`): fixed, so a
/// plugin that uses randomness (`HashMap`'s hasher keys, say) stays
/// deterministic and learns nothing about the host. Any constant would do.
const RANDOM_SEED: u64 = 0x6578_706c_6f72_6c6c; // "explorll"

/// SplitMix64 (Steele, Lea and Flood, OOPSLA 2014): the deterministic
/// generator behind `wasi:random/*`. Not cryptographic, on purpose.
struct SplitMix64(u64);

impl rand_core::TryRng for SplitMix64 {
    type Error = std::convert::Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Self::Error> {
        Ok((self.try_next_u64()? >> 32) as u32)
    }

    fn try_next_u64(&mut self) -> Result<u64, Self::Error> {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Ok(z ^ (z >> 31))
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Self::Error> {
        for chunk in dst.chunks_mut(8) {
            let word = self.try_next_u64()?.to_le_bytes();
            chunk.copy_from_slice(&word[..chunk.len()]);
        }
        Ok(())
    }
}

/// What one store holds: the WASI context (which grants nothing), the
/// guest's captured stderr, and the memory/table caps with a note of
/// whether one was hit (so a trap after a refused growth reads as
/// [`explorllm_api::Limit::Memory`]).
pub(crate) struct HostState {
    wasi: WasiCtx,
    table: ResourceTable,
    stderr: TailPipe,
    max_memory_bytes: usize,
    max_table_elements: usize,
    max_instances: usize,
    /// Set when a memory or table growth was refused during the current call.
    pub(crate) growth_refused: Option<String>,
}

impl HostState {
    pub(crate) fn new(limits: &SandboxLimits) -> Self {
        let stderr = TailPipe::new(limits.stderr_capture_bytes);
        // No environment, arguments, preopens or network; stdin closed and
        // stdout discarded (the builder's defaults), stderr captured. Random
        // numbers are a fixed stream: every fresh instance sees the same ones.
        let wasi = WasiCtx::builder()
            .stderr(stderr.clone())
            .secure_random(SplitMix64(RANDOM_SEED))
            .insecure_random(SplitMix64(RANDOM_SEED ^ 1))
            .insecure_random_seed(u128::from(RANDOM_SEED) << 64 | u128::from(RANDOM_SEED))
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
    /// The deterministic random context.
    pub(crate) fn random(&mut self) -> &mut wasmtime_wasi::random::WasiRandomCtx {
        self.wasi.random()
    }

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
