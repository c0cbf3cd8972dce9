//! The ExploRLLM method: Algorithm 1, the training loop, evaluation with the
//! paper's baselines, sweeps and reports — built only on the plugin traits
//! of `explorllm-api`, so every part (simulator, detector, exploration
//! policy, learner) is chosen by the experiment config.
//!
//! Module map (one concern each):
//! - [`config`]: the experiment TOML; [`plugins`]: `builtin:`/`wasm:` specs and the registry;
//!   [`preflight`]: every plugin a command uses, created once before any work.
//! - [`perception`]: observation building and the 9-D action mapping behind a trait.
//! - [`explore`]: Algorithm 1; [`affordance`]: sampling residuals from affordance maps.
//! - [`env`](mod@env): simulator + detector + perception; [`train`]: the training loop;
//!   [`extend`]: continuing a finished run to a larger budget.
//! - [`tfevents`], [`logs`], [`checkpoint`]: what a run writes; [`average`]: checkpoint averaging.
//! - [`eval`]: evaluation and the baselines; [`planner`]: LH → SH commands.
//! - [`frames`]: episode frames with the affordance maps overlaid, as PNG.
//! - [`sweep`], [`stats`], [`report`], [`plot`]: experiments over ε and seeds.
//! - [`builtins`]: the other crates' plugins under their config names.
//! - [`toy`]: small, fast, real plugins for tests and debugging.

pub mod affordance;
pub mod average;
pub mod builtins;
pub mod checkpoint;
pub mod config;
pub mod critic_select;
pub mod env;
pub mod error;
pub mod eval;
pub mod explore;
pub mod export;
pub mod extend;
pub mod frames;
pub mod grasp_fit;
pub mod logs;
pub mod opening;
pub mod perception;
pub mod planner;
pub mod plot;
pub mod plugins;
pub mod preflight;
pub mod qmap;
pub mod report;
pub mod rng;
pub mod stats;
pub mod sweep;
pub mod tfevents;
pub mod toy;
pub mod train;

pub use config::ExperimentConfig;
pub use error::{Error, Result};
pub use plugins::{PluginSpec, Registry};
