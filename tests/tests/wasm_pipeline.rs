//! One episode run end to end by plugins alone — simulator, detector and
//! exploration policy — first as native reference implementations, then as
//! their Wasm components under the sandbox. The two must solve the task
//! along the same trajectory: the Wasm path changes nothing.

use explorllm_api::*;
use explorllm_reference_core::{ColourDetector, GridSim, ScriptedPolicy};
use explorllm_runtime::{PluginHost, SandboxLimits, plugins_build};

/// The object-centric view an exploration policy gets: detections in the
/// observation's object order, missed objects masked.
fn policy_state(obs: &SimObservation, found: &[Detection], task: TaskKind) -> PolicyState {
    let objects = obs
        .objects
        .iter()
        .map(|t| {
            let d = found.iter().find(|d| d.label == t.label);
            PolicyObject {
                label: t.label.clone(),
                kind: t.kind,
                name: t.name.clone(),
                color: t.color.clone(),
                centre: d.map_or(Point::default(), |d| d.centre),
                bbox: d.map_or(BBox::default(), |d| d.bbox),
                present: d.is_some(),
            }
        })
        .collect();
    PolicyState {
        task,
        instruction: obs.instruction.clone(),
        goal: obs.goal,
        objects,
        holding: obs.holding,
        last_action: None,
        step: obs.step,
    }
}

/// The [`CROP_SIZE`] crop centred on `c` (pixels outside the image are bare table).
fn crop(image: &RgbdImage, c: Point) -> RgbdImage {
    let side = CROP_SIZE as i64;
    let (x0, y0) = (c.x.floor() as i64 - side / 2, c.y.floor() as i64 - side / 2);
    let mut out = RgbdImage {
        width: side as u32,
        height: side as u32,
        rgb: vec![0; (side * side * 3) as usize],
        depth: vec![0.0; (side * side) as usize],
    };
    for r in 0..side {
        for col in 0..side {
            let (x, y) = (x0 + col, y0 + r);
            if x < 0 || y < 0 || x >= image.width as i64 || y >= image.height as i64 {
                continue;
            }
            let (k, o) = (
                (y * image.width as i64 + x) as usize,
                (r * side + col) as usize,
            );
            out.rgb[o * 3..o * 3 + 3].copy_from_slice(&image.rgb[k * 3..k * 3 + 3]);
            out.depth[o] = image.depth[k];
        }
    }
    out
}

/// Runs one short-horizon episode; returns the positions acted at and whether it succeeded.
fn run(
    sim: &mut dyn SimBackend,
    det: &mut dyn Detector,
    policy: &mut dyn ExplorationPolicy,
    seed: u64,
) -> (Vec<SimAction>, bool) {
    let task = TaskConfig {
        task: TaskKind::ShortHorizon,
        init: InitMode::NoOverlap,
        colors: Split::Seen,
        letters: Split::Seen,
        max_steps: 6,
    };
    let mut obs = sim.reset(seed, &task).unwrap();
    let labels: Vec<String> = obs.objects.iter().map(|o| o.label.clone()).collect();
    let mut actions = Vec::new();
    loop {
        let found = det.detect(&obs, &labels).unwrap();
        let state = policy_state(&obs, &found, task.task);
        let high = policy.high_level(&state).unwrap();
        let centre = state.objects[high.object as usize].centre;
        let map = policy
            .low_level(&state, high, &crop(&obs.image, centre))
            .unwrap();
        // Act at the best pixel of the affordance map: centre + residual.
        let best = (0..map.values.len())
            .max_by(|&a, &b| map.values[a].total_cmp(&map.values[b]))
            .unwrap();
        let residual = Point {
            x: (best as u32 % map.width) as f32 + 0.5 - map.width as f32 / 2.0,
            y: (best as u32 / map.width) as f32 + 0.5 - map.height as f32 / 2.0,
        };
        assert!(residual.x.abs() <= RESIDUAL_PX && residual.y.abs() <= RESIDUAL_PX);
        let action = SimAction {
            primitive: high.primitive,
            position: Point {
                x: centre.x.floor() + residual.x,
                y: centre.y.floor() + residual.y,
            },
        };
        actions.push(action);
        let r = sim.step(&action).unwrap();
        if r.terminated || r.truncated {
            return (actions, r.info.success);
        }
        obs = r.observation;
    }
}

#[test]
fn an_episode_run_by_wasm_plugins_alone_matches_the_native_one_and_succeeds() {
    plugins_build::ensure_built().expect("the plugins build");
    let host = PluginHost::new(SandboxLimits::default()).unwrap();
    let open = |name: &str| host.open(&plugins_build::artifact(name)).unwrap();
    let mut wasm_sim = open("sim-grid").into_sim().unwrap();
    let mut wasm_det = open("detector-colour").into_detector().unwrap();
    let mut wasm_policy = open("policy-scripted").into_policy().unwrap();
    for seed in [2, 3, 4] {
        let native = run(
            &mut GridSim::default(),
            &mut ColourDetector,
            &mut ScriptedPolicy,
            seed,
        );
        let wasm = run(&mut wasm_sim, &mut wasm_det, &mut wasm_policy, seed);
        assert_eq!(native, wasm, "seed {seed}: the trajectories differ");
        assert!(
            wasm.1,
            "seed {seed}: the scripted pipeline solves the task: {:?}",
            wasm.0
        );
    }
}
