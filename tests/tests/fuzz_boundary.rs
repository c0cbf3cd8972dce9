//! Fuzzing the host/guest boundary at every WIT entry point (proptest):
//! guests whose outputs are set by their settings (`plugins/fixtures/fuzz-*`)
//! return random observations (images of odd sizes, buffers that do not match
//! their declared size, NaN depth, non-finite boxes, out-of-range indices and
//! rewards), random detections and random high-level actions and affordance
//! maps (NaN, ±∞, negative, huge, wrong shapes). The host must refuse what is
//! invalid with a typed error and pass what is valid on — into the native
//! detectors (ground truth, pixels), the reference Wasm detector, the
//! observation builder, the affordance sampler and back into the simulator —
//! without a panic or a hang. The host also sends odd inputs the other way:
//! crops of odd sizes, and images whose buffers are shorter than their
//! declared size, into the reference Wasm plugins.
//!
//! Cases per property: `EXPLORLLM_FUZZ_CASES` (default 48, so CI stays
//! quick); the measured run in docs/hardening.md used 2000.

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use explorllm::affordance::RepairCounts;
use explorllm::env::Env;
use explorllm::explore::exploration_step;
use explorllm::{PluginSpec, Registry};
use explorllm_api::{
    Detector, ExplorationPolicy, HighLevelAction, InitMode, PluginError, PluginInfo, Primitive,
    RgbdImage, SimAction, SimBackend, SimObservation, Split, StepResult, TaskConfig, TaskKind,
};
use explorllm_runtime::conformance::{sample_image, sample_policy_state};
use explorllm_runtime::{PluginHost, SandboxLimits, plugins_build};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use rand::SeedableRng;

fn cases() -> u32 {
    std::env::var("EXPLORLLM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(48)
}

fn runner() -> TestRunner {
    TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        max_shrink_iters: 500,
        ..Config::default()
    })
}

fn host() -> PluginHost {
    plugins_build::ensure_built().expect("the plugins build");
    PluginHost::new(SandboxLimits {
        fuel_per_call: 100_000_000,
        deadline_ms: 2_000,
        max_memory_bytes: 64 << 20,
        ..SandboxLimits::default()
    })
    .expect("a host")
}

/// Floats a guest may return: the awkward ones often.
fn float() -> impl Strategy<Value = f32> {
    prop_oneof![
        3 => Just(f32::NAN),
        2 => Just(f32::INFINITY),
        2 => Just(f32::NEG_INFINITY),
        1 => Just(f32::MAX),
        1 => Just(f32::MIN),
        1 => Just(f32::MIN_POSITIVE),
        1 => Just(1e-45f32),
        1 => Just(-0.0f32),
        2 => Just(-1.0f32),
        2 => Just(0.0f32),
        2 => Just(1.0f32),
        1 => Just(1e30f32),
        6 => -300.0f32..300.0,
    ]
}

/// Sizes: empty, one, small, the crop and image sizes, huge.
fn size() -> impl Strategy<Value = u32> {
    prop_oneof![
        2 => Just(0u32),
        3 => Just(1u32),
        2 => Just(2u32),
        3 => Just(28u32),
        2 => Just(224u32),
        1 => Just(4096u32),
        1 => Just(65_535u32),
        1 => Just(u32::MAX),
        3 => 0u32..64,
    ]
}

/// Indices: valid ones often, out of range sometimes.
fn index() -> impl Strategy<Value = u32> {
    prop_oneof![6 => 0u32..8, 1 => Just(u32::MAX), 1 => 8u32..1000]
}

fn kv(k: &str, v: impl std::fmt::Display) -> String {
    format!("{k}={v}\n")
}

fn opt_lines(items: Vec<(&'static str, Option<String>)>) -> String {
    items
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| kv(k, v)))
        .collect()
}

fn sim_settings() -> impl Strategy<Value = String> {
    let f = || prop::option::weighted(0.08, float().prop_map(|x| x.to_string()));
    let len = || {
        prop::option::weighted(
            0.05,
            prop_oneof![Just(0usize), 1usize..300, Just(1usize << 24)].prop_map(|x| x.to_string()),
        )
    };
    let idx = || {
        prop::option::weighted(
            0.1,
            prop_oneof![
                Just("none".to_string()),
                index().prop_map(|i| i.to_string())
            ],
        )
    };
    (
        (
            prop_oneof![4 => Just(224u32), 3 => size()],
            prop_oneof![4 => Just(224u32), 3 => size()],
            len(),
            len(),
            len(),
            f(),
        ),
        (
            prop::option::weighted(0.5, 0u32..10),
            f(),
            f(),
            f(),
            f(),
            f(),
            f(),
        ),
        (f(), idx(), idx(), idx(), f()),
    )
        .prop_map(
            |(
                (w, h, rl, dl, ml, depth),
                (n, cx, cy, x0, y0, x1, y1),
                (z, hold, pick, place, rew),
            )| {
                // Keep most images small enough to allocate; u32::MAX sizes
                // stay in (the guest then runs out of memory, typed).
                let small = |s: u32| {
                    if s > 4096 && s != u32::MAX {
                        s % 300
                    } else {
                        s
                    }
                };
                let (w, h) = if w as u64 * h as u64 > 4096 * 4096 {
                    (small(w), small(h))
                } else {
                    (w, h)
                };
                opt_lines(vec![
                    ("width", Some(w.to_string())),
                    ("height", Some(h.to_string())),
                    ("rgb_len", rl),
                    ("depth_len", dl),
                    ("mask_len", ml),
                    ("depth", depth),
                    ("objects", n.map(|n| n.to_string())),
                    ("cx", cx),
                    ("cy", cy),
                    ("min_x", x0),
                    ("min_y", y0),
                    ("max_x", x1),
                    ("max_y", y1),
                    ("z", z),
                    ("holding", hold),
                    ("pick", pick),
                    ("place", place),
                    ("reward", rew),
                ])
            },
        )
}

fn detector_settings() -> impl Strategy<Value = String> {
    let f = || prop::option::weighted(0.6, float().prop_map(|x| x.to_string()));
    (
        prop_oneof![Just(0usize), Just(1), Just(3), Just(200)],
        prop_oneof![
            (0u32..8).prop_map(|i| i.to_string()),
            Just("a label nobody asked for".to_string()),
            Just(String::new())
        ],
        (f(), f(), f(), f(), f(), f(), f()),
    )
        .prop_map(|(count, label, (a, b, c, d, e, g, s))| {
            let mut t = kv("count", count) + &kv("label", label);
            t += &opt_lines(vec![
                ("min_x", a),
                ("min_y", b),
                ("max_x", c),
                ("max_y", d),
                ("cx", e),
                ("cy", g),
                ("score", s),
            ]);
            t
        })
}

fn policy_settings() -> impl Strategy<Value = String> {
    (
        index(),
        any::<bool>(),
        prop::option::weighted(0.3, size()),
        prop::option::weighted(0.3, size()),
        prop::option::weighted(
            0.2,
            prop_oneof![Just(0usize), 1usize..2000, Just(3_000_000usize)],
        ),
        float(),
        prop::option::weighted(0.3, (0usize..784, float())),
        prop::option::weighted(0.05, "[a-z ]{0,20}"),
    )
        .prop_map(|(object, place, w, h, len, fill, poke, fail)| {
            let mut t =
                kv("object", object) + &kv("primitive", if place { "place" } else { "pick" });
            t += &kv("fill", fill);
            t += &opt_lines(vec![
                ("width", w.map(|x| x.to_string())),
                ("height", h.map(|x| x.to_string())),
                ("len", len.map(|x| x.to_string())),
                ("poke", poke.map(|(i, v)| format!("{i}:{v}"))),
                ("fail", fail.filter(|f| !f.trim().is_empty())),
            ]);
            t
        })
}

/// A plugin shared between the test and an [`Env`] that owns its parts.
struct Shared<T>(Arc<Mutex<T>>);

impl<T: SimBackend> SimBackend for Shared<T> {
    fn info(&self) -> PluginInfo {
        self.0.lock().unwrap().info()
    }
    fn configure(&mut self, s: &str) -> Result<(), PluginError> {
        self.0.lock().unwrap().configure(s)
    }
    fn reset(&mut self, seed: u64, task: &TaskConfig) -> Result<SimObservation, PluginError> {
        self.0.lock().unwrap().reset(seed, task)
    }
    fn step(&mut self, a: &SimAction) -> Result<StepResult, PluginError> {
        self.0.lock().unwrap().step(a)
    }
}

impl<T: Detector + ?Sized> Detector for Shared<Box<T>> {
    fn info(&self) -> PluginInfo {
        self.0.lock().unwrap().info()
    }
    fn configure(&mut self, s: &str) -> Result<(), PluginError> {
        self.0.lock().unwrap().configure(s)
    }
    fn detect(
        &mut self,
        o: &SimObservation,
        labels: &[String],
    ) -> Result<Vec<explorllm_api::Detection>, PluginError> {
        self.0.lock().unwrap().detect(o, labels)
    }
}

fn task() -> TaskConfig {
    TaskConfig {
        task: TaskKind::ShortHorizon,
        init: InitMode::NoOverlap,
        colors: Split::Seen,
        letters: Split::Seen,
        max_steps: 10,
    }
}

fn word(e: &explorllm::Error) -> String {
    match e {
        explorllm::Error::Plugin { source, .. } => match source {
            PluginError::Sandbox { limit, .. } => format!("sandbox:{limit:?}"),
            other => format!("{other:?}")
                .split('(')
                .next()
                .unwrap_or("")
                .to_string(),
        },
        other => format!("{other:?}")
            .split(['(', ' ', '{'])
            .next()
            .unwrap_or("")
            .to_string(),
    }
}

fn plugin_word(e: &PluginError) -> String {
    match e {
        PluginError::Sandbox { limit, .. } => format!("sandbox:{limit:?}"),
        other => format!("{other:?}")
            .split('(')
            .next()
            .unwrap_or("")
            .to_string(),
    }
}

#[test]
fn random_guest_outputs_are_refused_typed_or_used_safely() {
    let host = host();
    let wasm = plugins_build::artifact;
    let sim = Arc::new(Mutex::new(
        host.open(&wasm("fixture-fuzz-sim"))
            .unwrap()
            .into_sim()
            .unwrap(),
    ));
    let fuzz_det: Box<dyn Detector> = Box::new(
        host.open(&wasm("fixture-fuzz-detector"))
            .unwrap()
            .into_detector()
            .unwrap(),
    );
    let colour_det: Box<dyn Detector> = Box::new(
        host.open(&wasm("detector-colour"))
            .unwrap()
            .into_detector()
            .unwrap(),
    );
    let policy = RefCell::new(
        host.open(&wasm("fixture-fuzz-policy"))
            .unwrap()
            .into_policy()
            .unwrap(),
    );
    let registry = Registry::with_builtins();
    let spec = |s: &str| PluginSpec::parse(s).unwrap();
    let detectors: Vec<Arc<Mutex<Box<dyn Detector>>>> = vec![
        Arc::new(Mutex::new(fuzz_det)),
        Arc::new(Mutex::new(colour_det)),
        Arc::new(Mutex::new(
            registry
                .detector(&spec("builtin:ground-truth"), "sigma_px = 7.0")
                .unwrap(),
        )),
        Arc::new(Mutex::new(
            registry.detector(&spec("builtin:pixel"), "").unwrap(),
        )),
    ];
    let counts: RefCell<BTreeMap<String, u64>> = RefCell::new(BTreeMap::new());
    let strategy = (
        sim_settings(),
        0..detectors.len(),
        detector_settings(),
        policy_settings(),
        any::<u64>(),
    );
    let slowest = Cell::new(Duration::ZERO);
    runner()
        .run(&strategy, |(ss, d, ds, ps, seed)| {
            let started = Instant::now();
            sim.lock()
                .unwrap()
                .configure(&ss)
                .expect("fixture settings parse");
            if d == 0 {
                detectors[0]
                    .lock()
                    .unwrap()
                    .configure(&ds)
                    .expect("fixture settings parse");
            }
            policy
                .borrow_mut()
                .configure(&ps)
                .expect("fixture settings parse");
            let perception = registry.perception(&spec("builtin:default"), "").unwrap();
            let mut env = Env::new(
                Box::new(Shared(sim.clone())),
                Box::new(Shared(detectors[d].clone())),
                None,
                perception,
                task(),
            );
            let outcome = match env.reset(seed) {
                Err(e) => format!("reset:{}", word(&e)),
                Ok(()) => {
                    let state = env.policy_state();
                    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                    let mut repairs = RepairCounts::default();
                    let action = match exploration_step(
                        &mut *policy.borrow_mut(),
                        env.perception(),
                        env.perceived(),
                        &state,
                        &mut rng,
                        &mut repairs,
                    ) {
                        Ok(step) => {
                            prop_assert!(
                                step.action.iter().all(|v| v.is_finite() && v.abs() <= 1.0),
                                "the encoded action leaves [-1, 1]: {:?}",
                                step.action
                            );
                            let (u, v) = step.point;
                            prop_assert!(u.is_finite() && v.is_finite(), "sampled {u}, {v}");
                            Some(step.action)
                        }
                        Err(e) => {
                            *counts
                                .borrow_mut()
                                .entry(format!("explore:{}", plugin_word(&e)))
                                .or_insert(0) += 1;
                            None
                        }
                    };
                    let action = action.unwrap_or_else(|| vec![0.0; explorllm_api::ACTION_DIM]);
                    match env.step(&action) {
                        Ok(s) => {
                            prop_assert!(s.result.reward.is_finite());
                            "reset+step:ok".to_string()
                        }
                        Err(e) => format!("step:{}", word(&e)),
                    }
                }
            };
            *counts.borrow_mut().entry(outcome).or_insert(0) += 1;
            let took = started.elapsed();
            slowest.set(slowest.get().max(took));
            prop_assert!(took < Duration::from_secs(30), "a case took {took:?}");
            Ok(())
        })
        .unwrap();
    let counts = counts.into_inner();
    let total: u64 = counts.values().sum();
    eprintln!(
        "fuzz guest outputs: {} cases ({total} outcomes), slowest {:?}, outcomes {counts:?}",
        cases(),
        slowest.get()
    );
}

#[test]
fn odd_host_inputs_to_the_reference_plugins_fail_typed() {
    let host = host();
    let wasm = plugins_build::artifact;
    let det = RefCell::new(
        host.open(&wasm("detector-colour"))
            .unwrap()
            .into_detector()
            .unwrap(),
    );
    let pol = RefCell::new(
        host.open(&wasm("policy-scripted"))
            .unwrap()
            .into_policy()
            .unwrap(),
    );
    let counts: RefCell<BTreeMap<String, u64>> = RefCell::new(BTreeMap::new());
    let strategy = (
        size(),
        size(),
        prop_oneof![Just(None), (0usize..4000).prop_map(Some)],
        prop_oneof![Just(None), (0usize..2000).prop_map(Some)],
        float(),
        index(),
        any::<bool>(),
    );
    runner()
        .run(
            &strategy,
            |(w, h, rgb_len, depth_len, depth, object, place)| {
                // Declared sizes may be huge; the buffers are at most what a
                // 64 x 64 image needs (or the stated short length).
                let n = (w as usize).saturating_mul(h as usize).min(64 * 64);
                let image = RgbdImage {
                    width: w,
                    height: h,
                    rgb: vec![180; rgb_len.unwrap_or(n * 3)],
                    depth: vec![depth; depth_len.unwrap_or(n)],
                };
                let obs = SimObservation {
                    image: image.clone(),
                    ..SimObservation::default()
                };
                let labels = vec!["yellow letter O".to_string(), "blue bowl".to_string()];
                let r = det.borrow_mut().detect(&obs, &labels);
                *counts
                    .borrow_mut()
                    .entry(format!(
                        "detect:{}",
                        r.as_ref()
                            .map(|_| "ok".to_string())
                            .unwrap_or_else(plugin_word)
                    ))
                    .or_insert(0) += 1;
                let state = sample_policy_state();
                let action = HighLevelAction {
                    primitive: if place {
                        Primitive::Place
                    } else {
                        Primitive::Pick
                    },
                    object,
                };
                let r = pol.borrow_mut().low_level(&state, action, &image);
                if let Ok(m) = &r {
                    prop_assert_eq!((m.width, m.height), (w, h), "validated to the crop's size");
                }
                *counts
                    .borrow_mut()
                    .entry(format!(
                        "low-level:{}",
                        r.as_ref()
                            .map(|_| "ok".to_string())
                            .unwrap_or_else(plugin_word)
                    ))
                    .or_insert(0) += 1;
                Ok(())
            },
        )
        .unwrap();
    // After all that, the same instances still answer a sane call.
    let state = sample_policy_state();
    let mut pol = pol.into_inner();
    let a = pol.high_level(&state).unwrap();
    assert_eq!(
        pol.low_level(&state, a, &sample_image(28))
            .unwrap()
            .values
            .len(),
        784
    );
    eprintln!(
        "fuzz host inputs: {} cases, outcomes {:?}",
        cases(),
        counts.borrow()
    );
}

/// Regression (found by `random_guest_outputs_are_refused_typed_or_used_safely`):
/// a simulator declaring a u32::MAX x u32::MAX image with empty buffers made
/// the host's size check overflow and panic; it must be refused as invalid.
#[test]
fn a_huge_declared_image_is_refused_not_a_host_panic() {
    let host = host();
    let mut sim = host
        .open(&plugins_build::artifact("fixture-fuzz-sim"))
        .unwrap()
        .into_sim()
        .unwrap();
    sim.configure("width=4294967295\nheight=4294967295\nrgb_len=0\ndepth_len=0\nmask_len=0\n")
        .unwrap();
    let e = sim.reset(1, &task()).unwrap_err();
    assert_eq!(e.limit(), Some(explorllm_api::Limit::InvalidValue), "{e}");
}

/// Regression (found by `random_guest_outputs_are_refused_typed_or_used_safely`):
/// a detector reporting a finite centre far outside the frame (`cy = 1e30`)
/// made the host's crop arithmetic overflow and panic. The object's crop is
/// all padding instead, at crop scale 1 and 2, and the episode goes on.
#[test]
fn a_centre_far_outside_the_frame_is_cropped_not_a_host_panic() {
    let host = host();
    let wasm = plugins_build::artifact;
    let mut sim = host
        .open(&wasm("fixture-fuzz-sim"))
        .unwrap()
        .into_sim()
        .unwrap();
    sim.configure("width=224\nheight=224\n").unwrap();
    let sim = Arc::new(Mutex::new(sim));
    let mut det = host
        .open(&wasm("fixture-fuzz-detector"))
        .unwrap()
        .into_detector()
        .unwrap();
    det.configure("count=1\nlabel=0\ncy=1000000000000000000000000000000\n")
        .unwrap();
    let det: Arc<Mutex<Box<dyn Detector>>> = Arc::new(Mutex::new(Box::new(det)));
    let registry = Registry::with_builtins();
    for settings in ["", "crop_scale = 2"] {
        let perception = registry
            .perception(&PluginSpec::parse("builtin:default").unwrap(), settings)
            .unwrap();
        let mut env = Env::new(
            Box::new(Shared(sim.clone())),
            Box::new(Shared(det.clone())),
            None,
            perception,
            task(),
        );
        env.reset(0)
            .expect("a far centre is an object outside the frame");
        let p = env.perceived();
        let far = p
            .objects
            .iter()
            .position(|o| o.present && o.centre.y > 1e29)
            .expect("the detection is kept");
        assert!(p.crops[far].rgb.iter().all(|&v| v == 0), "{settings}");
        env.step(&[0.0; explorllm_api::ACTION_DIM])
            .expect("the episode goes on");
    }
}
