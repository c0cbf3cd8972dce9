//! The project's plugins under the names a config uses:
//!
//! | kind | name | implementation |
//! |---|---|---|
//! | sim | `builtin:rapier-tabletop` | `explorllm_sim::RapierTabletop` |
//! | detector | `builtin:ground-truth` | `explorllm_perception::GroundTruthDetector` (training, centre noise) |
//! | detector | `builtin:pixel` | `explorllm_perception::PixelDetector` (evaluation) |
//! | algorithm | `builtin:sac` | `explorllm_rl::Sac`; the settings table is `SacConfig` plus `seed` |
//! | any | `wasm:PATH` | a component run by `explorllm_runtime` under the default sandbox limits |
//!
//! Exploration policies are LLM code and come as `wasm:` components (see
//! `explorllm policies generate`).

use std::path::Path;
use std::sync::{Arc, OnceLock};

use explorllm_api::{Algorithm, Detector, ExplorationPolicy, PluginError, SimBackend};
use explorllm_runtime::{PluginHost, SandboxLimits};

use crate::plugins::Registry;

fn host() -> Result<Arc<PluginHost>, PluginError> {
    static HOST: OnceLock<Result<Arc<PluginHost>, PluginError>> = OnceLock::new();
    HOST.get_or_init(|| PluginHost::new(SandboxLimits::default()).map(Arc::new))
        .clone()
}

/// Builds SAC from its settings table: every key of `SacConfig`, and `seed`.
pub fn sac_from_settings(settings: &str) -> Result<explorllm_rl::Sac, PluginError> {
    let mut table: toml::Table = if settings.trim().is_empty() {
        toml::Table::new()
    } else {
        toml::from_str(settings)
            .map_err(|e| PluginError::InvalidInput(format!("sac settings: {}", e.message())))?
    };
    let seed = match table.remove("seed") {
        None => 0,
        Some(toml::Value::Integer(s)) if s >= 0 => s as u64,
        Some(v) => {
            return Err(PluginError::InvalidInput(format!(
                "sac settings: seed = {v} is not a non-negative integer"
            )));
        }
    };
    let cfg: explorllm_rl::SacConfig = toml::Value::Table(table)
        .try_into()
        .map_err(|e| PluginError::InvalidInput(format!("sac settings: {}", e.message())))?;
    explorllm_rl::Sac::new(cfg, seed).map_err(|e| PluginError::InvalidInput(format!("sac: {e}")))
}

/// Adds the built-ins of the table above and the Wasm loaders.
pub fn register(r: &mut Registry) {
    r.add_sim_with_settings("rapier-tabletop", |s| {
        let mut p =
            explorllm_sim::RapierTabletop::new().map_err(|e| PluginError::Host(e.to_string()))?;
        p.configure(s)?;
        Ok(Box::new(p))
    });
    r.add_detector_with_settings("ground-truth", |s| {
        let mut p = explorllm_perception::GroundTruthDetector::default();
        p.configure(s)?;
        Ok(Box::new(p))
    });
    r.add_detector_with_settings("pixel", |s| {
        let mut p = explorllm_perception::PixelDetector::default();
        p.configure(s)?;
        Ok(Box::new(p))
    });
    r.add_algorithm_with_settings("sac", |s| Ok(Box::new(sac_from_settings(s)?)));
    r.set_wasm_loaders(
        |p: &Path| -> Result<Box<dyn SimBackend>, PluginError> {
            Ok(Box::new(host()?.open(p)?.into_sim()?))
        },
        |p: &Path| -> Result<Box<dyn Detector>, PluginError> {
            Ok(Box::new(host()?.open(p)?.into_detector()?))
        },
        |p: &Path| -> Result<Box<dyn ExplorationPolicy>, PluginError> {
            Ok(Box::new(host()?.open(p)?.into_policy()?))
        },
        |p: &Path| -> Result<Box<dyn Algorithm>, PluginError> {
            Ok(Box::new(host()?.open(p)?.into_algorithm()?))
        },
    );
}
