//! Writing frames to PNG files, for people to look at.
//!
//! - colour: 8-bit RGB, as rendered;
//! - depth: 8-bit grey, height above the table with [`DEPTH_PNG_FULL_SCALE_M`]
//!   as white (higher is clipped);
//! - mask: 8-bit grey, object `i` (mask id `i + 1`) drawn at level
//!   `MASK_PNG_STEP · (i + 1)`, the table black.

use crate::error::SimError;
use explorllm_api::RgbdImage;
use std::io::BufWriter;
use std::path::Path;

/// Height drawn white in depth PNGs, metres (the bowl's rim, 3.5 cm, is ~70 % grey).
pub const DEPTH_PNG_FULL_SCALE_M: f32 = 0.05;
/// Grey-level step per mask id in mask PNGs.
pub const MASK_PNG_STEP: u8 = 40;

fn write(path: &Path, w: u32, h: u32, colour: png::ColorType, data: &[u8]) -> Result<(), SimError> {
    let io = |e: &dyn std::fmt::Display| SimError::Io(format!("writing {}: {e}", path.display()));
    let f = std::fs::File::create(path).map_err(|e| io(&e))?;
    let mut enc = png::Encoder::new(BufWriter::new(f), w, h);
    enc.set_color(colour);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()
        .map_err(|e| io(&e))?
        .write_image_data(data)
        .map_err(|e| io(&e))
}

/// Writes the colour channels of `image`.
pub fn write_rgb(path: &Path, image: &RgbdImage) -> Result<(), SimError> {
    image.validate().map_err(SimError::Io)?;
    write(
        path,
        image.width,
        image.height,
        png::ColorType::Rgb,
        &image.rgb,
    )
}

/// Writes the depth channel of `image` as grey levels.
pub fn write_depth(path: &Path, image: &RgbdImage) -> Result<(), SimError> {
    image.validate().map_err(SimError::Io)?;
    let grey: Vec<u8> = image
        .depth
        .iter()
        .map(|z| {
            (z / DEPTH_PNG_FULL_SCALE_M * 255.0)
                .round()
                .clamp(0.0, 255.0) as u8
        })
        .collect();
    write(
        path,
        image.width,
        image.height,
        png::ColorType::Grayscale,
        &grey,
    )
}

/// Writes an object-id mask of a `width × height` frame as grey levels.
pub fn write_mask(path: &Path, width: u32, height: u32, mask: &[u8]) -> Result<(), SimError> {
    if mask.len() != width as usize * height as usize {
        return Err(SimError::Io(format!(
            "mask has {} pixels, a {width}x{height} frame needs {}",
            mask.len(),
            width as usize * height as usize
        )));
    }
    let grey: Vec<u8> = mask
        .iter()
        .map(|m| m.saturating_mul(MASK_PNG_STEP))
        .collect();
    write(path, width, height, png::ColorType::Grayscale, &grey)
}
