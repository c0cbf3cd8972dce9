//! Adam, exactly as PyTorch's `torch.optim.Adam` (no weight decay, no
//! AMSGrad), over the parameters of one [`ParamSet`]. The moments are plain
//! vectors so that checkpoints can store them.

use crate::heads::Grads;
use crate::params::ParamSet;
use candle_core::{Result, Tensor};
use rayon::prelude::*;

/// Adam state for one optimiser group.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    /// β₁.
    pub beta1: f64,
    /// β₂.
    pub beta2: f64,
    /// ε.
    pub eps: f64,
    /// Steps taken.
    pub t: u64,
    /// First moments, one vector per parameter.
    pub m: Vec<Vec<f32>>,
    /// Second moments, one vector per parameter.
    pub v: Vec<Vec<f32>>,
}

impl Adam {
    /// Zero moments for every parameter of `params`.
    pub fn new(params: &ParamSet, lr: f64, beta1: f64, beta2: f64, eps: f64) -> Self {
        let zeros: Vec<Vec<f32>> = params
            .entries()
            .iter()
            .map(|(_, v)| vec![0.0; v.elem_count()])
            .collect();
        Adam {
            lr,
            beta1,
            beta2,
            eps,
            t: 0,
            m: zeros.clone(),
            v: zeros,
        }
    }

    /// One step: `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`,
    /// `p ← p − (lr / (1−β₁ᵗ)) · m / (√v / √(1−β₂ᵗ) + ε)`. Parameters
    /// without a gradient are skipped, as PyTorch skips `grad is None`.
    pub fn step(&mut self, params: &ParamSet, grads: &Grads) -> Result<()> {
        self.t += 1;
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        let step_size = (self.lr / bc1) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        let (b1, b2, eps) = (self.beta1 as f32, self.beta2 as f32, self.eps as f32);
        // Parameters are independent: update them in parallel (same arithmetic).
        params
            .entries()
            .par_iter()
            .zip(self.m.par_iter_mut().zip(self.v.par_iter_mut()))
            .try_for_each(|((_, var), (m, v))| -> Result<()> {
                let Some(g) = grads.get(&var.as_tensor().id()) else {
                    return Ok(());
                };
                let mut p = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
                for j in 0..p.len() {
                    m[j] = b1 * m[j] + (1.0 - b1) * g[j];
                    v[j] = b2 * v[j] + (1.0 - b2) * g[j] * g[j];
                    p[j] -= step_size * m[j] / (v[j].sqrt() / bc2_sqrt + eps);
                }
                var.set(&Tensor::from_vec(p, var.shape(), var.device())?)
            })?;
        Ok(())
    }
}

/// Adam for one scalar (SB3's `log_ent_coef`), same formula.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarAdam {
    /// Steps taken.
    pub t: u64,
    /// First moment.
    pub m: f64,
    /// Second moment.
    pub v: f64,
}

impl ScalarAdam {
    /// Applies one step with gradient `g` to `x`.
    pub fn step(&mut self, x: &mut f64, g: f64, lr: f64, beta1: f64, beta2: f64, eps: f64) {
        // PyTorch computes this in f32 for an f32 parameter; f32 here too so
        // the entropy coefficient follows the same path.
        self.t += 1;
        let (b1, b2) = (beta1 as f32, beta2 as f32);
        let mut m = self.m as f32;
        let mut v = self.v as f32;
        let g = g as f32;
        m = b1 * m + (1.0 - b1) * g;
        v = b2 * v + (1.0 - b2) * g * g;
        let bc1 = 1.0 - beta1.powi(self.t as i32);
        let bc2 = 1.0 - beta2.powi(self.t as i32);
        let step_size = (lr / bc1) as f32;
        let p = *x as f32 - step_size * m / (v.sqrt() / (bc2.sqrt() as f32) + eps as f32);
        self.m = f64::from(m);
        self.v = f64::from(v);
        *x = f64::from(p);
    }
}
