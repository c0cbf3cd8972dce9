//! The training-time detector: the simulator's ground-truth centres plus
//! seeded Gaussian noise (paper §IV: detection noise in training, σ = half
//! the crop radius).

use explorllm_api::{
    BBox, CROP_SIZE, Detection, Detector, PluginError, PluginInfo, Point, SimObservation,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Deserialize;

use crate::error::PerceptionError;

/// Default noise: half the crop radius, `CROP_SIZE / 4` = 7 px (DESIGN.md §3,
/// "Gaussian on the centre, σ = half the crop radius").
pub const DEFAULT_SIGMA_PX: f32 = CROP_SIZE as f32 / 4.0;

/// Settings of [`GroundTruthDetector`] (a TOML table).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundTruthSettings {
    /// `sigma_px`: standard deviation of the centre noise per axis, pixels
    /// (default [`DEFAULT_SIGMA_PX`]; 0 gives exact centres).
    pub sigma_px: f32,
    /// `seed`: seed of the noise stream (default 0).
    pub seed: u64,
}

impl Default for GroundTruthSettings {
    fn default() -> Self {
        GroundTruthSettings {
            sigma_px: DEFAULT_SIGMA_PX,
            seed: 0,
        }
    }
}

/// Ground truth from `SimObservation.objects`, with noisy centres.
///
/// The box is the true box moved with the centre. Objects the camera does
/// not see (an empty box) and the object in the gripper are still reported:
/// the simulator knows where they are. Noisy centres are kept inside the frame.
#[derive(Debug, Clone)]
pub struct GroundTruthDetector {
    settings: GroundTruthSettings,
    rng: ChaCha8Rng,
}

impl GroundTruthDetector {
    /// A detector with noise `sigma_px` and noise seed `seed`.
    pub fn new(sigma_px: f32, seed: u64) -> Result<Self, PerceptionError> {
        Self::with_settings(GroundTruthSettings { sigma_px, seed })
    }

    fn with_settings(settings: GroundTruthSettings) -> Result<Self, PerceptionError> {
        if !(settings.sigma_px.is_finite() && settings.sigma_px >= 0.0) {
            return Err(PerceptionError::BadSetting(format!(
                "sigma_px must be a finite number >= 0, got {}",
                settings.sigma_px
            )));
        }
        Ok(GroundTruthDetector {
            rng: ChaCha8Rng::seed_from_u64(settings.seed),
            settings,
        })
    }

    /// The noise level, pixels.
    pub fn sigma_px(&self) -> f32 {
        self.settings.sigma_px
    }
}

impl Default for GroundTruthDetector {
    fn default() -> Self {
        Self::with_settings(GroundTruthSettings::default()).expect("defaults are valid")
    }
}

impl Detector for GroundTruthDetector {
    fn info(&self) -> PluginInfo {
        PluginInfo {
            name: "ground-truth".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            description: format!(
                "simulator centres plus Gaussian noise (sigma {} px), for training",
                self.settings.sigma_px
            ),
        }
    }

    fn configure(&mut self, settings: &str) -> Result<(), PluginError> {
        let parsed: GroundTruthSettings = toml::from_str(settings).map_err(|e| {
            PerceptionError::BadSetting(format!("ground-truth detector: {}", e.message()))
        })?;
        *self = Self::with_settings(parsed)?;
        Ok(())
    }

    fn detect(
        &mut self,
        observation: &SimObservation,
        labels: &[String],
    ) -> Result<Vec<Detection>, PluginError> {
        let (w, h) = (
            observation.image.width as f32,
            observation.image.height as f32,
        );
        let normal = Normal::new(0.0f32, self.settings.sigma_px)
            .map_err(|e| PluginError::InvalidInput(format!("noise: {e}")))?;
        let mut out = Vec::new();
        // Draw noise for every object, wanted or not, so the noise of one
        // object does not depend on which others are asked for.
        for o in &observation.objects {
            let dx = normal.sample(&mut self.rng);
            let dy = normal.sample(&mut self.rng);
            if !labels.iter().any(|l| l == &o.label) {
                continue;
            }
            let c = Point {
                x: (o.centre.x + dx).clamp(0.0, (w - 1e-3).max(0.0)),
                y: (o.centre.y + dy).clamp(0.0, (h - 1e-3).max(0.0)),
            };
            let (sx, sy) = (c.x - o.centre.x, c.y - o.centre.y);
            out.push(Detection {
                label: o.label.clone(),
                bbox: BBox {
                    min: Point {
                        x: o.bbox.min.x + sx,
                        y: o.bbox.min.y + sy,
                    },
                    max: Point {
                        x: o.bbox.max.x + sx,
                        y: o.bbox.max.y + sy,
                    },
                },
                centre: c,
                score: 1.0,
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use explorllm_api::{ObjectKind, ObjectTruth, RgbdImage};

    fn scene() -> SimObservation {
        let obj = |label: &str, x: f32| ObjectTruth {
            label: label.into(),
            kind: ObjectKind::Letter,
            name: "O".into(),
            color: "blue".into(),
            centre: Point { x, y: 100.0 },
            bbox: BBox {
                min: Point {
                    x: x - 5.0,
                    y: 95.0,
                },
                max: Point {
                    x: x + 5.0,
                    y: 105.0,
                },
            },
            position: [0.0; 3],
            in_hand: false,
        };
        SimObservation {
            image: RgbdImage {
                width: 224,
                height: 224,
                rgb: vec![0; 224 * 224 * 3],
                depth: vec![0.0; 224 * 224],
            },
            objects: vec![obj("a", 50.0), obj("b", 120.0), obj("c", 223.5)],
            ..Default::default()
        }
    }

    #[test]
    fn noise_has_the_configured_spread_and_is_seeded() {
        let obs = scene();
        let labels: Vec<String> = vec!["a".into(), "b".into()];
        let mut d = GroundTruthDetector::default();
        d.configure("sigma_px = 7.0\nseed = 3").unwrap();
        let mut sq = 0.0f64;
        let n = 2000;
        for _ in 0..n {
            let det = d.detect(&obs, &labels).unwrap();
            assert_eq!(det.len(), 2);
            let dx = (det[1].centre.x - 120.0) as f64;
            sq += dx * dx;
            // The box moves with the centre.
            assert!((det[1].bbox.min.x - (det[1].centre.x - 5.0)).abs() < 1e-3);
        }
        let sigma = (sq / n as f64).sqrt();
        assert!((sigma - 7.0).abs() < 0.4, "measured sigma {sigma}");
        let mut a = GroundTruthDetector::new(7.0, 9).unwrap();
        let mut b = GroundTruthDetector::new(7.0, 9).unwrap();
        assert_eq!(
            a.detect(&obs, &labels).unwrap(),
            b.detect(&obs, &labels).unwrap()
        );
    }

    #[test]
    fn zero_noise_is_exact_and_centres_stay_in_the_frame() {
        let obs = scene();
        let mut d = GroundTruthDetector::new(0.0, 0).unwrap();
        let det = d
            .detect(&obs, &["c".to_string(), "missing".to_string()])
            .unwrap();
        assert_eq!(det.len(), 1);
        assert!(det[0].centre.x < 224.0 && (det[0].centre.x - 223.5).abs() < 1e-3);
        let mut noisy = GroundTruthDetector::new(50.0, 1).unwrap();
        for _ in 0..100 {
            for x in noisy.detect(&obs, &["c".to_string()]).unwrap() {
                assert!((0.0..224.0).contains(&x.centre.x) && (0.0..224.0).contains(&x.centre.y));
            }
        }
        assert!(d.configure("sigma = 3").is_err());
        assert!(d.configure("sigma_px = -1").is_err());
    }
}
