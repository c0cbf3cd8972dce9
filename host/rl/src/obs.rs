//! Observations: from the API's [`AgentObservation`] to the stored form and
//! from stored rows to network batches.

use crate::buffer::{ObsLayout, ObsRecord};
use crate::config::HoldLabel;
use crate::error::RlError;
use crate::kernels::geometry::{CROP, CROP_LEN, IN_C, crop_to_phase_u8};
use crate::network::{EXTRAS, ObsBatch};
use candle_core::{Device, Tensor};
use explorllm_api::AgentObservation;
use std::sync::Arc;

/// Attention bias that removes an absent object as a key (large and finite,
/// so a row with every object absent stays a uniform average, not NaN).
const ABSENT_BIAS: f32 = -1e4;

/// The stored layout of an attention observation over `objects` slots:
/// u8 crops, then per object the 6 extras, then the 6 present flags.
pub fn attention_layout(objects: usize) -> ObsLayout {
    ObsLayout {
        crop_bytes: objects * CROP_LEN,
        floats: objects * (EXTRAS + 1),
    }
}

/// Quantises and packs one observation; says what is wrong with a malformed one.
pub fn record_from_agent(o: &AgentObservation, objects: usize) -> Result<ObsRecord, RlError> {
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
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    if !(finite(&o.crops)
        && finite(&o.centres)
        && finite(&o.in_hand)
        && finite(&o.goal)
        && finite(&o.index)
        && finite(&o.present))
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
    let mut floats = Vec::with_capacity(n * (EXTRAS + 1));
    for i in 0..n {
        floats.extend_from_slice(&[
            o.centres[2 * i],
            o.centres[2 * i + 1],
            o.in_hand[i],
            o.goal[2 * i],
            o.goal[2 * i + 1],
            o.index[i],
        ]);
    }
    floats.extend_from_slice(&o.present);
    Ok(ObsRecord { crops, floats })
}

/// Builds the network input for `rows` stored observations.
pub fn batch_from_rows(
    crops: Vec<u8>,
    floats: &[f32],
    rows: usize,
    objects: Option<usize>,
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
            let per = n * (EXTRAS + 1);
            let mut extras = Vec::with_capacity(rows * n * EXTRAS);
            let mut bias = Vec::with_capacity(rows * n);
            let mut any_absent = false;
            for r in 0..rows {
                let row = &floats[r * per..(r + 1) * per];
                extras.extend_from_slice(&row[..n * EXTRAS]);
                for &p in &row[n * EXTRAS..] {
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
                extras: Tensor::from_vec(extras, (rows, n, EXTRAS), dev)?,
                key_bias,
            })
        }
    }
}

/// The hold labels of `rows` stored transitions (attention layout over
/// `objects` slots): for a row whose observation has nothing in the gripper,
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
    label: HoldLabel,
) -> Vec<Option<f32>> {
    let per = objects * (EXTRAS + 1);
    let in_hand = |row: &[f32], i: usize| row[i * EXTRAS + 2] > 0.5;
    let holds = |row: &[f32]| (0..objects).any(|i| in_hand(row, i));
    let counts = |obs: &[f32], next: &[f32]| match label {
        HoldLabel::Any => holds(next),
        HoldLabel::Instructed => {
            (0..objects).any(|i| in_hand(next, i) && obs[i * EXTRAS + 3] > 0.5)
        }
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
            hold_labels(&obs, &next, 5, 2, HoldLabel::Any),
            vec![Some(1.0), Some(0.0), None, None, Some(1.0)]
        );
        assert_eq!(
            hold_labels(&obs, &next, 5, 2, HoldLabel::Instructed),
            vec![Some(1.0), Some(0.0), None, None, Some(0.0)]
        );
    }
}
