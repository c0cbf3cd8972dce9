//! The first convolution (4→6, k5, s2): forward and weight gradient.
//!
//! These two loops carry about 95 % of the network's arithmetic. Each comes
//! twice: a plain scalar loop (the reference, also the fallback on CPUs
//! without AVX2/FMA) and an AVX2 + FMA kernel through `pulp` (safe SIMD with
//! run-time CPU detection; the crate forbids `unsafe`). Both work on one
//! crop's phase planes (see [`super::geometry`]).

use super::geometry::{C1, P1, PLANE, PLANES, TAPS1, tap_offset};

/// Which implementation of the hot loops to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelPath {
    /// AVX2 + FMA when the CPU has it, else scalar.
    Auto,
    /// Plain scalar loops (the reference in tests).
    Scalar,
}

/// Tap offsets and transposed weights, prepared once per call of the op.
#[derive(Debug, Clone)]
pub struct Conv1Plan {
    /// Offset of tap `k` inside a crop's phase planes.
    pub offsets: [usize; TAPS1],
    /// Weights transposed to `[tap][out channel]`.
    pub w_t: [f32; TAPS1 * C1],
    /// Bias per output channel.
    pub bias: [f32; C1],
}

impl Conv1Plan {
    /// Prepares the plan from the PyTorch-ordered weight `[6][4][5][5]` and bias.
    pub fn new(w1: &[f32], b1: &[f32]) -> Self {
        let mut offsets = [0; TAPS1];
        let mut w_t = [0.0; TAPS1 * C1];
        for k in 0..TAPS1 {
            offsets[k] = tap_offset(k);
            for co in 0..C1 {
                w_t[k * C1 + co] = w1[co * TAPS1 + k];
            }
        }
        let mut bias = [0.0; C1];
        bias.copy_from_slice(&b1[..C1]);
        Conv1Plan { offsets, w_t, bias }
    }
}

/// `z[co·P1 + p] = b[co] + Σ_k w[co][k] · planes[offset(k) + p]` for all
/// `P1` flattened positions (garbage positions included).
pub fn forward(plan: &Conv1Plan, planes: &[f32], z: &mut [f32], path: KernelPath) {
    assert_eq!(planes.len(), PLANES * PLANE);
    assert_eq!(z.len(), C1 * P1);
    if path == KernelPath::Auto {
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = pulp::x86::V3::try_new() {
            simd.vectorize(v3::Forward {
                simd,
                plan,
                planes,
                z,
            });
            return;
        }
    }
    forward_scalar(plan, planes, z);
}

fn forward_scalar(plan: &Conv1Plan, planes: &[f32], z: &mut [f32]) {
    for co in 0..C1 {
        z[co * P1..(co + 1) * P1].fill(plan.bias[co]);
    }
    for k in 0..TAPS1 {
        let x = &planes[plan.offsets[k]..plan.offsets[k] + P1];
        for co in 0..C1 {
            let w = plan.w_t[k * C1 + co];
            for (zp, xp) in z[co * P1..(co + 1) * P1].iter_mut().zip(x) {
                *zp += w * xp;
            }
        }
    }
}

/// Lanes of the weight-gradient accumulators: each weight's sum is kept as
/// 8 partial sums across the crops of a chunk and reduced once at the end
/// ([`reduce_lanes`]), in a fixed order.
pub const LANES: usize = 8;

/// Sums each weight's [`LANES`] partial sums: `[6·100 · 8] → [6·100]`.
pub fn reduce_lanes(lanes: &[f32]) -> Vec<f32> {
    lanes.chunks_exact(LANES).map(|l| l.iter().sum()).collect()
}

/// Adds one crop's weight and bias gradient: `dw[co·100 + k] += Σ_p dz[co][p]
/// · planes[offset(k) + p]` (into the lane accumulators `dw`, `[6·100 · 8]`).
/// `dz` must be zero at garbage positions.
pub fn weight_grad(plan: &Conv1Plan, planes: &[f32], dz: &[f32], dw: &mut [f32], path: KernelPath) {
    assert_eq!(planes.len(), PLANES * PLANE);
    assert_eq!(dz.len(), C1 * P1);
    assert_eq!(dw.len(), C1 * TAPS1 * LANES);
    if path == KernelPath::Auto {
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = pulp::x86::V3::try_new() {
            simd.vectorize(v3::WeightGrad {
                simd,
                plan,
                planes,
                dz,
                dw,
            });
            return;
        }
    }
    for co in 0..C1 {
        let d = &dz[co * P1..(co + 1) * P1];
        for k in 0..TAPS1 {
            let x = &planes[plan.offsets[k]..plan.offsets[k] + P1];
            let mut acc = 0.0f32;
            for (a, b) in d.iter().zip(x) {
                acc += a * b;
            }
            dw[(co * TAPS1 + k) * LANES] += acc;
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod v3 {
    use super::{C1, Conv1Plan, P1, TAPS1};
    use pulp::f32x8;
    use pulp::x86::V3;

    #[inline(always)]
    fn load(s: &[f32]) -> f32x8 {
        let a: [f32; 8] = s[..8].try_into().unwrap();
        pulp::cast(a)
    }

    /// Register block: 6 output channels × 16 positions = 12 accumulators.
    pub(super) struct Forward<'a> {
        pub simd: V3,
        pub plan: &'a Conv1Plan,
        pub planes: &'a [f32],
        pub z: &'a mut [f32],
    }

    impl pulp::NullaryFnOnce for Forward<'_> {
        type Output = ();
        #[inline(always)]
        fn call(self) {
            let Forward {
                simd,
                plan,
                planes,
                z,
            } = self;
            for blk in 0..P1 / 16 {
                let mut acc = [[simd.splat_f32x8(0.0); 2]; C1];
                for (co, a) in acc.iter_mut().enumerate() {
                    let b = simd.splat_f32x8(plan.bias[co]);
                    *a = [b, b];
                }
                for k in 0..TAPS1 {
                    let base = plan.offsets[k] + blk * 16;
                    let x = &planes[base..base + 16];
                    let x0 = load(&x[..8]);
                    let x1 = load(&x[8..]);
                    let w = &plan.w_t[k * C1..(k + 1) * C1];
                    for co in 0..C1 {
                        let wv = simd.splat_f32x8(w[co]);
                        acc[co][0] = simd.mul_add_f32x8(wv, x0, acc[co][0]);
                        acc[co][1] = simd.mul_add_f32x8(wv, x1, acc[co][1]);
                    }
                }
                for (co, a) in acc.iter().enumerate() {
                    let out = &mut z[co * P1 + blk * 16..co * P1 + blk * 16 + 16];
                    let lo: [f32; 8] = pulp::cast(a[0]);
                    let hi: [f32; 8] = pulp::cast(a[1]);
                    out[..8].copy_from_slice(&lo);
                    out[8..].copy_from_slice(&hi);
                }
            }
        }
    }

    /// Two taps × 6 output channels = 12 accumulators over 8-wide position blocks.
    pub(super) struct WeightGrad<'a> {
        pub simd: V3,
        pub plan: &'a Conv1Plan,
        pub planes: &'a [f32],
        pub dz: &'a [f32],
        pub dw: &'a mut [f32],
    }

    impl pulp::NullaryFnOnce for WeightGrad<'_> {
        type Output = ();
        #[inline(always)]
        fn call(self) {
            let WeightGrad {
                simd,
                plan,
                planes,
                dz,
                dw,
            } = self;
            for kp in 0..TAPS1 / 2 {
                let (ka, kb) = (2 * kp, 2 * kp + 1);
                let xa_all = &planes[plan.offsets[ka]..plan.offsets[ka] + P1];
                let xb_all = &planes[plan.offsets[kb]..plan.offsets[kb] + P1];
                let mut acc = [[simd.splat_f32x8(0.0); C1]; 2];
                for blk in 0..P1 / 8 {
                    let xa = load(&xa_all[blk * 8..]);
                    let xb = load(&xb_all[blk * 8..]);
                    for co in 0..C1 {
                        let d = load(&dz[co * P1 + blk * 8..]);
                        acc[0][co] = simd.mul_add_f32x8(d, xa, acc[0][co]);
                        acc[1][co] = simd.mul_add_f32x8(d, xb, acc[1][co]);
                    }
                }
                for co in 0..C1 {
                    for (t, k) in [(0, ka), (1, kb)] {
                        let o = (co * TAPS1 + k) * 8;
                        let l = &mut dw[o..o + 8];
                        let sum = simd.add_f32x8(load(l), acc[t][co]);
                        let sum: [f32; 8] = pulp::cast(sum);
                        l.copy_from_slice(&sum);
                    }
                }
            }
        }
    }
}
