//! Observations: from the API's [`AgentObservation`] to the stored form and
//! from stored rows to network batches.

use crate::buffer::{ObsLayout, ObsRecord};
use crate::config::HoldLabel;
use crate::error::RlError;
use crate::kernels::geometry::{CROP, CROP_LEN, IN_C, crop_to_phase_u8};
use crate::network::{MISS_EXTRAS, ObsBatch, extras};
use candle_core::{Device, Tensor};
use explorllm_api::AgentObservation;
use std::sync::Arc;

/// Attention bias that removes an absent object as a key (large and finite,
/// so a row with every object absent stays a uniform average, not NaN).
const ABSENT_BIAS: f32 = -1e4;

/// The stored layout of an attention observation over `objects` slots:
/// u8 crops, then per object its [`extras`] values (6, or 9 with the miss
/// memory), then the `objects` present flags.
pub fn attention_layout(objects: usize, miss_memory: bool) -> ObsLayout {
    ObsLayout {
        crop_bytes: objects * CROP_LEN,
        floats: objects * (extras(miss_memory) + 1),
    }
}

/// Quantises and packs one observation for a learner built with or without
/// the miss memory; says what is wrong with a malformed one, and which
/// option to set for one whose miss memory does not match the learner's.
pub fn record_from_agent(
    o: &AgentObservation,
    objects: usize,
    miss_memory: bool,
) -> Result<ObsRecord, RlError> {
    let n = objects;
    let bad = |what: &str, got: usize, want: usize| {
        RlError::Input(format!(
            "observation field {what} has {got} values, expected {want} for {n} objects"
        ))
    };
    if o.num_objects as usize != n || o.crop_size as usize != CROP {
        return Err(RlError::Input(format!(
            "observation has {} objects with {}-pixel crops; this learner was built for {n} objects with {CROP}-pixel crops",
            o.num_objects, o.crop_size
        )));
    }
    for (what, got, want) in [
        ("crops", o.crops.len(), n * CROP * CROP * IN_C),
        ("centres", o.centres.len(), 2 * n),
        ("in_hand", o.in_hand.len(), n),
        ("goal", o.goal.len(), 2 * n),
        ("index", o.index.len(), n),
        ("present", o.present.len(), n),
    ] {
        if got != want {
            return Err(bad(what, got, want));
        }
    }
    match (miss_memory, o.missed.len()) {
        (false, 0) => {}
        (false, got) => {
            return Err(RlError::Input(format!(
                "observation carries the miss memory (`missed` has {got} values) but this \
                 learner was built without it: set `miss_memory = true` in the SAC settings \
                 ([algorithm.settings]) to learn from it, or set `[perception.settings] \
                 miss_memory = false` to leave it out of the observation"
            )));
        }
        (true, 0) => {
            return Err(RlError::Input(
                "observation has no miss memory (`missed` is empty) but this learner was \
                 built with `miss_memory = true`: set `[perception.settings] miss_memory = \
                 true` so that the environment fills it, or remove miss_memory from the SAC \
                 settings ([algorithm.settings])"
                    .into(),
            ));
        }
        (true, got) if got != MISS_EXTRAS * n => {
            return Err(bad("missed", got, MISS_EXTRAS * n));
        }
        (true, _) => {}
    }
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    if !(finite(&o.crops)
        && finite(&o.centres)
        && finite(&o.in_hand)
        && finite(&o.goal)
        && finite(&o.index)
        && finite(&o.present)
        && finite(&o.missed))
    {
        return Err(RlError::Input(
            "observation contains NaN or infinite values".into(),
        ));
    }
    let mut crops = vec![0u8; n * CROP_LEN];
    for (src, dst) in o
        .crops
        .chunks_exact(CROP_LEN)
        .zip(crops.chunks_exact_mut(CROP_LEN))
    {
        crop_to_phase_u8(src, dst);
    }
    let mut floats = Vec::with_capacity(n * (extras(miss_memory) + 1));
    for i in 0..n {
        floats.extend_from_slice(&[
            o.centres[2 * i],
            o.centres[2 * i + 1],
            o.in_hand[i],
            o.goal[2 * i],
            o.goal[2 * i + 1],
            o.index[i],
        ]);
        if miss_memory {
            floats.extend_from_slice(&o.missed[MISS_EXTRAS * i..MISS_EXTRAS * (i + 1)]);
        }
    }
    floats.extend_from_slice(&o.present);
    Ok(ObsRecord { crops, floats })
}

/// Builds the network input for `rows` stored observations (attention
/// layout over `objects` slots of [`attention_layout`]`(objects,
/// miss_memory)`, or vector observations for `None`).
pub fn batch_from_rows(
    crops: Vec<u8>,
    floats: &[f32],
    rows: usize,
    objects: Option<usize>,
    miss_memory: bool,
) -> candle_core::Result<ObsBatch> {
    let dev = &Device::Cpu;
    match objects {
        None => {
            let dim = floats.len() / rows.max(1);
            Ok(ObsBatch {
                batch: rows,
                crops: Arc::new(crops),
                extras: Tensor::from_slice(floats, (rows, dim), dev)?,
                key_bias: None,
            })
        }
        Some(n) => {
            let e = extras(miss_memory);
            let per = n * (e + 1);
            let mut extras = Vec::with_capacity(rows * n * e);
            let mut bias = Vec::with_capacity(rows * n);
            let mut any_absent = false;
            for r in 0..rows {
                let row = &floats[r * per..(r + 1) * per];
                extras.extend_from_slice(&row[..n * e]);
                for &p in &row[n * e..] {
                    let absent = p < 0.5;
                    any_absent |= absent;
                    bias.push(if absent { ABSENT_BIAS } else { 0.0 });
                }
            }
            let key_bias = if any_absent {
                Some(Tensor::from_vec(bias, (rows, 1, n), dev)?)
            } else {
                None
            };
            Ok(ObsBatch {
                batch: rows,
                crops: Arc::new(crops),
                extras: Tensor::from_vec(extras, (rows, n, e), dev)?,
                key_bias,
            })
        }
    }
}

/// The hold labels of `rows` stored transitions (attention layout over
/// `objects` slots, with or without the miss memory): for a row whose observation has nothing in the gripper,
/// 1 when its next observation has something in it that `label` counts
/// (any object, or only the one the goal flags mark to pick) and 0 when
/// not; `None` for a row that already holds an object. The in-hand flag is
/// the third per-object value of [`record_from_agent`]'s layout, the
/// pick-goal flag the fourth.
pub fn hold_labels(
    obs_floats: &[f32],
    next_floats: &[f32],
    rows: usize,
    objects: usize,
    miss_memory: bool,
    label: HoldLabel,
) -> Vec<Option<f32>> {
    let e = extras(miss_memory);
    let per = objects * (e + 1);
    let in_hand = |row: &[f32], i: usize| row[i * e + 2] > 0.5;
    let holds = |row: &[f32]| (0..objects).any(|i| in_hand(row, i));
    let counts = |obs: &[f32], next: &[f32]| match label {
        HoldLabel::Any => holds(next),
        HoldLabel::Instructed => (0..objects).any(|i| in_hand(next, i) && obs[i * e + 3] > 0.5),
    };
    (0..rows)
        .map(|r| {
            let span = r * per..(r + 1) * per;
            let obs = &obs_floats[span.clone()];
            if holds(obs) {
                None
            } else {
                Some(f32::from(u8::from(counts(obs, &next_floats[span]))))
            }
        })
        .collect()
}

/// Letter slots of the attention observation: the first three, as the
/// observation's object order is fixed, letters before bowls
/// ([`explorllm_api`]'s conventions; 3 letters and 3 bowls, paper §III).
pub const LETTER_SLOTS: usize = explorllm_api::NUM_OBJECTS / 2;

/// Per stored row, the object its action picks with nothing in the gripper
/// before: `Some(slot)` when the action's primitive is a pick (at most
/// [`explorllm_api::PLACE_THRESHOLD`]), the gripper is empty and among the
/// present objects the highest score is `slot`'s, the object the
/// perception's action decoding executes (ties to the lower slot); `None`
/// otherwise. `actions` holds `rows` actions of `action_dim` values laid out
/// as `[primitive, one score per object, residual x, residual y]`.
fn picked_objects<'a>(
    obs_floats: &'a [f32],
    actions: &'a [f32],
    rows: usize,
    objects: usize,
    miss_memory: bool,
    action_dim: usize,
) -> impl Iterator<Item = (&'a [f32], Option<usize>)> + 'a {
    let e = extras(miss_memory);
    let per = objects * (e + 1);
    (0..rows).map(move |r| {
        let obs = &obs_floats[r * per..(r + 1) * per];
        let act = &actions[r * action_dim..(r + 1) * action_dim];
        let empty = (0..objects).all(|i| obs[i * e + 2] <= 0.5);
        let chosen = (0..objects).filter(|&i| obs[objects * e + i] > 0.5).fold(
            None,
            |best: Option<usize>, i| match best {
                Some(b) if act[1 + b] >= act[1 + i] => Some(b),
                _ => Some(i),
            },
        );
        let pick = empty && act[0] <= explorllm_api::PLACE_THRESHOLD;
        (obs, chosen.filter(|_| pick))
    })
}

/// Per stored row, whether its action is a pick of the object the goal
/// flags mark to pick, with nothing in the gripper before: the action's
/// primitive is a pick (at most [`explorllm_api::PLACE_THRESHOLD`]) and among
/// the present objects its highest score is the instructed one's, the
/// object the perception's action decoding executes (ties to the lower
/// slot). `actions` holds `rows` actions of `action_dim` values laid out as
/// `[primitive, one score per object, residual x, residual y]`. The rows [`hold_labels`]
/// labels that pick the instructed letter: grasp-fit's data.
pub fn instructed_picks(
    obs_floats: &[f32],
    actions: &[f32],
    rows: usize,
    objects: usize,
    miss_memory: bool,
    action_dim: usize,
) -> Vec<bool> {
    let e = extras(miss_memory);
    picked_objects(obs_floats, actions, rows, objects, miss_memory, action_dim)
        .map(|(obs, chosen)| chosen.is_some_and(|i| obs[i * e + 3] > 0.5))
        .collect()
}

/// Per stored row, whether its action is a pick of a letter (one of the
/// first [`LETTER_SLOTS`] slots), with nothing in the gripper before, the
/// pick and the object read as [`instructed_picks`] reads them, whatever the
/// goal flags say: the long task's picks, whose goal flags mark no letter.
pub fn letter_picks(
    obs_floats: &[f32],
    actions: &[f32],
    rows: usize,
    objects: usize,
    miss_memory: bool,
    action_dim: usize,
) -> Vec<bool> {
    picked_objects(obs_floats, actions, rows, objects, miss_memory, action_dim)
        .map(|(_, chosen)| chosen.is_some_and(|i| i < LETTER_SLOTS))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One stored row over two objects with the given in-hand flags; the
    /// second object is the one to pick.
    fn row(in_hand: [f32; 2]) -> Vec<f32> {
        let mut v = Vec::new();
        for (i, h) in in_hand.into_iter().enumerate() {
            let pick = if i == 1 { 1.0 } else { 0.0 };
            v.extend_from_slice(&[0.1, 0.2, h, pick, 0.0, 0.5]);
        }
        v.extend_from_slice(&[1.0, 1.0]);
        v
    }

    #[test]
    fn hold_labels_read_the_in_hand_flags() {
        // Rows: a pick that held the second object (the instructed one), a
        // missed pick, a place (something held before: no label), a place
        // that put it down, a pick that held the first object (not the
        // instructed one).
        let obs: Vec<f32> = [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
            .into_iter()
            .flat_map(row)
            .collect();
        let next: Vec<f32> = [[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [1.0, 0.0]]
            .into_iter()
            .flat_map(row)
            .collect();
        assert_eq!(
            hold_labels(&obs, &next, 5, 2, false, HoldLabel::Any),
            vec![Some(1.0), Some(0.0), None, None, Some(1.0)]
        );
        assert_eq!(
            hold_labels(&obs, &next, 5, 2, false, HoldLabel::Instructed),
            vec![Some(1.0), Some(0.0), None, None, Some(0.0)]
        );
        // The same rows with a miss memory (flags and residuals of 1, so
        // that a read at the plain layout's offsets would see them): the
        // same labels.
        let widen = |rows: &[f32]| -> Vec<f32> {
            rows.chunks_exact(2 * 6 + 2)
                .flat_map(|r| {
                    let mut v = Vec::new();
                    for i in 0..2 {
                        v.extend_from_slice(&r[i * 6..i * 6 + 6]);
                        v.extend_from_slice(&[1.0, 1.0, 1.0]);
                    }
                    v.extend_from_slice(&r[12..]);
                    v
                })
                .collect()
        };
        let (wo, wn) = (widen(&obs), widen(&next));
        for label in [HoldLabel::Any, HoldLabel::Instructed] {
            assert_eq!(
                hold_labels(&wo, &wn, 5, 2, true, label),
                hold_labels(&obs, &next, 5, 2, false, label)
            );
        }
    }

    /// The miss memory is packed after each object's six values and
    /// reaches the batch's extras; without it the row is the plain one.
    #[test]
    fn the_miss_memory_is_packed_per_object() {
        let n = 2;
        let o = AgentObservation {
            num_objects: n as u32,
            crop_size: CROP as u32,
            crops: vec![0.5; n * CROP * CROP * IN_C],
            centres: vec![0.1, 0.2, 0.3, 0.4],
            in_hand: vec![0.0, 0.0],
            goal: vec![1.0, 0.0, 0.0, 1.0],
            index: vec![0.0, 1.0],
            present: vec![1.0, 1.0],
            missed: vec![0.0, 0.0, 0.0, 1.0, 0.25, -0.5],
        };
        let rec = record_from_agent(&o, n, true).unwrap();
        assert_eq!(attention_layout(n, true).floats, rec.floats.len());
        assert_eq!(
            rec.floats,
            vec![
                0.1, 0.2, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, //
                0.3, 0.4, 0.0, 0.0, 1.0, 1.0, 1.0, 0.25, -0.5, //
                1.0, 1.0
            ]
        );
        let b = batch_from_rows(rec.crops.clone(), &rec.floats, 1, Some(n), true).unwrap();
        assert_eq!(b.extras.dims(), &[1, n, 9]);
        let plain = AgentObservation {
            missed: Vec::new(),
            ..o.clone()
        };
        let rec = record_from_agent(&plain, n, false).unwrap();
        assert_eq!(attention_layout(n, false).floats, rec.floats.len());
        assert_eq!(rec.floats.len(), 2 * 7);
        assert!(record_from_agent(&o, n, false).is_err());
        assert!(record_from_agent(&plain, n, true).is_err());
    }

    #[test]
    fn instructed_picks_are_picks_of_the_flagged_object() {
        // Two objects, the second flagged to pick (see `row`). Actions:
        // [primitive, score 0, score 1, x, y].
        let empty = row([0.0, 0.0]);
        let mut absent = row([0.0, 0.0]);
        let len = absent.len();
        absent[len - 1] = 0.0; // the instructed object is not detected
        let obs: Vec<f32> = [
            empty.clone(),
            empty.clone(),
            empty.clone(),
            row([1.0, 0.0]),
            absent,
            empty,
        ]
        .concat();
        let actions: Vec<f32> = [
            [-0.5, 0.1, 0.9, 0.3, 0.0], // picks the instructed object
            [-0.5, 0.9, 0.1, 0.3, 0.0], // picks the other one
            [0.5, 0.1, 0.9, 0.3, 0.0],  // a place
            [-0.5, 0.1, 0.9, 0.3, 0.0], // something is already held
            [-0.5, 0.1, 0.9, 0.3, 0.0], // its score wins, but it is absent
            [-0.5, 0.4, 0.4, 0.3, 0.0], // a tie goes to the lower slot
        ]
        .concat();
        assert_eq!(
            instructed_picks(&obs, &actions, 6, 2, false, 5),
            vec![true, false, false, false, false, false]
        );
    }

    #[test]
    fn letter_picks_are_picks_of_the_first_three_slots_whatever_the_goal_flags() {
        // Six objects, no goal flag set (the long task), every one present
        // but slot 1 in the fourth row; the second row holds slot 0.
        let n = explorllm_api::NUM_OBJECTS;
        let scene = |held: Option<usize>, absent: Option<usize>| {
            let mut v = Vec::new();
            for i in 0..n {
                let h = if held == Some(i) { 1.0 } else { 0.0 };
                v.extend_from_slice(&[0.1, 0.2, h, 0.0, 0.0, i as f32 / 5.0]);
            }
            v.extend((0..n).map(|i| if absent == Some(i) { 0.0 } else { 1.0 }));
            v
        };
        let obs: Vec<f32> = [
            scene(None, None),
            scene(Some(0), None),
            scene(None, None),
            scene(None, Some(1)),
            scene(None, None),
            scene(None, None),
        ]
        .concat();
        // [primitive, six scores, x, y]
        let act = |p: f32, best: usize, second: usize| {
            let mut a = vec![p];
            a.extend((0..n).map(|i| match i {
                _ if i == best => 0.9,
                _ if i == second => 0.5,
                _ => 0.0,
            }));
            a.extend_from_slice(&[0.3, 0.0]);
            a
        };
        let actions: Vec<f32> = [
            act(-0.5, 2, 0), // picks the third letter
            act(-0.5, 1, 0), // something is already held
            act(-0.5, 4, 0), // picks a bowl
            act(-0.5, 1, 5), // the letter's score wins but it is absent: a bowl
            act(0.5, 0, 1),  // a place
            act(-0.5, 0, 1), // picks the first letter
        ]
        .concat();
        assert_eq!(LETTER_SLOTS, 3);
        assert_eq!(
            letter_picks(&obs, &actions, 6, n, false, 1 + n + 2),
            vec![true, false, false, false, false, true]
        );
        // No goal flag is set, so no row is an instructed pick.
        assert_eq!(
            instructed_picks(&obs, &actions, 6, n, false, 1 + n + 2),
            vec![false; 6]
        );
    }
}
