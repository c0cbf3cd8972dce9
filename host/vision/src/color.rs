//! Colour names, their reference RGB values and a shading-tolerant pixel
//! classifier.
//!
//! The reference values are the colour table of Ravens / CLIPort
//! (`ravens/utils/utils.py`, `COLORS`), which the paper's research code uses
//! for its bowls and letters. Seen colours (paper): yellow, green, blue;
//! unseen: cyan, orange, pink.

use alloc::vec::Vec;

use crate::math::sqrt;

/// A named colour and its reference RGB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NamedColor {
    /// Lower-case name as it appears in labels, e.g. `"yellow"`.
    pub name: &'static str,
    /// Reference RGB, 0..=255.
    pub rgb: [u8; 3],
}

/// Every colour name the detector knows (Ravens / CLIPort `COLORS`).
pub const PALETTE: [NamedColor; 11] = [
    NamedColor {
        name: "blue",
        rgb: [78, 121, 167],
    },
    NamedColor {
        name: "red",
        rgb: [255, 87, 89],
    },
    NamedColor {
        name: "green",
        rgb: [89, 169, 79],
    },
    NamedColor {
        name: "orange",
        rgb: [242, 142, 43],
    },
    NamedColor {
        name: "yellow",
        rgb: [237, 201, 72],
    },
    NamedColor {
        name: "purple",
        rgb: [176, 122, 161],
    },
    NamedColor {
        name: "pink",
        rgb: [255, 157, 167],
    },
    NamedColor {
        name: "cyan",
        rgb: [118, 183, 178],
    },
    NamedColor {
        name: "brown",
        rgb: [156, 117, 95],
    },
    NamedColor {
        name: "gray",
        rgb: [186, 176, 172],
    },
    NamedColor {
        name: "white",
        rgb: [255, 255, 255],
    },
];

/// Index into [`PALETTE`] of a colour name (`"grey"` is accepted for gray).
pub fn color_index(name: &str) -> Option<usize> {
    let name = if name == "grey" { "gray" } else { name };
    PALETTE.iter().position(|c| c.name == name)
}

/// How tolerant the classifier is; see [`ColorClassifier`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColorTolerance {
    /// Spread of chromaticity (`3·r/(r+g+b)`, `3·g/(r+g+b)`; neutral = (1, 1))
    /// that counts as one unit of distance. Tuned on the simulator's shaded
    /// renders: shading changes chromaticity by less than 0.05.
    pub chroma_sigma: f32,
    /// Brightness ratio accepted for free (shading of walls and rims).
    pub brightness_ratio: f32,
    /// Spread of log-brightness beyond `brightness_ratio` per unit distance.
    pub brightness_sigma: f32,
    /// Largest distance at which a pixel still belongs to its nearest colour.
    pub max_distance: f32,
}

impl Default for ColorTolerance {
    fn default() -> Self {
        ColorTolerance {
            chroma_sigma: 0.12,
            brightness_ratio: 1.7,
            brightness_sigma: 0.35,
            max_distance: 2.5,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Reference {
    chroma: [f32; 2],
    log_brightness: f32,
}

fn reference(rgb: [f32; 3]) -> Reference {
    let r = rgb[0] + 1.0;
    let g = rgb[1] + 1.0;
    let b = rgb[2] + 1.0;
    let s = r + g + b;
    Reference {
        chroma: [3.0 * r / s, 3.0 * g / s],
        log_brightness: ln(s / 3.0),
    }
}

/// Natural logarithm for positive finite `x` (enough precision for colour work).
fn ln(x: f32) -> f32 {
    // x = m * 2^e with m in [1, 2); ln x = e ln 2 + ln m, ln m by atanh series.
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let series = 2.0 * t * (1.0 + t2 / 3.0 + t2 * t2 / 5.0 + t2 * t2 * t2 / 7.0);
    e as f32 * core::f32::consts::LN_2 + series
}

/// Classifies pixels into one of a few candidate colours or the table.
#[derive(Debug, Clone)]
pub struct ColorClassifier {
    refs: Vec<Reference>,
    table: Reference,
    tol: ColorTolerance,
}

impl ColorClassifier {
    /// A classifier for `candidates` (RGB references) against the table
    /// colour `table`.
    pub fn new(candidates: &[[u8; 3]], table: [u8; 3], tol: ColorTolerance) -> Self {
        let f = |c: [u8; 3]| [c[0] as f32, c[1] as f32, c[2] as f32];
        ColorClassifier {
            refs: candidates.iter().map(|&c| reference(f(c))).collect(),
            table: reference(f(table)),
            tol,
        }
    }

    fn distance(&self, p: &Reference, r: &Reference) -> f32 {
        let dc0 = p.chroma[0] - r.chroma[0];
        let dc1 = p.chroma[1] - r.chroma[1];
        let chroma = (dc0 * dc0 + dc1 * dc1) / (self.tol.chroma_sigma * self.tol.chroma_sigma);
        let lb = (p.log_brightness - r.log_brightness).abs() - ln(self.tol.brightness_ratio);
        let bright = if lb > 0.0 {
            lb * lb / (self.tol.brightness_sigma * self.tol.brightness_sigma)
        } else {
            0.0
        };
        sqrt(chroma + bright)
    }

    /// The candidate a pixel belongs to and its distance, or `None` when it
    /// is closer to the table (or too far from every candidate).
    pub fn classify(&self, rgb: [u8; 3]) -> Option<(usize, f32)> {
        let p = reference([rgb[0] as f32, rgb[1] as f32, rgb[2] as f32]);
        let table = self.distance(&p, &self.table);
        let mut best: Option<(usize, f32)> = None;
        for (k, r) in self.refs.iter().enumerate() {
            let d = self.distance(&p, r);
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((k, d));
            }
        }
        best.filter(|&(_, d)| d < table && d <= self.tol.max_distance)
    }
}

/// The per-channel median colour of a frame: the table, since objects cover
/// well under half of the workspace.
pub fn median_rgb(rgb: &[u8]) -> [u8; 3] {
    let mut hist = [[0u32; 256]; 3];
    for px in rgb.chunks_exact(3) {
        for c in 0..3 {
            hist[c][px[c] as usize] += 1;
        }
    }
    let half = (rgb.len() / 3).div_ceil(2) as u32;
    let mut out = [0u8; 3];
    for c in 0..3 {
        let mut acc = 0;
        for (v, &n) in hist[c].iter().enumerate() {
            acc += n;
            if acc >= half {
                out[c] = v as u8;
                break;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    #[test]
    fn ln_is_close() {
        for i in 1..500 {
            let x = i as f32 * 0.731;
            assert!((ln(x) - x.ln()).abs() < 2e-3, "{x}");
        }
    }

    #[test]
    fn shaded_colours_keep_their_name_and_the_table_is_background() {
        let table = [120, 110, 100];
        let names = ["yellow", "green", "blue", "cyan", "orange", "pink"];
        let refs: Vec<[u8; 3]> = names
            .iter()
            .map(|n| PALETTE[color_index(n).unwrap()].rgb)
            .collect();
        let cls = ColorClassifier::new(&refs, table, ColorTolerance::default());
        for (k, r) in refs.iter().enumerate() {
            for shade in [0.6f32, 0.8, 1.0] {
                let p = [
                    (r[0] as f32 * shade) as u8,
                    (r[1] as f32 * shade) as u8,
                    (r[2] as f32 * shade) as u8,
                ];
                assert_eq!(
                    cls.classify(p).map(|x| x.0),
                    Some(k),
                    "{} at {shade}",
                    names[k]
                );
            }
        }
        assert_eq!(cls.classify(table), None);
        assert_eq!(cls.classify([118, 112, 98]), None);
    }

    #[test]
    fn median_of_mostly_table() {
        let mut rgb = std::vec![10u8; 300];
        rgb[0..30].fill(200);
        assert_eq!(median_rgb(&rgb), [10, 10, 10]);
    }
}
