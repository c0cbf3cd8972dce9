//! Rotation augmentation of sampled minibatches (`SacConfig::rotation_augment`).
//!
//! Every crop of the attention observation is a top-down RGB-D patch cut
//! around a detected centre with the image's axes, and the action's residual
//! (its last two dimensions, x then y in image axes over ±`RESIDUAL_PX`) is
//! the acting point's offset from that centre. Turning the world a quarter
//! turn about the vertical axis through each centre turns every crop by 90°
//! and the residual with it, and leaves what happens unchanged: the suction
//! cup lands on the same part of the same letter, a place lands on the same
//! part of the bowl. So a stored transition with its crops (observation and
//! next observation) and residual turned by the same `k · 90°` is another
//! transition of the same reward, which four times the orientations of the
//! letters under each residual that the critic learns from. This is the
//! data side of the rotation equivariance that Transporter Networks (Zeng et
//! al., 2020) and equivariant SAC for picking (Wang et al., 2022) build into
//! their networks; the paper's network is unchanged.
//!
//! Exactness: the crop turns about its own centre (the corner of crop pixel
//! `(14, 14)`) and the residual about the detected centre, which lies
//! inside that pixel, off the corner by the centre's sub-pixel position `f`
//! (the crop's origin is the centre's image pixel less half the crop). A
//! turned residual therefore points `R f − f` away from the turned point of
//! the letter: at most 2 image pixels, about 1 on average, at any
//! `crop_scale`. The residual is left uncorrected: the learner does not
//! know the image's size, which `f` needs (the observation's centres are
//! normalised), and `explorllm grasp-fit` finds the turned picks as useful
//! as four times as many plain ones. The observation's other features
//! (centres, goals, in-hand flags, letter indices) are not turned: they say
//! where objects are on the table and which is which, which no residual
//! depends on. The miss memory's residuals
//! ([`crate::SacConfig::miss_memory`]) are residuals too, in the action's
//! units and axes, so [`rotate_missed`] turns them with the row's turn.

use crate::kernels::geometry::{CROP, CROP_LEN, IN_C, PH, PLANE_STORED};
use crate::network::{EXTRAS, extras};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::sync::OnceLock;

/// Index of pixel `(y, x)`, channel `c` in the stored (phase) crop layout of
/// [`crate::kernels::geometry::crop_to_phase_u8`].
fn phase_index(y: usize, x: usize, c: usize) -> usize {
    (c * 4 + (y & 1) * 2 + (x & 1)) * PLANE_STORED + (y >> 1) * PH + (x >> 1)
}

/// The pixel of the unturned crop that pixel `(y, x)` of the crop turned by
/// `k` quarter turns shows. A quarter turn takes the offset `(dx, dy)` from
/// the crop's centre to `(−dy, dx)` (image axes: x right, y down), the same
/// map as [`rotate_residual`].
fn source_pixel(y: usize, x: usize, k: u8) -> (usize, usize) {
    let m = CROP - 1;
    match k % 4 {
        0 => (y, x),
        1 => (m - x, y),
        2 => (m - y, m - x),
        _ => (x, m - y),
    }
}

/// For each quarter-turn count, `table[dst] = src` over the stored layout.
fn tables() -> &'static [Vec<u16>; 4] {
    static TABLES: OnceLock<[Vec<u16>; 4]> = OnceLock::new();
    TABLES.get_or_init(|| {
        std::array::from_fn(|k| {
            let mut t = vec![0u16; CROP_LEN];
            for y in 0..CROP {
                for x in 0..CROP {
                    let (sy, sx) = source_pixel(y, x, k as u8);
                    for c in 0..IN_C {
                        t[phase_index(y, x, c)] = phase_index(sy, sx, c) as u16;
                    }
                }
            }
            t
        })
    })
}

/// Turns one stored crop (phase layout, [`CROP_LEN`] bytes) by `k` quarter
/// turns into `out`.
pub fn rotate_crop(src: &[u8], k: u8, out: &mut [u8]) {
    debug_assert_eq!(src.len(), CROP_LEN);
    debug_assert_eq!(out.len(), CROP_LEN);
    let t = &tables()[(k % 4) as usize];
    for (o, &s) in out.iter_mut().zip(t) {
        *o = src[s as usize];
    }
}

/// Turns a residual `(x, y)` by `k` quarter turns: `(x, y) → (−y, x)` per
/// turn. The residual's square range maps onto itself.
pub fn rotate_residual(x: f32, y: f32, k: u8) -> (f32, f32) {
    match k % 4 {
        0 => (x, y),
        1 => (-y, x),
        2 => (-x, -y),
        _ => (y, -x),
    }
}

/// Turns each row of a sampled minibatch by its own `k ~ U{0, 1, 2, 3}`
/// drawn from `rng`: every crop of the observation and of the next
/// observation, and the residual (the action's last two dimensions).
/// `crop_bytes` is a row's crop bytes (`objects × CROP_LEN`). Returns each
/// row's number of quarter turns, for [`rotate_missed`].
pub fn rotate_rows(
    obs_crops: &mut [u8],
    next_crops: &mut [u8],
    actions: &mut [f32],
    crop_bytes: usize,
    action_dim: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<u8> {
    debug_assert!(action_dim >= 2 && crop_bytes.is_multiple_of(CROP_LEN));
    let rows = actions.len() / action_dim;
    // The turns are drawn in row order, then the rows are turned on the
    // thread pool: the result does not depend on the number of threads.
    let turns: Vec<u8> = (0..rows).map(|_| rng.random_range(0..4)).collect();
    for crops in [&mut *obs_crops, &mut *next_crops] {
        crops
            .par_chunks_exact_mut(crop_bytes)
            .zip(&turns)
            .filter(|(_, k)| **k != 0)
            .for_each_init(
                || vec![0u8; CROP_LEN],
                |tmp, (row, &k)| {
                    for crop in row.chunks_exact_mut(CROP_LEN) {
                        rotate_crop(crop, k, tmp);
                        crop.copy_from_slice(tmp);
                    }
                },
            );
    }
    for (a, &k) in actions.chunks_exact_mut(action_dim).zip(&turns) {
        let (x, y) = rotate_residual(a[action_dim - 2], a[action_dim - 1], k);
        a[action_dim - 2] = x;
        a[action_dim - 1] = y;
    }
    turns
}

/// Turns the miss memory's residuals in stored float rows of the attention
/// layout with the miss memory over `objects` slots
/// ([`crate::obs::attention_layout`]`(objects, true)`), row `r` by
/// `turns[r]` quarter turns as [`rotate_residual`] turns the action's: each
/// object's `(x, y)` after its missed flag. A flag of 0 has a zero residual,
/// which stays zero.
pub fn rotate_missed(floats: &mut [f32], turns: &[u8], objects: usize) {
    let e = extras(true);
    let per = objects * (e + 1);
    debug_assert_eq!(floats.len(), per * turns.len());
    for (row, &k) in floats.chunks_exact_mut(per).zip(turns) {
        if k % 4 == 0 {
            continue;
        }
        for i in 0..objects {
            let o = i * e + EXTRAS + 1;
            let (x, y) = rotate_residual(row[o], row[o + 1], k);
            row[o] = x;
            row[o + 1] = y;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::geometry::hwc_u8_to_phase_u8;
    use rand::SeedableRng;

    /// A crop whose every pixel and channel has its own byte pattern.
    fn patterned(seed: u64) -> Vec<u8> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..CROP_LEN).map(|_| rng.random()).collect()
    }

    /// The pixel under a residual offset (in crop pixels from the crop's
    /// centre, half-integers) shows, after a turn, at the turned offset.
    #[test]
    fn the_turned_residual_points_at_the_turned_pixel() {
        let hwc = patterned(1);
        let mut phase = vec![0u8; CROP_LEN];
        hwc_u8_to_phase_u8(&hwc, &mut phase);
        let half = CROP as f32 / 2.0;
        for k in 0..4u8 {
            let mut turned = vec![0u8; CROP_LEN];
            rotate_crop(&phase, k, &mut turned);
            for y in 0..CROP {
                for x in 0..CROP {
                    let (dx, dy) = (x as f32 + 0.5 - half, y as f32 + 0.5 - half);
                    let (tx, ty) = rotate_residual(dx, dy, k);
                    let (ux, uy) = ((tx + half - 0.5) as usize, (ty + half - 0.5) as usize);
                    for c in 0..IN_C {
                        assert_eq!(
                            turned[phase_index(uy, ux, c)],
                            hwc[(y * CROP + x) * IN_C + c],
                            "k={k} pixel ({y}, {x}) channel {c}"
                        );
                    }
                }
            }
        }
    }

    /// Four quarter turns are the identity, and each turn permutes the bytes.
    #[test]
    fn four_turns_are_the_identity() {
        let c = patterned(2);
        let mut a = c.clone();
        let mut b = vec![0u8; CROP_LEN];
        for _ in 0..4 {
            rotate_crop(&a, 1, &mut b);
            std::mem::swap(&mut a, &mut b);
        }
        assert_eq!(a, c);
        rotate_crop(&c, 1, &mut b);
        assert_ne!(b, c);
        let (mut sb, mut sc) = (b.clone(), c.clone());
        sb.sort_unstable();
        sc.sort_unstable();
        assert_eq!(sb, sc);
        let (mut x, mut y) = (0.3f32, -0.8f32);
        for _ in 0..4 {
            (x, y) = rotate_residual(x, y, 1);
        }
        assert_eq!((x, y), (0.3, -0.8));
    }

    /// Rows are turned independently, observation and next observation by
    /// the same turn as the residual, and the other action dimensions stay.
    #[test]
    fn rows_turn_observation_next_and_residual_together() {
        let objects = 2;
        let cb = objects * CROP_LEN;
        let rows = 64;
        let obs: Vec<u8> = (0..rows * objects)
            .flat_map(|i| patterned(10 + i as u64))
            .collect();
        let next: Vec<u8> = (0..rows * objects)
            .flat_map(|i| patterned(500 + i as u64))
            .collect();
        let a_dim = 5;
        let actions: Vec<f32> = (0..rows * a_dim)
            .map(|i| (i % 7) as f32 / 7.0 - 0.4)
            .collect();
        let (mut o2, mut n2, mut a2) = (obs.clone(), next.clone(), actions.clone());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        rotate_rows(&mut o2, &mut n2, &mut a2, cb, a_dim, &mut rng);
        let mut turns = [0usize; 4];
        let mut tmp = vec![0u8; CROP_LEN];
        for r in 0..rows {
            let a = &actions[r * a_dim..(r + 1) * a_dim];
            let b = &a2[r * a_dim..(r + 1) * a_dim];
            assert_eq!(a[..a_dim - 2], b[..a_dim - 2]);
            let k = (0..4u8)
                .find(|&k| {
                    rotate_residual(a[a_dim - 2], a[a_dim - 1], k) == (b[a_dim - 2], b[a_dim - 1])
                })
                .expect("the residual is turned by a quarter-turn count");
            turns[k as usize] += 1;
            for (src, dst) in [(&obs, &o2), (&next, &n2)] {
                for j in 0..objects {
                    let s = r * cb + j * CROP_LEN;
                    rotate_crop(&src[s..s + CROP_LEN], k, &mut tmp);
                    assert_eq!(tmp, dst[s..s + CROP_LEN], "row {r} object {j}");
                }
            }
        }
        assert!(turns.iter().all(|&t| t >= 5), "each turn drawn: {turns:?}");
    }

    /// The miss memory's residuals turn as the action's do, and nothing
    /// else in the row moves.
    #[test]
    fn missed_residuals_turn_with_the_row() {
        let objects = 2;
        let e = extras(true);
        let per = objects * (e + 1);
        let rows = 4;
        let floats: Vec<f32> = (0..rows * per).map(|i| i as f32 * 0.01 - 0.3).collect();
        let turns = [0u8, 1, 2, 3];
        let mut turned = floats.clone();
        rotate_missed(&mut turned, &turns, objects);
        for (r, &k) in turns.iter().enumerate() {
            let (a, b) = (
                &floats[r * per..(r + 1) * per],
                &turned[r * per..(r + 1) * per],
            );
            for j in 0..per {
                let slot = (j < objects * e).then(|| (j / e, j % e));
                match slot {
                    Some((i, c)) if c == EXTRAS + 1 => {
                        let want = rotate_residual(a[j], a[j + 1], k);
                        assert_eq!((b[j], b[j + 1]), want, "row {r} object {i}");
                    }
                    Some((_, c)) if c == EXTRAS + 2 => {}
                    _ => assert_eq!(a[j], b[j], "row {r} value {j}"),
                }
            }
        }
    }
}
