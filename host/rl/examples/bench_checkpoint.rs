//! Times SAC updates from a training checkpoint (its networks, optimiser
//! state and replay buffer) and counts the subnormal floats in its
//! parameters: a check for updates that grow slower as training goes on.
//!
//! With `ftz` the threads flush subnormal results and inputs to zero
//! (x86 MXCSR FTZ and DAZ), to see whether subnormal arithmetic is what
//! costs the time.
//!
//! Run: `cargo run --release -p explorllm-rl --example bench_checkpoint -- RUN/checkpoints/final [UPDATES] [ftz]`

use anyhow::{Context, Result};
use explorllm_rl::checkpoint;
use explorllm_rl::params::ParamSet;
use std::path::PathBuf;
use std::time::Instant;

/// Sets FTZ (bit 15) and DAZ (bit 6) in this thread's MXCSR.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
fn flush_subnormals() {
    let mut csr: u32 = 0;
    // SAFETY: stmxcsr/ldmxcsr only read and write this thread's SSE control
    // register through a valid pointer to a local.
    unsafe {
        std::arch::asm!("stmxcsr [{}]", in(reg) &mut csr, options(nostack));
        csr |= (1 << 15) | (1 << 6);
        std::arch::asm!("ldmxcsr [{}]", in(reg) &csr, options(nostack));
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn flush_subnormals() {}

/// `(subnormal, zero, total)` over a parameter set.
fn census(set: &ParamSet) -> Result<(usize, usize, usize)> {
    let (mut sub, mut zero, mut total) = (0, 0, 0);
    for (_, var) in set.entries() {
        let v: Vec<f32> = var.as_tensor().flatten_all()?.to_vec1()?;
        sub += v.iter().filter(|x| x.is_subnormal()).count();
        zero += v.iter().filter(|x| **x == 0.0).count();
        total += v.len();
    }
    Ok((sub, zero, total))
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .context("usage: bench_checkpoint CHECKPOINT_DIR [UPDATES] [ftz]")?,
    );
    let updates: usize = args
        .next()
        .map_or(Ok(40), |s| s.parse())
        .context("UPDATES must be a whole number (give it before `ftz`)")?;
    anyhow::ensure!(updates > 0, "UPDATES must be at least 1");
    let ftz = args.next().as_deref() == Some("ftz");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .start_handler(move |_| {
            if ftz {
                flush_subnormals()
            }
        })
        .build()?;
    if ftz {
        flush_subnormals();
    }
    let bytes = std::fs::read(dir.join("learner.bin"))
        .with_context(|| format!("reading {}/learner.bin", dir.display()))?;
    let mut sac = checkpoint::from_bytes(&bytes)?;
    drop(bytes);
    for (name, set) in [
        ("actor", sac.actor_parameters()),
        ("critic", sac.critic_parameters()),
        ("target", sac.target_parameters()),
    ] {
        let (sub, zero, total) = census(set)?;
        println!("{name}: {total} parameters, {sub} subnormal, {zero} zero");
    }
    let mut ms = pool.install(|| -> Result<Vec<f64>> {
        let mut ms = Vec::with_capacity(updates);
        for _ in 0..updates {
            let t = Instant::now();
            sac.train(1)?;
            ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        Ok(ms)
    })?;
    ms.sort_by(f64::total_cmp);
    println!(
        "{{\"checkpoint\":{:?},\"ftz\":{ftz},\"updates\":{updates},\"median_ms\":{:.2},\"p10_ms\":{:.2},\"p90_ms\":{:.2}}}",
        dir.display().to_string(),
        ms[ms.len() / 2],
        ms[ms.len() / 10],
        ms[ms.len() * 9 / 10]
    );
    Ok(())
}
