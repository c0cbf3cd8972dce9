//! The LH agent kept in the repository (docs/results/lh-paper/
//! hold-opening-seed0/agent, an `explorllm export` of the run's final
//! checkpoint) still gives the evaluation documented for it.
//!
//! This holds the project to its published figures: a change to the
//! simulator, the detector, the perception, the network or the evaluation
//! harness that alters what the agent sees or does shows up here, not months
//! later in a table nobody can reproduce. If such a change is meant, say so
//! in docs/results/lh-paper/README.md and re-run the evaluations of
//! hold-opening-seed0/evals/commands.sh with the new build.

use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    explorllm_runtime::plugins_build::repo_root()
}

/// One evaluation line without the fields that name where and how fast.
fn comparable(line: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(line)
        .unwrap_or_else(|e| panic!("not an evaluation line ({e}): {line}"));
    let o = v.as_object_mut().expect("an object");
    o.remove("checkpoint");
    o.remove("wall_s");
    v
}

#[test]
fn the_kept_lh_agent_reproduces_its_documented_mode_evaluation() {
    let dir = repo().join("docs/results/lh-paper/hold-opening-seed0");
    let documented = std::fs::read_to_string(dir.join("evals/mode.jsonl")).unwrap();
    let want = documented
        .lines()
        .map(comparable)
        .find(|l| l["init"] == "no")
        .expect("a NO line in mode.jsonl");
    let out = Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .args(["eval", "docs/results/lh-paper/hold-opening-seed0/agent"])
        .args(["--task", "lh", "--init", "no", "--episodes", "50"])
        .args(["--detector", "pixel", "--json"])
        .current_dir(repo())
        .output()
        .expect("the explorllm binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "eval of the kept agent failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let got = comparable(stdout.lines().last().expect("a JSON line"));
    assert_eq!(
        got, want,
        "the kept agent no longer gives its documented evaluation (success {} against {}): \
         see this file's header for what to do",
        got["success_rate"], want["success_rate"]
    );
}
