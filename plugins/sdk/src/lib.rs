//! Guest SDK for explorllm plugins.
//!
//! A plugin implements one trait of [`api`] — the very traits the host's
//! native built-ins implement — on a type with a [`Default`] constructor,
//! and registers it with the export macro of its kind:
//!
//! | trait | macro | WIT world |
//! |---|---|---|
//! | [`api::SimBackend`] | [`export_sim_backend!`] | `sim-backend` |
//! | [`api::Detector`] | [`export_detector!`] | `object-detector` |
//! | [`api::ExplorationPolicy`] | [`export_exploration_policy!`] | `exploration-policy` |
//! | [`api::Algorithm`] | [`export_algorithm!`] | `rl-algorithm` |
//!
//! ```ignore
//! #[derive(Default)]
//! struct MyPolicy;
//! impl explorllm_sdk::api::ExplorationPolicy for MyPolicy { /* ... */ }
//! explorllm_sdk::export_exploration_policy!(MyPolicy);
//! ```
//!
//! The crate must be a `cdylib` built for `wasm32-wasip2`. The generated
//! wit-bindgen code stays inside this crate: a plugin sees plain Rust types
//! only. The instance is created on the first call with `Default::default()`
//! and lives until the host discards the Wasm instance (after a trap).
//!
//! A detector receives only the image (the WIT `detect` passes pixels and
//! labels, nothing else): the [`api::SimObservation`] it is handed has an
//! empty mask, no objects and default fields besides `image`.

// wit-bindgen's generated glue uses `unsafe` for the canonical ABI.
#![allow(unsafe_code)]

pub use explorllm_api as api;

#[doc(hidden)]
pub mod conv;

/// The generated WIT types of `explorllm:plugin/types`, shared by the four worlds.
#[doc(hidden)]
pub mod wit {
    #![allow(missing_docs, clippy::too_many_arguments)]
    mod generated {
        wit_bindgen::generate!({
            inline: "package explorllm:sdk-types; world all-types { import explorllm:plugin/types@0.1.0; }",
            path: "../../wit",
            world: "explorllm:sdk-types/all-types",
            generate_unused_types: true,
            generate_all,
        });
    }
    pub use generated::explorllm::plugin::types::*;
}

/// Generated bindings of the world `sim-backend`.
#[doc(hidden)]
pub mod sim_backend {
    #![allow(missing_docs, clippy::too_many_arguments)]
    wit_bindgen::generate!({
        path: "../../wit",
        world: "sim-backend",
        with: { "explorllm:plugin/types@0.1.0": crate::wit },
        pub_export_macro: true,
        export_macro_name: "__export_world",
        default_bindings_module: "explorllm_sdk::sim_backend",
    });
}

/// Generated bindings of the world `object-detector`.
#[doc(hidden)]
pub mod object_detector {
    #![allow(missing_docs, clippy::too_many_arguments)]
    wit_bindgen::generate!({
        path: "../../wit",
        world: "object-detector",
        with: { "explorllm:plugin/types@0.1.0": crate::wit },
        pub_export_macro: true,
        export_macro_name: "__export_world",
        default_bindings_module: "explorllm_sdk::object_detector",
    });
}

/// Generated bindings of the world `exploration-policy`.
#[doc(hidden)]
pub mod exploration_policy {
    #![allow(missing_docs, clippy::too_many_arguments)]
    wit_bindgen::generate!({
        path: "../../wit",
        world: "exploration-policy",
        with: { "explorllm:plugin/types@0.1.0": crate::wit },
        pub_export_macro: true,
        export_macro_name: "__export_world",
        default_bindings_module: "explorllm_sdk::exploration_policy",
    });
}

/// Generated bindings of the world `rl-algorithm`.
#[doc(hidden)]
pub mod rl_algorithm {
    #![allow(missing_docs, clippy::too_many_arguments)]
    wit_bindgen::generate!({
        path: "../../wit",
        world: "rl-algorithm",
        with: { "explorllm:plugin/types@0.1.0": crate::wit },
        pub_export_macro: true,
        export_macro_name: "__export_world",
        default_bindings_module: "explorllm_sdk::rl_algorithm",
    });
}

/// What the macros expand to; not part of the API.
#[doc(hidden)]
pub mod __private {
    pub use crate::conv::Conv;
    pub use crate::wit;
    pub use std::cell::RefCell;

    /// A plugin error as the WIT's `err` string.
    pub fn err(e: explorllm_api::PluginError) -> String {
        e.to_string()
    }

    /// Runs `f` on the plugin's one instance, creating it on first use.
    pub fn with<T: Default, R>(cell: &RefCell<Option<T>>, f: impl FnOnce(&mut T) -> R) -> R {
        let mut slot = cell.borrow_mut();
        f(slot.get_or_insert_with(T::default))
    }
}

/// Shared expansion: the per-plugin state slot and the `with` helper.
#[doc(hidden)]
#[macro_export]
macro_rules! __plugin_state {
    ($ty:ty) => {
        ::std::thread_local! {
            static __EXPLORLLM_PLUGIN: $crate::__private::RefCell<::core::option::Option<$ty>> =
                const { $crate::__private::RefCell::new(::core::option::Option::None) };
        }
        fn __with<R>(f: impl FnOnce(&mut $ty) -> R) -> R {
            __EXPLORLLM_PLUGIN.with(|cell| $crate::__private::with(cell, f))
        }
    };
}

/// Exports `$ty` (an [`api::SimBackend`] + [`Default`]) as the component's `sim-backend` world.
#[macro_export]
macro_rules! export_sim_backend {
    ($ty:ty) => {
        const _: () = {
            use $crate::__private::{Conv as _, err, wit};
            use $crate::api::SimBackend as _;
            $crate::__plugin_state!($ty);
            struct __Export;
            impl $crate::sim_backend::Guest for __Export {
                fn info() -> wit::PluginInfo {
                    __with(|p| p.info().conv())
                }
                fn configure(settings: String) -> Result<(), String> {
                    __with(|p| p.configure(&settings)).map_err(err)
                }
                fn reset(seed: u64, task: wit::TaskConfig) -> Result<wit::SimObservation, String> {
                    __with(|p| p.reset(seed, &task.conv()))
                        .map(|o| o.conv())
                        .map_err(err)
                }
                fn step(action: wit::SimAction) -> Result<wit::StepResult, String> {
                    __with(|p| p.step(&action.conv()))
                        .map(|o| o.conv())
                        .map_err(err)
                }
            }
    $crate::sim_backend::__export_world!(__Export with_types_in $crate::sim_backend);
        };
    };
}

/// Exports `$ty` (an [`api::Detector`] + [`Default`]) as the component's `object-detector` world.
#[macro_export]
macro_rules! export_detector {
    ($ty:ty) => {
        const _: () = {
            use $crate::__private::{Conv as _, err, wit};
            use $crate::api::Detector as _;
            $crate::__plugin_state!($ty);
            struct __Export;
            impl $crate::object_detector::Guest for __Export {
                fn info() -> wit::PluginInfo {
                    __with(|p| p.info().conv())
                }
                fn configure(settings: String) -> Result<(), String> {
                    __with(|p| p.configure(&settings)).map_err(err)
                }
                fn detect(image: wit::RgbdImage, labels: Vec<String>) -> Result<Vec<wit::Detection>, String> {
                    let observation = $crate::api::SimObservation { image: image.conv(), ..Default::default() };
                    __with(|p| p.detect(&observation, &labels)).map(|d| d.conv()).map_err(err)
                }
            }
            $crate::object_detector::__export_world!(__Export with_types_in $crate::object_detector);
        };
    };
}

/// Exports `$ty` (an [`api::ExplorationPolicy`] + [`Default`]) as the component's `exploration-policy` world.
#[macro_export]
macro_rules! export_exploration_policy {
    ($ty:ty) => {
        const _: () = {
            use $crate::__private::{Conv as _, err, wit};
            use $crate::api::ExplorationPolicy as _;
            $crate::__plugin_state!($ty);
            struct __Export;
            impl $crate::exploration_policy::Guest for __Export {
                fn info() -> wit::PluginInfo {
                    __with(|p| p.info().conv())
                }
                fn configure(settings: String) -> Result<(), String> {
                    __with(|p| p.configure(&settings)).map_err(err)
                }
                fn high_level(state: wit::PolicyState) -> Result<wit::HighLevelAction, String> {
                    __with(|p| p.high_level(&state.conv())).map(|a| a.conv()).map_err(err)
                }
                fn low_level(
                    state: wit::PolicyState,
                    action: wit::HighLevelAction,
                    crop: wit::RgbdImage,
                ) -> Result<wit::AffordanceMap, String> {
                    __with(|p| p.low_level(&state.conv(), action.conv(), &crop.conv()))
                        .map(|m| m.conv())
                        .map_err(err)
                }
            }
            $crate::exploration_policy::__export_world!(__Export with_types_in $crate::exploration_policy);
        };
    };
}

/// Exports `$ty` (an [`api::Algorithm`] + [`Default`]) as the component's `rl-algorithm` world.
#[macro_export]
macro_rules! export_algorithm {
    ($ty:ty) => {
        const _: () = {
            use $crate::__private::{Conv as _, err, wit};
            use $crate::api::Algorithm as _;
            $crate::__plugin_state!($ty);
            struct __Export;
            impl $crate::rl_algorithm::Guest for __Export {
                fn info() -> wit::PluginInfo {
                    __with(|p| p.info().conv())
                }
                fn configure(settings: String) -> Result<(), String> {
                    __with(|p| p.configure(&settings)).map_err(err)
                }
                fn act(
                    observation: wit::AgentObservation,
                    deterministic: bool,
                ) -> Result<Vec<f32>, String> {
                    __with(|p| p.act(&observation.conv(), deterministic)).map_err(err)
                }
                fn observe(transition: wit::Transition) -> Result<(), String> {
                    __with(|p| p.observe(&transition.conv())).map_err(err)
                }
                fn update() -> Result<Vec<wit::Metric>, String> {
                    __with(|p| p.update()).map(|m| m.conv()).map_err(err)
                }
                fn save_state() -> Result<Vec<u8>, String> {
                    __with(|p| p.save_state()).map_err(err)
                }
                fn load_state(state: Vec<u8>) -> Result<(), String> {
                    __with(|p| p.load_state(&state)).map_err(err)
                }
            }
    $crate::rl_algorithm::__export_world!(__Export with_types_in $crate::rl_algorithm);
        };
    };
}
