//! Image algorithms of the pixel detector, shared by the native build and
//! the Wasm `object-detector` plugin: colour and height segmentation,
//! connected components, shape features, and letter silhouettes matched at
//! any rotation.
//!
//! The crate has no dependencies and needs only `alloc`, so the very same
//! code runs on the host and inside the sandbox.

#![no_std]
#![forbid(unsafe_code)]

extern crate alloc;

pub mod color;
pub mod detect;
pub mod image;
pub mod label;
pub mod letters;
pub mod math;
pub mod segment;
pub mod silhouette;

pub use detect::{DetectorConfig, Found, PixelDetectorCore};
pub use image::{ImageView, VisionError};
pub use label::{LabelKind, WantedLabel};
