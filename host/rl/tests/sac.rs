//! SAC behaviour: squashing and its log-probability, the target update,
//! the direction of entropy tuning, checkpoints and exact resume, replay
//! buffer memory, and that it learns a small task.

use anyhow::Result;
use candle_core::{Device, Tensor};
use explorllm_api::{ACTION_DIM, Algorithm, Transition};
use explorllm_rl::bench::random_observation;
use explorllm_rl::buffer::{ObsLayout, ObsRecord, ReplayBuffer};
use explorllm_rl::obs::{attention_layout, record_from_agent};
use explorllm_rl::sac::squash;
use explorllm_rl::tasks::{self, PointReach, VecEnv};
use explorllm_rl::{ArgmaxPicks, HoldLabel, PolicyKind, Sac, SacConfig, checkpoint};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn squashing_and_log_prob_match_change_of_variables() -> Result<()> {
    let dev = &Device::Cpu;
    let mu = [0.3f32, -1.2, 2.5];
    let log_std = [-0.5f32, 0.2, -1.0];
    let eps = [0.7f32, -0.4, 1.3];
    let s = squash(
        &Tensor::new(&[mu], dev)?,
        &Tensor::new(&[log_std], dev)?,
        &Tensor::new(&[eps], dev)?,
    )?;
    let a = s.action.flatten_all()?.to_vec1::<f32>()?;
    let lp = s.log_prob.flatten_all()?.to_vec1::<f32>()?[0];
    let mut want = 0.0f64;
    for i in 0..3 {
        let sd = f64::from(log_std[i]).exp();
        let u = f64::from(mu[i]) + sd * f64::from(eps[i]);
        assert!(
            (f64::from(a[i]) - u.tanh()).abs() < 1e-6,
            "action {i} is not tanh(mu + sigma eps)"
        );
        // Density of u under N(mu, sd), divided by |da/du| = 1 - tanh(u)^2.
        let log_n = -0.5 * ((u - f64::from(mu[i])) / sd).powi(2)
            - sd.ln()
            - 0.5 * (2.0 * std::f64::consts::PI).ln();
        want += log_n - (1.0 - u.tanh().powi(2) + 1e-6).ln();
    }
    assert!(
        (f64::from(lp) - want).abs() < 1e-4,
        "log prob {lp}, change of variables gives {want}"
    );
    // Squashed actions stay inside the box even for huge pre-activations.
    let s = squash(
        &Tensor::new(&[[50.0f32]], dev)?,
        &Tensor::new(&[[2.0f32]], dev)?,
        &Tensor::new(&[[3.0f32]], dev)?,
    )?;
    let a = s.action.flatten_all()?.to_vec1::<f32>()?[0];
    assert!(a <= 1.0 && s.log_prob.flatten_all()?.to_vec1::<f32>()?[0].is_finite());
    Ok(())
}

fn vector_sac(cfg: SacConfig, seed: u64, transitions: usize) -> Result<Sac> {
    let mut sac = Sac::new(cfg, seed)?;
    let mut env = PointReach::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut o = env.reset(&mut rng);
    for _ in 0..transitions {
        let a: Vec<f32> = (0..2).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (n, r, term, trunc) = env.step(&a);
        sac.observe_vector(&o, &a, r, &n, term)?;
        o = if term || trunc {
            env.reset(&mut rng)
        } else {
            n
        };
    }
    Ok(sac)
}

#[test]
fn actor_learning_rate_scales_the_actors_steps_alone() -> Result<()> {
    let base = tasks::point_reach_config();
    let lr = base.learning_rate;
    let fast = SacConfig {
        actor_learning_rate: Some(10.0 * lr),
        ..base.clone()
    };
    assert!(
        SacConfig {
            actor_learning_rate: Some(0.0),
            ..base.clone()
        }
        .validate()
        .unwrap_err()
        .contains("actor_learning_rate")
    );
    let (mut a, mut b) = (vector_sac(base, 4, 100)?, vector_sac(fast, 4, 100)?);
    let before = values(a.actor_parameters())?;
    assert_eq!(
        before,
        values(b.actor_parameters())?,
        "same seed, same start"
    );
    a.train(1)?;
    b.train(1)?;
    // Adam's first step moves each parameter by at most its rate.
    let step = |s: &Sac| -> Result<f64> {
        let after = values(s.actor_parameters())?;
        Ok(after
            .iter()
            .zip(&before)
            .flat_map(|((_, x), (_, y))| x.iter().zip(y))
            .map(|(x, y)| f64::from((x - y).abs()))
            .fold(0.0, f64::max))
    };
    let (da, db) = (step(&a)?, step(&b)?);
    assert!(da > 0.5 * lr && da <= 1.001 * lr, "{da} with rate {lr}");
    assert!(
        db > 5.0 * lr && db <= 10.01 * lr,
        "{db} with rate {}",
        10.0 * lr
    );
    // The critic's step came first and did not see the actor's rate.
    assert_eq!(
        values(a.critic_parameters())?,
        values(b.critic_parameters())?
    );
    Ok(())
}

#[test]
fn polyak_update_moves_the_target_by_tau() -> Result<()> {
    let cfg = tasks::point_reach_config();
    let tau = cfg.tau as f32;
    let mut sac = vector_sac(cfg, 3, 100)?;
    // Before any update the target is an exact copy of the critic.
    for ((_, c), (_, t)) in sac
        .critic_parameters()
        .entries()
        .iter()
        .zip(sac.target_parameters().entries())
    {
        assert_eq!(
            c.as_tensor().flatten_all()?.to_vec1::<f32>()?,
            t.as_tensor().flatten_all()?.to_vec1::<f32>()?
        );
    }
    sac.train(1)?;
    let before: Vec<Vec<f32>> = sac
        .target_parameters()
        .entries()
        .iter()
        .map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
        .collect();
    let critic: Vec<Vec<f32>> = sac
        .critic_parameters()
        .entries()
        .iter()
        .map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
        .collect();
    sac.polyak_update()?;
    for (i, (_, t)) in sac.target_parameters().entries().iter().enumerate() {
        let after = t.as_tensor().flatten_all()?.to_vec1::<f32>()?;
        for j in 0..after.len() {
            let want = before[i][j] * (1.0 - tau) + critic[i][j] * tau;
            assert!((after[j] - want).abs() <= 1e-7 * want.abs().max(1.0));
        }
    }
    // And the critic did move away from the target during the update.
    let moved = critic.iter().zip(&before).any(|(c, b)| c != b);
    assert!(moved, "a training step changed nothing in the critic");
    Ok(())
}

#[test]
fn entropy_coefficient_moves_towards_the_target_entropy() -> Result<()> {
    // Unreachably high target entropy: alpha must grow. Unreachably low: shrink.
    for (target, grows) in [(50.0, true), (-50.0, false)] {
        let cfg = SacConfig {
            target_entropy: Some(target),
            ..tasks::point_reach_config()
        };
        let mut sac = vector_sac(cfg, 4, 300)?;
        let a0 = sac.ent_coef();
        sac.train(20)?;
        let a1 = sac.ent_coef();
        assert_eq!(
            a1 > a0,
            grows,
            "target entropy {target}: alpha went from {a0} to {a1}"
        );
    }
    Ok(())
}

#[test]
fn the_residual_alpha_follows_its_own_target() -> Result<()> {
    // The last action dimension gets an α of its own: with an unreachably
    // high target for it and an unreachably low one for the rest, the two
    // coefficients move apart, and the other way round.
    for (lead, residual, residual_grows) in [(-50.0, 50.0, true), (50.0, -50.0, false)] {
        let cfg = SacConfig {
            target_entropy: Some(lead),
            residual_entropy_dims: 1,
            residual_target_entropy: Some(residual),
            ..tasks::point_reach_config()
        };
        let mut sac = vector_sac(cfg, 4, 300)?;
        let (a0, r0) = (sac.ent_coef(), sac.residual_ent_coef().unwrap());
        let m = sac.train(20)?;
        let (a1, r1) = (sac.ent_coef(), sac.residual_ent_coef().unwrap());
        assert_eq!(
            r1 > r0,
            residual_grows,
            "residual alpha went from {r0} to {r1}"
        );
        assert_eq!(
            a1 > a0,
            !residual_grows,
            "main alpha went from {a0} to {a1}"
        );
        for name in [
            "ent_coef_residual",
            "ent_coef_residual_loss",
            "log_prob_residual",
        ] {
            assert!(m.iter().any(|x| x.name == name), "no {name} metric");
        }
    }
    // Without the option there is one α and no residual metric.
    let mut sac = vector_sac(tasks::point_reach_config(), 4, 300)?;
    assert_eq!(sac.residual_ent_coef(), None);
    let m = sac.train(2)?;
    assert!(!m.iter().any(|x| x.name.contains("residual")));
    Ok(())
}

#[test]
fn equal_fixed_coefficients_make_the_split_the_plain_update() -> Result<()> {
    // α₁ log π₁ + α₂ log π₂ with α₁ = α₂ is α log π: two learners, one with
    // the residual apart and both coefficients fixed at the same value, take
    // the same steps up to rounding. This checks the plumbing of the split
    // through the Bellman target, the actor loss and its backward.
    let base = SacConfig {
        learn_ent_coef: false,
        ent_coef_init: 0.3,
        ..tasks::point_reach_config()
    };
    let split = SacConfig {
        residual_entropy_dims: 1,
        ..base.clone()
    };
    let mut a = vector_sac(base, 8, 300)?;
    let mut b = vector_sac(split, 8, 300)?;
    assert_eq!(b.residual_ent_coef(), Some(0.3));
    for _ in 0..5 {
        let (ma, mb) = (a.train(1)?, b.train(1)?);
        for name in ["critic_loss", "actor_loss", "log_prob"] {
            let get =
                |m: &[explorllm_api::Metric]| m.iter().find(|x| x.name == name).unwrap().value;
            let (x, y) = (get(&ma), get(&mb));
            assert!(
                (x - y).abs() <= 1e-4 * x.abs().max(1.0),
                "{name}: {x} vs {y}"
            );
        }
    }
    let o = [0.1f32, -0.2, 0.3, 0.05];
    let (da, db) = (a.act_vector(&o, true)?, b.act_vector(&o, true)?);
    for (x, y) in da.iter().zip(&db) {
        assert!((x - y).abs() < 1e-4, "modes differ: {da:?} vs {db:?}");
    }
    Ok(())
}

#[test]
fn residual_entropy_settings_are_checked() {
    let bad = [
        (
            SacConfig {
                residual_entropy_dims: ACTION_DIM,
                ..SacConfig::default()
            },
            "residual_entropy_dims must be below action_dim",
        ),
        (
            SacConfig {
                residual_target_entropy: Some(-1.0),
                ..SacConfig::default()
            },
            "residual_target_entropy is set but residual_entropy_dims is 0",
        ),
        (
            SacConfig {
                residual_entropy_dims: 2,
                residual_ent_coef_init: Some(0.0),
                ..SacConfig::default()
            },
            "residual_ent_coef_init must be positive",
        ),
    ];
    for (cfg, want) in bad {
        let e = Sac::new(cfg, 0).err().expect("accepted").to_string();
        assert!(e.contains(want), "{e}");
    }
    // The defaults of the split: SB3's rule per group.
    let cfg = SacConfig {
        residual_entropy_dims: 2,
        ..SacConfig::default()
    };
    assert_eq!(cfg.target_entropy(), -7.0);
    assert_eq!(cfg.residual_target_entropy(), Some(-2.0));
    assert_eq!(cfg.residual_ent_coef_init(), Some(1.0));
    assert_eq!(SacConfig::default().target_entropy(), -9.0);
    assert_eq!(SacConfig::default().residual_target_entropy(), None);
}

fn attention_cfg() -> SacConfig {
    SacConfig {
        policy: PolicyKind::Attention { objects: 6 },
        batch_size: 8,
        buffer_size: 64,
        learning_starts: 0,
        ..SacConfig::default()
    }
}

/// `o` with a miss memory over its 6 slots: object `i % 6` missed at a
/// residual that depends on `i` (a function of `i` alone, so that the
/// random stream of the observations is the same with and without it).
fn with_memory(
    mut o: explorllm_api::AgentObservation,
    i: usize,
) -> explorllm_api::AgentObservation {
    o.missed = vec![0.0; 18];
    let slot = i % 6;
    let x = (i % 7) as f32 / 3.5 - 1.0;
    o.missed[3 * slot..3 * slot + 3].copy_from_slice(&[1.0, x, -0.5 * x]);
    o
}

fn fill_attention(sac: &mut Sac, n: usize, seed: u64) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let memory = sac.config().miss_memory;
    let mut o = random_observation(&mut rng, 6);
    if memory {
        o = with_memory(o, n);
    }
    for i in 0..n {
        let mut next = random_observation(&mut rng, 6);
        if memory {
            next = with_memory(next, i);
        }
        sac.observe(&Transition {
            observation: o.clone(),
            action: (0..ACTION_DIM)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect(),
            reward: rng.random_range(-0.3..1.0),
            next_observation: next.clone(),
            terminated: i % 5 == 4,
            truncated: false,
        })?;
        o = if i % 5 == 4 {
            let fresh = random_observation(&mut rng, 6);
            if memory {
                with_memory(fresh, i + 1)
            } else {
                fresh
            }
        } else {
            next
        };
    }
    Ok(())
}

/// Metrics (as bits), a deterministic and a stochastic action.
type RunTail = (Vec<(String, u64)>, Vec<f32>, Vec<f32>);

fn metric_bits(m: &[explorllm_api::Metric]) -> Vec<(String, u64)> {
    m.iter()
        .map(|m| (m.name.clone(), m.value.to_bits()))
        .collect()
}

#[test]
fn resume_from_checkpoint_equals_an_uninterrupted_run() -> Result<()> {
    resume_equals_uninterrupted(attention_cfg())?;
    // With the residual's own α, whose coefficient and Adam state must
    // travel with the checkpoint too.
    resume_equals_uninterrupted(SacConfig {
        residual_entropy_dims: 2,
        residual_target_entropy: Some(-1.0),
        residual_ent_coef_init: Some(0.2),
        ..attention_cfg()
    })?;
    // Without the final pool of the convolution stack.
    resume_equals_uninterrupted(SacConfig {
        final_pool: false,
        ..attention_cfg()
    })?;
    // The actor on the critic's encoder.
    resume_equals_uninterrupted(SacConfig {
        shared_encoder: true,
        ..attention_cfg()
    })?;
    // Turned minibatches: the turns come from the checkpointed sampling stream.
    resume_equals_uninterrupted(SacConfig {
        rotation_augment: true,
        ..attention_cfg()
    })?;
    // The hold head: its logits are part of the critic's parameters.
    resume_equals_uninterrupted(SacConfig {
        pick_hold_coef: 1.0,
        ..attention_cfg()
    })?;
    // The crops' keypoints: a parameter vector of their own per encoder.
    resume_equals_uninterrupted(SacConfig {
        crop_keypoints: true,
        ..attention_cfg()
    })?;
    // The grasp critic: parameters, optimiser and statistics of its own.
    resume_equals_uninterrupted(SacConfig {
        grasp_critic_coef: 1.0,
        pick_hold_label: HoldLabel::Instructed,
        ..attention_cfg()
    })?;
    // The miss memory, with the turns and the hold head that read its rows.
    resume_equals_uninterrupted(SacConfig {
        miss_memory: true,
        rotation_augment: true,
        pick_hold_coef: 0.1,
        ..attention_cfg()
    })
}

/// `miss_memory`: tokens of 21 values (the attention's and fc2/fc3's sizes
/// grow with them), the memory reaches the actor, the learner updates from
/// observations that carry it (also with turned minibatches and the hold
/// head), and an observation whose memory does not match the learner is
/// refused with the option to set. Off, it stays out of the manifest.
#[test]
fn miss_memory_widens_the_tokens_acts_learns_and_refuses_mismatches() -> Result<()> {
    let cfg = SacConfig {
        miss_memory: true,
        ..attention_cfg()
    };
    let mut sac = Sac::new(cfg.clone(), 3)?;
    let mut plain = Sac::new(attention_cfg(), 3)?;
    // Per encoder (one in the actor, one the twin Q heads share): q, k, v
    // (no bias) and o (bias) of t × t; fc2 of 6t × 6t with bias; fc3 of
    // 6t → 32 with bias. t = 18 plain, 21 with the memory.
    let enc = |t: usize| 4 * t * t + t + 36 * t * t + 6 * t + 6 * t * 32;
    let grown = enc(21) - enc(18);
    let (a0, c0) = plain.num_parameters();
    let (a1, c1) = sac.num_parameters();
    assert_eq!((a1 - a0, c1 - c0), (grown, grown));

    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let bare = random_observation(&mut rng, 6);
    let obs = with_memory(bare.clone(), 2);
    let mode = sac.act(&obs, true)?;
    assert_eq!(mode.len(), ACTION_DIM);
    assert!(
        mode.iter().all(|v| v.is_finite() && v.abs() <= 1.0),
        "{mode:?}"
    );
    let mut other = obs.clone();
    other.missed[7] = -other.missed[7] + 0.5;
    assert_ne!(
        sac.act(&other, true)?,
        mode,
        "the memory does not reach the actor"
    );

    for c in [
        cfg.clone(),
        SacConfig {
            rotation_augment: true,
            pick_hold_coef: 0.1,
            ..cfg.clone()
        },
    ] {
        let mut s = Sac::new(c, 4)?;
        fill_attention(&mut s, 20, 1)?;
        let m = s.train(2)?;
        assert!(
            !m.is_empty() && m.iter().all(|m| m.value.is_finite()),
            "{m:?}"
        );
        assert_eq!(s.updates(), 2);
    }

    let e = sac.act(&bare, true).unwrap_err().to_string();
    assert!(
        e.contains("[perception.settings] miss_memory = true"),
        "{e}"
    );
    let e = plain.act(&obs, true).unwrap_err().to_string();
    assert!(
        e.contains("miss_memory = true") && e.contains("[algorithm.settings]"),
        "{e}"
    );
    let mut short = obs.clone();
    short.missed.pop();
    let e = sac.act(&short, true).unwrap_err().to_string();
    assert!(e.contains("missed has 17 values, expected 18"), "{e}");

    let mlp = SacConfig {
        policy: PolicyKind::Mlp { obs_dim: 4 },
        action_dim: 2,
        miss_memory: true,
        ..SacConfig::default()
    };
    let e = mlp.validate().unwrap_err();
    assert!(e.contains("miss_memory") && e.contains("attention"), "{e}");
    let toml = toml::to_string(&SacConfig::default())?;
    assert!(!toml.contains("miss_memory"), "{toml}");
    assert!(toml::to_string(&cfg)?.contains("miss_memory = true"));
    Ok(())
}

/// `rotation_augment` changes what an update sees (same seed, same data,
/// other losses), is refused for the MLP policy, and is left out of the
/// manifest when false.
#[test]
fn rotation_augment_turns_the_minibatch_and_needs_crops() -> Result<()> {
    let run = |cfg: SacConfig| -> Result<Vec<(String, u64)>> {
        let mut sac = Sac::new(cfg, 4)?;
        fill_attention(&mut sac, 20, 1)?;
        Ok(metric_bits(&sac.train(2)?))
    };
    let plain = run(attention_cfg())?;
    assert_eq!(run(attention_cfg())?, plain);
    let turned = SacConfig {
        rotation_augment: true,
        ..attention_cfg()
    };
    let t = run(turned.clone())?;
    assert_eq!(run(turned)?, t, "augmented updates are not deterministic");
    assert_ne!(t, plain, "the augmentation changed nothing");
    let mlp = SacConfig {
        policy: PolicyKind::Mlp { obs_dim: 4 },
        action_dim: 2,
        rotation_augment: true,
        ..SacConfig::default()
    };
    let e = mlp.validate().unwrap_err();
    assert!(
        e.contains("rotation_augment") && e.contains("attention"),
        "{e}"
    );
    let toml = toml::to_string(&SacConfig::default())?;
    assert!(!toml.contains("rotation_augment"), "{toml}");
    Ok(())
}

/// `n` transitions from empty-handed observations with uniform random
/// actions; `outcome` may change the action and says which slot it leaves
/// in the gripper (if any) and its reward.
fn fill_outcomes(
    sac: &mut Sac,
    n: usize,
    seed: u64,
    outcome: impl Fn(&mut [f32]) -> (Option<usize>, f32),
) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..n {
        let mut o = random_observation(&mut rng, 6);
        o.in_hand = vec![0.0; 6];
        let mut action: Vec<f32> = (0..ACTION_DIM)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let (held, reward) = outcome(&mut action);
        let mut next = o.clone();
        if let Some(slot) = held {
            next.in_hand[slot] = 1.0;
        }
        sac.observe(&Transition {
            observation: o,
            action,
            reward,
            next_observation: next,
            terminated: false,
            truncated: false,
        })?;
    }
    Ok(())
}

/// Picks from empty-handed observations that hold exactly when the
/// residual's x is positive: the hold label is a function of the action.
fn fill_picks(sac: &mut Sac, n: usize, seed: u64) -> Result<()> {
    fill_outcomes(sac, n, seed, |action| {
        let held = action[ACTION_DIM - 2] > 0.0;
        (held.then_some(0), if held { 0.0 } else { -0.1 })
    })
}

fn metric(m: &[explorllm_api::Metric], name: &str) -> Option<f64> {
    m.iter().find(|m| m.name == name).map(|m| m.value)
}

/// `pick_hold_coef` fits the hold logit to the next observation's in-hand
/// flags (here a function of the residual, learned far above chance), its
/// gradient reaches the shared layers (Q's loss changes), it is reported
/// only when on, refused for the MLP policy and left out of the manifest
/// when 0.
#[test]
fn pick_hold_head_learns_which_actions_hold() -> Result<()> {
    let cfg = SacConfig {
        batch_size: 32,
        buffer_size: 512,
        pick_hold_coef: 1.0,
        ..attention_cfg()
    };
    let mut sac = Sac::new(cfg.clone(), 3)?;
    fill_picks(&mut sac, 512, 5)?;
    let first = sac.train(1)?;
    let acc0 = metric(&first, "hold_accuracy").expect("hold_accuracy is reported");
    let rate = metric(&first, "hold_rate").expect("hold_rate is reported");
    assert!((0.2..0.8).contains(&rate), "label rate {rate}");
    let mut last = Vec::new();
    for _ in 0..60 {
        let m = sac.train(10)?;
        last.push(metric(&m, "hold_accuracy").expect("hold_accuracy"));
    }
    let tail: f64 = last[last.len() - 5..].iter().sum::<f64>() / 5.0;
    assert!(
        tail > 0.9,
        "the hold head did not learn a threshold on the residual: accuracy {acc0} -> {tail}"
    );

    // A negligible weight builds the same network (the head is there, the
    // first losses agree) and, because the hold gradient joins Q's hidden
    // layers, Q's loss parts from the full weight's after an update.
    // Without the head (0) no hold metrics are reported.
    let loss_with = |coef: f64| -> Result<Vec<f64>> {
        let mut sac = Sac::new(
            SacConfig {
                pick_hold_coef: coef,
                ..cfg.clone()
            },
            3,
        )?;
        fill_picks(&mut sac, 512, 5)?;
        let mut v = Vec::new();
        for _ in 0..3 {
            let m = sac.train(1)?;
            assert_eq!(metric(&m, "hold_loss").is_some(), coef > 0.0);
            v.push(metric(&m, "critic_loss").expect("critic_loss"));
        }
        Ok(v)
    };
    loss_with(0.0)?;
    let (faint, on) = (loss_with(1e-12)?, loss_with(1.0)?);
    assert_eq!(faint[0], on[0], "the same seed built other networks");
    assert_ne!(faint[2], on[2], "the hold loss did not reach the critic");

    let mlp = SacConfig {
        policy: PolicyKind::Mlp { obs_dim: 4 },
        action_dim: 2,
        pick_hold_coef: 1.0,
        ..SacConfig::default()
    };
    let e = mlp.validate().unwrap_err();
    assert!(
        e.contains("pick_hold_coef") && e.contains("attention"),
        "{e}"
    );
    let bad = SacConfig {
        pick_hold_coef: -1.0,
        ..attention_cfg()
    };
    assert!(bad.validate().unwrap_err().contains("pick_hold_coef"));
    let label_alone = SacConfig {
        pick_hold_label: HoldLabel::Instructed,
        ..attention_cfg()
    };
    let e = label_alone.validate().unwrap_err();
    assert!(
        e.contains("pick_hold_label") && e.contains("pick_hold_coef"),
        "{e}"
    );
    let toml = toml::to_string(&SacConfig::default())?;
    assert!(
        !toml.contains("pick_hold_coef") && !toml.contains("pick_hold_label"),
        "{toml}"
    );
    let instructed = SacConfig {
        pick_hold_coef: 0.1,
        pick_hold_label: HoldLabel::Instructed,
        ..attention_cfg()
    };
    instructed.validate().map_err(anyhow::Error::msg)?;
    let back: SacConfig = toml::from_str(&toml::to_string(&instructed)?)?;
    assert_eq!(back, instructed);
    assert!(toml::to_string(&instructed)?.contains("pick_hold_label = \"instructed\""));
    Ok(())
}

/// `grasp_critic_coef` fits a network of its own to the picks' hold labels
/// (here a function of the residual, learned far above chance) and leaves
/// Q alone: an update from the same start leaves Q's parameters as they
/// are without the grasp critic, and the actor's not. The
/// probe reads it as a probability; it is refused beside the hold head and
/// for the MLP policy, and stays out of the manifest when 0.
#[test]
fn grasp_critic_learns_which_actions_hold_and_leaves_q_alone() -> Result<()> {
    let cfg = SacConfig {
        batch_size: 32,
        buffer_size: 512,
        grasp_critic_coef: 1.0,
        ..attention_cfg()
    };
    let mut sac = Sac::new(cfg.clone(), 3)?;
    fill_picks(&mut sac, 512, 5)?;
    let first = sac.train(1)?;
    let acc0 = metric(&first, "grasp_accuracy").expect("grasp_accuracy is reported");
    let rate = metric(&first, "grasp_rate").expect("grasp_rate is reported");
    assert!((0.2..0.8).contains(&rate), "label rate {rate}");
    assert!(
        metric(&first, "grasp_actor").is_some(),
        "grasp_actor is reported"
    );
    let mut last = Vec::new();
    for _ in 0..60 {
        let m = sac.train(10)?;
        last.push(metric(&m, "grasp_accuracy").expect("grasp_accuracy"));
    }
    let tail: f64 = last[last.len() - 5..].iter().sum::<f64>() / 5.0;
    assert!(
        tail > 0.9,
        "the grasp critic did not learn a threshold on the residual: accuracy {acc0} -> {tail}"
    );
    // It ranks the residual as the label does: holding (x > 0) above missing.
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut o = random_observation(&mut rng, 6);
    o.in_hand = vec![0.0; 6];
    let at = |x: f32| {
        let mut a = vec![0.0f32; ACTION_DIM];
        a[ACTION_DIM - 2] = x;
        a
    };
    let p = sac.probe(&o, &[at(-0.8), at(0.8)])?;
    assert_eq!(p.hold.len(), 2);
    assert!(
        p.hold.iter().all(|h| (0.0..=1.0).contains(h)),
        "{:?}",
        p.hold
    );
    assert!(p.hold[1] > p.hold[0] + 0.3, "{:?}", p.hold);

    // One update from the same start: the critic's step comes before the
    // actor's, so Q's parameters after it are the same with and without
    // the grasp critic (its gradient stays out of Q's layers), while the
    // actor's differ (its term reaches the actor).
    let one = |coef: f64| -> Result<_> {
        let mut sac = Sac::new(
            SacConfig {
                grasp_critic_coef: coef,
                ..cfg.clone()
            },
            3,
        )?;
        fill_picks(&mut sac, 512, 5)?;
        let m = sac.train(1)?;
        assert_eq!(metric(&m, "grasp_loss").is_some(), coef > 0.0);
        Ok((
            values(sac.critic_parameters())?,
            values(sac.actor_parameters())?,
        ))
    };
    let (none, on) = (one(0.0)?, one(1.0)?);
    assert!(none.0 == on.0, "the grasp critic changed Q's parameters");
    assert!(none.1 != on.1, "the grasp critic did not reach the actor");

    let e = SacConfig {
        pick_hold_coef: 0.1,
        ..cfg.clone()
    }
    .validate()
    .unwrap_err();
    assert!(
        e.contains("pick_hold_coef") && e.contains("grasp_critic_coef"),
        "{e}"
    );
    let mlp = SacConfig {
        policy: PolicyKind::Mlp { obs_dim: 4 },
        action_dim: 2,
        grasp_critic_coef: 1.0,
        ..SacConfig::default()
    };
    let e = mlp.validate().unwrap_err();
    assert!(
        e.contains("grasp_critic_coef") && e.contains("attention"),
        "{e}"
    );
    for bad in [-1.0, f64::NAN] {
        let e = SacConfig {
            grasp_critic_coef: bad,
            ..attention_cfg()
        }
        .validate()
        .unwrap_err();
        assert!(e.contains("grasp_critic_coef"), "{e}");
    }
    let instructed = SacConfig {
        pick_hold_label: HoldLabel::Instructed,
        ..cfg.clone()
    };
    instructed.validate().map_err(anyhow::Error::msg)?;
    let back: SacConfig = toml::from_str(&toml::to_string(&instructed)?)?;
    assert_eq!(back, instructed);
    assert!(!toml::to_string(&SacConfig::default())?.contains("grasp_critic_coef"));
    Ok(())
}

/// `residual_argmax_coef` regresses the actor's mean residual onto the
/// critic's best grid point for the instructed object's picks: with a
/// grasp critic that learns that a residual x above 0 holds, the mean's x
/// moves above 0 and well past where the critic's gradient alone takes it
/// in the same updates. The search reports its rows and distance only
/// when on; its settings are
/// checked and stay out of the manifest when off.
#[test]
fn residual_argmax_pulls_the_mean_onto_the_critics_best_residual() -> Result<()> {
    let cfg = SacConfig {
        batch_size: 64,
        buffer_size: 1024,
        grasp_critic_coef: 1.0,
        pick_hold_label: HoldLabel::Instructed,
        grasp_critic_residual: true,
        residual_argmax_grid: 5,
        ..attention_cfg()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let probes: Vec<_> = (0..8)
        .map(|_| {
            let mut o = random_observation(&mut rng, 6);
            o.in_hand = vec![0.0; 6];
            o
        })
        .collect();
    let run = |coef: f64| -> Result<(f64, Vec<f64>, bool)> {
        let mut sac = Sac::new(
            SacConfig {
                residual_argmax_coef: coef,
                ..cfg.clone()
            },
            3,
        )?;
        fill_letter_picks(&mut sac, 1024, 5)?;
        let mut distances = Vec::new();
        let mut reported = false;
        for _ in 0..20 {
            let m = sac.train(10)?;
            if let Some(d) = metric(&m, "argmax_distance_px") {
                reported = true;
                distances.push(d);
                let rows = metric(&m, "argmax_rows").expect("argmax_rows beside the distance");
                assert!((0.0..=0.5).contains(&rows), "searched rows {rows}");
            }
        }
        let mut x = 0.0;
        for o in &probes {
            let p = sac.probe(o, &[])?;
            x += f64::from(p.mu[ACTION_DIM - 2].tanh()) / probes.len() as f64;
        }
        Ok((x, distances, reported))
    };
    let (x_off, _, reported_off) = run(0.0)?;
    let (x_on, distances, reported_on) = run(2.0)?;
    assert!(!reported_off, "the search reported metrics while off");
    assert!(reported_on, "the search reported no metrics while on");
    assert!(
        x_on > 0.3 && x_on > x_off + 0.2,
        "mean residual x with the search {x_on}, without {x_off}"
    );
    // In pixels of the ±14 px range: within the square's diagonal.
    assert!(
        distances.iter().all(|d| (0.0..=14.0 * 2.9).contains(d)),
        "{distances:?}"
    );

    for (bad, key) in [
        (
            SacConfig {
                residual_argmax_coef: -1.0,
                ..cfg.clone()
            },
            "residual_argmax_coef",
        ),
        (
            SacConfig {
                residual_argmax_coef: 1.0,
                residual_argmax_grid: 1,
                ..cfg.clone()
            },
            "residual_argmax_grid",
        ),
        (
            SacConfig {
                residual_argmax_coef: 1.0,
                residual_argmax_rows: 0,
                ..cfg.clone()
            },
            "residual_argmax_rows",
        ),
        (
            SacConfig {
                residual_argmax_coef: 1.0,
                residual_argmax_proximal: -0.5,
                ..cfg.clone()
            },
            "residual_argmax_proximal",
        ),
        (
            SacConfig {
                policy: PolicyKind::Mlp { obs_dim: 4 },
                action_dim: 3,
                residual_argmax_coef: 1.0,
                ..SacConfig::default()
            },
            "attention",
        ),
    ] {
        let e = bad.validate().unwrap_err();
        assert!(e.contains(key), "{e}");
    }
    let on = SacConfig {
        residual_argmax_coef: 1.0,
        ..cfg.clone()
    };
    let back: SacConfig = toml::from_str(&toml::to_string(&on)?)?;
    assert_eq!(back, on);
    let plain = toml::to_string(&SacConfig::default())?;
    assert!(!plain.contains("residual_argmax"), "{plain}");
    Ok(())
}

/// `residual_argmax_output_only` stops the search's gradient at the
/// actor's μ layer: one update from the same start leaves the actor's
/// encoder and latent layers as they are without the search and changes
/// μ's layer, where the search's gradient taken all the way changes the
/// latent layers too. Over training it still moves the mean residual
/// toward the critic's best point; it is refused without the search and
/// stays out of the manifest when false.
#[test]
fn residual_argmax_output_only_trains_the_mu_layer_alone() -> Result<()> {
    let cfg = SacConfig {
        batch_size: 64,
        buffer_size: 1024,
        grasp_critic_coef: 1.0,
        pick_hold_label: HoldLabel::Instructed,
        grasp_critic_residual: true,
        residual_argmax_grid: 5,
        ..attention_cfg()
    };
    let with = |coef: f64, output_only: bool| SacConfig {
        residual_argmax_coef: coef,
        residual_argmax_output_only: output_only,
        ..cfg.clone()
    };
    let one = |c: SacConfig| -> Result<Vec<(String, Vec<f32>)>> {
        let mut sac = Sac::new(c, 3)?;
        fill_letter_picks(&mut sac, 1024, 5)?;
        sac.train(1)?;
        values(sac.actor_parameters())
    };
    let is_mu = |name: &str| name.starts_with("mu.") || name.contains(".mu.");
    let split = |v: &[(String, Vec<f32>)]| -> (Vec<Vec<f32>>, Vec<Vec<f32>>) {
        let mu = v.iter().filter(|(n, _)| is_mu(n)).map(|(_, x)| x.clone());
        let rest = v.iter().filter(|(n, _)| !is_mu(n)).map(|(_, x)| x.clone());
        (mu.collect(), rest.collect())
    };
    let (off_mu, off_rest) = split(&one(with(0.0, false))?);
    let (head_mu, head_rest) = split(&one(with(2.0, true))?);
    let (_, full_rest) = split(&one(with(2.0, false))?);
    assert_eq!(off_mu.len(), 2, "the μ layer's weight and bias");
    assert!(
        off_rest == head_rest,
        "the search's gradient reached the latent layers or the encoder"
    );
    assert!(
        off_mu != head_mu,
        "the search's gradient missed the μ layer"
    );
    assert!(
        off_rest != full_rest,
        "without output_only the search's gradient should reach the shared layers"
    );

    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let probes: Vec<_> = (0..8)
        .map(|_| {
            let mut o = random_observation(&mut rng, 6);
            o.in_hand = vec![0.0; 6];
            o
        })
        .collect();
    let mean_x = |c: SacConfig| -> Result<f64> {
        let mut sac = Sac::new(c, 3)?;
        fill_letter_picks(&mut sac, 1024, 5)?;
        // More updates than the full search needs (20 × 10): μ's layer
        // alone, at Adam's learning rate, moves the mean more slowly.
        for _ in 0..50 {
            sac.train(10)?;
        }
        let mut x = 0.0;
        for o in &probes {
            x += f64::from(sac.probe(o, &[])?.mu[ACTION_DIM - 2].tanh()) / probes.len() as f64;
        }
        Ok(x)
    };
    let (x_off, x_head) = (mean_x(with(0.0, false))?, mean_x(with(2.0, true))?);
    // Measured: 0.22 against 0.08.
    assert!(
        x_head > 0.15 && x_head > x_off + 0.08,
        "mean residual x with the search at μ's layer {x_head}, without {x_off}"
    );

    let e = with(0.0, true).validate().unwrap_err();
    assert!(
        e.contains("residual_argmax_output_only") && e.contains("residual_argmax_coef"),
        "{e}"
    );
    let on = with(1.0, true);
    let back: SacConfig = toml::from_str(&toml::to_string(&on)?)?;
    assert_eq!(back, on);
    assert!(toml::to_string(&with(1.0, true))?.contains("residual_argmax_output_only = true"));
    assert!(!toml::to_string(&with(1.0, false))?.contains("residual_argmax_output_only"));
    Ok(())
}

/// `residual_argmax_after_success` holds the search back until the share
/// of successful episodes over the window reaches the threshold: until then
/// the learner updates bitwise as without the search and reports the switch
/// off; once the window's episodes succeed often enough the search acts (the
/// update differs from the one without it) and stays on. The count survives
/// a checkpoint, so a resumed learner switches at the same episode, and the
/// settings are checked and stay out of the manifest when 0.
#[test]
fn residual_argmax_after_success_waits_for_the_task_to_be_learned() -> Result<()> {
    let cfg = SacConfig {
        batch_size: 64,
        buffer_size: 1024,
        grasp_critic_coef: 1.0,
        pick_hold_label: HoldLabel::Instructed,
        grasp_critic_residual: true,
        residual_argmax_grid: 5,
        ..attention_cfg()
    };
    let gated = SacConfig {
        residual_argmax_coef: 2.0,
        residual_argmax_after_success: 0.75,
        residual_argmax_success_episodes: 4,
        ..cfg.clone()
    };
    let on = |m: &[explorllm_api::Metric]| metric(m, "residual_argmax_on");
    let mut a = Sac::new(gated.clone(), 3)?;
    let mut off = Sac::new(cfg.clone(), 3)?;
    for s in [&mut a, &mut off] {
        fill_letter_picks(s, 512, 5)?;
        // Three episodes end, two of them successes: 2 of 3 counted, fewer
        // than the window.
        end_episodes(s, &[true, false, true], 6)?;
    }
    let ma = a.train(1)?;
    let moff = off.train(1)?;
    assert_eq!(on(&ma), Some(0.0), "the switch is reported while off");
    assert_eq!(on(&moff), None, "no switch without the option");
    assert!(
        values(a.actor_parameters())? == values(off.actor_parameters())?,
        "the search acted before the gate opened"
    );
    let saved = a.save_state()?;

    // The fourth episode succeeds: 3 of 4 reach 0.75.
    let go_on = |s: &mut Sac| -> Result<Vec<(String, u64)>> {
        end_episodes(s, &[true], 7)?;
        let m = s.train(1)?;
        Ok(metric_bits(&m))
    };
    let want = go_on(&mut a)?;
    go_on(&mut off)?;
    assert!(
        want.contains(&("residual_argmax_on".to_string(), 1.0f64.to_bits())),
        "the gate did not open at 3 of 4: {want:?}"
    );
    assert!(
        values(a.actor_parameters())? != values(off.actor_parameters())?,
        "the search did not act once the gate opened"
    );
    // Failures afterwards leave it on.
    end_episodes(&mut a, &[false; 8], 8)?;
    assert_eq!(on(&a.train(1)?), Some(1.0), "the gate closed again");

    // Resumed from before the fourth episode, it opens at the same one.
    let mut b = Sac::new(gated.clone(), 12)?;
    b.load_state(&saved)?;
    assert_eq!(
        go_on(&mut b)?,
        want,
        "the resumed learner switched differently"
    );

    for (bad, key) in [
        (
            SacConfig {
                residual_argmax_coef: 0.0,
                ..gated.clone()
            },
            "residual_argmax_coef",
        ),
        (
            SacConfig {
                residual_argmax_after_success: 1.5,
                ..gated.clone()
            },
            "0 (the search from the start) to 1",
        ),
        (
            SacConfig {
                residual_argmax_success_episodes: 0,
                ..gated.clone()
            },
            "at least 1",
        ),
    ] {
        let e = bad.validate().unwrap_err();
        assert!(e.contains(key), "{e}");
    }
    let back: SacConfig = toml::from_str(&toml::to_string(&gated)?)?;
    assert_eq!(back, gated);
    let plain = SacConfig {
        residual_argmax_coef: 1.0,
        ..cfg
    };
    let text = toml::to_string(&plain)?;
    assert!(!text.contains("residual_argmax_after_success"), "{text}");
    assert!(!text.contains("residual_argmax_success_episodes"), "{text}");
    Ok(())
}

/// One transition per outcome that ends an episode: terminated for a
/// success, truncated for a failure.
fn end_episodes(sac: &mut Sac, outcomes: &[bool], seed: u64) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for &success in outcomes {
        let mut o = random_observation(&mut rng, 6);
        o.in_hand = vec![0.0; 6];
        let action: Vec<f32> = (0..ACTION_DIM)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        sac.observe(&Transition {
            next_observation: o.clone(),
            observation: o,
            action,
            reward: if success { 1.0 } else { -0.1 },
            terminated: success,
            truncated: !success,
        })?;
    }
    Ok(())
}

/// `n` picks (the primitive always a pick) in observations whose
/// instructed object is slot 4 (`random_observation`'s goal flags); the
/// object picked is the action's highest score, and it is held when the
/// residual's x is above 0, whichever object it is.
fn fill_letter_picks(sac: &mut Sac, n: usize, seed: u64) -> Result<()> {
    fill_outcomes(sac, n, seed, |action| {
        action[0] = -action[0].abs();
        let chosen = (0..6)
            .max_by(|&i, &j| action[1 + i].total_cmp(&action[1 + j]))
            .expect("six objects");
        let held = action[ACTION_DIM - 2] > 0.0;
        let reward = if held && chosen == 4 { 1.0 } else { -0.1 };
        (held.then_some(chosen), reward)
    })
}

/// `grasp_critic_residual` fits the grasp critic to the picks of the
/// instructed object alone (about a sixth of the batch, half of them
/// holding, where over every pick the instructed label is 1 in a
/// twelfth), learns there where the residual holds, and its term reaches
/// the actor through the residual's two dimensions only: after one update
/// from the same start, the actor's output rows (mean and log-std) of the
/// primitive and the object scores are what they are without the grasp
/// critic, and the residual's are not; over the whole action they all
/// move. It needs the grasp critic with the instructed label and stays out
/// of the manifest when off.
#[test]
fn grasp_critic_residual_rates_residuals_of_the_instructed_picks() -> Result<()> {
    let cfg = SacConfig {
        batch_size: 64,
        buffer_size: 1024,
        grasp_critic_coef: 1.0,
        pick_hold_label: HoldLabel::Instructed,
        grasp_critic_residual: true,
        ..attention_cfg()
    };
    let first = |cfg: &SacConfig| -> Result<_> {
        let mut sac = Sac::new(cfg.clone(), 3)?;
        fill_letter_picks(&mut sac, 1024, 5)?;
        let m = sac.train(1)?;
        Ok((sac, m))
    };
    let (_, plain) = first(&SacConfig {
        grasp_critic_residual: false,
        ..cfg.clone()
    })?;
    let plain_rate = metric(&plain, "grasp_rate").expect("grasp_rate");
    assert!(plain_rate < 0.2, "label rate over every pick {plain_rate}");
    assert_eq!(metric(&plain, "grasp_rows"), Some(1.0));
    let (mut sac, m) = first(&cfg)?;
    let rows = metric(&m, "grasp_rows").expect("grasp_rows");
    assert!((0.05..0.35).contains(&rows), "instructed picks {rows}");
    let rate = metric(&m, "grasp_rate").expect("grasp_rate");
    assert!((0.2..0.8).contains(&rate), "label rate {rate}");
    let mut last = Vec::new();
    for _ in 0..60 {
        let m = sac.train(10)?;
        if let Some(acc) = metric(&m, "grasp_accuracy") {
            last.push(acc);
        }
    }
    let tail: f64 = last[last.len() - 10..].iter().sum::<f64>() / 10.0;
    assert!(tail > 0.85, "no threshold learned on the residual: {tail}");
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut o = random_observation(&mut rng, 6);
    o.in_hand = vec![0.0; 6];
    let at = |x: f32| {
        let mut a = vec![0.0f32; ACTION_DIM];
        a[0] = -0.5;
        a[1 + 4] = 1.0;
        a[ACTION_DIM - 2] = x;
        a
    };
    let p = sac.probe(&o, &[at(-0.8), at(0.8)])?;
    assert!(p.hold[1] > p.hold[0] + 0.3, "{:?}", p.hold);

    // One update from the same start: which of the actor's output rows move.
    let heads = |cfg: SacConfig| -> Result<Vec<(String, Vec<f32>)>> {
        let mut sac = Sac::new(cfg, 3)?;
        fill_letter_picks(&mut sac, 1024, 5)?;
        sac.train(1)?;
        Ok(values(sac.actor_parameters())?
            .into_iter()
            // The mean and log-std heads are one layer each, `[ACTION_DIM, in]`.
            .filter(|(n, _)| n.contains("mu.0.") || n.contains("log_std.0."))
            .collect())
    };
    let off = heads(SacConfig {
        grasp_critic_coef: 0.0,
        pick_hold_label: HoldLabel::Any,
        grasp_critic_residual: false,
        ..cfg.clone()
    })?;
    let on = heads(cfg.clone())?;
    let whole = heads(SacConfig {
        grasp_critic_residual: false,
        ..cfg.clone()
    })?;
    // Weight and bias of each of the two heads.
    assert!(
        off.len() == 4 && on.len() == 4,
        "{:?}",
        off.iter().map(|(n, _)| n).collect::<Vec<_>>()
    );
    // Rows of a `[out = ACTION_DIM, in]` weight or a `[ACTION_DIM]` bias.
    let split = |v: &[f32]| {
        let per = v.len() / ACTION_DIM;
        let lead = (ACTION_DIM - 2) * per;
        (v[..lead].to_vec(), v[lead..].to_vec())
    };
    let (mut lead_same, mut tail_moved, mut whole_lead_moved) = (true, false, false);
    for ((name, a), ((_, b), (_, c))) in off.iter().zip(on.iter().zip(&whole)) {
        let ((a0, a1), (b0, b1), (c0, _)) = (split(a), split(b), split(c));
        lead_same &= a0 == b0;
        tail_moved |= a1 != b1;
        whole_lead_moved |= a0 != c0;
        assert!(a.len().is_multiple_of(ACTION_DIM), "{name}");
    }
    assert!(
        lead_same,
        "the grasp critic reached the primitive or the object scores"
    );
    assert!(tail_moved, "the grasp critic did not reach the residual");
    assert!(
        whole_lead_moved,
        "over the whole action it should reach every dimension"
    );

    for bad in [
        SacConfig {
            grasp_critic_coef: 0.0,
            ..cfg.clone()
        },
        SacConfig {
            pick_hold_label: HoldLabel::Any,
            ..cfg.clone()
        },
    ] {
        let e = bad.validate().unwrap_err();
        assert!(e.contains("grasp_critic_residual"), "{e}");
    }
    let back: SacConfig = toml::from_str(&toml::to_string(&cfg)?)?;
    assert_eq!(back, cfg);
    assert!(!toml::to_string(&SacConfig::default())?.contains("grasp_critic_residual"));
    Ok(())
}

/// Every parameter's values, by name.
fn values(set: &explorllm_rl::params::ParamSet) -> Result<Vec<(String, Vec<f32>)>> {
    set.entries()
        .iter()
        .map(|(n, v)| Ok((n.clone(), v.as_tensor().flatten_all()?.to_vec1::<f32>()?)))
        .collect()
}

/// With `shared_encoder` the actor's head reads the critic's encoder: its
/// own encoder never changes, its head does, the critic's encoder does,
/// and a change of the critic's encoder alone changes the actor's action.
/// Checkpoints of the two kinds are refused by each other, by name.
#[test]
fn a_shared_encoder_trains_the_convolutions_from_the_critic_alone() -> Result<()> {
    let cfg = SacConfig {
        shared_encoder: true,
        ..attention_cfg()
    };
    let mut sac = Sac::new(cfg, 5)?;
    fill_attention(&mut sac, 20, 1)?;
    let head = |n: &str| {
        ["latent_pi", ".mu.", ".log_std."]
            .iter()
            .any(|h| n.contains(h))
    };
    let actor0 = values(sac.actor_parameters())?;
    let critic0 = values(sac.critic_parameters())?;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let probe = random_observation(&mut rng, 6);
    let before = sac.act(&probe, true)?;
    sac.train(3)?;
    let actor1 = values(sac.actor_parameters())?;
    let critic1 = values(sac.critic_parameters())?;
    let mut heads_moved = 0;
    for ((n, a), (_, b)) in actor0.iter().zip(&actor1) {
        if head(n) {
            heads_moved += usize::from(a != b);
        } else {
            assert_eq!(a, b, "the actor's own encoder parameter {n} changed");
        }
    }
    assert!(heads_moved > 0, "the actor's head did not train");
    let conv_moved = critic0
        .iter()
        .zip(&critic1)
        .filter(|((n, a), (_, b))| n.contains("conv") && a != b)
        .count();
    assert!(conv_moved > 0, "the critic's convolutions did not train");
    assert_ne!(sac.act(&probe, true)?, before);

    // The same learner without sharing reads its own (untrained) encoder.
    let e = refusal_by(&sac, attention_cfg(), 5)?;
    assert!(e.contains("shared_encoder"), "{e}");
    Ok(())
}

/// Without the final pool each crop gives the second convolution's 12
/// channels at its 2 × 2 positions: `fc1` takes 48 inputs instead of 12,
/// in the actor's and the critic's encoder alike, and nothing else changes.
/// A checkpoint of the one network is refused by the other, by name.
#[test]
fn without_the_final_pool_fc1_takes_the_four_positions() -> Result<()> {
    let pooled = Sac::new(attention_cfg(), 3)?;
    let cfg = SacConfig {
        final_pool: false,
        ..attention_cfg()
    };
    let mut open = Sac::new(cfg.clone(), 3)?;
    let (pa, pc) = pooled.num_parameters();
    let (oa, oc) = open.num_parameters();
    assert_eq!((oa - pa, oc - pc), (36 * 12, 36 * 12));
    fill_attention(&mut open, 20, 1)?;
    let m = open.train(3)?;
    assert!(m.iter().all(|m| m.value.is_finite()), "{m:?}");
    let e = refusal_by(&open, attention_cfg(), 3)?;
    assert!(e.contains("final_pool"), "{e}");
    Ok(())
}

/// With `crop_keypoints` each encoder has the keypoint branch (612
/// parameters: a 4→6 k5 convolution and a temperature per map) and `fc1`
/// takes 12 + 12 inputs; both networks' branches learn from their losses
/// (with turned minibatches too), and a checkpoint of the one network is
/// refused by the other.
#[test]
fn crop_keypoints_add_a_branch_to_each_encoder_that_learns() -> Result<()> {
    let plain = Sac::new(attention_cfg(), 3)?;
    let cfg = SacConfig {
        crop_keypoints: true,
        rotation_augment: true,
        ..attention_cfg()
    };
    let mut kp = Sac::new(cfg.clone(), 3)?;
    let (pa, pc) = plain.num_parameters();
    let (ka, kc) = kp.num_parameters();
    assert_eq!((ka - pa, kc - pc), (612 + 12 * 12, 612 + 12 * 12));
    let branch = |s: &Sac| -> Result<(Vec<f32>, Vec<f32>)> {
        let get = |set: &explorllm_rl::params::ParamSet| -> Result<Vec<f32>> {
            let (_, v) = set
                .entries()
                .iter()
                .find(|(n, _)| n.ends_with("keypoints"))
                .expect("a keypoint parameter");
            Ok(v.as_tensor().flatten_all()?.to_vec1::<f32>()?)
        };
        Ok((get(s.actor_parameters())?, get(s.critic_parameters())?))
    };
    let before = branch(&kp)?;
    fill_attention(&mut kp, 20, 1)?;
    let m = kp.train(3)?;
    assert!(m.iter().all(|m| m.value.is_finite()), "{m:?}");
    let after = branch(&kp)?;
    assert_ne!(
        before.0, after.0,
        "the actor's keypoint branch did not move"
    );
    assert_ne!(
        before.1, after.1,
        "the critic's keypoint branch did not move"
    );
    let e = refusal_by(&kp, attention_cfg(), 3)?;
    assert!(e.contains("keypoints"), "{e}");
    // Attention only, and out of the manifest when off.
    let mlp = SacConfig {
        policy: PolicyKind::Mlp { obs_dim: 4 },
        action_dim: 2,
        crop_keypoints: true,
        ..SacConfig::default()
    };
    let e = mlp.validate().unwrap_err();
    assert!(
        e.contains("crop_keypoints") && e.contains("attention"),
        "{e}"
    );
    let toml = toml::to_string(&SacConfig::default())?;
    assert!(!toml.contains("crop_keypoints"), "{toml}");
    Ok(())
}

/// The error with which a learner built from `other` refuses `sac`'s checkpoint.
fn refusal_by(sac: &Sac, other: SacConfig, seed: u64) -> Result<String> {
    let dir = tempfile::tempdir()?;
    checkpoint::save(sac, dir.path())?;
    let mut other = Sac::new(other, seed)?;
    Ok(checkpoint::load(&mut other, dir.path())
        .unwrap_err()
        .to_string())
}

fn resume_equals_uninterrupted(cfg: SacConfig) -> Result<()> {
    let mut a = Sac::new(cfg.clone(), 11)?;
    fill_attention(&mut a, 20, 1)?;
    a.train(2)?;
    let state = a.save_state()?;
    let dir = tempfile::tempdir()?;
    checkpoint::save(&a, dir.path())?;

    // Uninterrupted: more data, more updates, an action.
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut probe = random_observation(&mut rng, 6);
    if cfg.miss_memory {
        probe = with_memory(probe, 3);
    }
    let go_on = |s: &mut Sac| -> Result<RunTail> {
        fill_attention(s, 6, 2)?;
        let m = s.train(2)?;
        let det = s.act(&probe, true)?;
        let sto = s.act(&probe, false)?;
        Ok((metric_bits(&m), det, sto))
    };
    let want = go_on(&mut a)?;

    // From the in-memory state, into a learner built with another seed.
    let mut b = Sac::new(cfg, 12)?;
    b.load_state(&state)?;
    assert_eq!(go_on(&mut b)?, want, "resume from save_state differs");

    // From the checkpoint directory.
    let mut c = checkpoint::open(dir.path())?;
    assert_eq!(
        go_on(&mut c)?,
        want,
        "resume from the checkpoint directory differs"
    );
    Ok(())
}

#[test]
fn corrupt_or_mismatched_checkpoints_are_refused_clearly() -> Result<()> {
    let mut a = Sac::new(attention_cfg(), 5)?;
    fill_attention(&mut a, 10, 3)?;
    let dir = tempfile::tempdir()?;
    checkpoint::save(&a, dir.path())?;

    // Another configuration.
    let mut other = Sac::new(
        SacConfig {
            batch_size: 16,
            ..attention_cfg()
        },
        5,
    )?;
    let e = checkpoint::load(&mut other, dir.path())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("another configuration") && e.contains("batch_size"),
        "{e}"
    );

    // A flipped byte in the arrays.
    let f = dir.path().join(checkpoint::TENSORS_FILE);
    let mut bytes = std::fs::read(&f)?;
    let k = bytes.len() / 2;
    bytes[k] ^= 0x55;
    std::fs::write(&f, &bytes)?;
    let mut fresh = Sac::new(attention_cfg(), 5)?;
    let e = checkpoint::load(&mut fresh, dir.path())
        .unwrap_err()
        .to_string();
    assert!(e.contains("corrupt"), "{e}");

    // Garbage and truncated in-memory states.
    assert!(
        fresh
            .load_state(b"not a state")
            .unwrap_err()
            .to_string()
            .contains("magic")
    );
    let state = a.save_state()?;
    assert!(fresh.load_state(&state[..state.len() / 3]).is_err());
    // A refused load leaves the learner usable.
    fill_attention(&mut fresh, 10, 4)?;
    fresh.train(1)?;
    Ok(())
}

#[test]
fn replay_buffer_stores_a_transition_in_under_20_kb() -> Result<()> {
    let layout = attention_layout(6, false);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for (episode_len, limit) in [
        (usize::MAX, 20 * 1024),
        (10, 2 * 1024 * 1024 * 1024 / 100_000),
    ] {
        let mut buf = ReplayBuffer::new(layout, ACTION_DIM, 500);
        let mut o = record_from_agent(&random_observation(&mut rng, 6), 6, false)?;
        for i in 0..500 {
            let next = record_from_agent(&random_observation(&mut rng, 6), 6, false)?;
            let end = (i + 1) % episode_len == 0;
            buf.push(&o, &[0.0; ACTION_DIM], 0.0, &next, end)?;
            o = if end {
                record_from_agent(&random_observation(&mut rng, 6), 6, false)?
            } else {
                next
            };
        }
        let per = buf.bytes_used() / buf.len();
        println!("episode length {episode_len}: {per} bytes per transition");
        assert!(
            per <= limit,
            "{per} bytes per transition with {episode_len}-step episodes, limit {limit}"
        );
    }
    Ok(())
}

#[test]
fn replay_buffer_keeps_pairs_right_across_eviction_and_samples_by_seed() -> Result<()> {
    let layout = ObsLayout {
        crop_bytes: 0,
        floats: 1,
    };
    let mut buf = ReplayBuffer::new(layout, 1, 30);
    let rec = |v: f32| ObsRecord {
        crops: vec![],
        floats: vec![v],
    };
    let mut t = 0.0f32;
    for i in 0..200 {
        // Episodes of 7 steps; next = obs + 1; a new episode starts at obs + 1000.
        let end = i % 7 == 6;
        buf.push(&rec(t), &[t], 0.0, &rec(t + 1.0), end)?;
        t = if end { t + 1000.0 } else { t + 1.0 };
    }
    assert!(buf.len() <= 30);
    let mut r1 = ChaCha8Rng::seed_from_u64(7);
    let mut r2 = ChaCha8Rng::seed_from_u64(7);
    let s = buf.sample(100, &mut r1)?;
    let s2 = buf.sample(100, &mut r2)?;
    assert_eq!(s.obs_floats, s2.obs_floats);
    for k in 0..100 {
        assert_eq!(
            s.next_floats[k],
            s.obs_floats[k] + 1.0,
            "next observation does not follow its observation"
        );
        assert_eq!(
            s.actions[k], s.obs_floats[k],
            "action belongs to another transition"
        );
    }
    // Only the newest transitions survive: the oldest stored obs is recent.
    let min = s.obs_floats.iter().cloned().fold(f32::INFINITY, f32::min);
    assert!(
        min > t - 30.0 * 1000.0 / 6.0,
        "an evicted transition was sampled ({min})"
    );
    Ok(())
}

/// The learner solves the 2-D point reach within 3 000 environment steps:
/// the deterministic policy ends within reach distance of the goal.
#[test]
fn learns_point_reach_within_3000_steps() -> Result<()> {
    let mut sac = Sac::new(tasks::point_reach_config(), 0)?;
    let mut env = PointReach::default();
    let before = tasks::evaluate(&mut sac, &mut env, 10, 500)?;
    tasks::train(&mut sac, &mut env, 3000, 0, 1)?;
    let after = tasks::evaluate(&mut sac, &mut env, 10, 500)?;
    // Final distance on fresh episodes.
    let mut reached = 0;
    for e in 0..10 {
        let mut rng = ChaCha8Rng::seed_from_u64(700 + e);
        let mut o = env.reset(&mut rng);
        for _ in 0..PointReach::STEPS {
            let a = sac.act_vector(&o, true)?;
            o = env.step(&a).0;
        }
        if env.distance() < PointReach::SUCCESS_DIST {
            reached += 1;
        }
    }
    println!("point reach: return {before:.2} -> {after:.2}, reached {reached}/10");
    assert!(
        after > -8.0 && after > before + 4.0,
        "return {before:.2} -> {after:.2}"
    );
    assert!(reached >= 8, "reached the goal in {reached}/10 episodes");
    Ok(())
}

#[test]
fn configure_takes_toml_settings_and_refuses_typos() -> Result<()> {
    let mut sac = Sac::new(SacConfig::default(), 0)?;
    sac.configure("learning_rate = 3e-4\nbatch_size = 64\n")?;
    assert_eq!(sac.config().batch_size, 64);
    assert_eq!(sac.config().learning_rate, 3e-4);
    assert_eq!(sac.config().gamma, 0.9, "unnamed fields keep the defaults");
    let e = sac.configure("batch_sise = 64").unwrap_err().to_string();
    assert!(e.contains("batch_sise"), "{e}");
    Ok(())
}

#[test]
fn probe_reads_the_mode_and_the_critic_without_changing_the_learner() -> Result<()> {
    let mut sac = Sac::new(attention_cfg(), 21)?;
    fill_attention(&mut sac, 24, 5)?;
    sac.train(3)?;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let o = random_observation(&mut rng, 6);
    let before = sac.act(&o, true)?;
    let a1: Vec<f32> = (0..ACTION_DIM)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let a2: Vec<f32> = (0..ACTION_DIM)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let p = sac.probe(&o, &[a1.clone(), a2.clone(), a1.clone()])?;
    // The deterministic action is tanh of the probed mean.
    let mode: Vec<f32> = p.mu.iter().map(|m| m.tanh()).collect();
    assert_eq!(mode, before);
    assert_eq!(p.log_std.len(), ACTION_DIM);
    assert!(p.log_std.iter().all(|l| (-20.0..=2.0).contains(l)));
    // Rows are independent: the same action gives the same Q wherever it sits
    // in the batch, and alone.
    assert_eq!(p.q1.len(), 3);
    assert_eq!(p.q1[0], p.q1[2]);
    assert_eq!(p.q2[0], p.q2[2]);
    assert_ne!(
        p.q1[0], p.q1[1],
        "different actions, same Q: the action is not read"
    );
    let alone = sac.probe(&o, std::slice::from_ref(&a2))?;
    assert!((alone.q1[0] - p.q1[1]).abs() < 1e-5);
    // Nothing changed: the mode is the same afterwards.
    assert_eq!(sac.act(&o, true)?, before);
    // A wrong action length is refused with the lengths named.
    let e = sac.probe(&o, &[vec![0.0; 3]]).unwrap_err().to_string();
    assert!(e.contains('3') && e.contains('9'), "{e}");
    Ok(())
}

#[test]
fn td_breakdown_takes_the_bellman_error_apart_without_changing_the_learner() -> Result<()> {
    let mut sac = Sac::new(attention_cfg(), 31)?;
    fill_attention(&mut sac, 30, 6)?;
    sac.train(3)?;
    let state = sac.save_state()?;
    // A learner rebuilt from the state alone (configuration and seed read
    // from it) is the same learner.
    let mut copy = checkpoint::from_bytes(&state)?;
    assert_eq!(copy.save_state()?, state);

    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let b = sac.td_breakdown(16, &mut rng)?;
    let gamma = sac.config().gamma as f32;
    assert_eq!(b.q1.len(), 16);
    assert_eq!(b.next_mu.len(), 16 * ACTION_DIM);
    assert!(b.alpha > 0.0);
    let mut terminal = 0;
    for r in 0..16 {
        let (rew, d) = (b.sample.rewards[r], b.sample.dones[r]);
        let want = rew + (1.0 - d) * gamma * (b.next_q[r] - b.alpha * b.next_log_prob[r]);
        assert!(
            (b.target[r] - want).abs() < 1e-5,
            "row {r}: {} vs {want}",
            b.target[r]
        );
        if d > 0.5 {
            terminal += 1;
            assert_eq!(b.target[r], rew, "a terminal row bootstraps");
        }
        assert!(b.next_q_batch_stats[r].is_finite() && b.next_q_online_running[r].is_finite());
    }
    assert!(
        terminal > 0,
        "the sample should hold a terminal row (one in five is)"
    );
    // The same generator state gives the same breakdown, and nothing in the
    // learner moved.
    let again = sac.td_breakdown(16, &mut ChaCha8Rng::seed_from_u64(4))?;
    assert_eq!(again.target, b.target);
    assert_eq!(sac.save_state()?, state);
    assert_eq!(b.alpha_residual, None);

    // With the residual's own α the target weighs each part by its own α.
    let mut split = Sac::new(
        SacConfig {
            residual_entropy_dims: 2,
            residual_ent_coef_init: Some(0.05),
            ..attention_cfg()
        },
        31,
    )?;
    fill_attention(&mut split, 30, 6)?;
    split.train(3)?;
    let b = split.td_breakdown(16, &mut ChaCha8Rng::seed_from_u64(4))?;
    let ar = b.alpha_residual.expect("a residual alpha");
    assert!(
        ar > 0.0 && (ar - b.alpha).abs() > 1e-3,
        "alphas {} and {ar}",
        b.alpha
    );
    for r in 0..16 {
        let (rew, d) = (b.sample.rewards[r], b.sample.dones[r]);
        let (lp, lp_res) = (b.next_log_prob[r], b.next_log_prob_residual[r]);
        let soft = b.next_q[r] - b.alpha * (lp - lp_res) - ar * lp_res;
        let want = rew + (1.0 - d) * gamma * soft;
        assert!(
            (b.target[r] - want).abs() < 1e-4,
            "row {r}: {} vs {want}",
            b.target[r]
        );
    }
    Ok(())
}

/// A checkpoint written before the miss memory existed (the kept SH
/// agent, an `explorllm export`) loads as a learner without it, writes
/// itself back byte for byte (the new key stays out of its manifest), acts
/// on the paper's observation and refuses one that carries the memory.
#[test]
fn a_checkpoint_from_before_the_miss_memory_loads_and_writes_back_unchanged() -> Result<()> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/results/sh-research/hold01-instructed-seed1/agent/learner.bin");
    let bytes = std::fs::read(&path)?;
    let mut sac = checkpoint::from_bytes(&bytes)?;
    assert!(!sac.config().miss_memory);
    assert!(
        checkpoint::to_bytes(&sac)? == bytes,
        "written back differently"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let o = random_observation(&mut rng, 6);
    let a = sac.act(&o, true)?;
    assert_eq!(a.len(), ACTION_DIM);
    let e = sac.act(&with_memory(o, 1), true).unwrap_err().to_string();
    assert!(e.contains("miss_memory = true"), "{e}");
    Ok(())
}

/// A branch (`branch_state`) keeps everything the state holds and takes the
/// learner's own settings: with the same settings it is the source run
/// update for update; with other settings that steer the updates it acts as
/// the source did until it updates, then departs, and its next state
/// records its settings (it resumes under them; a learner with the old ones
/// refuses it); settings that shape the state are refused by name and leave
/// the learner as it was; the success gate's count carries over, cut to the
/// branch's window.
#[test]
fn a_branch_keeps_the_state_and_takes_the_new_settings() -> Result<()> {
    let cfg = attention_cfg();
    let mut a = Sac::new(cfg.clone(), 11)?;
    fill_attention(&mut a, 20, 1)?;
    a.train(2)?;
    let state = a.save_state()?;
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let probe = random_observation(&mut rng, 6);
    let go_on = |s: &mut Sac| -> Result<RunTail> {
        fill_attention(s, 6, 2)?;
        let m = s.train(2)?;
        Ok((metric_bits(&m), s.act(&probe, true)?, s.act(&probe, false)?))
    };
    let mut source = Sac::new(cfg.clone(), 12)?;
    source.load_state(&state)?;
    let before = source.act(&probe, true)?;
    let want = go_on(&mut a)?;

    let mut same = Sac::new(cfg.clone(), 12)?;
    assert!(same.branch_state(&state)?.is_empty());
    assert_eq!(go_on(&mut same)?, want, "a branch with the same settings");

    let other = SacConfig {
        gamma: 0.5,
        learning_rate: 1e-3,
        residual_argmax_coef: 1.0,
        residual_argmax_grid: 5,
        ..cfg.clone()
    };
    let mut b = Sac::new(other.clone(), 12)?;
    assert_eq!(
        b.branch_state(&state)?,
        [
            "gamma",
            "learning_rate",
            "residual_argmax_coef",
            "residual_argmax_grid"
        ]
    );
    assert_eq!(b.config(), &other);
    assert_eq!(
        b.act(&probe, true)?,
        before,
        "the branch starts where the source stood"
    );
    let got = go_on(&mut b)?;
    assert_ne!(got.1, want.1, "the new settings changed nothing");
    let branched = b.save_state()?;
    Sac::new(other.clone(), 1)?.load_state(&branched)?;
    let e = Sac::new(cfg.clone(), 1)?
        .load_state(&branched)
        .unwrap_err()
        .to_string();
    assert!(e.contains("gamma"), "{e}");

    for (bad, key) in [
        (
            SacConfig {
                buffer_size: 128,
                ..cfg.clone()
            },
            "buffer_size",
        ),
        (
            SacConfig {
                net_arch: vec![64, 64],
                ..cfg.clone()
            },
            "net_arch",
        ),
        (
            SacConfig {
                miss_memory: true,
                ..cfg.clone()
            },
            "miss_memory",
        ),
        (
            SacConfig {
                ent_coef_init: 0.5,
                ..cfg.clone()
            },
            "ent_coef_init",
        ),
        (
            SacConfig {
                pick_hold_coef: 0.1,
                ..cfg.clone()
            },
            "adds or removes arrays",
        ),
    ] {
        let mut l = Sac::new(bad.clone(), 12)?;
        let fresh = Sac::new(bad, 12)?.act(&probe, true);
        let e = l.branch_state(&state).unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
        if let Ok(fresh) = fresh {
            assert_eq!(
                l.act(&probe, true)?,
                fresh,
                "a refused branch changed the learner"
            );
        }
    }

    // The success gate (threshold 1): the 18 transitions end three
    // successful episodes, then one fails and two succeed, so the source's
    // window of 4 holds a failure; the branch's window of 2 keeps the last
    // two successes, and one more success opens it there and not in the
    // source.
    let gated = |window| SacConfig {
        residual_argmax_coef: 1.0,
        residual_argmax_grid: 5,
        residual_argmax_after_success: 1.0,
        residual_argmax_success_episodes: window,
        ..cfg.clone()
    };
    let on = |m: &[explorllm_api::Metric]| metric(m, "residual_argmax_on");
    let mut g = Sac::new(gated(4), 11)?;
    fill_attention(&mut g, 18, 1)?;
    end_episodes(&mut g, &[false, true, true], 6)?;
    let gstate = g.save_state()?;
    let mut narrow = Sac::new(gated(2), 12)?;
    assert_eq!(
        narrow.branch_state(&gstate)?,
        ["residual_argmax_success_episodes"]
    );
    for s in [&mut g, &mut narrow] {
        end_episodes(s, &[true], 7)?;
    }
    assert_eq!(
        on(&g.train(1)?),
        Some(0.0),
        "the source's gate opened at 3 of 4"
    );
    assert_eq!(
        on(&narrow.train(1)?),
        Some(1.0),
        "the count did not carry over"
    );
    // Without the gate in the branch the search runs from the branch on,
    // and the saved count is dropped.
    let mut ungated = Sac::new(
        SacConfig {
            residual_argmax_after_success: 0.0,
            residual_argmax_success_episodes: 100,
            ..gated(4)
        },
        12,
    )?;
    ungated.branch_state(&gstate)?;
    let saved = ungated.save_state()?;
    assert!(
        !saved.windows(13).any(|w| w == b"\"argmax_gate\""),
        "the dropped count is still saved"
    );
    Ok(())
}

/// A learner with the residual search over `picks` (at most 4 rows, 5 × 5
/// points) and one without it, both fed the same 64 transitions of random
/// scenes with an empty gripper and no goal flag set (the long task's
/// observations) and random actions (about half of them picks, half of
/// those of a letter), then trained for `updates` gradient steps: the
/// search learner's metrics, the two learners.
fn long_task_search(
    picks: ArgmaxPicks,
    updates: usize,
) -> Result<(Vec<explorllm_api::Metric>, Sac, Sac)> {
    let cfg = SacConfig {
        batch_size: 32,
        buffer_size: 256,
        ..attention_cfg()
    };
    let search = SacConfig {
        residual_argmax_coef: 1.0,
        residual_argmax_grid: 5,
        residual_argmax_rows: 4,
        residual_argmax_picks: picks,
        ..cfg.clone()
    };
    let mut with = Sac::new(search, 3)?;
    let mut without = Sac::new(cfg, 3)?;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for i in 0..64 {
        let mut o = random_observation(&mut rng, 6);
        let mut next = random_observation(&mut rng, 6);
        for obs in [&mut o, &mut next] {
            obs.goal = vec![0.0; 12];
            obs.in_hand = vec![0.0; 6];
        }
        let t = Transition {
            observation: o,
            action: (0..ACTION_DIM)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect(),
            reward: -0.1,
            next_observation: next,
            terminated: false,
            truncated: i % 8 == 7,
        };
        with.observe(&t)?;
        without.observe(&t)?;
    }
    let m = with.train(updates)?;
    without.train(updates)?;
    Ok((m, with, without))
}

/// With no pick of the instructed object in the batch (goal flags all 0, as
/// on the long task, the gripper empty) the search acts on nothing and says
/// so: `argmax_rows` is logged as 0, without a distance, and the actor
/// updates as without the search.
#[test]
fn a_search_without_instructed_picks_logs_zero_rows_and_changes_nothing() -> Result<()> {
    let (m, with, without) = long_task_search(ArgmaxPicks::Instructed, 2)?;
    assert_eq!(metric(&m, "argmax_rows"), Some(0.0), "{m:?}");
    assert_eq!(metric(&m, "argmax_distance_px"), None);
    assert!(
        values(with.actor_parameters())? == values(without.actor_parameters())?,
        "a search with no rows changed the actor"
    );
    Ok(())
}

/// `residual_argmax_picks = "letters"` searches the same long-task batch:
/// its picks of a letter are rows (at most `residual_argmax_rows` of them),
/// a distance is logged, and the actor departs from the learner without the
/// search; the critic's update, which the search does not touch, stays the
/// same.
#[test]
fn a_search_of_letter_picks_acts_where_the_goal_flags_name_no_letter() -> Result<()> {
    let (m, with, without) = long_task_search(ArgmaxPicks::Letters, 1)?;
    let rows = metric(&m, "argmax_rows").expect("argmax_rows logged");
    assert!(rows > 0.0 && rows <= 4.0 / 32.0, "{m:?}");
    let d = metric(&m, "argmax_distance_px").expect("a distance for searched rows");
    assert!(d.is_finite() && d >= 0.0, "{m:?}");
    assert!(
        values(with.actor_parameters())? != values(without.actor_parameters())?,
        "the search of letter picks left the actor as without it"
    );
    assert!(
        values(with.critic_parameters())? == values(without.critic_parameters())?,
        "the search changed the critic's first update"
    );
    Ok(())
}
