//! Behaviour of the tabletop: suction on the O, placing into bowls, the two
//! initialisations, determinism, refusal of bad actions, the batch.

use explorllm_api::{
    InitMode, ObjectKind, Point, Primitive, SimAction, SimBackend, SimObservation, Split,
    StepError, TaskConfig, TaskKind,
};
use explorllm_sim::{RapierTabletop, SimSettings, TabletopBatch};

fn task(kind: TaskKind, init: InitMode) -> TaskConfig {
    TaskConfig {
        task: kind,
        init,
        colors: Split::Seen,
        letters: Split::Seen,
        max_steps: 10,
    }
}

fn sh() -> TaskConfig {
    task(TaskKind::ShortHorizon, InitMode::NoOverlap)
}

fn px_of(sim: &RapierTabletop, x: f32, y: f32) -> Point {
    let (u, v) = sim.camera().to_pixel(x, y);
    Point { x: u, y: v }
}

/// A pixel on letter `i` where the whole suction footprint rests on it.
fn pickable_point(sim: &RapierTabletop, obs: &SimObservation, i: usize) -> Point {
    let cam = sim.camera();
    let w = cam.width as usize;
    let mut best = (0.0f32, Point::default());
    for (k, &m) in obs.mask.iter().enumerate() {
        if m as usize != i + 1 {
            continue;
        }
        let (c, r) = ((k % w) as f32 + 0.5, (k / w) as f32 + 0.5);
        let (x, y) = cam.to_world(c, r);
        let f = sim.probe(x, y).unwrap().fraction;
        if f > best.0 {
            best = (f, Point { x: c, y: r });
        }
    }
    assert!(
        best.0 > 0.9,
        "letter {i} has no pickable point (best fraction {})",
        best.0
    );
    best.1
}

fn pick(p: Point) -> SimAction {
    SimAction {
        primitive: Primitive::Pick,
        position: p,
    }
}

fn place(p: Point) -> SimAction {
    SimAction {
        primitive: Primitive::Place,
        position: p,
    }
}

#[test]
fn the_o_fails_at_its_centre_and_succeeds_at_its_rim() {
    let mut sim = RapierTabletop::new().unwrap();
    let obs = sim.reset(3, &sh()).unwrap();
    let o = obs
        .objects
        .iter()
        .position(|o| o.name == "O")
        .expect("the seen letters include O");
    let [x, y, _] = obs.objects[o].position;
    let r = sim.step(&pick(px_of(&sim, x, y))).unwrap();
    assert!(!r.info.attached, "suction at the O's hole must not attach");
    assert_eq!(r.observation.holding, None);
    // Mid-ring: the O's ring spans radii 1.27 to 3.0 cm.
    let [x, y, _] = r.observation.objects[o].position;
    let r = sim.step(&pick(px_of(&sim, x + 0.0213, y))).unwrap();
    assert!(r.info.attached, "suction on the O's rim must attach");
    assert_eq!(r.observation.holding, Some(o as u32));
    assert!(r.observation.objects[o].in_hand);
    assert!(
        r.observation.objects[o].position[2] > 0.05,
        "the O is lifted"
    );
}

#[test]
fn failed_pick_penalty_sets_the_reward_of_a_miss_alone() {
    let miss = |settings: &str| {
        let mut sim = RapierTabletop::new().unwrap();
        sim.configure(settings).unwrap();
        let obs = sim.reset(3, &sh()).unwrap();
        let o = obs.objects.iter().position(|o| o.name == "O").unwrap();
        let [x, y, _] = obs.objects[o].position;
        let r = sim.step(&pick(px_of(&sim, x, y))).unwrap();
        assert!(!r.info.attached);
        let r2 = sim.step(&pick(px_of(&sim, x + 0.0213, y))).unwrap();
        assert!(r2.info.attached);
        (r.info.shaped_reward, r2.info.shaped_reward)
    };
    let (default_miss, default_hold) = miss("");
    let (miss_05, hold_05) = miss("failed_pick_penalty = -0.5");
    assert!(
        (miss_05 - default_miss + 0.4).abs() < 1e-6,
        "{miss_05} vs {default_miss}"
    );
    assert_eq!(hold_05, default_hold, "a pick that holds is not affected");
    let mut sim = RapierTabletop::new().unwrap();
    let e = sim.configure("failed_pick_penalty = 0.2").unwrap_err();
    assert!(e.to_string().contains("failed_pick_penalty"), "{e}");
}

#[test]
fn a_letter_placed_over_its_bowl_lands_inside_and_succeeds() {
    for seed in [1u64, 7, 11] {
        let mut sim = RapierTabletop::new().unwrap();
        let obs = sim.reset(seed, &sh()).unwrap();
        let (l, b) = (
            obs.goal.pick.unwrap() as usize,
            obs.goal.place.unwrap() as usize,
        );
        let at = pickable_point(&sim, &obs, l);
        let r = sim.step(&pick(at)).unwrap();
        assert!(r.info.attached);
        assert_eq!(r.info.error, StepError::None);
        // Aim so that the letter's centre (not the suction point) comes over the bowl's centre.
        let (c, bowl) = (obs.objects[l].centre, r.observation.objects[b].centre);
        let aim = Point {
            x: bowl.x + at.x - c.x,
            y: bowl.y + at.y - c.y,
        };
        let r = sim.step(&place(aim)).unwrap();
        assert!(
            r.info.success,
            "seed {seed}: letter not in the bowl: {:?}",
            r.observation.objects[l]
        );
        assert!(r.terminated && !r.truncated);
        assert_eq!(r.info.sparse_reward, 1.0);
        assert!(r.info.shaped_reward > 0.9);
        assert_eq!(r.info.error, StepError::None);
        // Inside: below the rim (3.5 cm), not floating on it.
        let lz = r.observation.objects[l].position[2];
        assert!(lz < 0.03, "seed {seed}: letter centre at {lz} m");
        // The episode is over.
        assert!(sim.step(&pick(aim)).is_err());
    }
}

#[test]
fn a_letter_dropped_on_the_table_does_not_succeed() {
    let mut sim = RapierTabletop::new().unwrap();
    let obs = sim.reset(5, &sh()).unwrap();
    let (l, b) = (
        obs.goal.pick.unwrap() as usize,
        obs.goal.place.unwrap() as usize,
    );
    let cam = sim.camera();
    // A free spot on the table: 9 cm from every object's centre.
    let spot = (0..cam.height)
        .step_by(4)
        .flat_map(|r| {
            (0..cam.width)
                .step_by(4)
                .map(move |c| (c as f32 + 0.5, r as f32 + 0.5))
        })
        .find(|&(c, r)| {
            let (x, y) = cam.to_world(c, r);
            let inside =
                c > 15.0 && r > 15.0 && c < cam.width as f32 - 15.0 && r < cam.height as f32 - 15.0;
            inside
                && obs.objects.iter().all(|o| {
                    ((o.position[0] - x).powi(2) + (o.position[1] - y).powi(2)).sqrt() > 0.09
                })
        })
        .expect("a free spot");
    let r = sim.step(&pick(pickable_point(&sim, &obs, l))).unwrap();
    assert!(r.info.attached);
    let r = sim
        .step(&place(Point {
            x: spot.0,
            y: spot.1,
        }))
        .unwrap();
    assert!(!r.info.success && !r.terminated);
    assert_eq!(r.info.sparse_reward, 0.0);
    assert!(r.info.shaped_reward < 0.0);
    assert_ne!(r.info.error, StepError::None);
    let nearest_bowl = (3..6)
        .min_by(|a, c| {
            let d = |i: usize| {
                let p = r.observation.objects[i].centre;
                (p.x - spot.0).powi(2) + (p.y - spot.1).powi(2)
            };
            d(*a).total_cmp(&d(*c))
        })
        .unwrap();
    let want = if nearest_bowl == b {
        StepError::LowLevel
    } else {
        StepError::HighLevel
    };
    assert_eq!(r.info.error, want);
    // It rests flat on the table: its centre at half its 2 cm thickness.
    let lz = r.observation.objects[l].position[2];
    assert!((lz - 0.01).abs() < 0.003, "letter centre at {lz} m");
    assert_eq!(r.observation.holding, None);
}

#[test]
fn no_never_overlaps_and_ao_does() {
    let dist = |a: [f32; 3], b: [f32; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let mut ao_overlaps = 0;
    for seed in 0..12u64 {
        for kind in [TaskKind::ShortHorizon, TaskKind::LongHorizon] {
            let mut sim = RapierTabletop::new().unwrap();
            let obs = sim.reset(seed, &task(kind, InitMode::NoOverlap)).unwrap();
            for l in obs.objects.iter().filter(|o| o.kind == ObjectKind::Letter) {
                for b in obs.objects.iter().filter(|o| o.kind == ObjectKind::Bowl) {
                    // Letter radius ≤ 3.4 cm, bowl radius ≤ 6 cm.
                    assert!(
                        dist(l.position, b.position) > 0.08,
                        "NO seed {seed}: {} touches {}",
                        l.label,
                        b.label
                    );
                }
                assert!(l.position[2] < 0.015, "NO letters rest on the table");
            }
            let obs = sim
                .reset(seed, &task(kind, InitMode::AllowOverlap))
                .unwrap();
            for l in obs.objects.iter().filter(|o| o.kind == ObjectKind::Letter) {
                if obs
                    .objects
                    .iter()
                    .any(|b| b.kind == ObjectKind::Bowl && dist(l.position, b.position) < 0.06)
                {
                    ao_overlaps += 1;
                }
            }
        }
    }
    assert!(
        ao_overlaps >= 6,
        "AO put only {ao_overlaps} letters on bowls in 24 episodes"
    );
}

/// Runs an episode of picks and places chosen from the observations.
fn episode(sim: &mut RapierTabletop, seed: u64) -> Vec<(SimObservation, u32, u32)> {
    let t = task(TaskKind::LongHorizon, InitMode::AllowOverlap);
    let mut obs = sim.reset(seed, &t).unwrap();
    let mut out = vec![(obs.clone(), 0, 0)];
    for k in 0..8usize {
        let a = if k % 2 == 0 {
            pick(obs.objects[k / 2 % 3].centre)
        } else {
            let c = obs.objects[3 + k % 3].centre;
            place(Point {
                x: c.x + 3.0,
                y: c.y - 2.0,
            })
        };
        let r = match sim.step(&a) {
            Ok(r) => r,
            Err(_) => break,
        };
        out.push((
            r.observation.clone(),
            r.reward.to_bits(),
            r.info.sparse_reward.to_bits(),
        ));
        obs = r.observation;
        if r.terminated || r.truncated {
            break;
        }
    }
    out
}

#[test]
fn identical_seeds_give_identical_episodes() {
    let mut a = RapierTabletop::new().unwrap();
    let mut b = RapierTabletop::new().unwrap();
    let ea = episode(&mut a, 42);
    let eb = episode(&mut b, 42);
    assert_eq!(ea.len(), eb.len());
    for ((oa, ra, sa), (ob, rb, sb)) in ea.iter().zip(&eb) {
        assert_eq!(oa.image.rgb, ob.image.rgb);
        let bits = |o: &SimObservation| {
            o.image
                .depth
                .iter()
                .map(|d| d.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(oa), bits(ob));
        assert_eq!(oa.mask, ob.mask);
        assert_eq!((ra, sa), (rb, sb));
        for (x, y) in oa.objects.iter().zip(&ob.objects) {
            assert_eq!(x.position.map(f32::to_bits), y.position.map(f32::to_bits));
        }
    }
    // A different seed is a different scene.
    let ec = episode(&mut a, 43);
    assert_ne!(ec[0].0.image.rgb, ea[0].0.image.rgb);
}

#[test]
fn bad_actions_and_settings_give_errors() {
    let mut sim = RapierTabletop::new().unwrap();
    assert!(
        sim.step(&pick(Point { x: 1.0, y: 1.0 })).is_err(),
        "step before reset"
    );
    let mut t = sh();
    t.max_steps = 0;
    assert!(sim.reset(0, &t).is_err());
    sim.reset(0, &sh()).unwrap();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let e = sim.step(&pick(Point { x: bad, y: 10.0 })).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        assert!(sim.step(&place(Point { x: 10.0, y: bad })).is_err());
    }
    // Out of the workspace: clipped and flagged, no panic.
    let r = sim.step(&pick(Point { x: -50.0, y: 1e6 })).unwrap();
    assert!(r.info.clipped);
    // Wrong primitive: placing with an empty cup.
    let r = sim.step(&place(Point { x: 100.0, y: 100.0 })).unwrap();
    assert_eq!(r.info.error, StepError::HighLevel);
    assert!((r.info.shaped_reward + 0.2).abs() < 1e-6);
    assert!(sim.configure("presett = \"ravens\"").is_err());
    assert!(sim.configure("physics_hz = 30").is_err());
    sim.configure("preset = \"ravens\"").unwrap();
    let obs = sim.reset(0, &sh()).unwrap();
    assert_eq!((obs.image.width, obs.image.height), (160, 320));
}

#[test]
fn truncation_at_the_step_limit() {
    let mut sim = RapierTabletop::new().unwrap();
    let mut t = sh();
    t.max_steps = 2;
    sim.reset(0, &t).unwrap();
    let a = place(Point { x: 5.0, y: 5.0 });
    assert!(!sim.step(&a).unwrap().truncated);
    let r = sim.step(&a).unwrap();
    assert!(r.truncated && !r.terminated);
    assert!(sim.step(&a).is_err());
}

#[test]
fn a_batch_matches_single_environments() {
    let settings = SimSettings::default();
    let mut batch = TabletopBatch::new(2, 2, &settings).unwrap();
    let t = sh();
    let obs = batch.reset_all(&[8, 9], &t);
    let obs: Vec<_> = obs.into_iter().map(|o| o.unwrap()).collect();
    let actions: Vec<_> = obs
        .iter()
        .map(|o| pick(o.objects[o.goal.pick.unwrap() as usize].centre))
        .collect();
    let stepped: Vec<_> = batch
        .step_all(&actions)
        .into_iter()
        .map(|r| r.unwrap())
        .collect();
    for (k, seed) in [8u64, 9].into_iter().enumerate() {
        let mut single = RapierTabletop::new().unwrap();
        assert_eq!(single.reset(seed, &t).unwrap(), obs[k]);
        assert_eq!(single.step(&actions[k]).unwrap(), stepped[k]);
    }
}

#[test]
fn the_long_task_succeeds_when_every_letter_is_in_its_bowl() {
    let mut sim = RapierTabletop::new().unwrap();
    let mut obs = sim
        .reset(2, &task(TaskKind::LongHorizon, InitMode::NoOverlap))
        .unwrap();
    assert_eq!(
        obs.instruction,
        "Put all letters in the bowl of the corresponding color"
    );
    assert_eq!(obs.goal.pick, None);
    for l in 0..3 {
        let at = pickable_point(&sim, &obs, l);
        let r = sim.step(&pick(at)).unwrap();
        assert!(r.info.attached);
        assert_eq!(r.info.error, StepError::None);
        // −0.1 for each letter not yet home (the held one included).
        assert!(
            (r.reward - -0.1 * (3 - l) as f32).abs() < 1e-6,
            "reward {}",
            r.reward
        );
        let b = (3..6)
            .find(|b| r.observation.objects[*b].color == obs.objects[l].color)
            .unwrap();
        let (c, bowl) = (obs.objects[l].centre, r.observation.objects[b].centre);
        let r = sim
            .step(&place(Point {
                x: bowl.x + at.x - c.x,
                y: bowl.y + at.y - c.y,
            }))
            .unwrap();
        assert_eq!(r.info.error, StepError::None, "letter {l}");
        assert_eq!(r.info.success, l == 2);
        assert_eq!(r.terminated, l == 2);
        obs = r.observation;
    }
}

#[test]
fn unseen_splits_use_the_held_out_letters_and_colours() {
    let mut sim = RapierTabletop::new().unwrap();
    let mut t = sh();
    t.colors = Split::Unseen;
    t.letters = Split::Unseen;
    for seed in 0..4 {
        let obs = sim.reset(seed, &t).unwrap();
        for (i, o) in obs.objects.iter().enumerate() {
            assert!(
                ["cyan", "orange", "pink"].contains(&o.color.as_str()),
                "{}",
                o.label
            );
            if o.kind == ObjectKind::Letter {
                assert!(!["O", "R", "V"].contains(&o.name.as_str()), "{}", o.label);
                assert_eq!(o.label, format!("{} letter {}", o.color, o.name));
                // Every unseen letter can be picked somewhere.
                pickable_point(&sim, &obs, i);
            } else {
                assert_eq!(o.label, format!("{} bowl", o.color));
            }
        }
        let l = &obs.objects[obs.goal.pick.unwrap() as usize];
        let b = &obs.objects[obs.goal.place.unwrap() as usize];
        assert_eq!(
            obs.instruction,
            format!(
                "Pick the letter {} and place it in the {} bowl",
                l.name, b.color
            )
        );
    }
}

#[test]
fn camera_noise_changes_pixels_but_not_the_scene() {
    let mut clean = RapierTabletop::new().unwrap();
    let mut noisy = RapierTabletop::new().unwrap();
    noisy
        .configure("depth_noise_m = 0.002\ncolour_jitter = 0.1\ncolour_noise = 3.0")
        .unwrap();
    let a = clean.reset(4, &sh()).unwrap();
    let b = noisy.reset(4, &sh()).unwrap();
    assert_eq!(a.mask, b.mask);
    assert_eq!(a.objects, b.objects);
    assert_ne!(a.image.rgb, b.image.rgb);
    let err: f32 = a
        .image
        .depth
        .iter()
        .zip(&b.image.depth)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f32>()
        / a.image.depth.len() as f32;
    assert!(
        (err.sqrt() - 0.002).abs() < 0.0003,
        "depth noise rms {}",
        err.sqrt()
    );
    // Noise is seeded too: the same seed gives the same noisy frame.
    let c = noisy.reset(4, &sh()).unwrap();
    assert_eq!(b.image, c.image);
}

#[test]
fn picking_the_wrong_letter_is_a_high_level_error() {
    let mut sim = RapierTabletop::new().unwrap();
    let obs = sim.reset(6, &sh()).unwrap();
    let goal = obs.goal.pick.unwrap() as usize;
    let other = (goal + 1) % 3;
    let r = sim.step(&pick(pickable_point(&sim, &obs, other))).unwrap();
    assert!(
        r.info.attached,
        "the other letter is picked up all the same"
    );
    assert_eq!(r.observation.holding, Some(other as u32));
    assert_eq!(r.info.error, StepError::HighLevel);
    assert!(r.info.shaped_reward <= 0.0);
    // And picking again while holding is the wrong primitive.
    let r = sim.step(&pick(obs.objects[goal].centre)).unwrap();
    assert_eq!(r.info.error, StepError::HighLevel);
    assert!((r.info.shaped_reward + 0.2).abs() < 1e-6);
    assert_eq!(r.observation.holding, Some(other as u32));
}
