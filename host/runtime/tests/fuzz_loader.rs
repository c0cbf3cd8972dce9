//! Fuzzing the loader and checker (proptest on stable Rust): whatever bytes
//! a plugin file holds — random bytes, random bytes behind a Wasm header,
//! wasm-smith's valid core modules, and real components with random
//! mutations (bit flips, truncation, spliced and deleted ranges) — loading
//! and checking must end in a typed [`PluginError`], or in a plugin that
//! then answers its calls (or fails them typed): never a panic, never a hang.
//!
//! Cases per property: `EXPLORLLM_FUZZ_CASES` (default 48, so CI stays
//! quick); the measured run in docs/hardening.md used 2000. Every run prints
//! its executions and outcome counts.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use explorllm_api::{ExplorationPolicy, PluginError};
use explorllm_runtime::conformance::{sample_image, sample_policy_state};
use explorllm_runtime::{PluginHost, SandboxLimits, WasmPlugin, plugins_build};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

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
        // Loading a mutated component compiles it: keep shrinking bounded.
        max_shrink_iters: 200,
        ..Config::default()
    })
}

fn quick_host() -> PluginHost {
    PluginHost::new(SandboxLimits {
        fuel_per_call: 50_000_000,
        deadline_ms: 2_000,
        max_memory_bytes: 32 << 20,
        ..SandboxLimits::default()
    })
    .expect("a host")
}

/// One word per outcome, for the counts printed at the end.
fn word(e: &PluginError) -> String {
    match e {
        PluginError::Sandbox { limit, .. } => format!("sandbox:{limit:?}"),
        PluginError::Host(_) => "host".into(),
        PluginError::Guest(_) => "guest".into(),
        PluginError::InvalidInput(_) => "invalid-input".into(),
        other => format!("{other:?}").chars().take(20).collect(),
    }
}

/// Loads `bytes`; if a plugin comes out, calls what its kind offers.
/// Returns the outcome's word; panics only if the host does.
fn load_and_poke(host: &PluginHost, bytes: &[u8]) -> String {
    let started = Instant::now();
    let word = match host.load_bytes(bytes).and_then(|l| l.into_plugin()) {
        Err(e) => {
            assert!(!e.to_string().is_empty(), "an error says what happened");
            word(&e)
        }
        Ok(WasmPlugin::Policy(mut p)) => {
            let s = sample_policy_state();
            match p.high_level(&s) {
                Ok(a) => match p.low_level(&s, a, &sample_image(28)) {
                    Ok(_) => "loaded:ran".into(),
                    Err(e) => format!("loaded:{}", word(&e)),
                },
                Err(e) => format!("loaded:{}", word(&e)),
            }
        }
        Ok(other) => format!("loaded:{}", other.kind()),
    };
    // A whole load-and-run is bounded by compilation plus a few deadlines.
    assert!(
        started.elapsed() < Duration::from_secs(60),
        "took {:?}",
        started.elapsed()
    );
    word
}

fn report(name: &str, counts: &BTreeMap<String, u64>) {
    let total: u64 = counts.values().sum();
    eprintln!("fuzz {name}: {total} executions, outcomes {counts:?}");
}

#[test]
fn random_bytes_are_refused_with_a_typed_error() {
    let host = quick_host();
    let counts = RefCell::new(BTreeMap::new());
    let headers: [&[u8]; 3] = [
        b"",
        b"\0asm\x01\x00\x00\x00", // a core module header
        b"\0asm\x0d\x00\x01\x00", // a component header
    ];
    let strategy = (
        0..headers.len(),
        prop::collection::vec(any::<u8>(), 0..2048),
    );
    runner()
        .run(&strategy, |(h, tail)| {
            let mut bytes = headers[h].to_vec();
            bytes.extend_from_slice(&tail);
            let w = load_and_poke(&host, &bytes);
            prop_assert!(
                !w.starts_with("loaded"),
                "random bytes loaded as a plugin: {w}"
            );
            *counts.borrow_mut().entry(w).or_insert(0) += 1;
            Ok(())
        })
        .unwrap();
    report("random bytes", &counts.borrow());
}

#[test]
fn wasm_smith_modules_are_refused_as_not_components() {
    let host = quick_host();
    let counts = RefCell::new(BTreeMap::new());
    let strategy = prop::collection::vec(any::<u8>(), 64..4096);
    runner()
        .run(&strategy, |seed| {
            let mut u = arbitrary::Unstructured::new(&seed);
            let Ok(module) = wasm_smith::Module::new(wasm_smith::Config::default(), &mut u) else {
                *counts
                    .borrow_mut()
                    .entry("smith-gave-up".to_string())
                    .or_insert(0) += 1;
                return Ok(());
            };
            let bytes = module.to_bytes();
            let w = load_and_poke(&host, &bytes);
            prop_assert!(!w.starts_with("loaded"), "a core module loaded: {w}");
            *counts.borrow_mut().entry(w).or_insert(0) += 1;
            Ok(())
        })
        .unwrap();
    report("wasm-smith modules", &counts.borrow());
}

/// One edit of a component's bytes.
#[derive(Debug, Clone)]
enum Mutation {
    Flip { at: usize, bit: u8 },
    Set { at: usize, value: u8 },
    Truncate { at: usize },
    Delete { at: usize, len: usize },
    Insert { at: usize, bytes: Vec<u8> },
    Duplicate { at: usize, len: usize, to: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    // Positions are fractions of the length (in millionths), so one
    // strategy fits every component.
    let pos = 0usize..1_000_000;
    prop_oneof![
        4 => (pos.clone(), 0u8..8).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        2 => (pos.clone(), any::<u8>()).prop_map(|(at, value)| Mutation::Set { at, value }),
        1 => pos.clone().prop_map(|at| Mutation::Truncate { at }),
        1 => (pos.clone(), 1usize..64).prop_map(|(at, len)| Mutation::Delete { at, len }),
        1 => (pos.clone(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        1 => (pos.clone(), 1usize..256, pos)
            .prop_map(|(at, len, to)| Mutation::Duplicate { at, len, to }),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let n = bytes.len().max(1);
    let at = |p: usize| p * n / 1_000_000;
    match m {
        Mutation::Flip { at: p, bit } => {
            let i = at(*p).min(bytes.len().saturating_sub(1));
            if let Some(b) = bytes.get_mut(i) {
                *b ^= 1 << bit;
            }
        }
        Mutation::Set { at: p, value } => {
            let i = at(*p).min(bytes.len().saturating_sub(1));
            if let Some(b) = bytes.get_mut(i) {
                *b = *value;
            }
        }
        Mutation::Truncate { at: p } => bytes.truncate(at(*p)),
        Mutation::Delete { at: p, len } => {
            let s = at(*p).min(bytes.len());
            let e = (s + len).min(bytes.len());
            bytes.drain(s..e);
        }
        Mutation::Insert { at: p, bytes: b } => {
            let s = at(*p).min(bytes.len());
            bytes.splice(s..s, b.iter().copied());
        }
        Mutation::Duplicate { at: p, len, to } => {
            let s = at(*p).min(bytes.len());
            let e = (s + len).min(bytes.len());
            let chunk = bytes[s..e].to_vec();
            let t = at(*to).min(bytes.len());
            bytes.splice(t..t, chunk);
        }
    }
}

#[test]
fn mutated_components_are_refused_or_run_contained() {
    plugins_build::ensure_built().expect("the plugins build");
    let originals: Vec<Vec<u8>> = ["policy-scripted", "hostile-capability", "fixture-fuzz-sim"]
        .iter()
        .map(|n| std::fs::read(plugins_build::artifact(n)).expect("a built component"))
        .collect();
    let host = quick_host();
    let counts = RefCell::new(BTreeMap::new());
    let strategy = (0..originals.len(), prop::collection::vec(mutation(), 1..6));
    runner()
        .run(&strategy, |(which, edits)| {
            let mut bytes = originals[which].clone();
            for m in &edits {
                apply(&mut bytes, m);
            }
            let w = load_and_poke(&host, &bytes);
            *counts.borrow_mut().entry(w).or_insert(0) += 1;
            Ok(())
        })
        .unwrap();
    report("mutated components", &counts.borrow());
    // The same host still loads and runs an intact component.
    assert_eq!(load_and_poke(&host, &originals[0]), "loaded:ran");
}
