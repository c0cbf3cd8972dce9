//! Measures this CPU's f32 FMA peak per thread (AVX2 + FMA through `pulp`,
//! 12 independent accumulators, no memory traffic), the yardstick for the
//! kernels' share of peak.
//!
//! Run: `cargo run --release -p explorllm-rl --example peak_flops -- [THREADS]`

use explorllm_rl::bench::process_cpu_ns;
use pulp::{Simd, f32x8};
use rayon::prelude::*;
use std::time::Instant;

struct Fma {
    simd: pulp::x86::V3,
    iters: usize,
}

impl pulp::NullaryFnOnce for Fma {
    type Output = f32;
    #[inline(always)]
    fn call(self) -> f32 {
        let s = self.simd;
        let mut acc = [s.splat_f32x8(0.0); 12];
        let a = s.splat_f32x8(0.999_999);
        let b = s.splat_f32x8(1e-7);
        for _ in 0..self.iters {
            for v in acc.iter_mut() {
                *v = s.mul_add_f32x8(*v, a, b);
            }
        }
        let mut t: f32x8 = acc[0];
        for v in &acc[1..] {
            t = s.add_f32x8(t, *v);
        }
        s.reduce_sum_f32s(t)
    }
}

fn main() -> anyhow::Result<()> {
    let threads: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2);
    let simd =
        pulp::x86::V3::try_new().ok_or_else(|| anyhow::anyhow!("this CPU has no AVX2/FMA"))?;
    let iters = 50_000_000;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let cpu0 = process_cpu_ns().map_or(f64::NAN, |ns| ns as f64 * 1e-9);
    let t = Instant::now();
    let sum: f32 = pool.install(|| {
        (0..threads)
            .into_par_iter()
            .map(|_| simd.vectorize(Fma { simd, iters }))
            .sum()
    });
    let dt = t.elapsed().as_secs_f64();
    let cpu = process_cpu_ns().map_or(f64::NAN, |ns| ns as f64 * 1e-9 - cpu0);
    let flops = threads as f64 * iters as f64 * 12.0 * 8.0 * 2.0;
    // Per CPU second: the rate of a core this process had to itself.
    println!(
        "{{\"threads\":{threads},\"gflops\":{:.1},\"gflops_per_cpu_s\":{:.1},\"check\":{sum}}}",
        flops / dt / 1e9,
        flops / cpu / 1e9
    );
    Ok(())
}
