//! Soft Actor-Critic on candle with the paper's object-centric attention
//! network and hand-written CPU kernels.
//!
//! - [`Sac`] implements [`explorllm_api::Algorithm`]: SB3's SAC with the
//!   paper's network ([`network`]), a compact replay buffer ([`buffer`]) and
//!   safetensors checkpoints ([`checkpoint`]).
//! - [`kernels`] holds the fused convolution stack (forward and backward) as
//!   a candle custom op; everything else runs as candle matmuls.

pub mod adam;
pub mod bench;
pub mod buffer;
pub mod checkpoint;
pub mod config;
pub mod error;
pub mod heads;
pub mod kernels;
pub mod network;
pub mod obs;
pub mod params;
pub mod sac;
pub mod tasks;

pub use config::{PolicyKind, SacConfig};
pub use error::RlError;
pub use sac::Sac;
