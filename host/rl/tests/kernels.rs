//! The fused convolution-stack kernel against candle's stock ops (values
//! and gradients) and against finite differences; SIMD against scalar.

use anyhow::Result;
use candle_core::{D, Device, Tensor, Var};
use explorllm_rl::kernels::geometry::*;
use explorllm_rl::kernels::{BnStats, KernelPath, forward_eval, forward_train};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

fn random_case(n: usize, seed: u64) -> (Vec<u8>, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let crops: Vec<u8> = (0..n * CROP_LEN).map(|_| rng.random()).collect();
    // Some saturated regions, as real crops have.
    let crops: Vec<u8> = crops
        .into_iter()
        .enumerate()
        .map(|(i, v)| if (i / 97) % 5 == 0 { 0 } else { v })
        .collect();
    let mut p: Vec<f32> = (0..N_PARAMS).map(|_| rng.random_range(-0.3..0.3)).collect();
    // Some negative scales: pooling must then keep each window's minimum.
    for c in 0..C1 {
        let g: f32 = rng.random_range(0.5..1.5);
        p[OFF_G1 + c] = if c % 3 == 1 { -g } else { g };
    }
    for c in 0..C2 {
        p[OFF_G2 + c] = rng.random_range(0.5..1.5);
    }
    (crops, p)
}

/// Batch norm with batch statistics (PyTorch training mode) from stock ops.
fn bn_train(z: &Tensor, g: &Tensor, b: &Tensor) -> Result<Tensor> {
    let c = z.dim(1)?;
    let mean = z.mean_keepdim(0)?.mean_keepdim(2)?.mean_keepdim(3)?;
    let d = z.broadcast_sub(&mean)?;
    let var = d.sqr()?.mean_keepdim(0)?.mean_keepdim(2)?.mean_keepdim(3)?;
    let xh = d.broadcast_div(&(var + BN_EPS)?.sqrt()?)?;
    Ok(xh
        .broadcast_mul(&g.reshape((1, c, 1, 1))?)?
        .broadcast_add(&b.reshape((1, c, 1, 1))?)?)
}

fn bn_eval(z: &Tensor, g: &Tensor, b: &Tensor, mean: &[f32], var: &[f32]) -> Result<Tensor> {
    let c = z.dim(1)?;
    let dev = &Device::Cpu;
    let m = Tensor::from_slice(mean, (1, c, 1, 1), dev)?;
    let v = Tensor::from_slice(var, (1, c, 1, 1), dev)?;
    let xh = z.broadcast_sub(&m)?.broadcast_div(&(v + BN_EPS)?.sqrt()?)?;
    Ok(xh
        .broadcast_mul(&g.reshape((1, c, 1, 1))?)?
        .broadcast_add(&b.reshape((1, c, 1, 1))?)?)
}

/// 2 × 2 max-pool from reshape + max. candle 0.11's `max_pool2d` backward
/// scales the gradient by the fraction of maxima in the window (1/4 for a
/// unique maximum) instead of routing it whole, so it cannot be the reference.
fn max_pool2(x: &Tensor) -> Result<Tensor> {
    let (n, c, h, w) = x.dims4()?;
    Ok(x.reshape((n, c, h / 2, 2, w / 2, 2))?.max(5)?.max(3)?)
}

/// The stack from candle's stock ops: conv2d, batch norm, relu, max-pool;
/// without the final pool (`pool = false`) the second layer's `[12][2][2]`
/// map flattened.
fn reference(
    params: &Tensor,
    crops: &[u8],
    n: usize,
    eval: Option<&BnStats>,
    pool: bool,
) -> Result<Tensor> {
    let dev = &Device::Cpu;
    let x = Tensor::from_vec(
        crops
            .iter()
            .map(|&v| f32::from(v) / 255.0)
            .collect::<Vec<_>>(),
        (n, CROP, CROP, IN_C),
        dev,
    )?
    .permute((0, 3, 1, 2))?
    .contiguous()?;
    let w1 = params
        .narrow(0, OFF_W1, C1 * TAPS1)?
        .reshape((C1, IN_C, K1, K1))?;
    let b1 = params.narrow(0, OFF_B1, C1)?;
    let g1 = params.narrow(0, OFF_G1, C1)?;
    let be1 = params.narrow(0, OFF_BE1, C1)?;
    let w2 = params
        .narrow(0, OFF_W2, C2 * TAPS2)?
        .reshape((C2, C1, K2, K2))?;
    let b2 = params.narrow(0, OFF_B2, C2)?;
    let g2 = params.narrow(0, OFF_G2, C2)?;
    let be2 = params.narrow(0, OFF_BE2, C2)?;
    let z1 = x
        .conv2d(&w1, 0, 2, 1, 1)?
        .broadcast_add(&b1.reshape((1, C1, 1, 1))?)?;
    let y1 = match eval {
        None => bn_train(&z1, &g1, &be1)?,
        Some(s) => bn_eval(&z1, &g1, &be1, &s.mean1, &s.var1)?,
    };
    let m1 = max_pool2(&y1.relu()?)?;
    let z2 = m1
        .conv2d(&w2, 0, 2, 1, 1)?
        .broadcast_add(&b2.reshape((1, C2, 1, 1))?)?;
    let y2 = match eval {
        None => bn_train(&z2, &g2, &be2)?,
        Some(s) => bn_eval(&z2, &g2, &be2, &s.mean2, &s.var2)?,
    };
    if pool {
        Ok(max_pool2(&y2.relu()?)?.reshape((n, FEATURES))?)
    } else {
        Ok(y2.relu()?.reshape((n, FEATURES_UNPOOLED))?)
    }
}

fn width(pool: bool) -> usize {
    features(pool)
}

/// The op reads crops in the stored phase-plane order.
fn to_phase(hwc: &[u8]) -> Arc<Vec<u8>> {
    let mut out = vec![0u8; hwc.len()];
    for (s, d) in hwc
        .chunks_exact(CROP_LEN)
        .zip(out.chunks_exact_mut(CROP_LEN))
    {
        hwc_u8_to_phase_u8(s, d);
    }
    Arc::new(out)
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn train_forward_and_gradient_match_stock_candle_ops() -> Result<()> {
    for pool in [true, false] {
        train_matches_stock_ops(pool)?;
    }
    Ok(())
}

fn train_matches_stock_ops(pool: bool) -> Result<()> {
    let n = 37; // not a multiple of the chunk size
    let (crops, p) = random_case(n, 1);
    let dev = &Device::Cpu;
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let weights: Vec<f32> = (0..n * width(pool))
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let wt = Tensor::from_vec(weights, (n, width(pool)), dev)?;
    let phase = to_phase(&crops);

    let pv = Var::from_vec(p.clone(), N_PARAMS, dev)?;
    let r = reference(pv.as_tensor(), &crops, n, None, pool)?;
    let rg = (&r * &wt)?.sum_all()?.backward()?;
    let r_grad = rg
        .get(pv.as_tensor())
        .expect("reference gradient")
        .to_vec1::<f32>()?;

    for path in [KernelPath::Scalar, KernelPath::Auto] {
        let kv = Var::from_vec(p.clone(), N_PARAMS, dev)?;
        let (out, stats) = forward_train(kv.as_tensor(), phase.clone(), n, pool, true, path)?;
        assert_eq!(out.dims(), [n, width(pool)]);
        let d = max_abs_diff(&out.flatten_all()?.to_vec1()?, &r.flatten_all()?.to_vec1()?);
        assert!(
            d < 1e-4,
            "{path:?}, pool {pool}: forward differs from stock ops by {d}"
        );
        assert_eq!(stats.n1, n * 144);
        let kg = (&out * &wt)?.sum_all()?.backward()?;
        let k_grad = kg
            .get(kv.as_tensor())
            .expect("kernel gradient")
            .to_vec1::<f32>()?;
        let scale = r_grad.iter().map(|v| v.abs()).fold(0.0, f32::max);
        let d = max_abs_diff(&k_grad, &r_grad);
        if d >= 1e-3 * scale.max(1.0) {
            for (name, a, b) in [
                ("w1", OFF_W1, OFF_B1),
                ("b1", OFF_B1, OFF_G1),
                ("g1", OFF_G1, OFF_BE1),
                ("be1", OFF_BE1, OFF_W2),
                ("w2", OFF_W2, OFF_B2),
                ("b2", OFF_B2, OFF_G2),
                ("g2", OFF_G2, OFF_BE2),
                ("be2", OFF_BE2, N_PARAMS),
            ] {
                eprintln!(
                    "{name}: {} | {:?} vs {:?}",
                    max_abs_diff(&k_grad[a..b], &r_grad[a..b]),
                    &k_grad[a..a + 3.min(b - a)],
                    &r_grad[a..a + 3.min(b - a)]
                );
            }
        }
        assert!(
            d < 1e-3 * scale.max(1.0),
            "{path:?}, pool {pool}: gradient differs by {d} (scale {scale})"
        );
    }
    Ok(())
}

#[test]
fn eval_forward_matches_stock_candle_ops() -> Result<()> {
    let n = 20;
    let (crops, p) = random_case(n, 3);
    let dev = &Device::Cpu;
    let pt = Tensor::from_vec(p, N_PARAMS, dev)?;
    let mut stats = BnStats::initial();
    for c in 0..C1 {
        stats.mean1[c] = 0.1 * c as f32;
        stats.var1[c] = 0.5 + 0.1 * c as f32;
    }
    for c in 0..C2 {
        stats.mean2[c] = -0.05 * c as f32;
        stats.var2[c] = 0.8 + 0.05 * c as f32;
    }
    let phase = to_phase(&crops);
    for pool in [true, false] {
        let r = reference(&pt, &crops, n, Some(&stats), pool)?;
        for path in [KernelPath::Scalar, KernelPath::Auto] {
            let out = forward_eval(&pt, phase.clone(), n, pool, &stats, path)?;
            let d = max_abs_diff(&out.flatten_all()?.to_vec1()?, &r.flatten_all()?.to_vec1()?);
            assert!(
                d < 1e-4,
                "{path:?}, pool {pool}: eval forward differs by {d}"
            );
        }
    }
    Ok(())
}

/// Central finite differences of the op itself (f32, so a loose tolerance).
#[test]
fn gradient_matches_finite_differences() -> Result<()> {
    for pool in [true, false] {
        finite_differences(pool)?;
    }
    Ok(())
}

fn finite_differences(pool: bool) -> Result<()> {
    let n = 6;
    let (crops, p) = random_case(n, 5);
    let crops = Arc::new(crops);
    let dev = &Device::Cpu;
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let weights: Vec<f32> = (0..n * width(pool))
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let wt = Tensor::from_vec(weights, (n, width(pool)), dev)?;
    let loss = |p: &[f32]| -> Result<f64> {
        let t = Tensor::from_vec(p.to_vec(), N_PARAMS, dev)?;
        let (out, _) = forward_train(&t, crops.clone(), n, pool, false, KernelPath::Auto)?;
        let o = out.to_dtype(candle_core::DType::F64)?;
        Ok((o * wt.to_dtype(candle_core::DType::F64)?)?
            .sum_all()?
            .to_scalar::<f64>()?)
    };
    let kv = Var::from_vec(p.clone(), N_PARAMS, dev)?;
    let (out, _) = forward_train(
        kv.as_tensor(),
        crops.clone(),
        n,
        pool,
        true,
        KernelPath::Auto,
    )?;
    let g = (&out * &wt)?
        .sum_all()?
        .backward()?
        .get(kv.as_tensor())
        .expect("grad")
        .to_vec1::<f32>()?;
    // A few entries of every parameter group.
    let probe = [
        OFF_W1,
        OFF_W1 + 317,
        OFF_B1 + 2,
        OFF_G1 + 1,
        OFF_BE1 + 4,
        OFF_W2 + 5,
        OFF_W2 + 999,
        OFF_B2 + 3,
        OFF_G2 + 7,
        OFF_BE2 + 11,
    ];
    let h = 1e-3f32;
    for &i in &probe {
        let mut a = p.clone();
        a[i] += h;
        let mut b = p.clone();
        b[i] -= h;
        let fd = (loss(&a)? - loss(&b)?) / (2.0 * f64::from(h));
        let an = f64::from(g[i]);
        let tol = 3e-2 * fd.abs().max(an.abs()).max(0.05);
        assert!(
            (fd - an).abs() < tol,
            "pool {pool}, param {i}: finite difference {fd}, analytic {an}"
        );
    }
    let _ = D::Minus1;
    Ok(())
}

#[test]
fn results_do_not_depend_on_thread_count() -> Result<()> {
    let n = 70;
    let (crops, p) = random_case(n, 7);
    let crops = Arc::new(crops);
    let run = |threads: usize| -> Result<(Vec<f32>, Vec<f32>)> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        pool.install(|| {
            let dev = &Device::Cpu;
            let kv = Var::from_vec(p.clone(), N_PARAMS, dev)?;
            let (out, _) = forward_train(
                kv.as_tensor(),
                crops.clone(),
                n,
                true,
                true,
                KernelPath::Auto,
            )?;
            let g = out
                .sqr()?
                .sum_all()?
                .backward()?
                .get(kv.as_tensor())
                .expect("grad")
                .to_vec1::<f32>()?;
            Ok((out.flatten_all()?.to_vec1()?, g))
        })
    };
    assert_eq!(run(1)?, run(2)?);
    Ok(())
}
