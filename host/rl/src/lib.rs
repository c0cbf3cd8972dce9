//! Soft Actor-Critic on candle with the paper's object-centric attention
//! network and hand-written CPU kernels.
//!
//! - [`Sac`] implements [`explorllm_api::Algorithm`]: SB3's SAC with the
//!   paper's network ([`network`]), a compact replay buffer ([`buffer`]) and
//!   safetensors checkpoints ([`checkpoint`]).
//! - [`kernels`] holds the fused convolution stack (forward and backward) as
//!   a candle custom op; [`heads`] the 256-wide SAC heads with hand-written
//!   backward passes; the remaining layers run on candle's autograd, and
//!   every matrix product is a candle (gemm) matmul.
//! - [`tasks`] has small native control tasks (point reach, `Pendulum-v1`)
//!   that show the learner learns; [`mod@bench`] is `explorllm bench sac`.
//!
//! Usage through the plugin trait:
//!
//! ```no_run
//! use explorllm_api::Algorithm;
//! use explorllm_rl::{Sac, SacConfig};
//! let mut sac = Sac::new(SacConfig::default(), 0).expect("valid config");
//! // per environment step: sac.act(&obs, false), sac.observe(&transition), sac.update()
//! let state = sac.save_state().expect("state");
//! sac.load_state(&state).expect("same config");
//! ```

pub mod adam;
pub mod augment;
pub mod bench;
pub mod buffer;
pub mod checkpoint;
pub mod config;
pub mod error;
pub mod gate;
pub mod heads;
pub mod kernels;
pub mod network;
pub mod obs;
pub mod params;
pub mod sac;
pub mod tasks;

pub use config::{ArgmaxPicks, HoldLabel, PolicyKind, SacConfig};
pub use error::RlError;
pub use sac::{Probe, Sac, TdBreakdown};
