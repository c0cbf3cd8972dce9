//! A small ε × seed sweep on the toy plugins, its report, and the Slurm files.

use std::path::Path;

use explorllm::sweep::{load_plan, parse_eps, parse_seeds, plan, run_local, write_slurm};
use explorllm::{ExperimentConfig, Registry};

const BASE: &str = r#"
name = "toy-sweep"
[task]
task = "sh"
[train]
total_steps = 800
warmup_steps = 200
epsilon = 0.2
log_every = 100
checkpoint_every = 200
window = 30
[eval]
every = 200
periodic_episodes = 8
episodes = 10
inits = ["no", "ao"]
[sim]
plugin = "builtin:toy-tabletop"
[detector]
plugin = "builtin:toy-ground-truth"
[policy]
plugin = "builtin:toy-rule"
[algorithm]
plugin = "builtin:toy-tabular"
"#;

#[test]
fn sweep_runs_skips_finished_runs_and_reports() -> anyhow::Result<()> {
    let t = tempfile::tempdir()?;
    let dir = t.path();
    let base = ExperimentConfig::parse(BASE, Path::new("<test>"))?;
    let p = plan(
        &base,
        &parse_eps("0,0.5").unwrap(),
        &parse_seeds("0..2").unwrap(),
        dir,
        true,
    )?;
    assert_eq!(p.runs.len(), 4);
    // Each seed's ε = 0.5 run starts from the warm-up of its ε = 0 run.
    for r in &p.runs {
        let donor = (r.epsilon == 0.5)
            .then(|| std::path::PathBuf::from(format!("runs/eps0.00-seed{}", r.seed)));
        assert_eq!(r.warmup_from, donor, "{r:?}");
    }
    let reg = Registry::with_builtins();
    // Every periodic checkpoint kept (`sweep --keep-checkpoints 0`): three
    // per run, one more than the default keeps.
    let mut p = p;
    p.keep_checkpoints = Some(0);
    let results = run_local(dir, &p, &reg, 2, &|_, _, _, _| {});
    for (r, res) in &results {
        let s = res
            .as_ref()
            .map_err(|e| anyhow::anyhow!("{}: {e}", r.dir.display()))?;
        assert_eq!(s.steps, 800);
        let run = dir.join(&r.dir);
        let steps = std::fs::read_dir(run.join("checkpoints"))?
            .filter(|e| {
                e.as_ref()
                    .is_ok_and(|e| e.file_name().to_string_lossy().starts_with("step-"))
            })
            .count();
        assert_eq!(steps, 3, "{run:?}");
        if r.epsilon == 0.0 {
            assert!(run.join("checkpoints/warmup/loop.json").exists(), "{run:?}");
        } else {
            let note: serde_json::Value =
                serde_json::from_slice(&std::fs::read(run.join("fork.json"))?)?;
            let step = note["step"].as_u64().unwrap();
            assert!(step <= 200 && step > 200 - 10, "forked at {step}");
        }
    }
    // Re-planning the same sweep is allowed; running it again skips every run.
    let p2 = plan(&base, &p.eps, &p.seeds, dir, true)?;
    assert_eq!(p2, load_plan(dir)?);
    let t0 = std::time::Instant::now();
    for (_, res) in run_local(dir, &p2, &reg, 1, &|_, _, _, _| {}) {
        assert!(res.is_ok());
    }
    assert!(
        t0.elapsed().as_secs_f64() < 2.0,
        "finished runs are skipped"
    );

    // An evaluation report of a baseline, as `explorllm eval --save` would write it.
    std::fs::create_dir_all(dir.join("evals"))?;
    let mut cap = results[0].1.as_ref().unwrap().final_eval[0].clone();
    cap.method = "CaP".into();
    std::fs::write(
        dir.join("evals/cap.jsonl"),
        serde_json::to_string(&cap)? + "\n",
    )?;

    // An agent evaluated with sampled actions gets its own row; the same
    // agent's mode evaluation is already in its run and is not counted twice.
    let mode = results[0].1.as_ref().unwrap().final_eval[0].clone();
    let mut sampled = mode.clone();
    sampled.stochastic = true;
    std::fs::write(
        dir.join("evals/agent.jsonl"),
        serde_json::to_string(&mode)? + "\n" + &serde_json::to_string(&sampled)? + "\n",
    )?;

    // The kept checkpoints of the ε = 0.5 seed-0 run, evaluated as `explorllm
    // eval RUN/checkpoints/step-N --save SWEEP/evals/checkpoints.jsonl` would;
    // a sampled evaluation of one is another protocol and must not count.
    let run05 = p
        .runs
        .iter()
        .find(|r| r.epsilon == 0.5 && r.seed == 0)
        .unwrap();
    let mut ckpts: Vec<_> = std::fs::read_dir(dir.join(&run05.dir).join("checkpoints"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("step-")
        })
        .collect();
    ckpts.sort();
    assert!(ckpts.len() >= 2, "{ckpts:?}");
    let mut req = explorllm::eval::EvalRequest {
        method: explorllm::eval::Method::Agent,
        task: explorllm::config::TaskName::Sh,
        init: explorllm::config::InitName::No,
        colors: explorllm::config::SplitName::Seen,
        letters: explorllm::config::SplitName::Seen,
        episodes: 10,
        detector: explorllm::eval::DetectorChoice::Gt,
        seed: 0,
        max_steps: None,
        stochastic: false,
        sample_after_miss: false,
        critic_grid: None,
        critic_samples: None,
        sim_settings: toml::Table::new(),
        policy: None,
    };
    let mut lines = String::new();
    let mut expected = Vec::new();
    for c in &ckpts {
        let e =
            explorllm::eval::eval_request(explorllm::eval::EvalSource::Checkpoint(c), &reg, &req)?;
        let step = e.train_step.unwrap();
        assert!(step < 800, "{step}");
        expected.push(((step / 200) * 200, e.success_rate));
        lines += &(serde_json::to_string(&e)? + "\n");
    }
    req.stochastic = true;
    let mut e = explorllm::eval::eval_request(
        explorllm::eval::EvalSource::Checkpoint(&ckpts[0]),
        &reg,
        &req,
    )?;
    e.success_rate = -1.0;
    lines += &(serde_json::to_string(&e)? + "\n");
    std::fs::write(dir.join("evals/checkpoints.jsonl"), lines)?;

    let rep = explorllm::report::report(dir)?;
    assert_eq!(rep.runs, (4, 4));
    // Checkpoint success: only ε = 0.5 has evaluated checkpoints. Each
    // checkpoint is a column of its own, seed 0's value alone; the final
    // column holds both seeds' final evaluations.
    assert_eq!(rep.checkpoints.len(), 1, "{:?}", rep.checkpoints);
    let row = &rep.checkpoints[0];
    assert_eq!(row.label, "50");
    for (col, v) in &expected {
        let c = &row.cells[&format!("SH-NO @ {col}")];
        assert_eq!((c.n, c.mean), (1, *v), "{col}: {c:?}");
    }
    assert_eq!(row.cells["SH-NO @ 800"].n, 2);
    assert_eq!(row.cells["SH-AO @ 800"].n, 2);
    assert_eq!(
        row.cells.len(),
        expected.len() + 2,
        "{:?}",
        row.cells.keys()
    );
    // The evaluation curve pairs the seeds' k-th evaluations even where they
    // fell on different steps (each waits for an episode boundary).
    for eps in [0.0, 0.5] {
        let runs = p
            .runs
            .iter()
            .filter(|r| r.epsilon == eps)
            .map(|r| explorllm::report::load_run(&dir.join(&r.dir)))
            .collect::<Result<Vec<_>, _>>()?;
        let group: Vec<_> = runs.iter().collect();
        let curve = explorllm::report::eval_curve(&group);
        println!("ε = {eps}: {curve:?}");
        assert_eq!(curve.len(), runs[0].evals.len(), "{curve:?}");
        assert!(curve.iter().all(|c| c.3 == 2), "{curve:?}");
    }
    assert_eq!(rep.table1.len(), 4, "two ε rows, CaP and the sampled agent");
    assert!(
        rep.table1
            .iter()
            .any(|r| r.label == format!("{}, sampled actions", mode.method)),
        "{:?}",
        rep.table1.iter().map(|r| &r.label).collect::<Vec<_>>()
    );
    assert_eq!(rep.table1[0].cells["success SH-NO"].n, 2);
    assert!(rep.table1[0].cells.contains_key("success SH-AO"));
    assert_eq!(rep.table2.len(), 3);
    for f in [
        "report.md",
        "report.json",
        "curves_return.png",
        "curves_eval_success.png",
        "curves_checkpoint_sh-no.png",
    ] {
        assert!(dir.join("report").join(f).exists(), "{f}");
    }
    let md = std::fs::read_to_string(dir.join("report/report.md"))?;
    assert!(
        md.contains("ExploRLLM (50%)")
            && md.contains("| CaP |")
            && md.contains("Success of the kept checkpoints"),
        "{md}"
    );

    // Table 3: an agent driven by the planner on the LH task, one row per
    // initialisation, the splits as columns; its seen evaluations are also
    // the LH columns of a Table 1 row.
    let agent_dir = dir.join(&run05.dir);
    let mut planner = String::new();
    for (init, colors) in [
        (
            explorllm::config::InitName::No,
            explorllm::config::SplitName::Seen,
        ),
        (
            explorllm::config::InitName::No,
            explorllm::config::SplitName::Unseen,
        ),
        (
            explorllm::config::InitName::Ao,
            explorllm::config::SplitName::Seen,
        ),
    ] {
        let r = explorllm::eval::EvalRequest {
            method: explorllm::eval::Method::Socratic,
            task: explorllm::config::TaskName::Lh,
            init,
            colors,
            episodes: 4,
            stochastic: false,
            sample_after_miss: false,
            ..req.clone()
        };
        let e = explorllm::eval::eval_request(
            explorllm::eval::EvalSource::Checkpoint(&agent_dir),
            &reg,
            &r,
        )?;
        planner += &(serde_json::to_string(&e)? + "\n");
    }
    std::fs::write(dir.join("evals/planner.jsonl"), planner)?;
    let rep = explorllm::report::report(dir)?;
    let labels: Vec<&str> = rep.table3.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(labels.len(), 2, "{labels:?}");
    assert!(labels[0].starts_with("Socratic") && labels[0].ends_with(", AO"));
    assert_eq!(labels[1], "Socratic Models + ExploRLLM (50%), NO");
    let cols = |i: usize| rep.table3[i].cells.keys().cloned().collect::<Vec<_>>();
    assert_eq!(cols(0), ["Seen"]);
    assert_eq!(cols(1), ["Seen", "Unseen Color"]);
    assert!(rep.table3[1].cells.values().all(|c| c.n == 1));
    let row = rep
        .table1
        .iter()
        .find(|r| r.label.starts_with("Socratic"))
        .expect("a Table 1 row for the planner");
    assert_eq!(
        row.cells["success LH-NO"].n, 1,
        "the unseen split is not in Table 1"
    );
    assert!(row.cells.contains_key("success LH-AO"));

    // A run without its final evaluation (unfinished) is left out of Table 2.
    std::fs::remove_file(dir.join(&p.runs[0].dir).join("final.json"))?;
    let rep = explorllm::report::report(dir)?;
    assert_eq!(rep.runs, (4, 3));
    assert_eq!(rep.table2[0].cells["training return"].n, 1);
    assert_eq!(rep.table2[1].cells["training return"].n, 2);

    let f = write_slurm(dir, &p, &dir.join("slurm"), "explorllm", false)?;
    let m = std::fs::read_to_string(&f.manifest)?;
    assert_eq!(m.lines().filter(|l| !l.starts_with('#')).count(), 4);
    assert!(m.contains("--resume") && !m.contains("--fork-from"));
    assert!(
        m.lines()
            .filter(|l| !l.starts_with('#'))
            .all(|l| l.contains(" --keep-checkpoints 0 ")),
        "{m}"
    );
    let s = std::fs::read_to_string(&f.script)?;
    assert!(s.contains("#SBATCH --array=0-3"));
    assert!(f.warmups.is_none());
    assert!(std::fs::read_to_string(&f.submit)?.contains("sbatch sweep.sbatch"));
    // Shared warm-ups: one task per seed first, then every run forks from its seed's.
    let f = write_slurm(dir, &p, &dir.join("slurm-shared"), "explorllm", true)?;
    let (wm, ws) = f.warmups.clone().expect("warm-ups are shared");
    let w = std::fs::read_to_string(wm)?;
    let w: Vec<&str> = w.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(
        w.iter()
            .all(|l| l.contains("--keep-warmup --stop-after-warmup"))
    );
    assert!(std::fs::read_to_string(ws)?.contains("#SBATCH --array=0-1"));
    let m = std::fs::read_to_string(&f.manifest)?;
    for l in m.lines().filter(|l| !l.starts_with('#')) {
        let seed = l.split('\t').nth(2).unwrap();
        assert!(
            l.contains(&format!("warmups/seed{seed}/checkpoints/warmup")),
            "{l}"
        );
    }
    let sub = std::fs::read_to_string(&f.submit)?;
    assert!(sub.contains("--dependency=afterok:"), "{sub}");
    for script in [&f.script, &f.warmups.as_ref().unwrap().1, &f.submit] {
        let out = std::process::Command::new("bash")
            .arg("-n")
            .arg(script)
            .output()?;
        assert!(
            out.status.success(),
            "{}: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(())
}

#[test]
fn a_replanned_sweep_shares_the_warmup_of_a_run_that_can_still_keep_it() -> anyhow::Result<()> {
    let t = tempfile::tempdir()?;
    let dir = t.path();
    let base = ExperimentConfig::parse(BASE, Path::new("<test>"))?;
    let eps = parse_eps("0,0.5,0.9").unwrap();
    let p = plan(&base, &eps, &[3], dir, true)?;
    let first = std::path::PathBuf::from("runs/eps0.00-seed3");
    assert_eq!(p.runs[0].warmup_from, None);
    assert!(
        p.runs[1..]
            .iter()
            .all(|r| r.warmup_from.as_ref() == Some(&first))
    );
    // ε = 0 was trained on its own, without keeping its warm-up: ε = 0.5,
    // not yet started, becomes the donor of ε = 0.9.
    let reg = Registry::with_builtins();
    let run0 = dir.join(&first);
    explorllm::train::train(
        &ExperimentConfig::load(&run0.join("config.toml"))?,
        &reg,
        &run0,
        &explorllm::train::TrainOptions::default(),
        &mut explorllm::train::Quiet,
    )?;
    let p = plan(&base, &eps, &[3], dir, true)?;
    let second = std::path::PathBuf::from("runs/eps0.50-seed3");
    let from: Vec<_> = p.runs.iter().map(|r| r.warmup_from.clone()).collect();
    assert_eq!(from, vec![None, None, Some(second)]);
    // Without sharing, no run names a donor.
    let p = plan(&base, &eps, &[3], dir, false)?;
    assert!(p.runs.iter().all(|r| r.warmup_from.is_none()));
    Ok(())
}
