//! Conformance: each kind's native reference implementation and its Wasm
//! build run through the same checks and must give the same results.

use explorllm_api::*;
use explorllm_reference_core::{ColourDetector, GridSim, RandomAlgorithm, ScriptedPolicy};
use explorllm_runtime::conformance::{self as conf, CallReport};
use explorllm_runtime::{PluginHost, SandboxLimits, WasmPlugin, plugins_build};

fn open(name: &str) -> WasmPlugin {
    plugins_build::ensure_built().expect("the plugins build");
    let host = PluginHost::new(SandboxLimits::default()).unwrap();
    host.open(&plugins_build::artifact(name))
        .expect("reference plugin loads")
}

fn same_reports(native: Vec<CallReport>, wasm: Vec<CallReport>) {
    assert_eq!(native, wasm, "native and Wasm implementations disagree");
}

/// A short episode driven by the scripted policy on ground truth.
fn episode(sim: &mut dyn SimBackend, seed: u64) -> Vec<StepResult> {
    let mut obs = sim.reset(seed, &conf::sample_task()).unwrap();
    let mut out = Vec::new();
    for _ in 0..4 {
        let (primitive, target) = match obs.holding {
            None => (Primitive::Pick, obs.goal.pick.unwrap()),
            Some(_) => (Primitive::Place, obs.goal.place.unwrap()),
        };
        let r = sim
            .step(&SimAction {
                primitive,
                position: obs.objects[target as usize].centre,
            })
            .unwrap();
        obs = r.observation.clone();
        let done = r.terminated || r.truncated;
        out.push(r);
        if done {
            break;
        }
    }
    out
}

#[test]
fn sim_backend_native_and_wasm_agree() {
    let mut wasm = open("sim-grid").into_sim().unwrap();
    let mut native = GridSim::default();
    same_reports(
        conf::check_sim(&mut native).unwrap(),
        conf::check_sim(&mut wasm).unwrap(),
    );
    for seed in [0, 1, 42] {
        let (a, b) = (episode(&mut native, seed), episode(&mut wasm, seed));
        assert_eq!(a, b, "seed {seed}: episodes differ");
        assert!(
            a.last().unwrap().info.success,
            "the scripted episode succeeds"
        );
    }
}

#[test]
fn detector_native_and_wasm_agree_and_find_the_objects() {
    let mut wasm = open("detector-colour").into_detector().unwrap();
    let mut native = ColourDetector;
    same_reports(
        conf::check_detector_sample(&mut native).unwrap(),
        conf::check_detector_sample(&mut wasm).unwrap(),
    );
    let obs = GridSim::default().reset(5, &conf::sample_task()).unwrap();
    let labels: Vec<String> = obs.objects.iter().map(|o| o.label.clone()).collect();
    let a = conf::check_detector(&mut native, &obs, &labels).unwrap();
    let b = conf::check_detector(&mut wasm, &obs, &labels).unwrap();
    same_reports(a, b);
    let found = wasm.detect(&obs, &labels).unwrap();
    assert_eq!(found.len(), labels.len());
    for (d, t) in found.iter().zip(&obs.objects) {
        assert_eq!(d.label, t.label);
        assert!(
            (d.centre.x - t.centre.x).abs() < 1.0 && (d.centre.y - t.centre.y).abs() < 1.0,
            "{d:?} vs {t:?}"
        );
    }
}

#[test]
fn exploration_policy_native_and_wasm_agree() {
    let mut wasm = open("policy-scripted").into_policy().unwrap();
    let mut native = ScriptedPolicy;
    same_reports(
        conf::check_policy_sample(&mut native).unwrap(),
        conf::check_policy_sample(&mut wasm).unwrap(),
    );
    let mut state = conf::sample_policy_state();
    for holding in [None, Some(0)] {
        state.holding = holding;
        let a = native.high_level(&state).unwrap();
        assert_eq!(a, wasm.high_level(&state).unwrap());
        for size in [28, 9] {
            let crop = conf::sample_image(size);
            let m = native.low_level(&state, a, &crop).unwrap();
            assert_eq!(
                m,
                wasm.low_level(&state, a, &crop).unwrap(),
                "crop {size}: maps differ"
            );
        }
    }
    state.holding = Some(0);
    assert_eq!(
        wasm.high_level(&state).unwrap(),
        HighLevelAction {
            primitive: Primitive::Place,
            object: 4
        }
    );
}

#[test]
fn rl_algorithm_native_and_wasm_agree() {
    let mut wasm = open("algorithm-random").into_algorithm().unwrap();
    let mut native = RandomAlgorithm::default();
    same_reports(
        conf::check_algorithm(&mut native).unwrap(),
        conf::check_algorithm(&mut wasm).unwrap(),
    );
    native.configure("seed = 9").unwrap();
    wasm.configure("seed = 9").unwrap();
    let obs = conf::sample_agent_observation();
    for _ in 0..5 {
        assert_eq!(
            native.act(&obs, false).unwrap(),
            wasm.act(&obs, false).unwrap()
        );
    }
    assert!(matches!(
        wasm.configure("learning_rate = 1"),
        Err(PluginError::Guest(_))
    ));
}
