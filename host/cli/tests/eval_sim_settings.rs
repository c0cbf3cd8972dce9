//! Evaluation-only simulator settings (`[eval.sim_settings]`): a run that
//! trains with a lighting jitter (`[sim.settings] colour_jitter`) and scores
//! its agent without it. `examples/sh-quick.toml` as plain SAC on the
//! rapier3d simulator with a budget cut to seconds; it checks where the
//! settings go, not learning: the run's final evaluation and `explorllm
//! eval` of the run carry the evaluation's settings and agree, `eval
//! --sim-settings` sets its own over them, and a key the simulator does not
//! know is refused before training, naming `[eval.sim_settings]`.

mod common;
use common::{explorllm, explorllm_refused, last_json, set_key, tiny_sh_quick};

#[test]
fn a_run_trains_with_a_jitter_and_evaluates_without_it() {
    let mut cfg = tiny_sh_quick(40);
    use toml::Value::Float;
    let mut set = |path: &str, key: &str, v: toml::Value| set_key(&mut cfg, path, key, v);
    set("sim.settings", "colour_jitter", Float(0.3));
    set("eval.sim_settings", "colour_jitter", Float(0.0));

    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("jitter.toml");
    std::fs::write(&config, toml::to_string(&cfg).unwrap()).unwrap();
    let run = tmp.path().join("run");
    let (config_s, run_s) = (config.to_str().unwrap(), run.to_str().unwrap());
    explorllm(&["train", config_s, "--out", run_s, "--quiet"]);

    // The run's own config keeps both: training's jitter, evaluation's none.
    let kept: toml::Table = std::fs::read_to_string(run.join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(
        kept["sim"]["settings"]["colour_jitter"].as_float(),
        Some(0.3)
    );
    assert_eq!(
        kept["eval"]["sim_settings"]["colour_jitter"].as_float(),
        Some(0.0)
    );

    let finals: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(run.join("final.json")).unwrap()).unwrap();
    assert_eq!(finals.len(), 1);
    let fin = &finals[0];
    assert_eq!(fin["sim_settings"]["colour_jitter"], 0.0, "{fin}");

    // `eval RUN` scores the same scenes as the final evaluation did.
    let again = last_json(&explorllm(&["eval", run_s, "--episodes", "2", "--json"]));
    assert_eq!(again["sim_settings"], fin["sim_settings"], "{again}");
    for k in [
        "success_rate",
        "mean_return",
        "low_level_error_rate",
        "grasps",
    ] {
        assert_eq!(again[k], fin[k], "{k}: {again} against {fin}");
    }

    // The command's own settings go over the run's evaluation settings.
    let jittered = last_json(&explorllm(&[
        "eval",
        run_s,
        "--episodes",
        "2",
        "--json",
        "--sim-settings",
        "colour_jitter = 0.3",
    ]));
    assert_eq!(jittered["sim_settings"]["colour_jitter"], 0.3, "{jittered}");

    // A key the simulator does not know is refused before any step.
    set_key(&mut cfg, "eval.sim_settings", "colour_jiter", Float(0.1));
    std::fs::write(&config, toml::to_string(&cfg).unwrap()).unwrap();
    let refused = tmp.path().join("refused");
    let stderr = explorllm_refused(&["train", config_s, "--out", refused.to_str().unwrap()]);
    assert!(stderr.contains("[eval.sim_settings]"), "{stderr}");
    assert!(stderr.contains("colour_jiter"), "{stderr}");
    assert!(!refused.join("metrics.csv").exists(), "training started");
}
