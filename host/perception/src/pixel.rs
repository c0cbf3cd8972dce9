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

#[cfg(test)]
mod tests {
    use super::*;

    fn table(w: u32, h: u32) -> RgbdImage {
        RgbdImage {
            width: w,
            height: h,
            rgb: [105u8, 105, 110].repeat((w * h) as usize),
            depth: vec![0.0; (w * h) as usize],
        }
    }

    #[test]
    fn the_wrapper_checks_its_inputs_and_settings() {
        let mut d = PixelDetector::default();
        let labels = vec!["yellow bowl".to_string(), "letter O".to_string()];
        // An empty table: nothing found, no error.
        assert!(d.detect_image(&table(32, 24), &labels).unwrap().is_empty());
        // A yellow square of bowl size is the yellow bowl, centred where it is.
        let mut img = table(64, 64);
        for y in 10..40 {
            for x in 20..50 {
                let i = (y * 64 + x) as usize;
                img.rgb[3 * i..3 * i + 3].copy_from_slice(&[237, 201, 72]);
                img.depth[i] = 0.01;
            }
        }
        let found = d.detect_image(&img, &labels).unwrap();
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].label, "yellow bowl");
        assert_eq!((found[0].centre.x, found[0].centre.y), (35.0, 25.0));
        assert_eq!(found[0].bbox.min, Point { x: 20.0, y: 10.0 });
        // Bad frames, labels and settings are errors that say what is wrong.
        let mut bad = table(8, 8);
        bad.depth.pop();
        assert!(matches!(
            d.detect_image(&bad, &labels),
            Err(PerceptionError::BadFrame(_))
        ));
        let e = d
            .detect_image(&img, &["purple-ish thing".to_string()])
            .unwrap_err();
        assert!(e.to_string().contains("purple-ish thing"), "{e}");
        assert!(d.configure("bowl_min_area_px = 2000").is_ok());
        // 900 px is no bowl by shape now; at most the colour-only fallback
        // (a bowl gathered from pieces) may still answer, with a lower score.
        let strict = d.detect_image(&img, &labels).unwrap();
        assert!(
            strict.iter().all(|f| f.score < found[0].score),
            "900 px is no full-confidence bowl now: {strict:?}"
        );
        assert!(d.configure("chirality = sideways").is_err());
        assert_eq!(d.info().name, "pixel");
    }
}
