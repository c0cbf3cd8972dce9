//! Named parameters with PyTorch's default initialisation from a seeded RNG.
//!
//! candle's `VarMap` initialises from an unseeded generator; a learner whose
//! runs must repeat bit for bit needs its own. [`ParamSet`] keeps the
//! parameters of one optimiser group in creation order, which is also the
//! order of checkpoints and of the Adam state.

use candle_core::{Device, Result, Tensor, Var};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The parameters of one network (one optimiser group), in creation order.
#[derive(Debug, Default)]
pub struct ParamSet {
    entries: Vec<(String, Var)>,
}

impl ParamSet {
    /// Adds a parameter with the given initial values.
    pub fn add(&mut self, name: String, values: Vec<f32>, shape: &[usize]) -> Result<Var> {
        let var = Var::from_tensor(&Tensor::from_vec(values, shape, &Device::Cpu)?)?;
        self.entries.push((name, var.clone()));
        Ok(var)
    }

    /// All parameters, in creation order.
    pub fn entries(&self) -> &[(String, Var)] {
        &self.entries
    }

    /// Number of scalar parameters.
    pub fn numel(&self) -> usize {
        self.entries.iter().map(|(_, v)| v.elem_count()).sum()
    }
}

/// Creates parameters under a name prefix, drawing initial values from `rng`.
pub struct Init<'a> {
    /// Where new parameters go.
    pub set: &'a mut ParamSet,
    /// Source of initial values.
    pub rng: &'a mut ChaCha8Rng,
    /// Prefix of every name (`actor.`, `critic.`, ...).
    pub prefix: String,
}

impl Init<'_> {
    /// `numel` values from `U(−bound, bound)`.
    pub fn uniform(&mut self, numel: usize, bound: f32) -> Vec<f32> {
        (0..numel)
            .map(|_| self.rng.random_range(-bound..=bound))
            .collect()
    }

    /// Registers `name` (prefixed) with the given values.
    pub fn add(&mut self, name: &str, values: Vec<f32>, shape: &[usize]) -> Result<Var> {
        self.set
            .add(format!("{}{}", self.prefix, name), values, shape)
    }
}
