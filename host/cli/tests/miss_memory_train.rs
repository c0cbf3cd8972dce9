//! A tiny training run with the miss memory on (`[perception.settings]` and
//! `[algorithm.settings] miss_memory = true`; not the paper's observation):
//! `examples/sh-quick.toml` as plain SAC (ε = 0, so no exploration policy
//! is needed) on the rapier3d simulator with a budget cut to seconds. It
//! checks the plumbing, not learning: the run finishes, its agent's learner
//! was built with the memory, and `explorllm eval` of it runs.

mod common;
use common::{explorllm, output, set_key, tiny_sh_quick};

#[test]
fn a_quick_run_with_the_miss_memory_trains_and_evaluates() {
    let mut cfg = tiny_sh_quick(60);
    use toml::Value::{Boolean, String as S};
    let mut set = |path: &str, key: &str, v: toml::Value| set_key(&mut cfg, path, key, v);
    set("algorithm.settings", "miss_memory", Boolean(true));
    set("perception", "plugin", S("builtin:default".into()));
    set("perception.settings", "miss_memory", Boolean(true));

    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("missmem.toml");
    std::fs::write(&config, toml::to_string(&cfg).unwrap()).unwrap();
    let run = tmp.path().join("run");
    let (config_s, run_s) = (config.to_str().unwrap(), run.to_str().unwrap());
    explorllm(&["train", config_s, "--out", run_s, "--quiet"]);
    for f in [
        "metrics.csv",
        "episodes.csv",
        "done.json",
        "agent/export.json",
    ] {
        assert!(run.join(f).is_file(), "the run has no {f}");
    }
    let done: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("done.json")).unwrap()).unwrap();
    assert_eq!(done["updates"], 40, "{done}");
    let bytes = std::fs::read(run.join("agent/learner.bin")).unwrap();
    let sac = explorllm_rl::checkpoint::from_bytes(&bytes).unwrap();
    assert!(sac.config().miss_memory, "the learner has no miss memory");
    // Only `[train] learning_starts` is set: the built-in SAC takes it as
    // its own (its default of 100 would have left this run without updates).
    assert_eq!(sac.config().learning_starts, 20);

    let line = explorllm(&["eval", run_s, "--episodes", "2", "--json"]);
    let last: serde_json::Value = serde_json::from_str(line.lines().last().unwrap()).unwrap();
    assert_eq!(last["episodes"], 2);
    assert_eq!(last["train_step"], 60);

    // The perception's setting alone is refused before anything runs.
    cfg["algorithm"]["settings"]
        .as_table_mut()
        .unwrap()
        .remove("miss_memory");
    std::fs::write(&config, toml::to_string(&cfg).unwrap()).unwrap();
    let refused_dir = tmp.path().join("refused");
    let out = output(&["train", config_s, "--out", refused_dir.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a half-set miss memory was accepted");
    assert!(
        stderr.contains("algorithm.settings.miss_memory"),
        "{stderr}"
    );
}
