//! What `explorllm plugins check` decides, under the default limits: every
//! reference plugin passes, every hostile fixture is refused by its limit.

use explorllm_runtime::conformance::check_component;
use explorllm_runtime::{PluginHost, SandboxLimits, plugins_build};

#[test]
fn reference_plugins_pass_and_hostile_fixtures_are_refused_by_their_limit() {
    plugins_build::ensure_built().expect("the plugins build");
    let host = PluginHost::new(SandboxLimits::default()).unwrap();
    for (name, kind) in [
        ("sim-grid", "sim-backend"),
        ("detector-colour", "object-detector"),
        ("policy-scripted", "exploration-policy"),
        ("algorithm-random", "rl-algorithm"),
    ] {
        let out = check_component(&host, &plugins_build::artifact(name));
        assert!(out.ok, "{name}: {:?}", out.reason);
        assert_eq!(out.report.as_ref().unwrap().kind.to_string(), kind);
        let exports = &out.report.as_ref().unwrap().exports;
        assert_eq!(
            out.calls.len(),
            exports.len(),
            "{name}: one call per export: {:?}",
            out.calls
        );
    }
    for (name, limit) in [
        ("hostile-infinite-loop", "fuel"),
        ("hostile-memory-bomb", "memory"),
        ("hostile-deep-recursion", "stack"),
        ("hostile-panic", "trap"),
        ("hostile-capability", "import"),
        ("hostile-wrong-version", "version"),
        ("hostile-oversized-output", "output-size"),
        ("hostile-nan-affordance", "invalid-value"),
    ] {
        let out = check_component(&host, &plugins_build::artifact(name));
        assert!(!out.ok, "{name} passed");
        assert_eq!(
            out.limit.as_deref(),
            Some(limit),
            "{name}: {:?}",
            out.reason
        );
        assert!(
            !out.reason.unwrap().contains('\n'),
            "{name}: the reason is one line"
        );
    }
}
