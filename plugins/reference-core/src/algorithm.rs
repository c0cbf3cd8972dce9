//! `RandomAlgorithm`: uniformly random actions, the learner that learns nothing.

use crate::SplitMix64;
use explorllm_api::{
    ACTION_DIM, AgentObservation, Algorithm, Metric, PluginError, PluginInfo, Transition,
};

/// Seed used when the settings give none.
const DEFAULT_SEED: u64 = 0;
/// First bytes of a saved state, to refuse foreign data.
const STATE_MAGIC: &[u8; 8] = b"rndalg01";

/// Random actions in `[-1, 1)`; `deterministic` gives the mode, all zeros.
/// Settings: `seed = N` (TOML, optional).
#[derive(Debug, Clone)]
pub struct RandomAlgorithm {
    rng: SplitMix64,
    transitions: u64,
}

impl Default for RandomAlgorithm {
    fn default() -> Self {
        RandomAlgorithm {
            rng: SplitMix64::new(DEFAULT_SEED),
            transitions: 0,
        }
    }
}

impl Algorithm for RandomAlgorithm {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "random-algorithm".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "uniformly random actions; learns nothing".into(),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        for line in settings
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
        {
            let parsed = line
                .split_once('=')
                .filter(|(k, _)| k.trim() == "seed")
                .and_then(|(_, v)| v.trim().parse::<u64>().ok());
            match parsed {
                Some(seed) => self.rng = SplitMix64::new(seed),
                None => {
                    return Err(PluginError::InvalidInput(format!(
                        "random-algorithm understands only `seed = <integer>`, not `{line}`"
                    )));
                }
            }
        }
        Ok(())
    }

    fn act(
        &mut self,
        observation: &AgentObservation,
        deterministic: bool,
    ) -> Result<Vec<f32>, PluginError> {
        if observation.num_objects == 0 {
            return Err(PluginError::InvalidInput(
                "observation has no object slots".into(),
            ));
        }
        if deterministic {
            return Ok(vec![0.0; ACTION_DIM]);
        }
        Ok((0..ACTION_DIM)
            .map(|_| self.rng.next_f32() * 2.0 - 1.0)
            .collect())
    }

    fn observe(&mut self, transition: &Transition) -> Result<(), PluginError> {
        if transition.action.len() != ACTION_DIM {
            return Err(PluginError::InvalidInput(format!(
                "transition action has {} values, expected {ACTION_DIM}",
                transition.action.len()
            )));
        }
        self.transitions += 1;
        Ok(())
    }

    fn update(&mut self) -> Result<Vec<Metric>, PluginError> {
        if self.transitions == 0 {
            return Ok(Vec::new());
        }
        Ok(vec![Metric::new("transitions", self.transitions as f64)])
    }

    fn save_state(&mut self) -> Result<Vec<u8>, PluginError> {
        let mut out = STATE_MAGIC.to_vec();
        out.extend_from_slice(&self.rng.state().to_le_bytes());
        out.extend_from_slice(&self.transitions.to_le_bytes());
        Ok(out)
    }

    fn load_state(&mut self, state: &[u8]) -> Result<(), PluginError> {
        if state.len() != 24 || &state[..8] != STATE_MAGIC {
            return Err(PluginError::InvalidInput(
                "not a random-algorithm state: pass bytes written by its save_state".into(),
            ));
        }
        let word = |i: usize| u64::from_le_bytes(state[i..i + 8].try_into().expect("8 bytes"));
        self.rng = SplitMix64::new(word(8));
        self.transitions = word(16);
        Ok(())
    }
}
