//! The host's low-level sampling (paper §IV-C): the residual is drawn from
//! the affordance map, with probability proportional to its values — not
//! its argmax — so a sub-optimal map still explores and RL can correct it.
//!
//! Maps are checked before sampling, and the rule for bad ones is fixed:
//!
//! | map | what the host does | counted as |
//! |---|---|---|
//! | wrong size | rejected: act at the detected centre (zero residual) | `rejected` |
//! | any NaN or infinity | rejected: act at the detected centre | `rejected` |
//! | negative values | clamped to zero | `clamped` |
//! | all zero (after clamping) | replaced by a uniform map | `uniform` |
//!
//! A rejected map does not stop the episode; a sandbox fault in the call
//! that should have produced it is treated like a rejected map.

use explorllm_api::{AffordanceMap, Point, RESIDUAL_PX};
use rand::Rng;
use serde::Serialize;

/// What the host had to do to a map before sampling it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MapVerdict {
    /// The map was fine.
    Ok,
    /// Negative values were clamped to zero.
    Clamped,
    /// The map was all zero and was replaced by a uniform one.
    Uniform,
    /// The map was refused (wrong size, NaN or infinity): zero residual.
    Rejected,
}

/// Counts of [`MapVerdict`]s over an evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct MapCounts {
    /// Maps used as they were.
    pub ok: u32,
    /// Maps with negative values clamped.
    pub clamped: u32,
    /// All-zero maps replaced by a uniform one.
    pub uniform: u32,
    /// Maps refused.
    pub rejected: u32,
}

impl MapCounts {
    /// Adds one verdict.
    pub fn add(&mut self, v: MapVerdict) {
        match v {
            MapVerdict::Ok => self.ok += 1,
            MapVerdict::Clamped => self.clamped += 1,
            MapVerdict::Uniform => self.uniform += 1,
            MapVerdict::Rejected => self.rejected += 1,
        }
    }
    /// Maps that needed any intervention.
    pub fn repaired(&self) -> u32 {
        self.clamped + self.uniform + self.rejected
    }
}

/// Draws a residual (pixels, relative to the crop's centre, which is the
/// detected centre) from `map` over a `crop_w × crop_h` crop. A pixel is
/// chosen with probability proportional to its value, and the point is
/// uniform within that pixel; the result is clipped to ±[`RESIDUAL_PX`].
pub fn sample_residual(
    map: &AffordanceMap,
    crop_w: u32,
    crop_h: u32,
    rng: &mut impl Rng,
) -> (Point, MapVerdict) {
    let n = crop_w as usize * crop_h as usize;
    if map.width != crop_w || map.height != crop_h || map.values.len() != n || n == 0 {
        return (Point::default(), MapVerdict::Rejected);
    }
    if map.values.iter().any(|v| !v.is_finite()) {
        return (Point::default(), MapVerdict::Rejected);
    }
    let mut verdict = MapVerdict::Ok;
    let mut weights: Vec<f64> = map
        .values
        .iter()
        .map(|&v| {
            if v < 0.0 {
                verdict = MapVerdict::Clamped;
                0.0
            } else {
                v as f64
            }
        })
        .collect();
    let mut total: f64 = weights.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        weights.fill(1.0);
        total = n as f64;
        verdict = MapVerdict::Uniform;
    }
    let mut u = rng.random::<f64>() * total;
    let mut chosen = n - 1;
    for (i, w) in weights.iter().enumerate() {
        if u < *w {
            chosen = i;
            break;
        }
        u -= w;
    }
    // Never land on a zero-weight pixel through rounding at the end.
    if weights[chosen] == 0.0 {
        chosen = weights.iter().rposition(|w| *w > 0.0).unwrap_or(chosen);
    }
    let col = (chosen % crop_w as usize) as f32;
    let row = (chosen / crop_w as usize) as f32;
    let x = col + rng.random::<f32>() - crop_w as f32 / 2.0;
    let y = row + rng.random::<f32>() - crop_h as f32 / 2.0;
    (
        Point {
            x: x.clamp(-RESIDUAL_PX, RESIDUAL_PX),
            y: y.clamp(-RESIDUAL_PX, RESIDUAL_PX),
        },
        verdict,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn map(values: Vec<f32>) -> AffordanceMap {
        AffordanceMap {
            width: 4,
            height: 4,
            values,
        }
    }

    #[test]
    fn samples_in_proportion_not_argmax() {
        // Two pixels: weight 3 at (0, 0), weight 1 at (3, 3).
        let mut v = vec![0.0; 16];
        v[0] = 3.0;
        v[15] = 1.0;
        let m = map(v);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut first = 0;
        for _ in 0..4000 {
            let (p, verdict) = sample_residual(&m, 4, 4, &mut rng);
            assert_eq!(verdict, MapVerdict::Ok);
            if p.x < 0.0 {
                assert!(
                    (-2.0..-1.0).contains(&p.x) && (-2.0..-1.0).contains(&p.y),
                    "{p:?}"
                );
                first += 1;
            } else {
                assert!(
                    (1.0..2.0).contains(&p.x) && (1.0..2.0).contains(&p.y),
                    "{p:?}"
                );
            }
        }
        let share = first as f64 / 4000.0;
        assert!((share - 0.75).abs() < 0.03, "{share}");
    }

    #[test]
    fn bad_maps_follow_the_documented_rule() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut nan = vec![1.0; 16];
        nan[3] = f32::NAN;
        assert_eq!(
            sample_residual(&map(nan), 4, 4, &mut rng),
            (Point::default(), MapVerdict::Rejected)
        );
        let mut inf = vec![1.0; 16];
        inf[3] = f32::INFINITY;
        assert_eq!(
            sample_residual(&map(inf), 4, 4, &mut rng).1,
            MapVerdict::Rejected
        );
        assert_eq!(
            sample_residual(&map(vec![1.0; 15]), 4, 4, &mut rng).1,
            MapVerdict::Rejected
        );
        assert_eq!(
            sample_residual(&map(vec![1.0; 16]), 5, 4, &mut rng).1,
            MapVerdict::Rejected
        );
        assert_eq!(
            sample_residual(&map(vec![0.0; 16]), 4, 4, &mut rng).1,
            MapVerdict::Uniform
        );
        // Negative everywhere but one pixel: clamped, and always that pixel.
        let mut neg = vec![-5.0; 16];
        neg[5] = 0.5;
        for _ in 0..50 {
            let (p, v) = sample_residual(&map(neg.clone()), 4, 4, &mut rng);
            assert_eq!(v, MapVerdict::Clamped);
            assert!(
                (-1.0..0.0).contains(&p.x) && (-1.0..0.0).contains(&p.y),
                "{p:?}"
            );
        }
        let mut counts = MapCounts::default();
        for v in [
            MapVerdict::Ok,
            MapVerdict::Clamped,
            MapVerdict::Uniform,
            MapVerdict::Rejected,
        ] {
            counts.add(v);
        }
        assert_eq!(counts.repaired(), 3);
    }

    #[test]
    fn residual_is_clipped_to_the_residual_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut v = vec![0.0; 40 * 40];
        v[0] = 1.0;
        let m = AffordanceMap {
            width: 40,
            height: 40,
            values: v,
        };
        let (p, _) = sample_residual(&m, 40, 40, &mut rng);
        assert_eq!((p.x, p.y), (-RESIDUAL_PX, -RESIDUAL_PX));
    }
}
