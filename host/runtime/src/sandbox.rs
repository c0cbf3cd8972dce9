//! The one guarded call path every guest export goes through.
//!
//! Before each call the store gets a fresh fuel budget and epoch deadline;
//! the memory and table caps hold throughout (see [`crate::state`]). A trap
//! is mapped to the [`Limit`] that caused it and the instance is thrown
//! away; the next call instantiates a fresh one from the kept
//! `InstancePre` (and replays the last `configure`). What comes back is
//! counted against the output cap.

use crate::SandboxLimits;
use crate::output::OutputBytes;
use crate::state::HostState;
use explorllm_api::{Limit, PluginError};
use wasmtime::{Engine, Store, Trap};

/// A world's pre-instantiated component: how to make its bindings in a
/// store, and how to call its `configure` (replayed after a re-instantiation).
pub(crate) trait WorldPre: Send + 'static {
    /// The instantiated bindings.
    type Bindings: Send + 'static;
    /// Instantiates the component in `store`.
    fn instantiate(&self, store: &mut Store<HostState>) -> wasmtime::Result<Self::Bindings>;
    /// Calls the world's `configure` export.
    fn configure(
        bindings: &Self::Bindings,
        store: &mut Store<HostState>,
        settings: &str,
    ) -> wasmtime::Result<Result<(), String>>;
}

struct Live<B> {
    store: Store<HostState>,
    bindings: B,
}

/// One plugin instance under the sandbox limits.
pub(crate) struct Sandbox<P: WorldPre> {
    engine: Engine,
    limits: SandboxLimits,
    pre: P,
    live: Option<Live<P::Bindings>>,
    /// Settings of the last successful `configure`, replayed on re-instantiation.
    settings: Option<String>,
    /// Instances created so far (1 + the number of discarded ones).
    pub(crate) instantiations: u64,
    /// Fuel the last call consumed.
    pub(crate) last_fuel_used: u64,
}

impl<P: WorldPre> Sandbox<P> {
    pub(crate) fn new(engine: Engine, limits: SandboxLimits, pre: P) -> Self {
        Sandbox {
            engine,
            limits,
            pre,
            live: None,
            settings: None,
            instantiations: 0,
            last_fuel_used: 0,
        }
    }

    /// Calls the guest through `f` under a fresh budget. `f` returns the
    /// export's own result (already converted to host types).
    pub(crate) fn call<R: OutputBytes>(
        &mut self,
        export: &str,
        f: impl FnOnce(&P::Bindings, &mut Store<HostState>) -> wasmtime::Result<Result<R, String>>,
    ) -> Result<R, PluginError> {
        if self.live.is_none() {
            self.instantiate()?;
        }
        let live = self.live.as_mut().expect("instantiated above");
        arm(&mut live.store, &self.limits);
        let outcome = f(&live.bindings, &mut live.store);
        self.last_fuel_used = self
            .limits
            .fuel_per_call
            .saturating_sub(live.store.get_fuel().unwrap_or(0));
        match outcome {
            Ok(Ok(value)) => {
                let bytes = value.output_bytes();
                if bytes > self.limits.max_output_bytes {
                    return Err(PluginError::Sandbox {
                        limit: Limit::OutputSize,
                        detail: format!(
                            "`{export}` returned {bytes} bytes, the cap is {} (sandbox.max_output_bytes)",
                            self.limits.max_output_bytes
                        ),
                    });
                }
                Ok(value)
            }
            Ok(Err(message)) => {
                if message.len() > self.limits.max_output_bytes {
                    return Err(PluginError::Sandbox {
                        limit: Limit::OutputSize,
                        detail: format!(
                            "`{export}` returned an error message of {} bytes",
                            message.len()
                        ),
                    });
                }
                Err(PluginError::Guest(message))
            }
            Err(error) => {
                let live = self.live.take().expect("live during the call");
                Err(classify(export, &error, live.store.data(), &self.limits))
            }
        }
    }

    /// Records settings to replay after a re-instantiation.
    pub(crate) fn remember_settings(&mut self, settings: &str) {
        self.settings = Some(settings.to_string());
    }

    fn instantiate(&mut self) -> Result<(), PluginError> {
        let mut store = Store::new(&self.engine, HostState::new(&self.limits));
        store.limiter(|state| state);
        arm(&mut store, &self.limits);
        self.instantiations += 1;
        let bindings = self
            .pre
            .instantiate(&mut store)
            .map_err(|e| classify("instantiation", &e, store.data(), &self.limits))?;
        if let Some(settings) = self.settings.clone() {
            arm(&mut store, &self.limits);
            match P::configure(&bindings, &mut store, &settings) {
                Ok(Ok(())) => {}
                Ok(Err(message)) => return Err(PluginError::Guest(message)),
                Err(e) => {
                    return Err(classify(
                        "configure (replayed)",
                        &e,
                        store.data(),
                        &self.limits,
                    ));
                }
            }
        }
        self.live = Some(Live { store, bindings });
        Ok(())
    }
}

/// Gives the store a fresh budget for one call.
fn arm(store: &mut Store<HostState>, limits: &SandboxLimits) {
    // Fuel is enabled on every engine this crate builds, so this cannot fail.
    store
        .set_fuel(limits.fuel_per_call)
        .expect("fuel is enabled");
    store.set_epoch_deadline(limits.deadline_ticks());
    store.data_mut().growth_refused = None;
}

/// Maps a failed call to the limit that stopped it.
fn classify(
    export: &str,
    error: &wasmtime::Error,
    state: &HostState,
    limits: &SandboxLimits,
) -> PluginError {
    let (limit, detail) = if let Some(why) = &state.growth_refused {
        (
            Limit::Memory,
            format!("`{export}` ran out of memory: {why} (sandbox.max_memory_bytes)"),
        )
    } else if let Some(trap) = error.downcast_ref::<Trap>() {
        match trap {
            Trap::OutOfFuel => (
                Limit::Fuel,
                format!(
                    "`{export}` used up its {} units of fuel (sandbox.fuel_per_call)",
                    limits.fuel_per_call
                ),
            ),
            Trap::Interrupt => (
                Limit::Deadline,
                format!(
                    "`{export}` ran past its {} ms deadline (sandbox.deadline_ms)",
                    limits.deadline_ms
                ),
            ),
            Trap::StackOverflow => (
                Limit::Stack,
                format!(
                    "`{export}` overflowed its {} KiB stack (sandbox.max_stack_bytes)",
                    limits.max_stack_bytes >> 10
                ),
            ),
            other => {
                let said = state
                    .stderr_tail()
                    .map(|s| format!(": the guest said `{s}`"))
                    .unwrap_or_default();
                (Limit::Trap, format!("`{export}` trapped ({other}){said}"))
            }
        }
    } else if let Some(exit) = error.downcast_ref::<wasmtime_wasi::I32Exit>() {
        (
            Limit::Trap,
            format!(
                "`{export}` called exit({}); plugins must return instead",
                exit.0
            ),
        )
    } else {
        (Limit::Trap, format!("`{export}` failed: {error:#}"))
    };
    PluginError::Sandbox { limit, detail }
}
