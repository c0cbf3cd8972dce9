//! `ColourDetector`: finds objects by exact colour and height, pixels only.
//!
//! It understands labels of the form `"<colour> letter <X>"` and
//! `"<colour> bowl"` with the colours of [`crate::GRID_PALETTE`]; a letter
//! is any pixel of that colour at letter height, a bowl any at rim height
//! ([`crate::GRID_OBJECT_HEIGHT_M`]). It cannot tell letters apart by shape,
//! so the letter name is not checked. Anything else is simply not found.

use crate::{GRID_OBJECT_HEIGHT_M, GRID_PALETTE};
use explorllm_api::{BBox, Detection, Detector, PluginError, PluginInfo, Point, SimObservation};

/// Heights within this distance of an object's height count as that object, metres.
const HEIGHT_TOLERANCE_M: f32 = 0.002;

/// The colour-matching detector. It keeps no state.
#[derive(Debug, Clone, Copy, Default)]
pub struct ColourDetector;

impl Detector for ColourDetector {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "colour-detector".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "finds grid-sim objects by exact colour and height".into(),
        }
    }

    fn detect(
        &mut self,
        observation: &SimObservation,
        labels: &[String],
    ) -> Result<Vec<Detection>, PluginError> {
        let image = &observation.image;
        image.validate().map_err(PluginError::InvalidInput)?;
        let mut found = Vec::new();
        for label in labels {
            let words: Vec<&str> = label.split_whitespace().collect();
            let (colour, height) = match words.as_slice() {
                [c, "letter", _] => (*c, GRID_OBJECT_HEIGHT_M[0]),
                [c, "bowl"] => (*c, GRID_OBJECT_HEIGHT_M[1]),
                _ => continue,
            };
            let Some((_, rgb)) = GRID_PALETTE.iter().find(|(name, _)| *name == colour) else {
                continue;
            };
            let (mut sx, mut sy, mut count) = (0.0f64, 0.0f64, 0u32);
            let mut min = Point {
                x: f32::MAX,
                y: f32::MAX,
            };
            let mut max = Point {
                x: f32::MIN,
                y: f32::MIN,
            };
            for k in 0..image.len() {
                let same_colour = &image.rgb[k * 3..k * 3 + 3] == rgb;
                if same_colour && (image.depth[k] - height).abs() <= HEIGHT_TOLERANCE_M {
                    let (x, y) = (
                        (k as u32 % image.width) as f32,
                        (k as u32 / image.width) as f32,
                    );
                    sx += x as f64 + 0.5;
                    sy += y as f64 + 0.5;
                    count += 1;
                    min = Point {
                        x: min.x.min(x),
                        y: min.y.min(y),
                    };
                    max = Point {
                        x: max.x.max(x + 1.0),
                        y: max.y.max(y + 1.0),
                    };
                }
            }
            if count > 0 {
                found.push(Detection {
                    label: label.clone(),
                    bbox: BBox { min, max },
                    centre: Point {
                        x: (sx / count as f64) as f32,
                        y: (sy / count as f64) as f32,
                    },
                    score: 1.0,
                });
            }
        }
        Ok(found)
    }
}
