//! Every hostile fixture is stopped by the limit named for it, with a typed
//! error, and the same host then runs a good plugin correctly.

use explorllm_api::{ExplorationPolicy, Limit, PluginError};
use explorllm_runtime::conformance::{sample_image, sample_policy_state};
use explorllm_runtime::{PluginHost, SandboxLimits, WasmExplorationPolicy, plugins_build};
use std::path::PathBuf;

fn wasm(name: &str) -> PathBuf {
    plugins_build::ensure_built().expect("the plugins build");
    plugins_build::artifact(name)
}

/// Limits small enough that runaway fixtures stop in well under a second.
fn quick() -> SandboxLimits {
    SandboxLimits {
        fuel_per_call: 50_000_000,
        deadline_ms: 2_000,
        max_memory_bytes: 32 << 20,
        ..SandboxLimits::default()
    }
}

fn policy(host: &PluginHost, name: &str) -> WasmExplorationPolicy {
    host.open(&wasm(name))
        .expect("fixture loads")
        .into_policy()
        .expect("a policy")
}

fn limit_of(r: Result<impl std::fmt::Debug, PluginError>) -> (Limit, String) {
    match r {
        Err(PluginError::Sandbox { limit, detail }) => (limit, detail),
        other => panic!("expected a sandbox error, got {other:?}"),
    }
}

/// The same host still runs the reference policy correctly.
fn good_plugin_still_runs(host: &PluginHost) {
    let mut good = policy(host, "policy-scripted");
    let state = sample_policy_state();
    let a = good.high_level(&state).expect("the good plugin runs");
    assert_eq!(a.object, 0, "the scripted policy picks the goal letter");
    let m = good.low_level(&state, a, &sample_image(28)).unwrap();
    assert_eq!(m.values.len(), 28 * 28);
}

#[test]
fn infinite_loop_is_stopped_by_fuel() {
    let host = PluginHost::new(quick()).unwrap();
    let mut p = policy(&host, "hostile-infinite-loop");
    let (limit, detail) = limit_of(p.high_level(&sample_policy_state()));
    assert_eq!(limit, Limit::Fuel, "{detail}");
    good_plugin_still_runs(&host);
}

#[test]
fn infinite_loop_with_plentiful_fuel_is_stopped_by_the_deadline() {
    let limits = SandboxLimits {
        fuel_per_call: u64::MAX / 4,
        deadline_ms: 150,
        ..quick()
    };
    let host = PluginHost::new(limits).unwrap();
    let mut p = policy(&host, "hostile-infinite-loop");
    let started = std::time::Instant::now();
    let (limit, detail) = limit_of(p.high_level(&sample_policy_state()));
    assert_eq!(limit, Limit::Deadline, "{detail}");
    assert!(
        started.elapsed().as_secs_f64() < 5.0,
        "stopped late: {:?}",
        started.elapsed()
    );
    good_plugin_still_runs(&host);
}

#[test]
fn memory_bomb_is_stopped_by_the_memory_cap() {
    let host = PluginHost::new(quick()).unwrap();
    let mut p = policy(&host, "hostile-memory-bomb");
    let (limit, detail) = limit_of(p.high_level(&sample_policy_state()));
    assert_eq!(limit, Limit::Memory, "{detail}");
    good_plugin_still_runs(&host);
}

#[test]
fn deep_recursion_is_stopped_by_the_stack_limit() {
    let host = PluginHost::new(quick()).unwrap();
    let mut p = policy(&host, "hostile-deep-recursion");
    let (limit, detail) = limit_of(p.high_level(&sample_policy_state()));
    assert_eq!(limit, Limit::Stack, "{detail}");
    good_plugin_still_runs(&host);
}

#[test]
fn panic_is_a_trap_with_its_message_and_the_instance_is_replaced() {
    let host = PluginHost::new(quick()).unwrap();
    let mut p = policy(&host, "hostile-panic");
    assert_eq!(p.instantiations(), 1);
    let (limit, detail) = limit_of(p.high_level(&sample_policy_state()));
    assert_eq!(limit, Limit::Trap);
    assert!(
        detail.contains("panics on purpose"),
        "the panic message is surfaced: {detail}"
    );
    // The trapped instance is gone; the next call gets a fresh one, whose
    // low-level export works.
    let state = sample_policy_state();
    let m = p.low_level(
        &state,
        explorllm_api::HighLevelAction {
            primitive: explorllm_api::Primitive::Pick,
            object: 0,
        },
        &sample_image(28),
    );
    assert!(m.is_ok(), "{m:?}");
    assert_eq!(p.instantiations(), 2);
    good_plugin_still_runs(&host);
}

#[test]
fn a_component_importing_the_filesystem_is_refused_before_instantiation() {
    let host = PluginHost::new(quick()).unwrap();
    let (limit, detail) = limit_of(host.load(&wasm("hostile-capability")).map(|l| l.report));
    assert_eq!(limit, Limit::Import);
    assert!(detail.contains("wasi:filesystem"), "{detail}");
    good_plugin_still_runs(&host);
}

#[test]
fn a_component_of_another_wit_version_is_refused() {
    let host = PluginHost::new(quick()).unwrap();
    let (limit, detail) = limit_of(host.load(&wasm("hostile-wrong-version")).map(|l| l.report));
    assert_eq!(limit, Limit::Version);
    assert!(detail.contains("0.2.0"), "{detail}");
    good_plugin_still_runs(&host);
}

#[test]
fn oversized_output_is_stopped_by_the_output_cap() {
    let host = PluginHost::new(SandboxLimits {
        max_memory_bytes: 64 << 20,
        fuel_per_call: 500_000_000,
        ..quick()
    })
    .unwrap();
    let mut p = policy(&host, "hostile-oversized-output");
    let state = sample_policy_state();
    let a = p.high_level(&state).unwrap();
    let (limit, detail) = limit_of(p.low_level(&state, a, &sample_image(28)));
    assert_eq!(limit, Limit::OutputSize, "{detail}");
    good_plugin_still_runs(&host);
}

#[test]
fn nan_and_infinite_affordances_are_refused_as_invalid_values() {
    let host = PluginHost::new(quick()).unwrap();
    let mut p = policy(&host, "hostile-nan-affordance");
    let state = sample_policy_state();
    let a = p.high_level(&state).unwrap();
    let (limit, detail) = limit_of(p.low_level(&state, a, &sample_image(28)));
    assert_eq!(limit, Limit::InvalidValue);
    assert!(detail.contains("NaN"), "{detail}");
    good_plugin_still_runs(&host);
}

#[test]
fn bytes_that_are_no_component_are_a_host_error() {
    let host = PluginHost::new(quick()).unwrap();
    let err = host.load_bytes(b"not wasm").map(|l| l.report).unwrap_err();
    assert!(matches!(err, PluginError::Host(_)), "{err:?}");
}

#[test]
fn fuel_is_deterministic_per_call() {
    let host = PluginHost::new(quick()).unwrap();
    let mut p = policy(&host, "policy-scripted");
    let state = sample_policy_state();
    p.high_level(&state).unwrap();
    let first = p.last_fuel_used();
    p.high_level(&state).unwrap();
    assert!(first > 0);
    assert_eq!(p.last_fuel_used(), first);
}

#[test]
fn randomness_is_granted_but_fixed_so_plugins_stay_deterministic() {
    // The fixture picks the object that comes first in a HashMap, whose
    // order follows the random seed: over five different states, two fresh
    // instances agree only if they saw the same seed (by chance: ~6^-5).
    let states: Vec<_> = (0..5)
        .map(|k| {
            let mut s = sample_policy_state();
            s.objects.rotate_left(k);
            s
        })
        .collect();
    let choices = |host: &PluginHost| {
        let loaded = host.load(&wasm("fixture-std-hashmap")).expect("allowed");
        let imports = &loaded.report.imports;
        assert!(
            imports
                .iter()
                .any(|i| i.starts_with("wasi:random/insecure-seed"))
        );
        let mut p = loaded.into_plugin().unwrap().into_policy().unwrap();
        states
            .iter()
            .map(|s| p.high_level(s).unwrap().object)
            .collect::<Vec<_>>()
    };
    let a = choices(&PluginHost::new(quick()).unwrap());
    let b = choices(&PluginHost::new(quick()).unwrap());
    assert_eq!(a, b, "two fresh instances see the same random seed");
}

#[test]
fn logging_never_stops_a_plugin() {
    let host = PluginHost::new(quick()).unwrap();
    let mut p = policy(&host, "fixture-chatty");
    let state = sample_policy_state();
    for _ in 0..3 {
        assert_eq!(p.high_level(&state).unwrap().object, 0);
    }
    assert_eq!(p.instantiations(), 1, "no call trapped");
}
