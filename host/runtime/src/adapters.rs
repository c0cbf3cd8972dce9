//! The Wasm adapters: each runs a component of one world behind the
//! matching `explorllm-api` trait, every call through the one guarded path (`sandbox::Sandbox`).
//!
//! Arguments are converted to the WIT types, results back and then
//! validated ([`crate::validate`]); a value that fails validation is
//! refused with [`Limit::InvalidValue`].

use crate::bindings::{self, wit};
use crate::conv::Conv;
use crate::sandbox::{Sandbox, WorldPre};
use crate::state::HostState;
use crate::{SandboxLimits, validate};
use explorllm_api::*;
use wasmtime::{Engine, Store};

fn invalid(export: &str, why: String) -> PluginError {
    PluginError::Sandbox {
        limit: Limit::InvalidValue,
        detail: format!("`{export}` returned an invalid value: {why}"),
    }
}

macro_rules! world_pre {
    ($pre:ty, $bindings:ty) => {
        impl WorldPre for $pre {
            type Bindings = $bindings;
            fn instantiate(&self, store: &mut Store<HostState>) -> wasmtime::Result<$bindings> {
                <$pre>::instantiate(self, store)
            }
            fn configure(
                bindings: &$bindings,
                store: &mut Store<HostState>,
                settings: &str,
            ) -> wasmtime::Result<Result<(), String>> {
                bindings.call_configure(store, settings)
            }
        }
    };
}

world_pre!(
    bindings::sim::SimBackendPre<HostState>,
    bindings::sim::SimBackend
);
world_pre!(
    bindings::detector::ObjectDetectorPre<HostState>,
    bindings::detector::ObjectDetector
);
world_pre!(
    bindings::policy::ExplorationPolicyPre<HostState>,
    bindings::policy::ExplorationPolicy
);
world_pre!(
    bindings::algorithm::RlAlgorithmPre<HostState>,
    bindings::algorithm::RlAlgorithm
);

/// Shared parts of the four adapters.
macro_rules! adapter_common {
    ($name:ident, $pre:ty) => {
        impl $name {
            pub(crate) fn new(
                engine: Engine,
                limits: SandboxLimits,
                pre: $pre,
            ) -> Result<Self, PluginError> {
                let mut sandbox = Sandbox::new(engine, limits, pre);
                let info: PluginInfo =
                    sandbox.call("info", |b, s| Ok(Ok(b.call_info(s)?.conv())))?;
                validate::info(&info).map_err(|why| invalid("info", why))?;
                Ok($name { sandbox, info })
            }

            /// How many instances have been created: 1, plus one for every
            /// instance discarded after a trap.
            pub fn instantiations(&self) -> u64 {
                self.sandbox.instantiations
            }

            /// Fuel the last guest call consumed.
            pub fn last_fuel_used(&self) -> u64 {
                self.sandbox.last_fuel_used
            }

            fn configure_guest(&mut self, settings: &str) -> Result<(), PluginError> {
                self.sandbox
                    .call("configure", |b, s| b.call_configure(s, settings))?;
                self.sandbox.remember_settings(settings);
                Ok(())
            }
        }
    };
}

/// A `sim-backend` component as a [`SimBackend`].
pub struct WasmSimBackend {
    sandbox: Sandbox<bindings::sim::SimBackendPre<HostState>>,
    info: PluginInfo,
}
adapter_common!(WasmSimBackend, bindings::sim::SimBackendPre<HostState>);

impl SimBackend for WasmSimBackend {
    fn info(&self) -> PluginInfo {
        self.info.clone()
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        self.configure_guest(settings)
    }

    fn reset(&mut self, seed: u64, task: &TaskConfig) -> Result<SimObservation, PluginError> {
        let task: wit::TaskConfig = task.clone().conv();
        let o: SimObservation = self.sandbox.call("reset", |b, s| {
            Ok(b.call_reset(s, seed, task)?.map(Conv::conv))
        })?;
        validate::observation(&o).map_err(|why| invalid("reset", why))?;
        Ok(o)
    }

    fn step(&mut self, action: &SimAction) -> Result<StepResult, PluginError> {
        let action: wit::SimAction = (*action).conv();
        let r: StepResult = self
            .sandbox
            .call("step", |b, s| Ok(b.call_step(s, action)?.map(Conv::conv)))?;
        validate::step(&r).map_err(|why| invalid("step", why))?;
        Ok(r)
    }
}

/// An `object-detector` component as a [`Detector`]. It is given the
/// observation's image only.
pub struct WasmDetector {
    sandbox: Sandbox<bindings::detector::ObjectDetectorPre<HostState>>,
    info: PluginInfo,
}
adapter_common!(
    WasmDetector,
    bindings::detector::ObjectDetectorPre<HostState>
);

impl Detector for WasmDetector {
    fn info(&self) -> PluginInfo {
        self.info.clone()
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        self.configure_guest(settings)
    }

    fn detect(
        &mut self,
        observation: &SimObservation,
        labels: &[String],
    ) -> Result<Vec<Detection>, PluginError> {
        let image: wit::RgbdImage = observation.image.clone().conv();
        let d: Vec<Detection> = self.sandbox.call("detect", |b, s| {
            Ok(b.call_detect(s, &image, labels)?.map(Conv::conv))
        })?;
        validate::detections(labels, &d).map_err(|why| invalid("detect", why))?;
        Ok(d)
    }
}

/// An `exploration-policy` component as an [`ExplorationPolicy`].
pub struct WasmExplorationPolicy {
    sandbox: Sandbox<bindings::policy::ExplorationPolicyPre<HostState>>,
    info: PluginInfo,
}
adapter_common!(
    WasmExplorationPolicy,
    bindings::policy::ExplorationPolicyPre<HostState>
);

impl ExplorationPolicy for WasmExplorationPolicy {
    fn info(&self) -> PluginInfo {
        self.info.clone()
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        self.configure_guest(settings)
    }

    fn high_level(&mut self, state: &PolicyState) -> Result<HighLevelAction, PluginError> {
        let w: wit::PolicyState = state.clone().conv();
        let a: HighLevelAction = self.sandbox.call("high-level", |b, s| {
            Ok(b.call_high_level(s, &w)?.map(Conv::conv))
        })?;
        validate::high_level(state, &a).map_err(|why| invalid("high-level", why))?;
        Ok(a)
    }

    fn low_level(
        &mut self,
        state: &PolicyState,
        action: HighLevelAction,
        crop: &RgbdImage,
    ) -> Result<AffordanceMap, PluginError> {
        let w: wit::PolicyState = state.clone().conv();
        let a: wit::HighLevelAction = action.conv();
        let c: wit::RgbdImage = crop.clone().conv();
        let m: AffordanceMap = self.sandbox.call("low-level", |b, s| {
            Ok(b.call_low_level(s, &w, a, &c)?.map(Conv::conv))
        })?;
        validate::affordance(crop, &m).map_err(|why| invalid("low-level", why))?;
        Ok(m)
    }
}

/// An `rl-algorithm` component as an [`Algorithm`].
pub struct WasmAlgorithm {
    sandbox: Sandbox<bindings::algorithm::RlAlgorithmPre<HostState>>,
    info: PluginInfo,
}
adapter_common!(
    WasmAlgorithm,
    bindings::algorithm::RlAlgorithmPre<HostState>
);

impl Algorithm for WasmAlgorithm {
    fn info(&self) -> PluginInfo {
        self.info.clone()
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        self.configure_guest(settings)
    }

    fn act(
        &mut self,
        observation: &AgentObservation,
        deterministic: bool,
    ) -> Result<Vec<f32>, PluginError> {
        let o: wit::AgentObservation = observation.clone().conv();
        let a = self
            .sandbox
            .call("act", |b, s| b.call_act(s, &o, deterministic))?;
        validate::action(&a).map_err(|why| invalid("act", why))?;
        Ok(a)
    }

    fn observe(&mut self, transition: &Transition) -> Result<(), PluginError> {
        let t: wit::Transition = transition.clone().conv();
        self.sandbox.call("observe", |b, s| b.call_observe(s, &t))
    }

    fn update(&mut self) -> Result<Vec<Metric>, PluginError> {
        let m: Vec<Metric> = self
            .sandbox
            .call("update", |b, s| Ok(b.call_update(s)?.map(Conv::conv)))?;
        validate::metrics(&m).map_err(|why| invalid("update", why))?;
        Ok(m)
    }

    fn save_state(&mut self) -> Result<Vec<u8>, PluginError> {
        self.sandbox.call("save-state", |b, s| b.call_save_state(s))
    }

    fn load_state(&mut self, state: &[u8]) -> Result<(), PluginError> {
        self.sandbox
            .call("load-state", |b, s| b.call_load_state(s, state))
    }
}
