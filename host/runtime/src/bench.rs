//! Timing of guarded calls into an exploration-policy component, for
//! `explorllm bench plugin`: the two calls ExploRLLM makes per exploratory
//! step (high level with the paper's 6 objects, low level on a 28 × 28 crop).

use crate::conformance::{sample_image, sample_policy_state};
use crate::{PluginHost, SandboxLimits};
use explorllm_api::{CROP_SIZE, ExplorationPolicy, PluginError};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Budget of a high-level call, microseconds (issue #2).
pub const HIGH_LEVEL_BUDGET_US: f64 = 20.0;
/// Budget of a low-level call producing a 28 × 28 map, microseconds (issue #2).
pub const LOW_LEVEL_BUDGET_US: f64 = 200.0;

/// What one benchmark run measured.
#[derive(Debug, Clone, Serialize)]
pub struct PolicyBench {
    /// The component timed.
    pub plugin: String,
    /// Timed calls per export (after a tenth as many warm-up calls).
    pub iters: usize,
    /// Objects in the high-level state.
    pub objects: usize,
    /// Median wall time of a guarded `high-level` call, conversions and validation included.
    pub high_level_median_us: f64,
    /// 90th percentile of the same.
    pub high_level_p90_us: f64,
    /// Fuel one `high-level` call consumes.
    pub high_level_fuel: u64,
    /// Median wall time of a guarded `low-level` call on a 28 × 28 crop.
    pub low_level_median_us: f64,
    /// 90th percentile of the same.
    pub low_level_p90_us: f64,
    /// Fuel one `low-level` call consumes.
    pub low_level_fuel: u64,
    /// Side of the crop and of the affordance map.
    pub crop: u32,
    /// [`HIGH_LEVEL_BUDGET_US`].
    pub high_level_budget_us: f64,
    /// [`LOW_LEVEL_BUDGET_US`].
    pub low_level_budget_us: f64,
    /// Both medians within their budgets.
    pub within_budget: bool,
}

fn quantile(samples: &mut [f64], q: f64) -> f64 {
    samples.sort_by(f64::total_cmp);
    samples[((samples.len() - 1) as f64 * q).round() as usize]
}

/// Times `iters` guarded calls of each export of the policy at `path`
/// under the default [`SandboxLimits`].
pub fn bench_policy(path: &Path, iters: usize) -> Result<PolicyBench, PluginError> {
    let host = PluginHost::new(SandboxLimits::default())?;
    let mut policy = host.open(path)?.into_policy()?;
    let state = sample_policy_state();
    let crop = sample_image(CROP_SIZE as u32);
    let iters = iters.max(10);
    let action = policy.high_level(&state)?;
    for _ in 0..iters / 10 {
        policy.high_level(&state)?;
        policy.low_level(&state, action, &crop)?;
    }
    let mut high = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t = Instant::now();
        std::hint::black_box(policy.high_level(std::hint::black_box(&state))?);
        high.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let high_level_fuel = policy.last_fuel_used();
    let mut low = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t = Instant::now();
        std::hint::black_box(policy.low_level(&state, action, std::hint::black_box(&crop))?);
        low.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let low_level_fuel = policy.last_fuel_used();
    let high_level_median_us = quantile(&mut high, 0.5);
    let low_level_median_us = quantile(&mut low, 0.5);
    Ok(PolicyBench {
        plugin: path.display().to_string(),
        iters,
        objects: state.objects.len(),
        high_level_median_us,
        high_level_p90_us: quantile(&mut high, 0.9),
        high_level_fuel,
        low_level_median_us,
        low_level_p90_us: quantile(&mut low, 0.9),
        low_level_fuel,
        crop: crop.width,
        high_level_budget_us: HIGH_LEVEL_BUDGET_US,
        low_level_budget_us: LOW_LEVEL_BUDGET_US,
        within_budget: high_level_median_us <= HIGH_LEVEL_BUDGET_US
            && low_level_median_us <= LOW_LEVEL_BUDGET_US,
    })
}
