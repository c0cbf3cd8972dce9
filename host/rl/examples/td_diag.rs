//! Takes a checkpoint's soft Bellman error apart: which transitions of its
//! replay buffer carry the critic loss, and whether the target's entropy
//! term (−α log π(a'|s')), the target critics or the rewards drive them.
//!
//! Run: `cargo run --release -p explorllm-rl --example td_diag -- RUN/checkpoints/final [BATCHES]`

use anyhow::{Context, Result};
use explorllm_rl::checkpoint;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// One row: loss, q1, q2, target, Qbar', log pi', [Qbar' batch stats, online
/// running, online batch], max |mu'|, reward, done, floats of s, of s', action,
/// whether s' = s.
type Row = (
    f32,
    f32,
    f32,
    f32,
    f32,
    f32,
    [f32; 3],
    f32,
    f32,
    f32,
    Vec<f32>,
    Vec<f32>,
    Vec<f32>,
    bool,
);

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
    let objects = per / 7;
    let cb = sac.buffer().layout().crop_bytes;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut rows: Vec<Row> = Vec::new();
    let mut alpha = 0.0;
    for _ in 0..batches {
        let b = sac.td_breakdown(256, &mut rng)?;
        alpha = b.alpha;
        for r in 0..b.q1.len() {
            let e1 = b.q1[r] - b.target[r];
            let e2 = b.q2[r] - b.target[r];
            let mu = &b.next_mu[r * a..(r + 1) * a];
            let floats = &b.sample.obs_floats[r * per..(r + 1) * per];
            let next_floats = &b.sample.next_floats[r * per..(r + 1) * per];
            rows.push((
                0.5 * (e1 * e1 + e2 * e2),
                b.q1[r],
                b.q2[r],
                b.target[r],
                b.next_q[r],
                b.next_log_prob[r],
                [
                    b.next_q_batch_stats[r],
                    b.next_q_online_running[r],
                    b.next_q_online_batch[r],
                ],
                mu.iter().fold(0.0f32, |m, v| m.max(v.abs())),
                b.sample.rewards[r],
                b.sample.dones[r],
                floats.to_vec(),
                next_floats.to_vec(),
                b.sample.actions[r * a..(r + 1) * a].to_vec(),
                floats == next_floats
                    && b.sample.obs_crops[r * cb..(r + 1) * cb]
                        == b.sample.next_crops[r * cb..(r + 1) * cb],
            ));
        }
    }
    let n = rows.len() as f32;
    let loss: f32 = rows.iter().map(|r| r.0).sum::<f32>() / n;
    let lp_mean: f32 = rows.iter().map(|r| r.5).sum::<f32>() / n;
    let big = rows.iter().filter(|r| r.0 > 1.0).count();
    let share: f32 = rows.iter().filter(|r| r.0 > 1.0).map(|r| r.0).sum::<f32>() / (loss * n);
    println!(
        "alpha {alpha:.4}  critic loss {loss:.4}  mean log pi(a'|s') {lp_mean:.2}  rows with loss > 1: {big}/{} carrying {:.0}% of it",
        rows.len(),
        100.0 * share
    );
    let gap = |f: &dyn Fn(&Row) -> f32| rows.iter().map(f).sum::<f32>() / n;
    println!(
        "mean |Qbar' running - Qbar' batch stats| {:.3}; mean |Q online running - batch| on s' {:.3}; mean Qbar' {:.3}, with batch stats {:.3}",
        gap(&|r| (r.4 - r.6[0]).abs()),
        gap(&|r| (r.6[1] - r.6[2]).abs()),
        gap(&|r| r.4),
        gap(&|r| r.6[0]),
    );
    // Transitions whose next observation is bit for bit the observation
    // (a step that changed nothing the agent sees).
    let same: Vec<&Row> = rows.iter().filter(|r| r.13).collect();
    let same_loss = same.iter().map(|r| r.0).sum::<f32>() / same.len().max(1) as f32;
    let other_loss = rows.iter().filter(|r| !r.13).map(|r| r.0).sum::<f32>()
        / (rows.len() - same.len()).max(1) as f32;
    println!(
        "transitions with s' = s exactly: {}/{} ({:.1}%), mean loss {same_loss:.3} (others {other_loss:.3})",
        same.len(),
        rows.len(),
        100.0 * same.len() as f32 / n
    );
    let mut lps: Vec<f32> = rows.iter().map(|r| r.5).collect();
    lps.sort_by(f32::total_cmp);
    let q = |p: f32| lps[((lps.len() - 1) as f32 * p) as usize];
    println!(
        "log pi(a'|s') quantiles: 1% {:.1}  50% {:.1}  99% {:.1}  max {:.1}",
        q(0.01),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    rows.sort_by(|x, y| y.0.total_cmp(&x.0));
    println!("worst rows (in-hand, goal pick/place and present per slot of s and s'):");
    for r in rows.iter().take(15) {
        let flags = |f: &[f32]| -> String {
            (0..objects)
                .map(|i| {
                    let t = &f[i * 6..i * 6 + 6];
                    format!(
                        "{}{}{}{}",
                        if t[2] > 0.5 { 'H' } else { '.' },
                        if t[3] > 0.5 { 'P' } else { '.' },
                        if t[4] > 0.5 { 'B' } else { '.' },
                        if f[objects * 6 + i] > 0.5 { '+' } else { '-' }
                    )
                })
                .collect::<Vec<_>>()
                .join(" ")
        };
        println!(
            "loss {:7.2} q {:6.2}/{:6.2} y {:6.2} Qbar' {:6.2} (batch stats {:6.2}; online {:6.2} / {:6.2}) logpi' {:6.1} |mu'|max {:5.1} r {:5.2} d {} | s {} | s' {} | a {:?}",
            r.0,
            r.1,
            r.2,
            r.3,
            r.4,
            r.6[0],
            r.6[1],
            r.6[2],
            r.5,
            r.7,
            r.8,
            r.9,
            flags(&r.10),
            flags(&r.11),
            r.12.iter()
                .map(|v| (v * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
    }
    Ok(())
}
