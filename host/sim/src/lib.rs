//! Native rapier3d tabletop simulator: letters, bowls, suction gripper,
//! RGB-D rendering, the two tasks of ExploRLLM.
//!
//! [`RapierTabletop`] implements [`explorllm_api::SimBackend`]. The scene
//! follows the paper authors' setup (DESIGN.md §3): three Ravens kitting
//! letters (dynamic, convex-decomposed so the O has a hole) and three Ravens
//! bowls (fixed, the rim and hollow kept) on a table; a floating suction
//! tool picks and places; a rasteriser of the collider geometry renders the
//! top-down RGB-D frame and the object-id mask. [`TabletopBatch`] steps many
//! environments on worker threads. Settings are documented on
//! [`SimSettings`].
//!
//! Units: metres, z up, the table surface at z = 0. Image conventions are
//! those of `explorllm_api` (see [`config::Camera`] for the pixel mapping).

pub mod batch;
pub mod bench;
pub mod catalog;
pub mod config;
pub mod error;
pub mod mesh;
pub mod png_io;
pub mod render;
pub mod shapes;
pub mod tabletop;
pub mod task;

pub use batch::TabletopBatch;
pub use config::{Preset, RewardMode, SimSettings};
pub use error::SimError;
pub use tabletop::{RapierTabletop, SuctionProbe};
