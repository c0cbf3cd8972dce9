//! Every hyperparameter of the learner, with its source.

use serde::{Deserialize, Serialize};

/// Which network the learner builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum PolicyKind {
    /// The paper's object-centric attention network over
    /// [`explorllm_api::AgentObservation`]s (DESIGN.md §3).
    Attention {
        /// Object slots (paper: 6).
        objects: usize,
    },
    /// An MLP over a flat observation vector (SB3's `MlpPolicy`), for
    /// vector tasks such as the built-in point-reach and pendulum checks.
    Mlp {
        /// Observation dimension.
        obs_dim: usize,
    },
}

/// What the hold head ([`SacConfig::pick_hold_coef`]) is taught to predict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HoldLabel {
    /// 1 when the next observation has any object in the gripper.
    #[default]
    Any,
    /// 1 when the next observation has the object to pick in the gripper
    /// (the first goal flag of the attention observation, short horizon).
    Instructed,
}

impl HoldLabel {
    fn is_any(&self) -> bool {
        *self == HoldLabel::Any
    }
}

/// Which minibatch rows the residual search ([`SacConfig::residual_argmax_coef`])
/// acts on: stored picks, made with nothing in the gripper, of the object
/// that the stored action's highest score selects among the present ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArgmaxPicks {
    /// Picks of the object the goal flags mark to pick
    /// ([`crate::obs::instructed_picks`]): the short task's instructed
    /// letter. The long task's goal flags mark none.
    #[default]
    Instructed,
    /// Picks of any letter ([`crate::obs::letter_picks`]: the first
    /// [`crate::obs::LETTER_SLOTS`] slots, as the observation's fixed
    /// order puts the letters before the bowls), instructed or not, at home
    /// in its bowl or not: every pick whose grasp can hold.
    Letters,
}

impl ArgmaxPicks {
    fn is_instructed(&self) -> bool {
        *self == ArgmaxPicks::Instructed
    }
}

/// Soft Actor-Critic settings. Defaults are the paper's authors' (learning
/// rate, γ, batch, τ: DESIGN.md §3) and Stable-Baselines3 2.x's `SAC` for
/// everything they left unsaid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacConfig {
    /// Network kind and observation shape. Default: the paper's attention
    /// network over 6 objects.
    pub policy: PolicyKind,
    /// Action dimension (paper: 9 = primitive, 6 object scores, residual x, y).
    pub action_dim: usize,
    /// Adam learning rate of actor, critic and entropy coefficient (paper
    /// authors: 1.5e-4; SB3: 3e-4).
    pub learning_rate: f64,
    /// Adam learning rate of the actor alone; `None` = `learning_rate` (the
    /// paper, its authors' code and SB3: one rate for every network). A
    /// larger rate lets the actor follow a critic that has already found
    /// where the suction holds (`explorllm grasp-fit`: the critic's best
    /// point holds in 0.94–0.98 of held-out scenes by 3 000 updates, the
    /// actor's mode in 0.68–0.78 by 12 000; `docs/results/sh-research`).
    /// Not the paper's setting. Left out of the checkpoint's manifest when
    /// unset, so that a checkpoint of the default configuration is what a
    /// build without this key wrote, byte for byte, and such builds read it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actor_learning_rate: Option<f64>,
    /// Replay buffer capacity in transitions (paper: the run length; SB3: 1e6).
    pub buffer_size: usize,
    /// Environment steps before learning starts; until then `act` samples
    /// uniformly (SB3 default 100). `explorllm train` sets it from the
    /// experiment's `[train] learning_starts`.
    pub learning_starts: usize,
    /// Minibatch size (paper authors and SB3: 256).
    pub batch_size: usize,
    /// Polyak coefficient of the target critic (paper authors and SB3: 0.005).
    pub tau: f64,
    /// Discount (paper authors: 0.9; SB3: 0.99).
    pub gamma: f64,
    /// Learn every this many environment steps (SB3: 1).
    pub train_freq: usize,
    /// Gradient steps per learning call (SB3: 1).
    pub gradient_steps: usize,
    /// Initial entropy coefficient α of SB3's `"auto"` (SB3: 1.0).
    pub ent_coef_init: f64,
    /// Learn α (SB3 `ent_coef="auto"`: true); false keeps it fixed at `ent_coef_init`.
    pub learn_ent_coef: bool,
    /// Target entropy; `None` = SB3's `"auto"`, `−action_dim` (paper: −9).
    /// With [`SacConfig::residual_entropy_dims`] > 0 it is the target of the
    /// leading dimensions only, and `None` means `−(action_dim − residual_entropy_dims)`.
    pub target_entropy: Option<f64>,
    /// The last this many action dimensions get an entropy coefficient and a
    /// target entropy of their own (0 = one α for the whole action: SB3, the
    /// paper and its authors' code). In ExploRLLM's action the last 2 are the
    /// residual; with one shared α the saturated primitive and object
    /// dimensions leave the whole entropy budget to the residual, which then
    /// stays broad (`docs/results/sh-research/README.md`). Two coefficients
    /// follow SAC for hybrid actions: Delalleau et al. 2019 ("Discrete and
    /// continuous action representation for practical RL in video games")
    /// and the ALF library's hybrid-action SAC, whose actor loss is
    /// `α₁ log π₁ + α₂ log π₂ − Q` and soft value `Q − α₁ log π₁ − α₂ log π₂`.
    pub residual_entropy_dims: usize,
    /// Target entropy of the last [`SacConfig::residual_entropy_dims`]
    /// dimensions; `None` = `−residual_entropy_dims` (SB3's rule applied to them).
    /// Measured on SH (seed 0, the instructed hold-head config): −1 keeps
    /// the residual's σ at 1.5–2.5 px by 45k; +0.5 keeps it at 5–6.5 px and
    /// lowered the mode from 0.79 / 0.68 to 0.49 / 0.48, sampled actions
    /// unchanged (`docs/results/sh-research/README.md`).
    pub residual_target_entropy: Option<f64>,
    /// Initial α of those dimensions; `None` = `ent_coef_init`. Learned
    /// when `learn_ent_coef` is, fixed otherwise.
    pub residual_ent_coef_init: Option<f64>,
    /// Update the target every this many gradient steps (SB3: 1).
    pub target_update_interval: usize,
    /// Hidden layers of the actor and of each Q head (paper and SB3: [256, 256]).
    pub net_arch: Vec<usize>,
    /// The convolution stack ends with the paper's second `MaxPool2` (true,
    /// the paper and its authors' code: 12 features per crop). False keeps
    /// the second convolution's 2 × 2 positions, 48 features per crop into
    /// `Linear(48→12)`: the pool keeps which strokes a crop shows but not
    /// where, and a residual that lands on a letter's stroke needs the
    /// where (`docs/results/sh-research/README.md`, "Sampled actions grasp
    /// no better at the first attempt"). Not the paper's network.
    pub final_pool: bool,
    /// The actor's head reads the critic's encoder features, detached, and
    /// the actor's own encoder is left unused (false: the paper, SB3's
    /// `share_features_extractor = False` default for SAC, each network with
    /// its own encoder). True is the encoder sharing of SAC-AE (Yarats et
    /// al., 2019) and DrQ (Kostrikov et al., 2020): the convolutions learn
    /// from the critic's loss alone, and the actor's gradient stops at its
    /// head. Measured with `explorllm grasp-fit` and α₀ = 1: it does not make
    /// the actor follow a critic that already knows where the suction holds
    /// (the mode stayed at the crop's centre through 6 000 updates); what
    /// holds the actor there is the entropy coefficients' slow fall
    /// (`docs/results/sh-research/README.md`, "What the network can learn").
    /// Not the paper's network.
    pub shared_encoder: bool,
    /// Each encoder also reads every crop through a spatial soft-argmax
    /// ([`crate::kernels::keypoints`]): a convolution of its own with the
    /// first layer's shape, a softmax over each of its six 12 × 12 maps
    /// with a learned temperature, and the expected position of each, so
    /// 12 more numbers per crop that are image positions (Levine et al.,
    /// "End-to-End Training of Deep Visuomotor Policies", 2016). They join
    /// the stack's features into `Linear(12 + 12 → 12)`; the token is
    /// unchanged. Why: the agents' residuals hardly depend on a letter's
    /// yaw, and the pooled stack keeps which strokes a crop shows but
    /// little of where (`docs/results/sh-research/README.md`, "Sampled
    /// actions grasp no better at the first attempt"); the residual is a
    /// position. Not the paper's network (false: the paper). Attention
    /// network only. Left out of the manifest when false, so checkpoints
    /// without it are unchanged.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub crop_keypoints: bool,
    /// Each sampled transition is turned by `k · 90°`, `k ~ U{0..3}`: every
    /// crop of its observation and next observation, and its residual
    /// ([`crate::augment`]). Picks and places are unchanged by a turn of the
    /// world about each detected centre, so this shows the critic each
    /// stored residual under four orientations of the letter. Measured
    /// (`docs/results/sh-research/README.md`, "How many picks the critic
    /// needs"): in `explorllm grasp-fit` 2 500 labelled picks leave the
    /// critic at chance and turned they teach it what 10 000 plain ones do;
    /// in training (three seeds) the task is learned earlier, but the mode
    /// and the critic's grasp end where they were without it. Attention
    /// network only. False: the paper. Left out of the manifest when false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub rotation_augment: bool,
    /// Weight of an auxiliary loss that teaches the critic whether an action
    /// leaves an object in the gripper (0: off, the paper). Each Q head gets a
    /// second output, a logit sharing all of Q's hidden layers
    /// ([`crate::network::Critic`]), fitted by binary cross-entropy on every
    /// sampled transition whose observation holds nothing: the label is
    /// whether its next observation holds something (the gripper's in-hand
    /// flags, which the observation carries; no simulator state). The loss
    /// is the mean over those rows, summed over the two heads, times this
    /// weight, and its gradient joins the critic's. Q's own target is
    /// untouched. Why: `explorllm grasp-fit` fits the same critic to 0/1
    /// hold labels and finds a holding point in 0.94–0.98 of held-out
    /// scenes, while the RL critic, fitted to soft Bellman targets in which
    /// a miss costs 0.1 and a retry, does no better than chance
    /// (`docs/results/sh-research/README.md`, "How many picks the critic
    /// needs"); the auxiliary task gives its hidden layers grasp-fit's
    /// signal (the auxiliary-task idea of UNREAL, Jaderberg et al., 2017).
    /// Measured at 1.0 (same document, "An auxiliary hold head", two seeds):
    /// worse, not better. The head ranks residuals no better than Q, and its
    /// loss, 7–90 times the critic's, takes over the shared layers with a
    /// label that is the same for every letter, so the letter choice falls
    /// to chance. At 0.1 (same document, "The hold head at 0.1") the letter
    /// choice survives, and with [`HoldLabel::Instructed`] the mode rose
    /// above the config without the head over three seeds and came back
    /// level with it within the spread over six (the figures are there, per
    /// seed); at 0.3 (one seed) it is below the same seed at 0.1, at 0.03
    /// (two seeds) level with 0.1 and with no head. Not the paper's method.
    /// Attention network only. Left out of the manifest when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub pick_hold_coef: f64,
    /// What the hold head's label counts as a hold (with `pick_hold_coef` >
    /// 0): `any` object in the gripper (the default), or only the
    /// `instructed` one, the object the observation's goal flags mark to
    /// pick. Why `instructed`: at weight 1 the `any` label, the same for
    /// every letter, took the shared layers over and the letter choice fell
    /// to chance; a label that is 1 only for the instructed letter asks the
    /// same layers for the letter choice as well as the grasp point. It reads
    /// the short-horizon goal flags: in the long-horizon task they are all 0
    /// (the instruction names no single object), every label would be 0, and
    /// `any` is the one to use; an experiment config with `task = "lh"` and
    /// `instructed` is refused when it loads. Left out of the manifest when
    /// `any`.
    #[serde(skip_serializing_if = "HoldLabel::is_any")]
    pub pick_hold_label: HoldLabel,
    /// Weight λ of the grasp critic in the actor's objective; 0 (the
    /// default, the paper) builds none. Above 0 the learner keeps a second
    /// critic of the same architecture as SAC's (its own encoder and twin
    /// heads, its own Adam at `learning_rate`, no target network) that is
    /// fitted, at every update, to the hold label of the batch's picks (the
    /// rows whose observation has nothing in the gripper; the label is
    /// `pick_hold_label`'s) by least squares, as `explorllm grasp-fit` fits
    /// the critic to labelled picks, so `min(G₁, G₂)(s, a)` estimates the
    /// probability that the pick holds. The actor's objective on those rows
    /// gains `− λ · min(G₁, G₂)(s, a)`, `a ~ π(·|s)`: J_π = E[α log π −
    /// min Qᵢ − λ·\[pick\]·min Gᵢ]. `explorllm qmap` reads it where it reads
    /// the hold head. Why: on labelled picks the critic finds where a letter
    /// holds in 0.94–0.98 of held-out scenes, while the RL critic and the
    /// hold head that shares its layers (`pick_hold_coef`) rank residuals
    /// near chance (`docs/results/sh-research/README.md`); a network of its
    /// own gets grasp-fit's signal without Q's targets in its layers and
    /// without its loss in Q's. The update costs about one more critic
    /// forward and backward. Not the paper's method; attention network only;
    /// it replaces the hold head (the two together are refused). Left out
    /// of the manifest when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub grasp_critic_coef: f64,
    /// The grasp critic rates residuals only (with `grasp_critic_coef` > 0
    /// and `pick_hold_label = "instructed"`; false, the default, rates the
    /// whole action). It is fitted on the batch's picks of the instructed
    /// object alone ([`crate::obs::instructed_picks`]: the object the
    /// stored action's highest score selects among the present ones is the
    /// one the goal flags mark), so that a zero is a grasp that missed and
    /// never a wrong letter, as in `explorllm grasp-fit`'s data; and its
    /// term in the actor's objective is taken on the rows whose sampled
    /// action picks that object and reaches the residual's last two action
    /// dimensions alone, so that the primitive and the letter choice stay
    /// Q's. Why: over the whole action the grasp critic's best point held
    /// in 0.54–0.63 of scenes (chance 0.42–0.51, grasp-fit 0.89–0.95), its
    /// label was 1 in 2–34 % of the picks, mostly 0 for a wrong letter,
    /// and on one of two seeds its term kept the actor from learning the
    /// letter at all (`docs/results/sh-research/README.md`, "A grasp critic
    /// of its own"). Not the paper's method. Left out of the manifest when
    /// false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub grasp_critic_residual: bool,
    /// Weight κ of a regression of the actor's mean residual onto the
    /// critic's best residual (0, the default: off, the paper). On up to
    /// `residual_argmax_rows` rows of each minibatch whose stored action is
    /// a pick of the instructed object ([`crate::obs::instructed_picks`]),
    /// the critic rates that action with its residual replaced by each
    /// point of a `residual_argmax_grid` × `residual_argmax_grid` grid over
    /// the residual square (cell centres), and the actor's loss gains
    /// `κ · mean over those rows of ‖tanh μ_res(s) − g*(s)‖²`, g* the grid
    /// point of the largest `min(Q₁, Q₂)`, or of `min(G₁, G₂)` when there is
    /// a grasp critic (`grasp_critic_coef`). The gradient reaches the mean
    /// of the residual's two dimensions only. Why: SAC's actor follows the
    /// critic's gradient at its own samples, a local signal; on labelled
    /// picks (`explorllm grasp-fit`) the critic's best point holds in
    /// 0.94–0.98 of held-out scenes while the actor's mode, following it,
    /// holds in 0.68–0.78, the R and the V the furthest behind
    /// (`docs/results/sh-research/README.md`, "What the network can
    /// learn"). A target found by search over the whole square is the
    /// critic's greedy action, as in QT-Opt's cross-entropy maximisation
    /// (Kalashnikov et al., 2018), distilled into the actor's mean, as
    /// AWAC and TD3+BC add a regression term to the actor's objective. The
    /// search costs `rows · grid²` evaluations of the twin heads per
    /// update (7 200 with the defaults). Measured (same document, "The
    /// critic's best residual as the actor's target"): on labelled picks,
    /// κ = 1 and β = 1, the mode holds in 0.84 of held-out scenes against
    /// 0.68 without the search (with 8 rows of 11 × 11 points too); in
    /// training, the best SH config with κ = 1, β = 0.1 and 8 rows of
    /// 11 × 11 points, seed 1: 0.86 / 0.64 (NO / AO) against 0.73 / 0.60
    /// for the same seed without, but over seeds 0–3 0.50 ± 0.33 / 0.42 ±
    /// 0.24 against 0.67 ± 0.14 / 0.61 ± 0.07: two runs had not learned the
    /// task by 45 000 steps. Not a remedy on the paper's schedule. The rows
    /// are `residual_argmax_picks`'s; with its default, the instructed
    /// object's picks, the search is the short task's: the long task's goal
    /// flags name no letter, so no row is searched and nothing changes (a
    /// 100 000-step LH run with it, from the take-off on, was the run
    /// without it bit for bit, `docs/results/lh-paper/README.md`), and an
    /// experiment config with `task = "lh"`, κ > 0 and those rows is
    /// refused when it loads. Not the paper's method; attention network
    /// only. Left out of the manifest when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub residual_argmax_coef: f64,
    /// Points per side of the grid that `residual_argmax_coef` searches
    /// (default 15: the ±14 px square at 1.87 px). Left out of the
    /// manifest at its default.
    #[serde(skip_serializing_if = "is_default_argmax_grid")]
    pub residual_argmax_grid: usize,
    /// The most minibatch rows that `residual_argmax_coef` searches per
    /// update (default 32). Left out of the manifest at its default.
    #[serde(skip_serializing_if = "is_default_argmax_rows")]
    pub residual_argmax_rows: usize,
    /// Weight β of a proximal term in `residual_argmax_coef`'s search: the
    /// best point is the one of the largest `min Qᵢ(g) − β · ‖g − tanh
    /// μ_res‖²` (residual in action units, ±1 for ±14 px), so that among
    /// points the critic rates alike the one nearest the actor's mean is
    /// the target (default 1). Why: with β = 0 the search's best point jumps
    /// between strokes and around the O's ring that the critic rates within
    /// a hair of each other, and the regression onto such targets takes the
    /// mean to their average, the crop's centre (in `explorllm grasp-fit`
    /// the mode fell from 0.68 to 0.34 of held-out scenes while the
    /// critic's best point held in 0.94; β = 0.1 ends at 0.72 and β = 3 at
    /// 0.64, β = 1 at 0.84; `docs/results/sh-research/README.md`). The
    /// default is for a score that ranges over about 1 between a hold and
    /// a miss (grasp-fit's labels, a grasp critic); SAC's Q differs by about
    /// a tenth of that, and the RL config uses 0.1. Left out of the manifest
    /// at its default.
    #[serde(skip_serializing_if = "is_default_argmax_proximal")]
    pub residual_argmax_proximal: f64,
    /// `residual_argmax_coef`'s gradient trains the actor's μ output layer
    /// only (default false: it goes on through the latent layers and the
    /// encoder, as the rest of the actor's loss). Why: with the search, two
    /// of four seeds of the best SH config had not learned the task by
    /// 45 000 steps (training success 0.60–0.63 where the same seeds
    /// without it were at 0.98–0.99), and the search's term is the one
    /// change; it reaches only the residual's two mean dimensions, but
    /// through the encoder and latent layers that the primitive's and the
    /// object's dimensions share. Stopped at μ's layer, the shared layers
    /// learn as without the search, and the search moves only the linear
    /// read-out of the residual from them, as a target network's head or a
    /// linear probe is trained on frozen features. Measured (the best SH
    /// config with the search, 45 000 steps, pixel detector, the mode,
    /// means over evaluation seeds 0–2, NO / AO): seeds 0 and 3 learned the
    /// task with it and scored 0.66 / 0.65 and 0.65 / 0.59, against 0.21 /
    /// 0.21 and 0.23 / 0.21 with the search all the way through and 0.79 /
    /// 0.68 and 0.46 / 0.51 without the search; seed 1 0.74 / 0.60 (0.86 /
    /// 0.64 all the way through, 0.73 / 0.60 without): seeds 0, 1, 3 0.68 ±
    /// 0.05 / 0.62 ± 0.03 against 0.66 ± 0.18 / 0.60 ± 0.08 without, level
    /// (`docs/results/sh-research/README.md`, "The search's gradient
    /// stopped at the μ layer"). Left out of the manifest when false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub residual_argmax_output_only: bool,
    /// `residual_argmax_coef`'s search waits until the run has learned the
    /// task: it starts once the share of successful episodes among the last
    /// `residual_argmax_success_episodes` reaches this value, and stays on
    /// from then (default 0: the search from the first update). An episode
    /// counts as a success when it ends terminated rather than truncated
    /// (the tabletop tasks terminate on success only); the learner counts
    /// the episodes it observes through [`explorllm_api::Algorithm`]'s
    /// `observe`, exploration episodes included, as the training log's
    /// success column does. The count and the switch are saved in
    /// checkpoints, so a resumed run switches at the same step. Why: with
    /// the search from the start, seed 1 of the best SH config scored 0.86
    /// / 0.64 and its first picks held more often (R 0.79, V 0.82), but two
    /// seeds of four had not learned the task by 45 000 steps; the same
    /// seeds without the search reached a success of 0.9 over 100 episodes
    /// at 32 000–36 000 steps, and seed 1 with it at 37 000
    /// (`docs/results/sh-research/README.md`). Started there, the search
    /// acts on a run whose primitive and object are learned, to move its
    /// grasp. Measured (0.9 over 100 episodes, the best SH config with
    /// the search, 45 000 steps, pixel detector, the mode, means over
    /// evaluation seeds 0–2, NO / AO): every seed kept the task; seeds 0,
    /// 1, 3 scored 0.77 / 0.63, 0.64 / 0.59 and 0.67 / 0.71, together 0.69
    /// ± 0.07 / 0.64 ± 0.06 against 0.66 ± 0.18 / 0.60 ± 0.08 without the
    /// search: level (same document, "The search from the take-off on").
    /// Continued to 60 000 steps they score 0.82 ± 0.03 / 0.70 ± 0.04, but
    /// seeds 0 and 1 without the search reach 0.79 / 0.68 and 0.81 / 0.60
    /// the same way (with it 0.85 / 0.70 and 0.79 / 0.66), and seed 2 at
    /// 60 000 0.79 / 0.64 without it against 0.77 / 0.67 with it: over the
    /// three pairs the search adds +0.01 ± 0.05 / +0.04 ± 0.02, and the
    /// gain over 45k is the longer run's. Not the paper's method. Left out
    /// of the manifest when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub residual_argmax_after_success: f64,
    /// The episodes over which `residual_argmax_after_success` measures
    /// the success (default 100). Left out of the manifest at its default.
    #[serde(skip_serializing_if = "is_default_argmax_success_episodes")]
    pub residual_argmax_success_episodes: usize,
    /// Which rows `residual_argmax_coef` searches: the picks of the
    /// `instructed` object (the default; short task), or the picks of any
    /// of the `letters`. Why `letters`: the long task's instruction names a
    /// sequence, not one letter, so its goal flags mark none and the
    /// instructed rows are empty (a 100 000-step LH run with the search was
    /// the run without it bit for bit, `docs/results/lh-paper/README.md`);
    /// there every letter is to be picked, and its mode's gap is three first
    /// grasps in a row, where `qmap` showed the critic's best point holding
    /// in scenes where the actor's mode missed. On the short task `letters`
    /// also searches picks of the wrong letter, whose Q says little about
    /// the grasp. Not the paper's method. Left out of the manifest at its
    /// default.
    #[serde(skip_serializing_if = "ArgmaxPicks::is_instructed")]
    pub residual_argmax_picks: ArgmaxPicks,
    /// The observations carry the miss memory
    /// ([`explorllm_api::AgentObservation::missed`]: per object whether its
    /// last pick in this scene missed, and that pick's residual), and each
    /// object token of the attention network takes those 3 values after the
    /// paper's 6 ([`crate::network::extras`]: 9 per object, tokens of 21).
    /// Why: a failed suction leaves the scene and so the paper's observation
    /// unchanged, and a deterministic actor then repeats a missed pick
    /// forever; with the memory in its input it can learn to try elsewhere.
    /// An observation whose `missed` does not match this setting is refused.
    /// In an experiment config set it together with `[perception.settings]
    /// miss_memory = true`, which makes the environment fill the memory.
    /// Not the paper's observation. Attention network only. Left out of the
    /// manifest when false, so checkpoints without it are unchanged.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub miss_memory: bool,
    /// Adam β₁ (PyTorch: 0.9).
    pub adam_beta1: f64,
    /// Adam β₂ (PyTorch: 0.999).
    pub adam_beta2: f64,
    /// Adam ε (PyTorch: 1e-8).
    pub adam_eps: f64,
}

impl Default for SacConfig {
    fn default() -> Self {
        SacConfig {
            policy: PolicyKind::Attention { objects: 6 },
            action_dim: explorllm_api::ACTION_DIM,
            learning_rate: 1.5e-4,
            actor_learning_rate: None,
            buffer_size: 100_000,
            learning_starts: 100,
            batch_size: 256,
            tau: 0.005,
            gamma: 0.9,
            train_freq: 1,
            gradient_steps: 1,
            ent_coef_init: 1.0,
            learn_ent_coef: true,
            target_entropy: None,
            residual_entropy_dims: 0,
            residual_target_entropy: None,
            residual_ent_coef_init: None,
            target_update_interval: 1,
            net_arch: vec![256, 256],
            final_pool: true,
            shared_encoder: false,
            crop_keypoints: false,
            rotation_augment: false,
            pick_hold_coef: 0.0,
            pick_hold_label: HoldLabel::Any,
            grasp_critic_coef: 0.0,
            grasp_critic_residual: false,
            residual_argmax_coef: 0.0,
            residual_argmax_grid: DEFAULT_ARGMAX_GRID,
            residual_argmax_rows: DEFAULT_ARGMAX_ROWS,
            residual_argmax_proximal: DEFAULT_ARGMAX_PROXIMAL,
            residual_argmax_output_only: false,
            residual_argmax_after_success: 0.0,
            residual_argmax_success_episodes: DEFAULT_ARGMAX_SUCCESS_EPISODES,
            residual_argmax_picks: ArgmaxPicks::Instructed,
            miss_memory: false,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
        }
    }
}

impl SacConfig {
    /// The target entropy in force: of the whole action, or of its leading
    /// dimensions when the residual has an α of its own.
    pub fn target_entropy(&self) -> f64 {
        self.target_entropy
            .unwrap_or(-(self.action_dim.saturating_sub(self.residual_entropy_dims) as f64))
    }

    /// The residual dimensions' own target entropy, when they have an α of
    /// their own (`residual_entropy_dims` > 0).
    pub fn residual_target_entropy(&self) -> Option<f64> {
        (self.residual_entropy_dims > 0).then(|| {
            self.residual_target_entropy
                .unwrap_or(-(self.residual_entropy_dims as f64))
        })
    }

    /// The residual dimensions' initial α, when they have one of their own.
    pub fn residual_ent_coef_init(&self) -> Option<f64> {
        (self.residual_entropy_dims > 0)
            .then(|| self.residual_ent_coef_init.unwrap_or(self.ent_coef_init))
    }

    /// Checks the settings; the message says which one is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: usize| {
            if v == 0 {
                Err(format!("{name} must be at least 1"))
            } else {
                Ok(())
            }
        };
        pos("action_dim", self.action_dim)?;
        pos("buffer_size", self.buffer_size)?;
        pos("batch_size", self.batch_size)?;
        pos("train_freq", self.train_freq)?;
        pos("target_update_interval", self.target_update_interval)?;
        match self.policy {
            PolicyKind::Attention { objects } => pos("policy.objects", objects)?,
            PolicyKind::Mlp { obs_dim } => pos("policy.obs_dim", obs_dim)?,
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(format!(
                "learning_rate must be positive, got {}",
                self.learning_rate
            ));
        }
        if let Some(lr) = self.actor_learning_rate
            && !(lr > 0.0 && lr.is_finite())
        {
            return Err(format!(
                "actor_learning_rate must be positive, got {lr}; leave it out to use learning_rate"
            ));
        }
        if !(0.0..=1.0).contains(&self.tau) {
            return Err(format!("tau must be in [0, 1], got {}", self.tau));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(format!("gamma must be in [0, 1], got {}", self.gamma));
        }
        if self.ent_coef_init.is_nan() || self.ent_coef_init <= 0.0 {
            return Err(format!(
                "ent_coef_init must be positive, got {}",
                self.ent_coef_init
            ));
        }
        if self.residual_entropy_dims >= self.action_dim {
            return Err(format!(
                "residual_entropy_dims must be below action_dim ({}), got {}: \
                 the leading dimensions keep the main α",
                self.action_dim, self.residual_entropy_dims
            ));
        }
        if self.residual_entropy_dims == 0 {
            for (key, set) in [
                (
                    "residual_target_entropy",
                    self.residual_target_entropy.is_some(),
                ),
                (
                    "residual_ent_coef_init",
                    self.residual_ent_coef_init.is_some(),
                ),
            ] {
                if set {
                    return Err(format!(
                        "{key} is set but residual_entropy_dims is 0: set \
                         residual_entropy_dims (2 for ExploRLLM's residual) or remove {key}"
                    ));
                }
            }
        }
        if let Some(v) = self.residual_ent_coef_init
            && !(v > 0.0 && v.is_finite())
        {
            return Err(format!("residual_ent_coef_init must be positive, got {v}"));
        }
        if self.rotation_augment
            && (!matches!(self.policy, PolicyKind::Attention { .. }) || self.action_dim < 2)
        {
            return Err(
                "rotation_augment turns crops and the residual (the action's last two \
                 dimensions): it needs the attention policy; remove it for an MLP policy"
                    .into(),
            );
        }
        if !(self.pick_hold_coef.is_finite() && self.pick_hold_coef >= 0.0) {
            return Err(format!(
                "pick_hold_coef must be 0 (off) or positive, got {}",
                self.pick_hold_coef
            ));
        }
        if !(self.grasp_critic_coef.is_finite() && self.grasp_critic_coef >= 0.0) {
            return Err(format!(
                "grasp_critic_coef must be 0 (off) or positive, got {}",
                self.grasp_critic_coef
            ));
        }
        if self.pick_hold_coef > 0.0 && self.grasp_critic_coef > 0.0 {
            return Err(format!(
                "pick_hold_coef = {} and grasp_critic_coef = {} ask for the hold head on \
                 Q's layers and for the grasp critic, its version on a network of its own: \
                 choose one and set the other to 0",
                self.pick_hold_coef, self.grasp_critic_coef
            ));
        }
        if self.grasp_critic_residual
            && (self.grasp_critic_coef == 0.0 || self.pick_hold_label != HoldLabel::Instructed)
        {
            return Err(format!(
                "grasp_critic_residual fits the grasp critic to the picks of the instructed \
                 object and needs it on with that label: set grasp_critic_coef above 0 (got {}) \
                 and pick_hold_label = \"instructed\" (got \"{}\"), or drop \
                 grasp_critic_residual",
                self.grasp_critic_coef,
                if self.pick_hold_label.is_any() {
                    "any"
                } else {
                    "instructed"
                }
            ));
        }
        if self.pick_hold_coef == 0.0
            && self.grasp_critic_coef == 0.0
            && !self.pick_hold_label.is_any()
        {
            return Err(
                "pick_hold_label chooses the label of the hold head or the grasp critic, and \
                 there is neither with pick_hold_coef = 0 and grasp_critic_coef = 0: set one \
                 of them above 0 or drop pick_hold_label"
                    .into(),
            );
        }
        if self.grasp_critic_coef > 0.0 && !matches!(self.policy, PolicyKind::Attention { .. }) {
            return Err(
                "grasp_critic_coef reads the gripper's in-hand flags of the attention \
                 observation: it needs the attention policy; set it to 0 for an MLP policy"
                    .into(),
            );
        }
        if self.pick_hold_coef > 0.0 && !matches!(self.policy, PolicyKind::Attention { .. }) {
            return Err(
                "pick_hold_coef reads the gripper's in-hand flags of the attention \
                 observation: it needs the attention policy; set it to 0 for an MLP policy"
                    .into(),
            );
        }
        if !(self.residual_argmax_coef.is_finite() && self.residual_argmax_coef >= 0.0) {
            return Err(format!(
                "residual_argmax_coef must be 0 (off) or positive, got {}",
                self.residual_argmax_coef
            ));
        }
        if !self.residual_argmax_picks.is_instructed() && self.residual_argmax_coef == 0.0 {
            return Err(
                "residual_argmax_picks chooses the rows the search acts on, and there is no \
                 search with residual_argmax_coef = 0: set residual_argmax_coef above 0 or \
                 drop residual_argmax_picks"
                    .into(),
            );
        }
        if self.residual_argmax_output_only && self.residual_argmax_coef == 0.0 {
            return Err(
                "residual_argmax_output_only chooses where the search's gradient goes, and \
                 there is no search with residual_argmax_coef = 0: set residual_argmax_coef \
                 above 0 or drop residual_argmax_output_only"
                    .into(),
            );
        }
        if !(self.residual_argmax_after_success.is_finite()
            && (0.0..=1.0).contains(&self.residual_argmax_after_success))
        {
            return Err(format!(
                "residual_argmax_after_success is a share of successful episodes and must be \
                 0 (the search from the start) to 1, got {}",
                self.residual_argmax_after_success
            ));
        }
        if self.residual_argmax_after_success > 0.0 && self.residual_argmax_coef == 0.0 {
            return Err(
                "residual_argmax_after_success says when the search starts, and there is no \
                 search with residual_argmax_coef = 0: set residual_argmax_coef above 0 or \
                 drop residual_argmax_after_success"
                    .into(),
            );
        }
        if self.residual_argmax_success_episodes == 0 {
            return Err(
                "residual_argmax_success_episodes is the episodes the success is measured over \
                 and must be at least 1 (default 100)"
                    .into(),
            );
        }
        if self.residual_argmax_coef > 0.0 {
            if !matches!(self.policy, PolicyKind::Attention { .. }) || self.action_dim < 3 {
                return Err(
                    "residual_argmax_coef searches the residual of the attention policy's \
                     picks: it needs the attention policy; set it to 0 for an MLP policy"
                        .into(),
                );
            }
            if !(2..=64).contains(&self.residual_argmax_grid) {
                return Err(format!(
                    "residual_argmax_grid is the points per side of the searched grid and must \
                     be 2 to 64, got {}",
                    self.residual_argmax_grid
                ));
            }
            if !(self.residual_argmax_proximal.is_finite() && self.residual_argmax_proximal >= 0.0)
            {
                return Err(format!(
                    "residual_argmax_proximal must be 0 (the plain search) or positive, got {}",
                    self.residual_argmax_proximal
                ));
            }
            if self.residual_argmax_rows == 0 {
                return Err(
                    "residual_argmax_rows must be at least 1 (the minibatch rows searched per \
                     update); set residual_argmax_coef = 0 to turn the search off"
                        .into(),
                );
            }
        }
        if self.crop_keypoints && !matches!(self.policy, PolicyKind::Attention { .. }) {
            return Err(
                "crop_keypoints reads the attention observation's crops: it needs the \
                 attention policy; remove it for an MLP policy"
                    .into(),
            );
        }
        if self.miss_memory && !matches!(self.policy, PolicyKind::Attention { .. }) {
            return Err(
                "miss_memory adds per-object values to the attention observation: it needs \
                 the attention policy; remove it for an MLP policy"
                    .into(),
            );
        }
        Ok(())
    }

    /// Per-object values besides the crop of this learner's attention
    /// observation ([`crate::network::extras`]).
    pub fn extras(&self) -> usize {
        crate::network::extras(self.miss_memory)
    }
}

/// Serde's test for leaving a zero weight out of the manifest.
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// [`SacConfig::residual_argmax_grid`]'s default.
const DEFAULT_ARGMAX_GRID: usize = 15;
/// [`SacConfig::residual_argmax_rows`]'s default.
const DEFAULT_ARGMAX_ROWS: usize = 32;

fn is_default_argmax_grid(v: &usize) -> bool {
    *v == DEFAULT_ARGMAX_GRID
}

fn is_default_argmax_rows(v: &usize) -> bool {
    *v == DEFAULT_ARGMAX_ROWS
}

/// [`SacConfig::residual_argmax_success_episodes`]'s default.
const DEFAULT_ARGMAX_SUCCESS_EPISODES: usize = 100;

fn is_default_argmax_success_episodes(v: &usize) -> bool {
    *v == DEFAULT_ARGMAX_SUCCESS_EPISODES
}

/// [`SacConfig::residual_argmax_proximal`]'s default.
const DEFAULT_ARGMAX_PROXIMAL: f64 = 1.0;

fn is_default_argmax_proximal(v: &f64) -> bool {
    *v == DEFAULT_ARGMAX_PROXIMAL
}
