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

/// Splits one `[row][column][channel]` u8 crop into its phase planes, scaled
/// to `[0, 1]` (`planes` must hold [`PLANES`] · [`PLANE`] values).
pub fn crop_to_planes(crop: &[u8], planes: &mut [f32]) {
    debug_assert_eq!(crop.len(), CROP_LEN);
    debug_assert_eq!(planes.len(), PLANES * PLANE);
    const SCALE: f32 = 1.0 / 255.0;
    for y in 0..CROP {
        for x in 0..CROP {
            let base = (y >> 1) * PH + (x >> 1);
            let phase = (y & 1) * 2 + (x & 1);
            let src = &crop[(y * CROP + x) * IN_C..(y * CROP + x + 1) * IN_C];
            for (c, &v) in src.iter().enumerate() {
                planes[(c * 4 + phase) * PLANE + base] = f32::from(v) * SCALE;
            }
        }
    }
}
