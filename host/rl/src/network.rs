//! The networks: the paper's object-centric attention encoder (or a plain
//! flattening encoder for vector tasks), the squashed-Gaussian actor and the
//! twin Q critic, with SB3's structure.
//!
//! Encoder (DESIGN.md §3; the research code's `AttentionFeatureExtractor`):
//! per crop the fused convolution stack of [`crate::kernels`] (12 numbers),
//! `Linear(12→12)+ReLU` (the research code has the ReLU), a token
//! `features ‖ centre(2) ‖ in-hand(1) ‖ goal(2) ‖ index(1)` of 18, one-head
//! self-attention (q, k, v without bias, output projection with bias, scores
//! scaled by `1/√18`), then `Linear(6·18→6·18)+ReLU` and `Linear(→32)+ReLU`.
//! Absent objects (present flag 0) are masked out as attention keys.
//!
//! With [`SacConfig::miss_memory`](crate::SacConfig::miss_memory) (not the
//! paper's network) each token carries three more values, the observation's
//! miss memory `(missed, x, y)`, so tokens are 21 wide and the sizes of the
//! attention and of `fc2`/`fc3` follow.

use crate::heads::{DenseMlp, Grads, Tape};
use crate::kernels::{self, BatchStats, BnStats, KernelPath, geometry, keypoints};
use crate::params::Init;
use candle_core::{D, Result, Tensor, Var};
use std::sync::Arc;

/// Features of one object token of the paper's network: 12 crop features +
/// centre 2 + in-hand 1 + goal 2 + index 1. With the miss memory a token is
/// [`token_dim`]`(true)` wide.
pub const TOKEN_DIM: usize = geometry::FEATURES + EXTRAS;
/// Per-object values besides the crop in the paper's observation: centre x,
/// y, in-hand, goal pick, goal place, index. The learner's own count is
/// [`extras`] of its configuration.
pub const EXTRAS: usize = 6;
/// Per-object values the miss memory adds after [`EXTRAS`]: missed, and the
/// missed pick's residual x, y
/// ([`AgentObservation::missed`](explorllm_api::AgentObservation::missed)).
pub const MISS_EXTRAS: usize = 3;

/// Per-object values besides the crop: [`EXTRAS`], plus [`MISS_EXTRAS`]
/// with the miss memory.
pub const fn extras(miss_memory: bool) -> usize {
    if miss_memory {
        EXTRAS + MISS_EXTRAS
    } else {
        EXTRAS
    }
}

/// Width of one object token: the crop features and [`extras`].
pub const fn token_dim(miss_memory: bool) -> usize {
    geometry::FEATURES + extras(miss_memory)
}
/// Output of the attention encoder (research code `features_dim=32`).
pub const ATTENTION_FEATURES: usize = 32;

/// A batch of observations as the networks take it.
#[derive(Debug, Clone)]
pub struct ObsBatch {
    /// Number of observations.
    pub batch: usize,
    /// Crops as u8, `batch · objects` crops of [`geometry::CROP_LEN`] bytes
    /// (empty for vector observations).
    pub crops: Arc<Vec<u8>>,
    /// `[batch, objects, extras]` per-object values for the attention
    /// encoder (`extras` = [`extras`] of the learner's configuration), or
    /// `[batch, dim]` for vector observations.
    pub extras: Tensor,
    /// `[batch, 1, objects]` additive attention bias masking absent objects
    /// as keys, or `None` when every object is present.
    pub key_bias: Option<Tensor>,
}

/// Whether batch-norm layers use batch statistics (and learn running ones).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Training mode with gradients to the encoder.
    Train,
    /// Training-mode statistics, no gradient to the encoder's parameters
    /// (SB3's `no_grad` forwards of networks in training mode).
    TrainNoGrad,
    /// Evaluation mode: running statistics, no gradient.
    Eval,
}

/// A fully connected layer `y = x Wᵀ + b`, PyTorch layout and initialisation
/// (`U(±1/√in)` for weight and bias).
#[derive(Debug, Clone)]
pub struct Linear {
    w: Var,
    b: Option<Var>,
}

impl Linear {
    /// Creates `name.weight` `[out, in]` and, if `bias`, `name.bias` `[out]`.
    pub fn new(init: &mut Init, name: &str, inp: usize, out: usize, bias: bool) -> Result<Self> {
        let bound = 1.0 / (inp as f32).sqrt();
        let wv = init.uniform(inp * out, bound);
        let w = init.add(&format!("{name}.weight"), wv, &[out, inp])?;
        let b = if bias {
            let bv = init.uniform(out, bound);
            Some(init.add(&format!("{name}.bias"), bv, &[out])?)
        } else {
            None
        };
        Ok(Linear { w, b })
    }

    /// Applies the layer to `[rows, in]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let y = x.matmul(&self.w.t()?)?;
        match &self.b {
            Some(b) => y.broadcast_add(b),
            None => Ok(y),
        }
    }
}

/// The paper's object-centric attention encoder.
#[derive(Debug, Clone)]
pub struct AttentionEncoder {
    conv: Var,
    fc1: Linear,
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    fc2: Linear,
    fc3: Linear,
    /// Batch-norm running statistics of the convolution stack.
    pub running: BnStats,
    objects: usize,
    /// Width of one token ([`token_dim`]).
    token: usize,
    /// The stack ends with the paper's final max-pool (12 features per
    /// crop); without it the second layer's 2 × 2 positions are kept (48).
    pool: bool,
    /// The spatial soft-argmax branch's parameters
    /// ([`SacConfig::crop_keypoints`](crate::SacConfig::crop_keypoints)).
    keypoints: Option<Var>,
    path: KernelPath,
}

fn conv_init(init: &mut Init) -> Vec<f32> {
    use geometry::*;
    let mut p = vec![0.0f32; N_PARAMS];
    let b1 = 1.0 / (TAPS1 as f32).sqrt();
    let b2 = 1.0 / (TAPS2 as f32).sqrt();
    let w1 = init.uniform(C1 * TAPS1, b1);
    p[OFF_W1..OFF_B1].copy_from_slice(&w1);
    let bias1 = init.uniform(C1, b1);
    p[OFF_B1..OFF_G1].copy_from_slice(&bias1);
    p[OFF_G1..OFF_BE1].fill(1.0);
    let w2 = init.uniform(C2 * TAPS2, b2);
    p[OFF_W2..OFF_B2].copy_from_slice(&w2);
    let bias2 = init.uniform(C2, b2);
    p[OFF_B2..OFF_G2].copy_from_slice(&bias2);
    p[OFF_G2..OFF_BE2].fill(1.0);
    p
}

impl AttentionEncoder {
    /// Creates the encoder for `objects` object slots with `extras`
    /// per-object values besides the crop ([`extras`]); `pool` keeps the
    /// paper's final max-pool (see [`SacConfig::final_pool`](crate::SacConfig::final_pool));
    /// `keypoints` adds the spatial soft-argmax branch (see
    /// [`SacConfig::crop_keypoints`](crate::SacConfig::crop_keypoints)).
    pub fn new(
        init: &mut Init,
        objects: usize,
        extras: usize,
        pool: bool,
        keypoints: bool,
        path: KernelPath,
    ) -> Result<Self> {
        let conv = conv_init(init);
        let token = geometry::FEATURES + extras;
        let conv = init.add("conv_stack", conv, &[geometry::N_PARAMS])?;
        let f = geometry::FEATURES;
        let kp_width = if keypoints { keypoints::KP_FEATURES } else { 0 };
        let width = geometry::features(pool) + kp_width;
        let fc1 = Linear::new(init, "fc1", width, f, true)?;
        let q = Linear::new(init, "attn.q", token, token, false)?;
        let k = Linear::new(init, "attn.k", token, token, false)?;
        let v = Linear::new(init, "attn.v", token, token, false)?;
        let o = Linear::new(init, "attn.o", token, token, true)?;
        let fc2 = Linear::new(init, "fc2", objects * token, objects * token, true)?;
        let fc3 = Linear::new(init, "fc3", objects * token, ATTENTION_FEATURES, true)?;
        // Drawn after the paper's layers, so that without the branch every
        // draw is as before.
        let keypoints = if keypoints {
            let p = keypoints::init_params(|len, bound| init.uniform(len, bound));
            Some(init.add("keypoints", p, &[keypoints::N_KP_PARAMS])?)
        } else {
            None
        };
        Ok(AttentionEncoder {
            conv,
            fc1,
            q,
            k,
            v,
            o,
            fc2,
            fc3,
            running: BnStats::initial(),
            objects,
            token,
            pool,
            keypoints,
            path,
        })
    }

    /// Encodes a batch into `[batch, 32]`; training modes update the running statistics.
    pub fn forward(&mut self, obs: &ObsBatch, mode: Mode) -> Result<Tensor> {
        let (f, stats) = self.forward_stats(obs, mode)?;
        if let Some(stats) = stats {
            self.running.update_running(&stats);
        }
        Ok(f)
    }

    /// As [`AttentionEncoder::forward`] without touching the running
    /// statistics: training modes return the batch statistics instead, for
    /// the caller to apply with [`BnStats::update_running`] (so that
    /// independent forwards can run at the same time and still update the
    /// statistics in their sequential order).
    pub fn forward_stats(
        &self,
        obs: &ObsBatch,
        mode: Mode,
    ) -> Result<(Tensor, Option<BatchStats>)> {
        let (b, n, token) = (obs.batch, self.objects, self.token);
        let crops = b * n;
        let (feat, stats) = match mode {
            Mode::Train | Mode::TrainNoGrad => {
                let (f, stats) = kernels::forward_train(
                    self.conv.as_tensor(),
                    obs.crops.clone(),
                    crops,
                    self.pool,
                    mode == Mode::Train,
                    self.path,
                )?;
                (f, Some(stats))
            }
            Mode::Eval => (
                kernels::forward_eval(
                    self.conv.as_tensor(),
                    obs.crops.clone(),
                    crops,
                    self.pool,
                    &self.running,
                    self.path,
                )?,
                None,
            ),
        };
        let feat = match &self.keypoints {
            Some(kp) => {
                let kp = keypoints::forward(
                    kp.as_tensor(),
                    obs.crops.clone(),
                    crops,
                    mode == Mode::Train,
                    self.path,
                )?;
                Tensor::cat(&[&feat, &kp], 1)?
            }
            None => feat,
        };
        let feat = self
            .fc1
            .forward(&feat)?
            .relu()?
            .reshape((b, n, geometry::FEATURES))?;
        let tokens = Tensor::cat(&[&feat, &obs.extras], 2)?.reshape((crops, token))?;
        let q = self.q.forward(&tokens)?.reshape((b, n, token))?;
        let k = self.k.forward(&tokens)?.reshape((b, n, token))?;
        let v = self.v.forward(&tokens)?.reshape((b, n, token))?;
        let scale = 1.0 / (token as f64).sqrt();
        let mut scores = (q.matmul(&k.t()?)? * scale)?;
        if let Some(bias) = &obs.key_bias {
            scores = scores.broadcast_add(bias)?;
        }
        let attn = candle_nn::ops::softmax(&scores, D::Minus1)?;
        let mixed = attn.matmul(&v)?.reshape((crops, token))?;
        let out = self.o.forward(&mixed)?.reshape((b, n * token))?;
        let h = self.fc2.forward(&out)?.relu()?;
        Ok((self.fc3.forward(&h)?.relu()?, stats))
    }
}

/// Which encoder a network uses.
#[derive(Debug, Clone)]
pub enum Encoder {
    /// The paper's object-centric attention encoder.
    Attention(Box<AttentionEncoder>),
    /// Vector observations used as they are (SB3's `FlattenExtractor`).
    Flat(usize),
}

impl Encoder {
    /// Width of the encoder's output.
    pub fn features(&self) -> usize {
        match self {
            Encoder::Attention(_) => ATTENTION_FEATURES,
            Encoder::Flat(d) => *d,
        }
    }

    /// Encodes a batch.
    pub fn forward(&mut self, obs: &ObsBatch, mode: Mode) -> Result<Tensor> {
        match self {
            Encoder::Attention(e) => e.forward(obs, mode),
            Encoder::Flat(_) => Ok(obs.extras.clone()),
        }
    }

    /// Encodes a batch without updating running statistics; see
    /// [`AttentionEncoder::forward_stats`].
    pub fn forward_stats(
        &self,
        obs: &ObsBatch,
        mode: Mode,
    ) -> Result<(Tensor, Option<BatchStats>)> {
        match self {
            Encoder::Attention(e) => e.forward_stats(obs, mode),
            Encoder::Flat(_) => Ok((obs.extras.clone(), None)),
        }
    }

    /// Applies batch statistics from [`Encoder::forward_stats`] to the
    /// running statistics (nothing for `None` or a flat encoder).
    pub fn apply_stats(&mut self, stats: Option<&BatchStats>) {
        if let (Some(r), Some(s)) = (self.running_mut(), stats) {
            r.update_running(s);
        }
    }

    /// Running batch-norm statistics, if the encoder has any.
    pub fn running(&self) -> Option<&BnStats> {
        match self {
            Encoder::Attention(e) => Some(&e.running),
            Encoder::Flat(_) => None,
        }
    }

    /// Mutable running batch-norm statistics, if the encoder has any.
    pub fn running_mut(&mut self) -> Option<&mut BnStats> {
        match self {
            Encoder::Attention(e) => Some(&mut e.running),
            Encoder::Flat(_) => None,
        }
    }
}

/// What kind of encoder to build.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncoderSpec {
    /// The attention encoder over `objects` slots.
    Attention {
        /// Object slots.
        objects: usize,
        /// Per-object values besides the crop ([`extras`]).
        extras: usize,
        /// The paper's final max-pool of the convolution stack.
        final_pool: bool,
        /// The spatial soft-argmax branch (not the paper's).
        keypoints: bool,
    },
    /// A flat vector of `dim` values.
    Flat {
        /// Observation dimension.
        dim: usize,
    },
}

impl EncoderSpec {
    fn build(self, init: &mut Init, path: KernelPath) -> Result<Encoder> {
        Ok(match self {
            EncoderSpec::Attention {
                objects,
                extras,
                final_pool,
                keypoints,
            } => Encoder::Attention(Box::new(AttentionEncoder::new(
                init, objects, extras, final_pool, keypoints, path,
            )?)),
            EncoderSpec::Flat { dim } => Encoder::Flat(dim),
        })
    }
}

/// SB3's squashed-Gaussian actor: encoder → MLP → mean and log-std heads.
#[derive(Debug, Clone)]
pub struct Actor {
    /// The actor's own encoder.
    pub encoder: Encoder,
    latent: DenseMlp,
    mu: DenseMlp,
    log_std: DenseMlp,
    action_dim: usize,
}

/// SB3's `LOG_STD_MIN`.
pub const LOG_STD_MIN: f32 = -20.0;
/// SB3's `LOG_STD_MAX`.
pub const LOG_STD_MAX: f32 = 2.0;

/// The actor head's forward pass, kept for its backward pass.
#[derive(Debug, Clone)]
pub struct ActorTape {
    /// Mean of the pre-squash Gaussian, `[rows, action_dim]`.
    pub mu: Vec<f32>,
    /// Log-std before the clamp, `[rows, action_dim]`.
    pub log_std_raw: Vec<f32>,
    latent: Tape,
    mu_tape: Tape,
    log_std_tape: Tape,
}

impl Actor {
    /// Builds the actor; parameters go to `init`'s set under its prefix.
    pub fn new(
        init: &mut Init,
        spec: EncoderSpec,
        net_arch: &[usize],
        action_dim: usize,
        path: KernelPath,
    ) -> Result<Self> {
        let encoder = spec.build(init, path)?;
        let mut dims = vec![encoder.features()];
        dims.extend_from_slice(net_arch);
        let latent = DenseMlp::new(init, "latent_pi", &dims, true)?;
        let last = latent.out_dim();
        Ok(Actor {
            encoder,
            latent,
            mu: DenseMlp::new(init, "mu", &[last, action_dim], false)?,
            log_std: DenseMlp::new(init, "log_std", &[last, action_dim], false)?,
            action_dim,
        })
    }

    /// Encoder features `[rows, features]` (tracked by candle in [`Mode::Train`]).
    pub fn features(&mut self, obs: &ObsBatch, mode: Mode) -> Result<Tensor> {
        self.encoder.forward(obs, mode)
    }

    /// As [`Actor::features`], returning the batch statistics instead of applying them.
    pub fn features_stats(
        &self,
        obs: &ObsBatch,
        mode: Mode,
    ) -> Result<(Tensor, Option<BatchStats>)> {
        self.encoder.forward_stats(obs, mode)
    }

    /// Applies batch statistics from [`Actor::features_stats`].
    pub fn apply_stats(&mut self, stats: Option<&BatchStats>) {
        self.encoder.apply_stats(stats);
    }

    /// The head on plain features: mean and raw log-std.
    pub fn head(&self, features: &Tensor) -> Result<ActorTape> {
        let rows = features.dim(0)?;
        let (h, latent) = self.latent.forward(features)?;
        let ht = Tensor::from_vec(h, (rows, self.latent.out_dim()), features.device())?;
        let (mu, mu_tape) = self.mu.forward(&ht)?;
        let (log_std_raw, log_std_tape) = self.log_std.forward(&ht)?;
        Ok(ActorTape {
            mu,
            log_std_raw,
            latent,
            mu_tape,
            log_std_tape,
        })
    }

    /// Backward through the head from `∂L/∂μ` and `∂L/∂log σ` (raw, before
    /// the clamp); returns `∂L/∂features`.
    pub fn head_backward(
        &self,
        tape: &ActorTape,
        dmu: Vec<f32>,
        dlog_std_raw: Vec<f32>,
        grads: &mut Grads,
    ) -> Result<Vec<f32>> {
        self.head_backward_split(tape, dmu, None, dlog_std_raw, grads)
    }

    /// As [`Actor::head_backward`], with a second gradient on μ,
    /// `dmu_output_only`, that trains the μ layer's parameters and stops
    /// there: it adds to the μ layer's gradients but not to `∂L/∂features`
    /// nor to the latent layers' gradients.
    pub fn head_backward_split(
        &self,
        tape: &ActorTape,
        dmu: Vec<f32>,
        dmu_output_only: Option<Vec<f32>>,
        dlog_std_raw: Vec<f32>,
        grads: &mut Grads,
    ) -> Result<Vec<f32>> {
        let a = match dmu_output_only {
            None => self.mu.backward(&tape.mu_tape, dmu, grads)?,
            Some(local) => {
                // The μ layer is linear: its parameter gradients are those of
                // the sum, its input gradient that of `dmu` alone.
                let total: Vec<f32> = dmu.iter().zip(&local).map(|(x, y)| x + y).collect();
                self.mu.backward(&tape.mu_tape, total, grads)?;
                self.mu.backward_input(&tape.mu_tape, dmu)?
            }
        };
        let b = self
            .log_std
            .backward(&tape.log_std_tape, dlog_std_raw, grads)?;
        let dh: Vec<f32> = a.iter().zip(&b).map(|(x, y)| x + y).collect();
        self.latent.backward(&tape.latent, dh, grads)
    }

    /// Action dimension.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }
}

/// SB3's continuous critic: one encoder shared by the twin Q heads.
///
/// With a hold head ([`SacConfig::pick_hold_coef`](crate::SacConfig::pick_hold_coef)
/// above 0) each Q head's last layer has a second output: the logit of the
/// probability that the action leaves an object in the gripper, sharing
/// every hidden layer with Q.
#[derive(Debug, Clone)]
pub struct Critic {
    /// The critic's encoder (shared by both Q heads).
    pub encoder: Encoder,
    q: [DenseMlp; 2],
    /// Outputs per Q head: 1, or 2 with the hold logit.
    outputs: usize,
}

/// One Q head's forward pass: its Q values, its hold logits (empty without
/// a hold head) and the tape for the backward pass.
#[derive(Debug, Clone)]
pub struct QHead {
    /// `Q(s, a)` per row.
    pub q: Vec<f32>,
    /// Hold logit per row (empty without a hold head).
    pub hold_logit: Vec<f32>,
    /// The forward pass, for [`Critic::q_backward`].
    pub tape: Tape,
}

impl Critic {
    /// Builds the critic; parameters go to `init`'s set under its prefix.
    /// `hold_head` adds the hold logit to each Q head's last layer.
    pub fn new(
        init: &mut Init,
        spec: EncoderSpec,
        net_arch: &[usize],
        action_dim: usize,
        hold_head: bool,
        path: KernelPath,
    ) -> Result<Self> {
        let encoder = spec.build(init, path)?;
        let outputs = 1 + usize::from(hold_head);
        let mut dims = vec![encoder.features() + action_dim];
        dims.extend_from_slice(net_arch);
        dims.push(outputs);
        let q0 = DenseMlp::new(init, "qf0", &dims, false)?;
        let q1 = DenseMlp::new(init, "qf1", &dims, false)?;
        Ok(Critic {
            encoder,
            q: [q0, q1],
            outputs,
        })
    }

    /// Encoder features of a batch.
    pub fn features(&mut self, obs: &ObsBatch, mode: Mode) -> Result<Tensor> {
        self.encoder.forward(obs, mode)
    }

    /// As [`Critic::features`], returning the batch statistics instead of applying them.
    pub fn features_stats(
        &self,
        obs: &ObsBatch,
        mode: Mode,
    ) -> Result<(Tensor, Option<BatchStats>)> {
        self.encoder.forward_stats(obs, mode)
    }

    /// Applies batch statistics from [`Critic::features_stats`].
    pub fn apply_stats(&mut self, stats: Option<&BatchStats>) {
        self.encoder.apply_stats(stats);
    }

    /// Both Q heads on `x = features ‖ action`: Q values (`[rows]` each),
    /// hold logits when the heads have them, tapes.
    pub fn heads(&self, x: &Tensor) -> Result<[QHead; 2]> {
        let split = |r: Result<(Vec<f32>, Tape)>| -> Result<QHead> {
            let (out, tape) = r?;
            if self.outputs == 1 {
                return Ok(QHead {
                    q: out,
                    hold_logit: Vec::new(),
                    tape,
                });
            }
            let (q, hold_logit) = out.chunks_exact(2).map(|p| (p[0], p[1])).unzip();
            Ok(QHead {
                q,
                hold_logit,
                tape,
            })
        };
        // Independent heads: side by side.
        let (a, b) = rayon::join(
            || split(self.q[0].forward(x)),
            || split(self.q[1].forward(x)),
        );
        Ok([a?, b?])
    }

    /// Both Q values (`[rows]` each) of `x = features ‖ action`, with tapes.
    pub fn q_values(&self, x: &Tensor) -> Result<[(Vec<f32>, Tape); 2]> {
        let [a, b] = self.heads(x)?;
        Ok([(a.q, a.tape), (b.q, b.tape)])
    }

    /// The gradient of a head's outputs from `∂L/∂Q` and `∂L/∂logit`
    /// (`dhold` empty: no gradient to the logit).
    fn output_grad(&self, dq: Vec<f32>, dhold: &[f32]) -> Vec<f32> {
        if self.outputs == 1 {
            return dq;
        }
        let mut g = vec![0.0f32; 2 * dq.len()];
        for (r, d) in dq.iter().enumerate() {
            g[2 * r] = *d;
            if let Some(h) = dhold.get(r) {
                g[2 * r + 1] = *h;
            }
        }
        g
    }

    /// Backward through Q head `i` from `∂L/∂Qᵢ` and, with a hold head,
    /// `∂L/∂logitᵢ` (`dhold`, empty for none); returns `∂L/∂x`.
    pub fn q_backward(
        &self,
        i: usize,
        tape: &Tape,
        dq: Vec<f32>,
        dhold: &[f32],
        grads: &mut Grads,
    ) -> Result<Vec<f32>> {
        self.q[i].backward(tape, self.output_grad(dq, dhold), grads)
    }

    /// Backward through both Q heads, side by side (they touch disjoint
    /// parameters), from `∂L/∂Qᵢ` (`dq`) and `∂L/∂logitᵢ` (`dhold`, empty for
    /// none), for inputs `x = features ‖ action` whose features are `width`
    /// wide: the heads' parameter gradients and `∂L/∂features`, the sum of
    /// the two heads' input gradients over the feature columns (`rows ×
    /// width`).
    pub fn twin_backward(
        &self,
        tapes: [&Tape; 2],
        dq: [Vec<f32>; 2],
        dhold: [&[f32]; 2],
        width: usize,
    ) -> Result<(Grads, Vec<f32>)> {
        let rows = dq[0].len();
        let [d1, d2] = dq;
        let (r1, r2) = rayon::join(
            || -> Result<_> {
                let mut g = Grads::new();
                Ok((self.q_backward(0, tapes[0], d1, dhold[0], &mut g)?, g))
            },
            || -> Result<_> {
                let mut g = Grads::new();
                Ok((self.q_backward(1, tapes[1], d2, dhold[1], &mut g)?, g))
            },
        );
        let ((dx1, mut grads), (dx2, grads2)) = (r1?, r2?);
        grads.extend(grads2);
        let cols = dx1.len() / rows.max(1);
        let mut d_feat = vec![0.0f32; rows * width];
        for r in 0..rows {
            for c in 0..width {
                d_feat[r * width + c] = dx1[r * cols + c] + dx2[r * cols + c];
            }
        }
        Ok((grads, d_feat))
    }

    /// Backward through Q head `i` to its input only (no parameter
    /// gradients), from `∂L/∂Qᵢ`.
    pub fn q_backward_input(&self, i: usize, tape: &Tape, dq: Vec<f32>) -> Result<Vec<f32>> {
        self.q[i].backward_input(tape, self.output_grad(dq, &[]))
    }
}
