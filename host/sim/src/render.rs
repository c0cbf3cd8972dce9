//! Top-down orthographic RGB-D rendering by rasterising the collider
//! geometry itself (the convex parts of every object), with a z-buffer that
//! keeps the highest surface: the depth image is a heightmap, as in Ravens.
//!
//! One ray cast per pixel costs ~10.7 ms for 224 × 224 (DESIGN.md §6); a
//! rasteriser only touches the pixels the objects cover, and only the
//! upward-facing triangles (a closed convex part's upper envelope is made of
//! them).

use crate::catalog::TABLE_RGB;
use crate::config::Camera;
use crate::shapes::ObjectModel;
use explorllm_api::{BBox, Point, RgbdImage};
use rapier3d::math::{Pose, Vector};

/// Ambient share of the lighting (the rest is Lambertian).
const AMBIENT: f32 = 0.55;
/// Direction towards the light, roughly from above and in front, so that
/// the slopes of a bowl's hollow shade differently and its rim shows.
const LIGHT: [f32; 3] = [-0.5, 0.6, 1.0];

/// Darkening of an object's lowest surfaces relative to its top (0 = none):
/// a cheap stand-in for the shadow inside a bowl, so its hollow shows.
const CAVITY: f32 = 0.3;

/// A frame being drawn: colour, height and object id per pixel.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The camera the frame is drawn for.
    pub camera: Camera,
    /// RGB, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// Height above the table, metres.
    pub depth: Vec<f32>,
    /// 0 = table, `i + 1` = object `i`.
    pub mask: Vec<u8>,
}

fn shade(normal: Vector) -> f32 {
    let l = Vector::new(LIGHT[0], LIGHT[1], LIGHT[2]).normalize();
    AMBIENT + (1.0 - AMBIENT) * normal.dot(l).max(0.0)
}

fn tint(rgb: [u8; 3], s: f32) -> [u8; 3] {
    [
        (rgb[0] as f32 * s).round().clamp(0.0, 255.0) as u8,
        (rgb[1] as f32 * s).round().clamp(0.0, 255.0) as u8,
        (rgb[2] as f32 * s).round().clamp(0.0, 255.0) as u8,
    ]
}

impl Frame {
    /// An empty table.
    pub fn new(camera: Camera) -> Frame {
        let n = camera.width as usize * camera.height as usize;
        let table = tint(TABLE_RGB, shade(Vector::Z));
        let mut rgb = Vec::with_capacity(n * 3);
        for _ in 0..n {
            rgb.extend_from_slice(&table);
        }
        Frame {
            camera,
            rgb,
            depth: vec![0.0; n],
            mask: vec![0; n],
        }
    }

    /// Draws one object at `pose` in colour `rgb` with mask id `id`.
    pub fn draw(&mut self, model: &ObjectModel, pose: &Pose, rgb: [u8; 3], id: u8) {
        let height = (2.0 * model.half_extents.z).max(1e-6);
        for part in &model.parts {
            let world: Vec<Vector> = part
                .vertices
                .iter()
                .map(|v| pose.transform_point(*v))
                .collect();
            for t in &part.triangles {
                let (a, b, c) = (
                    world[t[0] as usize],
                    world[t[1] as usize],
                    world[t[2] as usize],
                );
                let n = (b - a).cross(c - a);
                let len = n.length();
                if len <= 0.0 || n.z <= 1e-4 * len {
                    continue;
                }
                // Cavity shading: surfaces low in the object's own frame (a
                // bowl's floor) get less of the light than its top.
                let zl = (part.vertices[t[0] as usize].z
                    + part.vertices[t[1] as usize].z
                    + part.vertices[t[2] as usize].z)
                    / 3.0;
                let cavity = 1.0 - CAVITY * (1.0 - ((zl - model.z_min) / height).clamp(0.0, 1.0));
                let colour = tint(rgb, shade(n / len) * cavity);
                self.triangle(a, b, c, colour, id);
            }
        }
    }

    fn triangle(&mut self, a: Vector, b: Vector, c: Vector, colour: [u8; 3], id: u8) {
        let cam = self.camera;
        let p = |v: Vector| {
            let (u, w) = cam.to_pixel(v.x, v.y);
            (u, w, v.z)
        };
        let (p0, p1, p2) = (p(a), p(b), p(c));
        let area = (p1.0 - p0.0) * (p2.1 - p0.1) - (p1.1 - p0.1) * (p2.0 - p0.0);
        if area.abs() < 1e-9 {
            return;
        }
        let inv = 1.0 / area;
        let min_u = p0.0.min(p1.0).min(p2.0);
        let max_u = p0.0.max(p1.0).max(p2.0);
        let min_v = p0.1.min(p1.1).min(p2.1);
        let max_v = p0.1.max(p1.1).max(p2.1);
        // Pixel (c, r) is sampled at its centre (c + 0.5, r + 0.5).
        let c0 = ((min_u - 0.5).ceil().max(0.0)) as i64;
        let c1 = ((max_u - 0.5).floor()).min(cam.width as f32 - 1.0) as i64;
        let r0 = ((min_v - 0.5).ceil().max(0.0)) as i64;
        let r1 = ((max_v - 0.5).floor()).min(cam.height as f32 - 1.0) as i64;
        if c0 > c1 || r0 > r1 {
            return;
        }
        let w = cam.width as usize;
        for r in r0..=r1 {
            let y = r as f32 + 0.5;
            for col in c0..=c1 {
                let x = col as f32 + 0.5;
                // Barycentric weights (signed areas over the total).
                let w0 = ((p1.0 - x) * (p2.1 - y) - (p1.1 - y) * (p2.0 - x)) * inv;
                let w1 = ((p2.0 - x) * (p0.1 - y) - (p2.1 - y) * (p0.0 - x)) * inv;
                let w2 = 1.0 - w0 - w1;
                const EPS: f32 = -1e-5;
                if w0 < EPS || w1 < EPS || w2 < EPS {
                    continue;
                }
                let z = w0 * p0.2 + w1 * p1.2 + w2 * p2.2;
                let i = r as usize * w + col as usize;
                if z > self.depth[i] {
                    self.depth[i] = z;
                    self.mask[i] = id;
                    self.rgb[3 * i..3 * i + 3].copy_from_slice(&colour);
                }
            }
        }
    }

    /// The visible footprint of object id `id`: centroid and box in pixels,
    /// or `None` when no pixel shows it.
    pub fn footprint(&self, id: u8) -> Option<(Point, BBox)> {
        self.footprints(id as usize).pop().flatten()
    }

    /// The visible footprints of ids `1..=n` in one pass over the mask:
    /// element `k` is id `k + 1`'s centroid and box, `None` when hidden.
    pub fn footprints(&self, n: usize) -> Vec<Option<(Point, BBox)>> {
        #[derive(Clone, Copy)]
        struct Acc {
            n: u64,
            sx: u64,
            sy: u64,
            c0: usize,
            c1: usize,
            r0: usize,
            r1: usize,
        }
        let mut acc = vec![
            Acc {
                n: 0,
                sx: 0,
                sy: 0,
                c0: usize::MAX,
                c1: 0,
                r0: usize::MAX,
                r1: 0
            };
            n + 1
        ];
        let w = self.camera.width as usize;
        for (r, row) in self.mask.chunks_exact(w).enumerate() {
            for (c, &m) in row.iter().enumerate() {
                let m = m as usize;
                if m == 0 || m > n {
                    continue;
                }
                let a = &mut acc[m];
                a.n += 1;
                a.sx += c as u64;
                a.sy += r as u64;
                a.c0 = a.c0.min(c);
                a.c1 = a.c1.max(c);
                a.r0 = a.r0.min(r);
                a.r1 = a.r1.max(r);
            }
        }
        acc[1..]
            .iter()
            .map(|a| {
                (a.n > 0).then(|| {
                    let centre = Point {
                        x: (a.sx as f64 / a.n as f64 + 0.5) as f32,
                        y: (a.sy as f64 / a.n as f64 + 0.5) as f32,
                    };
                    let bbox = BBox {
                        min: Point {
                            x: a.c0 as f32,
                            y: a.r0 as f32,
                        },
                        max: Point {
                            x: (a.c1 + 1) as f32,
                            y: (a.r1 + 1) as f32,
                        },
                    };
                    (centre, bbox)
                })
            })
            .collect()
    }

    /// Moves the frame into the API's image type.
    pub fn into_image(self) -> (RgbdImage, Vec<u8>) {
        (
            RgbdImage {
                width: self.camera.width,
                height: self.camera.height,
                rgb: self.rgb,
                depth: self.depth,
            },
            self.mask,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Preset, SimSettings};
    use crate::shapes::Models;

    #[test]
    fn a_bowl_renders_its_rim_high_and_its_hollow_low() {
        let models = Models::build(&SimSettings::default()).unwrap();
        let cam = Camera::of(Preset::Explorllm);
        let mut f = Frame::new(cam);
        f.draw(
            &models.bowl,
            &Pose::translation(0.0, -0.5, 0.0),
            [78, 121, 167],
            4,
        );
        let (c, bb) = f.footprint(4).unwrap();
        // Centred at the pose: pixel (112, 112).
        assert!(
            (c.x - 112.0).abs() < 1.5 && (c.y - 112.0).abs() < 1.5,
            "{c:?}"
        );
        let width_px = bb.max.x - bb.min.x;
        assert!(
            (38.0..=46.0).contains(&width_px),
            "bowl is {width_px} px wide"
        );
        let at = |col: usize, row: usize| f.depth[row * 224 + col];
        let centre = at(112, 112);
        let max = f.depth.iter().cloned().fold(0.0f32, f32::max);
        assert!(centre < 0.012, "hollow of the bowl at {centre} m");
        assert!(max > 0.03, "rim at {max} m");
        assert_eq!(f.mask[0], 0);
    }

    #[test]
    fn the_o_has_a_hole() {
        let models = Models::build(&SimSettings::default()).unwrap();
        let cam = Camera::of(Preset::Explorllm);
        let mut f = Frame::new(cam);
        let o = models.letter("O").unwrap();
        f.draw(o, &Pose::translation(0.0, -0.5, 0.01), [237, 201, 72], 1);
        assert_eq!(
            f.mask[112 * 224 + 112],
            0,
            "the centre of the O shows the table"
        );
        // The ring: 2.1 cm from the centre is on the letter (8 px).
        assert_eq!(f.mask[112 * 224 + 112 + 8], 1);
        assert!((f.depth[112 * 224 + 120] - 0.02).abs() < 1e-3);
    }
}
