//! Aggregates over seeds: mean ± sample standard deviation, and the
//! interquartile mean (IQM) with a percentile-bootstrap confidence interval
//! over seeds (the recommendation of Agarwal et al. 2021, "Deep RL at the
//! edge of the statistical precipice").

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::rng::stream;

/// Bootstrap resamples behind each interval: 2 000 is plenty for a 95 %
/// percentile interval over a handful of seeds.
pub const BOOTSTRAP_REPS: usize = 2000;

/// Mean of `v` (0 for none).
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Sample standard deviation (n − 1); 0 for fewer than two values.
pub fn std(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Interquartile mean: the mean after dropping `floor(n/4)` values at each
/// end of the sorted list (scipy's `trim_mean(v, 0.25)`).
pub fn iqm(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let k = s.len() / 4;
    mean(&s[k..s.len() - k])
}

/// A 95 % percentile-bootstrap interval of the IQM over `v`, seeded.
pub fn iqm_ci(v: &[f64], seed: u64) -> (f64, f64) {
    if v.len() < 2 {
        let x = mean(v);
        return (x, x);
    }
    let mut rng = stream(seed, "bootstrap");
    let mut stats: Vec<f64> = (0..BOOTSTRAP_REPS)
        .map(|_| {
            let sample: Vec<f64> = (0..v.len())
                .map(|_| v[rng.random_range(0..v.len())])
                .collect();
            iqm(&sample)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    let lo = stats[(0.025 * BOOTSTRAP_REPS as f64) as usize];
    let hi = stats[((0.975 * BOOTSTRAP_REPS as f64) as usize).min(BOOTSTRAP_REPS - 1)];
    (lo, hi)
}

/// Everything a table cell can show about one quantity over seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Seeds aggregated.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
    /// Interquartile mean.
    pub iqm: f64,
    /// 95 % bootstrap interval of the IQM.
    pub iqm_ci: (f64, f64),
    /// The per-seed values.
    pub values: Vec<f64>,
}

impl Summary {
    /// Summarises per-seed values.
    pub fn of(values: &[f64]) -> Self {
        Summary {
            n: values.len(),
            mean: mean(values),
            std: std(values),
            iqm: iqm(values),
            iqm_ci: iqm_ci(values, 0),
            values: values.to_vec(),
        }
    }

    /// `0.86±0.05`.
    pub fn mean_std(&self) -> String {
        format!("{:.2}±{:.2}", self.mean, self.std)
    }

    /// `0.86 [0.80, 0.90]`.
    pub fn iqm_text(&self) -> String {
        format!(
            "{:.2} [{:.2}, {:.2}]",
            self.iqm, self.iqm_ci.0, self.iqm_ci.1
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        let v = [1.0, 2.0, 3.0, 4.0, 100.0, -50.0, 5.0, 6.0];
        assert_eq!(mean(&[1.0, 2.0, 3.0]), 2.0);
        assert!((std(&[1.0, 2.0, 3.0]) - 1.0).abs() < 1e-12);
        // sorted: -50 1 2 3 4 5 6 100, drop 2 each side: 2 3 4 5
        assert_eq!(iqm(&v), 3.5);
        let (lo, hi) = iqm_ci(&v, 0);
        assert!(lo <= 3.5 && 3.5 <= hi && lo < hi, "{lo} {hi}");
        assert_eq!(iqm_ci(&v, 0), iqm_ci(&v, 0), "seeded");
        assert_eq!(Summary::of(&[0.5]).mean_std(), "0.50±0.00");
    }
}
