//! Hand-written CPU kernels for the hot path, as candle custom ops.

// Index loops mirror the formulas (channel, tap, position) and give the
// vectoriser fixed-length inner loops; iterator chains would hide both.
#![allow(clippy::needless_range_loop, clippy::manual_memcpy)]

pub mod conv1;
pub mod conv_stack;
pub mod geometry;
pub mod keypoints;
pub mod scratch;

pub use conv_stack::{BatchStats, BnMode, BnStats, forward_eval, forward_train};
pub use conv1::KernelPath;

/// The checks every crop op makes on its inputs: `storage` holds `len`
/// contiguous f32 parameters, and `crops` holds `n` crops. Returns the
/// parameters; `what` names the op in the error.
pub(crate) fn op_inputs<'a>(
    what: &str,
    storage: &'a candle_core::CpuStorage,
    layout: &candle_core::Layout,
    len: usize,
    crops: &[u8],
    n: usize,
) -> candle_core::Result<&'a [f32]> {
    let candle_core::CpuStorage::F32(params) = storage else {
        candle_core::bail!("{what} parameters must be f32");
    };
    let Some((start, end)) = layout.contiguous_offsets() else {
        candle_core::bail!("{what} parameters must be contiguous");
    };
    if end - start != len {
        candle_core::bail!("{what} needs {len} parameters, got {}", end - start);
    }
    if crops.len() != n * geometry::CROP_LEN {
        candle_core::bail!(
            "{what} got {} crop bytes for {n} crops ({} each)",
            crops.len(),
            geometry::CROP_LEN
        );
    }
    Ok(&params[start..end])
}
