//! The fused convolution stack as a candle custom op: conv → batch norm →
//! ReLU → max-pool, twice, for every crop of a batch, forward and backward.
//! Without the final pool (`pool = false`) the op returns the second
//! layer's 12 channels at each of its 2 × 2 positions (48 per crop).
//!
//! candle's stock CPU conv2d and elementwise ops are 10–20× slower than
//! PyTorch on these shapes (DESIGN.md §6), so the whole stack is one op over
//! a flat parameter vector (layout in [`super::geometry`]). Work is split in
//! chunks of [`CHUNK`] crops that rayon runs in parallel; every sum is taken
//! in crop order inside a chunk and chunk order across chunks, so results are
//! bit-identical for any number of threads.
//!
//! Batch norm follows PyTorch: training mode normalises with the batch's
//! biased variance and reports the batch mean and variance so that the caller
//! can update its running statistics; evaluation mode uses given running
//! statistics and keeps nothing for a backward pass.

use super::conv1::{self, Conv1Plan, KernelPath};
use super::geometry::*;
use super::scratch::Scratch;
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// Mean and (biased) variance per channel of both batch-norm layers: the
/// statistics of one batch, or running statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct BnStats {
    /// Mean per channel of the first batch norm.
    pub mean1: [f32; C1],
    /// Variance per channel of the first batch norm.
    pub var1: [f32; C1],
    /// Mean per channel of the second batch norm.
    pub mean2: [f32; C2],
    /// Variance per channel of the second batch norm.
    pub var2: [f32; C2],
}

impl BnStats {
    /// PyTorch's initial running statistics: mean 0, variance 1.
    pub fn initial() -> Self {
        BnStats {
            mean1: [0.0; C1],
            var1: [1.0; C1],
            mean2: [0.0; C2],
            var2: [1.0; C2],
        }
    }

    /// PyTorch's running-statistics update from one training batch:
    /// `r ← (1 − m)·r + m·batch`, with the *unbiased* batch variance
    /// (`n / (n − 1)` times the biased one) and momentum [`BN_MOMENTUM`].
    pub fn update_running(&mut self, batch: &BatchStats) {
        let m = BN_MOMENTUM;
        let u1 = batch.n1 as f32 / (batch.n1 as f32 - 1.0).max(1.0);
        let u2 = batch.n2 as f32 / (batch.n2 as f32 - 1.0).max(1.0);
        for c in 0..C1 {
            self.mean1[c] = (1.0 - m) * self.mean1[c] + m * batch.stats.mean1[c];
            self.var1[c] = (1.0 - m) * self.var1[c] + m * batch.stats.var1[c] * u1;
        }
        for c in 0..C2 {
            self.mean2[c] = (1.0 - m) * self.mean2[c] + m * batch.stats.mean2[c];
            self.var2[c] = (1.0 - m) * self.var2[c] + m * batch.stats.var2[c] * u2;
        }
    }

    /// The statistics as one flat vector (means then variances, layer 1 then 2).
    pub fn to_vec(&self) -> Vec<f32> {
        let mut v = Vec::with_capacity(2 * (C1 + C2));
        v.extend_from_slice(&self.mean1);
        v.extend_from_slice(&self.var1);
        v.extend_from_slice(&self.mean2);
        v.extend_from_slice(&self.var2);
        v
    }

    /// Inverse of [`BnStats::to_vec`]; `None` when the length is wrong.
    pub fn from_slice(v: &[f32]) -> Option<Self> {
        if v.len() != 2 * (C1 + C2) {
            return None;
        }
        let mut s = BnStats::initial();
        s.mean1.copy_from_slice(&v[0..C1]);
        s.var1.copy_from_slice(&v[C1..2 * C1]);
        s.mean2.copy_from_slice(&v[2 * C1..2 * C1 + C2]);
        s.var2.copy_from_slice(&v[2 * C1 + C2..]);
        Some(s)
    }
}

/// Statistics of one training batch and the number of values behind each.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchStats {
    /// Batch mean and biased variance.
    pub stats: BnStats,
    /// Values per channel of the first batch norm (crops × 144).
    pub n1: usize,
    /// Values per channel of the second batch norm (crops × 4).
    pub n2: usize,
}

/// Index of tap `t = (c·4 + ky)·4 + kx` of output position `q = oy·2 + ox`
/// of the second convolution inside a crop's pooled `[6][6][6]` map.
fn conv2_index(q: usize, t: usize) -> usize {
    let (oy, ox) = (q / H2, q % H2);
    let c = t / (K2 * K2);
    let ky = (t / K2) % K2;
    let kx = t % K2;
    c * HP1 * HP1 + (2 * oy + ky) * HP1 + 2 * ox + kx
}

/// Lanes of the second convolution's output channels, padded for SIMD.
const C2P: usize = 16;

/// Everything the kernels derive from the flat parameters once per call.
struct Plan {
    conv1: Conv1Plan,
    /// Second conv weights transposed to `[tap][out channel (padded to 16)]`.
    w2t: Vec<f32>,
    /// Second conv weights in PyTorch order `[out channel][tap]`.
    w2: Vec<f32>,
    b2: [f32; C2P],
    g1: [f32; C1],
    g2: [f32; C2],
    be1: [f32; C1],
    be2: [f32; C2],
    idx2: Vec<[u8; TAPS2]>,
    /// Per first-layer channel: whether batch norm keeps each window's
    /// maximum (γ ≥ 0) or its minimum.
    use_max1: [bool; C1],
    path: KernelPath,
}

impl Plan {
    fn new(p: &[f32], path: KernelPath) -> Self {
        let conv1 = Conv1Plan::new(&p[OFF_W1..OFF_B1], &p[OFF_B1..OFF_G1]);
        let mut w2t = vec![0.0; TAPS2 * C2P];
        for co in 0..C2 {
            for t in 0..TAPS2 {
                w2t[t * C2P + co] = p[OFF_W2 + co * TAPS2 + t];
            }
        }
        let mut b2 = [0.0; C2P];
        b2[..C2].copy_from_slice(&p[OFF_B2..OFF_G2]);
        let mut g1 = [0.0; C1];
        g1.copy_from_slice(&p[OFF_G1..OFF_BE1]);
        let mut be1 = [0.0; C1];
        be1.copy_from_slice(&p[OFF_BE1..OFF_W2]);
        let mut g2 = [0.0; C2];
        g2.copy_from_slice(&p[OFF_G2..OFF_BE2]);
        let mut be2 = [0.0; C2];
        be2.copy_from_slice(&p[OFF_BE2..N_PARAMS]);
        let idx2 = (0..Q2)
            .map(|q| {
                let mut a = [0u8; TAPS2];
                for (t, v) in a.iter_mut().enumerate() {
                    *v = conv2_index(q, t) as u8;
                }
                a
            })
            .collect();
        Plan {
            conv1,
            w2t,
            w2: p[OFF_W2..OFF_B2].to_vec(),
            b2,
            g1,
            g2,
            be1,
            be2,
            idx2,
            use_max1: g1.map(|g| g >= 0.0),
            path,
        }
    }
}

/// Per-channel affine form of a batch norm: `y = z·scale + shift`, plus
/// what its backward pass needs.
#[derive(Debug, Clone, Copy)]
struct Affine<const N: usize> {
    mean: [f32; N],
    inv_std: [f32; N],
    scale: [f32; N],
    shift: [f32; N],
}

impl<const N: usize> Affine<N> {
    fn new(mean: &[f32; N], var: &[f32; N], gamma: &[f32; N], beta: &[f32; N]) -> Self {
        let mut a = Affine {
            mean: *mean,
            inv_std: [0.0; N],
            scale: [0.0; N],
            shift: [0.0; N],
        };
        for c in 0..N {
            a.inv_std[c] = (1.0 / (f64::from(var[c]) + BN_EPS).sqrt()) as f32;
            a.scale[c] = gamma[c] * a.inv_std[c];
            a.shift[c] = beta[c] - mean[c] * a.scale[c];
        }
        a
    }
}

/// Pools `z1` (one crop, `[6][176]`) after batch norm: max over each 2 × 2
/// window of `y = z·scale + shift`, then ReLU. Writes the pooled map and the
/// flattened position of each window's maximum.
#[inline(always)]
fn pool1(z1: &[f32], bn: &Affine<C1>, m1: &mut [f32], arg1: &mut [u8]) {
    for c in 0..C1 {
        let z = &z1[c * P1..(c + 1) * P1];
        for py in 0..HP1 {
            for px in 0..HP1 {
                let mut best = f32::NEG_INFINITY;
                let mut arg = 0usize;
                for dy in 0..2 {
                    for dx in 0..2 {
                        let p = (2 * py + dy) * PH + 2 * px + dx;
                        let y = z[p] * bn.scale[c] + bn.shift[c];
                        if y > best {
                            best = y;
                            arg = p;
                        }
                    }
                }
                let o = c * HP1 * HP1 + py * HP1 + px;
                m1[o] = best.max(0.0);
                arg1[o] = arg as u8;
            }
        }
    }
}

/// The extreme of each 2 × 2 window of the raw first-convolution output that
/// survives batch norm, and its position (flattened, as in `z1`). Batch norm
/// is a per-channel affine map, so pooling commutes with it: a positive
/// scale keeps each window's maximum, a negative one its minimum, and the
/// scale has the sign of γ. This lets the training forward pool before the
/// batch statistics are known, while the crop is still in cache. The first
/// extreme in window order wins, as in PyTorch's max-pool.
#[inline(always)]
fn extremes1(z1: &[f32], use_max: &[bool; C1], ext: &mut [f32], arg: &mut [u8]) {
    for c in 0..C1 {
        let z = &z1[c * P1..(c + 1) * P1];
        // Negation is exact: the minimum of z is minus the maximum of −z.
        let sgn = if use_max[c] { 1.0f32 } else { -1.0 };
        for py in 0..HP1 {
            let o = c * HP1 * HP1 + py * HP1;
            for px in 0..HP1 {
                let p0 = 2 * py * PH + 2 * px;
                let (a, b) = (sgn * z[p0], sgn * z[p0 + 1]);
                let (cc, d) = (sgn * z[p0 + PH], sgn * z[p0 + PH + 1]);
                let (m01, i01) = if b > a { (b, p0 + 1) } else { (a, p0) };
                let (m23, i23) = if d > cc {
                    (d, p0 + PH + 1)
                } else {
                    (cc, p0 + PH)
                };
                let (m, i) = if m23 > m01 { (m23, i23) } else { (m01, i01) };
                ext[o + px] = sgn * m;
                arg[o + px] = i as u8;
            }
        }
    }
}

/// The pooled map after batch norm and ReLU from the window extremes of
/// [`extremes1`]; same result as [`pool1`] on the full map.
#[inline(always)]
fn pool1_from_extremes(bn: &Affine<C1>, ext: &[f32], m1: &mut [f32]) {
    for c in 0..C1 {
        let r = c * HP1 * HP1..(c + 1) * HP1 * HP1;
        for (m, &v) in m1[r.clone()].iter_mut().zip(&ext[r]) {
            *m = (v * bn.scale[c] + bn.shift[c]).max(0.0);
        }
    }
}

/// Second convolution of one crop: `z2[co·4 + q]` from the pooled map.
#[inline(always)]
fn conv2_forward(plan: &Plan, m1: &[f32], z2: &mut [f32]) {
    for q in 0..Q2 {
        let mut acc = plan.b2;
        let idx = &plan.idx2[q];
        for t in 0..TAPS2 {
            let v = m1[idx[t] as usize];
            let w = &plan.w2t[t * C2P..(t + 1) * C2P];
            for j in 0..C2P {
                acc[j] += v * w[j];
            }
        }
        for co in 0..C2 {
            z2[co * Q2 + q] = acc[co];
        }
    }
}

/// Second batch norm and ReLU of one crop, every position kept
/// (`out[co·4 + q]`, the layout of `z2`).
#[inline(always)]
fn bn_relu2(z2: &[f32], bn: &Affine<C2>, out: &mut [f32]) {
    for co in 0..C2 {
        for q in 0..Q2 {
            let i = co * Q2 + q;
            out[i] = (z2[i] * bn.scale[co] + bn.shift[co]).max(0.0);
        }
    }
}

/// Second batch norm, ReLU and the final 2 × 2 max-pool of one crop.
#[inline(always)]
fn pool2(z2: &[f32], bn: &Affine<C2>, out: &mut [f32], arg2: &mut [u8]) {
    for co in 0..C2 {
        let mut best = f32::NEG_INFINITY;
        let mut arg = 0;
        for q in 0..Q2 {
            let y = z2[co * Q2 + q] * bn.scale[co] + bn.shift[co];
            if y > best {
                best = y;
                arg = q;
            }
        }
        out[co] = best.max(0.0);
        arg2[co] = arg as u8;
    }
}

/// Adds one crop's sums and sums of squares of the first convolution's
/// output per channel (real positions only), in 8 lanes then in f64.
#[inline(always)]
fn add_stats1(z: &[f32], s: &mut [f64; C1], ss: &mut [f64; C1]) {
    for c in 0..C1 {
        let mut a = [0.0f32; 8];
        let mut b = [0.0f32; 8];
        for (zz, mm) in z[c * P1..(c + 1) * P1]
            .chunks_exact(8)
            .zip(VALID_P1.chunks_exact(8))
        {
            for l in 0..8 {
                let v = zz[l] * mm[l];
                a[l] += v;
                b[l] += v * v;
            }
        }
        s[c] += a.iter().map(|&x| f64::from(x)).sum::<f64>();
        ss[c] += b.iter().map(|&x| f64::from(x)).sum::<f64>();
    }
}

/// Adds one crop's sums and sums of squares of the second convolution's output.
#[inline(always)]
fn add_stats2(z: &[f32], s: &mut [f64; C2], ss: &mut [f64; C2]) {
    for c in 0..C2 {
        for &v in &z[c * Q2..(c + 1) * Q2] {
            let v = f64::from(v);
            s[c] += v;
            ss[c] += v * v;
        }
    }
}

/// Everything a training forward keeps for the backward pass (flat over
/// the batch, crop-major).
struct Saved {
    plan: Plan,
    n: usize,
    /// First-convolution outputs `[n][6][176]`.
    z1: Scratch<f32>,
    /// The kept window extreme of each first pool `[n][216]`.
    zext: Scratch<f32>,
    /// Its position in `z1` `[n][216]`.
    arg1: Scratch<u8>,
    /// First pooled map after batch norm and ReLU `[n][216]`.
    m1: Scratch<f32>,
    /// Second-convolution outputs `[n][12][4]`.
    z2: Scratch<f32>,
    /// The op's output `[n][12]`, or `[n][48]` without the final pool.
    out: Vec<f32>,
    /// Position of each output's maximum in `z2` `[n][12]` (final pool only).
    arg2: Scratch<u8>,
    /// The final pool was applied.
    pool: bool,
    bn1: Affine<C1>,
    bn2: Affine<C2>,
}

/// How the op normalises.
#[derive(Debug, Clone)]
pub enum BnMode {
    /// Batch statistics (training mode).
    Train,
    /// Given running statistics (evaluation mode).
    Eval(BnStats),
}

/// The custom op: input = the flat parameters, output = `[crops, 12]`
/// (`[crops, 48]` without the final pool).
struct ConvStackOp {
    crops: Arc<Vec<u8>>,
    n: usize,
    pool: bool,
    mode: BnMode,
    path: KernelPath,
    keep: bool,
    saved: Arc<Mutex<Option<Saved>>>,
    batch: Arc<Mutex<Option<BatchStats>>>,
}

fn chunk_range(ci: usize, n: usize) -> std::ops::Range<usize> {
    ci * CHUNK..((ci + 1) * CHUNK).min(n)
}

/// Splits `v` into per-chunk pieces of `per_crop` values per crop (`None`
/// for every chunk when `v` is `None`).
fn chunk_views<T>(
    v: Option<&mut [T]>,
    per_crop: usize,
    n_chunks: usize,
) -> impl Iterator<Item = Option<&mut [T]>> {
    let mut it = v.map(|v| v.chunks_mut(CHUNK * per_crop));
    (0..n_chunks).map(move |_| it.as_mut().and_then(|i| i.next()))
}

/// One chunk of stage A (first convolution, its statistics, window extremes).
struct StageA<'a> {
    ci: usize,
    z1: Option<&'a mut [f32]>,
    zext: &'a mut [f32],
    arg1: Option<&'a mut [u8]>,
    s1: [f64; C1],
    ss1: [f64; C1],
}

/// One chunk of stage B (first batch norm and pool, second convolution).
struct StageB<'a> {
    zext: &'a [f32],
    m1: Option<&'a mut [f32]>,
    z2: &'a mut [f32],
    s2: [f64; C2],
    ss2: [f64; C2],
}

impl ConvStackOp {
    /// Features per crop of the output.
    fn width(&self) -> usize {
        features(self.pool)
    }

    fn run_eval(&self, plan: &Plan, stats: &BnStats) -> Vec<f32> {
        let bn1 = Affine::new(&stats.mean1, &stats.var1, &plan.g1, &plan.be1);
        let bn2 = Affine::new(&stats.mean2, &stats.var2, &plan.g2, &plan.be2);
        let width = self.width();
        let mut out = vec![0.0f32; self.n * width];
        out.par_chunks_mut(CHUNK * width)
            .enumerate()
            .for_each(|(ci, out)| {
                with_simd(
                    #[inline(always)]
                    || {
                        let mut planes = [0.0f32; PLANES * PLANE];
                        let mut z1 = [0.0f32; C1 * P1];
                        let mut m1 = [0.0f32; POOL1_LEN];
                        let mut arg1 = [0u8; POOL1_LEN];
                        let mut z2 = [0.0f32; C2 * Q2];
                        let mut arg2 = [0u8; C2];
                        for (j, i) in chunk_range(ci, self.n).enumerate() {
                            phase_u8_to_planes(
                                &self.crops[i * CROP_LEN..(i + 1) * CROP_LEN],
                                &mut planes,
                            );
                            conv1::forward(&plan.conv1, &planes, &mut z1, plan.path);
                            pool1(&z1, &bn1, &mut m1, &mut arg1);
                            conv2_forward(plan, &m1, &mut z2);
                            let out = &mut out[j * width..(j + 1) * width];
                            if self.pool {
                                pool2(&z2, &bn2, out, &mut arg2);
                            } else {
                                bn_relu2(&z2, &bn2, out);
                            }
                        }
                    },
                )
            });
        out
    }

    fn run_train(&self, plan: Plan) -> Vec<f32> {
        let n = self.n;
        let keep = self.keep;
        let n_chunks = n.div_ceil(CHUNK);
        let mut z1 = keep.then(|| Scratch::<f32>::uninit(n * C1 * P1));
        let mut zext = Scratch::<f32>::uninit(n * POOL1_LEN);
        let mut arg1 = keep.then(|| Scratch::<u8>::uninit(n * POOL1_LEN));
        let mut m1 = keep.then(|| Scratch::<f32>::uninit(n * POOL1_LEN));
        let mut z2 = Scratch::<f32>::uninit(n * C2 * Q2);
        // Stage A: first convolution, its statistics and the window extremes.
        let mut stage_a: Vec<StageA> = chunk_views(z1.as_deref_mut(), C1 * P1, n_chunks)
            .zip(zext.chunks_mut(CHUNK * POOL1_LEN))
            .zip(chunk_views(arg1.as_deref_mut(), POOL1_LEN, n_chunks))
            .enumerate()
            .map(|(ci, ((z1, zext), arg1))| StageA {
                ci,
                z1,
                zext,
                arg1,
                s1: [0.0; C1],
                ss1: [0.0; C1],
            })
            .collect();
        stage_a.par_iter_mut().for_each(|c| {
            with_simd(
                #[inline(always)]
                || {
                    let mut planes = [0.0f32; PLANES * PLANE];
                    let mut local = [0.0f32; C1 * P1];
                    let mut local_arg = [0u8; POOL1_LEN];
                    for (j, i) in chunk_range(c.ci, n).enumerate() {
                        phase_u8_to_planes(
                            &self.crops[i * CROP_LEN..(i + 1) * CROP_LEN],
                            &mut planes,
                        );
                        let z: &mut [f32] = match c.z1.as_deref_mut() {
                            Some(z1) => &mut z1[j * C1 * P1..(j + 1) * C1 * P1],
                            None => &mut local,
                        };
                        conv1::forward(&plan.conv1, &planes, z, plan.path);
                        add_stats1(z, &mut c.s1, &mut c.ss1);
                        let w = j * POOL1_LEN..(j + 1) * POOL1_LEN;
                        let arg: &mut [u8] = match c.arg1.as_deref_mut() {
                            Some(a) => &mut a[w.clone()],
                            None => &mut local_arg,
                        };
                        extremes1(z, &plan.use_max1, &mut c.zext[w], arg);
                    }
                },
            )
        });
        let n1 = n * H1 * H1;
        let (mean1, var1) = finish_stats(stage_a.iter().map(|c| (&c.s1, &c.ss1)), n1);
        drop(stage_a);
        let bn1 = Affine::new(&mean1, &var1, &plan.g1, &plan.be1);
        // Stage B: normalise, ReLU, pool, second convolution and its statistics.
        let mut stage_b: Vec<StageB> = zext
            .chunks(CHUNK * POOL1_LEN)
            .zip(chunk_views(m1.as_deref_mut(), POOL1_LEN, n_chunks))
            .zip(z2.chunks_mut(CHUNK * C2 * Q2))
            .map(|((zext, m1), z2)| StageB {
                zext,
                m1,
                z2,
                s2: [0.0; C2],
                ss2: [0.0; C2],
            })
            .collect();
        stage_b.par_iter_mut().for_each(|c| {
            with_simd(
                #[inline(always)]
                || {
                    let mut local = [0.0f32; POOL1_LEN];
                    let crops = c.zext.len() / POOL1_LEN;
                    for j in 0..crops {
                        let w = j * POOL1_LEN..(j + 1) * POOL1_LEN;
                        let m: &mut [f32] = match c.m1.as_deref_mut() {
                            Some(m1) => &mut m1[w.clone()],
                            None => &mut local,
                        };
                        pool1_from_extremes(&bn1, &c.zext[w], m);
                        let z2 = &mut c.z2[j * C2 * Q2..(j + 1) * C2 * Q2];
                        conv2_forward(&plan, m, z2);
                        add_stats2(z2, &mut c.s2, &mut c.ss2);
                    }
                },
            )
        });
        let n2 = n * Q2;
        let (mean2, var2) = finish_stats(stage_b.iter().map(|c| (&c.s2, &c.ss2)), n2);
        drop(stage_b);
        let bn2 = Affine::new(&mean2, &var2, &plan.g2, &plan.be2);
        // Stage C: normalise, ReLU, final pool (or every position kept).
        let width = self.width();
        let pool = self.pool;
        let mut out = vec![0.0f32; n * width];
        let mut arg2 = Scratch::<u8>::uninit(n * FEATURES);
        out.par_chunks_mut(CHUNK * width)
            .zip(arg2.par_chunks_mut(CHUNK * FEATURES))
            .zip(z2.par_chunks(CHUNK * C2 * Q2))
            .for_each(|((out, arg2), z2)| {
                for j in 0..out.len() / width {
                    let z2 = &z2[j * C2 * Q2..(j + 1) * C2 * Q2];
                    let out = &mut out[j * width..(j + 1) * width];
                    if pool {
                        pool2(z2, &bn2, out, &mut arg2[j * FEATURES..(j + 1) * FEATURES]);
                    } else {
                        bn_relu2(z2, &bn2, out);
                    }
                }
            });
        *self.batch.lock().expect("batch stats lock") = Some(BatchStats {
            stats: BnStats {
                mean1,
                var1,
                mean2,
                var2,
            },
            n1,
            n2,
        });
        if let (Some(z1), Some(arg1), Some(m1)) = (z1, arg1, m1) {
            *self.saved.lock().expect("saved state lock") = Some(Saved {
                plan,
                n,
                z1,
                zext,
                arg1,
                m1,
                z2,
                out: out.clone(),
                arg2,
                pool,
                bn1,
                bn2,
            });
        }
        out
    }
}

fn finish_stats<'a, const N: usize>(
    parts: impl Iterator<Item = (&'a [f64; N], &'a [f64; N])>,
    count: usize,
) -> ([f32; N], [f32; N]) {
    let mut s = [0.0f64; N];
    let mut ss = [0.0f64; N];
    for (a, b) in parts {
        for c in 0..N {
            s[c] += a[c];
            ss[c] += b[c];
        }
    }
    let mut mean = [0.0f32; N];
    let mut var = [0.0f32; N];
    let n = count.max(1) as f64;
    for c in 0..N {
        let m = s[c] / n;
        mean[c] = m as f32;
        var[c] = (ss[c] / n - m * m).max(0.0) as f32;
    }
    (mean, var)
}

impl CustomOp1 for ConvStackOp {
    fn name(&self) -> &'static str {
        "explorllm-conv-stack"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let params = super::op_inputs(
            "the conv stack",
            storage,
            layout,
            N_PARAMS,
            &self.crops,
            self.n,
        )?;
        let plan = Plan::new(params, self.path);
        let out = match &self.mode {
            BnMode::Eval(stats) => self.run_eval(&plan, stats),
            BnMode::Train => self.run_train(plan),
        };
        Ok((CpuStorage::F32(out), Shape::from((self.n, self.width()))))
    }

    fn bwd(
        &self,
        arg: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        let saved = self.saved.lock().expect("saved state lock").take();
        let Some(saved) = saved else {
            candle_core::bail!(
                "conv stack backward without a saved training forward (eval mode, or run twice)"
            );
        };
        let g = grad_res.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let grad = backward(&saved, &self.crops, &g);
        Ok(Some(Tensor::from_vec(grad, N_PARAMS, arg.device())?))
    }
}

/// Per-chunk partial sums of the backward pass.
struct ChunkBwd {
    sd2: [f64; C2],
    sdx2: [f64; C2],
    sd1: [f64; C1],
    sdx1: [f64; C1],
    dw2: Vec<f32>,
    db2: [f32; C2],
    dw1: Vec<f32>,
    db1: [f32; C1],
}

impl Default for ChunkBwd {
    fn default() -> Self {
        ChunkBwd {
            sd2: [0.0; C2],
            sdx2: [0.0; C2],
            sd1: [0.0; C1],
            sdx1: [0.0; C1],
            dw2: Vec::new(),
            db2: [0.0; C2],
            dw1: Vec::new(),
            db1: [0.0; C1],
        }
    }
}

fn backward(saved: &Saved, crops: &[u8], g: &[f32]) -> Vec<f32> {
    let Saved {
        plan,
        n,
        z1,
        zext,
        arg1,
        m1,
        z2,
        out,
        arg2,
        pool,
        bn1,
        bn2,
    } = saved;
    let n = *n;
    let pool = *pool;
    let n_chunks = n.div_ceil(CHUNK);
    let mut parts: Vec<ChunkBwd> = (0..n_chunks).map(|_| ChunkBwd::default()).collect();
    // Stage D: final pool and ReLU backward; statistics for the second batch norm.
    // With the pool, dy2 is zero except at each output's maximum; without,
    // every position whose ReLU was on passes its gradient.
    let mut dy2 = Scratch::<f32>::zeroed(n * C2 * Q2);
    parts
        .par_iter_mut()
        .zip(dy2.par_chunks_mut(CHUNK * C2 * Q2))
        .enumerate()
        .for_each(|(ci, (b, dy2))| {
            for (j, i) in chunk_range(ci, n).enumerate() {
                for co in 0..C2 {
                    for q in 0..Q2 {
                        let (f, on) = if pool {
                            let f = i * FEATURES + co;
                            (f, arg2[f] as usize == q)
                        } else {
                            (i * FEATURES_UNPOOLED + co * Q2 + q, true)
                        };
                        if on && out[f] > 0.0 {
                            let d = g[f];
                            dy2[j * C2 * Q2 + co * Q2 + q] = d;
                            let xh =
                                (z2[i * C2 * Q2 + co * Q2 + q] - bn2.mean[co]) * bn2.inv_std[co];
                            b.sd2[co] += f64::from(d);
                            b.sdx2[co] += f64::from(d) * f64::from(xh);
                        }
                    }
                }
            }
        });
    let n2 = (n * Q2) as f64;
    let (sd2, sdx2) = sum_parts(parts.iter().map(|p| (&p.sd2, &p.sdx2)));
    let mut k2a = [0.0f32; C2];
    let mut k2b = [0.0f32; C2];
    let mut k2c = [0.0f32; C2];
    for co in 0..C2 {
        k2a[co] = plan.g2[co] * bn2.inv_std[co];
        k2b[co] = (sd2[co] / n2) as f32;
        k2c[co] = (sdx2[co] / n2) as f32;
    }
    // Stage E: second batch norm, second conv and first pool backward. The
    // first pool's gradient stays sparse: one value per window (at its
    // extreme's position), zero where the ReLU was off.
    let mut dp1 = Scratch::<f32>::uninit(n * POOL1_LEN);
    parts
        .par_iter_mut()
        .zip(dp1.par_chunks_mut(CHUNK * POOL1_LEN))
        .enumerate()
        .for_each(|(ci, (b, dp1))| {
            with_simd(
                #[inline(always)]
                || {
                    b.dw2 = vec![0.0; C2 * TAPS2];
                    let mut dz2 = [[0.0f32; C2]; Q2];
                    let mut patch = [[0.0f32; TAPS2]; Q2];
                    let mut dm1 = [0.0f32; POOL1_LEN];
                    for (j, i) in chunk_range(ci, n).enumerate() {
                        for co in 0..C2 {
                            for q in 0..Q2 {
                                let o = i * C2 * Q2 + co * Q2 + q;
                                let xh = (z2[o] - bn2.mean[co]) * bn2.inv_std[co];
                                let dy = dy2[o];
                                let d = k2a[co] * (dy - k2b[co] - xh * k2c[co]);
                                dz2[q][co] = d;
                                b.db2[co] += d;
                            }
                        }
                        let m1 = &m1[i * POOL1_LEN..(i + 1) * POOL1_LEN];
                        for q in 0..Q2 {
                            for t in 0..TAPS2 {
                                patch[q][t] = m1[plan.idx2[q][t] as usize];
                            }
                        }
                        // dW2[co][t] += Σ_q dz2[q][co] · patch[q][t]
                        for co in 0..C2 {
                            let row = &mut b.dw2[co * TAPS2..(co + 1) * TAPS2];
                            for q in 0..Q2 {
                                let d = dz2[q][co];
                                for t in 0..TAPS2 {
                                    row[t] += d * patch[q][t];
                                }
                            }
                        }
                        // dpatch[q][t] = Σ_co dz2[q][co] · W2[co][t], scattered back to the pooled map.
                        dm1.fill(0.0);
                        for q in 0..Q2 {
                            let mut dp = [0.0f32; TAPS2];
                            for co in 0..C2 {
                                let d = dz2[q][co];
                                let w = &plan.w2[co * TAPS2..(co + 1) * TAPS2];
                                for t in 0..TAPS2 {
                                    dp[t] += d * w[t];
                                }
                            }
                            for t in 0..TAPS2 {
                                dm1[plan.idx2[q][t] as usize] += dp[t];
                            }
                        }
                        let ext = &zext[i * POOL1_LEN..(i + 1) * POOL1_LEN];
                        let dp1 = &mut dp1[j * POOL1_LEN..(j + 1) * POOL1_LEN];
                        for ch in 0..C1 {
                            let r = ch * HP1 * HP1..(ch + 1) * HP1 * HP1;
                            let (mut sd, mut sdx) = (0.0f64, 0.0f64);
                            for (((out, &d), &m), &z) in dp1[r.clone()]
                                .iter_mut()
                                .zip(&dm1[r.clone()])
                                .zip(&m1[r.clone()])
                                .zip(&ext[r])
                            {
                                if m > 0.0 {
                                    *out = d;
                                    let xh = (z - bn1.mean[ch]) * bn1.inv_std[ch];
                                    sd += f64::from(d);
                                    sdx += f64::from(d) * f64::from(xh);
                                } else {
                                    *out = 0.0;
                                }
                            }
                            b.sd1[ch] += sd;
                            b.sdx1[ch] += sdx;
                        }
                    }
                },
            )
        });
    drop(dy2);
    let n1 = (n * H1 * H1) as f64;
    let (sd1, sdx1) = sum_parts(parts.iter().map(|p| (&p.sd1, &p.sdx1)));
    let mut k1a = [0.0f32; C1];
    let mut k1b = [0.0f32; C1];
    let mut k1c = [0.0f32; C1];
    for c in 0..C1 {
        k1a[c] = plan.g1[c] * bn1.inv_std[c];
        k1b[c] = (sd1[c] / n1) as f32;
        k1c[c] = (sdx1[c] / n1) as f32;
    }
    // Stage F: first batch norm backward and the first conv's weight gradient.
    parts.par_iter_mut().enumerate().for_each(|(ci, b)| {
        with_simd(
            #[inline(always)]
            || {
                let mut lanes = Scratch::<f32>::zeroed(C1 * TAPS1 * conv1::LANES);
                let mut db_lanes = [0.0f32; C1 * P1];
                let mut planes = [0.0f32; PLANES * PLANE];
                let mut dz1 = [0.0f32; C1 * P1];
                for i in chunk_range(ci, n) {
                    phase_u8_to_planes(&crops[i * CROP_LEN..(i + 1) * CROP_LEN], &mut planes);
                    let z1 = &z1[i * C1 * P1..(i + 1) * C1 * P1];
                    let dp1 = &dp1[i * POOL1_LEN..(i + 1) * POOL1_LEN];
                    let arg1 = &arg1[i * POOL1_LEN..(i + 1) * POOL1_LEN];
                    for ch in 0..C1 {
                        // dz = a·(dy − b − c·(z − μ)·s) = a·dy − a·c·s·z + a·(c·s·μ − b),
                        // zero at garbage positions; dy is nonzero only at the pool's picks.
                        let k_dy = k1a[ch];
                        let k_z = -k1a[ch] * k1c[ch] * bn1.inv_std[ch];
                        let k_0 = k1a[ch] * (k1c[ch] * bn1.inv_std[ch] * bn1.mean[ch] - k1b[ch]);
                        let z = &z1[ch * P1..(ch + 1) * P1];
                        let dz = &mut dz1[ch * P1..(ch + 1) * P1];
                        for ((d, &zv), &v) in dz.iter_mut().zip(z).zip(&VALID_P1) {
                            *d = v * (k_z * zv + k_0);
                        }
                        let r = ch * HP1 * HP1..(ch + 1) * HP1 * HP1;
                        for (&g, &p) in dp1[r.clone()].iter().zip(&arg1[r]) {
                            dz[p as usize] += k_dy * g;
                        }
                    }
                    for (acc, d) in db_lanes.iter_mut().zip(&dz1) {
                        *acc += d;
                    }
                    conv1::weight_grad(&plan.conv1, &planes, &dz1, &mut lanes, plan.path);
                }
                b.dw1 = conv1::reduce_lanes(&lanes);
                for ch in 0..C1 {
                    b.db1[ch] = db_lanes[ch * P1..(ch + 1) * P1].iter().sum();
                }
            },
        )
    });
    // Gather, in chunk order.
    let mut grad = vec![0.0f64; N_PARAMS];
    for b in &parts {
        for (k, v) in b.dw1.iter().enumerate() {
            grad[OFF_W1 + k] += f64::from(*v);
        }
        for c in 0..C1 {
            grad[OFF_B1 + c] += f64::from(b.db1[c]);
        }
        for (k, v) in b.dw2.iter().enumerate() {
            grad[OFF_W2 + k] += f64::from(*v);
        }
        for c in 0..C2 {
            grad[OFF_B2 + c] += f64::from(b.db2[c]);
        }
    }
    for c in 0..C1 {
        grad[OFF_G1 + c] = sdx1[c];
        grad[OFF_BE1 + c] = sd1[c];
    }
    for c in 0..C2 {
        grad[OFF_G2 + c] = sdx2[c];
        grad[OFF_BE2 + c] = sd2[c];
    }
    grad.into_iter().map(|v| v as f32).collect()
}

fn sum_parts<'a, const N: usize>(
    parts: impl Iterator<Item = (&'a [f64; N], &'a [f64; N])>,
) -> ([f64; N], [f64; N]) {
    let mut a = [0.0f64; N];
    let mut b = [0.0f64; N];
    for (x, y) in parts {
        for c in 0..N {
            a[c] += x[c];
            b[c] += y[c];
        }
    }
    (a, b)
}

/// Runs the stack in training mode (batch statistics). With `track_grad`
/// the op keeps its intermediates and candle's backward reaches `params`;
/// without, it is a forward only (SB3 runs its actor in training mode under
/// `no_grad` for the next observations). Returns the `[crops, 12]` features
/// (`[crops, 48]` without the final pool, `pool = false`) and the batch
/// statistics for the running-statistics update.
pub fn forward_train(
    params: &Tensor,
    crops: Arc<Vec<u8>>,
    n: usize,
    pool: bool,
    track_grad: bool,
    path: KernelPath,
) -> candle_core::Result<(Tensor, BatchStats)> {
    let batch = Arc::new(Mutex::new(None));
    let op = ConvStackOp {
        crops,
        n,
        pool,
        mode: BnMode::Train,
        path,
        keep: track_grad,
        saved: Arc::new(Mutex::new(None)),
        batch: batch.clone(),
    };
    let out = if track_grad {
        params.apply_op1(op)?
    } else {
        params.apply_op1_no_bwd(&op)?
    };
    let stats = batch
        .lock()
        .expect("batch stats lock")
        .take()
        .ok_or_else(|| candle_core::Error::Msg("conv stack reported no batch statistics".into()))?;
    Ok((out, stats))
}

/// Runs the stack in evaluation mode with the given running statistics; no
/// gradient flows to `params`. `pool` as in [`forward_train`].
pub fn forward_eval(
    params: &Tensor,
    crops: Arc<Vec<u8>>,
    n: usize,
    pool: bool,
    stats: &BnStats,
    path: KernelPath,
) -> candle_core::Result<Tensor> {
    let op = ConvStackOp {
        crops,
        n,
        pool,
        mode: BnMode::Eval(stats.clone()),
        path,
        keep: false,
        saved: Arc::new(Mutex::new(None)),
        batch: Arc::new(Mutex::new(None)),
    };
    params.apply_op1_no_bwd(&op)
}
