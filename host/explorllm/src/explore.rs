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
    ACTION_DIM, AffordanceMap, ExplorationPolicy, HighLevelAction, PluginError, Point, PolicyState,
    Primitive, RESIDUAL_PX,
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
    /// Picks whose residual `[train] uniform_residual` drew uniformly.
    /// Absent in checkpoints written before the option existed.
    #[serde(default)]
    pub uniform_residuals: u64,
}

/// A uniformly random 9-D action in [-1, 1].
pub fn random_action(rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..ACTION_DIM)
        .map(|_| rng.random_range(-1.0f32..=1.0))
        .collect()
}

/// `[train] uniform_residual`: with probability `q` (one draw of `rng`), a
/// pick keeps its object and takes a residual drawn uniformly from the
/// square of ±[`RESIDUAL_PX`] per axis; the result is in perception's
/// encoding, as an exploration action is stored. Returns the action to
/// execute and store, and whether it was replaced. A place, an action that
/// does not decode (the step reports that itself) and a draw above `q` are
/// returned as they came.
pub fn with_uniform_residual(
    perception: &dyn Perception,
    perceived: &Perceived,
    action: Vec<f32>,
    q: f64,
    rng: &mut ChaCha8Rng,
) -> (Vec<f32>, bool) {
    let j: f64 = rng.random();
    if j >= q {
        return (action, false);
    }
    let Ok(d) = perception.decode(&action, perceived) else {
        return (action, false);
    };
    if d.primitive != Primitive::Pick {
        return (action, false);
    }
    let residual = Point {
        x: rng.random_range(-1.0f32..=1.0) * RESIDUAL_PX,
        y: rng.random_range(-1.0f32..=1.0) * RESIDUAL_PX,
    };
    (perception.encode(Primitive::Pick, d.object, residual), true)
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

    fn scene() -> Perceived {
        let object = |i: usize| explorllm_api::PolicyObject {
            label: format!("object {i}"),
            kind: explorllm_api::ObjectKind::Letter,
            name: "O".into(),
            color: "blue".into(),
            centre: Point {
                x: 40.0 * i as f32,
                y: 30.0,
            },
            bbox: explorllm_api::BBox {
                min: Point::default(),
                max: Point::default(),
            },
            present: i != 4,
        };
        Perceived {
            objects: (0..explorllm_api::NUM_OBJECTS).map(object).collect(),
            ..Perceived::default()
        }
    }

    /// `uniform_residual` replaces picks at its rate, keeps their object,
    /// spreads the residual over the whole square and leaves places alone.
    #[test]
    fn uniform_residual_replaces_picks_at_its_rate_and_keeps_the_object() {
        let perception = crate::perception::DefaultPerception::default();
        let perceived = scene();
        let q = 0.3;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (n, mut replaced) = (20_000u32, 0u32);
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        let mut quadrants = [0u32; 4];
        for k in 0..n {
            let object = [0u32, 2, 5][k as usize % 3];
            let residual = Point { x: 3.0, y: -2.0 };
            let action = perception.encode(Primitive::Pick, object, residual);
            // A learner's action: scores and residual off the canonical ±1.
            let mut raw = action.clone();
            raw[1 + object as usize] = 0.4;
            let (a, r) = with_uniform_residual(&perception, &perceived, raw.clone(), q, &mut rng);
            let d = perception.decode(&a, &perceived).unwrap();
            assert_eq!(d.primitive, Primitive::Pick);
            assert_eq!(d.object, object);
            if !r {
                assert_eq!(a, raw, "a pick not drawn is returned as it came");
                continue;
            }
            replaced += 1;
            let e = [d.residual.x, d.residual.y];
            for i in 0..2 {
                assert!(e[i].abs() <= RESIDUAL_PX);
                lo[i] = lo[i].min(e[i]);
                hi[i] = hi[i].max(e[i]);
            }
            quadrants[usize::from(e[0] > 0.0) + 2 * usize::from(e[1] > 0.0)] += 1;
        }
        let p = f64::from(replaced) / f64::from(n);
        let sd = (q * (1.0 - q) / f64::from(n)).sqrt();
        assert!((p - q).abs() <= 5.0 * sd, "rate {p} against {q}");
        for i in 0..2 {
            assert!(
                lo[i] < -0.95 * RESIDUAL_PX && hi[i] > 0.95 * RESIDUAL_PX,
                "axis {i}: {lo:?} {hi:?}"
            );
        }
        for c in quadrants {
            let share = f64::from(c) / f64::from(replaced);
            assert!((share - 0.25).abs() < 0.03, "quadrants {quadrants:?}");
        }
        // A place is never replaced, whatever the draw.
        let place = perception.encode(Primitive::Place, 1, Point::default());
        for _ in 0..200 {
            let (a, r) =
                with_uniform_residual(&perception, &perceived, place.clone(), 1.0, &mut rng);
            assert!(!r);
            assert_eq!(a, place);
        }
        // q = 0 never replaces.
        let pick = perception.encode(Primitive::Pick, 0, Point::default());
        for _ in 0..200 {
            assert!(!with_uniform_residual(&perception, &perceived, pick.clone(), 0.0, &mut rng).1);
        }
    }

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
