//! Algorithm 1 of the paper: at every rollout step draw `j ~ U[0, 1)`; if
//! `j ≤ ε` (and the warm-up is over) the action comes from the exploration
//! policy — `(k, i)` from its high level, the residual sampled from its
//! low-level affordance map — otherwise from the RL policy.
//!
//! Details the paper leaves open, decided here:
//! - `j` is drawn at *every* step, warm-up included, so the stream of draws
//!   does not depend on the schedule; `ε = 0` never explores (the
//!   measure-zero event `j = 0` is excluded, so ε = 0 is exactly plain SAC).
//! - Before `learning_starts` transitions are stored, non-exploration steps
//!   take uniformly random actions, as Stable-Baselines3's SAC does.
//! - An exploration policy that errs (sandbox trap, refused call, object
//!   index out of range or not detected) yields no action; the step falls
//!   back to the RL policy and the fault is counted.

use explorllm_api::{
    ACTION_DIM, AffordanceMap, ExplorationPolicy, HighLevelAction, PluginError, PolicyState,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::affordance::{RepairCounts, sample_point};
use crate::perception::{Perceived, Perception};

/// Where one step's action came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActionSource {
    /// Uniform random (before `learning_starts`).
    Random,
    /// The RL policy, stochastic.
    Learner,
    /// The exploration policy (LLM code).
    Explorer,
}

/// The schedule of Algorithm 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// ε in [0, 1].
    pub epsilon: f64,
    /// W: steps without LLM exploration at the start.
    pub warmup_steps: u64,
    /// Steps of uniformly random actions at the start.
    pub learning_starts: u64,
}

impl Schedule {
    /// The source of the action at global step `step` given the draw `j`.
    pub fn source(&self, step: u64, j: f64) -> ActionSource {
        if step >= self.warmup_steps && self.epsilon > 0.0 && j <= self.epsilon {
            ActionSource::Explorer
        } else if step < self.learning_starts {
            ActionSource::Random
        } else {
            ActionSource::Learner
        }
    }

    /// Draws `j` and returns the source for `step`.
    pub fn draw(&self, step: u64, rng: &mut ChaCha8Rng) -> ActionSource {
        let j: f64 = rng.random();
        self.source(step, j)
    }
}

/// Counters of Algorithm 1 over a run (saved in checkpoints).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ExploreCounts {
    /// Steps whose action was uniform random.
    pub random: u64,
    /// Steps whose action came from the RL policy.
    pub learner: u64,
    /// Steps whose action came from the exploration policy.
    pub explorer: u64,
    /// Exploration draws whose policy call failed (fell back to the learner).
    pub policy_faults: u64,
    /// Affordance-map repairs.
    pub repairs: RepairCounts,
    /// Openings of training episodes (`[task] opening_fraction`). Absent in
    /// checkpoints written before openings existed.
    #[serde(default)]
    pub openings: crate::opening::OpeningCounts,
}

/// A uniformly random 9-D action in [-1, 1].
pub fn random_action(rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..ACTION_DIM)
        .map(|_| rng.random_range(-1.0f32..=1.0))
        .collect()
}

/// One exploration decision in full: what the high level chose, the map the
/// low level made over the object's crop, the crop point sampled from it, and
/// the resulting action in the learner's 9-D encoding.
#[derive(Debug, Clone, PartialEq)]
pub struct ExplorationStep {
    /// Primitive and object chosen by the high level.
    pub high_level: HighLevelAction,
    /// The low level's affordance map over the chosen object's crop.
    pub map: AffordanceMap,
    /// The sampled point `(u, v)` in crop pixels (column, row).
    pub point: (f32, f32),
    /// The action in the learner's 9-D encoding.
    pub action: Vec<f32>,
}

/// An exploration decision: the high level picks `(k, i)`, the residual is
/// sampled from the low-level map over object `i`'s crop, and the action is
/// encoded with perception's inverse mapping.
pub fn exploration_step(
    policy: &mut dyn ExplorationPolicy,
    perception: &dyn Perception,
    perceived: &Perceived,
    state: &PolicyState,
    rng: &mut ChaCha8Rng,
    repairs: &mut RepairCounts,
) -> Result<ExplorationStep, PluginError> {
    let hl = policy.high_level(state)?;
    let i = hl.object as usize;
    if i >= perceived.objects.len() || !perceived.objects[i].present {
        return Err(PluginError::InvalidInput(format!(
            "the exploration policy chose object {}, but only slots {:?} are detected",
            hl.object,
            (0..perceived.objects.len())
                .filter(|&k| perceived.objects[k].present)
                .collect::<Vec<_>>()
        )));
    }
    let map = policy.low_level(state, hl, &perceived.crops[i])?;
    let (u, v) = sample_point(&map, rng, repairs);
    let residual = perceived.crop_point_to_residual(i, u, v);
    Ok(ExplorationStep {
        high_level: hl,
        map,
        point: (u, v),
        action: perception.encode(hl.primitive, hl.object, residual),
    })
}

/// [`exploration_step`] reduced to what training stores: the high-level
/// choice and the 9-D action.
pub fn exploration_action(
    policy: &mut dyn ExplorationPolicy,
    perception: &dyn Perception,
    perceived: &Perceived,
    state: &PolicyState,
    rng: &mut ChaCha8Rng,
    repairs: &mut RepairCounts,
) -> Result<(HighLevelAction, Vec<f32>), PluginError> {
    let s = exploration_step(policy, perception, perceived, state, rng, repairs)?;
    Ok((s.high_level, s.action))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Algorithm 1's mixing rate matches ε within 5 binomial standard
    /// deviations, and no exploration happens during the warm-up.
    #[test]
    fn mixing_rate_matches_epsilon_and_warmup_is_respected() {
        for &eps in &[0.0, 0.1, 0.2, 0.5, 0.9, 1.0] {
            let s = Schedule {
                epsilon: eps,
                warmup_steps: 2_000,
                learning_starts: 100,
            };
            let mut rng = ChaCha8Rng::seed_from_u64(42);
            let n = 40_000u64;
            let mut explored = 0u64;
            for step in 0..s.warmup_steps + n {
                let src = s.draw(step, &mut rng);
                if step < s.warmup_steps {
                    assert_ne!(src, ActionSource::Explorer, "explored in warm-up at {step}");
                    assert_eq!(src == ActionSource::Random, step < 100);
                } else if src == ActionSource::Explorer {
                    explored += 1;
                }
            }
            let p = explored as f64 / n as f64;
            let sd = (eps * (1.0 - eps) / n as f64).sqrt();
            assert!((p - eps).abs() <= 5.0 * sd + 1e-12, "eps {eps}: rate {p}");
            if eps == 0.0 {
                assert_eq!(explored, 0);
            }
        }
    }
}
