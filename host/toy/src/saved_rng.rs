//! The exact position of a ChaCha8 generator, as a checkpoint stores it.
//!
//! One definition for the host (`explorllm::rng::SavedRng` re-exports it:
//! the trainer's Algorithm 1 and action streams) and for the tabular
//! learner, natively and in its Wasm component, so a saved state is the
//! same bytes everywhere.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The exact position of a [`ChaCha8Rng`], as stored in a checkpoint.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SavedRng {
    /// The 32-byte key, hex.
    pub seed: String,
    /// The stream id.
    pub stream: u64,
    /// The word position, as a decimal string (it is a u128).
    pub word_pos: String,
}

impl SavedRng {
    /// Captures a generator's position.
    pub fn save(rng: &ChaCha8Rng) -> Self {
        SavedRng {
            seed: rng.get_seed().iter().map(|b| format!("{b:02x}")).collect(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// Rebuilds the generator at the saved position.
    pub fn restore(&self) -> Result<ChaCha8Rng, String> {
        if self.seed.len() != 64 {
            return Err(format!(
                "an RNG seed has 64 hex digits, not {}",
                self.seed.len()
            ));
        }
        let mut key = [0u8; 32];
        for (i, k) in key.iter_mut().enumerate() {
            *k = u8::from_str_radix(&self.seed[2 * i..2 * i + 2], 16)
                .map_err(|e| format!("bad RNG seed: {e}"))?;
        }
        let mut rng = ChaCha8Rng::from_seed(key);
        rng.set_stream(self.stream);
        rng.set_word_pos(
            self.word_pos
                .parse()
                .map_err(|e| format!("bad RNG word position: {e}"))?,
        );
        Ok(rng)
    }
}
