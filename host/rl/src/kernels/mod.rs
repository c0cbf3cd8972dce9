//! Hand-written CPU kernels for the hot path, as candle custom ops.

// Index loops mirror the formulas (channel, tap, position) and give the
// vectoriser fixed-length inner loops; iterator chains would hide both.
#![allow(clippy::needless_range_loop, clippy::manual_memcpy)]

pub mod conv1;
pub mod conv_stack;
pub mod geometry;
pub mod scratch;

pub use conv_stack::{BatchStats, BnMode, BnStats, forward_eval, forward_train};
pub use conv1::KernelPath;
