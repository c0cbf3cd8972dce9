//! The README's quick path end to end through the real CLI: generate and
//! select the offline LLM policies, train the short-horizon ExploRLLM agent
//! of `examples/sh-quick.toml` (rapier3d simulator, SAC with the paper's
//! network, the selected policy as a Wasm component) on a budget cut down
//! to fit a CI test, then evaluate it and the CaP baseline with the pixel
//! detector. Nothing here is mocked; only the step budget is smaller.

use std::path::PathBuf;

mod common;
use common::{explorllm, explorllm_refused, last_json, repo};

/// Copies the folder `from` to `to`, leaving out every entry `skip` names.
fn copy_tree(
    from: &std::path::Path,
    to: &std::path::Path,
    skip: &dyn Fn(&std::path::Path) -> bool,
) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        if skip(&p) {
            continue;
        }
        let dst = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_tree(&p, &dst, skip);
        } else {
            std::fs::copy(&p, &dst).unwrap();
        }
    }
}

#[test]
fn quick_example_generates_trains_and_evaluates() {
    let tmp = tempfile::tempdir().unwrap();
    let policies = tmp.path().join("policies");
    let policies_s = policies.to_str().unwrap();
    explorllm(&[
        "policies",
        "generate",
        "--task",
        "sh",
        "--candidates",
        "2",
        "--episodes",
        "4",
        "--out",
        policies_s,
    ]);
    let selected = policies.join("selected.wasm");
    assert!(selected.is_file(), "no selected policy in {policies_s}");

    // The quick example, with the budget cut so the test takes a minute.
    let text = std::fs::read_to_string(repo().join("examples/sh-quick.toml")).unwrap();
    let mut cfg: toml::Table = text.parse().unwrap();
    let set = |cfg: &mut toml::Table, table: &str, key: &str, v: toml::Value| {
        let mut t = cfg;
        for part in table.split('.') {
            t = t
                .get_mut(part)
                .and_then(|v| v.as_table_mut())
                .unwrap_or_else(|| panic!("sh-quick.toml has no [{table}]"));
        }
        assert!(t.contains_key(key), "sh-quick.toml has no {table}.{key}");
        t.insert(key.into(), v);
    };
    use toml::Value::{Array, Integer, String as S};
    set(&mut cfg, "train", "total_steps", Integer(240));
    set(&mut cfg, "train", "warmup_steps", Integer(60));
    set(&mut cfg, "train", "learning_starts", Integer(40));
    set(&mut cfg, "train", "log_every", Integer(60));
    set(&mut cfg, "train", "checkpoint_every", Integer(120));
    set(&mut cfg, "eval", "every", Integer(120));
    set(&mut cfg, "eval", "periodic_episodes", Integer(2));
    set(&mut cfg, "eval", "episodes", Integer(3));
    set(&mut cfg, "eval", "inits", Array(vec![S("no".into())]));
    set(&mut cfg, "algorithm.settings", "buffer_size", Integer(240));
    set(&mut cfg, "algorithm.settings", "batch_size", Integer(32));
    set(
        &mut cfg,
        "policy",
        "plugin",
        S(format!("wasm:{}", selected.display())),
    );
    let config = tmp.path().join("quick.toml");
    std::fs::write(&config, toml::to_string(&cfg).unwrap()).unwrap();
    let run = tmp.path().join("run");
    let (config_s, run_s) = (config.to_str().unwrap(), run.to_str().unwrap());

    explorllm(&["train", config_s, "--out", run_s, "--quiet"]);
    for f in [
        "metrics.csv",
        "episodes.csv",
        "eval.csv",
        "final.json",
        "done.json",
        "agent/export.json",
    ] {
        assert!(run.join(f).is_file(), "the run has no {f}");
    }
    let done: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("done.json")).unwrap()).unwrap();
    assert!(done["agent"].as_str().unwrap().ends_with("agent"), "{done}");
    // Two periodic evaluations (steps 120 and 240) were logged.
    let evals = std::fs::read_to_string(run.join("eval.csv")).unwrap();
    assert!(evals.lines().count() >= 3, "eval.csv:\n{evals}");
    // Algorithm 1 mixed exploration actions in after the warm-up.
    let episodes = std::fs::read_to_string(run.join("episodes.csv")).unwrap();
    let explored: u64 = episodes
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap().parse::<u64>().unwrap())
        .sum();
    assert!(explored > 0, "no exploration step after the warm-up");

    let trace = tmp.path().join("trace/ao.jsonl");
    let agent = last_json(&explorllm(&[
        "eval",
        run_s,
        "--init",
        "ao",
        "--episodes",
        "3",
        "--detector",
        "pixel",
        "--json",
        "--trace",
        trace.to_str().unwrap(),
    ]));
    assert_eq!(agent["mode"], "agent");
    assert_eq!(agent["episodes"], 3);
    assert_eq!(agent["train_step"], 240);
    let rate = agent["success_rate"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&rate));
    // The trace has one line per step taken, each naming what was evaluated.
    let steps: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let mean_steps = agent["mean_steps"].as_f64().unwrap();
    assert_eq!(
        steps.len() as f64,
        (mean_steps * 3.0).round(),
        "{mean_steps}"
    );
    for s in &steps {
        assert_eq!(s["init"], "ao");
        assert_eq!(s["checkpoint"], agent["checkpoint"]);
        assert!(s["label"].as_str().unwrap().contains(' '), "{s}");
        assert!(["pick", "place"].contains(&s["primitive"].as_str().unwrap()));
    }

    // Several checkpoints in one call (the run's final and its periodic one
    // at 120): one JSON line each, in order, saved for `report`.
    let step = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("step-")
        })
        .expect("a periodic checkpoint");
    let saved = tmp.path().join("evals/checkpoints.jsonl");
    let out = explorllm(&[
        "eval",
        run_s,
        step.to_str().unwrap(),
        "--episodes",
        "2",
        "--json",
        "--save",
        saved.to_str().unwrap(),
    ]);
    let printed: Vec<serde_json::Value> = out
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let file = std::fs::read_to_string(&saved).unwrap();
    let stored: Vec<serde_json::Value> = file
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(printed, stored);
    let steps: Vec<u64> = stored
        .iter()
        .map(|r| r["train_step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps.len(), 2, "{file}");
    assert_eq!(steps[0], 240);
    assert!((120..240).contains(&steps[1]), "{steps:?}");

    // The run's final and periodic checkpoints averaged into a new one,
    // which `eval` reads like any checkpoint, with the newest's loop state.
    let avg = tmp.path().join("avg-120-240");
    let avg_s = avg.to_str().unwrap();
    let a = last_json(&explorllm(&[
        "average",
        step.to_str().unwrap(),
        run_s,
        "--out",
        avg_s,
    ]));
    assert_eq!(a["sources"].as_array().unwrap().len(), 2, "{a}");
    assert!(a["base"].as_str().unwrap().ends_with("final"), "{a}");
    let recorded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(avg.join("average.json")).unwrap()).unwrap();
    assert_eq!(recorded, a);
    let averaged = last_json(&explorllm(&["eval", avg_s, "--episodes", "2", "--json"]));
    assert_eq!(averaged["train_step"], 240);
    assert!(
        averaged["checkpoint"]
            .as_str()
            .unwrap()
            .ends_with("avg-120-240"),
        "{averaged}"
    );
    let e = explorllm_refused(&["average", run_s, step.to_str().unwrap(), "--out", avg_s]);
    assert!(e.contains("exists already"), "{e}");
    let e = explorllm_refused(&[
        "average",
        run_s,
        step.to_str().unwrap(),
        "--out",
        tmp.path().join("final").to_str().unwrap(),
    ]);
    assert!(e.contains("may not be named"), "{e}");

    // An evaluation-only export of the run: much smaller, evaluated to the
    // same figures, refused as a start for training.
    let exported = tmp.path().join("agent-240");
    let exported_s = exported.to_str().unwrap();
    let x = last_json(&explorllm(&["export", run_s, "--out", exported_s]));
    assert_eq!(x["step"], 240, "{x}");
    assert!(
        x["bytes"].as_u64().unwrap() * 2 < x["source_bytes"].as_u64().unwrap(),
        "{x}"
    );
    let on = |dir: &str| {
        let mut r = last_json(&explorllm(&[
            "eval",
            dir,
            "--init",
            "ao",
            "--episodes",
            "3",
            "--detector",
            "pixel",
            "--json",
        ]));
        r.as_object_mut().unwrap().remove("checkpoint");
        r.as_object_mut().unwrap().remove("wall_s");
        r
    };
    let (a, b) = (on(run_s), on(exported_s));
    assert_eq!(a, b, "the exported agent acts as the run's final one");
    // The run's own export (RUN/agent) is the same agent, and `eval RUN`
    // reads it once the checkpoints are gone (here: a copy of the run
    // without them).
    let kept = run.join("agent");
    assert_eq!(
        on(kept.to_str().unwrap()),
        a,
        "RUN/agent acts as the run's final agent"
    );
    let pruned = tmp.path().join("run-pruned");
    copy_tree(&run, &pruned, &|p| p.ends_with("checkpoints"));
    assert!(!pruned.join("checkpoints").exists());
    assert_eq!(
        on(pruned.to_str().unwrap()),
        a,
        "eval RUN falls back to RUN/agent"
    );
    let e = explorllm_refused(&[
        "train",
        config_s,
        "--out",
        tmp.path().join("forked").to_str().unwrap(),
        "--fork-from",
        exported_s,
        "--quiet",
    ]);
    assert!(e.contains("exported checkpoint"), "{e}");
    let e = explorllm_refused(&["export", run_s, "--out", exported_s]);
    assert!(e.contains("exists already"), "{e}");
    // An average whose base is an export has no buffer either: marked too.
    let avg_x = tmp.path().join("avg-exports");
    explorllm(&[
        "average",
        exported_s,
        kept.to_str().unwrap(),
        "--out",
        avg_x.to_str().unwrap(),
    ]);
    assert!(
        avg_x.join("export.json").is_file(),
        "average of exports unmarked"
    );
    assert!(
        !avg.join("export.json").exists(),
        "average of checkpoints marked"
    );

    // The critic's Q over the pick residual, drawn for two scenes.
    let qdir = tmp.path().join("qmap");
    let q = last_json(&explorllm(&[
        "qmap",
        run_s,
        "--episodes",
        "2",
        "--grid",
        "7",
        "--out",
        qdir.to_str().unwrap(),
    ]));
    assert_eq!(q["train_step"], 240);
    assert_eq!(q["scenes"], 2);
    assert_eq!(q["grasp_source"], "simulator");
    let lines = std::fs::read_to_string(qdir.join("qmap.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 2, "{lines}");
    for l in lines.lines() {
        let scene: serde_json::Value = serde_json::from_str(l).unwrap();
        let png = PathBuf::from(scene["png"].as_str().unwrap());
        let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert_eq!(&bytes[1..4], b"PNG", "{} is not a PNG", png.display());
        let (best, worst) = (
            scene["q_best"].as_f64().unwrap(),
            scene["q_worst"].as_f64().unwrap(),
        );
        let at_mode = scene["q_mode"].as_f64().unwrap();
        assert!(worst <= best && at_mode.is_finite(), "{scene}");
        // The local best lies within --local-px (3) of the mode, or is the
        // grid point nearest to it (7 points: 4.67 px apart).
        let xy = |k: &str| {
            let v = scene[k].as_array().unwrap();
            (v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
        };
        let ((mx, my), (lx, ly)) = (xy("mode_px"), xy("local_best_px"));
        assert!((mx - lx).hypot(my - ly) <= 3.4, "{scene}");
        assert!(scene["local_best_graspable"].is_boolean(), "{scene}");
        let f = scene["local_graspable_fraction"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&f), "{scene}");
    }
    let in_letters: u64 = q["per_letter"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["scenes"].as_u64().unwrap())
        .sum();
    assert_eq!(in_letters, q["right_picks"].as_u64().unwrap());

    // The scenes after a good place, on the long task: every step the actor
    // takes is replayed on the grasp oracle's twin (a divergence is an
    // error), and episodes that never place are counted as skipped.
    let later = tmp.path().join("qmap-later");
    let q = last_json(&explorllm(&[
        "qmap",
        run_s,
        "--task",
        "lh",
        "--episodes",
        "3",
        "--grid",
        "5",
        "--after-places",
        "1",
        "--out",
        later.to_str().unwrap(),
    ]));
    assert_eq!(q["after_places"], 1);
    assert_eq!(
        q["scenes"].as_u64().unwrap() + q["skipped"].as_u64().unwrap(),
        3,
        "{q}"
    );
    let lines = std::fs::read_to_string(later.join("qmap.jsonl")).unwrap();
    assert_eq!(lines.lines().count() as u64, q["scenes"].as_u64().unwrap());
    for l in lines.lines() {
        let scene: serde_json::Value = serde_json::from_str(l).unwrap();
        // At least a pick and a place come before the probed scene.
        assert!(scene["step"].as_u64().unwrap() >= 2, "{scene}");
    }

    // The residual chosen by the critic over the same grid, marked as such.
    let by_critic = last_json(&explorllm(&[
        "eval",
        run_s,
        "--episodes",
        "2",
        "--critic-grid",
        "7",
        "--json",
    ]));
    assert_eq!(by_critic["critic_grid"], 7);
    assert!(
        by_critic["method"]
            .as_str()
            .unwrap()
            .contains("critic residual"),
        "{by_critic}"
    );
    assert_eq!(by_critic["episodes"], 2);
    assert!(agent["critic_grid"].is_null(), "{agent}");
    let e = explorllm_refused(&["eval", run_s, "--critic-grid", "6", "--episodes", "1"]);
    assert!(e.contains("odd"), "{e}");
    let e = explorllm_refused(&[
        "eval",
        run_s,
        "--critic-grid",
        "7",
        "--stochastic",
        "--episodes",
        "1",
    ]);
    assert!(e.contains("--stochastic"), "{e}");
    // The critic among the actor's own samples, marked as such too.
    let by_samples = last_json(&explorllm(&[
        "eval",
        run_s,
        "--episodes",
        "2",
        "--critic-samples",
        "8",
        "--json",
    ]));
    assert_eq!(by_samples["critic_samples"], 8);
    assert!(
        by_samples["method"]
            .as_str()
            .unwrap()
            .contains("critic over 8 actor samples"),
        "{by_samples}"
    );
    assert!(agent.get("critic_samples").is_none(), "{agent}");
    let e = explorllm_refused(&[
        "eval",
        run_s,
        "--critic-samples",
        "8",
        "--critic-grid",
        "7",
        "--episodes",
        "1",
    ]);
    assert!(e.contains("cannot be used with"), "{e}");

    let cap_eval = |extra: &[&str]| {
        let mut a = vec![
            "eval",
            config_s,
            "--mode",
            "cap",
            "--episodes",
            "3",
            "--json",
        ];
        a.extend_from_slice(extra);
        last_json(&explorllm(&a))
    };
    let cap = cap_eval(&[]);
    assert_eq!(cap["mode"], "cap");
    assert!(cap["success_rate"].as_f64().unwrap() > 0.0, "{cap}");
    assert!(cap.get("sim_settings").is_none(), "{cap}");
    // Simulator settings for one evaluation reach the simulator: the same
    // CaP episodes with a success radius of 0.1 mm succeed in none, and the
    // JSON line says what was set. An unknown key is refused by name.
    let strict = cap_eval(&["--sim-settings", "sh_success_radius_m = 0.0001"]);
    assert_eq!(strict["success_rate"], 0.0, "{strict}");
    assert_eq!(strict["sim_settings"]["sh_success_radius_m"], 0.0001);
    let e = explorllm_refused(&[
        "eval",
        config_s,
        "--mode",
        "cap",
        "--episodes",
        "1",
        "--sim-settings",
        "camera_noise = 1.0",
    ]);
    assert!(e.contains("camera_noise"), "{e}");
    assert!(e.contains("--sim-settings (setting camera_noise"), "{e}");

    // The finished run, continued to 300 steps with its own config.
    let own = run.join("config.toml");
    let longer = last_json(&explorllm(&[
        "train",
        own.to_str().unwrap(),
        "--out",
        run_s,
        "--extend-to",
        "300",
        "--quiet",
    ]));
    assert_eq!(longer["steps"], 300, "{longer}");
    assert_eq!(longer["final_eval"][0]["train_step"], 300);
    assert!(run.join("extended/final-240.json").is_file());
    assert!(run.join("extended/agent-240/export.json").is_file());
    let agent300: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("agent/export.json")).unwrap())
            .unwrap();
    assert_eq!(agent300["step"], 300, "{agent300}");
    let e = explorllm_refused(&[
        "train",
        config_s,
        "--out",
        run_s,
        "--extend-to",
        "280",
        "--quiet",
    ]);
    assert!(e.contains("not above the run's 300 steps"), "{e}");
}

/// `grasp-fit` on the quick config: labelled picks into the real SAC,
/// a curve with one point per `--every`, a falling critic loss, and
/// held-out counts that add up. A learner that is not the built-in SAC is
/// refused by name.
#[test]
fn grasp_fit_fits_the_critic_to_the_suction_rule() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("grasp-fit");
    let rep = last_json(&explorllm(&[
        "grasp-fit",
        "examples/sh-quick.toml",
        "--scenes",
        "24",
        "--residuals",
        "8",
        "--updates",
        "120",
        "--every",
        "60",
        "--test-scenes",
        "6",
        "--grid",
        "9",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    assert_eq!(rep["grasp_source"], "simulator", "{rep}");
    let picks = rep["picks"].as_u64().unwrap();
    let held = rep["picks_held"].as_u64().unwrap();
    // Eight picks per scene whose letter was detected.
    assert!(
        picks > 0 && picks <= 24 * 8 && picks.is_multiple_of(8),
        "{rep}"
    );
    assert!(
        held > 0 && held < picks,
        "random residuals both hold and miss: {rep}"
    );
    let curve = std::fs::read_to_string(out.join("curve.jsonl")).unwrap();
    let points: Vec<serde_json::Value> = curve
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(points.len(), 2, "{curve}");
    assert_eq!(points[1]["updates"], 120);
    let loss = |p: &serde_json::Value| p["critic_loss"].as_f64().unwrap();
    assert!(
        loss(&points[1]) < loss(&points[0]),
        "the critic loss falls: {curve}"
    );
    let last = &rep["last"];
    let by_letter: u64 = last["per_letter"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["scenes"].as_u64().unwrap())
        .sum();
    assert_eq!(by_letter, last["all"]["scenes"].as_u64().unwrap());
    assert!(by_letter > 0 && by_letter <= 6, "{rep}");
    for k in [
        "chance",
        "best_holds",
        "mode_holds",
        "local_best_holds",
        "local_chance",
        "accuracy",
    ] {
        let v = last["all"][k].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&v), "{k} = {v}");
    }
    let chance = last["all"]["chance"].as_f64().unwrap();
    assert!(chance > 0.0 && chance < 1.0, "{rep}");
    let png = std::fs::read(out.join("curve.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(out.join("summary.json").is_file());

    let e = explorllm_refused(&["grasp-fit", "examples/toy-quick.toml", "--quiet"]);
    assert!(e.contains("built-in SAC"), "{e}");
    let e = explorllm_refused(&[
        "grasp-fit",
        "examples/sh-quick.toml",
        "--spread-px",
        "0",
        "--quiet",
    ]);
    assert!(e.contains("--spread-px must be a positive"), "{e}");
    let e = explorllm_refused(&["grasp-fit", "examples/sh-quick.toml", "--centre", "crop"]);
    assert!(e.contains("--spread-px"), "a centre needs a spread: {e}");
}
