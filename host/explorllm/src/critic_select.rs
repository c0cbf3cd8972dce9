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

/// A trained SAC whose evaluation actions take their residual from the critic.
pub struct CriticResidual {
    sac: Sac,
    grid: usize,
}

impl CriticResidual {
    /// Wraps a trained learner; `grid` per [`check_grid`].
    pub fn new(sac: Sac, grid: u32) -> Result<Self, String> {
        check_grid(grid)?;
        Ok(CriticResidual {
            sac,
            grid: grid as usize,
        })
    }

    /// The action: the actor's mode with the residual of the highest
    /// `min(Q₁, Q₂)` among the grid points and the mode.
    pub fn choose(&mut self, observation: &AgentObservation) -> Result<Vec<f32>, PluginError> {
        let head = self
            .sac
            .probe(observation, &[])
            .map_err(PluginError::from)?;
        let mode: Vec<f32> = head.mu.iter().map(|m| m.tanh()).collect();
        let mut actions = vec![mode.clone()];
        actions.extend(residual_grid(&mode, self.grid));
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
        PluginInfo {
            name: format!("{}+critic-grid-{}", inner.name, self.grid),
            version: inner.version,
            description:
                "SAC evaluated with the critic's best residual on a grid (evaluation only)".into(),
        }
    }

    fn act(
        &mut self,
        observation: &AgentObservation,
        deterministic: bool,
    ) -> Result<Vec<f32>, PluginError> {
        if !deterministic {
            return Err(PluginError::Unsupported(
                "the critic's residual is a deterministic choice; drop --stochastic or --critic-grid"
                    .into(),
            ));
        }
        self.choose(observation)
    }

    fn observe(&mut self, _transition: &Transition) -> Result<(), PluginError> {
        Err(PluginError::Unsupported(
            "the critic-grid selector only evaluates; train the SAC learner itself".into(),
        ))
    }

    fn update(&mut self) -> Result<Vec<Metric>, PluginError> {
        Err(PluginError::Unsupported(
            "the critic-grid selector only evaluates; train the SAC learner itself".into(),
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
