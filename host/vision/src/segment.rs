//! Connected components of same-class pixels, optionally cut where the
//! height jumps (a letter's edge inside a bowl of its own colour).

use alloc::vec;
use alloc::vec::Vec;

/// One connected region of pixels of one colour class.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// Colour class (index into the classifier's candidates).
    pub class: usize,
    /// Row-major indices of its pixels, in flood order.
    pub pixels: Vec<u32>,
    /// Centroid `(x, y)` of the pixel centres, in pixels (pixel `c` has centre `c + 0.5`).
    pub centroid: [f32; 2],
    /// `[x_min, y_min, x_max, y_max]`, max exclusive.
    pub bbox: [u32; 4],
    /// Highest height among its pixels, metres.
    pub max_height: f32,
    /// Mean height, metres.
    pub mean_height: f32,
}

impl Component {
    /// Number of pixels.
    pub fn area(&self) -> usize {
        self.pixels.len()
    }

    /// Pixel offsets `(dx, dy)` of every pixel centre from the centroid.
    pub fn offsets(&self, width: usize) -> Vec<[f32; 2]> {
        self.pixels
            .iter()
            .map(|&i| {
                let x = (i as usize % width) as f32 + 0.5;
                let y = (i as usize / width) as f32 + 0.5;
                [x - self.centroid[0], y - self.centroid[1]]
            })
            .collect()
    }

    /// Builds the statistics of a pixel set (indices into a `width`-wide frame).
    pub fn from_pixels(class: usize, pixels: Vec<u32>, width: usize, depth: &[f32]) -> Self {
        let (mut sx, mut sy, mut sh) = (0.0f64, 0.0f64, 0.0f64);
        let mut bbox = [u32::MAX, u32::MAX, 0, 0];
        let mut max_height = f32::MIN;
        for &i in &pixels {
            let x = i as usize % width;
            let y = i as usize / width;
            sx += x as f64 + 0.5;
            sy += y as f64 + 0.5;
            let h = depth[i as usize];
            sh += h as f64;
            max_height = max_height.max(h);
            bbox[0] = bbox[0].min(x as u32);
            bbox[1] = bbox[1].min(y as u32);
            bbox[2] = bbox[2].max(x as u32 + 1);
            bbox[3] = bbox[3].max(y as u32 + 1);
        }
        let n = pixels.len().max(1) as f64;
        Component {
            class,
            pixels,
            centroid: [(sx / n) as f32, (sy / n) as f32],
            bbox,
            max_height,
            mean_height: (sh / n) as f32,
        }
    }
}

/// Four-connected components of `classes` (0 = background, `k + 1` = class
/// `k`). Two neighbours join only when their heights differ by at most
/// `max_step` metres (`f32::INFINITY` disables the cut). Components smaller
/// than `min_area` pixels are dropped.
pub fn components(
    classes: &[u8],
    depth: &[f32],
    width: usize,
    height: usize,
    max_step: f32,
    min_area: usize,
) -> Vec<Component> {
    let n = width * height;
    let mut seen = vec![false; n];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n {
        if seen[start] || classes[start] == 0 {
            continue;
        }
        let class = classes[start];
        seen[start] = true;
        stack.push(start);
        let mut pixels = Vec::new();
        while let Some(i) = stack.pop() {
            pixels.push(i as u32);
            let x = i % width;
            let y = i / width;
            let mut visit = |j: usize| {
                if !seen[j] && classes[j] == class && (depth[j] - depth[i]).abs() <= max_step {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < width {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - width);
            }
            if y + 1 < height {
                visit(i + width);
            }
        }
        if pixels.len() >= min_area {
            out.push(Component::from_pixels(
                class as usize - 1,
                pixels,
                width,
                depth,
            ));
        }
    }
    out
}

/// Number of holes of a component: background regions inside its box that
/// do not reach the box's border (4-connected), each of at least `min_area`
/// pixels.
pub fn holes(c: &Component, width: usize, min_area: usize) -> usize {
    let [x0, y0, x1, y1] = c.bbox;
    // One pixel of padding so the outside is a single region.
    let w = (x1 - x0) as usize + 2;
    let h = (y1 - y0) as usize + 2;
    let mut inside = vec![false; w * h];
    for &i in &c.pixels {
        let x = i as usize % width - x0 as usize + 1;
        let y = i as usize / width - y0 as usize + 1;
        inside[y * w + x] = true;
    }
    let mut seen = inside.clone();
    let mut count = 0;
    let mut stack = Vec::new();
    for start in 0..w * h {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let (mut area, mut touches) = (0usize, false);
        while let Some(i) = stack.pop() {
            area += 1;
            let (x, y) = (i % w, i / w);
            if x == 0 || y == 0 || x + 1 == w || y + 1 == h {
                touches = true;
            }
            for j in [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ]
            .into_iter()
            .flatten()
            {
                if !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        if !touches && area >= min_area {
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_blobs_and_a_ring() {
        // 10x6: a 2x2 blob of class 1, a ring of class 2, a single pixel of class 1.
        let w = 10;
        let h = 6;
        let mut cls = vec![0u8; w * h];
        for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            cls[y * w + x] = 1;
        }
        for y in 1..5 {
            for x in 4..8 {
                if !(y == 2 || y == 3) || x == 4 || x == 7 {
                    cls[y * w + x] = 2;
                }
            }
        }
        cls[5 * w + 9] = 1;
        let depth = vec![0.01f32; w * h];
        let comps = components(&cls, &depth, w, h, f32::INFINITY, 2);
        assert_eq!(comps.len(), 2);
        assert_eq!(comps[0].class, 0);
        assert_eq!(comps[0].area(), 4);
        assert_eq!(comps[0].centroid, [1.0, 1.0]);
        assert_eq!(comps[0].bbox, [0, 0, 2, 2]);
        assert_eq!(comps[1].class, 1);
        assert_eq!(comps[1].area(), 12);
        assert_eq!(holes(&comps[1], w, 1), 1);
        assert_eq!(holes(&comps[0], w, 1), 0);
    }

    #[test]
    fn height_step_cuts_a_component() {
        let w = 6;
        let cls = vec![1u8; w];
        let depth = [0.0, 0.001, 0.002, 0.02, 0.021, 0.02];
        assert_eq!(components(&cls, &depth, w, 1, 0.005, 1).len(), 2);
        assert_eq!(components(&cls, &depth, w, 1, f32::INFINITY, 1).len(), 1);
    }
}
