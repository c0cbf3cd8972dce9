//! Simulator settings (the TOML table `SimBackend::configure` takes) and
//! the two scene presets.

use crate::error::SimError;
use serde::Deserialize;

/// Which scene and camera to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// The paper authors' scene: 0.6 × 0.6 m, x ∈ [-0.3, 0.3], y ∈ [-0.8, -0.2],
    /// 224 × 224 pixels at 2.679 mm.
    Explorllm,
    /// Ravens / CLIPort: 0.5 × 1.0 m, x ∈ [0.25, 0.75], y ∈ [-0.5, 0.5],
    /// 160 columns × 320 rows at 3.125 mm.
    Ravens,
}

/// Which reward `StepResult::reward` carries (both are always in `StepInfo`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RewardMode {
    /// The shaped dense reward of the research code (DESIGN.md §3).
    Shaped,
    /// 1 on the step that completes the task, else 0.
    Sparse,
}

/// The top-down orthographic camera of a preset.
///
/// Pixel `(col, row)` covers world `x ∈ [x_min + col·s, x_min + (col+1)·s)`
/// and `y ∈ (y_max − (row+1)·s, y_max − row·s]`: columns grow with x, rows
/// grow *against* y, so the image is a true view from above (letters read
/// the right way round).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Smallest world x of the workspace, metres.
    pub x_min: f32,
    /// Largest world y of the workspace, metres.
    pub y_max: f32,
    /// Pixel side, metres.
    pub pixel: f32,
    /// Image width (columns).
    pub width: u32,
    /// Image height (rows).
    pub height: u32,
}

impl Camera {
    /// The camera of a preset.
    pub fn of(preset: Preset) -> Camera {
        match preset {
            Preset::Explorllm => Camera {
                x_min: -0.3,
                y_max: -0.2,
                pixel: 0.6 / 224.0,
                width: 224,
                height: 224,
            },
            Preset::Ravens => Camera {
                x_min: 0.25,
                y_max: 0.5,
                pixel: 0.003125,
                width: 160,
                height: 320,
            },
        }
    }

    /// Largest world x of the workspace.
    pub fn x_max(&self) -> f32 {
        self.x_min + self.pixel * self.width as f32
    }

    /// Smallest world y of the workspace.
    pub fn y_min(&self) -> f32 {
        self.y_max - self.pixel * self.height as f32
    }

    /// World (x, y) of an image point (column, row as floats; `(0.5, 0.5)`
    /// is the centre of the top-left pixel).
    pub fn to_world(&self, col: f32, row: f32) -> (f32, f32) {
        (self.x_min + col * self.pixel, self.y_max - row * self.pixel)
    }

    /// Image point (column, row as floats) of a world (x, y).
    pub fn to_pixel(&self, x: f32, y: f32) -> (f32, f32) {
        ((x - self.x_min) / self.pixel, (self.y_max - y) / self.pixel)
    }
}

/// Every setting of the simulator. `configure` takes these as a TOML table;
/// every key is optional and unknown keys are refused.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimSettings {
    /// `preset = "explorllm" | "ravens"`: scene size and camera (default
    /// `explorllm`, the paper authors' setup).
    pub preset: Preset,
    /// `reward = "shaped" | "sparse"`: which reward `StepResult::reward` carries (default shaped).
    pub reward: RewardMode,
    /// `physics_hz`: physics substeps per simulated second (default 240, as
    /// Ravens/PyBullet; at least 240 is enforced).
    pub physics_hz: f32,
    /// `settle_cap_s`: simulated seconds after which a primitive stops
    /// waiting for the scene to rest (default 2.0).
    pub settle_cap_s: f32,
    /// `letter_scale`: metres per mesh unit in x and y for letters (default
    /// 0.003, Ravens' kitting scale: a letter is 6 cm, fits a 28-px crop of
    /// 7.5 cm and a bowl's 10 cm hollow; the research code's 0.005 gives 10 cm,
    /// DESIGN.md §6).
    pub letter_scale: f32,
    /// `letter_thickness_scale`: metres per mesh unit in z for letters
    /// (default 0.001, as the research code: letters are 2 cm thick).
    pub letter_thickness_scale: f32,
    /// `bowl_scale`: scale of `cup.obj` in x, y, z (default `[1.25, 1.25,
    /// 0.25]`, Ravens: 11.5 cm wide, 3.5 cm tall).
    pub bowl_scale: [f32; 3],
    /// `letter_mass_kg`: mass of a letter (default 0.1, Ravens' kitting template).
    pub letter_mass_kg: f32,
    /// `friction`: friction coefficient of letters and bowls (default 1.0, Ravens' URDFs).
    pub friction: f32,
    /// `table_friction`: friction of the table (default 0.5).
    pub table_friction: f32,
    /// `suction_window_m`: side of the square suction footprint, metres
    /// (default 0.016 = 6 px × 2.679 mm, the research code's 6 × 6 window).
    pub suction_window_m: f32,
    /// `suction_grid`: rays per side of the footprint (default 6, one per
    /// research-code pixel).
    pub suction_grid: u32,
    /// `suction_threshold`: fraction of the footprint that must rest on the
    /// object for suction to attach (default 0.75, research code: "> 75 %").
    pub suction_threshold: f32,
    /// `suction_tolerance_m`: how far below the first contact a footprint ray
    /// may hit and still count as resting on material (default 0.004: a
    /// compliant cup seals over ~4 mm of relief).
    pub suction_tolerance_m: f32,
    /// `lift_height_m`: height of the suction tip after a pick (default 0.10).
    pub lift_height_m: f32,
    /// `failed_pick_penalty`: reward of a short-task pick that does not
    /// attach (default −0.1, the research code's). With γ = 0.9 and a
    /// retry that may succeed, a miss costs the critic little more than
    /// this, so where on a letter the suction holds is a small difference
    /// in Q (`docs/results/sh-research`); a larger penalty is an
    /// experiment, not the paper's reward. Zero or negative.
    pub failed_pick_penalty: f32,
    /// `sh_success_radius_m`: short task success radius, letter to bowl in
    /// xy (default 0.05, research code).
    pub sh_success_radius_m: f32,
    /// `lh_success_radius_m`: long task success radius (default 0.07, research code).
    pub lh_success_radius_m: f32,
    /// `depth_noise_m`: standard deviation of Gaussian noise added to every
    /// depth pixel, metres (default 0 = off).
    pub depth_noise_m: f32,
    /// `colour_jitter`: per-episode lighting jitter: each channel's gain is
    /// drawn from `[1 − j, 1 + j]` at reset (default 0 = off).
    pub colour_jitter: f32,
    /// `colour_noise`: standard deviation of per-pixel Gaussian colour noise,
    /// in 8-bit levels (default 0 = off).
    pub colour_noise: f32,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            preset: Preset::Explorllm,
            reward: RewardMode::Shaped,
            physics_hz: 240.0,
            settle_cap_s: 2.0,
            letter_scale: 0.003,
            letter_thickness_scale: 0.001,
            bowl_scale: [1.25, 1.25, 0.25],
            letter_mass_kg: 0.1,
            friction: 1.0,
            table_friction: 0.5,
            suction_window_m: 0.016,
            suction_grid: 6,
            suction_threshold: 0.75,
            suction_tolerance_m: 0.004,
            lift_height_m: 0.10,
            failed_pick_penalty: crate::task::SH_FAILED_PICK_PENALTY,
            sh_success_radius_m: 0.05,
            lh_success_radius_m: 0.07,
            depth_noise_m: 0.0,
            colour_jitter: 0.0,
            colour_noise: 0.0,
        }
    }
}

impl SimSettings {
    /// Parses and checks a TOML settings string (empty = defaults).
    pub fn from_toml(text: &str) -> Result<SimSettings, SimError> {
        let s: SimSettings = if text.trim().is_empty() {
            SimSettings::default()
        } else {
            toml::from_str(text).map_err(|e| SimError::Settings(e.to_string()))?
        };
        s.check()?;
        Ok(s)
    }

    /// Refuses values that would make the simulation meaningless.
    pub fn check(&self) -> Result<(), SimError> {
        let positive = [
            ("settle_cap_s", self.settle_cap_s),
            ("letter_scale", self.letter_scale),
            ("letter_thickness_scale", self.letter_thickness_scale),
            ("bowl_scale[0]", self.bowl_scale[0]),
            ("bowl_scale[1]", self.bowl_scale[1]),
            ("bowl_scale[2]", self.bowl_scale[2]),
            ("letter_mass_kg", self.letter_mass_kg),
            ("suction_window_m", self.suction_window_m),
            ("lift_height_m", self.lift_height_m),
            ("sh_success_radius_m", self.sh_success_radius_m),
            ("lh_success_radius_m", self.lh_success_radius_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::Settings(format!(
                    "`{name}` must be a positive number, got {v}"
                )));
            }
        }
        let non_negative = [
            ("friction", self.friction),
            ("table_friction", self.table_friction),
            ("suction_tolerance_m", self.suction_tolerance_m),
            ("depth_noise_m", self.depth_noise_m),
            ("colour_jitter", self.colour_jitter),
            ("colour_noise", self.colour_noise),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::Settings(format!(
                    "`{name}` must be zero or positive, got {v}"
                )));
            }
        }
        if !(self.failed_pick_penalty.is_finite() && self.failed_pick_penalty <= 0.0) {
            return Err(SimError::Settings(format!(
                "`failed_pick_penalty` must be zero or negative (a reward for missing would teach \
                 missing), got {}",
                self.failed_pick_penalty
            )));
        }
        if !(self.physics_hz.is_finite() && (240.0..=10_000.0).contains(&self.physics_hz)) {
            return Err(SimError::Settings(format!(
                "`physics_hz` must be between 240 and 10000, got {}",
                self.physics_hz
            )));
        }
        if !(self.suction_threshold > 0.0 && self.suction_threshold < 1.0) {
            return Err(SimError::Settings(format!(
                "`suction_threshold` must be in (0, 1), got {}",
                self.suction_threshold
            )));
        }
        if !(1..=32).contains(&self.suction_grid) {
            return Err(SimError::Settings(format!(
                "`suction_grid` must be 1 to 32, got {}",
                self.suction_grid
            )));
        }
        if self.colour_jitter >= 1.0 {
            return Err(SimError::Settings(format!(
                "`colour_jitter` must be below 1, got {}",
                self.colour_jitter
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_is_default_and_keys_parse() {
        assert_eq!(SimSettings::from_toml("").unwrap(), SimSettings::default());
        let s = SimSettings::from_toml(
            "preset = \"ravens\"\nreward = \"sparse\"\ndepth_noise_m = 0.001",
        )
        .unwrap();
        assert_eq!(s.preset, Preset::Ravens);
        assert_eq!(s.reward, RewardMode::Sparse);
        assert_eq!(s.depth_noise_m, 0.001);
    }

    #[test]
    fn typos_and_bad_values_are_refused() {
        assert!(SimSettings::from_toml("presett = \"ravens\"").is_err());
        assert!(SimSettings::from_toml("physics_hz = 60").is_err());
        assert!(SimSettings::from_toml("letter_scale = nan").is_err());
        assert!(SimSettings::from_toml("preset = \"bullet\"").is_err());
    }

    #[test]
    fn camera_round_trips() {
        for p in [Preset::Explorllm, Preset::Ravens] {
            let c = Camera::of(p);
            let (x, y) = c.to_world(10.5, 20.25);
            let (u, v) = c.to_pixel(x, y);
            assert!((u - 10.5).abs() < 1e-3 && (v - 20.25).abs() < 1e-3);
        }
        let c = Camera::of(Preset::Explorllm);
        assert!((c.x_max() - 0.3).abs() < 1e-6 && (c.y_min() + 0.8).abs() < 1e-6);
    }
}
