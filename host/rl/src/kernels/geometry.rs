//! Shapes and parameter layout of the paper's per-crop convolution stack.
//!
//! Per crop (DESIGN.md §3, the research code's `AttentionFeatureExtractor`):
//! Conv(4→6, k5, s2) + BN + ReLU + MaxPool2, then Conv(6→12, k4, s2) + BN +
//! ReLU + MaxPool2, on a 28 × 28 × 4 crop: 28 → 12 → 6 → 2 → 1, so each crop
//! becomes 12 numbers.
//!
//! The first convolution has stride 2, so the kernels split every input
//! channel into its four *phase planes* (even/odd rows × even/odd columns,
//! 14 × 14 each). Output pixel `(oy, ox)` then reads plane
//! `(ky & 1, kx & 1)` at `(oy + ky/2, ox + kx/2)`: with the output flattened
//! as `p = oy · 14 + ox` every kernel tap is one contiguous run of the plane,
//! which the SIMD kernels stream through. Columns `ox ∈ {12, 13}` are
//! computed and ignored ("garbage" positions).

/// Crop side in pixels (paper §III).
pub const CROP: usize = 28;
/// Input channels: R, G, B, height.
pub const IN_C: usize = 4;
/// Values in one crop (`28 · 28 · 4`), layout `[row][column][channel]`.
pub const CROP_LEN: usize = CROP * CROP * IN_C;
/// Output channels of the first convolution (research code: 6).
pub const C1: usize = 6;
/// Kernel side of the first convolution (research code: 5).
pub const K1: usize = 5;
/// Output side of the first convolution: `(28 − 5) / 2 + 1`.
pub const H1: usize = 12;
/// Side of one phase plane: `28 / 2`.
pub const PH: usize = 14;
/// Flattened positions of the first convolution's output that the kernels
/// compute: `12 · 14 = 168` rounded up to a multiple of 16.
pub const P1: usize = 176;
/// Phase planes per crop: 4 channels × 4 phases.
pub const PLANES: usize = IN_C * 4;
/// Length of one phase plane in memory: `14 · 14 = 196`, padded with zeros
/// so that the largest tap offset (30) plus [`P1`] stays inside.
pub const PLANE: usize = 208;
/// Taps of the first convolution: `4 · 5 · 5`.
pub const TAPS1: usize = IN_C * K1 * K1;
/// Side after the first max-pool: `12 / 2`.
pub const HP1: usize = 6;
/// Values after the first max-pool, per crop: `6 · 6 · 6`.
pub const POOL1_LEN: usize = C1 * HP1 * HP1;
/// Output channels of the second convolution (research code: 12).
pub const C2: usize = 12;
/// Kernel side of the second convolution (research code: 4).
pub const K2: usize = 4;
/// Output side of the second convolution: `(6 − 4) / 2 + 1`.
pub const H2: usize = 2;
/// Positions of the second convolution's output: `2 · 2`.
pub const Q2: usize = H2 * H2;
/// Taps of the second convolution: `6 · 4 · 4`.
pub const TAPS2: usize = C1 * K2 * K2;
/// Features per crop after the second max-pool (2 × 2 → 1).
pub const FEATURES: usize = C2;
/// Features per crop without the final pool: the second convolution's 12
/// channels at each of its 2 × 2 positions, channel-major (`[co][q]`).
pub const FEATURES_UNPOOLED: usize = C2 * Q2;

/// Features per crop of the stack's output: [`FEATURES`] with the final
/// pool, [`FEATURES_UNPOOLED`] without.
pub const fn features(pool: bool) -> usize {
    if pool { FEATURES } else { FEATURES_UNPOOLED }
}

/// Offset of the first convolution's weight `[6][4][5][5]` (PyTorch order).
pub const OFF_W1: usize = 0;
/// Offset of the first convolution's bias `[6]`.
pub const OFF_B1: usize = OFF_W1 + C1 * TAPS1;
/// Offset of the first batch norm's scale γ `[6]`.
pub const OFF_G1: usize = OFF_B1 + C1;
/// Offset of the first batch norm's shift β `[6]`.
pub const OFF_BE1: usize = OFF_G1 + C1;
/// Offset of the second convolution's weight `[12][6][4][4]`.
pub const OFF_W2: usize = OFF_BE1 + C1;
/// Offset of the second convolution's bias `[12]`.
pub const OFF_B2: usize = OFF_W2 + C2 * TAPS2;
/// Offset of the second batch norm's scale γ `[12]`.
pub const OFF_G2: usize = OFF_B2 + C2;
/// Offset of the second batch norm's shift β `[12]`.
pub const OFF_BE2: usize = OFF_G2 + C2;
/// Length of the flat parameter vector of one convolution stack (1806).
pub const N_PARAMS: usize = OFF_BE2 + C2;

/// Batch-norm ε (PyTorch's default, which the research code uses).
pub const BN_EPS: f64 = 1e-5;
/// Batch-norm momentum of the running statistics (PyTorch's default 0.1).
pub const BN_MOMENTUM: f32 = 0.1;

/// Crops per work item. Every reduction first sums within a chunk in crop
/// order, then over chunks in chunk order, so results do not depend on the
/// number of threads.
pub const CHUNK: usize = 16;

/// Whether flattened position `p` of the first convolution is a real output
/// pixel (not a padding column or row).
#[inline(always)]
pub fn valid_p1(p: usize) -> bool {
    p < H1 * PH && p % PH < H1
}

/// Memory offset, inside a crop's phase planes, of tap `k = (c·5 + ky)·5 + kx`.
#[inline(always)]
pub fn tap_offset(k: usize) -> usize {
    let c = k / (K1 * K1);
    let ky = (k / K1) % K1;
    let kx = k % K1;
    (c * 4 + (ky & 1) * 2 + (kx & 1)) * PLANE + (ky >> 1) * PH + (kx >> 1)
}

/// Bytes of one phase plane as stored (14 · 14, no padding).
pub const PLANE_STORED: usize = PH * PH;

/// Reorders one crop from `[row][column][channel]` values in `[0, 1]` to the
/// stored form: u8 (`round(255 · v)`, clamped) in phase-plane order
/// `[channel][row parity][column parity][row / 2][column / 2]`. The replay
/// buffer keeps crops like this so that the kernels read them contiguously.
pub fn crop_to_phase_u8(hwc: &[f32], out: &mut [u8]) {
    debug_assert_eq!(hwc.len(), CROP_LEN);
    debug_assert_eq!(out.len(), CROP_LEN);
    for y in 0..CROP {
        for x in 0..CROP {
            let base = (y >> 1) * PH + (x >> 1);
            let phase = (y & 1) * 2 + (x & 1);
            for c in 0..IN_C {
                let v = hwc[(y * CROP + x) * IN_C + c];
                out[(c * 4 + phase) * PLANE_STORED + base] =
                    (v.clamp(0.0, 1.0) * 255.0).round() as u8;
            }
        }
    }
}

/// As [`crop_to_phase_u8`] for a crop that is already u8 `[row][column][channel]`.
pub fn hwc_u8_to_phase_u8(hwc: &[u8], out: &mut [u8]) {
    debug_assert_eq!(hwc.len(), CROP_LEN);
    debug_assert_eq!(out.len(), CROP_LEN);
    for y in 0..CROP {
        for x in 0..CROP {
            let base = (y >> 1) * PH + (x >> 1);
            let phase = (y & 1) * 2 + (x & 1);
            for c in 0..IN_C {
                out[(c * 4 + phase) * PLANE_STORED + base] = hwc[(y * CROP + x) * IN_C + c];
            }
        }
    }
}

/// Expands one stored crop (phase order, u8) to f32 phase planes in `[0, 1]`
/// with [`PLANE`]-long zero-padded rows (`planes` must hold
/// [`PLANES`] · [`PLANE`] values; its padding must be zero).
#[inline(always)]
pub fn phase_u8_to_planes(src: &[u8], planes: &mut [f32]) {
    debug_assert_eq!(src.len(), CROP_LEN);
    debug_assert_eq!(planes.len(), PLANES * PLANE);
    const SCALE: f32 = 1.0 / 255.0;
    for k in 0..PLANES {
        let s = &src[k * PLANE_STORED..(k + 1) * PLANE_STORED];
        let d = &mut planes[k * PLANE..k * PLANE + PLANE_STORED];
        for (d, &s) in d.iter_mut().zip(s) {
            *d = f32::from(s) * SCALE;
        }
    }
}

/// Runs `f` with the best SIMD instruction set of this CPU enabled (AVX2 +
/// FMA on x86-64 when present), so that the compiler vectorises the plain
/// loops inlined into it. The result is the same computation.
#[inline(always)]
pub fn with_simd<R>(f: impl FnOnce() -> R) -> R {
    struct Op<F>(F);
    impl<R, F: FnOnce() -> R> pulp::WithSimd for Op<F> {
        type Output = R;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _simd: S) -> R {
            (self.0)()
        }
    }
    pulp::Arch::new().dispatch(Op(f))
}

/// 1 at real output positions of the first convolution, 0 at garbage ones.
pub const VALID_P1: [f32; P1] = {
    let mut v = [0.0; P1];
    let mut p = 0;
    while p < P1 {
        if p < H1 * PH && p % PH < H1 {
            v[p] = 1.0;
        }
        p += 1;
    }
    v
};
