//! Letter silhouettes: rasterised from the Ravens kitting meshes seen from
//! above, and matched against a detected component at any rotation.

use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;

use crate::image::VisionError;
use crate::math::{floor, sin_cos, sqrt};

/// Half-width of the square the template covers, in mesh units. The kitting
/// meshes span at most ±10 units in x and y.
const TEMPLATE_HALF: f32 = 10.5;

/// A top-down silhouette on a square grid of `n × n` cells covering
/// `[-TEMPLATE_HALF, TEMPLATE_HALF]²` mesh units; `y` grows with row.
#[derive(Debug, Clone, PartialEq)]
pub struct Template {
    n: usize,
    cells: Vec<bool>,
    /// Area of the silhouette, mesh units².
    pub area: f32,
    /// Centroid of the silhouette, mesh units.
    pub centroid: [f32; 2],
}

/// A mesh projected on the x-y plane: vertices and triangles (vertex indices).
pub type Mesh2d = (Vec<[f32; 2]>, Vec<[usize; 3]>);

/// Reads the `v` and `f` lines of a Wavefront OBJ into x-y vertices and
/// triangles (polygons are fanned). Indices are 1-based, `a/b/c` forms are
/// accepted, negative (relative) indices are refused.
pub fn parse_obj(text: &str) -> Result<Mesh2d, VisionError> {
    let bad = |line: &str| VisionError::BadImage(alloc::format!("bad OBJ line: {line:?}"));
    let mut verts = Vec::new();
    let mut tris = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let x: f32 = it
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(|| bad(line))?;
                let y: f32 = it
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(|| bad(line))?;
                verts.push([x, y]);
            }
            Some("f") => {
                let idx: Vec<usize> = it
                    .map(|s| s.split('/').next().and_then(|v| v.parse::<usize>().ok()))
                    .collect::<Option<Vec<_>>>()
                    .ok_or_else(|| bad(line))?;
                if idx.len() < 3 || idx.contains(&0) {
                    return Err(bad(line));
                }
                for k in 1..idx.len() - 1 {
                    tris.push([idx[0] - 1, idx[k] - 1, idx[k + 1] - 1]);
                }
            }
            _ => {}
        }
    }
    if let Some(t) = tris.iter().find(|t| t.iter().any(|&i| i >= verts.len())) {
        return Err(VisionError::BadImage(alloc::format!(
            "OBJ face {t:?} refers past the {} vertices",
            verts.len()
        )));
    }
    Ok((verts, tris))
}

impl Template {
    /// Rasterises the union of the triangles' x-y projections at `n × n`
    /// cells (a cell is inside when its centre is inside some triangle).
    pub fn from_triangles(verts: &[[f32; 2]], tris: &[[usize; 3]], n: usize) -> Self {
        let cell = 2.0 * TEMPLATE_HALF / n as f32;
        let mut cells = vec![false; n * n];
        for t in tris {
            let [a, b, c] = [verts[t[0]], verts[t[1]], verts[t[2]]];
            let to_cell = |v: f32| (v + TEMPLATE_HALF) / cell;
            let lo = |v: f32| (floor(to_cell(v)) as isize).clamp(0, n as isize - 1) as usize;
            let x0 = lo(a[0].min(b[0]).min(c[0]));
            let x1 = lo(a[0].max(b[0]).max(c[0]));
            let y0 = lo(a[1].min(b[1]).min(c[1]));
            let y1 = lo(a[1].max(b[1]).max(c[1]));
            let cross = |p: [f32; 2], q: [f32; 2], r: [f32; 2]| {
                (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
            };
            let area = cross(a, b, c);
            if area.abs() < 1e-9 {
                continue; // degenerate (a vertical wall seen edge-on)
            }
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    let p = [
                        (cx as f32 + 0.5) * cell - TEMPLATE_HALF,
                        (cy as f32 + 0.5) * cell - TEMPLATE_HALF,
                    ];
                    let (w0, w1, w2) = (cross(b, c, p), cross(c, a, p), cross(a, b, p));
                    let inside = if area > 0.0 {
                        w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0
                    } else {
                        w0 <= 0.0 && w1 <= 0.0 && w2 <= 0.0
                    };
                    if inside {
                        cells[cy * n + cx] = true;
                    }
                }
            }
        }
        let (mut sx, mut sy, mut count) = (0.0f64, 0.0f64, 0usize);
        for (i, &on) in cells.iter().enumerate() {
            if on {
                sx += ((i % n) as f32 + 0.5) as f64;
                sy += ((i / n) as f32 + 0.5) as f64;
                count += 1;
            }
        }
        let k = count.max(1) as f64;
        Template {
            n,
            area: count as f32 * cell * cell,
            centroid: [
                (sx / k) as f32 * cell - TEMPLATE_HALF,
                (sy / k) as f32 * cell - TEMPLATE_HALF,
            ],
            cells,
        }
    }

    /// Parses and rasterises an OBJ mesh.
    pub fn from_obj(text: &str, n: usize) -> Result<Self, VisionError> {
        let (v, t) = parse_obj(text)?;
        if t.is_empty() {
            return Err(VisionError::BadImage(String::from("OBJ mesh has no faces")));
        }
        Ok(Self::from_triangles(&v, &t, n))
    }

    /// Whether the point `(u, v)` (mesh units) is inside the silhouette.
    pub fn contains(&self, u: f32, v: f32) -> bool {
        let cell = 2.0 * TEMPLATE_HALF / self.n as f32;
        let cx = (u + TEMPLATE_HALF) / cell;
        let cy = (v + TEMPLATE_HALF) / cell;
        if cx < 0.0 || cy < 0.0 {
            return false;
        }
        let (cx, cy) = (cx as usize, cy as usize);
        cx < self.n && cy < self.n && self.cells[cy * self.n + cx]
    }

    /// Renders the silhouette into a `w × h` pixel mask at `px_per_unit`,
    /// rotated by `angle` radians (image convention: x right, y down, a
    /// positive angle turns x towards y), mirrored in y first when asked,
    /// with the silhouette's centroid at `centre` (pixels). Used by tests and
    /// to build synthetic frames.
    pub fn render(
        &self,
        w: usize,
        h: usize,
        centre: [f32; 2],
        angle: f32,
        px_per_unit: f32,
        mirrored: bool,
    ) -> Vec<bool> {
        let mut out = vec![false; w * h];
        let (s, c) = sin_cos(angle);
        for y in 0..h {
            for x in 0..w {
                let dx = x as f32 + 0.5 - centre[0];
                let dy = y as f32 + 0.5 - centre[1];
                out[y * w + x] = self.contains_offset(dx, dy, s, c, px_per_unit, mirrored);
            }
        }
        out
    }

    /// Inverse map of a pixel offset from the centroid to template units.
    fn contains_offset(&self, dx: f32, dy: f32, s: f32, c: f32, k: f32, mirrored: bool) -> bool {
        // Placement is offset = R(angle) · M · (p - centroid) · k with M the
        // optional mirror v -> -v; this is its inverse.
        let u = (c * dx + s * dy) / k;
        let v = (-s * dx + c * dy) / k;
        let v = if mirrored { -v } else { v };
        self.contains(u + self.centroid[0], v + self.centroid[1])
    }
}

/// Best alignment of a component with a template.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// Intersection over union of the component and the placed silhouette.
    pub iou: f32,
    /// Rotation of the silhouette, radians.
    pub angle: f32,
    /// Whether the mirrored silhouette matched.
    pub mirrored: bool,
}

/// Which chirality of the silhouettes to try. The image's handedness
/// depends on how the camera maps world axes to rows and columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Chirality {
    /// Only the silhouette as the mesh's x-y plane reads with y down.
    Upright,
    /// Only its mirror image.
    Mirrored,
    /// Both, keeping the better.
    Both,
}

/// Matches pixel offsets (from the component's centroid) against `tpl` at
/// every rotation: a coarse search every `coarse_deg` degrees, then a fine
/// one at 1° around the best. `px_per_unit` fixes the scale; `None` scales
/// the silhouette to the component's area.
pub fn match_offsets(
    offsets: &[[f32; 2]],
    tpl: &Template,
    px_per_unit: Option<f32>,
    chirality: Chirality,
    coarse_deg: f32,
) -> Match {
    let area_c = offsets.len() as f32;
    let k = px_per_unit.unwrap_or_else(|| sqrt(area_c / tpl.area.max(1e-6)));
    let area_t = tpl.area * k * k;
    let iou_at = |angle: f32, mirrored: bool| {
        let (s, c) = sin_cos(angle);
        let inter = offsets
            .iter()
            .filter(|o| tpl.contains_offset(o[0], o[1], s, c, k, mirrored))
            .count() as f32;
        inter / (area_c + area_t - inter).max(1.0)
    };
    let mirrors: &[bool] = match chirality {
        Chirality::Upright => &[false],
        Chirality::Mirrored => &[true],
        Chirality::Both => &[false, true],
    };
    let deg = core::f32::consts::PI / 180.0;
    let steps = (360.0 / coarse_deg.max(0.5)) as usize;
    let mut best = Match {
        iou: -1.0,
        angle: 0.0,
        mirrored: false,
    };
    for &m in mirrors {
        for i in 0..steps {
            let a = i as f32 * coarse_deg * deg;
            let iou = iou_at(a, m);
            if iou > best.iou {
                best = Match {
                    iou,
                    angle: a,
                    mirrored: m,
                };
            }
        }
    }
    let centre = best.angle;
    let half = (coarse_deg / 2.0) as i32;
    for d in -half..=half {
        let a = centre + d as f32 * deg;
        let iou = iou_at(a, best.mirrored);
        if iou > best.iou {
            best.iou = iou;
            best.angle = a;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    fn square() -> Template {
        let v = [[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]];
        Template::from_triangles(&v, &[[0, 1, 2], [0, 2, 3]], 84)
    }

    #[test]
    fn square_area_and_centroid() {
        let t = square();
        assert!((t.area - 100.0).abs() < 3.0, "{}", t.area);
        assert!(t.centroid[0].abs() < 0.2 && t.centroid[1].abs() < 0.2);
        assert!(t.contains(4.0, -4.0) && !t.contains(6.0, 0.0));
    }

    #[test]
    fn parse_rejects_bad_faces() {
        assert!(parse_obj("v 0 0 0\nv 1 0 0\nf 1 2 3\n").is_err());
        assert!(parse_obj("v 0 0 0\nf 0 1 1\n").is_err());
        let (v, t) = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1/1 2/2 4/4 3/3\n").unwrap();
        assert_eq!((v.len(), t.len()), (4, 2));
    }

    #[test]
    fn rendered_square_matches_itself_at_its_angle() {
        let t = square();
        let mask = t.render(40, 40, [20.0, 20.0], 0.3, 1.5, false);
        let offsets: Vec<[f32; 2]> = (0..1600)
            .filter(|&i| mask[i])
            .map(|i| [(i % 40) as f32 + 0.5 - 20.0, (i / 40) as f32 + 0.5 - 20.0])
            .collect();
        let m = match_offsets(&offsets, &t, Some(1.5), Chirality::Upright, 6.0);
        assert!(m.iou > 0.9, "{m:?}");
        // A square repeats every 90 degrees.
        let a = m.angle.rem_euclid(core::f32::consts::FRAC_PI_2);
        assert!((a - 0.3).abs() < 0.04, "{m:?}");
    }
}
