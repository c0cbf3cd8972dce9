//! The object-centric action mapping: SAC's 9-D action
//! `[primitive, 6 object scores, residual x, residual y]` in `[-1, 1]` ↔
//! `(k, i, x_r)` with the executed point `x = centre(i) + x_r`.

use explorllm_api::{ACTION_DIM, NUM_OBJECTS, Point, Primitive, RESIDUAL_PX, SimAction};

use crate::error::PerceptionError;
use crate::observation::Perceived;

/// The primitive component above which the action is a place (the API's
/// [`explorllm_api::PLACE_THRESHOLD`], which the learner reads too).
pub const PLACE_THRESHOLD: f32 = explorllm_api::PLACE_THRESHOLD;

/// A 9-D action decoded into the object-centric form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodedAction {
    /// Pick or place.
    pub primitive: Primitive,
    /// The object slot acted on.
    pub object: u32,
    /// Offset from the object's detected centre, pixels, within ±[`RESIDUAL_PX`].
    pub residual: Point,
    /// What the simulator executes: `centre(object) + residual`.
    pub sim: SimAction,
}

/// Decodes a 9-D action: primitive by [`PLACE_THRESHOLD`], the object is
/// the arg-max score among *present* slots (a masked slot cannot be acted
/// on; ties go to the lower index), the residual is the last two
/// components clipped to `[-1, 1]` times [`RESIDUAL_PX`].
pub fn decode_action(
    action: &[f32],
    perceived: &Perceived,
) -> Result<DecodedAction, PerceptionError> {
    if action.len() != ACTION_DIM {
        return Err(PerceptionError::BadAction(format!(
            "an action has {ACTION_DIM} components, got {}",
            action.len()
        )));
    }
    if let Some(bad) = action.iter().find(|v| !v.is_finite()) {
        return Err(PerceptionError::BadAction(format!(
            "the action contains {bad}: {action:?}"
        )));
    }
    let primitive = if action[0] > PLACE_THRESHOLD {
        Primitive::Place
    } else {
        Primitive::Pick
    };
    let slots = perceived.objects.len().min(NUM_OBJECTS);
    let mut object: Option<usize> = None;
    for i in (0..slots).filter(|&i| perceived.objects[i].present) {
        if object.is_none_or(|o| action[1 + i] > action[1 + o]) {
            object = Some(i);
        }
    }
    let object = object.ok_or_else(|| {
        PerceptionError::BadAction("no object is detected, so no action can be mapped".into())
    })?;
    let residual = Point {
        x: action[1 + NUM_OBJECTS].clamp(-1.0, 1.0) * RESIDUAL_PX,
        y: action[2 + NUM_OBJECTS].clamp(-1.0, 1.0) * RESIDUAL_PX,
    };
    let c = perceived.objects[object].centre;
    Ok(DecodedAction {
        primitive,
        object: object as u32,
        residual,
        sim: SimAction {
            primitive,
            position: Point {
                x: c.x + residual.x,
                y: c.y + residual.y,
            },
        },
    })
}

/// The inverse of [`decode_action`], used to store an exploration action
/// in the replay buffer: primitive `+1` (place) or `-1` (pick), score `+1`
/// on the chosen slot and `-1` on the others, residual divided by
/// [`RESIDUAL_PX`] and clipped to `[-1, 1]`.
pub fn encode_action(
    primitive: Primitive,
    object: u32,
    residual: Point,
) -> Result<Vec<f32>, PerceptionError> {
    if object as usize >= NUM_OBJECTS {
        return Err(PerceptionError::BadAction(format!(
            "object {object} is not one of the {NUM_OBJECTS} slots"
        )));
    }
    if !(residual.x.is_finite() && residual.y.is_finite()) {
        return Err(PerceptionError::BadAction(format!(
            "the residual {residual:?} is not finite"
        )));
    }
    let mut a = vec![-1.0f32; ACTION_DIM];
    a[0] = match primitive {
        Primitive::Place => 1.0,
        Primitive::Pick => -1.0,
    };
    a[1 + object as usize] = 1.0;
    a[1 + NUM_OBJECTS] = (residual.x / RESIDUAL_PX).clamp(-1.0, 1.0);
    a[2 + NUM_OBJECTS] = (residual.y / RESIDUAL_PX).clamp(-1.0, 1.0);
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use explorllm_api::{BBox, ObjectKind, PolicyObject};
    use rand::{Rng, SeedableRng};

    fn perceived(missing: &[usize]) -> Perceived {
        Perceived {
            objects: (0..NUM_OBJECTS)
                .map(|i| PolicyObject {
                    label: format!("object {i}"),
                    kind: if i < 3 {
                        ObjectKind::Letter
                    } else {
                        ObjectKind::Bowl
                    },
                    name: String::new(),
                    color: String::new(),
                    centre: Point {
                        x: 20.0 + 31.0 * i as f32,
                        y: 40.0 + 7.5 * i as f32,
                    },
                    bbox: BBox::default(),
                    present: !missing.contains(&i),
                })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn encode_then_decode_round_trips() {
        let p = perceived(&[4]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..1000 {
            let k = if rng.random_bool(0.5) {
                Primitive::Place
            } else {
                Primitive::Pick
            };
            let i = [0u32, 1, 2, 3, 5][rng.random_range(0..5)];
            let r = Point {
                x: rng.random_range(-RESIDUAL_PX..=RESIDUAL_PX),
                y: rng.random_range(-RESIDUAL_PX..=RESIDUAL_PX),
            };
            let a = encode_action(k, i, r).unwrap();
            assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)));
            let d = decode_action(&a, &p).unwrap();
            assert_eq!((d.primitive, d.object), (k, i));
            assert!((d.residual.x - r.x).abs() < 1e-4 && (d.residual.y - r.y).abs() < 1e-4);
            let c = p.objects[i as usize].centre;
            assert!((d.sim.position.x - (c.x + r.x)).abs() < 1e-3);
            assert!((d.sim.position.y - (c.y + r.y)).abs() < 1e-3);
        }
    }

    #[test]
    fn decode_then_encode_keeps_the_meaning_of_any_action() {
        let p = perceived(&[]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        for _ in 0..1000 {
            let a: Vec<f32> = (0..ACTION_DIM)
                .map(|_| rng.random_range(-1.2f32..1.2))
                .collect();
            let d = decode_action(&a, &p).unwrap();
            let back = decode_action(
                &encode_action(d.primitive, d.object, d.residual).unwrap(),
                &p,
            )
            .unwrap();
            assert_eq!(back, d);
        }
    }

    #[test]
    fn threshold_masked_slots_and_bad_actions() {
        let p = perceived(&[1]);
        let mut a = vec![0.0f32; ACTION_DIM];
        a[0] = 0.0; // exactly at the threshold: pick
        a[2] = 0.9; // slot 1 is masked: ignored
        a[3] = 0.5; // slot 2
        let d = decode_action(&a, &p).unwrap();
        assert_eq!((d.primitive, d.object), (Primitive::Pick, 2));
        a[0] = 0.01;
        assert_eq!(decode_action(&a, &p).unwrap().primitive, Primitive::Place);
        // Residuals beyond the box are clipped to ±14 px.
        a[7] = 3.0;
        a[8] = -3.0;
        let d = decode_action(&a, &p).unwrap();
        assert_eq!((d.residual.x, d.residual.y), (RESIDUAL_PX, -RESIDUAL_PX));
        a[5] = f32::NAN;
        assert!(decode_action(&a, &p).is_err());
        assert!(decode_action(&[0.0; 8], &p).is_err());
        let all_missing = perceived(&[0, 1, 2, 3, 4, 5]);
        assert!(decode_action(&[0.0; ACTION_DIM], &all_missing).is_err());
        assert!(encode_action(Primitive::Pick, 6, Point::default()).is_err());
        assert!(
            encode_action(
                Primitive::Pick,
                0,
                Point {
                    x: f32::INFINITY,
                    y: 0.0
                }
            )
            .is_err()
        );
    }
}
