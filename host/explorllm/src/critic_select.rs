//! The residual chosen by the critic instead of the actor's mean
//! (`explorllm eval --critic-grid N`), an evaluation-time diagnostic and
//! remedy for a unimodal actor.
//!
//! SAC's actor is a squashed diagonal Gaussian. Where the good residuals
//! form a ring (the O: the box centre is in the hole, the rim holds), its
//! mean can sit in the hole while its samples land on the rim, so the
//! deterministic action fails where sampling succeeds (`explorllm qmap`
//! shows it). This selector keeps the actor's primitive and object and
//! evaluates the twin critics over an `N × N` grid spanning the whole
//! residual range, plus the mode itself, and acts with the residual of the
//! highest `min(Q₁, Q₂)` (ties: the first grid point; the mode wins when
//! nothing beats it). It is deterministic, needs no new training, and uses
//! only what SAC already learned, in the spirit of QT-Opt's critic-side
//! action search (Kalashnikov et al., 2018). It is not the paper's
//! evaluation protocol, which takes the actor's mode; reports mark it.
//!
//! The grid asks the critic about residuals far from anything the agent
//! tried, where it was never trained (measured: no better than the mode).
//! The second candidate set, `explorllm eval --critic-samples N`, stays
//! where the actor puts its mass: `N` residuals drawn from the actor's own
//! squashed Gaussian in this state, with one fixed set of standard-normal
//! draws for every state, so that the choice is still a deterministic
//! function of the observation (a missed pick sees the same observation
//! and repeats, as the mode does). Picking among the policy's samples by
//! the critic is the policy extraction of EMaQ (Ghasemipour et al., 2021)
//! and SfBC (Chen et al., 2023).

use explorllm_api::{
    AgentObservation, Algorithm, Metric, NUM_OBJECTS, PluginError, PluginInfo, Transition,
};
use explorllm_rl::Sac;

/// Index of the residual's x component in the action vector (primitive,
/// one score per object, then x, y).
pub const RESIDUAL_X: usize = 1 + NUM_OBJECTS;

/// Index of the residual's y component.
pub const RESIDUAL_Y: usize = 2 + NUM_OBJECTS;

/// Copies of `base` whose residual runs over a `g × g` grid on `[-1, 1]²`,
/// row by row (y outer, x inner). `g` must be odd and at least 3 so that
/// the centre is a grid point.
pub fn residual_grid(base: &[f32], g: usize) -> Vec<Vec<f32>> {
    let step = 2.0 / (g.max(2) - 1) as f32;
    let mut out = Vec::with_capacity(g * g);
    for gy in 0..g {
        for gx in 0..g {
            let mut a = base.to_vec();
            a[RESIDUAL_X] = -1.0 + gx as f32 * step;
            a[RESIDUAL_Y] = -1.0 + gy as f32 * step;
            out.push(a);
        }
    }
    out
}

/// Whether `g` is a usable grid size; the message says what to pass instead.
pub fn check_grid(g: u32) -> Result<(), String> {
    if g < 3 || g.is_multiple_of(2) {
        Err(format!(
            "grid {g} must be odd and at least 3 (the centre must be a grid point)"
        ))
    } else {
        Ok(())
    }
}

/// Copies of `base` whose residual is the actor's squashed Gaussian
/// (`mu`, `log_std` over the whole action) at each of `noise`'s
/// standard-normal pairs: `tanh(mu + exp(log_std) · ε)` in the residual
/// dimensions, everything else `base`'s.
pub fn residual_samples(
    base: &[f32],
    mu: &[f32],
    log_std: &[f32],
    noise: &[[f32; 2]],
) -> Vec<Vec<f32>> {
    noise
        .iter()
        .map(|e| {
            let mut a = base.to_vec();
            for (k, i) in [RESIDUAL_X, RESIDUAL_Y].into_iter().enumerate() {
                a[i] = (mu[i] + log_std[i].exp() * e[k]).tanh();
            }
            a
        })
        .collect()
}

/// The fixed standard-normal draws of `--critic-samples n`, the same for
/// every state and every run (seeded by a constant).
pub fn sample_noise(n: usize) -> Vec<[f32; 2]> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_c417_1c5a_3b1e);
    (0..n)
        .map(|_| {
            [
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            ]
        })
        .collect()
}

/// Where the critic's candidate residuals come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Candidates {
    /// An `N × N` grid over the whole residual range (`--critic-grid N`).
    Grid(usize),
    /// These standard-normal draws through the actor's Gaussian in each
    /// state (`--critic-samples N`, [`sample_noise`]).
    Samples(Vec<[f32; 2]>),
}

/// A trained SAC whose evaluation actions take their residual from the critic.
pub struct CriticResidual {
    sac: Sac,
    candidates: Candidates,
}

impl CriticResidual {
    /// Wraps a trained learner; `grid` per [`check_grid`].
    pub fn new(sac: Sac, grid: u32) -> Result<Self, String> {
        check_grid(grid)?;
        Ok(CriticResidual {
            sac,
            candidates: Candidates::Grid(grid as usize),
        })
    }

    /// Wraps a trained learner that picks among `n` ≥ 1 samples of its
    /// actor's residual (and the mode) by the critic.
    pub fn from_samples(sac: Sac, n: u32) -> Result<Self, String> {
        if n == 0 {
            return Err("samples must be at least 1".into());
        }
        Ok(CriticResidual {
            sac,
            candidates: Candidates::Samples(sample_noise(n as usize)),
        })
    }

    /// The action: the actor's mode with the residual of the highest
    /// `min(Q₁, Q₂)` among the candidates and the mode.
    pub fn choose(&mut self, observation: &AgentObservation) -> Result<Vec<f32>, PluginError> {
        let head = self
            .sac
            .probe(observation, &[])
            .map_err(PluginError::from)?;
        let mode: Vec<f32> = head.mu.iter().map(|m| m.tanh()).collect();
        let mut actions = vec![mode.clone()];
        match &self.candidates {
            Candidates::Grid(g) => actions.extend(residual_grid(&mode, *g)),
            Candidates::Samples(noise) => {
                actions.extend(residual_samples(&mode, &head.mu, &head.log_std, noise))
            }
        }
        let p = self
            .sac
            .probe(observation, &actions)
            .map_err(PluginError::from)?;
        Ok(actions.swap_remove(best_index(&p.q1, &p.q2)))
    }
}

/// Index of the highest `min(q1[i], q2[i])`; the first on ties, a point
/// where either critic is NaN never chosen, 0 when nothing is finite (the mode, first in the batch).
pub fn best_index(q1: &[f32], q2: &[f32]) -> usize {
    let mut best = 0;
    let mut best_q = f32::NEG_INFINITY;
    for (i, (a, b)) in q1.iter().zip(q2).enumerate() {
        if a.is_nan() || b.is_nan() {
            continue;
        }
        let q = a.min(*b);
        if q > best_q {
            best_q = q;
            best = i;
        }
    }
    best
}

impl Algorithm for CriticResidual {
    fn info(&self) -> PluginInfo {
        let inner = self.sac.info();
        let (what, n) = match &self.candidates {
            Candidates::Grid(g) => ("grid", *g),
            Candidates::Samples(s) => ("samples", s.len()),
        };
        PluginInfo {
            name: format!("{}+critic-{what}-{n}", inner.name),
            version: inner.version,
            description: format!(
                "SAC evaluated with the critic's best residual among {what} candidates (evaluation only)"
            ),
        }
    }

    fn act(
        &mut self,
        observation: &AgentObservation,
        deterministic: bool,
    ) -> Result<Vec<f32>, PluginError> {
        if !deterministic {
            return Err(PluginError::Unsupported(
                "the critic's residual is a deterministic choice; drop --stochastic or --critic-grid/--critic-samples"
                    .into(),
            ));
        }
        self.choose(observation)
    }

    fn observe(&mut self, _transition: &Transition) -> Result<(), PluginError> {
        Err(PluginError::Unsupported(
            "the critic's residual selector only evaluates; train the SAC learner itself".into(),
        ))
    }

    fn update(&mut self) -> Result<Vec<Metric>, PluginError> {
        Err(PluginError::Unsupported(
            "the critic's residual selector only evaluates; train the SAC learner itself".into(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_covers_the_residual_square_and_keeps_the_rest() {
        let base: Vec<f32> = (0..RESIDUAL_Y + 1).map(|i| i as f32 / 10.0).collect();
        let g = residual_grid(&base, 3);
        assert_eq!(g.len(), 9);
        assert_eq!((g[0][RESIDUAL_X], g[0][RESIDUAL_Y]), (-1.0, -1.0));
        assert_eq!((g[4][RESIDUAL_X], g[4][RESIDUAL_Y]), (0.0, 0.0));
        assert_eq!((g[5][RESIDUAL_X], g[5][RESIDUAL_Y]), (1.0, 0.0));
        assert_eq!((g[8][RESIDUAL_X], g[8][RESIDUAL_Y]), (1.0, 1.0));
        for a in &g {
            assert_eq!(&a[..RESIDUAL_X], &base[..RESIDUAL_X]);
        }
        assert!(check_grid(4).is_err() && check_grid(1).is_err() && check_grid(29).is_ok());
    }

    #[test]
    fn samples_follow_the_actors_gaussian_in_the_residual_alone() {
        let n = RESIDUAL_Y + 1;
        let base: Vec<f32> = (0..n).map(|i| i as f32 / 10.0).collect();
        let mut mu = vec![0.0f32; n];
        let mut log_std = vec![0.0f32; n];
        (mu[RESIDUAL_X], mu[RESIDUAL_Y]) = (0.5, -0.2);
        (log_std[RESIDUAL_X], log_std[RESIDUAL_Y]) = ((0.1f32).ln(), (0.3f32).ln());
        let noise = [[0.0, 0.0], [1.0, -2.0]];
        let s = residual_samples(&base, &mu, &log_std, &noise);
        assert!((s[0][RESIDUAL_X] - 0.5f32.tanh()).abs() < 1e-6);
        assert!((s[1][RESIDUAL_X] - 0.6f32.tanh()).abs() < 1e-6);
        assert!((s[1][RESIDUAL_Y] - (-0.8f32).tanh()).abs() < 1e-6);
        assert!(s.iter().all(|a| a[..RESIDUAL_X] == base[..RESIDUAL_X]));
        // The draws are fixed: the same for every call, standard normal.
        let d = sample_noise(4000);
        assert_eq!(d, sample_noise(4000));
        let all: Vec<f32> = d.iter().flatten().copied().collect();
        let mean = all.iter().sum::<f32>() / all.len() as f32;
        let var = all.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / all.len() as f32;
        assert!(
            mean.abs() < 0.05 && (var - 1.0).abs() < 0.08,
            "{mean} {var}"
        );
    }

    #[test]
    fn the_pessimistic_critic_value_decides_with_the_first_on_ties() {
        // min(Q1, Q2): 0.5, 0.2, 0.9, 0.9, NaN -> index 2.
        let q1 = [0.5, 3.0, 0.9, 1.0, f32::NAN];
        let q2 = [0.7, 0.2, 1.2, 0.9, 5.0];
        assert_eq!(best_index(&q1, &q2), 2);
        // Nothing beats the mode at index 0.
        assert_eq!(best_index(&[1.0, 1.0], &[1.0, 2.0]), 0);
        assert_eq!(best_index(&[f32::NAN], &[f32::NAN]), 0);
    }
}
