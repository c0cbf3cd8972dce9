//! Openings of long-horizon training episodes (`[task] opening_fraction`).
//!
//! An opening lets the exploration policy act alone at the start of an
//! episode until it has put a drawn number of letters into their bowls, and
//! hands the scene to Algorithm 1 from there. The agent then starts more
//! often among moved letters and filled bowls: the states in which
//! `explorllm qmap --after-places` found the long-horizon actor's residual
//! unlearned while its first scene's was (docs/results/lh-paper). Nothing
//! of the opening reaches the learner, and its steps are not training
//! steps. Not the paper's protocol, which starts every episode from the
//! reset scene.

use explorllm_api::ExplorationPolicy;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::affordance::RepairCounts;
use crate::env::Env;
use crate::error::Result;
use crate::explore::exploration_action;

/// Steps of the episode's cap an opening leaves to the agent at least.
pub const STEPS_LEFT: u32 = 2;

/// Counters of the openings over a run (saved in checkpoints).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct OpeningCounts {
    /// Episodes that began with an opening.
    pub episodes: u64,
    /// Simulator steps the openings took (not training steps).
    pub steps: u64,
    /// Good places the openings made.
    pub places: u64,
    /// Openings cut short: a policy call failed, or the cap came first.
    pub short: u64,
}

/// How one opening went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Opening {
    /// Steps taken.
    pub steps: u32,
    /// Good places made.
    pub places: u32,
    /// The episode ended during the opening (it must be reset).
    pub ended: bool,
}

/// Plays the exploration policy `policy` in `env` (just reset) until it has
/// made `places` good places (a place whose step has no error), a policy
/// call fails, or only [`STEPS_LEFT`] steps of the episode's cap remain.
/// `seed` seeds the policy's sampling for this opening alone, so that an
/// episode's opening is a function of the run seed and the episode.
pub fn play_opening(
    env: &mut Env,
    policy: &mut dyn ExplorationPolicy,
    places: u32,
    seed: u64,
    counts: &mut OpeningCounts,
) -> Result<Opening> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut repairs = RepairCounts::default();
    let limit = env.task().max_steps.saturating_sub(STEPS_LEFT);
    let mut o = Opening {
        steps: 0,
        places: 0,
        ended: false,
    };
    counts.episodes += 1;
    while o.places < places {
        if o.steps >= limit {
            counts.short += 1;
            break;
        }
        let state = env.policy_state();
        let Ok((_, action)) = exploration_action(
            policy,
            env.perception(),
            env.perceived(),
            &state,
            &mut rng,
            &mut repairs,
        ) else {
            counts.short += 1;
            break;
        };
        let s = env.step(&action)?;
        o.steps += 1;
        counts.steps += 1;
        if s.good_place() {
            o.places += 1;
            counts.places += 1;
        }
        if s.result.terminated || s.result.truncated {
            o.ended = true;
            break;
        }
    }
    Ok(o)
}
