//! The logic of explorllm's four trivial reference plugins, in plain Rust.
//!
//! Each type here implements one `explorllm-api` trait. The host's
//! conformance tests run them natively; the reference plugins under
//! `plugins/reference/` compile the very same types to WebAssembly through
//! the SDK's register macros. Running both through one set of checks is what
//! shows that the Wasm path (bindings, conversions, sandbox) changes nothing.
//!
//! They are deliberately trivial: a grid-world tabletop with square letters
//! and bowls, a colour-matching detector, a scripted pick-then-place policy
//! and a uniformly random learner. None uses a clock, the file system or the
//! environment, and all randomness comes from a seeded [`SplitMix64`].

#![forbid(unsafe_code)]

mod algorithm;
mod detector;
mod policy;
mod rng;
mod sim;

pub use algorithm::RandomAlgorithm;
pub use detector::ColourDetector;
pub use policy::ScriptedPolicy;
pub use rng::SplitMix64;
pub use sim::{GRID_OBJECT_HEIGHT_M, GRID_PALETTE, GridSim};
