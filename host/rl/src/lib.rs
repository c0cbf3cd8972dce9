//! Soft Actor-Critic on candle with the paper's object-centric attention
//! network and hand-written CPU kernels.

pub mod buffer;
pub mod config;
pub mod error;
pub mod kernels;
pub mod network;
pub mod params;

pub use config::{PolicyKind, SacConfig};
pub use error::RlError;
