//! The position of a ChaCha8 generator in the same JSON layout as the
//! host's `explorllm::rng::SavedRng`, so the tabular learner's state is the
//! same bytes natively and in its Wasm component.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct SavedRng {
    seed: String,
    stream: u64,
    word_pos: String,
}

impl SavedRng {
    pub(crate) fn save(rng: &ChaCha8Rng) -> Self {
        SavedRng {
            seed: rng.get_seed().iter().map(|b| format!("{b:02x}")).collect(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    pub(crate) fn restore(&self) -> Result<ChaCha8Rng, String> {
        use rand::SeedableRng;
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
