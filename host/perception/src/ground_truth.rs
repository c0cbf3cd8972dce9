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
use std::collections::HashMap;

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
    /// `clip_px`: offsets longer than this are scaled back to this length
    /// (default 0 = no clip). The authors' research code draws σ = 2.5 px and
    /// rescales offsets longer than 5 px to 4.8 px when a scene is reset.
    pub clip_px: f32,
    /// `hold_until_moved_px`: keep an object's offset until its true centre
    /// has moved more than this many pixels from where the offset was drawn
    /// (default 0 = a new offset at every detection). The research code
    /// draws an object's noise at reset and again only after the object has
    /// moved more than 5 px, so a missed pick sees the same offset again.
    /// Beware: in the built-in simulator a missed pick or an empty place
    /// moves nothing, so with a hold the next observation equals the last
    /// one bit for bit (two thirds of the SH replay transitions), and SAC's
    /// critic diverged in two of three seeds that way
    /// (`docs/results/sh-research/README.md`; `train/unchanged_fraction`
    /// in `metrics.csv` shows the share).
    pub hold_until_moved_px: f32,
}

impl Default for GroundTruthSettings {
    fn default() -> Self {
        GroundTruthSettings {
            sigma_px: DEFAULT_SIGMA_PX,
            seed: 0,
            clip_px: 0.0,
            hold_until_moved_px: 0.0,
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
    /// Held offsets per label: the true centre when drawn and the offset.
    held: HashMap<String, (Point, f32, f32)>,
}

impl GroundTruthDetector {
    /// A detector with noise `sigma_px` and noise seed `seed`.
    pub fn new(sigma_px: f32, seed: u64) -> Result<Self, PerceptionError> {
        Self::with_settings(GroundTruthSettings {
            sigma_px,
            seed,
            ..GroundTruthSettings::default()
        })
    }

    fn with_settings(settings: GroundTruthSettings) -> Result<Self, PerceptionError> {
        if !(settings.sigma_px.is_finite() && settings.sigma_px >= 0.0) {
            return Err(PerceptionError::BadSetting(format!(
                "sigma_px must be a finite number >= 0, got {}",
                settings.sigma_px
            )));
        }
        for (key, v) in [
            ("clip_px", settings.clip_px),
            ("hold_until_moved_px", settings.hold_until_moved_px),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PerceptionError::BadSetting(format!(
                    "{key} must be a finite number >= 0 (0 turns it off), got {v}"
                )));
            }
        }
        Ok(GroundTruthDetector {
            rng: ChaCha8Rng::seed_from_u64(settings.seed),
            settings,
            held: HashMap::new(),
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
                "simulator centres plus Gaussian noise (sigma {} px, clip {} px, held until moved {} px; 0 = off), for training",
                self.settings.sigma_px, self.settings.clip_px, self.settings.hold_until_moved_px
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
        let (clip, hold) = (self.settings.clip_px, self.settings.hold_until_moved_px);
        for o in &observation.objects {
            let kept = self.held.get(&o.label).and_then(|&(at, dx, dy)| {
                let moved = (o.centre.x - at.x).hypot(o.centre.y - at.y);
                (hold > 0.0 && moved <= hold).then_some((dx, dy))
            });
            let (dx, dy) = match kept {
                Some(d) => d,
                None => {
                    let (mut dx, mut dy) =
                        (normal.sample(&mut self.rng), normal.sample(&mut self.rng));
                    let len = dx.hypot(dy);
                    if clip > 0.0 && len > clip {
                        (dx, dy) = (dx * clip / len, dy * clip / len);
                    }
                    if hold > 0.0 {
                        self.held.insert(o.label.clone(), (o.centre, dx, dy));
                    }
                    (dx, dy)
                }
            };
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

    #[test]
    fn clipped_offsets_never_exceed_the_clip() {
        let obs = scene();
        let mut d = GroundTruthDetector::default();
        d.configure("sigma_px = 2.5\nclip_px = 5.0\nseed = 4")
            .unwrap();
        let (mut longest, mut clipped) = (0.0f32, 0);
        for _ in 0..2000 {
            let det = d.detect(&obs, &["b".to_string()]).unwrap();
            let len = (det[0].centre.x - 120.0).hypot(det[0].centre.y - 100.0);
            longest = longest.max(len);
            clipped += usize::from(len > 4.999);
        }
        assert!(longest <= 5.0 + 1e-4, "longest offset {longest}");
        // P(|offset| > 2σ) = e^-2 ≈ 13.5 % of 2000 draws are clipped.
        assert!((150..400).contains(&clipped), "{clipped} clipped");
        assert!(d.configure("clip_px = -1").is_err());
        assert!(d.configure("hold_until_moved_px = nan").is_err());
    }

    #[test]
    fn held_offsets_change_only_when_the_object_moves() {
        let mut obs = scene();
        let labels: Vec<String> = vec!["a".into(), "b".into()];
        let mut d = GroundTruthDetector::default();
        d.configure("sigma_px = 3.0\nhold_until_moved_px = 5.0\nseed = 2")
            .unwrap();
        let first = d.detect(&obs, &labels).unwrap();
        assert_eq!(d.detect(&obs, &labels).unwrap(), first);
        // A move within the threshold keeps the offset: the centre follows.
        obs.objects[1].centre.x += 4.0;
        let near = d.detect(&obs, &labels).unwrap();
        assert_eq!(near[0], first[0]);
        assert!((near[1].centre.x - first[1].centre.x - 4.0).abs() < 1e-3);
        // A longer move (from where the offset was drawn) draws a new one.
        obs.objects[1].centre.x += 2.0;
        let far = d.detect(&obs, &labels).unwrap();
        assert_eq!(far[0], first[0]);
        let off = |det: &Detection, x: f32| (det.centre.x - x, det.centre.y - 100.0);
        assert_ne!(off(&far[1], 126.0), off(&first[1], 120.0));
        // Without holding every call draws afresh.
        let mut fresh = GroundTruthDetector::default();
        fresh.configure("sigma_px = 3.0\nseed = 2").unwrap();
        let a = fresh.detect(&obs, &labels).unwrap();
        assert_ne!(fresh.detect(&obs, &labels).unwrap(), a);
    }

    /// The research-noise example config's detector table is accepted and
    /// means what its comments say.
    #[test]
    fn the_research_noise_example_configures() {
        // The checkout being tested (cargo sets the variable at run time),
        // not the one a shared target directory's binary was compiled in.
        let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or(env!("CARGO_MANIFEST_DIR").into());
        let path = std::path::Path::new(&dir).join("../../examples/sh-paper-research.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let doc: toml::Table = toml::from_str(&text).unwrap();
        let settings = doc["detector"]["settings"].as_table().unwrap();
        let mut d = GroundTruthDetector::default();
        d.configure(&toml::to_string(settings).unwrap()).unwrap();
        assert_eq!(d.settings.sigma_px, 2.5);
        assert_eq!(d.settings.clip_px, 5.0);
        assert_eq!(d.settings.hold_until_moved_px, 5.0);
    }
}
