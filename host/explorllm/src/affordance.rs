//! Sampling a residual from a low-level affordance map (paper §IV-B): the
//! point is drawn stochastically, with probability proportional to the map,
//! not taken at the arg-max, so a sub-optimal map still yields counter-examples
//! that RL can learn from.
//!
//! Repair rule for maps that break the contract (finite, non-negative,
//! `CROP_SIZE`² values), applied in this order and each counted once per map:
//! 1. wrong shape (dimensions or length) → the whole map is replaced by a
//!    uniform one (`shape`);
//! 2. NaN or ±∞ values → set to 0 (`non_finite`);
//! 3. negative values → set to 0 (`negative`);
//! 4. nothing positive left → uniform over the crop (`all_zero`).
//!
//! Within the drawn pixel the point is uniform, so residuals are continuous.

use explorllm_api::{AffordanceMap, CROP_SIZE};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// How many maps needed each repair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RepairCounts {
    /// Maps sampled in total.
    pub maps: u64,
    /// Maps of the wrong shape (replaced by a uniform map).
    pub shape: u64,
    /// Maps with NaN or infinite values.
    pub non_finite: u64,
    /// Maps with negative values.
    pub negative: u64,
    /// Maps with no positive mass (after the repairs above).
    pub all_zero: u64,
}

impl RepairCounts {
    /// Maps that needed any repair.
    pub fn repaired(&self) -> u64 {
        self.shape + self.non_finite + self.negative + self.all_zero
    }
}

/// Draws a point `(u, v)` in crop pixel coordinates (column, row; in
/// `[0, CROP_SIZE)`) from `map`, repairing it as the module docs say.
pub fn sample_point(
    map: &AffordanceMap,
    rng: &mut impl Rng,
    counts: &mut RepairCounts,
) -> (f32, f32) {
    counts.maps += 1;
    let n = CROP_SIZE * CROP_SIZE;
    let mut w: Vec<f64>;
    if map.width as usize != CROP_SIZE || map.height as usize != CROP_SIZE || map.values.len() != n
    {
        counts.shape += 1;
        w = vec![1.0; n];
    } else {
        w = map.values.iter().map(|&v| f64::from(v)).collect();
        if w.iter().any(|v| !v.is_finite()) {
            counts.non_finite += 1;
            w.iter_mut()
                .filter(|v| !v.is_finite())
                .for_each(|v| *v = 0.0);
        }
        if w.iter().any(|&v| v < 0.0) {
            counts.negative += 1;
            w.iter_mut().filter(|v| **v < 0.0).for_each(|v| *v = 0.0);
        }
        if !w.iter().any(|&v| v > 0.0) {
            counts.all_zero += 1;
            w = vec![1.0; n];
        }
    }
    let total: f64 = w.iter().sum();
    let mut target = rng.random::<f64>() * total;
    let mut idx = n - 1;
    for (i, &v) in w.iter().enumerate() {
        if target < v {
            idx = i;
            break;
        }
        target -= v;
    }
    // Floating-point leftovers must never land on a zero-mass pixel.
    while w[idx] <= 0.0 && idx > 0 {
        idx -= 1;
    }
    let u = (idx % CROP_SIZE) as f32 + rng.random::<f32>();
    let v = (idx / CROP_SIZE) as f32 + rng.random::<f32>();
    (u, v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn map(values: Vec<f32>) -> AffordanceMap {
        AffordanceMap {
            width: CROP_SIZE as u32,
            height: CROP_SIZE as u32,
            values,
        }
    }

    #[test]
    fn samples_follow_the_map() {
        let n = CROP_SIZE * CROP_SIZE;
        let mut v = vec![0.0; n];
        v[3] = 1.0; // (3, 0)
        v[CROP_SIZE * 10 + 5] = 3.0; // (5, 10)
        let m = map(v);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut c = RepairCounts::default();
        let trials = 20_000;
        let mut hits = 0;
        for _ in 0..trials {
            let (u, y) = sample_point(&m, &mut rng, &mut c);
            let (iu, iy) = (u as usize, y as usize);
            assert!((iu, iy) == (3, 0) || (iu, iy) == (5, 10), "({u}, {y})");
            hits += usize::from((iu, iy) == (5, 10));
        }
        // p = 0.75; 5 sigma of a binomial with n = 20000 is 0.015.
        let p = hits as f64 / trials as f64;
        assert!((p - 0.75).abs() < 0.015, "{p}");
        assert_eq!(c.repaired(), 0);
        assert_eq!(c.maps, trials);
    }

    #[test]
    fn broken_maps_are_repaired_and_counted() {
        let n = CROP_SIZE * CROP_SIZE;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut c = RepairCounts::default();
        let mut v = vec![-1.0; n];
        v[7] = f32::NAN;
        v[9] = 2.0;
        for _ in 0..50 {
            let (u, y) = sample_point(&map(v.clone()), &mut rng, &mut c);
            assert_eq!((u as usize, y as usize), (9, 0));
        }
        assert_eq!((c.non_finite, c.negative, c.all_zero), (50, 50, 0));
        sample_point(&map(vec![0.0; n]), &mut rng, &mut c);
        assert_eq!(c.all_zero, 1);
        sample_point(&map(vec![1.0; 5]), &mut rng, &mut c);
        assert_eq!(c.shape, 1);
        assert_eq!(c.maps, 52);
    }
}
