//! Takes a checkpoint's soft Bellman error apart: which transitions of its
//! replay buffer carry the critic loss, and whether the target's entropy
//! term (−α log π(a'|s')), the target critics or the rewards drive them.
//! With `residual_entropy_dims` set it also prints the residual's own α and
//! the residual's share of `log π(a'|s')`.
//!
//! Run: `cargo run --release -p explorllm-rl --example td_diag -- RUN/checkpoints/final [BATCHES]`

use anyhow::{Context, Result};
use explorllm_rl::checkpoint;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// One sampled transition and the parts of its Bellman error.
struct Row {
    /// `½((Q1 − y)² + (Q2 − y)²)`, the row's share of the critic loss.
    loss: f32,
    q1: f32,
    q2: f32,
    /// The target y.
    target: f32,
    /// `min Q̄(s', a')`, target critics with running statistics.
    next_q: f32,
    /// The same with the batch's statistics.
    next_q_batch: f32,
    /// The online critics on s', running and batch statistics.
    online_running: f32,
    online_batch: f32,
    /// `log π(a'|s')`.
    next_log_prob: f32,
    /// The largest |pre-tanh mean| of the actor at s'.
    mu_max: f32,
    reward: f32,
    done: f32,
    floats: Vec<f32>,
    next_floats: Vec<f32>,
    action: Vec<f32>,
    /// Whether s' equals s bit for bit.
    unchanged: bool,
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .context("usage: td_diag CHECKPOINT_DIR [BATCHES]")?,
    );
    let batches: usize = args.next().map_or(Ok(8), |s| s.parse())?;
    let bytes = std::fs::read(dir.join("learner.bin"))
        .with_context(|| format!("reading {}/learner.bin", dir.display()))?;
    let sac = checkpoint::from_bytes(&bytes)?;
    let a = sac.config().action_dim;
    let per = sac.buffer().layout().floats;
    // Per object the network's extras, then one present flag each.
    let e = sac.config().extras();
    let objects = per / (e + 1);
    let cb = sac.buffer().layout().crop_bytes;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut rows: Vec<Row> = Vec::new();
    let mut alpha = 0.0;
    let mut alpha_residual = None;
    let mut lp_residual_sum = 0.0f32;
    for _ in 0..batches {
        let b = sac.td_breakdown(256, &mut rng)?;
        alpha = b.alpha;
        alpha_residual = b.alpha_residual;
        lp_residual_sum += b.next_log_prob_residual.iter().sum::<f32>();
        for r in 0..b.q1.len() {
            let e1 = b.q1[r] - b.target[r];
            let e2 = b.q2[r] - b.target[r];
            let mu = &b.next_mu[r * a..(r + 1) * a];
            let floats = &b.sample.obs_floats[r * per..(r + 1) * per];
            let next_floats = &b.sample.next_floats[r * per..(r + 1) * per];
            rows.push(Row {
                loss: 0.5 * (e1 * e1 + e2 * e2),
                q1: b.q1[r],
                q2: b.q2[r],
                target: b.target[r],
                next_q: b.next_q[r],
                next_q_batch: b.next_q_batch_stats[r],
                online_running: b.next_q_online_running[r],
                online_batch: b.next_q_online_batch[r],
                next_log_prob: b.next_log_prob[r],
                mu_max: mu.iter().fold(0.0f32, |m, v| m.max(v.abs())),
                reward: b.sample.rewards[r],
                done: b.sample.dones[r],
                unchanged: floats == next_floats
                    && b.sample.obs_crops[r * cb..(r + 1) * cb]
                        == b.sample.next_crops[r * cb..(r + 1) * cb],
                floats: floats.to_vec(),
                next_floats: next_floats.to_vec(),
                action: b.sample.actions[r * a..(r + 1) * a].to_vec(),
            });
        }
    }
    let n = rows.len() as f32;
    let loss: f32 = rows.iter().map(|r| r.loss).sum::<f32>() / n;
    let lp_mean: f32 = rows.iter().map(|r| r.next_log_prob).sum::<f32>() / n;
    let big = rows.iter().filter(|r| r.loss > 1.0).count();
    let share: f32 = rows
        .iter()
        .filter(|r| r.loss > 1.0)
        .map(|r| r.loss)
        .sum::<f32>()
        / (loss * n);
    println!(
        "alpha {alpha:.4}  critic loss {loss:.4}  mean log pi(a'|s') {lp_mean:.2}  rows with loss > 1: {big}/{} carrying {:.0}% of it",
        rows.len(),
        100.0 * share
    );
    if let Some(ar) = alpha_residual {
        println!(
            "residual alpha {ar:.4}  mean log pi(a'|s') of the residual {:.2}, of the leading dimensions {:.2}",
            lp_residual_sum / n,
            lp_mean - lp_residual_sum / n
        );
    }
    let gap = |f: &dyn Fn(&Row) -> f32| rows.iter().map(f).sum::<f32>() / n;
    println!(
        "mean |Qbar' running - Qbar' batch stats| {:.3}; mean |Q online running - batch| on s' {:.3}; mean Qbar' {:.3}, with batch stats {:.3}",
        gap(&|r| (r.next_q - r.next_q_batch).abs()),
        gap(&|r| (r.online_running - r.online_batch).abs()),
        gap(&|r| r.next_q),
        gap(&|r| r.next_q_batch),
    );
    // Transitions whose next observation is bit for bit the observation
    // (a step that changed nothing the agent sees).
    let same: Vec<&Row> = rows.iter().filter(|r| r.unchanged).collect();
    let same_loss = same.iter().map(|r| r.loss).sum::<f32>() / same.len().max(1) as f32;
    let other_loss = rows
        .iter()
        .filter(|r| !r.unchanged)
        .map(|r| r.loss)
        .sum::<f32>()
        / (rows.len() - same.len()).max(1) as f32;
    println!(
        "transitions with s' = s exactly: {}/{} ({:.1}%), mean loss {same_loss:.3} (others {other_loss:.3})",
        same.len(),
        rows.len(),
        100.0 * same.len() as f32 / n
    );
    let mut lps: Vec<f32> = rows.iter().map(|r| r.next_log_prob).collect();
    lps.sort_by(f32::total_cmp);
    let q = |p: f32| lps[((lps.len() - 1) as f32 * p) as usize];
    println!(
        "log pi(a'|s') quantiles: 1% {:.1}  50% {:.1}  99% {:.1}  max {:.1}",
        q(0.01),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    rows.sort_by(|x, y| y.loss.total_cmp(&x.loss));
    println!("worst rows (in-hand, goal pick/place and present per slot of s and s'):");
    for r in rows.iter().take(15) {
        let flags = |f: &[f32]| -> String {
            (0..objects)
                .map(|i| {
                    let t = &f[i * e..i * e + 6];
                    format!(
                        "{}{}{}{}",
                        if t[2] > 0.5 { 'H' } else { '.' },
                        if t[3] > 0.5 { 'P' } else { '.' },
                        if t[4] > 0.5 { 'B' } else { '.' },
                        if f[objects * e + i] > 0.5 { '+' } else { '-' }
                    )
                })
                .collect::<Vec<_>>()
                .join(" ")
        };
        println!(
            "loss {:7.2} q {:6.2}/{:6.2} y {:6.2} Qbar' {:6.2} (batch stats {:6.2}; online {:6.2} / {:6.2}) logpi' {:6.1} |mu'|max {:5.1} r {:5.2} d {} | s {} | s' {} | a {:?}",
            r.loss,
            r.q1,
            r.q2,
            r.target,
            r.next_q,
            r.next_q_batch,
            r.online_running,
            r.online_batch,
            r.next_log_prob,
            r.mu_max,
            r.reward,
            r.done,
            flags(&r.floats),
            flags(&r.next_floats),
            r.action
                .iter()
                .map(|v| (v * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
    }
    Ok(())
}
