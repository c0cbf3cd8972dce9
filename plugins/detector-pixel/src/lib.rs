//! `object-detector` plugin: the pixel detector of `explorllm-vision`, the
//! same code the host runs natively as `explorllm_perception::PixelDetector`.
//! It sees the RGB-D frame and the wanted labels, nothing else.

use explorllm_sdk::api::{
    BBox, Detection, Detector, PluginError, PluginInfo, Point, SimObservation,
};
use explorllm_vision::{DetectorConfig, ImageView, PixelDetectorCore};

/// The detector; the letter silhouettes are rasterised when the instance starts.
pub struct PixelPlugin {
    core: PixelDetectorCore,
}

impl Default for PixelPlugin {
    fn default() -> Self {
        PixelPlugin {
            core: PixelDetectorCore::new(DetectorConfig::default()),
        }
    }
}

impl Detector for PixelPlugin {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "pixel".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description:
                "colour/height segmentation and letter silhouettes; sees pixels only (Wasm)".into(),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        let mut config = DetectorConfig::default();
        config
            .apply_settings(settings)
            .map_err(|e| PluginError::InvalidInput(e.to_string()))?;
        self.core = PixelDetectorCore::new(config);
        Ok(())
    }

    fn detect(
        &mut self,
        observation: &SimObservation,
        labels: &[String],
    ) -> Result<Vec<Detection>, PluginError> {
        let img = &observation.image;
        let view = ImageView::new(
            img.width as usize,
            img.height as usize,
            &img.rgb,
            &img.depth,
        )
        .map_err(|e| PluginError::InvalidInput(e.to_string()))?;
        let wanted = PixelDetectorCore::parse_labels(labels)
            .map_err(|e| PluginError::InvalidInput(e.to_string()))?;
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

explorllm_sdk::export_detector!(PixelPlugin);
