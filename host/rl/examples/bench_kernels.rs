//! Times the fused convolution stack on one SAC batch (256 × 6 crops):
//! evaluation forward, training forward, training backward, in CPU time
//! of all threads (GFLOP/s per busy core).
//!
//! Run: `cargo run --release -p explorllm-rl --example bench_kernels -- [THREADS] [scalar]`

use candle_core::{Device, Tensor, Var};
use explorllm_rl::bench::process_cpu_ns;
use explorllm_rl::kernels::geometry::*;
use explorllm_rl::kernels::{BnStats, KernelPath, forward_eval, forward_train};
use rand::{Rng, SeedableRng};
use std::sync::Arc;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let threads: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2);
    let path = if args.next().as_deref() == Some("scalar") {
        KernelPath::Scalar
    } else {
        KernelPath::Auto
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let n = 256 * 6;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let crops: Arc<Vec<u8>> = Arc::new((0..n * CROP_LEN).map(|_| rng.random()).collect());
    let p: Vec<f32> = (0..N_PARAMS).map(|_| rng.random_range(-0.2..0.2)).collect();
    let var = Var::from_vec(p, N_PARAMS, &Device::Cpu)?;
    let w = Tensor::ones((n, FEATURES), candle_core::DType::F32, &Device::Cpu)?;
    let reps = 20;
    pool.install(|| -> anyhow::Result<()> {
        let stats = BnStats::initial();
        // CPU seconds of all threads (moves less than wall time on a loaded machine).
        let cpu = || process_cpu_ns().map_or(0.0, |ns| ns as f64 * 1e-9);
        let t = cpu();
        for _ in 0..reps {
            forward_eval(var.as_tensor(), crops.clone(), n, true, &stats, path)?;
        }
        let eval = (cpu() - t) / reps as f64;
        let (mut fwd, mut bwd) = (0.0, 0.0);
        for _ in 0..reps {
            let t = cpu();
            let (out, _) = forward_train(var.as_tensor(), crops.clone(), n, true, true, path)?;
            let loss = (&out * &w)?.sum_all()?;
            fwd += cpu() - t;
            let t = cpu();
            loss.backward()?;
            bwd += cpu() - t;
        }
        let (fwd, bwd) = (fwd / reps as f64, bwd / reps as f64);
        // Useful multiply-adds per crop: conv1 86 400 + conv2 4 608.
        let macs = n as f64 * (144.0 * 6.0 * 100.0 + 4.0 * 12.0 * 96.0);
        println!(
            "{{\"crops\":{n},\"threads\":{threads},\"path\":\"{path:?}\",\"eval_ms\":{:.2},\"train_fwd_ms\":{:.2},\"train_bwd_ms\":{:.2},\"eval_gflops\":{:.1}}}",
            eval * 1e3,
            fwd * 1e3,
            bwd * 1e3,
            2.0 * macs / eval / 1e9
        );
        Ok(())
    })
}
