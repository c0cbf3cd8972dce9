//! Swapping one plugin for its Wasm component, through the real CLI: for
//! each kind, a short `explorllm train` and `explorllm eval` with the
//! component in place of the built-in. Where the component is the same code
//! as the built-in (the toy plugins of `explorllm-toy`, the pixel detector)
//! the two runs must agree step for step; the Wasm path changes nothing but
//! the cost. Then the up-front refusals: each bad plugin choice stops
//! `train` and `eval` with one error naming the config file and the key,
//! before a run folder exists.
//!
//! The components are built by `plugins_build::ensure_built` (scripts/test.sh
//! does the same). Budgets are tiny; the toy tabletop stands in for the
//! simulator wherever the kind under test is not the simulator.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use explorllm_runtime::plugins_build;

fn repo() -> PathBuf {
    explorllm_runtime::plugins_build::repo_root()
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("the explorllm binary runs")
}

/// Runs a command that must succeed; returns its stdout.
fn ok(args: &[&str]) -> String {
    let out = run(args);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "explorllm {args:?} failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// Runs a command that must fail; returns its stderr.
fn refused(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        !out.status.success(),
        "explorllm {args:?} should have failed:\n{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn last_json(stdout: &str) -> serde_json::Value {
    let line = stdout.lines().last().expect("some output");
    serde_json::from_str(line).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {line}"))
}

/// A fresh folder under the system's temporary folder, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Self {
        use std::sync::atomic::{AtomicU32, Ordering};
        static N: AtomicU32 = AtomicU32::new(0);
        let p = std::env::temp_dir().join(format!(
            "explorllm-swaps-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }

    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn component(file: &str) -> String {
    plugins_build::ensure_built().expect("the plugins build");
    let p = plugins_build::wasm_dir().join(file);
    assert!(p.exists(), "{} was not built", p.display());
    format!("wasm:{}", p.display())
}

/// A short SH run on the toy plugins; `swap` replaces whole sections.
fn config(name: &str, swap: &[(&str, String)]) -> String {
    let mut sections = vec![
        ("sim", "plugin = \"builtin:toy-tabletop\"\n".to_string()),
        (
            "detector",
            "plugin = \"builtin:toy-ground-truth\"\nepisode_seed_key = \"seed\"\n[detector.settings]\nnoise_px = 2.0\n"
                .to_string(),
        ),
        (
            "policy",
            "plugin = \"builtin:toy-rule\"\n[policy.settings]\npick_map = \"centre\"\n".to_string(),
        ),
        (
            "algorithm",
            "plugin = \"builtin:toy-tabular\"\n[algorithm.settings]\nexplore = 0.1\nresidual_sigma = 0.25\n"
                .to_string(),
        ),
    ];
    for (k, v) in swap {
        let s = sections
            .iter_mut()
            .find(|(n, _)| n == k)
            .expect("a known section");
        s.1 = v.clone();
    }
    let mut text = format!(
        r#"name = "{name}"
[task]
task = "sh"
[train]
seed = 3
total_steps = 600
warmup_steps = 100
epsilon = 0.3
learning_starts = 50
log_every = 100
checkpoint_every = 300
window = 20
[eval]
every = 0
episodes = 10
inits = ["no"]
"#
    );
    for (k, v) in sections {
        text.push_str(&format!("[{k}]\n{v}"));
    }
    text
}

struct Run {
    dir: PathBuf,
    train: serde_json::Value,
}

/// Writes the config, trains it and returns the run.
fn train(tmp: &Path, name: &str, text: &str) -> Run {
    let cfg = tmp.join(format!("{name}.toml"));
    std::fs::write(&cfg, text).unwrap();
    let out = tmp.join(name);
    let stdout = ok(&[
        "train",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    Run {
        dir: out,
        train: last_json(&stdout),
    }
}

fn eval(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["eval", dir.to_str().unwrap(), "--json"];
    if !extra.contains(&"--episodes") {
        args.extend_from_slice(&["--episodes", "10"]);
    }
    args.extend_from_slice(extra);
    last_json(&ok(&args))
}

fn episodes(run: &Run) -> String {
    std::fs::read_to_string(run.dir.join("episodes.csv")).unwrap()
}

fn success(report: &serde_json::Value) -> f64 {
    report["success_rate"].as_f64().expect("a success rate")
}

/// The two runs took the same steps with the same rewards and ended alike.
fn same_run(native: &Run, wasm: &Run) {
    assert_eq!(
        episodes(native),
        episodes(wasm),
        "the component changed the trajectory"
    );
    assert_eq!(
        native.train["final_eval"][0]["success_rate"],
        wasm.train["final_eval"][0]["success_rate"]
    );
}

#[test]
fn sim_swap_the_kinematic_component_runs_the_same_episodes() {
    let tmp = TempDir::new();
    let native = train(tmp.path(), "sim-native", &config("sim-native", &[]));
    let sim = format!("plugin = \"{}\"\n", component("sim_kinematic.wasm"));
    let wasm = train(tmp.path(), "sim-wasm", &config("sim-wasm", &[("sim", sim)]));
    assert_eq!(wasm.train["steps"], 600);
    same_run(&native, &wasm);
    let a = eval(&native.dir, &["--detector", "gt", "--init", "ao"]);
    let b = eval(&wasm.dir, &["--detector", "gt", "--init", "ao"]);
    assert_eq!(a["success_rate"], b["success_rate"]);
    assert_eq!(a["mean_return"], b["mean_return"]);
}

#[test]
fn detector_swap_the_pixel_component_detects_as_the_builtin_does() {
    let tmp = TempDir::new();
    // The evaluation detector: the pixel detector, native and as a
    // component, on rapier3d scenes (the toy scenes' blocky letters are not
    // what it recognises). Training is a token 20 steps; the evaluation
    // episodes are what the detector decides.
    let pixel = |spec: &str| {
        format!("plugin = \"builtin:ground-truth\"\n[eval.detector]\nplugin = \"{spec}\"\n")
    };
    let rapier = "plugin = \"builtin:rapier-tabletop\"\n".to_string();
    let short = |name: &str, spec: &str| {
        config(name, &[("sim", rapier.clone()), ("detector", pixel(spec))])
            .replace("total_steps = 600", "total_steps = 20")
            .replace("warmup_steps = 100", "warmup_steps = 10")
            .replace("learning_starts = 50", "learning_starts = 10")
            .replace("episodes = 10", "episodes = 1")
    };
    let a = train(
        tmp.path(),
        "pixel-native",
        &short("pixel-native", "builtin:pixel"),
    );
    let b = train(
        tmp.path(),
        "pixel-wasm",
        &short("pixel-wasm", &component("detector_pixel.wasm")),
    );
    let ra = eval(&a.dir, &["--detector", "pixel", "--episodes", "3"]);
    let rb = eval(&b.dir, &["--detector", "pixel", "--episodes", "3"]);
    assert_eq!(ra["detector"], "builtin:pixel");
    assert!(
        rb["detector"]
            .as_str()
            .unwrap()
            .ends_with("detector_pixel.wasm")
    );
    for k in [
        "success_rate",
        "mean_return",
        "low_level_error_rate",
        "mean_steps",
    ] {
        assert_eq!(ra[k], rb[k], "{k}: native {ra} vs wasm {rb}");
    }
}

#[test]
fn policy_swap_rule_component_and_a_generated_policy() {
    let tmp = TempDir::new();
    let rule =
        |spec: &str| format!("plugin = \"{spec}\"\n[policy.settings]\npick_map = \"centre\"\n");
    let native = train(
        tmp.path(),
        "pol-native",
        &config("pol-native", &[("policy", rule("builtin:toy-rule"))]),
    );
    let wasm = train(
        tmp.path(),
        "pol-wasm",
        &config(
            "pol-wasm",
            &[("policy", rule(&component("policy_rule.wasm")))],
        ),
    );
    same_run(&native, &wasm);
    assert!(wasm.train["counts"]["explorer"].as_u64().unwrap() > 50);
    // A generated policy: the template's example, built by the same
    // pipeline as LLM candidates, as the exploration policy and as CaP.
    let generated = format!(
        "plugin = \"{}\"\n",
        component("explorllm_policy_template.wasm")
    );
    let gen_run = train(
        tmp.path(),
        "pol-gen",
        &config("pol-gen", &[("policy", generated)]),
    );
    assert!(gen_run.train["counts"]["explorer"].as_u64().unwrap() > 50);
    eval(&gen_run.dir, &["--detector", "gt"]);
    let cap = last_json(&ok(&[
        "eval",
        tmp.path().join("pol-gen.toml").to_str().unwrap(),
        "--mode",
        "cap",
        "--detector",
        "gt",
        "--episodes",
        "10",
        "--json",
    ]));
    // The example policy solves most toy SH scenes on its own.
    assert!(success(&cap) >= 0.5, "CaP with the generated policy: {cap}");
}

#[test]
fn algorithm_swap_the_tabular_component_learns_as_the_builtin_does() {
    let tmp = TempDir::new();
    let alg = |spec: &str| {
        format!("plugin = \"{spec}\"\n[algorithm.settings]\nexplore = 0.1\nresidual_sigma = 0.25\n")
    };
    let long = |name: &str, spec: &str| {
        config(name, &[("algorithm", alg(spec))])
            .replace("total_steps = 600", "total_steps = 1500")
            .replace("episodes = 10", "episodes = 20")
    };
    let native = train(
        tmp.path(),
        "alg-native",
        &long("alg-native", "builtin:toy-tabular"),
    );
    let wasm = train(
        tmp.path(),
        "alg-wasm",
        &long("alg-wasm", &component("algorithm_tabular.wasm")),
    );
    same_run(&native, &wasm);
    // It learned: the greedy agent solves most scenes, where the untrained
    // learner (1 step, nothing stored) solves few.
    let learned = eval(&wasm.dir, &["--detector", "gt", "--episodes", "20"]);
    let untrained = train(
        tmp.path(),
        "alg-untrained",
        &long("alg-untrained", &component("algorithm_tabular.wasm"))
            .replace("total_steps = 1500", "total_steps = 1")
            .replace("warmup_steps = 100", "warmup_steps = 0"),
    );
    let before = eval(&untrained.dir, &["--detector", "gt", "--episodes", "20"]);
    println!(
        "tabular component: success {} after 1500 steps, {} untrained",
        success(&learned),
        success(&before)
    );
    assert!(success(&learned) >= 0.6, "{learned}");
    assert!(
        success(&learned) > success(&before) + 0.3,
        "{learned} vs {before}"
    );
}

/// A config with one bad plugin choice; `train` and `eval --mode cap` must
/// both refuse it up front, naming the file and the key.
fn assert_refused(tmp: &Path, name: &str, text: &str, key: &str, also: &str) {
    assert_refused_by(tmp, name, text, key, also, true)
}

/// As [`assert_refused`]; `cap` says whether `eval --mode cap` (which
/// creates no learner) must refuse it too.
fn assert_refused_by(tmp: &Path, name: &str, text: &str, key: &str, also: &str, cap: bool) {
    let cfg = tmp.join(format!("{name}.toml"));
    std::fs::write(&cfg, text).unwrap();
    let out = tmp.join(name);
    let e = refused(&[
        "train",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let want = format!("config {}: `{key}`", cfg.display());
    assert!(e.contains(&want), "train: wanted `{want}` in:\n{e}");
    assert!(e.contains(also), "train: wanted `{also}` in:\n{e}");
    assert_eq!(e.trim().lines().count(), 1, "one error line:\n{e}");
    assert!(!out.exists(), "a refused config must not start a run");
    if !cap {
        return;
    }
    let e = refused(&[
        "eval",
        cfg.to_str().unwrap(),
        "--mode",
        "cap",
        "--detector",
        "gt",
    ]);
    assert!(e.contains(&want), "eval: wanted `{want}` in:\n{e}");
}

#[test]
fn bad_plugin_choices_are_refused_before_any_work() {
    let tmp = TempDir::new();
    let t = tmp.path();
    assert_refused(
        t,
        "unknown",
        &config(
            "unknown",
            &[("sim", "plugin = \"builtin:toy-tabeltop\"\n".into())],
        ),
        "[sim].plugin",
        "no built-in simulator backend called `toy-tabeltop`",
    );
    assert_refused(
        t,
        "missing",
        &config(
            "missing",
            &[("policy", "plugin = \"wasm:no/such/policy.wasm\"\n".into())],
        ),
        "[policy].plugin",
        "does not exist",
    );
    // A policy component named as the simulator: the wrong world.
    assert_refused(
        t,
        "world",
        &config(
            "world",
            &[(
                "sim",
                format!("plugin = \"{}\"\n", component("policy_rule.wasm")),
            )],
        ),
        "[sim].plugin",
        "of world exploration-policy, not sim-backend",
    );
    // A component of another WIT package version.
    assert_refused(
        t,
        "version",
        &config(
            "version",
            &[(
                "policy",
                format!("plugin = \"{}\"\n", component("hostile_wrong_version.wasm")),
            )],
        ),
        "[policy].plugin",
        "version",
    );
    // Settings the component refuses (the kinematic tabletop takes none).
    assert_refused(
        t,
        "settings",
        &config(
            "settings",
            &[(
                "sim",
                format!(
                    "plugin = \"{}\"\n[sim.settings]\ngravity = 9.8\n",
                    component("sim_kinematic.wasm")
                ),
            )],
        ),
        "[sim].settings",
        "gravity",
    );
    // And a built-in's refused settings, on the learner (CaP has none).
    assert_refused_by(
        t,
        "alg-settings",
        &config(
            "alg-settings",
            &[(
                "algorithm",
                "plugin = \"builtin:toy-tabular\"\n[algorithm.settings]\nalpha = 3.0\n".into(),
            )],
        ),
        "[algorithm].settings",
        "alpha",
        false,
    );
}

#[test]
fn plugins_list_shows_every_nameable_plugin_with_kind_version_and_source() {
    component("sim_kinematic.wasm");
    let out = ok(&["plugins", "list", "--json"]);
    let rows: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    let find = |spec_end: &str| {
        rows.iter()
            .find(|r| r["spec"].as_str().unwrap().ends_with(spec_end))
            .unwrap_or_else(|| panic!("no {spec_end} in:\n{out}"))
    };
    // Every built-in of every kind a config section takes.
    for (spec, kind, section) in [
        ("builtin:rapier-tabletop", "sim-backend", "[sim]"),
        ("builtin:toy-tabletop", "sim-backend", "[sim]"),
        (
            "builtin:pixel",
            "object-detector",
            "[detector] or [eval.detector]",
        ),
        ("builtin:toy-rule", "exploration-policy", "[policy]"),
        ("builtin:sac", "rl-algorithm", "[algorithm]"),
        ("builtin:toy-tabular", "rl-algorithm", "[algorithm]"),
        ("builtin:default", "perception", "[perception]"),
        ("builtin:template", "planner", "[planner]"),
    ] {
        let r = find(spec);
        assert_eq!(r["kind"], kind, "{r}");
        assert_eq!(r["section"], section, "{r}");
        assert_eq!(r["version"], env!("CARGO_PKG_VERSION"), "{r}");
        assert!(r["source"].as_str().unwrap().starts_with("built in"), "{r}");
    }
    // The components, with what they report and the file they come from.
    for (file, kind, name) in [
        ("sim_kinematic.wasm", "sim-backend", "toy-tabletop"),
        ("detector_pixel.wasm", "object-detector", "pixel"),
        ("policy_rule.wasm", "exploration-policy", "toy-rule"),
        (
            "explorllm_policy_template.wasm",
            "exploration-policy",
            "llm-policy",
        ),
        ("algorithm_tabular.wasm", "rl-algorithm", "toy-tabular"),
    ] {
        let r = find(&format!("/{file}"));
        assert_eq!(r["kind"], kind, "{r}");
        assert_eq!(r["name"], name, "{r}");
        assert_eq!(r["version"], "0.1.0", "{r}");
        assert!(r["ok"].as_bool().unwrap(), "{r}");
        assert!(
            Path::new(r["source"].as_str().unwrap()).exists(),
            "the source is the file: {r}"
        );
    }
    // A component the host refuses is listed as refused, with the reason.
    let r = find("/hostile_wrong_version.wasm");
    assert!(!r["ok"].as_bool().unwrap());
    assert!(
        r["description"].as_str().unwrap().contains("version"),
        "{r}"
    );
}
