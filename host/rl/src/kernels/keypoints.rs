//! Spatial soft-argmax keypoints of each crop, as a candle custom op (not
//! the paper's network; [`SacConfig::crop_keypoints`](crate::SacConfig::crop_keypoints)).
//!
//! A convolution of its own with the first layer's shape (4→6, k5, s2, so
//! the same kernels of [`super::conv1`]) maps a crop to six 12 × 12 maps
//! `z`; each map becomes a distribution over its positions, `s = softmax(β z)`
//! with a learned inverse temperature β per map, and the op returns the
//! expected position `(Σ s·u, Σ s·v)` of each: 12 numbers per crop, in the
//! map's grid coordinates (−1 at the first column or row, +1 at the last;
//! `u` runs with the crop's x, `v` with its y). This is the spatial softmax
//! of Levine, Finn, Darrell and Abbeel ("End-to-End Training of Deep
//! Visuomotor Policies", JMLR 2016) and of deep spatial autoencoders (Finn
//! et al., ICRA 2016): features that *are* image positions, where a
//! max-pooled stack keeps which strokes a crop shows but little of where.
//! There is no batch norm, so training and evaluation compute the same.
//!
//! Parameters, one flat vector of [`N_KP_PARAMS`]: the weight `[6][4][5][5]`
//! (PyTorch order), the bias `[6]`, `ln β` `[6]`. Work is split in chunks
//! of [`CHUNK`] crops and every sum is taken in a fixed order, so results
//! do not depend on the number of threads.

use super::conv1::{self, Conv1Plan, KernelPath};
use super::geometry::*;
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// Keypoints per crop (one per map of the op's convolution).
pub const KEYPOINTS: usize = C1;
/// Output values per crop: `(x, y)` per keypoint, `[x₀, y₀, x₁, y₁, …]`.
pub const KP_FEATURES: usize = 2 * KEYPOINTS;
/// Offset of the convolution's weight `[6][4][5][5]`.
pub const KP_OFF_W: usize = 0;
/// Offset of the convolution's bias `[6]`.
pub const KP_OFF_B: usize = KP_OFF_W + C1 * TAPS1;
/// Offset of `ln β` per map `[6]`.
pub const KP_OFF_LOG_BETA: usize = KP_OFF_B + C1;
/// Length of the flat parameter vector (612).
pub const N_KP_PARAMS: usize = KP_OFF_LOG_BETA + C1;
/// Initial inverse temperature. At the stack's initial weights (`U(±0.1)`
/// over 100 taps of inputs in `[0, 1]`) a map's values differ by a few
/// tenths between table and letter; β = 10 turns that into a softmax that
/// already prefers the letter, where β = 1 would be nearly flat over the
/// 144 positions and its keypoints all at the centre.
pub const KP_BETA_INIT: f32 = 10.0;

/// Grid coordinate of column or row `i` of the 12 × 12 map: −1 … +1.
#[inline(always)]
fn grid(i: usize) -> f32 {
    (i as f32 - 5.5) / 5.5
}

/// `(u, v)` of flattened position `p` (valid positions only).
#[inline(always)]
fn uv(p: usize) -> (f32, f32) {
    (grid(p % PH), grid(p / PH))
}

/// The initial parameters: weight and bias `U(±1/√100)` as PyTorch's
/// `Conv2d`, drawn with `uniform(len, bound)`, and `ln β` at
/// [`KP_BETA_INIT`].
pub fn init_params(mut uniform: impl FnMut(usize, f32) -> Vec<f32>) -> Vec<f32> {
    let bound = 1.0 / (TAPS1 as f32).sqrt();
    let mut p = vec![0.0f32; N_KP_PARAMS];
    p[KP_OFF_W..KP_OFF_B].copy_from_slice(&uniform(C1 * TAPS1, bound));
    p[KP_OFF_B..KP_OFF_LOG_BETA].copy_from_slice(&uniform(C1, bound));
    p[KP_OFF_LOG_BETA..].fill(KP_BETA_INIT.ln());
    p
}

/// What the backward pass needs from a training forward.
struct Saved {
    plan: Conv1Plan,
    beta: [f32; C1],
    /// The convolution's output per crop, `[6][176]`.
    z: Vec<f32>,
    /// The keypoints per crop, `[12]`.
    out: Vec<f32>,
}

/// The op: crops in, keypoints out; the tensor it is applied to holds the
/// parameters.
struct KeypointOp {
    crops: Arc<Vec<u8>>,
    n: usize,
    path: KernelPath,
    keep: bool,
    saved: Arc<Mutex<Option<Saved>>>,
}

/// The softmax of `β z` over the valid positions of one map, written to
/// `s` (zero at garbage positions).
#[inline(always)]
fn softmax_map(z: &[f32], beta: f32, s: &mut [f32]) {
    let mut m = f32::NEG_INFINITY;
    for p in 0..P1 {
        if valid_p1(p) {
            m = m.max(beta * z[p]);
        }
    }
    let mut sum = 0.0f32;
    for p in 0..P1 {
        let e = if valid_p1(p) {
            (beta * z[p] - m).exp()
        } else {
            0.0
        };
        s[p] = e;
        sum += e;
    }
    let inv = 1.0 / sum;
    for v in s.iter_mut() {
        *v *= inv;
    }
}

fn plan_of(params: &[f32]) -> (Conv1Plan, [f32; C1]) {
    let plan = Conv1Plan::new(
        &params[KP_OFF_W..KP_OFF_B],
        &params[KP_OFF_B..KP_OFF_LOG_BETA],
    );
    let mut beta = [0.0f32; C1];
    for (b, l) in beta.iter_mut().zip(&params[KP_OFF_LOG_BETA..]) {
        *b = l.exp();
    }
    (plan, beta)
}

impl KeypointOp {
    fn run(&self, plan: Conv1Plan, beta: [f32; C1]) -> Vec<f32> {
        let n = self.n;
        let mut out = vec![0.0f32; n * KP_FEATURES];
        let mut z_all = if self.keep {
            vec![0.0f32; n * C1 * P1]
        } else {
            Vec::new()
        };
        let keep = self.keep;
        let z_chunks: Vec<Option<&mut [f32]>> = if keep {
            z_all.chunks_mut(CHUNK * C1 * P1).map(Some).collect()
        } else {
            (0..n.div_ceil(CHUNK)).map(|_| None).collect()
        };
        out.par_chunks_mut(CHUNK * KP_FEATURES)
            .zip(z_chunks)
            .enumerate()
            .for_each(|(ci, (out, mut zc))| {
                with_simd(
                    #[inline(always)]
                    || {
                        let mut planes = [0.0f32; PLANES * PLANE];
                        let mut local = [0.0f32; C1 * P1];
                        let mut s = [0.0f32; P1];
                        for j in 0..out.len() / KP_FEATURES {
                            let i = ci * CHUNK + j;
                            phase_u8_to_planes(
                                &self.crops[i * CROP_LEN..(i + 1) * CROP_LEN],
                                &mut planes,
                            );
                            let z: &mut [f32] = match zc.as_deref_mut() {
                                Some(zc) => &mut zc[j * C1 * P1..(j + 1) * C1 * P1],
                                None => &mut local,
                            };
                            conv1::forward(&plan, &planes, z, self.path);
                            for c in 0..C1 {
                                softmax_map(&z[c * P1..(c + 1) * P1], beta[c], &mut s);
                                let (mut x, mut y) = (0.0f32, 0.0f32);
                                for p in 0..P1 {
                                    if s[p] != 0.0 {
                                        let (u, v) = uv(p);
                                        x += s[p] * u;
                                        y += s[p] * v;
                                    }
                                }
                                out[j * KP_FEATURES + 2 * c] = x;
                                out[j * KP_FEATURES + 2 * c + 1] = y;
                            }
                        }
                    },
                )
            });
        if keep {
            *self.saved.lock().expect("saved state lock") = Some(Saved {
                plan,
                beta,
                z: z_all,
                out: out.clone(),
            });
        }
        out
    }
}

/// Per-chunk partial sums of the backward pass.
#[derive(Default)]
struct ChunkGrad {
    dw: Vec<f32>,
    db: [f32; C1],
    dlog_beta: [f64; C1],
}

fn backward(saved: &Saved, crops: &[u8], n: usize, g: &[f32], path: KernelPath) -> Vec<f32> {
    let Saved { plan, beta, z, out } = saved;
    let parts: Vec<ChunkGrad> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|ci| {
            with_simd(
                #[inline(always)]
                || {
                    let mut part = ChunkGrad::default();
                    let mut lanes = vec![0.0f32; C1 * TAPS1 * conv1::LANES];
                    let mut planes = [0.0f32; PLANES * PLANE];
                    let mut dz = [0.0f32; C1 * P1];
                    let mut s = [0.0f32; P1];
                    let mut db = [0.0f32; C1];
                    for i in ci * CHUNK..((ci + 1) * CHUNK).min(n) {
                        let zi = &z[i * C1 * P1..(i + 1) * C1 * P1];
                        for c in 0..C1 {
                            let (gx, gy) =
                                (g[i * KP_FEATURES + 2 * c], g[i * KP_FEATURES + 2 * c + 1]);
                            let (x, y) = (
                                out[i * KP_FEATURES + 2 * c],
                                out[i * KP_FEATURES + 2 * c + 1],
                            );
                            let zc = &zi[c * P1..(c + 1) * P1];
                            softmax_map(zc, beta[c], &mut s);
                            // ∂L/∂t_p = s_p·a_p with t = β z and
                            // a_p = (u_p − x)·gx + (v_p − y)·gy.
                            let mut dbeta = 0.0f32;
                            let d = &mut dz[c * P1..(c + 1) * P1];
                            for p in 0..P1 {
                                if s[p] == 0.0 {
                                    d[p] = 0.0;
                                    continue;
                                }
                                let (u, v) = uv(p);
                                let dt = s[p] * ((u - x) * gx + (v - y) * gy);
                                dbeta += dt * zc[p];
                                d[p] = beta[c] * dt;
                                db[c] += d[p];
                            }
                            // ∂L/∂ln β = β · ∂L/∂β.
                            part.dlog_beta[c] += f64::from(beta[c] * dbeta);
                        }
                        phase_u8_to_planes(&crops[i * CROP_LEN..(i + 1) * CROP_LEN], &mut planes);
                        conv1::weight_grad(plan, &planes, &dz, &mut lanes, path);
                    }
                    part.dw = conv1::reduce_lanes(&lanes);
                    part.db = db;
                    part
                },
            )
        })
        .collect();
    let mut grad = vec![0.0f64; N_KP_PARAMS];
    for part in &parts {
        for (k, v) in part.dw.iter().enumerate() {
            grad[KP_OFF_W + k] += f64::from(*v);
        }
        for c in 0..C1 {
            grad[KP_OFF_B + c] += f64::from(part.db[c]);
            grad[KP_OFF_LOG_BETA + c] += part.dlog_beta[c];
        }
    }
    grad.into_iter().map(|v| v as f32).collect()
}

impl CustomOp1 for KeypointOp {
    fn name(&self) -> &'static str {
        "explorllm-crop-keypoints"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let params = super::op_inputs(
            "the keypoint op",
            storage,
            layout,
            N_KP_PARAMS,
            &self.crops,
            self.n,
        )?;
        let (plan, beta) = plan_of(params);
        let out = self.run(plan, beta);
        Ok((CpuStorage::F32(out), Shape::from((self.n, KP_FEATURES))))
    }

    fn bwd(
        &self,
        arg: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        let saved = self.saved.lock().expect("saved state lock").take();
        let Some(saved) = saved else {
            candle_core::bail!("keypoint backward without a saved training forward (run twice?)");
        };
        let g = grad_res.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let grad = backward(&saved, &self.crops, self.n, &g, self.path);
        Ok(Some(Tensor::from_vec(grad, N_KP_PARAMS, arg.device())?))
    }
}

/// The keypoints `[n, 12]` of `n` crops (stored phase order, u8, as the
/// replay buffer keeps them); with `track_grad` a backward pass reaches
/// `params`.
pub fn forward(
    params: &Tensor,
    crops: Arc<Vec<u8>>,
    n: usize,
    track_grad: bool,
    path: KernelPath,
) -> candle_core::Result<Tensor> {
    let op = KeypointOp {
        crops,
        n,
        path,
        keep: track_grad,
        saved: Arc::new(Mutex::new(None)),
    };
    if track_grad {
        params.apply_op1(op)
    } else {
        params.apply_op1_no_bwd(&op)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_crops(n: usize, rng: &mut ChaCha8Rng) -> Vec<u8> {
        (0..n * CROP_LEN).map(|_| rng.random::<u8>()).collect()
    }

    fn params(rng: &mut ChaCha8Rng) -> Vec<f32> {
        let mut p = init_params(|len, b| (0..len).map(|_| rng.random_range(-b..b)).collect());
        // Temperatures of their own per map, so that each enters the test.
        for c in 0..C1 {
            p[KP_OFF_LOG_BETA + c] = 1.0 + 0.3 * c as f32;
        }
        p
    }

    /// L = Σ w·keypoints for fixed random w.
    fn loss(p: &[f32], crops: &Arc<Vec<u8>>, n: usize, w: &[f32]) -> f64 {
        let t = Tensor::from_vec(p.to_vec(), N_KP_PARAMS, &Device::Cpu).unwrap();
        let k = forward(&t, crops.clone(), n, false, KernelPath::Scalar)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        k.iter().zip(w).map(|(a, b)| f64::from(a * b)).sum()
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 20; // two chunks, the second partial
        let crops = Arc::new(random_crops(n, &mut rng));
        let p = params(&mut rng);
        let w: Vec<f32> = (0..n * KP_FEATURES)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let var = Var::from_vec(p.clone(), N_KP_PARAMS, &Device::Cpu).unwrap();
        let k = forward(var.as_tensor(), crops.clone(), n, true, KernelPath::Scalar).unwrap();
        let wt = Tensor::from_vec(w.clone(), (n, KP_FEATURES), &Device::Cpu).unwrap();
        let store = (k * wt).unwrap().sum_all().unwrap().backward().unwrap();
        let grad = store
            .get(var.as_tensor())
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        // Every bias and temperature, and a spread of weights.
        let mut idx: Vec<usize> = (KP_OFF_B..N_KP_PARAMS).collect();
        idx.extend((0..C1 * TAPS1).step_by(37));
        for i in idx {
            let h = 1e-2f32;
            let mut up = p.clone();
            up[i] += h;
            let mut dn = p.clone();
            dn[i] -= h;
            let fd = (loss(&up, &crops, n, &w) - loss(&dn, &crops, n, &w)) / f64::from(2.0 * h);
            let an = f64::from(grad[i]);
            let tol = 2e-2 * fd.abs().max(an.abs()).max(1e-2);
            assert!(
                (fd - an).abs() <= tol,
                "parameter {i}: finite difference {fd}, backward {an}"
            );
        }
    }

    #[test]
    fn simd_path_matches_scalar() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 40;
        let crops = Arc::new(random_crops(n, &mut rng));
        let p = params(&mut rng);
        let run = |path| {
            let var = Var::from_vec(p.clone(), N_KP_PARAMS, &Device::Cpu).unwrap();
            let k = forward(var.as_tensor(), crops.clone(), n, true, path).unwrap();
            let kv = k.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let g = k.sum_all().unwrap().backward().unwrap();
            let gv = g.get(var.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
            (kv, gv)
        };
        let (ka, ga) = run(KernelPath::Auto);
        let (ks, gs) = run(KernelPath::Scalar);
        for (a, b) in ka.iter().zip(&ks) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
        for (a, b) in ga.iter().zip(&gs) {
            assert!(
                (a - b).abs() <= 1e-3 * a.abs().max(b.abs()).max(1.0),
                "{a} vs {b}"
            );
        }
    }

    #[test]
    fn a_keypoint_finds_a_bright_patch() {
        // One map that sums the red channel, sharp temperature: its keypoint
        // is the patch's position in grid coordinates.
        let mut p = vec![0.0f32; N_KP_PARAMS];
        for ky in 0..K1 {
            for kx in 0..K1 {
                p[KP_OFF_W + ky * K1 + kx] = 1.0; // map 0, channel 0 (red)
            }
        }
        p[KP_OFF_LOG_BETA..].fill(3.0f32.ln());
        // A bright 5 × 5 red patch whose top-left corner is at crop (x 16, y 4):
        // exactly the window of map position (ox 8, oy 2).
        let mut hwc = vec![0.0f32; CROP_LEN];
        for y in 4..9 {
            for x in 16..21 {
                hwc[(y * CROP + x) * IN_C] = 1.0;
            }
        }
        let mut crop = vec![0u8; CROP_LEN];
        crop_to_phase_u8(&hwc, &mut crop);
        let t = Tensor::from_vec(p, N_KP_PARAMS, &Device::Cpu).unwrap();
        let k = forward(&t, Arc::new(crop), 1, false, KernelPath::Auto)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert!(
            (k[0] - grid(8)).abs() < 0.05,
            "x {} against {}",
            k[0],
            grid(8)
        );
        assert!(
            (k[1] - grid(2)).abs() < 0.05,
            "y {} against {}",
            k[1],
            grid(2)
        );
    }
}
