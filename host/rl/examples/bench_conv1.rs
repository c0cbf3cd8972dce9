//! Times the first convolution's two hot loops alone (forward and weight
//! gradient, SIMD path) on one SAC batch of crops, 20 times over, in CPU
//! time of one thread. Compare `gflops` with `peak_flops 1`: it says how
//! close the loops come to the FMA peak (garbage positions included, so the
//! useful rate is 144/176 of it).
//!
//! Run: `cargo run --release -p explorllm-rl --example bench_conv1`

use explorllm_rl::bench::process_cpu_ns;
use explorllm_rl::kernels::conv1::{self, Conv1Plan, KernelPath};
use explorllm_rl::kernels::geometry::*;
use rand::{Rng, SeedableRng};

fn main() {
    let n = 256 * 6;
    let reps = 20;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let crops: Vec<u8> = (0..n * CROP_LEN).map(|_| rng.random()).collect();
    let w: Vec<f32> = (0..C1 * TAPS1)
        .map(|_| rng.random_range(-0.1..0.1))
        .collect();
    let plan = Conv1Plan::new(&w, &[0.1; C1]);
    let mut planes = vec![0.0f32; PLANES * PLANE];
    let mut z = vec![0.0f32; C1 * P1];
    let mut lanes = vec![0.0f32; C1 * TAPS1 * conv1::LANES];
    let cpu_ms = || process_cpu_ns().map_or(f64::NAN, |ns| ns as f64 * 1e-6);
    let mut check = 0.0f32;
    let expand = |planes: &mut [f32], i: usize| {
        let i = i % n;
        phase_u8_to_planes(&crops[i * CROP_LEN..(i + 1) * CROP_LEN], planes);
    };
    let t0 = cpu_ms();
    for i in 0..n * reps {
        expand(&mut planes, i);
    }
    let t1 = cpu_ms();
    for i in 0..n * reps {
        expand(&mut planes, i);
        conv1::forward(&plan, &planes, &mut z, KernelPath::Auto);
        check += z[5];
    }
    let t2 = cpu_ms();
    for i in 0..n * reps {
        expand(&mut planes, i);
        conv1::weight_grad(&plan, &planes, &z, &mut lanes, KernelPath::Auto);
    }
    let t3 = cpu_ms();
    check += lanes[3];
    let flop = (reps * n * C1 * P1 * TAPS1 * 2) as f64;
    let (expand_ms, fwd_ms, wg_ms) = (t1 - t0, t2 - t1 - (t1 - t0), t3 - t2 - (t1 - t0));
    println!(
        "{{\"crops\":{n},\"reps\":{reps},\"expand_ms_per_batch\":{:.2},\"forward_ms_per_batch\":{:.2},\"forward_gflops\":{:.1},\"weight_grad_ms_per_batch\":{:.2},\"weight_grad_gflops\":{:.1},\"check\":{check}}}",
        expand_ms / reps as f64,
        fwd_ms / reps as f64,
        flop / fwd_ms / 1e6,
        wg_ms / reps as f64,
        flop / wg_ms / 1e6,
    );
}
