//! The whole pixel detector: frame + wanted labels → one box per label found.
//!
//! 1. The table colour is the frame's median colour.
//! 2. Every pixel is given the nearest wanted colour, or the table
//!    ([`ColorClassifier`]); with a label that names no colour, every
//!    palette colour is a candidate.
//! 3. Four-connected components of one colour (cut at height steps above
//!    `max_height_step`); specks below `min_area_px` are dropped.
//! 4. Bowl or letter by size: a bowl's footprint is several times a letter's.
//! 5. Letters are scored by the IoU of their best-rotated silhouette.
//! 6. Labels and components are paired greedily, best score first, each
//!    used once; a pair below its threshold is not a detection.

use alloc::string::String;
use alloc::vec::Vec;

use crate::color::{ColorClassifier, ColorTolerance, PALETTE, median_rgb};
use crate::image::{ImageView, VisionError};
use crate::label::{LabelKind, WantedLabel};
use crate::letters::LetterBank;
use crate::math::sqrt;
use crate::segment::{Component, components};
use crate::silhouette::{Chirality, match_offsets};

/// Settings of the pixel detector. Defaults suit the `explorllm-sim`
/// renderer of the `explorllm` preset (224 × 224 px at 2.679 mm/px, letters
/// at 0.003 m per mesh unit, bowls 11.5 cm across).
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorConfig {
    /// Components smaller than this are noise (px).
    pub min_area_px: usize,
    /// A component at least this large is a bowl, smaller ones are letters (px).
    pub bowl_min_area_px: usize,
    /// Scale of the letter silhouettes in px per mesh unit; `None` scales
    /// each silhouette to the component's area.
    pub letter_px_per_unit: Option<f32>,
    /// Which chirality of the silhouettes the camera shows.
    pub chirality: Chirality,
    /// Step of the coarse rotation search, degrees.
    pub angle_step_deg: f32,
    /// Smallest silhouette IoU accepted as the wanted letter.
    pub min_letter_iou: f32,
    /// Neighbouring pixels whose heights differ by more than this (metres)
    /// belong to different components.
    pub max_height_step: f32,
    /// Colour classifier tolerances.
    pub color: ColorTolerance,
    /// Size of a pixel on the table, metres (the `explorllm` preset: 2.679 mm).
    pub pixel_size_m: f32,
    /// Upper envelope of an empty bowl's heightmap: `(radius from its
    /// centre, highest surface at that radius)`, metres, piecewise linear;
    /// nothing of the bowl lies beyond the last radius. Inside a bowl-sized
    /// component, pixels above this envelope (plus `raised_margin_m`) belong
    /// to something resting in or on the bowl — a letter of the bowl's own
    /// colour, which colour alone cannot separate. Empty to disable.
    pub bowl_envelope: Vec<[f32; 2]>,
    /// Height above the bowl envelope that counts as raised, metres (a
    /// letter is 2 cm thick).
    pub raised_margin_m: f32,
    /// A letter seen edge-on (standing or steeply tilted, e.g. wedged in a
    /// bowl) shows no silhouette. A coloured letter label still unanswered
    /// after silhouette matching takes the largest unused letter-sized
    /// component of its colour with at least this many pixels and a mean
    /// height of at least `fallback_min_height_m` (above a bowl's hollow,
    /// whose patches show through an O's hole). 0 disables the fallback.
    pub fallback_min_area_px: usize,
    /// See `fallback_min_area_px`, metres.
    pub fallback_min_height_m: f32,
    /// The table's true colour, for white balance: every pixel's channels
    /// are scaled so that the frame's median colour (the table) has this
    /// colour's chromaticity, undoing a global tint (`colour_jitter` in the
    /// simulator). `None` turns white balance off.
    pub table_rgb: Option<[u8; 3]>,
    /// Replace isolated class labels (at most 2 of their 3 × 3 neighbourhood)
    /// by the neighbourhood's majority (5 or more), against per-pixel colour
    /// noise; strokes 2 px wide survive.
    pub despeckle: bool,
}

/// The envelope of `explorllm-sim`'s bowl (Ravens `cup.obj` scaled 1.25,
/// 1.25, 0.25): the highest rendered height per radius over 300 bowls at
/// random yaw (100 NO scenes, 0.5-px radius bins), rounded up. The hollow
/// rises from 6.8 mm to 10.4 mm, the wall from 3.6 cm radius to the 3.51 cm
/// rim at 4.55 cm, the rim ends at 6.1 cm.
pub const SIM_BOWL_ENVELOPE: [[f32; 2]; 11] = [
    [0.0, 0.0069],
    [0.028, 0.0105],
    [0.0362, 0.0110],
    [0.0375, 0.0164],
    [0.0388, 0.0204],
    [0.0402, 0.0245],
    [0.0415, 0.0280],
    [0.0429, 0.0317],
    [0.0442, 0.0346],
    [0.0455, 0.0352],
    [0.0610, 0.0352],
];

/// Silhouette IoU above which a component is taken to be that letter and
/// not an edge-on or tilted view of another. Flat letters in the
/// simulator's frames match their own silhouette at 0.85–0.98; the thin
/// strip of an edge-on letter matches thin letters (L, T) at up to ~0.6,
/// and a letter tilted on a bowl's rim, foreshortened, matches others at
/// up to ~0.7 (a G on a rim matched E at 0.70).
pub const CLEARLY_A_LETTER_IOU: f32 = 0.8;

/// The envelope's height at `r` metres, `None` beyond its last radius.
fn envelope_at(env: &[[f32; 2]], r: f32) -> Option<f32> {
    let last = env.last()?;
    if r > last[0] {
        return None;
    }
    let k = env.iter().position(|p| p[0] >= r).unwrap_or(env.len() - 1);
    if k == 0 {
        return Some(env[0][1]);
    }
    let (a, b) = (env[k - 1], env[k]);
    let t = if b[0] > a[0] {
        (r - a[0]) / (b[0] - a[0])
    } else {
        1.0
    };
    Some(a[1] + t * (b[1] - a[1]))
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            min_area_px: 12,
            bowl_min_area_px: 600,
            // 0.003 m per mesh unit (the simulator's letter scale) over 2.679 mm per px.
            letter_px_per_unit: Some(0.003 / 0.002679),
            // The simulator's camera maps world y to rows top-down, which
            // mirrors the meshes' x-y plane.
            chirality: Chirality::Mirrored,
            angle_step_deg: 6.0,
            min_letter_iou: 0.45,
            max_height_step: f32::INFINITY,
            color: ColorTolerance::default(),
            pixel_size_m: 0.002679,
            bowl_envelope: SIM_BOWL_ENVELOPE.to_vec(),
            raised_margin_m: 0.005,
            fallback_min_area_px: 25,
            fallback_min_height_m: 0.014,
            // explorllm-sim's table, `TABLE_RGB`.
            table_rgb: Some([105, 105, 110]),
            despeckle: true,
        }
    }
}

impl DetectorConfig {
    /// Applies `key = value` lines (a flat TOML table; `#` starts a
    /// comment). Unknown keys and bad values are errors naming the key.
    pub fn apply_settings(&mut self, settings: &str) -> Result<(), VisionError> {
        for raw in settings.lines() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let (key, value) = line.split_once('=').ok_or_else(|| {
                VisionError::BadSetting(alloc::format!("{line:?} is not `key = value`"))
            })?;
            let key = key.trim();
            let value = value.trim().trim_matches('"');
            let num = || {
                value
                    .parse::<f32>()
                    .ok()
                    .filter(|v| v.is_finite() && *v >= 0.0)
                    .ok_or_else(|| {
                        VisionError::BadSetting(alloc::format!(
                            "{key} must be a non-negative number, got {value:?}"
                        ))
                    })
            };
            match key {
                "min_area_px" => self.min_area_px = num()? as usize,
                "bowl_min_area_px" => self.bowl_min_area_px = num()? as usize,
                "letter_px_per_unit" => {
                    self.letter_px_per_unit = if value == "auto" { None } else { Some(num()?) }
                }
                "chirality" => {
                    self.chirality = match value {
                        "upright" => Chirality::Upright,
                        "mirrored" => Chirality::Mirrored,
                        "both" => Chirality::Both,
                        _ => {
                            return Err(VisionError::BadSetting(alloc::format!(
                                "chirality must be upright, mirrored or both, got {value:?}"
                            )));
                        }
                    }
                }
                "angle_step_deg" => self.angle_step_deg = num()?.max(0.5),
                "min_letter_iou" => self.min_letter_iou = num()?,
                "max_height_step" => self.max_height_step = num()?,
                "chroma_sigma" => self.color.chroma_sigma = num()?,
                "brightness_ratio" => self.color.brightness_ratio = num()?.max(1.0),
                "max_color_distance" => self.color.max_distance = num()?,
                "pixel_size_m" => self.pixel_size_m = num()?.max(1e-6),
                "raised_margin_m" => self.raised_margin_m = num()?,
                "fallback_min_area_px" => self.fallback_min_area_px = num()? as usize,
                "fallback_min_height_m, white_balance, despeckle" => {
                    self.fallback_min_height_m = num()?
                }
                "white_balance" | "despeckle" => {
                    let on = match value {
                        "true" => true,
                        "false" => false,
                        _ => {
                            return Err(VisionError::BadSetting(alloc::format!(
                                "{key} must be true or false, got {value:?}"
                            )));
                        }
                    };
                    if key == "despeckle" {
                        self.despeckle = on;
                    } else {
                        self.table_rgb = on.then_some([105, 105, 110]);
                    }
                }
                "split_raised" => match value {
                    "true" => self.bowl_envelope = SIM_BOWL_ENVELOPE.to_vec(),
                    "false" => self.bowl_envelope.clear(),
                    _ => {
                        return Err(VisionError::BadSetting(alloc::format!(
                            "split_raised must be true or false, got {value:?}"
                        )));
                    }
                },
                _ => {
                    return Err(VisionError::BadSetting(alloc::format!(
                        "unknown key {key:?}; known: min_area_px, bowl_min_area_px, \
                         letter_px_per_unit, chirality, angle_step_deg, min_letter_iou, \
                         max_height_step, chroma_sigma, brightness_ratio, max_color_distance, \
                         pixel_size_m, raised_margin_m, split_raised, fallback_min_area_px, \
                         fallback_min_height_m, white_balance, despeckle"
                    )));
                }
            }
        }
        Ok(())
    }
}

/// One wanted label found in the frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// Index of the label in the request.
    pub label: usize,
    /// Centroid of the object's visible pixels, `(x, y)` px.
    pub centre: [f32; 2],
    /// `[x_min, y_min, x_max, y_max]` px, max exclusive.
    pub bbox: [f32; 4],
    /// Confidence in `[0, 1]`: silhouette IoU for letters, disc fill for bowls.
    pub score: f32,
    /// The letter the silhouette matched best (letters only).
    pub letter: Option<char>,
}

/// The pixel detector, with its letter silhouettes built once.
#[derive(Debug, Clone)]
pub struct PixelDetectorCore {
    /// Its settings.
    pub config: DetectorConfig,
    bank: LetterBank,
}

impl Default for PixelDetectorCore {
    fn default() -> Self {
        Self::new(DetectorConfig::default())
    }
}

/// How round and full a component is: its area over the area of the disc
/// with the same second moment (1 for a filled disc, below for rings, bars
/// and bitten discs).
pub fn disc_fill(c: &Component, width: usize) -> f32 {
    let off = c.offsets(width);
    let m2: f32 =
        off.iter().map(|o| o[0] * o[0] + o[1] * o[1]).sum::<f32>() / off.len().max(1) as f32;
    // A filled disc of radius r has mean squared radius r²/2.
    let r2 = 2.0 * m2;
    let disc = core::f32::consts::PI * r2;
    if disc <= 0.0 {
        0.0
    } else {
        (c.area() as f32 / disc).min(1.0)
    }
}

/// Per-channel gains that give the observed table colour the chromaticity
/// of `reference` while keeping its brightness; ones without a reference.
fn white_balance_gains(table: [u8; 3], reference: Option<[u8; 3]>) -> [f32; 3] {
    let Some(r) = reference else {
        return [1.0; 3];
    };
    let t = [
        table[0] as f32 + 1.0,
        table[1] as f32 + 1.0,
        table[2] as f32 + 1.0,
    ];
    let r = [r[0] as f32 + 1.0, r[1] as f32 + 1.0, r[2] as f32 + 1.0];
    let scale = (t[0] + t[1] + t[2]) / (r[0] + r[1] + r[2]);
    [
        r[0] * scale / t[0],
        r[1] * scale / t[1],
        r[2] * scale / t[2],
    ]
}

/// Isolated labels (own class at most 2 of the 3 × 3 neighbourhood) take
/// the neighbourhood's majority class when it has 5 or more pixels.
fn despeckle(classes: &mut [u8], w: usize, h: usize) {
    let src = classes.to_vec();
    for y in 0..h {
        for x in 0..w {
            let own = src[y * w + x];
            let mut counts = [0u8; 256];
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    counts[src[yy * w + xx] as usize] += 1;
                }
            }
            if counts[own as usize] > 2 {
                continue;
            }
            if let Some((k, _)) = counts
                .iter()
                .enumerate()
                .filter(|(_, n)| **n >= 5)
                .max_by_key(|(_, n)| **n)
            {
                classes[y * w + x] = k as u8;
            }
        }
    }
}

/// Splits a bowl-sized component into the bowl and what rests on it:
/// pixels higher than the bowl envelope at their radius (or beyond its
/// rim) are raised. The centre is re-estimated from the bowl part once.
/// Returns the bowl part and the raised parts (connected, at least
/// `min_area` pixels each).
fn split_raised(
    c: &Component,
    img: &ImageView<'_>,
    cfg: &DetectorConfig,
) -> (Component, Vec<Component>) {
    let w = img.width;
    let px = cfg.pixel_size_m;
    // Tolerance of one pixel in radius for the centre estimate.
    let tol = px;
    let mut centre = c.centroid;
    let mut raised = alloc::vec![false; c.area()];
    for _ in 0..2 {
        for (k, &i) in c.pixels.iter().enumerate() {
            let x = (i as usize % w) as f32 + 0.5 - centre[0];
            let y = (i as usize / w) as f32 + 0.5 - centre[1];
            let r = sqrt(x * x + y * y) * px;
            let h = img.depth[i as usize];
            raised[k] = match envelope_at(&cfg.bowl_envelope, (r - tol).max(0.0)) {
                None => true,
                Some(_) => {
                    let e = envelope_at(&cfg.bowl_envelope, r + tol)
                        .unwrap_or_else(|| cfg.bowl_envelope.last().map_or(0.0, |p| p[1]));
                    h > e + cfg.raised_margin_m
                }
            };
        }
        let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0usize);
        for (k, &i) in c.pixels.iter().enumerate() {
            if !raised[k] {
                sx += (i as usize % w) as f64 + 0.5;
                sy += (i as usize / w) as f64 + 0.5;
                n += 1;
            }
        }
        if n == 0 {
            break;
        }
        centre = [(sx / n as f64) as f32, (sy / n as f64) as f32];
    }
    if !raised.iter().any(|&r| r) {
        return (c.clone(), Vec::new());
    }
    let bowl_pixels: Vec<u32> = c
        .pixels
        .iter()
        .zip(&raised)
        .filter(|(_, r)| !**r)
        .map(|(p, _)| *p)
        .collect();
    // Raised pixels as their own components.
    let mut classes = alloc::vec![0u8; img.len()];
    for (k, &i) in c.pixels.iter().enumerate() {
        if raised[k] {
            classes[i as usize] = 1;
        }
    }
    let mut parts = components(
        &classes,
        img.depth,
        w,
        img.height,
        cfg.max_height_step,
        cfg.min_area_px,
    );
    for p in &mut parts {
        p.class = c.class;
    }
    (
        Component::from_pixels(c.class, bowl_pixels, w, img.depth),
        parts,
    )
}

impl PixelDetectorCore {
    /// A detector with the given settings.
    pub fn new(config: DetectorConfig) -> Self {
        PixelDetectorCore {
            config,
            bank: LetterBank::new(),
        }
    }

    /// True when the component's silhouette matches some letter other than
    /// `wanted` well (IoU at least [`CLEARLY_A_LETTER_IOU`]): then it is that
    /// letter, not an edge-on view of the wanted one.
    fn clearly_another_letter(&self, c: &Component, width: usize, wanted: Option<char>) -> bool {
        let cfg = &self.config;
        let offsets = c.offsets(width);
        self.bank.iter().any(|(ch, t)| {
            Some(ch) != wanted
                && match_offsets(
                    &offsets,
                    t,
                    cfg.letter_px_per_unit,
                    cfg.chirality,
                    cfg.angle_step_deg,
                )
                .iou >= CLEARLY_A_LETTER_IOU
        })
    }

    /// Parses labels; the error names the first bad one.
    pub fn parse_labels<S: AsRef<str>>(labels: &[S]) -> Result<Vec<WantedLabel>, VisionError> {
        labels
            .iter()
            .map(|l| WantedLabel::parse(l.as_ref()))
            .collect()
    }

    /// Finds the wanted labels in the frame. Labels not found are absent.
    pub fn detect(&self, img: &ImageView<'_>, labels: &[WantedLabel]) -> Vec<Found> {
        if img.is_empty() || labels.is_empty() {
            return Vec::new();
        }
        let cfg = &self.config;
        // Candidate colours: those the labels name, or all when one names none.
        let mut colors: Vec<usize> = Vec::new();
        if labels.iter().any(|l| l.color.is_none()) {
            colors.extend(0..PALETTE.len());
        } else {
            for l in labels {
                if let Some(c) = l.color
                    && !colors.contains(&c)
                {
                    colors.push(c);
                }
            }
        }
        let refs: Vec<[u8; 3]> = colors.iter().map(|&c| PALETTE[c].rgb).collect();
        let table = median_rgb(img.rgb);
        let gains = white_balance_gains(table, cfg.table_rgb);
        let balance = |p: [u8; 3]| -> [u8; 3] {
            let g = |c: usize| (p[c] as f32 * gains[c]).clamp(0.0, 255.0) as u8;
            [g(0), g(1), g(2)]
        };
        let classifier = ColorClassifier::new(&refs, balance(table), cfg.color);
        let mut classes = alloc::vec![0u8; img.len()];
        // Rendered frames have long runs of one colour (the table above
        // all): remember the last answer.
        let mut last: Option<([u8; 3], u8)> = None;
        for (i, class) in classes.iter_mut().enumerate() {
            let rgb = img.rgb_at(i);
            *class = match last {
                Some((c, k)) if c == rgb => k,
                _ => {
                    let k = classifier
                        .classify(balance(rgb))
                        .map_or(0, |(k, _)| k as u8 + 1);
                    last = Some((rgb, k));
                    k
                }
            };
        }
        if cfg.despeckle {
            despeckle(&mut classes, img.width, img.height);
        }
        let mut comps = Vec::new();
        for c in components(
            &classes,
            img.depth,
            img.width,
            img.height,
            cfg.max_height_step,
            cfg.min_area_px,
        ) {
            if c.area() >= cfg.bowl_min_area_px && !cfg.bowl_envelope.is_empty() {
                let (bowl, parts) = split_raised(&c, img, cfg);
                comps.push(bowl);
                comps.extend(parts);
            } else {
                comps.push(c);
            }
        }

        // Score every compatible (label, component) pair.
        let mut pairs: Vec<(f32, usize, usize, Option<char>)> = Vec::new();
        for (ci, c) in comps.iter().enumerate() {
            let color = colors[c.class];
            let is_bowl = c.area() >= cfg.bowl_min_area_px;
            let offsets = if is_bowl {
                Vec::new()
            } else {
                c.offsets(img.width)
            };
            let mut letter_scores: Vec<(char, f32)> = Vec::new();
            let mut letter_score = |ch: char| -> f32 {
                if let Some(&(_, s)) = letter_scores.iter().find(|(l, _)| *l == ch) {
                    return s;
                }
                let s = self.bank.get(ch).map_or(0.0, |t| {
                    match_offsets(
                        &offsets,
                        t,
                        cfg.letter_px_per_unit,
                        cfg.chirality,
                        cfg.angle_step_deg,
                    )
                    .iou
                });
                letter_scores.push((ch, s));
                s
            };
            for (li, l) in labels.iter().enumerate() {
                if l.color.is_some_and(|lc| lc != color) {
                    continue;
                }
                match (l.kind, is_bowl) {
                    (LabelKind::Bowl, true) => pairs.push((disc_fill(c, img.width), li, ci, None)),
                    (LabelKind::Letter, false) => {
                        let (score, ch) = match l.letter {
                            Some(ch) => (letter_score(ch), Some(ch)),
                            None => {
                                let mut best = (0.0f32, None);
                                for (ch, _) in
                                    crate::letters::LETTER_MESHES.iter().map(|m| (m.0, ()))
                                {
                                    let s = letter_score(ch);
                                    if s > best.0 {
                                        best = (s, Some(ch));
                                    }
                                }
                                best
                            }
                        };
                        if score >= cfg.min_letter_iou {
                            pairs.push((score, li, ci, ch));
                        }
                    }
                    _ => {}
                }
            }
        }
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut label_used = alloc::vec![false; labels.len()];
        let mut comp_used = alloc::vec![false; comps.len()];
        let mut out = Vec::new();
        for (score, li, ci, ch) in pairs {
            if label_used[li] || comp_used[ci] {
                continue;
            }
            label_used[li] = true;
            comp_used[ci] = true;
            let c = &comps[ci];
            out.push(Found {
                label: li,
                centre: c.centroid,
                bbox: [
                    c.bbox[0] as f32,
                    c.bbox[1] as f32,
                    c.bbox[2] as f32,
                    c.bbox[3] as f32,
                ],
                score: score.clamp(0.0, 1.0),
                letter: ch,
            });
        }
        // Colour alone, for coloured labels still unanswered: an edge-on
        // letter (no silhouette), or a bowl mostly covered by letters (too
        // little of it shows to be bowl-sized; its pieces are gathered).
        if cfg.fallback_min_area_px > 0 {
            for (li, l) in labels.iter().enumerate() {
                let Some(color) = l.color else { continue };
                if label_used[li] {
                    continue;
                }
                let bowl = l.kind == LabelKind::Bowl;
                let pick = (0..comps.len())
                    .filter(|&ci| {
                        let c = &comps[ci];
                        !comp_used[ci]
                            && colors[c.class] == color
                            && c.area() < cfg.bowl_min_area_px
                            && if bowl {
                                c.area() >= cfg.bowl_min_area_px / 4
                            } else {
                                c.area() >= cfg.fallback_min_area_px
                                    && c.mean_height >= cfg.fallback_min_height_m
                            }
                            && !self.clearly_another_letter(c, img.width, l.letter)
                    })
                    .max_by_key(|&ci| comps[ci].area());
                let Some(ci) = pick else { continue };
                label_used[li] = true;
                comp_used[ci] = true;
                let mut found = comps[ci].clone();
                if bowl {
                    // Pieces of the same bowl lie within its diameter.
                    let reach =
                        2.0 * cfg.bowl_envelope.last().map_or(0.06, |p| p[0]) / cfg.pixel_size_m;
                    let mut pixels = found.pixels.clone();
                    for cj in 0..comps.len() {
                        let c = &comps[cj];
                        if !comp_used[cj]
                            && colors[c.class] == color
                            && c.area() < cfg.bowl_min_area_px
                            && centre_error(c.centroid, found.centroid) <= reach
                            && !self.clearly_another_letter(c, img.width, None)
                        {
                            comp_used[cj] = true;
                            pixels.extend_from_slice(&c.pixels);
                        }
                    }
                    found = Component::from_pixels(found.class, pixels, img.width, img.depth);
                }
                out.push(Found {
                    label: li,
                    centre: found.centroid,
                    bbox: [
                        found.bbox[0] as f32,
                        found.bbox[1] as f32,
                        found.bbox[2] as f32,
                        found.bbox[3] as f32,
                    ],
                    // Colour (and height) only: a low confidence.
                    score: 0.25,
                    letter: l.letter,
                });
            }
        }
        out.sort_by_key(|f| f.label);
        out
    }
}

/// Mean distance between matched centres, for quick checks in tests.
pub fn centre_error(a: [f32; 2], b: [f32; 2]) -> f32 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    sqrt(dx * dx + dy * dy)
}

/// Labels as text, for error messages.
pub fn describe(labels: &[WantedLabel]) -> String {
    let mut s = String::new();
    for (i, l) in labels.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        if let Some(c) = l.color {
            s.push_str(PALETTE[c].name);
            s.push(' ');
        }
        match l.kind {
            LabelKind::Bowl => s.push_str("bowl"),
            LabelKind::Letter => {
                s.push_str("letter");
                if let Some(ch) = l.letter {
                    s.push(' ');
                    s.push(ch);
                }
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::color::color_index;
    use alloc::vec;

    /// A synthetic frame: a grey table, a shaded disc bowl (darker floor,
    /// brighter rim, 3.5 cm tall) and letters rendered from the silhouettes.
    struct Frame {
        w: usize,
        rgb: Vec<u8>,
        depth: Vec<f32>,
    }

    impl Frame {
        fn new(w: usize) -> Self {
            let mut rgb = vec![0u8; w * w * 3];
            for px in rgb.chunks_exact_mut(3) {
                px.copy_from_slice(&[128, 124, 118]);
            }
            Frame {
                w,
                rgb,
                depth: vec![0.0; w * w],
            }
        }
        fn paint(&mut self, i: usize, c: [u8; 3], shade: f32, h: f32) {
            for (k, &ck) in c.iter().enumerate() {
                self.rgb[3 * i + k] = (ck as f32 * shade).min(255.0) as u8;
            }
            self.depth[i] = h;
        }
        fn bowl(&mut self, centre: [f32; 2], radius: f32, color: &str) -> [f32; 2] {
            let c = PALETTE[color_index(color).unwrap()].rgb;
            let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
            for i in 0..self.w * self.w {
                let (x, y) = ((i % self.w) as f32 + 0.5, (i / self.w) as f32 + 0.5);
                let r = sqrt((x - centre[0]).powi(2) + (y - centre[1]).powi(2));
                if r <= radius {
                    let t = r / radius;
                    self.paint(i, c, 0.65 + 0.4 * t, 0.002 + 0.033 * t * t);
                    sx += x;
                    sy += y;
                    n += 1.0;
                }
            }
            [sx / n, sy / n]
        }
        fn letter(
            &mut self,
            bank: &LetterBank,
            ch: char,
            centre: [f32; 2],
            angle: f32,
            color: &str,
        ) -> [f32; 2] {
            let c = PALETTE[color_index(color).unwrap()].rgb;
            let mask = bank
                .get(ch)
                .unwrap()
                .render(self.w, self.w, centre, angle, 1.1, false);
            let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
            for (i, &on) in mask.iter().enumerate() {
                if on {
                    let base = self.depth[i];
                    self.paint(i, c, 0.95, base + 0.02);
                    sx += (i % self.w) as f32 + 0.5;
                    sy += (i / self.w) as f32 + 0.5;
                    n += 1.0;
                }
            }
            [sx / n, sy / n]
        }
    }

    fn labels(names: &[&str]) -> Vec<WantedLabel> {
        PixelDetectorCore::parse_labels(names).unwrap()
    }

    #[test]
    fn finds_letters_and_bowls_in_a_synthetic_frame() {
        let det = PixelDetectorCore::default();
        let bank = LetterBank::new();
        let mut f = Frame::new(224);
        let truth = [
            f.letter(&bank, 'O', [40.0, 50.0], 0.4, "blue"),
            f.letter(&bank, 'R', [110.0, 40.0], 2.0, "yellow"),
            f.letter(&bank, 'V', [180.0, 60.0], 4.0, "green"),
            f.bowl([50.0, 160.0], 21.5, "yellow"),
            f.bowl([120.0, 120.0], 21.5, "green"),
            f.bowl([185.0, 175.0], 21.5, "blue"),
        ];
        let want = labels(&[
            "blue letter O",
            "yellow letter R",
            "green letter V",
            "yellow bowl",
            "green bowl",
            "blue bowl",
        ]);
        let img = ImageView::new(224, 224, &f.rgb, &f.depth).unwrap();
        let found = det.detect(&img, &want);
        assert_eq!(found.len(), 6, "{found:?}");
        for (k, d) in found.iter().enumerate() {
            assert_eq!(d.label, k);
            assert!(
                centre_error(d.centre, truth[k]) < 0.5,
                "{k}: {d:?} vs {:?}",
                truth[k]
            );
            assert!(d.score > 0.6, "{d:?}");
        }
        // Same frame, letters named without colour.
        let found = det.detect(&img, &labels(&["letter V", "letter O", "letter R"]));
        assert_eq!(found.len(), 3);
        assert!(centre_error(found[0].centre, truth[2]) < 0.5);
        assert!(centre_error(found[1].centre, truth[0]) < 0.5);
        assert!(centre_error(found[2].centre, truth[1]) < 0.5);
    }

    #[test]
    fn a_letter_in_a_bowl_of_its_own_colour_is_split_off_by_height() {
        let det = PixelDetectorCore::default();
        let bank = LetterBank::new();
        let mut f = Frame::new(128);
        f.bowl([64.0, 64.0], 21.5, "yellow");
        let letter = f.letter(&bank, 'R', [62.0, 66.0], 0.8, "yellow");
        let img = ImageView::new(128, 128, &f.rgb, &f.depth).unwrap();
        let found = det.detect(&img, &labels(&["yellow letter R", "yellow bowl"]));
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(
            centre_error(found[0].centre, letter) < 0.5,
            "{found:?} vs {letter:?}"
        );
        assert!(found[0].score > 0.6);
        // Without the split the two are one bowl-sized blob and the letter is lost.
        let mut cfg = DetectorConfig::default();
        cfg.apply_settings("split_raised = false").unwrap();
        let found =
            PixelDetectorCore::new(cfg).detect(&img, &labels(&["yellow letter R", "yellow bowl"]));
        assert_eq!(found.len(), 1);
    }

    #[test]
    fn an_edge_on_letter_is_found_by_colour_and_height_with_a_low_score() {
        let det = PixelDetectorCore::default();
        let mut f = Frame::new(64);
        let green = PALETTE[color_index("green").unwrap()].rgb;
        for y in 20..36 {
            for x in 30..33 {
                f.paint(y * 64 + x, green, 0.9, 0.03);
            }
        }
        let img = ImageView::new(64, 64, &f.rgb, &f.depth).unwrap();
        let found = det.detect(&img, &labels(&["green letter V"]));
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(
            (found[0].centre[0] - 31.5).abs() < 1e-3 && (found[0].centre[1] - 28.0).abs() < 1e-3
        );
        assert!(found[0].score < 0.3);
        // A flat patch at the height of a bowl's hollow is not a letter.
        let mut f = Frame::new(64);
        for y in 20..36 {
            for x in 30..33 {
                f.paint(y * 64 + x, green, 0.9, 0.008);
            }
        }
        let img = ImageView::new(64, 64, &f.rgb, &f.depth).unwrap();
        assert!(det.detect(&img, &labels(&["green letter V"])).is_empty());
    }

    #[test]
    fn a_tinted_speckled_frame_is_white_balanced_and_despeckled() {
        let bank = LetterBank::new();
        let mut f = Frame::new(160);
        // The synthetic table is (128, 124, 118); tell the detector so.
        let mut cfg = DetectorConfig {
            table_rgb: Some([128, 124, 118]),
            ..DetectorConfig::default()
        };
        let truth = [
            f.letter(&bank, 'V', [40.0, 40.0], 0.9, "orange"),
            f.bowl([110.0, 110.0], 21.5, "yellow"),
        ];
        // A global tint, then 4 % of the pixels replaced by random colours.
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            state >> 8
        };
        for px in f.rgb.chunks_exact_mut(3) {
            px[0] = (px[0] as f32 * 0.8) as u8;
            px[1] = (px[1] as f32 * 1.15).min(255.0) as u8;
            if next() % 25 == 0 {
                px.copy_from_slice(&[next() as u8, next() as u8, next() as u8]);
            }
        }
        let img = ImageView::new(160, 160, &f.rgb, &f.depth).unwrap();
        let want = labels(&["orange letter V", "yellow bowl"]);
        let found = PixelDetectorCore::new(cfg.clone()).detect(&img, &want);
        assert_eq!(found.len(), 2, "{found:?}");
        for (d, t) in found.iter().zip(truth) {
            assert!(centre_error(d.centre, t) < 1.0, "{d:?} vs {t:?}");
        }
        assert!(found[0].score > 0.6, "{found:?}");
        // Without white balance the tinted orange letter is lost.
        cfg.table_rgb = None;
        let found = PixelDetectorCore::new(cfg).detect(&img, &want);
        assert!(
            found.iter().all(|d| d.label != 0 || d.score < 0.6),
            "{found:?}"
        );
    }

    #[test]
    fn a_bowl_mostly_covered_by_other_objects_is_gathered_from_its_pieces() {
        let det = PixelDetectorCore::default();
        let mut f = Frame::new(96);
        f.bowl([48.0, 48.0], 21.5, "green");
        // Cover the middle band with two tall blue blocks: the bowl shows
        // as two pieces, neither bowl-sized.
        let blue = PALETTE[color_index("blue").unwrap()].rgb;
        for y in 20..76 {
            for x in 36..60 {
                f.paint(y * 96 + x, blue, 0.95, 0.06);
            }
        }
        let green = PALETTE[color_index("green").unwrap()].rgb;
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for i in 0..96 * 96 {
            let p = [f.rgb[3 * i], f.rgb[3 * i + 1], f.rgb[3 * i + 2]];
            if p != [128, 124, 118]
                && p[1] > p[2]
                && (p[1] as f32 / p[2] as f32 - green[1] as f32 / green[2] as f32).abs() < 0.3
            {
                sx += (i % 96) as f32 + 0.5;
                sy += (i / 96) as f32 + 0.5;
                n += 1.0;
            }
        }
        let img = ImageView::new(96, 96, &f.rgb, &f.depth).unwrap();
        let found = det.detect(&img, &labels(&["green bowl"]));
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(
            centre_error(found[0].centre, [sx / n, sy / n]) < 1.0,
            "{found:?} vs {:?}",
            [sx / n, sy / n]
        );
        assert_eq!(found[0].score, 0.25);
    }

    #[test]
    fn absent_objects_are_not_reported() {
        let det = PixelDetectorCore::default();
        let bank = LetterBank::new();
        let mut f = Frame::new(96);
        f.letter(&bank, 'T', [48.0, 48.0], 1.0, "pink");
        let img = ImageView::new(96, 96, &f.rgb, &f.depth).unwrap();
        let found = det.detect(
            &img,
            &labels(&["pink letter O", "cyan bowl", "orange letter T"]),
        );
        assert!(found.is_empty(), "{found:?}");
        let found = det.detect(&img, &labels(&["pink letter T"]));
        assert_eq!(found.len(), 1);
    }

    #[test]
    fn settings_are_parsed_and_checked() {
        let mut c = DetectorConfig::default();
        c.apply_settings("chirality = \"upright\"\nbowl_min_area_px = 400 # smaller camera\n")
            .unwrap();
        assert_eq!(c.chirality, Chirality::Upright);
        assert_eq!(c.bowl_min_area_px, 400);
        assert!(c.apply_settings("bowl_min_area = 3").is_err());
        assert!(c.apply_settings("min_letter_iou = -1").is_err());
        assert!(c.apply_settings("nonsense").is_err());
    }
}
