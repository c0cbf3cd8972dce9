//! Image tools for affordance code: a [`Crop`] (RGB-D), float [`Map`]s and
//! boolean [`Mask`]s, with the handful of operations an affordance map is
//! made of — channels, thresholds, masks, distance transform, connected
//! components, outlines, blur and normalisation.
//!
//! All images are row-major; pixel `(x, y)` is at index `y * width + x`.

use std::collections::VecDeque;

/// An RGB-D crop around one detected object; its centre pixel is the
/// detected centre.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Crop {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height * 3` bytes: red, green, blue.
    pub rgb: Vec<u8>,
    /// `width * height` heights above the table, metres.
    pub depth: Vec<f32>,
}

/// Height above the table above which a pixel counts as "object" in
/// [`Crop::object_mask`]: 3 mm, above depth noise and below the 6 mm
/// thinnest part of a letter or bowl.
pub const OBJECT_HEIGHT_M: f32 = 0.003;

impl Crop {
    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.width * self.height
    }
    /// True when the crop has no pixels.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The centre pixel, where the detected centre is.
    pub fn centre(&self) -> (f32, f32) {
        (self.width as f32 / 2.0, self.height as f32 / 2.0)
    }
    /// Colour channel `c` (0 red, 1 green, 2 blue) scaled to `[0, 1]`.
    pub fn channel(&self, c: usize) -> Map {
        let c = c.min(2);
        Map {
            width: self.width,
            height: self.height,
            values: (0..self.len())
                .map(|i| self.rgb.get(i * 3 + c).copied().unwrap_or(0) as f32 / 255.0)
                .collect(),
        }
    }
    /// The RGB colour of pixel `(x, y)`.
    pub fn rgb_at(&self, x: usize, y: usize) -> [u8; 3] {
        let i = (y * self.width + x) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
    /// Heights above the table, metres.
    pub fn height_map(&self) -> Map {
        Map {
            width: self.width,
            height: self.height,
            values: self.depth.clone(),
        }
    }
    /// Pixels higher than `min_height` metres above the table.
    pub fn height_mask(&self, min_height: f32) -> Mask {
        self.height_map().threshold(min_height)
    }
    /// Pixels that belong to some object (higher than [`OBJECT_HEIGHT_M`]).
    pub fn object_mask(&self) -> Mask {
        self.height_mask(OBJECT_HEIGHT_M)
    }
    /// Pixels whose colour is within `tolerance` (Euclidean, 0–255 units) of `rgb`.
    pub fn color_mask(&self, rgb: [u8; 3], tolerance: f32) -> Mask {
        let t2 = tolerance * tolerance;
        Mask {
            width: self.width,
            height: self.height,
            values: (0..self.len())
                .map(|i| {
                    let d: f32 = (0..3)
                        .map(|c| (self.rgb[i * 3 + c] as f32 - rgb[c] as f32).powi(2))
                        .sum();
                    d <= t2
                })
                .collect(),
        }
    }
}

/// A float image: an affordance map, a distance field, a channel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Map {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` values, row-major.
    pub values: Vec<f32>,
}

impl Map {
    /// A map filled with `value`.
    pub fn filled(width: usize, height: usize, value: f32) -> Self {
        Map {
            width,
            height,
            values: vec![value; width * height],
        }
    }
    /// A map of zeros.
    pub fn zeros(width: usize, height: usize) -> Self {
        Self::filled(width, height, 0.0)
    }
    /// A map of the same size as `crop`, filled with zeros.
    pub fn zeros_like(crop: &Crop) -> Self {
        Self::zeros(crop.width, crop.height)
    }
    /// A map whose value at `(x, y)` is `f(x, y)`.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> Self {
        let mut values = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                values.push(f(x, y));
            }
        }
        Map {
            width,
            height,
            values,
        }
    }
    /// An isotropic Gaussian bump centred at `(cx, cy)` with deviation `sigma` pixels.
    pub fn gaussian(width: usize, height: usize, cx: f32, cy: f32, sigma: f32) -> Self {
        let s2 = 2.0 * sigma.max(1e-3).powi(2);
        Self::from_fn(width, height, |x, y| {
            let dx = x as f32 + 0.5 - cx;
            let dy = y as f32 + 0.5 - cy;
            (-(dx * dx + dy * dy) / s2).exp()
        })
    }
    /// The value at `(x, y)` (0 outside).
    pub fn get(&self, x: usize, y: usize) -> f32 {
        if x < self.width && y < self.height {
            self.values[y * self.width + x]
        } else {
            0.0
        }
    }
    /// Sets the value at `(x, y)` (ignored outside).
    pub fn set(&mut self, x: usize, y: usize, v: f32) {
        if x < self.width && y < self.height {
            self.values[y * self.width + x] = v;
        }
    }
    /// `f` applied to every value.
    pub fn map(&self, f: impl Fn(f32) -> f32) -> Map {
        Map {
            width: self.width,
            height: self.height,
            values: self.values.iter().map(|&v| f(v)).collect(),
        }
    }
    fn zip(&self, other: &Map, f: impl Fn(f32, f32) -> f32) -> Map {
        Map {
            width: self.width,
            height: self.height,
            values: self
                .values
                .iter()
                .zip(other.values.iter().chain(std::iter::repeat(&0.0)))
                .map(|(&a, &b)| f(a, b))
                .collect(),
        }
    }
    /// Pixel-wise sum.
    pub fn add(&self, other: &Map) -> Map {
        self.zip(other, |a, b| a + b)
    }
    /// Pixel-wise product.
    pub fn mul(&self, other: &Map) -> Map {
        self.zip(other, |a, b| a * b)
    }
    /// Every value times `k`.
    pub fn scale(&self, k: f32) -> Map {
        self.map(|v| v * k)
    }
    /// Zero wherever `mask` is false.
    pub fn masked(&self, mask: &Mask) -> Map {
        Map {
            width: self.width,
            height: self.height,
            values: self
                .values
                .iter()
                .zip(&mask.values)
                .map(|(&v, &m)| if m { v } else { 0.0 })
                .collect(),
        }
    }
    /// Pixels whose value is greater than `t`.
    pub fn threshold(&self, t: f32) -> Mask {
        Mask {
            width: self.width,
            height: self.height,
            values: self.values.iter().map(|&v| v > t).collect(),
        }
    }
    /// Largest value (negative infinity for an empty map; NaNs ignored).
    pub fn max(&self) -> f32 {
        self.values
            .iter()
            .copied()
            .filter(|v| !v.is_nan())
            .fold(f32::NEG_INFINITY, f32::max)
    }
    /// Smallest value (infinity for an empty map; NaNs ignored).
    pub fn min(&self) -> f32 {
        self.values
            .iter()
            .copied()
            .filter(|v| !v.is_nan())
            .fold(f32::INFINITY, f32::min)
    }
    /// Sum of all values.
    pub fn sum(&self) -> f32 {
        self.values.iter().sum()
    }
    /// The pixel with the largest value.
    pub fn argmax(&self) -> (usize, usize) {
        let mut best = (0, f32::NEG_INFINITY);
        for (i, &v) in self.values.iter().enumerate() {
            if v > best.1 {
                best = (i, v);
            }
        }
        (best.0 % self.width.max(1), best.0 / self.width.max(1))
    }
    /// Rescaled linearly to `[0, 1]` (min to 0, max to 1); a constant map becomes all ones.
    pub fn normalise(&self) -> Map {
        let (lo, hi) = (self.min(), self.max());
        if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
            return Map::filled(self.width, self.height, 1.0);
        }
        self.map(|v| (v - lo) / (hi - lo))
    }
    /// Divided by its sum, so it sums to 1 (unchanged when the sum is not positive).
    pub fn to_probabilities(&self) -> Map {
        let s = self.sum();
        if s > 0.0 {
            self.scale(1.0 / s)
        } else {
            self.clone()
        }
    }
    /// Gaussian blur with deviation `sigma` pixels (separable, edges clamped).
    pub fn blur(&self, sigma: f32) -> Map {
        if sigma <= 0.0 || self.values.is_empty() {
            return self.clone();
        }
        let r = (3.0 * sigma).ceil() as i64;
        let kernel: Vec<f32> = (-r..=r)
            .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
            .collect();
        let ksum: f32 = kernel.iter().sum();
        let (w, h) = (self.width as i64, self.height as i64);
        let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
            let mut out = vec![0.0; src.len()];
            for y in 0..h {
                for x in 0..w {
                    let mut acc = 0.0;
                    for (k, &kv) in kernel.iter().enumerate() {
                        let o = k as i64 - r;
                        let (sx, sy) = if horizontal {
                            ((x + o).clamp(0, w - 1), y)
                        } else {
                            (x, (y + o).clamp(0, h - 1))
                        };
                        acc += kv * src[(sy * w + sx) as usize];
                    }
                    out[(y * w + x) as usize] = acc / ksum;
                }
            }
            out
        };
        let tmp = pass(&self.values, true);
        Map {
            width: self.width,
            height: self.height,
            values: pass(&tmp, false),
        }
    }
}

/// A boolean image: which pixels belong to something.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mask {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` flags, row-major.
    pub values: Vec<bool>,
}

impl Mask {
    /// An all-false (or all-true) mask.
    pub fn filled(width: usize, height: usize, value: bool) -> Self {
        Mask {
            width,
            height,
            values: vec![value; width * height],
        }
    }
    /// The flag at `(x, y)` (false outside).
    pub fn get(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && self.values[y as usize * self.width + x as usize]
    }
    /// Number of true pixels.
    pub fn count(&self) -> usize {
        self.values.iter().filter(|&&v| v).count()
    }
    /// True when no pixel is set.
    pub fn is_empty(&self) -> bool {
        self.count() == 0
    }
    /// Mean `(x, y)` of the true pixels (pixel centres), if any.
    pub fn centroid(&self) -> Option<(f32, f32)> {
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
        for (i, &v) in self.values.iter().enumerate() {
            if v {
                sx += (i % self.width) as f32 + 0.5;
                sy += (i / self.width) as f32 + 0.5;
                n += 1;
            }
        }
        (n > 0).then(|| (sx / n as f32, sy / n as f32))
    }
    /// `(min_x, min_y, max_x, max_y)` of the true pixels, inclusive.
    pub fn bbox(&self) -> Option<(usize, usize, usize, usize)> {
        let mut b: Option<(usize, usize, usize, usize)> = None;
        for (i, &v) in self.values.iter().enumerate() {
            if v {
                let (x, y) = (i % self.width, i / self.width);
                b = Some(match b {
                    None => (x, y, x, y),
                    Some((a, c, d, e)) => (a.min(x), c.min(y), d.max(x), e.max(y)),
                });
            }
        }
        b
    }
    /// Pixels set in both.
    pub fn and(&self, other: &Mask) -> Mask {
        self.zip(other, |a, b| a && b)
    }
    /// Pixels set in either.
    pub fn or(&self, other: &Mask) -> Mask {
        self.zip(other, |a, b| a || b)
    }
    /// The complement.
    pub fn not(&self) -> Mask {
        Mask {
            width: self.width,
            height: self.height,
            values: self.values.iter().map(|v| !v).collect(),
        }
    }
    fn zip(&self, other: &Mask, f: impl Fn(bool, bool) -> bool) -> Mask {
        Mask {
            width: self.width,
            height: self.height,
            values: self
                .values
                .iter()
                .zip(other.values.iter().chain(std::iter::repeat(&false)))
                .map(|(&a, &b)| f(a, b))
                .collect(),
        }
    }
    /// 1.0 where set, 0.0 elsewhere.
    pub fn to_map(&self) -> Map {
        Map {
            width: self.width,
            height: self.height,
            values: self
                .values
                .iter()
                .map(|&v| if v { 1.0 } else { 0.0 })
                .collect(),
        }
    }
    /// Euclidean distance (pixels) from every set pixel to the nearest unset
    /// pixel or the crop's border, 0 on unset pixels. Large values are deep
    /// inside the shape: the thickest part of a stroke, the middle of a bowl.
    /// Exact (Felzenszwalb–Huttenlocher separable transform).
    pub fn distance_transform(&self) -> Map {
        let (w, h) = (self.width, self.height);
        // Treat everything beyond the border as unset: pad by one pixel.
        let (pw, ph) = (w + 2, h + 2);
        let inf = 1e12f32;
        let mut f: Vec<f32> = vec![0.0; pw * ph];
        for y in 0..h {
            for x in 0..w {
                if self.values[y * w + x] {
                    f[(y + 1) * pw + x + 1] = inf;
                }
            }
        }
        let mut col = vec![0.0; ph.max(pw)];
        for x in 0..pw {
            for y in 0..ph {
                col[y] = f[y * pw + x];
            }
            let d = edt_1d(&col[..ph]);
            for y in 0..ph {
                f[y * pw + x] = d[y];
            }
        }
        for y in 0..ph {
            let d = edt_1d(&f[y * pw..(y + 1) * pw]);
            f[y * pw..(y + 1) * pw].copy_from_slice(&d);
        }
        Map::from_fn(w, h, |x, y| f[(y + 1) * pw + x + 1].sqrt())
    }
    /// Euclidean distance (pixels) from every pixel to the nearest *set*
    /// pixel of this mask, 0 on set pixels; the crop's border does not
    /// count. With nothing set, every value is `width + height` (far).
    /// `rim.distance_to()` is how far each point is from a bowl's rim.
    pub fn distance_to(&self) -> Map {
        let (w, h) = (self.width, self.height);
        if self.is_empty() {
            return Map::filled(w, h, (w + h) as f32);
        }
        let inf = 1e12f32;
        let mut f: Vec<f32> = self
            .values
            .iter()
            .map(|&v| if v { 0.0 } else { inf })
            .collect();
        let mut col = vec![0.0; h];
        for x in 0..w {
            for y in 0..h {
                col[y] = f[y * w + x];
            }
            let d = edt_1d(&col);
            for y in 0..h {
                f[y * w + x] = d[y];
            }
        }
        for y in 0..h {
            let d = edt_1d(&f[y * w..(y + 1) * w]);
            f[y * w..(y + 1) * w].copy_from_slice(&d);
        }
        Map {
            width: w,
            height: h,
            values: f.iter().map(|v| v.sqrt()).collect(),
        }
    }
    /// Set pixels with at least one unset 4-neighbour (or on the crop border):
    /// the outline of each shape.
    pub fn outline(&self) -> Mask {
        let mut out = Mask::filled(self.width, self.height, false);
        for y in 0..self.height as i64 {
            for x in 0..self.width as i64 {
                if self.get(x, y)
                    && (!self.get(x - 1, y)
                        || !self.get(x + 1, y)
                        || !self.get(x, y - 1)
                        || !self.get(x, y + 1))
                {
                    out.values[y as usize * self.width + x as usize] = true;
                }
            }
        }
        out
    }
    /// Shrunk by `r` pixels (a pixel stays if its distance to the outside exceeds `r`).
    pub fn erode(&self, r: f32) -> Mask {
        self.distance_transform().threshold(r)
    }
    /// Grown by `r` pixels.
    pub fn dilate(&self, r: f32) -> Mask {
        self.not().distance_transform().threshold(r).not()
    }
    /// The connected components (8-connected), largest first.
    pub fn components(&self) -> Vec<Mask> {
        let (w, h) = (self.width, self.height);
        let mut label = vec![usize::MAX; w * h];
        let mut comps: Vec<Mask> = Vec::new();
        for start in 0..w * h {
            if !self.values[start] || label[start] != usize::MAX {
                continue;
            }
            let id = comps.len();
            let mut comp = Mask::filled(w, h, false);
            let mut queue = VecDeque::from([start]);
            label[start] = id;
            while let Some(i) = queue.pop_front() {
                comp.values[i] = true;
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (nx, ny) = (x + dx, y + dy);
                        if self.get(nx, ny) {
                            let j = ny as usize * w + nx as usize;
                            if label[j] == usize::MAX {
                                label[j] = id;
                                queue.push_back(j);
                            }
                        }
                    }
                }
            }
            comps.push(comp);
        }
        comps.sort_by_key(|c| std::cmp::Reverse(c.count()));
        comps
    }
    /// The largest connected component (an empty mask when nothing is set).
    pub fn largest_component(&self) -> Mask {
        self.components()
            .into_iter()
            .next()
            .unwrap_or_else(|| Mask::filled(self.width, self.height, false))
    }
    /// The component that contains the pixel nearest to `(x, y)`, or an
    /// empty mask when nothing is set.
    pub fn component_near(&self, x: f32, y: f32) -> Mask {
        self.components()
            .into_iter()
            .min_by(|a, b| {
                let d = |m: &Mask| {
                    m.values
                        .iter()
                        .enumerate()
                        .filter(|(_, v)| **v)
                        .map(|(i, _)| {
                            let px = (i % m.width) as f32 + 0.5 - x;
                            let py = (i / m.width) as f32 + 0.5 - y;
                            px * px + py * py
                        })
                        .fold(f32::INFINITY, f32::min)
                };
                d(a).total_cmp(&d(b))
            })
            .unwrap_or_else(|| Mask::filled(self.width, self.height, false))
    }
    /// The mask with its holes filled: unset pixels not connected to the
    /// crop's border become set (the O's hole, a bowl's inside).
    pub fn fill_holes(&self) -> Mask {
        let (w, h) = (self.width, self.height);
        let mut outside = vec![false; w * h];
        let mut queue = VecDeque::new();
        for y in 0..h {
            for x in 0..w {
                if (x == 0 || y == 0 || x + 1 == w || y + 1 == h) && !self.values[y * w + x] {
                    outside[y * w + x] = true;
                    queue.push_back(y * w + x);
                }
            }
        }
        while let Some(i) = queue.pop_front() {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                let (nx, ny) = (x + dx, y + dy);
                if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                    let j = ny as usize * w + nx as usize;
                    if !self.values[j] && !outside[j] {
                        outside[j] = true;
                        queue.push_back(j);
                    }
                }
            }
        }
        Mask {
            width: w,
            height: h,
            values: outside.iter().map(|o| !o).collect(),
        }
    }
}

/// Squared distance transform of one line (Felzenszwalb & Huttenlocher 2012).
fn edt_1d(f: &[f32]) -> Vec<f32> {
    let n = f.len();
    let mut d = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f32; n + 1];
    let mut k = 0usize;
    z[0] = f32::NEG_INFINITY;
    z[1] = f32::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let s =
                ((f[q] + (q * q) as f32) - (f[p] + (p * p) as f32)) / (2.0 * (q as f32 - p as f32));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0 and the parabola at q dominates from the start.
                v[0] = q;
                z[1] = f32::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f32::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, out) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f32 {
            k += 1;
        }
        let p = v[k];
        *out = (q as f32 - p as f32).powi(2) + f[p];
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 28×28 crop with a ring (an O seen from above) of outer radius 10
    /// and inner radius 5, 1 cm high, centred.
    fn ring() -> Crop {
        let (w, h) = (28, 28);
        let mut c = Crop {
            width: w,
            height: h,
            rgb: vec![200; w * h * 3],
            depth: vec![0.0; w * h],
        };
        for y in 0..h {
            for x in 0..w {
                let r = ((x as f32 + 0.5 - 14.0).powi(2) + (y as f32 + 0.5 - 14.0).powi(2)).sqrt();
                if (5.0..=10.0).contains(&r) {
                    c.depth[y * w + x] = 0.01;
                    c.rgb[(y * w + x) * 3] = 20;
                }
            }
        }
        c
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let m = ring().object_mask();
        let dt = m.distance_transform();
        for y in 0..28i64 {
            for x in 0..28i64 {
                let want = if !m.get(x, y) {
                    0.0
                } else {
                    let mut best = f32::INFINITY;
                    for v in -1..=28i64 {
                        for u in -1..=28i64 {
                            if !m.get(u, v) {
                                best = best.min((((u - x).pow(2) + (v - y).pow(2)) as f32).sqrt());
                            }
                        }
                    }
                    best
                };
                let got = dt.get(x as usize, y as usize);
                assert!((got - want).abs() < 1e-3, "({x},{y}): {got} vs {want}");
            }
        }
    }

    #[test]
    fn distance_to_ignores_the_border() {
        let mut m = Mask::filled(10, 10, false);
        m.values[0] = true;
        let d = m.distance_to();
        assert_eq!(d.get(0, 0), 0.0);
        assert!((d.get(9, 9) - (81.0f32 * 2.0).sqrt()).abs() < 1e-4);
        assert!((d.get(3, 0) - 3.0).abs() < 1e-4);
        assert_eq!(Mask::filled(4, 4, false).distance_to().get(1, 1), 8.0);
    }

    #[test]
    fn ring_helpers() {
        let c = ring();
        let m = c.object_mask();
        // The centre is the hole; filling holes sets it.
        assert!(!m.get(14, 14));
        assert!(m.fill_holes().get(14, 14));
        assert_eq!(m.components().len(), 1);
        let outline = m.outline();
        assert!(outline.count() < m.count());
        assert!(outline.get(14, 4) || outline.get(14, 3));
        // The deepest point of the ring is on the ring, not at the hole.
        let (x, y) = m.distance_transform().argmax();
        assert!(m.get(x as i64, y as i64));
        let red = c.channel(0);
        assert!(red.get(14, 4) < 0.1 && red.get(0, 0) > 0.7);
        assert_eq!(c.color_mask([20, 200, 200], 5.0).count(), m.count());
        assert!(m.erode(1.0).count() < m.count());
        assert!(m.dilate(1.0).count() > m.count());
    }

    #[test]
    fn map_ops() {
        let g = Map::gaussian(28, 28, 14.0, 14.0, 3.0);
        assert_eq!(g.argmax(), (13, 13));
        let n = g.scale(5.0).normalise();
        assert!((n.max() - 1.0).abs() < 1e-6 && n.min().abs() < 1e-6);
        let b = g.blur(2.0);
        assert!(b.max() < g.max());
        assert!((b.sum() - g.sum()).abs() / g.sum() < 0.05);
        let p = g.to_probabilities();
        assert!((p.sum() - 1.0).abs() < 1e-4);
        let m = g.threshold(0.5);
        assert!(m.count() > 0 && m.count() < 100);
        assert_eq!(g.masked(&m).threshold(0.0).count(), m.count());
        let two = {
            let mut m = Mask::filled(10, 10, false);
            m.values[0] = true;
            m.values[1] = true;
            m.values[99] = true;
            m
        };
        let comps = two.components();
        assert_eq!(comps.len(), 2);
        assert_eq!(comps[0].count(), 2);
        assert_eq!(two.component_near(9.0, 9.0).count(), 1);
        assert_eq!(two.bbox(), Some((0, 0, 9, 9)));
    }
}
