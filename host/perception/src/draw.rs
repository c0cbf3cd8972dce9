//! Drawing detections over a frame, for `explorllm detect --out`.

use explorllm_api::{BBox, Detection, Point, RgbdImage};

/// Colour of detected boxes and centres.
pub const DETECTION_RGB: [u8; 3] = [255, 255, 255];
/// Colour of ground-truth centres, when drawn.
pub const TRUTH_RGB: [u8; 3] = [255, 0, 0];

fn put(rgb: &mut [u8], w: i64, h: i64, x: i64, y: i64, c: [u8; 3]) {
    if (0..w).contains(&x) && (0..h).contains(&y) {
        let i = 3 * (y * w + x) as usize;
        rgb[i..i + 3].copy_from_slice(&c);
    }
}

/// A copy of the frame's RGB with each detection's box outlined and its
/// centre marked by a cross in [`DETECTION_RGB`], and the `truth` centres
/// (if given) as small crosses in [`TRUTH_RGB`].
pub fn draw_detections(image: &RgbdImage, detections: &[Detection], truth: &[Point]) -> Vec<u8> {
    let mut rgb = image.rgb.clone();
    let (w, h) = (image.width as i64, image.height as i64);
    let bx = |b: &BBox, c: [u8; 3], rgb: &mut [u8]| {
        let (x0, y0) = (b.min.x.floor() as i64, b.min.y.floor() as i64);
        let (x1, y1) = (b.max.x.ceil() as i64 - 1, b.max.y.ceil() as i64 - 1);
        for x in x0..=x1 {
            put(rgb, w, h, x, y0, c);
            put(rgb, w, h, x, y1, c);
        }
        for y in y0..=y1 {
            put(rgb, w, h, x0, y, c);
            put(rgb, w, h, x1, y, c);
        }
    };
    let cross = |p: Point, r: i64, c: [u8; 3], rgb: &mut [u8]| {
        let (x, y) = (p.x.floor() as i64, p.y.floor() as i64);
        for d in -r..=r {
            put(rgb, w, h, x + d, y, c);
            put(rgb, w, h, x, y + d, c);
        }
    };
    for d in detections {
        bx(&d.bbox, DETECTION_RGB, &mut rgb);
        cross(d.centre, 3, DETECTION_RGB, &mut rgb);
    }
    for &t in truth {
        cross(t, 1, TRUTH_RGB, &mut rgb);
    }
    rgb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_and_cross_land_on_the_right_pixels() {
        let img = RgbdImage {
            width: 20,
            height: 10,
            rgb: vec![0; 600],
            depth: vec![0.0; 200],
        };
        let d = Detection {
            label: "x".into(),
            bbox: BBox {
                min: Point { x: 2.0, y: 1.0 },
                max: Point { x: 8.0, y: 6.0 },
            },
            centre: Point { x: 5.5, y: 3.5 },
            score: 1.0,
        };
        let out = draw_detections(&img, &[d], &[Point { x: 19.5, y: 9.5 }]);
        let at = |x: usize, y: usize| &out[3 * (y * 20 + x)..3 * (y * 20 + x) + 3];
        assert_eq!(at(2, 1), &DETECTION_RGB);
        assert_eq!(at(7, 5), &DETECTION_RGB);
        assert_eq!(at(5, 3), &DETECTION_RGB);
        assert_eq!(at(19, 9), &TRUTH_RGB);
        assert_eq!(at(12, 8), &[0, 0, 0]);
    }
}
