//! The agents kept in the repository (docs/results/lh-paper/
//! hold-opening-seed0/agent and docs/results/sh-research/
//! hold01-instructed-seed1/agent, `explorllm export`s of their runs' final
//! checkpoints) still give the evaluations documented for them.
//!
//! This holds the project to its published figures: a change to the
//! simulator, the detector, the perception, the network or the evaluation
//! harness that alters what the agent sees or does shows up here, not months
//! later in a table nobody can reproduce. If such a change is meant, say so
//! in the folder's README.md and re-run the evaluations of the agent's
//! evals/commands.sh with the new build.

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

/// `explorllm eval` of the kept seed-0 agent on LH-NO with `args` added;
/// its standard output, which must be a success.
fn eval_kept(args: &[&str]) -> String {
    let mut all = vec!["--task", "lh", "--init", "no"];
    all.extend_from_slice(args);
    eval_agent("docs/results/lh-paper/hold-opening-seed0/agent", &all)
}

/// `explorllm eval AGENT --json` with `args` added; its standard output,
/// which must be a success.
fn eval_agent(agent: &str, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .args(["eval", agent, "--json"])
        .args(args)
        .current_dir(repo())
        .output()
        .expect("the explorllm binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "eval of the kept agent {args:?} failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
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
    let stdout = eval_kept(&["--episodes", "50", "--detector", "pixel"]);
    let got = comparable(stdout.lines().last().expect("a JSON line"));
    assert_eq!(
        got, want,
        "the kept agent no longer gives its documented evaluation (success {} against {}): \
         see this file's header for what to do",
        got["success_rate"], want["success_rate"]
    );
}

#[test]
fn the_kept_sh_agent_reproduces_its_documented_evaluations() {
    let dir = repo().join("docs/results/sh-research/hold01-instructed-seed1");
    // The first line of `file` of evaluation seed 0 with this mode, init and
    // sampling, on seen colours and letters.
    let documented = |file: &str, mode: &str, init: &str, after_miss: bool| {
        std::fs::read_to_string(dir.join("evals").join(file))
            .unwrap()
            .lines()
            .map(comparable)
            .find(|l| {
                l["mode"] == mode
                    && l["init"] == init
                    && l["eval_seed"] == 0
                    && l["colors"] == "seen"
                    && l["letters"] == "seen"
                    && l.get("sample_after_miss").is_some() == after_miss
            })
            .unwrap_or_else(|| panic!("no {mode} {init} line of evaluation seed 0 in {file}"))
    };
    let agent = "docs/results/sh-research/hold01-instructed-seed1/agent";
    for (file, mode, task, init, after_miss) in [
        ("mode.jsonl", "agent", "sh", "no", false),
        ("sample-after-miss.jsonl", "agent", "sh", "ao", true),
        ("planners.jsonl", "socratic", "lh", "no", true),
    ] {
        let mut args = vec!["--mode", mode, "--task", task, "--init", init];
        args.extend(["--episodes", "50", "--detector", "pixel"]);
        if after_miss {
            args.push("--sample-after-miss");
        }
        let stdout = eval_agent(agent, &args);
        let got = comparable(stdout.lines().last().expect("a JSON line"));
        let want = documented(file, mode, init, after_miss);
        assert_eq!(
            got, want,
            "the kept SH agent no longer gives its documented {file} line ({mode}, {init}; \
             success {} against {}): see this file's header for what to do",
            got["success_rate"], want["success_rate"]
        );
    }
}

/// The steps of one `eval --trace` file, as JSON.
fn trace_of(args: &[&str], trace: &std::path::Path) -> (serde_json::Value, Vec<serde_json::Value>) {
    let mut all = vec!["--episodes", "12", "--trace", trace.to_str().unwrap()];
    all.extend_from_slice(args);
    let stdout = eval_kept(&all);
    let line: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("a JSON line")).unwrap();
    let steps = std::fs::read_to_string(trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (line, steps)
}

/// The steps of one episode up to and including its first pick that did not
/// hold (all of them when none missed), without the fields naming the method.
fn until_first_miss(steps: &[serde_json::Value], episode: u64) -> Vec<serde_json::Value> {
    let mut out = Vec::new();
    for s in steps.iter().filter(|s| s["episode"] == episode) {
        let mut s = s.clone();
        s.as_object_mut().unwrap().remove("method");
        let missed = s["primitive"] == "pick" && s["attached"] == false;
        out.push(s);
        if missed {
            break;
        }
    }
    out
}

#[test]
fn sampling_after_a_miss_keeps_the_mode_until_the_first_miss_and_varies_the_retries() {
    let tmp = tempfile::tempdir().unwrap();
    let (mode, mode_steps) = trace_of(&["--detector", "pixel"], &tmp.path().join("mode.jsonl"));
    let (after, after_steps) = trace_of(
        &["--detector", "pixel", "--sample-after-miss"],
        &tmp.path().join("after.jsonl"),
    );
    assert_eq!(after["sample_after_miss"], true, "{after}");
    assert!(mode.get("sample_after_miss").is_none(), "{mode}");
    assert!(
        after["method"]
            .as_str()
            .unwrap()
            .ends_with("sampled after a missed pick"),
        "{after}"
    );
    // The mode of this agent misses and repeats itself; the measure is only
    // meaningful where it does.
    let retries = mode["grasps"]["retries"].as_u64().unwrap();
    assert!(
        retries > 0 && mode["grasps"]["retries_same_pixel"] == retries,
        "{mode}"
    );
    for k in 0..12 {
        assert_eq!(
            until_first_miss(&mode_steps, k),
            until_first_miss(&after_steps, k),
            "episode {k}: the two evaluations differ before the first missed pick"
        );
    }
    // A sampled retry lands elsewhere: none repeats its pixel.
    let g = &after["grasps"];
    assert!(g["retries"].as_u64().unwrap() > 0, "{after}");
    assert_eq!(g["retries_same_pixel"], 0, "{after}");
    let e = Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .args([
            "eval",
            "docs/results/lh-paper/hold-opening-seed0/agent",
            "--task",
            "lh",
        ])
        .args(["--mode", "cap", "--sample-after-miss", "--episodes", "1"])
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(!e.status.success());
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(err.contains("(not cap)"), "{err}");
}

/// `eval --policy` points a kept agent at an exploration policy of this
/// machine: the agent's config names its policy by the absolute path it had
/// where it was trained, which CaP cannot load elsewhere. With the flag CaP
/// runs with the given component (a relative path taken from the working
/// directory), and the JSON line names it; a component that is not there
/// is refused naming the path.
#[test]
fn eval_policy_points_a_kept_agent_at_a_policy_of_this_machine() {
    use explorllm_runtime::plugins_build::{artifact, ensure_built};
    ensure_built().expect("the plugins workspace builds");
    let abs = artifact("policy-scripted");
    let rel = abs
        .strip_prefix(repo())
        .expect("the plugins are built inside the repository");
    let agent = "docs/results/sh-research/hold01-instructed-seed1/agent";
    let flag = format!("wasm:{}", rel.display());
    let stdout = eval_agent(
        agent,
        &["--mode", "cap", "--episodes", "2", "--policy", &flag],
    );
    let line: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("a JSON line")).unwrap();
    assert_eq!(line["method"], "CaP", "{line}");
    assert_eq!(line["episodes"], 2, "{line}");
    assert_eq!(
        line["policy"],
        format!("wasm:{}", repo().join(rel).display()),
        "{line}"
    );
    let e = Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .args(["eval", agent, "--mode", "cap", "--episodes", "1"])
        .args(["--policy", "wasm:no/such/policy.wasm"])
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(!e.status.success());
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(
        err.contains("--policy") && err.contains("no/such/policy.wasm"),
        "{err}"
    );
}
