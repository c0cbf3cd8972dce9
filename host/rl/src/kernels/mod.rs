//! Hand-written CPU kernels for the hot path, as candle custom ops.

pub mod conv1;
pub mod conv_stack;
pub mod geometry;

pub use conv_stack::{BatchStats, BnMode, BnStats, forward_eval, forward_train};
pub use conv1::KernelPath;
