//! The evaluation-time detector: sees only the RGB-D frame and the wanted
//! labels (native build of the code the `detector-pixel` Wasm plugin runs;
//! the algorithm is in `explorllm-vision`).

use explorllm_api::{
    BBox, Detection, Detector, PluginError, PluginInfo, Point, RgbdImage, SimObservation,
};
use explorllm_vision::{DetectorConfig, ImageView, PixelDetectorCore};

use crate::error::PerceptionError;

/// The default settings: [`DetectorConfig::default`], tuned for the
/// `explorllm-sim` renderer (the Wasm plugin uses the same).
pub fn default_config() -> DetectorConfig {
    DetectorConfig::default()
}

/// Colour + height segmentation, components, bowl/letter by size, letter
/// identity by silhouette matching at any rotation. Reads only
/// `observation.image`.
#[derive(Debug, Clone)]
pub struct PixelDetector {
    core: PixelDetectorCore,
}

impl Default for PixelDetector {
    fn default() -> Self {
        PixelDetector {
            core: PixelDetectorCore::new(default_config()),
        }
    }
}

impl PixelDetector {
    /// A detector with explicit settings.
    pub fn new(config: DetectorConfig) -> Self {
        PixelDetector {
            core: PixelDetectorCore::new(config),
        }
    }

    /// Its settings.
    pub fn config(&self) -> &DetectorConfig {
        &self.core.config
    }

    /// Detects `labels` in `image` (the part of [`Detector::detect`] that
    /// needs no simulator observation).
    pub fn detect_image(
        &self,
        image: &RgbdImage,
        labels: &[String],
    ) -> Result<Vec<Detection>, PerceptionError> {
        let view = ImageView::new(
            image.width as usize,
            image.height as usize,
            &image.rgb,
            &image.depth,
        )?;
        let wanted = PixelDetectorCore::parse_labels(labels)?;
        Ok(self
            .core
            .detect(&view, &wanted)
            .into_iter()
            .map(|f| Detection {
                label: labels[f.label].clone(),
                bbox: BBox {
                    min: Point {
                        x: f.bbox[0],
                        y: f.bbox[1],
                    },
                    max: Point {
                        x: f.bbox[2],
                        y: f.bbox[3],
                    },
                },
                centre: Point {
                    x: f.centre[0],
                    y: f.centre[1],
                },
                score: f.score,
            })
            .collect())
    }
}

impl Detector for PixelDetector {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "pixel".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: "colour/height segmentation and letter silhouettes; sees pixels only"
                .into(),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        let mut config = default_config();
        config
            .apply_settings(settings)
            .map_err(PerceptionError::from)?;
        self.core = PixelDetectorCore::new(config);
        Ok(())
    }

    fn detect(
        &mut self,
        observation: &SimObservation,
        labels: &[String],
    ) -> Result<Vec<Detection>, PluginError> {
        Ok(self.detect_image(&observation.image, labels)?)
    }
}
