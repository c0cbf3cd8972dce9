//! Seeded random streams that can be saved in a checkpoint and restored
//! exactly, and the seed derivation shared by training and evaluation.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// SplitMix64 finaliser: mixes a 64-bit value into a well-spread one.
pub fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A seed for purpose `domain` (a short tag) and index `k` of run `seed`.
/// Different domains never share a stream, so training episodes, evaluation
/// episodes and Algorithm 1's draws are independent.
pub fn derive_seed(seed: u64, domain: &str, k: u64) -> u64 {
    let mut h = splitmix64(seed);
    for b in domain.bytes() {
        h = splitmix64(h ^ u64::from(b));
    }
    splitmix64(h ^ splitmix64(k))
}

/// A ChaCha8 generator for `(seed, domain)`.
pub fn stream(seed: u64, domain: &str) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(seed, domain, 0))
}

/// The exact position of a [`ChaCha8Rng`], as stored in a checkpoint (one
/// definition, shared with the tabular learner's Wasm build).
pub use explorllm_toy::SavedRng;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn saved_rng_continues_the_same_sequence() {
        let mut a = stream(7, "x");
        for _ in 0..13 {
            let _: u32 = a.random();
        }
        let mut b = SavedRng::save(&a).restore().unwrap();
        for _ in 0..100 {
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
        assert_ne!(derive_seed(1, "train", 0), derive_seed(1, "eval", 0));
        assert_ne!(derive_seed(1, "train", 0), derive_seed(1, "train", 1));
    }
}
