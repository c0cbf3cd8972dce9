//! The eight letter meshes of Ravens' kitting set, embedded, and their
//! silhouettes.

use alloc::vec::Vec;

use crate::silhouette::Template;

/// Letters with a kitting mesh: (letter, mesh file number, OBJ text).
/// Numbers from the Ravens asset set: R=00, A=01, T=05, G=12, V=13, E=14,
/// L=15, O=16 (a ring).
pub const LETTER_MESHES: [(char, &str, &str); 8] = [
    ('R', "00", include_str!("../assets/letters/00.obj")),
    ('A', "01", include_str!("../assets/letters/01.obj")),
    ('T', "05", include_str!("../assets/letters/05.obj")),
    ('G', "12", include_str!("../assets/letters/12.obj")),
    ('V', "13", include_str!("../assets/letters/13.obj")),
    ('E', "14", include_str!("../assets/letters/14.obj")),
    ('L', "15", include_str!("../assets/letters/15.obj")),
    ('O', "16", include_str!("../assets/letters/16.obj")),
];

/// Cells per side of a letter template: 96 cells over 21 mesh units is
/// 0.22 units per cell, finer than a pixel at any scale the simulator uses
/// (a 20-unit letter spans at most ~40 px).
pub const TEMPLATE_CELLS: usize = 96;

/// Silhouettes of all letters, built once.
#[derive(Debug, Clone)]
pub struct LetterBank {
    letters: Vec<(char, Template)>,
}

impl LetterBank {
    /// Rasterises every embedded mesh.
    pub fn new() -> Self {
        let letters = LETTER_MESHES
            .iter()
            .map(|&(ch, _, text)| {
                // The embedded meshes are checked by this crate's tests.
                let t = Template::from_obj(text, TEMPLATE_CELLS)
                    .unwrap_or_else(|e| panic!("embedded mesh of {ch} is broken: {e}"));
                (ch, t)
            })
            .collect();
        LetterBank { letters }
    }

    /// The silhouette of `letter` (upper case), if it has a mesh.
    pub fn get(&self, letter: char) -> Option<&Template> {
        self.letters
            .iter()
            .find(|(c, _)| *c == letter.to_ascii_uppercase())
            .map(|(_, t)| t)
    }

    /// All letters and their silhouettes.
    pub fn iter(&self) -> impl Iterator<Item = (char, &Template)> {
        self.letters.iter().map(|(c, t)| (*c, t))
    }
}

impl Default for LetterBank {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::silhouette::{Chirality, match_offsets};

    #[test]
    fn every_mesh_rasterises_to_a_plausible_area() {
        let bank = LetterBank::new();
        for (ch, t) in bank.iter() {
            // Letters fill between 15 % and 70 % of their 20 x 20 unit box.
            assert!(t.area > 60.0 && t.area < 280.0, "{ch}: {}", t.area);
        }
        // The O is a ring: its centre is empty, its rim is not.
        let o = bank.get('O').unwrap();
        assert!(!o.contains(0.0, 0.0) && o.contains(7.0, 0.0));
    }

    /// Each letter, rendered at a random-looking angle and a crop-sized scale,
    /// is recognised among all eight.
    #[test]
    fn letters_are_told_apart_at_any_rotation() {
        let bank = LetterBank::new();
        let k = 1.1; // px per mesh unit: a 20-unit letter is 22 px.
        for (n, (ch, t)) in bank.iter().enumerate() {
            for (j, angle) in [0.0f32, 1.1, 2.7, 4.4].into_iter().enumerate() {
                let centre = [20.3 + j as f32 * 0.25, 19.8];
                let mask = t.render(40, 40, centre, angle + n as f32 * 0.37, k, false);
                let pts: Vec<(f32, f32)> = (0..1600)
                    .filter(|&i| mask[i])
                    .map(|i| ((i % 40) as f32 + 0.5, (i / 40) as f32 + 0.5))
                    .collect();
                let cx = pts.iter().map(|p| p.0).sum::<f32>() / pts.len() as f32;
                let cy = pts.iter().map(|p| p.1).sum::<f32>() / pts.len() as f32;
                let off: Vec<[f32; 2]> = pts.iter().map(|p| [p.0 - cx, p.1 - cy]).collect();
                let mut scores: Vec<(char, f32)> = bank
                    .iter()
                    .map(|(c2, t2)| {
                        (
                            c2,
                            match_offsets(&off, t2, None, Chirality::Upright, 6.0).iou,
                        )
                    })
                    .collect();
                scores.sort_by(|a, b| b.1.total_cmp(&a.1));
                assert_eq!(scores[0].0, ch, "{ch} at {angle}: {scores:?}");
                assert!(scores[0].1 > 0.75, "{ch} at {angle}: {scores:?}");
            }
        }
    }
}
