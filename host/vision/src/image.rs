//! A borrowed view of one RGB-D frame, and the crate's error type.

use alloc::string::String;
use core::fmt;

/// What was wrong with the input of a vision function.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VisionError {
    /// The RGB or depth buffer does not match the stated image size.
    BadImage(String),
    /// A wanted label could not be parsed; the text says which and why.
    BadLabel(String),
    /// A setting could not be parsed or is out of range.
    BadSetting(String),
}

impl fmt::Display for VisionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VisionError::BadImage(s) => write!(f, "bad image: {s}"),
            VisionError::BadLabel(s) => write!(f, "bad label: {s}"),
            VisionError::BadSetting(s) => write!(f, "bad setting: {s}"),
        }
    }
}

impl core::error::Error for VisionError {}

/// A top-down RGB-D frame: row-major, `rgb` 3 bytes per pixel, `depth` the
/// height above the table in metres.
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height * 3` bytes.
    pub rgb: &'a [u8],
    /// `width * height` heights, metres.
    pub depth: &'a [f32],
}

impl<'a> ImageView<'a> {
    /// Checks the buffer sizes and wraps them.
    pub fn new(
        width: usize,
        height: usize,
        rgb: &'a [u8],
        depth: &'a [f32],
    ) -> Result<Self, VisionError> {
        let n = width * height;
        if rgb.len() != 3 * n || depth.len() != n {
            return Err(VisionError::BadImage(alloc::format!(
                "a {width}x{height} frame needs {} rgb bytes and {n} depths, got {} and {}",
                3 * n,
                rgb.len(),
                depth.len()
            )));
        }
        Ok(ImageView {
            width,
            height,
            rgb,
            depth,
        })
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// True for a 0-pixel frame.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// RGB of pixel `i` (row-major index).
    pub fn rgb_at(&self, i: usize) -> [u8; 3] {
        [self.rgb[3 * i], self.rgb[3 * i + 1], self.rgb[3 * i + 2]]
    }
}
