//! Soft Actor-Critic (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms
//! and Applications"), step for step as Stable-Baselines3 2.x's `SAC.train`.
//!
//! Batch norm follows SB3 exactly: during `train()` SB3 puts actor and
//! critic in training mode, so the actor's forwards on both the
//! observations and (under `no_grad`) the next observations use batch
//! statistics and move the actor's running statistics, and both critic
//! forwards (critic loss, then actor loss after the critic step) do the same
//! for the critic. The target critic is always in evaluation mode (running
//! statistics), and after each Polyak step its running statistics are copied
//! from the critic (`polyak_update(batch_norm_stats, …, 1.0)`). `act` uses
//! evaluation mode, as SB3's `predict` does.
//!
//! One deliberate saving: for the actor loss SB3 back-propagates through the
//! critic's encoder too, then discards those gradients (only the actor
//! optimiser steps). Here that encoder forward carries no gradient; the
//! actor's gradient is the same.

use crate::adam::{Adam, ScalarAdam};
use crate::augment;
use crate::buffer::{ObsLayout, ObsRecord, ReplayBuffer, Sample};
use crate::config::{ArgmaxPicks, PolicyKind, SacConfig};
use crate::error::RlError;
use crate::gate::SuccessGate;
use crate::heads::{Grads, concat_rows};
use crate::kernels::KernelPath;
use crate::network::{
    Actor, ActorTape, Critic, EncoderSpec, LOG_STD_MAX, LOG_STD_MIN, Mode, ObsBatch,
};
use crate::obs;
use crate::params::{Init, ParamSet};
use candle_core::Tensor;
use explorllm_api::{AgentObservation, Algorithm, Metric, PluginError, PluginInfo, Transition};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// SB3's ε in the tanh log-probability correction `log(1 − tanh(u)² + ε)`.
const TANH_EPS: f64 = 1e-6;

/// The learner.
pub struct Sac {
    pub(crate) cfg: SacConfig,
    pub(crate) actor: Actor,
    pub(crate) critic: Critic,
    pub(crate) critic_target: Critic,
    pub(crate) actor_params: ParamSet,
    pub(crate) critic_params: ParamSet,
    pub(crate) target_params: ParamSet,
    pub(crate) actor_opt: Adam,
    pub(crate) critic_opt: Adam,
    pub(crate) log_ent_coef: f64,
    pub(crate) ent_opt: ScalarAdam,
    /// `log α` of the residual dimensions and its Adam state, when they have
    /// an α of their own ([`SacConfig::residual_entropy_dims`] > 0).
    pub(crate) residual_ent: Option<(f64, ScalarAdam)>,
    pub(crate) buffer: ReplayBuffer,
    /// Noise and warm-up actions of `act`.
    pub(crate) rng_act: ChaCha8Rng,
    /// Gaussian noise of the updates.
    pub(crate) rng_update: ChaCha8Rng,
    /// Replay sampling.
    pub(crate) rng_sample: ChaCha8Rng,
    /// Transitions observed.
    pub(crate) steps: u64,
    /// Gradient steps taken.
    pub(crate) updates: u64,
    pub(crate) seed: u64,
    /// The grasp critic, when [`SacConfig::grasp_critic_coef`] > 0.
    pub(crate) grasp: Option<GraspCritic>,
    /// When `residual_argmax_coef`'s search starts
    /// ([`SacConfig::residual_argmax_after_success`]).
    pub(crate) argmax_gate: SuccessGate,
    path: KernelPath,
}

/// The grasp critic ([`SacConfig::grasp_critic_coef`]): a critic of SAC's
/// architecture fitted to the hold labels of picks, with its parameters
/// (names under `grasp.`) and its optimiser.
pub(crate) struct GraspCritic {
    pub(crate) net: Critic,
    pub(crate) params: ParamSet,
    pub(crate) opt: Adam,
}

/// The parts of the soft Bellman error of a sampled batch
/// ([`Sac::td_breakdown`]); every vector has one value per row unless said.
#[derive(Debug, Clone)]
pub struct TdBreakdown {
    /// The entropy coefficient α (of the leading dimensions when the
    /// residual has its own).
    pub alpha: f32,
    /// The residual dimensions' own α, if they have one.
    pub alpha_residual: Option<f32>,
    /// First critic's `Q(s, a)`.
    pub q1: Vec<f32>,
    /// Second critic's `Q(s, a)`.
    pub q2: Vec<f32>,
    /// `min Q̄(s', a')` of the target critics, `a' ~ π(·|s')`.
    pub next_q: Vec<f32>,
    /// `next_q` with the target critics' batch-norm layers on the batch's
    /// statistics instead of their running ones.
    pub next_q_batch_stats: Vec<f32>,
    /// `min Q(s', a')` of the online critics with running statistics.
    pub next_q_online_running: Vec<f32>,
    /// `min Q(s', a')` of the online critics with the batch's statistics.
    pub next_q_online_batch: Vec<f32>,
    /// `log π(a'|s')`, of the whole action.
    pub next_log_prob: Vec<f32>,
    /// The residual dimensions' part of `next_log_prob` when they have an α
    /// of their own (zeros otherwise).
    pub next_log_prob_residual: Vec<f32>,
    /// The actor's pre-tanh mean at `s'`, `rows × action_dim`.
    pub next_mu: Vec<f32>,
    /// The target `y = r + γ(1 − d)(min Q̄(s', a') − α log π(a'|s'))`
    /// (`− α₁ log π₁ − α₂ log π₂` with a residual α).
    pub target: Vec<f32>,
    /// The transitions themselves.
    pub sample: Sample,
}

/// Squashed sample: action `tanh(u)` and `log π(a|s)` with the tanh correction.
#[derive(Debug, Clone)]
pub struct Squashed {
    /// `tanh(μ + σε)`, `[batch, action_dim]`.
    pub action: Tensor,
    /// `Σ log N(u; μ, σ) − Σ log(1 − tanh(u)² + 1e-6)`, `[batch, 1]` (SB3's
    /// `SquashedDiagGaussianDistribution.log_prob`).
    pub log_prob: Tensor,
}

/// What [`Sac::probe`] reads out of the networks for one state.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    /// The actor's mean before the tanh (`tanh(mu)` is the deterministic action).
    pub mu: Vec<f32>,
    /// The actor's log-std, clamped as sampling clamps it.
    pub log_std: Vec<f32>,
    /// The first critic's Q of each probed action.
    pub q1: Vec<f32>,
    /// The second critic's Q of each probed action.
    pub q2: Vec<f32>,
    /// With a hold head ([`SacConfig::pick_hold_coef`]): the probability
    /// that each probed action leaves an object in the gripper, the mean of
    /// the two heads'; with a grasp critic ([`SacConfig::grasp_critic_coef`])
    /// its `min(G₁, G₂)` clamped to [0, 1], what the actor follows; empty
    /// with neither.
    pub hold: Vec<f32>,
}

/// Reparameterised sample of SB3's squashed diagonal Gaussian from noise `ε`.
pub fn squash(mu: &Tensor, log_std: &Tensor, noise: &Tensor) -> candle_core::Result<Squashed> {
    // u = μ + σ·ε; log N(u; μ, σ) = −ε²/2 − log σ − log √(2π) (its gradient
    // w.r.t. μ and σ through u cancels, as in PyTorch's rsample + log_prob).
    let u = (mu + log_std.exp()?.mul(noise)?)?;
    let action = u.tanh()?;
    let half_log_2pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
    let gauss = ((noise.sqr()? * -0.5)? - log_std)?.affine(1.0, -half_log_2pi)?;
    let corr = (action.sqr()?.affine(-1.0, 1.0 + TANH_EPS)?).log()?;
    let log_prob = (gauss - corr)?.sum_keepdim(1)?;
    Ok(Squashed { action, log_prob })
}

/// [`squash`] on plain rows, as the update uses it: actions `tanh(u)` and
/// per-row `log π`, with `log σ` clamped to `[LOG_STD_MIN, LOG_STD_MAX]`.
pub fn squash_rows(
    mu: &[f32],
    log_std_raw: &[f32],
    noise: &[f32],
    dim: usize,
) -> (Vec<f32>, Vec<f32>) {
    let (a, lp, _) = squash_rows_split(mu, log_std_raw, noise, dim, 0);
    (a, lp)
}

/// [`squash_rows`] with the per-row `log π` in two parts: of the leading
/// `dim − tail` dimensions and of the last `tail` ones (the diagonal
/// Gaussian's log-density is a sum over dimensions, so the parts add up to
/// the whole). With `tail = 0` the first part is [`squash_rows`]'s, bit for
/// bit, and the second is zero.
pub fn squash_rows_split(
    mu: &[f32],
    log_std_raw: &[f32],
    noise: &[f32],
    dim: usize,
    tail: usize,
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let half_log_2pi = (0.5 * (2.0 * std::f64::consts::PI).ln()) as f32;
    let rows = mu.len() / dim;
    let lead = dim - tail;
    let mut a = vec![0.0f32; mu.len()];
    let mut lp = vec![0.0f32; rows];
    let mut lp_tail = vec![0.0f32; rows];
    for r in 0..rows {
        let (mut acc, mut acc_tail) = (0.0f32, 0.0f32);
        for j in r * dim..(r + 1) * dim {
            let ls = log_std_raw[j].clamp(LOG_STD_MIN, LOG_STD_MAX);
            let u = mu[j] + ls.exp() * noise[j];
            let t = u.tanh();
            a[j] = t;
            let term = -0.5 * noise[j] * noise[j]
                - ls
                - half_log_2pi
                - (1.0 - t * t + TANH_EPS as f32).ln();
            if j - r * dim < lead {
                acc += term;
            } else {
                acc_tail += term;
            }
        }
        lp[r] = acc;
        lp_tail[r] = acc_tail;
    }
    (a, lp, lp_tail)
}

/// Backward of [`squash_rows`]: from `∂L/∂a` and `∂L/∂log π` (per row) to
/// `∂L/∂μ` and `∂L/∂(raw log σ)` (zero where the clamp is active, as
/// PyTorch's `clamp` backward).
pub fn squash_rows_backward(
    action: &[f32],
    log_std_raw: &[f32],
    noise: &[f32],
    d_action: &[f32],
    d_log_prob: &[f32],
    dim: usize,
) -> (Vec<f32>, Vec<f32>) {
    squash_rows_backward_split(
        action,
        log_std_raw,
        noise,
        d_action,
        d_log_prob,
        &[],
        dim,
        0,
    )
}

/// The targets of [`SacConfig::residual_argmax_coef`]: per searched row,
/// its index in the minibatch and the best residual found there.
type ResidualTargets = Vec<(usize, [f32; 2])>;

/// The search of [`SacConfig::residual_argmax_coef`]: on up to `max_rows`
/// rows with `rows[r]` true, `net`'s `min(Q₁, Q₂)` of the stored action
/// with its residual (the last two dimensions) replaced by each cell centre
/// of a `grid` × `grid` grid over `[-1, 1]²`, less `proximal` times the
/// squared distance from the actor's mean residual `tanh μ`; per row its
/// best point, and the metrics `argmax_rows` (the searched rows' share of
/// the batch) and `argmax_distance_px` (the mean distance from the mean
/// residual to the best point, in pixels of the ±14 px range).
#[allow(clippy::too_many_arguments)]
fn best_residuals(
    net: &crate::network::Critic,
    feats: &[f32],
    actions: &[f32],
    mu: &[f32],
    rows: &[bool],
    grid: usize,
    max_rows: usize,
    proximal: f32,
) -> Result<(ResidualTargets, Vec<(String, f64)>), RlError> {
    let n = rows.len();
    let a = actions.len() / n.max(1);
    let chosen: Vec<usize> = (0..n).filter(|&r| rows[r]).take(max_rows).collect();
    if a < 2 {
        return Ok((Vec::new(), Vec::new()));
    }
    if chosen.is_empty() {
        // Logged as 0, so that a search with nothing to act on (no pick of
        // the searched kind in the batch) shows in the metrics.
        return Ok((Vec::new(), vec![("argmax_rows".to_string(), 0.0)]));
    }
    let w = feats.len() / n;
    let centres: Vec<f32> = (0..grid)
        .map(|k| -1.0 + (2 * k + 1) as f32 / grid as f32)
        .collect();
    let points = grid * grid;
    let m = chosen.len() * points;
    let (mut xf, mut xa) = (Vec::with_capacity(m * w), Vec::with_capacity(m * a));
    for &r in &chosen {
        let act = &actions[r * a..(r + 1) * a];
        for &gy in &centres {
            for &gx in &centres {
                xf.extend_from_slice(&feats[r * w..(r + 1) * w]);
                xa.extend_from_slice(&act[..a - 2]);
                xa.extend_from_slice(&[gx, gy]);
            }
        }
    }
    let x = concat_rows(&xf, &xa, m)?;
    let [(q1, _), (q2, _)] = net.q_values(&x)?;
    let mut targets = Vec::with_capacity(chosen.len());
    let mut distance = 0.0f64;
    for (i, &r) in chosen.iter().enumerate() {
        let (mx, my) = (mu[r * a + a - 2].tanh(), mu[r * a + a - 1].tanh());
        let score = |p: usize| {
            let (dx, dy) = (centres[p % grid] - mx, centres[p / grid] - my);
            q1[i * points + p].min(q2[i * points + p]) - proximal * (dx * dx + dy * dy)
        };
        let best = (0..points)
            .max_by(|&p, &q| score(p).total_cmp(&score(q)))
            .unwrap_or(0);
        let target = [centres[best % grid], centres[best / grid]];
        distance += f64::from((mx - target[0]).hypot(my - target[1]))
            * f64::from(explorllm_api::RESIDUAL_PX);
        targets.push((r, target));
    }
    let k = targets.len() as f64;
    let metrics = vec![
        ("argmax_rows".to_string(), k / n as f64),
        ("argmax_distance_px".to_string(), distance / k),
    ];
    Ok((targets, metrics))
}

/// Backward of [`squash_rows_split`]: `d_log_prob` is `∂L/∂` the leading
/// dimensions' `log π` per row, `d_log_prob_tail` the last `tail`
/// dimensions' (empty when `tail` is 0).
#[allow(clippy::too_many_arguments)]
pub fn squash_rows_backward_split(
    action: &[f32],
    log_std_raw: &[f32],
    noise: &[f32],
    d_action: &[f32],
    d_log_prob: &[f32],
    d_log_prob_tail: &[f32],
    dim: usize,
    tail: usize,
) -> (Vec<f32>, Vec<f32>) {
    let mut dmu = vec![0.0f32; action.len()];
    let mut dls = vec![0.0f32; action.len()];
    let eps = TANH_EPS as f32;
    let lead = dim - tail;
    for j in 0..action.len() {
        let r = j / dim;
        let dlp = if j % dim < lead {
            d_log_prob[r]
        } else {
            d_log_prob_tail[r]
        };
        let t = action[j];
        let s = 1.0 - t * t;
        // ∂a/∂u = 1 − a²; ∂(−log(1 − a² + ε))/∂u = 2a(1 − a²)/(1 − a² + ε).
        let gu = d_action[j] * s + dlp * 2.0 * t * s / (s + eps);
        dmu[j] = gu;
        let raw = log_std_raw[j];
        if (LOG_STD_MIN..=LOG_STD_MAX).contains(&raw) {
            // u = μ + exp(log σ)·ε, and log π has −log σ.
            dls[j] = gu * raw.exp() * noise[j] - dlp;
        }
    }
    (dmu, dls)
}

/// One Adam step of `log α` on J(α) = E[−log α · (log π + H̄)] (SAC paper
/// eq. 18) when `cfg.learn_ent_coef`; returns the loss before the step (0
/// when α is fixed).
fn tune_log_alpha(
    log_alpha: &mut f64,
    opt: &mut ScalarAdam,
    mean_log_prob: f64,
    target_entropy: f64,
    cfg: &SacConfig,
) -> f64 {
    if !cfg.learn_ent_coef {
        return 0.0;
    }
    let loss = -*log_alpha * (mean_log_prob + target_entropy);
    let grad = -(mean_log_prob + target_entropy);
    opt.step(
        log_alpha,
        grad,
        cfg.learning_rate,
        cfg.adam_beta1,
        cfg.adam_beta2,
        cfg.adam_eps,
    );
    loss
}

/// Gradients of the encoder's parameters (those of `params` that the
/// features depend on) from `∂L/∂features`, through candle's autograd
/// (`Σ features ⊙ g` back-propagated). A flat encoder has none.
fn encoder_grads(
    features: &Tensor,
    d_features: Vec<f32>,
    params: &ParamSet,
    has_encoder: bool,
    grads: &mut Grads,
) -> candle_core::Result<()> {
    if !has_encoder {
        return Ok(());
    }
    let g = Tensor::from_vec(d_features, features.shape(), features.device())?;
    let store = (features * g)?.sum_all()?.backward()?;
    for (_, var) in params.entries() {
        if let Some(t) = store.get(var.as_tensor()) {
            grads.insert(var.as_tensor().id(), t.flatten_all()?.to_vec1::<f32>()?);
        }
    }
    Ok(())
}

impl Sac {
    /// Builds the learner; `seed` fixes initial weights, noise and sampling.
    pub fn new(cfg: SacConfig, seed: u64) -> Result<Self, RlError> {
        Self::with_kernels(cfg, seed, KernelPath::Auto)
    }

    /// As [`Sac::new`], choosing the kernel implementation (tests compare them).
    pub fn with_kernels(cfg: SacConfig, seed: u64, path: KernelPath) -> Result<Self, RlError> {
        cfg.validate().map_err(RlError::Config)?;
        let spec = match cfg.policy {
            PolicyKind::Attention { objects } => EncoderSpec::Attention {
                objects,
                extras: cfg.extras(),
                final_pool: cfg.final_pool,
                keypoints: cfg.crop_keypoints,
            },
            PolicyKind::Mlp { obs_dim } => EncoderSpec::Flat { dim: obs_dim },
        };
        let a = cfg.action_dim;
        let mut init_rng = ChaCha8Rng::seed_from_u64(seed);
        let mut actor_params = ParamSet::default();
        let actor = Actor::new(
            &mut Init {
                set: &mut actor_params,
                rng: &mut init_rng,
                prefix: "actor.".into(),
            },
            spec,
            &cfg.net_arch,
            a,
            path,
        )?;
        // The target starts as an exact copy: same generator state, own variables.
        let mut target_rng = init_rng.clone();
        let mut critic_params = ParamSet::default();
        let critic = Critic::new(
            &mut Init {
                set: &mut critic_params,
                rng: &mut init_rng,
                prefix: "critic.".into(),
            },
            spec,
            &cfg.net_arch,
            a,
            cfg.pick_hold_coef > 0.0,
            path,
        )?;
        let mut target_params = ParamSet::default();
        let critic_target = Critic::new(
            &mut Init {
                set: &mut target_params,
                rng: &mut target_rng,
                prefix: "critic_target.".into(),
            },
            spec,
            &cfg.net_arch,
            a,
            cfg.pick_hold_coef > 0.0,
            path,
        )?;
        let actor_opt = Adam::new(
            &actor_params,
            cfg.actor_learning_rate.unwrap_or(cfg.learning_rate),
            cfg.adam_beta1,
            cfg.adam_beta2,
            cfg.adam_eps,
        );
        let critic_opt = Adam::new(
            &critic_params,
            cfg.learning_rate,
            cfg.adam_beta1,
            cfg.adam_beta2,
            cfg.adam_eps,
        );
        // The grasp critic draws its initial weights from a generator of its
        // own, so the other networks are the same with and without it.
        let grasp = if cfg.grasp_critic_coef > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6A5B_C817);
            let mut params = ParamSet::default();
            let net = Critic::new(
                &mut Init {
                    set: &mut params,
                    rng: &mut rng,
                    prefix: "grasp.".into(),
                },
                spec,
                &cfg.net_arch,
                a,
                false,
                path,
            )?;
            let opt = Adam::new(
                &params,
                cfg.learning_rate,
                cfg.adam_beta1,
                cfg.adam_beta2,
                cfg.adam_eps,
            );
            Some(GraspCritic { net, params, opt })
        } else {
            None
        };
        let buffer = ReplayBuffer::new(Self::layout_of(&cfg), a, cfg.buffer_size);
        let argmax_gate = SuccessGate::new(
            cfg.residual_argmax_after_success,
            cfg.residual_argmax_success_episodes,
        );
        let fresh_adam = || ScalarAdam {
            t: 0,
            m: 0.0,
            v: 0.0,
        };
        Ok(Sac {
            log_ent_coef: cfg.ent_coef_init.ln(),
            residual_ent: cfg.residual_ent_coef_init().map(|a| (a.ln(), fresh_adam())),
            cfg,
            actor,
            critic,
            critic_target,
            actor_params,
            critic_params,
            target_params,
            actor_opt,
            critic_opt,
            ent_opt: fresh_adam(),
            buffer,
            rng_act: ChaCha8Rng::seed_from_u64(seed ^ 0xA11CE),
            rng_update: ChaCha8Rng::seed_from_u64(seed ^ 0xB0B),
            rng_sample: ChaCha8Rng::seed_from_u64(seed ^ 0x5A3F1E),
            steps: 0,
            updates: 0,
            seed,
            grasp,
            argmax_gate,
            path,
        })
    }

    fn layout_of(cfg: &SacConfig) -> ObsLayout {
        match cfg.policy {
            PolicyKind::Attention { objects } => obs::attention_layout(objects, cfg.miss_memory),
            PolicyKind::Mlp { obs_dim } => ObsLayout {
                crop_bytes: 0,
                floats: obs_dim,
            },
        }
    }

    fn objects(&self) -> Option<usize> {
        match self.cfg.policy {
            PolicyKind::Attention { objects } => Some(objects),
            PolicyKind::Mlp { .. } => None,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &SacConfig {
        &self.cfg
    }

    /// The replay buffer.
    pub fn buffer(&self) -> &ReplayBuffer {
        &self.buffer
    }

    /// Transitions observed so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Gradient steps taken so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The current entropy coefficient α.
    pub fn ent_coef(&self) -> f64 {
        self.log_ent_coef.exp()
    }

    /// The residual dimensions' own α, when they have one.
    pub fn residual_ent_coef(&self) -> Option<f64> {
        self.residual_ent.as_ref().map(|(l, _)| l.exp())
    }

    /// Number of scalar parameters of actor and critic (the target not counted).
    pub fn num_parameters(&self) -> (usize, usize) {
        (self.actor_params.numel(), self.critic_params.numel())
    }

    fn record_of_vector(&self, v: &[f32]) -> Result<ObsRecord, RlError> {
        let want = self.buffer.layout().floats;
        if self.objects().is_some() || v.len() != want {
            return Err(RlError::Input(format!(
                "vector observation of {} values given to a learner that takes {}",
                v.len(),
                match self.objects() {
                    Some(_) => "object-centric observations".to_string(),
                    None => format!("{want} values"),
                }
            )));
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(RlError::Input(
                "observation contains NaN or infinite values".into(),
            ));
        }
        Ok(ObsRecord {
            crops: Vec::new(),
            floats: v.to_vec(),
        })
    }

    fn record_of_agent(&self, o: &AgentObservation) -> Result<ObsRecord, RlError> {
        match self.objects() {
            Some(n) => obs::record_from_agent(o, n, self.cfg.miss_memory),
            None => Err(RlError::Input(
                "object-centric observation given to an MLP-policy learner".into(),
            )),
        }
    }

    /// One stored-form observation as a batch of one, and the actor's head
    /// on it in evaluation mode.
    fn actor_head_eval(&mut self, rec: &ObsRecord) -> Result<(ObsBatch, ActorTape), RlError> {
        let batch = obs::batch_from_rows(
            rec.crops.clone(),
            &rec.floats,
            1,
            self.objects(),
            self.cfg.miss_memory,
        )?;
        let f = if self.cfg.shared_encoder {
            self.critic.features(&batch, Mode::Eval)?
        } else {
            self.actor.features(&batch, Mode::Eval)?
        }
        .detach();
        let head = self.actor.head(&f)?;
        Ok((batch, head))
    }

    /// Chooses an action for a stored-form observation.
    pub fn act_record(
        &mut self,
        rec: &ObsRecord,
        deterministic: bool,
    ) -> Result<Vec<f32>, RlError> {
        let a = self.cfg.action_dim;
        if !deterministic && (self.steps as usize) < self.cfg.learning_starts {
            // SB3 samples the action space uniformly before learning starts.
            return Ok((0..a)
                .map(|_| self.rng_act.random_range(-1.0f32..=1.0))
                .collect());
        }
        let (_, head) = self.actor_head_eval(rec)?;
        if deterministic {
            return Ok(head.mu.iter().map(|m| m.tanh()).collect());
        }
        let noise: Vec<f32> = (0..a)
            .map(|_| self.rng_act.sample(StandardNormal))
            .collect();
        Ok(squash_rows(&head.mu, &head.log_std_raw, &noise, a).0)
    }

    /// Diagnostics: the actor's Gaussian in one state and the critic's twin
    /// Q values of `actions` there, all in evaluation mode (running batch-norm
    /// statistics), changing nothing. `explorllm qmap` draws these.
    pub fn probe(
        &mut self,
        observation: &AgentObservation,
        actions: &[Vec<f32>],
    ) -> Result<Probe, RlError> {
        let a = self.cfg.action_dim;
        if let Some(bad) = actions.iter().find(|x| x.len() != a) {
            return Err(RlError::Input(format!(
                "probe action of {} values given to a learner with {a}-dimensional actions",
                bad.len()
            )));
        }
        let rec = self.record_of_agent(observation)?;
        let (batch, head) = self.actor_head_eval(&rec)?;
        let log_std = head
            .log_std_raw
            .iter()
            .map(|l| l.clamp(LOG_STD_MIN, LOG_STD_MAX))
            .collect();
        let n = actions.len();
        let (mut q1, mut q2, mut hold) = (Vec::new(), Vec::new(), Vec::new());
        if n > 0 {
            let fc = self
                .critic
                .features(&batch, Mode::Eval)?
                .detach()
                .flatten_all()?
                .to_vec1::<f32>()?;
            let repeated: Vec<f32> = fc.iter().copied().cycle().take(fc.len() * n).collect();
            let flat: Vec<f32> = actions.iter().flatten().copied().collect();
            let x = concat_rows(&repeated, &flat, n)?;
            let [h1, h2] = self.critic.heads(&x)?;
            let sigmoid = |l: f32| 1.0 / (1.0 + (-l).exp());
            hold = h1
                .hold_logit
                .iter()
                .zip(&h2.hold_logit)
                .map(|(a, b)| 0.5 * (sigmoid(*a) + sigmoid(*b)))
                .collect();
            q1 = h1.q;
            q2 = h2.q;
            if let Some(g) = self.grasp.as_mut() {
                let fg = g
                    .net
                    .features(&batch, Mode::Eval)?
                    .detach()
                    .flatten_all()?
                    .to_vec1::<f32>()?;
                let repeated: Vec<f32> = fg.iter().copied().cycle().take(fg.len() * n).collect();
                let x = concat_rows(&repeated, &flat, n)?;
                let [(g1, _), (g2, _)] = g.net.q_values(&x)?;
                // What the actor follows: the smaller estimate, as a probability.
                hold = g1
                    .iter()
                    .zip(&g2)
                    .map(|(a, b)| a.min(*b).clamp(0.0, 1.0))
                    .collect();
            }
        }
        Ok(Probe {
            mu: head.mu,
            log_std,
            q1,
            q2,
            hold,
        })
    }

    /// [`Algorithm::act`] for vector observations (MLP policy).
    pub fn act_vector(&mut self, obs: &[f32], deterministic: bool) -> Result<Vec<f32>, RlError> {
        let rec = self.record_of_vector(obs)?;
        self.act_record(&rec, deterministic)
    }

    /// [`Algorithm::observe`] for vector observations (MLP policy);
    /// `terminated` stops bootstrapping, truncation does not.
    pub fn observe_vector(
        &mut self,
        obs: &[f32],
        action: &[f32],
        reward: f32,
        next: &[f32],
        terminated: bool,
    ) -> Result<(), RlError> {
        let o = self.record_of_vector(obs)?;
        let n = self.record_of_vector(next)?;
        self.observe_record(&o, action, reward, &n, terminated)
    }

    fn observe_record(
        &mut self,
        o: &ObsRecord,
        action: &[f32],
        reward: f32,
        n: &ObsRecord,
        terminated: bool,
    ) -> Result<(), RlError> {
        if !reward.is_finite() || !action.iter().all(|v| v.is_finite()) {
            return Err(RlError::Input(
                "transition has a NaN or infinite reward or action".into(),
            ));
        }
        self.buffer.push(o, action, reward, n, terminated)?;
        self.steps += 1;
        Ok(())
    }

    /// SB3's schedule: after `learning_starts` steps, every `train_freq`
    /// steps, run `gradient_steps` updates. Call once per environment step.
    /// Returns the metrics averaged over the gradient steps (empty when it
    /// did not learn).
    pub fn maybe_train(&mut self) -> Result<Vec<Metric>, RlError> {
        let s = self.steps as usize;
        if s == 0
            || s <= self.cfg.learning_starts
            || !s.is_multiple_of(self.cfg.train_freq)
            || self.buffer.is_empty()
        {
            return Ok(Vec::new());
        }
        self.train(self.cfg.gradient_steps)
    }

    /// Runs `gradient_steps` SAC updates now (SB3's `SAC.train`), returning
    /// the metrics averaged over them.
    pub fn train(&mut self, gradient_steps: usize) -> Result<Vec<Metric>, RlError> {
        if self.buffer.is_empty() {
            return Err(RlError::Input(
                "cannot train on an empty replay buffer".into(),
            ));
        }
        let mut sums: Vec<(String, f64)> = Vec::new();
        for g in 0..gradient_steps {
            let m = self.train_step(g)?;
            if sums.is_empty() {
                sums = m;
            } else {
                for (s, (_, v)) in sums.iter_mut().zip(m) {
                    s.1 += v;
                }
            }
        }
        let k = gradient_steps.max(1) as f64;
        let mut out: Vec<Metric> = sums
            .into_iter()
            .map(|(n, v)| Metric::new(n, v / k))
            .collect();
        out.push(Metric::new("n_updates", self.updates as f64));
        Ok(out)
    }

    fn noise(&mut self, rows: usize) -> Vec<f32> {
        let a = self.cfg.action_dim;
        (0..rows * a)
            .map(|_| self.rng_update.sample(StandardNormal))
            .collect()
    }

    /// One gradient step, in SB3's order.
    fn train_step(&mut self, gradient_step: usize) -> Result<Vec<(String, f64)>, RlError> {
        let b = self.cfg.batch_size;
        let a = self.cfg.action_dim;
        let Sample {
            n,
            mut obs_crops,
            mut obs_floats,
            mut next_crops,
            mut next_floats,
            mut actions,
            rewards,
            dones,
        } = self.buffer.sample(b, &mut self.rng_sample)?;
        if self.cfg.rotation_augment {
            // The turns come from the sampling stream, which checkpoints
            // keep, so a resumed run draws the same turns.
            let turns = augment::rotate_rows(
                &mut obs_crops,
                &mut next_crops,
                &mut actions,
                self.buffer.layout().crop_bytes,
                a,
                &mut self.rng_sample,
            );
            // The miss memory's residuals are residuals too: they turn with
            // the row (drawing nothing more, so the turns stay as they were).
            if self.cfg.miss_memory
                && let Some(objects) = self.objects()
            {
                augment::rotate_missed(&mut obs_floats, &turns, objects);
                augment::rotate_missed(&mut next_floats, &turns, objects);
            }
        }
        let objects = self.objects();
        let mm = self.cfg.miss_memory;
        let obs = obs::batch_from_rows(obs_crops, &obs_floats, n, objects, mm)?;
        let next = obs::batch_from_rows(next_crops, &next_floats, n, objects, mm)?;
        let inv_n = 1.0 / n as f32;

        // The four encoder forwards of this step do not depend on each other
        // (the critic's parameters change only at its optimiser step below),
        // so they run side by side; running statistics are then updated in
        // SB3's order (actor: observations, then next observations; critic:
        // observations). Noise is drawn afterwards in SB3's order.
        // With a shared encoder the actor's two forwards read the critic's
        // encoder instead (no gradient, the critic's running statistics
        // untouched) and its head waits for the critic's features below.
        let shared = self.cfg.shared_encoder;
        let (actor, critic, target) = (&self.actor, &self.critic, &self.critic_target);
        let ((r_actor, r_next), (r_target, r_critic)) = rayon::join(
            || {
                rayon::join(
                    // Action by the current actor for the sampled states: a ~ π(·|s).
                    || -> candle_core::Result<_> {
                        if shared {
                            return Ok(None);
                        }
                        let (f, st) = actor.features_stats(&obs, Mode::Train)?;
                        let head = actor.head(&f.detach())?;
                        Ok(Some((f, st, head)))
                    },
                    || -> candle_core::Result<_> {
                        if shared {
                            let (f, _) = critic.features_stats(&next, Mode::TrainNoGrad)?;
                            return Ok((None, actor.head(&f.detach())?));
                        }
                        let (f, st) = actor.features_stats(&next, Mode::TrainNoGrad)?;
                        Ok((st, actor.head(&f.detach())?))
                    },
                )
            },
            || {
                rayon::join(
                    || -> candle_core::Result<_> {
                        let (f, _) = target.features_stats(&next, Mode::Eval)?;
                        f.detach().flatten_all()?.to_vec1::<f32>()
                    },
                    || -> candle_core::Result<_> {
                        let (f, st) = critic.features_stats(&obs, Mode::Train)?;
                        let fc = f.detach().flatten_all()?.to_vec1::<f32>()?;
                        let x = concat_rows(&fc, &actions, n)?;
                        let q = critic.heads(&x)?;
                        Ok((f, st, fc.len() / n, q))
                    },
                )
            },
        );
        let (st_next, h_next) = r_next?;
        let f_target = r_target?;
        let (f_critic, st_critic, width, [head1, head2]) = r_critic?;
        let (q1, t1, hold1) = (head1.q, head1.tape, head1.hold_logit);
        let (q2, t2, hold2) = (head2.q, head2.tape, head2.hold_logit);
        // `f_actor` is `None` with a shared encoder: the actor's gradient stops at its head.
        let (f_actor, head) = match r_actor? {
            Some((f, st, head)) => {
                self.actor.apply_stats(st.as_ref());
                self.actor.apply_stats(st_next.as_ref());
                (Some(f), head)
            }
            None => (None, self.actor.head(&f_critic.detach())?),
        };
        self.critic.apply_stats(st_critic.as_ref());

        let eps = self.noise(n);
        // `log_prob` is of the dimensions under the main α: all of them, or
        // the leading ones when the residual has an α of its own
        // (`log_prob_res`, zeros otherwise).
        let tail = self.cfg.residual_entropy_dims;
        let (a_pi, log_prob, log_prob_res) =
            squash_rows_split(&head.mu, &head.log_std_raw, &eps, a, tail);
        let mean = |v: &[f32]| v.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
        let mean_log_prob = mean(&log_prob);
        let mean_log_prob_res = mean(&log_prob_res);

        // Entropy coefficient: J(α) = E[−log α · (log π + H̄)] (SAC paper
        // eq. 18), one per group of dimensions.
        let ent_coef = self.log_ent_coef.exp();
        let alpha = ent_coef as f32;
        let target_entropy = self.cfg.target_entropy();
        let c = &self.cfg;
        let ent_coef_loss = tune_log_alpha(
            &mut self.log_ent_coef,
            &mut self.ent_opt,
            mean_log_prob,
            target_entropy,
            c,
        );
        let mut residual_metrics = Vec::new();
        let mut alpha_res = 0.0f32;
        if let (Some((log_res, opt)), Some(target_res)) =
            (self.residual_ent.as_mut(), c.residual_target_entropy())
        {
            let coef = log_res.exp();
            alpha_res = coef as f32;
            let loss = tune_log_alpha(log_res, opt, mean_log_prob_res, target_res, c);
            residual_metrics = vec![
                ("ent_coef_residual".to_string(), coef),
                ("ent_coef_residual_loss".to_string(), loss),
                ("log_prob_residual".to_string(), mean_log_prob_res),
            ];
        }

        // Soft Bellman target: y = r + γ(1 − d)(min Q̄(s', a') − α log π(a'|s')),
        // a' ~ π(·|s'); with a residual α, − α log π₁ − α_res log π₂.
        let target_q: Vec<f32> = {
            let eps_n = self.noise(n);
            let (a_next, lp_next, lp_next_res) =
                squash_rows_split(&h_next.mu, &h_next.log_std_raw, &eps_n, a, tail);
            let x = concat_rows(&f_target, &a_next, n)?;
            let [(q1, _), (q2, _)] = self.critic_target.q_values(&x)?;
            let gamma = self.cfg.gamma as f32;
            (0..n)
                .map(|r| {
                    let soft = q1[r].min(q2[r]) - alpha * lp_next[r] - alpha_res * lp_next_res[r];
                    rewards[r] + (1.0 - dones[r]) * gamma * soft
                })
                .collect()
        };

        // Critic: J_Q = ½ Σᵢ E[(Qᵢ(s, a) − y)²] (SAC paper eq. 5).
        let mut critic_loss = 0.0f64;
        let mut d1 = vec![0.0f32; n];
        let mut d2 = vec![0.0f32; n];
        for r in 0..n {
            let (e1, e2) = (q1[r] - target_q[r], q2[r] - target_q[r]);
            critic_loss += 0.5 * (f64::from(e1 * e1) + f64::from(e2 * e2)) / n as f64;
            d1[r] = e1 * inv_n;
            d2[r] = e2 * inv_n;
        }
        // The hold head: J_hold = c · Σᵢ mean over rows that held nothing of
        // BCE(σ(logitᵢ), label), the label read off the next observation.
        // The same labels teach the grasp critic.
        let labels = match objects {
            Some(objects) if self.cfg.pick_hold_coef > 0.0 || self.grasp.is_some() => {
                Some(obs::hold_labels(
                    &obs_floats,
                    &next_floats,
                    n,
                    objects,
                    mm,
                    self.cfg.pick_hold_label,
                ))
            }
            _ => None,
        };
        let mut hold_metrics = Vec::new();
        let (mut dh1, mut dh2) = (Vec::new(), Vec::new());
        if self.cfg.pick_hold_coef > 0.0
            && let Some(labels) = &labels
        {
            let rows = labels.iter().flatten().count();
            let coef = self.cfg.pick_hold_coef as f32;
            let (mut loss, mut correct, mut held) = (0.0f64, 0usize, 0usize);
            dh1 = vec![0.0f32; n];
            dh2 = vec![0.0f32; n];
            for (r, label) in labels.iter().enumerate() {
                let Some(y) = *label else { continue };
                held += usize::from(y > 0.5);
                for (logit, d) in [(hold1[r], &mut dh1[r]), (hold2[r], &mut dh2[r])] {
                    let p = 1.0 / (1.0 + (-logit).exp());
                    // BCE with logits, the stable form: max(l, 0) − l·y + ln(1 + e^−|l|).
                    loss += f64::from(logit.max(0.0) - logit * y + (-logit.abs()).exp().ln_1p());
                    correct += usize::from((p > 0.5) == (y > 0.5));
                    *d = coef * (p - y) / rows as f32;
                }
            }
            if rows > 0 {
                hold_metrics = vec![
                    ("hold_loss".to_string(), loss / rows as f64),
                    (
                        "hold_accuracy".to_string(),
                        correct as f64 / (2 * rows) as f64,
                    ),
                    ("hold_rate".to_string(), held as f64 / rows as f64),
                ];
            }
        }
        let (mut grads, d_feat) =
            self.critic
                .twin_backward([&t1, &t2], [d1, d2], [&dh1, &dh2], width)?;
        let cols = width + a;
        encoder_grads(
            &f_critic,
            d_feat,
            &self.critic_params,
            objects.is_some(),
            &mut grads,
        )?;
        self.critic_opt.step(&self.critic_params, &grads)?;

        // The grasp critic's forward on the batch, kept for the actor's term
        // and for its own update after the actor's step (so the actor
        // follows it as it was before this update, as it follows Q).
        let grasp_forward = match (&self.grasp, &labels) {
            (Some(g), Some(_)) => {
                let (f, st) = g.net.features_stats(&obs, Mode::Train)?;
                let fg = f.detach().flatten_all()?.to_vec1::<f32>()?;
                Some((f, st, fg))
            }
            _ => None,
        };

        // Actor: J_π = E[α log π(a|s) − min Qᵢ(s, a)], a ~ π(·|s) reparameterised (eq. 7/12).
        let fc2 = self
            .critic
            .features(&obs, Mode::TrainNoGrad)?
            .detach()
            .flatten_all()?
            .to_vec1::<f32>()?;
        let x = concat_rows(&fc2, &a_pi, n)?;
        let [(p1, pt1), (p2, pt2)] = self.critic.q_values(&x)?;
        let mut actor_loss = 0.0f64;
        let mut g1 = vec![0.0f32; n];
        let mut g2 = vec![0.0f32; n];
        for r in 0..n {
            let m = p1[r].min(p2[r]);
            actor_loss +=
                f64::from(alpha * log_prob[r] + alpha_res * log_prob_res[r] - m) / n as f64;
            if p1[r] <= p2[r] {
                g1[r] = -inv_n;
            } else {
                g2[r] = -inv_n;
            }
        }
        let critic = &self.critic;
        let (dxa, dxb) = rayon::join(
            || critic.q_backward_input(0, &pt1, g1),
            || critic.q_backward_input(1, &pt2, g2),
        );
        let (dxa, dxb) = (dxa?, dxb?);
        let mut d_action = vec![0.0f32; n * a];
        for r in 0..n {
            for j in 0..a {
                d_action[r * a + j] = dxa[r * cols + width + j] + dxb[r * cols + width + j];
            }
        }
        // The grasp critic's term on pick rows: − λ · min Gᵢ(s, a); with
        // `grasp_critic_residual`, on the rows whose sampled action picks
        // the instructed object, and on the residual's dimensions alone.
        let residual_only = self.cfg.grasp_critic_residual;
        let grasp_rows = |labels: &[Option<f32>], acts: &[f32]| -> Vec<bool> {
            match objects {
                Some(objects) if residual_only => {
                    obs::instructed_picks(&obs_floats, acts, n, objects, mm, a)
                        .into_iter()
                        .zip(labels)
                        .map(|(p, l)| p && l.is_some())
                        .collect()
                }
                _ => labels.iter().map(Option::is_some).collect(),
            }
        };
        let mut grasp_metrics = Vec::new();
        if let (Some(g), Some(labels), Some((_, _, fg))) = (&self.grasp, &labels, &grasp_forward) {
            let lambda = self.cfg.grasp_critic_coef as f32;
            let gw = fg.len() / n;
            let x = concat_rows(fg, &a_pi, n)?;
            let [(p1, pt1), (p2, pt2)] = g.net.q_values(&x)?;
            let (mut h1, mut h2) = (vec![0.0f32; n], vec![0.0f32; n]);
            let (mut sum, mut picks) = (0.0f64, 0usize);
            let rows = grasp_rows(labels, &a_pi);
            for r in (0..n).filter(|&r| rows[r]) {
                let m = p1[r].min(p2[r]);
                actor_loss -= f64::from(lambda * m) / n as f64;
                sum += f64::from(m);
                picks += 1;
                if p1[r] <= p2[r] {
                    h1[r] = -lambda * inv_n;
                } else {
                    h2[r] = -lambda * inv_n;
                }
            }
            let (dxa, dxb) = rayon::join(
                || g.net.q_backward_input(0, &pt1, h1),
                || g.net.q_backward_input(1, &pt2, h2),
            );
            let (dxa, dxb) = (dxa?, dxb?);
            let gcols = gw + a;
            let first = if residual_only { a - 2 } else { 0 };
            for r in 0..n {
                for j in first..a {
                    d_action[r * a + j] += dxa[r * gcols + gw + j] + dxb[r * gcols + gw + j];
                }
            }
            if picks > 0 {
                grasp_metrics.push(("grasp_actor".to_string(), sum / picks as f64));
            }
        }
        // `residual_argmax_coef`: the critic's best residual, by search over
        // a grid, for the batch's picks of the instructed object or of any
        // letter (`residual_argmax_picks`).
        let (argmax_targets, argmax_metrics) = match objects {
            Some(objects) if self.cfg.residual_argmax_coef > 0.0 && self.argmax_gate.is_on() => {
                let (feats, net) = match (&self.grasp, &grasp_forward) {
                    (Some(g), Some((_, _, fg))) => (fg.as_slice(), &g.net),
                    _ => (fc2.as_slice(), &self.critic),
                };
                let picks = match self.cfg.residual_argmax_picks {
                    ArgmaxPicks::Instructed => {
                        obs::instructed_picks(&obs_floats, &actions, n, objects, mm, a)
                    }
                    ArgmaxPicks::Letters => {
                        obs::letter_picks(&obs_floats, &actions, n, objects, mm, a)
                    }
                };
                best_residuals(
                    net,
                    feats,
                    &actions,
                    &head.mu,
                    &picks,
                    self.cfg.residual_argmax_grid,
                    self.cfg.residual_argmax_rows,
                    self.cfg.residual_argmax_proximal as f32,
                )?
            }
            _ => (Vec::new(), Vec::new()),
        };
        let d_log_prob = vec![alpha * inv_n; n];
        let d_log_prob_res = vec![alpha_res * inv_n; if tail > 0 { n } else { 0 }];
        let (mut dmu, dls) = squash_rows_backward_split(
            &a_pi,
            &head.log_std_raw,
            &eps,
            &d_action,
            &d_log_prob,
            &d_log_prob_res,
            a,
            tail,
        );
        // κ · mean over the searched rows of ‖tanh μ_res − g*‖², on the mean;
        // with `residual_argmax_output_only` its gradient stops at μ's layer.
        let mut dmu_search = None;
        if !argmax_targets.is_empty() {
            let kappa = self.cfg.residual_argmax_coef as f32;
            let k = argmax_targets.len() as f32;
            let mut loss = 0.0f32;
            let d = if self.cfg.residual_argmax_output_only {
                dmu_search.insert(vec![0.0f32; dmu.len()])
            } else {
                &mut dmu
            };
            for &(r, target) in &argmax_targets {
                for (i, &t) in target.iter().enumerate() {
                    let j = r * a + a - 2 + i;
                    let m = head.mu[j].tanh();
                    let e = m - t;
                    loss += e * e;
                    d[j] += kappa * 2.0 * e * (1.0 - m * m) / k;
                }
            }
            actor_loss += f64::from(kappa * loss / k);
        }
        let mut grads = Grads::new();
        let d_feat = self
            .actor
            .head_backward_split(&head, dmu, dmu_search, dls, &mut grads)?;
        if let Some(f_actor) = &f_actor {
            encoder_grads(
                f_actor,
                d_feat,
                &self.actor_params,
                objects.is_some(),
                &mut grads,
            )?;
        }
        self.actor_opt.step(&self.actor_params, &grads)?;

        // The grasp critic: J_G = ½ Σᵢ mean over pick rows of (Gᵢ(s, a) − label)²,
        // grasp-fit's least squares on the stored actions.
        if let (Some(g), Some(labels), Some((f, st, fg))) =
            (self.grasp.as_mut(), &labels, grasp_forward)
        {
            let gw = fg.len() / n;
            let fit = grasp_rows(labels, &actions);
            let rows = fit.iter().filter(|&&f| f).count();
            if rows > 0 {
                let x = concat_rows(&fg, &actions, n)?;
                let [(g1, t1), (g2, t2)] = g.net.q_values(&x)?;
                let (mut d1, mut d2) = (vec![0.0f32; n], vec![0.0f32; n]);
                let (mut loss, mut correct, mut held) = (0.0f64, 0usize, 0usize);
                for (r, label) in labels.iter().enumerate() {
                    let (true, Some(y)) = (fit[r], *label) else {
                        continue;
                    };
                    held += usize::from(y > 0.5);
                    for (v, d) in [(g1[r], &mut d1[r]), (g2[r], &mut d2[r])] {
                        let e = v - y;
                        loss += 0.5 * f64::from(e * e);
                        correct += usize::from((v > 0.5) == (y > 0.5));
                        *d = e / rows as f32;
                    }
                }
                let (mut grads, d_feat) =
                    g.net.twin_backward([&t1, &t2], [d1, d2], [&[], &[]], gw)?;
                encoder_grads(&f, d_feat, &g.params, true, &mut grads)?;
                g.opt.step(&g.params, &grads)?;
                grasp_metrics.extend([
                    ("grasp_loss".to_string(), loss / rows as f64),
                    (
                        "grasp_accuracy".to_string(),
                        correct as f64 / (2 * rows) as f64,
                    ),
                    ("grasp_rate".to_string(), held as f64 / rows as f64),
                    // The share of the batch it was fitted on.
                    ("grasp_rows".to_string(), rows as f64 / n as f64),
                ]);
            }
            g.net.apply_stats(st.as_ref());
        }

        // Target critic: θ̄ ← τθ + (1 − τ)θ̄; batch-norm statistics copied.
        if gradient_step.is_multiple_of(self.cfg.target_update_interval) {
            self.polyak_update()?;
        }
        self.updates += 1;

        let mut metrics = vec![
            ("critic_loss".into(), critic_loss),
            ("actor_loss".into(), actor_loss),
            ("ent_coef".into(), ent_coef),
            ("ent_coef_loss".into(), ent_coef_loss),
            // Of the whole action, whether or not the residual has its own α.
            ("log_prob".into(), mean_log_prob + mean_log_prob_res),
            (
                "q_mean".into(),
                q1.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64,
            ),
            // The largest |Q| of the batch: a critic that diverges in one
            // region of the state space shows here long before q_mean moves
            // (`examples/td_diag.rs` takes such a batch apart).
            (
                "q_abs_max".into(),
                q1.iter()
                    .chain(&q2)
                    .fold(0.0f64, |m, &v| m.max(f64::from(v.abs()))),
            ),
        ];
        metrics.extend(residual_metrics);
        metrics.extend(hold_metrics);
        metrics.extend(grasp_metrics);
        metrics.extend(argmax_metrics);
        if self.cfg.residual_argmax_after_success > 0.0 {
            metrics.push((
                "residual_argmax_on".to_string(),
                f64::from(u8::from(self.argmax_gate.is_on())),
            ));
        }
        Ok(metrics)
    }

    /// The soft Bellman error of `n` transitions sampled with `rng`, taken
    /// apart: what a critic update would see, computed without changing the
    /// learner (its parameters, running statistics and generators stay as
    /// they are; batch-norm layers use the batch's statistics as in training).
    /// For finding which transitions drive a large critic loss.
    pub fn td_breakdown(&self, n: usize, rng: &mut ChaCha8Rng) -> Result<TdBreakdown, RlError> {
        let a = self.cfg.action_dim;
        let sample = self.buffer.sample(n, rng)?;
        let (objects, mm) = (self.objects(), self.cfg.miss_memory);
        let obs =
            obs::batch_from_rows(sample.obs_crops.clone(), &sample.obs_floats, n, objects, mm)?;
        let next = obs::batch_from_rows(
            sample.next_crops.clone(),
            &sample.next_floats,
            n,
            objects,
            mm,
        )?;
        let (f_next, _) = if self.cfg.shared_encoder {
            self.critic.features_stats(&next, Mode::TrainNoGrad)?
        } else {
            self.actor.features_stats(&next, Mode::TrainNoGrad)?
        };
        let h_next = self.actor.head(&f_next.detach())?;
        let (f_critic, _) = self.critic.features_stats(&obs, Mode::TrainNoGrad)?;
        let fc = f_critic.detach().flatten_all()?.to_vec1::<f32>()?;
        let [(q1, _), (q2, _)] = self
            .critic
            .q_values(&concat_rows(&fc, &sample.actions, n)?)?;
        let eps: Vec<f32> = (0..n * a).map(|_| rng.sample(StandardNormal)).collect();
        let tail = self.cfg.residual_entropy_dims;
        let (a_next, lp_next, lp_next_res) =
            squash_rows_split(&h_next.mu, &h_next.log_std_raw, &eps, a, tail);
        // min(Q1, Q2)(s', a') of `critic` with its batch norm in `mode`.
        let min_q = |critic: &Critic, mode: Mode| -> Result<Vec<f32>, RlError> {
            let (f, _) = critic.features_stats(&next, mode)?;
            let x = concat_rows(&f.detach().flatten_all()?.to_vec1::<f32>()?, &a_next, n)?;
            let [(q1, _), (q2, _)] = critic.q_values(&x)?;
            Ok(q1.iter().zip(&q2).map(|(x, y)| x.min(*y)).collect())
        };
        // The target as training computes it, then the same target critics
        // with the batch's statistics and the online critics on s' both
        // ways: a gap shows running statistics misrepresenting a batch.
        let next_q = min_q(&self.critic_target, Mode::Eval)?;
        let next_q_batch_stats = min_q(&self.critic_target, Mode::TrainNoGrad)?;
        let next_q_online_running = min_q(&self.critic, Mode::Eval)?;
        let next_q_online_batch = min_q(&self.critic, Mode::TrainNoGrad)?;
        let alpha = self.log_ent_coef.exp() as f32;
        let alpha_residual = self.residual_ent_coef().map(|a| a as f32);
        let alpha_res = alpha_residual.unwrap_or(0.0);
        let gamma = self.cfg.gamma as f32;
        let target = (0..n)
            .map(|r| {
                let soft = next_q[r] - alpha * lp_next[r] - alpha_res * lp_next_res[r];
                sample.rewards[r] + (1.0 - sample.dones[r]) * gamma * soft
            })
            .collect();
        Ok(TdBreakdown {
            alpha,
            alpha_residual,
            q1,
            q2,
            next_q,
            next_q_batch_stats,
            next_q_online_running,
            next_q_online_batch,
            next_log_prob: lp_next
                .iter()
                .zip(&lp_next_res)
                .map(|(x, y)| x + y)
                .collect(),
            next_log_prob_residual: lp_next_res,
            next_mu: h_next.mu.clone(),
            target,
            sample,
        })
    }

    /// SB3's `polyak_update` of the target critic, and its copy of the
    /// batch-norm running statistics.
    pub fn polyak_update(&mut self) -> candle_core::Result<()> {
        let tau = self.cfg.tau as f32;
        for ((_, src), (_, dst)) in self
            .critic_params
            .entries()
            .iter()
            .zip(self.target_params.entries())
        {
            let s = src.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            let mut d = dst.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            for (x, y) in d.iter_mut().zip(&s) {
                *x = *x * (1.0 - tau) + *y * tau;
            }
            dst.set(&Tensor::from_vec(d, dst.shape(), dst.device())?)?;
        }
        if let (Some(src), Some(dst)) = (
            self.critic.encoder.running().cloned(),
            self.critic_target.encoder.running_mut(),
        ) {
            *dst = src;
        }
        Ok(())
    }

    /// Actor parameters, in order.
    pub fn actor_parameters(&self) -> &ParamSet {
        &self.actor_params
    }

    /// Critic parameters, in order.
    pub fn critic_parameters(&self) -> &ParamSet {
        &self.critic_params
    }

    /// Target-critic parameters, in the critic's order.
    pub fn target_parameters(&self) -> &ParamSet {
        &self.target_params
    }

    /// The kernel path in use.
    pub fn kernel_path(&self) -> KernelPath {
        self.path
    }
}

impl Algorithm for Sac {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "sac".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "Soft Actor-Critic (SB3 semantics) with the paper's object-centric attention network".into(),
        }
    }

    /// Settings are a [`SacConfig`] as TOML (any subset of its fields;
    /// the rest keep their defaults). Only before the first transition: the
    /// learner is rebuilt from its seed.
    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        if settings.trim().is_empty() {
            return Ok(());
        }
        if self.steps > 0 {
            return Err(PluginError::InvalidInput(
                "SAC settings can only change before the first transition".into(),
            ));
        }
        let cfg: SacConfig = toml::from_str(settings).map_err(|e| {
            PluginError::InvalidInput(format!("SAC settings are not a valid SacConfig: {e}"))
        })?;
        *self = Sac::with_kernels(cfg, self.seed, self.path)?;
        Ok(())
    }

    fn act(
        &mut self,
        observation: &AgentObservation,
        deterministic: bool,
    ) -> Result<Vec<f32>, PluginError> {
        let rec = self.record_of_agent(observation)?;
        Ok(self.act_record(&rec, deterministic)?)
    }

    fn observe(&mut self, t: &Transition) -> Result<(), PluginError> {
        let o = self.record_of_agent(&t.observation)?;
        let n = self.record_of_agent(&t.next_observation)?;
        self.observe_record(&o, &t.action, t.reward, &n, t.terminated)?;
        if t.terminated || t.truncated {
            self.argmax_gate.record(t.terminated);
        }
        Ok(())
    }

    fn update(&mut self) -> Result<Vec<Metric>, PluginError> {
        Ok(self.maybe_train()?)
    }

    fn save_state(&mut self) -> Result<Vec<u8>, PluginError> {
        Ok(crate::checkpoint::to_bytes(self)?)
    }

    fn load_state(&mut self, state: &[u8]) -> Result<(), PluginError> {
        Ok(crate::checkpoint::load_bytes(self, state)?)
    }

    /// See [`crate::checkpoint::branch_bytes`] for the settings a branch
    /// may change.
    fn branch_state(&mut self, state: &[u8]) -> Result<Vec<String>, PluginError> {
        Ok(crate::checkpoint::branch_bytes(self, state)?)
    }
}
