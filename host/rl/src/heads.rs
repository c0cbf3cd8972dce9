//! The SAC heads (actor MLP with mean and log-std layers, the two Q MLPs)
//! with hand-written backward passes.
//!
//! The heads are where the batch meets the 256-wide layers, and candle 0.11
//! sends every elementwise op of 65 536 or more values (256 × 256) through
//! a spinning thread pool of its own that fights rayon's on two cores
//! (DESIGN.md §6: elementwise ops are its weak spot). So the heads run
//! outside candle's autograd: the matrix products are candle matmuls on
//! plain tensors (gemm, fast), bias, ReLU and the backward pass are plain
//! loops here, and their gradients go straight to Adam. The encoders below
//! them stay on candle's autograd, fed the features' gradient.

use crate::params::Init;
use candle_core::{Device, Result, Tensor, TensorId, Var};
use std::collections::HashMap;

/// Gradients by parameter, as Adam takes them.
pub type Grads = HashMap<TensorId, Vec<f32>>;

/// A fully connected layer `y = x Wᵀ + b` (PyTorch layout and
/// initialisation, `U(±1/√in)`), optionally followed by a ReLU.
#[derive(Debug, Clone)]
pub struct Dense {
    /// `[out, in]`.
    pub w: Var,
    /// `[out]`.
    pub b: Var,
    relu: bool,
    out: usize,
}

impl Dense {
    /// Creates `name.weight` and `name.bias`.
    pub fn new(init: &mut Init, name: &str, inp: usize, out: usize, relu: bool) -> Result<Self> {
        let bound = 1.0 / (inp as f32).sqrt();
        let wv = init.uniform(inp * out, bound);
        let w = init.add(&format!("{name}.weight"), wv, &[out, inp])?;
        let bv = init.uniform(out, bound);
        let b = init.add(&format!("{name}.bias"), bv, &[out])?;
        Ok(Dense { w, b, relu, out })
    }

    /// Output rows `[rows, out]` as a flat vector.
    fn forward(&self, x: &Tensor) -> Result<Vec<f32>> {
        let rows = x.dim(0)?;
        let mut y = x
            .matmul(&self.w.as_tensor().detach().t()?)?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let b = self.b.as_tensor().to_vec1::<f32>()?;
        for r in 0..rows {
            let row = &mut y[r * self.out..(r + 1) * self.out];
            for (v, bb) in row.iter_mut().zip(&b) {
                *v += bb;
                if self.relu && *v < 0.0 {
                    *v = 0.0;
                }
            }
        }
        Ok(y)
    }

    /// Backward from `g = ∂L/∂y` (`[rows, out]`, consumed); `x` the layer's
    /// input, `y` its output. Adds `∂L/∂W`, `∂L/∂b` to `grads`, returns `∂L/∂x`.
    fn backward(
        &self,
        x: &Tensor,
        y: &[f32],
        mut g: Vec<f32>,
        grads: Option<&mut Grads>,
    ) -> Result<Vec<f32>> {
        let rows = x.dim(0)?;
        if self.relu {
            for (gv, yv) in g.iter_mut().zip(y) {
                if *yv <= 0.0 {
                    *gv = 0.0;
                }
            }
        }
        let mut db = vec![0.0f32; self.out];
        for r in 0..rows {
            for (d, gv) in db.iter_mut().zip(&g[r * self.out..(r + 1) * self.out]) {
                *d += gv;
            }
        }
        let gt = Tensor::from_vec(g, (rows, self.out), &Device::Cpu)?;
        let dx = gt
            .matmul(&self.w.as_tensor().detach())?
            .flatten_all()?
            .to_vec1::<f32>()?;
        if let Some(grads) = grads {
            let dw = gt.t()?.matmul(x)?.flatten_all()?.to_vec1::<f32>()?;
            add_grad(grads, &self.w, dw);
            add_grad(grads, &self.b, db);
        }
        Ok(dx)
    }
}

fn add_grad(grads: &mut Grads, var: &Var, g: Vec<f32>) {
    match grads.get_mut(&var.as_tensor().id()) {
        Some(acc) => acc.iter_mut().zip(g).for_each(|(a, b)| *a += b),
        None => {
            grads.insert(var.as_tensor().id(), g);
        }
    }
}

/// What a forward pass keeps for the backward pass: every layer's input and output.
#[derive(Debug, Clone)]
pub struct Tape {
    inputs: Vec<Tensor>,
    outputs: Vec<Vec<f32>>,
}

/// A stack of [`Dense`] layers (SB3's `create_mlp`: ReLU after every hidden layer).
#[derive(Debug, Clone)]
pub struct DenseMlp {
    layers: Vec<Dense>,
    widths: Vec<usize>,
}

impl DenseMlp {
    /// Layers `dims[0] → dims[1] → …`; `relu_last` also puts a ReLU after the last.
    pub fn new(init: &mut Init, name: &str, dims: &[usize], relu_last: bool) -> Result<Self> {
        let n = dims.len() - 1;
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                Dense::new(
                    init,
                    &format!("{name}.{i}"),
                    w[0],
                    w[1],
                    i + 1 < n || relu_last,
                )
            })
            .collect::<Result<_>>()?;
        Ok(DenseMlp {
            layers,
            widths: dims.to_vec(),
        })
    }

    /// Output width.
    pub fn out_dim(&self) -> usize {
        *self.widths.last().expect("an MLP has widths")
    }

    /// Forward pass over `x` `[rows, dims[0]]`; the tape is for [`DenseMlp::backward`].
    pub fn forward(&self, x: &Tensor) -> Result<(Vec<f32>, Tape)> {
        let rows = x.dim(0)?;
        let mut tape = Tape {
            inputs: Vec::with_capacity(self.layers.len()),
            outputs: Vec::with_capacity(self.layers.len()),
        };
        let mut h = x.clone();
        let mut out = Vec::new();
        for (i, l) in self.layers.iter().enumerate() {
            out = l.forward(&h)?;
            tape.inputs.push(h.clone());
            if i + 1 < self.layers.len() {
                h = Tensor::from_slice(&out, (rows, self.widths[i + 1]), &Device::Cpu)?;
            }
            tape.outputs.push(out.clone());
        }
        Ok((out, tape))
    }

    /// Backward from `∂L/∂out`; adds parameter gradients to `grads` and
    /// returns `∂L/∂x` (`[rows, dims[0]]`).
    pub fn backward(&self, tape: &Tape, g: Vec<f32>, grads: &mut Grads) -> Result<Vec<f32>> {
        let mut g = g;
        for (i, l) in self.layers.iter().enumerate().rev() {
            g = l.backward(&tape.inputs[i], &tape.outputs[i], g, Some(&mut *grads))?;
        }
        Ok(g)
    }

    /// Backward to the input only (no parameter gradients): SB3's actor
    /// loss needs `∂Q/∂a`, and the critic's gradients from it are discarded.
    pub fn backward_input(&self, tape: &Tape, g: Vec<f32>) -> Result<Vec<f32>> {
        let mut g = g;
        for (i, l) in self.layers.iter().enumerate().rev() {
            g = l.backward(&tape.inputs[i], &tape.outputs[i], g, None)?;
        }
        Ok(g)
    }
}

/// Concatenates `[rows, a]` and `[rows, b]` row by row into a `[rows, a + b]` tensor.
pub fn concat_rows(a: &[f32], b: &[f32], rows: usize) -> Result<Tensor> {
    let (wa, wb) = (a.len() / rows.max(1), b.len() / rows.max(1));
    let mut v = Vec::with_capacity(a.len() + b.len());
    for r in 0..rows {
        v.extend_from_slice(&a[r * wa..(r + 1) * wa]);
        v.extend_from_slice(&b[r * wb..(r + 1) * wb]);
    }
    Tensor::from_vec(v, (rows, wa + wb), &Device::Cpu)
}
