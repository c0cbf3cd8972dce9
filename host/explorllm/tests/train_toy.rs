//! End to end on the toy plugins: training with Algorithm 1, evaluation,
//! exact resume after an interruption, and config refusals.

use std::path::{Path, PathBuf};

use explorllm::eval::{DetectorChoice, EvalRequest, EvalSource, Method, eval_request};
use explorllm::train::{Quiet, TrainOptions, train};
use explorllm::{ExperimentConfig, Registry};

fn config(epsilon: f64, total: u64, seed: u64) -> ExperimentConfig {
    ExperimentConfig::parse(&config_text(epsilon, total, seed), Path::new("<test>")).unwrap()
}

fn config_text(epsilon: f64, total: u64, seed: u64) -> String {
    format!(
        r#"
name = "toy-test"
[task]
task = "sh"
[train]
seed = {seed}
total_steps = {total}
warmup_steps = 300
epsilon = {epsilon}
learning_starts = 100
log_every = 100
checkpoint_every = 400
window = 50
[eval]
every = 500
periodic_episodes = 10
episodes = 30
inits = ["no"]
[sim]
plugin = "builtin:toy-tabletop"
[detector]
plugin = "builtin:toy-ground-truth"
episode_seed_key = "seed"
[detector.settings]
noise_px = 2.0
[policy]
plugin = "builtin:toy-rule"
[policy.settings]
pick_map = "centre"
[algorithm]
plugin = "builtin:toy-tabular"
[algorithm.settings]
explore = 0.1
residual_sigma = 0.25
"#
    )
}

#[test]
fn trains_evaluates_and_beats_plain_rl() -> anyhow::Result<()> {
    let reg = Registry::with_builtins();
    let t = tempfile::tempdir()?;
    let with = train(
        &config(0.2, 2000, 1),
        &reg,
        &t.path().join("eps02"),
        &TrainOptions::default(),
        &mut Quiet,
    )?;
    let without = train(
        &config(0.0, 2000, 1),
        &reg,
        &t.path().join("eps0"),
        &TrainOptions::default(),
        &mut Quiet,
    )?;
    assert_eq!(with.steps, 2000);
    assert_eq!(without.counts.explorer, 0, "epsilon = 0 is plain RL");
    // After the 300-step warm-up, about 20 % of the remaining 1700 steps explore.
    let frac = with.counts.explorer as f64 / 1700.0;
    assert!((0.15..0.25).contains(&frac), "explore fraction {frac}");
    for f in [
        "episodes.csv",
        "metrics.csv",
        "eval.csv",
        "final.json",
        "done.json",
        "config.toml",
    ] {
        assert!(t.path().join("eps02").join(f).exists(), "{f} missing");
    }
    let s_with = with.final_eval[0].success_rate;
    let s_without = without.final_eval[0].success_rate;
    println!("success eps 0.2: {s_with}, eps 0: {s_without}");
    assert!(s_with >= 0.8, "eps 0.2 success {s_with}");
    assert!(s_with > s_without, "{s_with} vs {s_without}");

    // The same harness evaluates the checkpoint, and CaP from the config alone.
    let req = EvalRequest {
        method: Method::Agent,
        task: explorllm::config::TaskName::Sh,
        init: explorllm::config::InitName::No,
        colors: explorllm::config::SplitName::Seen,
        letters: explorllm::config::SplitName::Seen,
        episodes: 30,
        detector: DetectorChoice::Gt,
        seed: 0,
        max_steps: None,
        stochastic: false,
        sample_after_miss: false,
        critic_grid: None,
        critic_samples: None,
        sim_settings: toml::Table::new(),
        policy: None,
    };
    let rep = eval_request(EvalSource::Checkpoint(&t.path().join("eps02")), &reg, &req)?;
    assert_eq!(
        rep.success_rate, s_with,
        "eval CHECKPOINT reproduces the final evaluation"
    );
    // The per-letter split covers every episode and adds up to the total.
    let n: u32 = rep.per_letter.iter().map(|l| l.episodes).sum();
    assert_eq!(n, 30, "{:?}", rep.per_letter);
    let ok: f64 = rep
        .per_letter
        .iter()
        .map(|l| l.success_rate * f64::from(l.episodes))
        .sum();
    assert!((ok / 30.0 - rep.success_rate).abs() < 1e-9);
    assert!(!rep.stochastic);
    // Sampled actions are marked as such and are reproducible from the checkpoint.
    let sampled = EvalRequest {
        stochastic: true,
        ..req.clone()
    };
    let s1 = eval_request(
        EvalSource::Checkpoint(&t.path().join("eps02")),
        &reg,
        &sampled,
    )?;
    let s2 = eval_request(
        EvalSource::Checkpoint(&t.path().join("eps02")),
        &reg,
        &sampled,
    )?;
    assert!(s1.stochastic && s1.markdown().contains("(sampled)"));
    assert_eq!(s1.success_rate, s2.success_rate);
    assert_eq!(s1.mean_return, s2.mean_return);
    std::fs::write(t.path().join("cap.toml"), config(0.2, 400, 0).to_toml())?;
    let cap = eval_request(
        EvalSource::Config(&t.path().join("cap.toml")),
        &reg,
        &EvalRequest {
            method: Method::Cap,
            ..req.clone()
        },
    )?;
    println!("CaP success {}", cap.success_rate);
    assert!(
        cap.success_rate > 0.3 && cap.success_rate < 1.0,
        "{}",
        cap.success_rate
    );
    // Baselines on the long-horizon task with the SH agent.
    let lh = EvalRequest {
        task: explorllm::config::TaskName::Lh,
        episodes: 10,
        ..req.clone()
    };
    for m in [Method::Socratic, Method::InnerMonologue] {
        let r = eval_request(
            EvalSource::Checkpoint(&t.path().join("eps02")),
            &reg,
            &EvalRequest {
                method: m,
                ..lh.clone()
            },
        )?;
        println!("{:?} LH success {}", m, r.success_rate);
        assert!(r.mean_steps > 0.0);
    }
    assert!(
        eval_request(
            EvalSource::Checkpoint(&t.path().join("eps02")),
            &reg,
            &EvalRequest {
                method: Method::Socratic,
                ..req.clone()
            }
        )
        .is_err()
    );
    Ok(())
}

/// Resumes the run in `dir` with its config `cfg` (`--resume`).
fn resume(cfg: &ExperimentConfig, dir: &Path) -> explorllm::Result<explorllm::train::TrainSummary> {
    let opts = TrainOptions {
        resume: true,
        ..TrainOptions::default()
    };
    train(cfg, &Registry::with_builtins(), dir, &opts, &mut Quiet)
}

/// Trains `cfg` uninterrupted into `dir/straight`, and into `dir/killed`
/// stopped abruptly at `stop` steps (as a kill would).
fn straight_and_killed(
    cfg: &ExperimentConfig,
    dir: &Path,
    stop: u64,
) -> anyhow::Result<(std::path::PathBuf, std::path::PathBuf)> {
    let reg = Registry::with_builtins();
    let (a, b) = (dir.join("straight"), dir.join("killed"));
    train(cfg, &reg, &a, &TrainOptions::default(), &mut Quiet)?;
    let opts = TrainOptions {
        stop_at: Some(stop),
        ..TrainOptions::default()
    };
    assert!(train(cfg, &reg, &b, &opts, &mut Quiet)?.interrupted);
    Ok((a, b))
}

#[test]
fn resume_after_interruption_continues_the_same_run() -> anyhow::Result<()> {
    let reg = Registry::with_builtins();
    let t = tempfile::tempdir()?;
    let cfg = config(0.3, 1500, 7);
    let (a, b) = straight_and_killed(&cfg, t.path(), 1010)?;
    // Without --resume an existing run is refused.
    assert!(train(&cfg, &reg, &b, &TrainOptions::default(), &mut Quiet).is_err());
    // The checkpoint's config as an older build, without a key added since,
    // would have written it: the same run, so it resumes. (Its value here is
    // the default.)
    let latest = explorllm::checkpoint::latest(&b.join("checkpoints")).unwrap();
    let stored = latest.join(explorllm::checkpoint::CONFIG_FILE);
    let text = std::fs::read_to_string(&stored)?;
    assert!(text.contains("\nlearning_starts = 100\n"), "{text}");
    std::fs::write(
        &stored,
        format!(
            "# written by an older build\n{}",
            text.replace("\nlearning_starts = 100\n", "\n")
        ),
    )?;
    // One with another value is another run and is refused.
    let mut other = cfg.clone();
    other.train.learning_starts = 101;
    let refused = train(
        &other,
        &reg,
        &b,
        &TrainOptions {
            resume: true,
            ..TrainOptions::default()
        },
        &mut Quiet,
    );
    assert!(
        refused
            .as_ref()
            .is_err_and(|e| e.to_string().contains("another config")),
        "{refused:?}"
    );
    let resumed = resume(&cfg, &b)?;
    assert_eq!(resumed.steps, 1500);
    // The same files as the run never interrupted; metrics.csv has every
    // logged step exactly once.
    assert_same_run(&a, &b);
    // A finished run resumed again is skipped.
    let again = resume(&cfg, &b)?;
    assert_eq!(again.steps, 1500);
    Ok(())
}

/// The files of two runs that must be equal, wall times and paths aside.
#[test]
fn a_resumed_run_may_checkpoint_more_often_and_stays_the_same_run() -> anyhow::Result<()> {
    let reg = Registry::with_builtins();
    let t = tempfile::tempdir()?;
    let cfg = config(0.3, 1500, 9);
    let (a, b) = straight_and_killed(&cfg, t.path(), 900)?;
    train(
        &cfg,
        &reg,
        &b,
        &TrainOptions {
            resume: true,
            checkpoint_every: Some(100),
            keep_checkpoints: Some(0),
            ..TrainOptions::default()
        },
        &mut Quiet,
    )?;
    assert_same_run(&a, &b);
    // The config's period (400) up to the stop, then one per 100 steps
    // (at the first episode boundary past each multiple).
    let mut steps: Vec<u64> = std::fs::read_dir(b.join("checkpoints"))?
        .filter_map(|e| {
            let n = e.ok()?.file_name().to_string_lossy().to_string();
            n.strip_prefix("step-").map(|s| s.parse().unwrap())
        })
        .collect();
    steps.sort();
    let (before, after): (Vec<u64>, Vec<u64>) = steps.iter().partition(|&&s| s < 900);
    assert_eq!(
        before.len(),
        2,
        "the config's period before the stop: {steps:?}"
    );
    assert!(before.iter().all(|s| s % 400 < 100), "{steps:?}");
    assert!(after.len() >= 5, "{steps:?}");
    for w in after.windows(2) {
        assert_eq!(w[1] / 100, w[0] / 100 + 1, "one per period: {steps:?}");
    }
    let e = refusal(
        &cfg,
        &t.path().join("zero"),
        TrainOptions {
            checkpoint_every: Some(0),
            ..TrainOptions::default()
        },
    );
    assert!(e.contains("at least 1"), "{e}");
    Ok(())
}

/// The error with which `train` refuses a run.
fn refusal(cfg: &ExperimentConfig, out: &Path, opts: TrainOptions) -> String {
    train(cfg, &Registry::with_builtins(), out, &opts, &mut Quiet)
        .unwrap_err()
        .to_string()
}

fn assert_same_run(a: &Path, b: &Path) {
    for f in ["episodes.csv", "eval.csv", "checkpoints/final/learner.bin"] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x == y, "{f} differs between {a:?} and {b:?}");
    }
    let strip = |p: &Path| -> serde_json::Value {
        let mut j: serde_json::Value =
            serde_json::from_slice(&std::fs::read(p.join("final.json")).unwrap()).unwrap();
        for r in j.as_array_mut().unwrap() {
            r["wall_s"] = 0.into();
            r["checkpoint"] = 0.into();
        }
        j
    };
    assert_eq!(strip(a), strip(b), "final.json differs");
    let rows = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p.join("metrics.csv"))
            .unwrap()
            .lines()
            .filter(|l| !l.contains("steps_per_s"))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(rows(a), rows(b), "metrics.csv differs");
}

#[test]
fn a_run_started_from_another_eps_warmup_is_the_same_run() -> anyhow::Result<()> {
    let reg = Registry::with_builtins();
    let t = tempfile::tempdir()?;
    let straight = t.path().join("eps05");
    let donor = t.path().join("eps0");
    let forked = t.path().join("eps05-forked");
    train(
        &config(0.5, 1000, 5),
        &reg,
        &straight,
        &TrainOptions::default(),
        &mut Quiet,
    )?;
    let keep = TrainOptions {
        keep_warmup: true,
        ..TrainOptions::default()
    };
    let d = train(&config(0.0, 1000, 5), &reg, &donor, &keep, &mut Quiet)?;
    assert_eq!(d.counts.explorer, 0);
    let warmup = donor.join("checkpoints/warmup");
    assert!(!donor.join("checkpoints/warmup-pending").exists());
    let w: serde_json::Value = serde_json::from_slice(&std::fs::read(warmup.join("loop.json"))?)?;
    let step = w["step"].as_u64().unwrap();
    assert!(
        step <= 300 && step + 10 > 300,
        "warm-up kept at step {step}"
    );
    let f = train(
        &config(0.5, 1000, 5),
        &reg,
        &forked,
        &TrainOptions {
            fork_from: Some(warmup.clone()),
            ..TrainOptions::default()
        },
        &mut Quiet,
    )?;
    assert!(f.counts.explorer > 0);
    // Exactly the run trained from step 0 with ε = 0.5, logs included.
    assert_same_run(&straight, &forked);
    assert!(forked.join("fork.json").exists());
    // It did start from the warm-up: the donor's event file is there beside
    // its own (a restart from step 0 would also have doubled the CSV rows).
    let names = |p: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(p.join("tb"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let (own, copied) = (names(&forked), names(&donor));
    assert_eq!(own.len(), 2, "{own:?}");
    assert_eq!(own[0], copied[0]);

    // A folder that only gives its warm-up (the Slurm warm-up task) stops
    // just past W, skips when asked again, and gives the same start.
    let giver = t.path().join("warmup-only");
    let only = TrainOptions {
        keep_warmup: true,
        stop_after_warmup: true,
        ..TrainOptions::default()
    };
    let g = train(&config(0.0, 1000, 5), &reg, &giver, &only, &mut Quiet)?;
    assert!(
        g.interrupted && g.steps > 300 && g.steps <= 310,
        "{}",
        g.steps
    );
    let again = train(&config(0.0, 1000, 5), &reg, &giver, &only, &mut Quiet)?;
    assert!(again.interrupted && again.steps == step);
    assert_eq!(
        std::fs::read(giver.join("checkpoints/warmup/learner.bin"))?,
        std::fs::read(warmup.join("learner.bin"))?
    );

    // Refused: another seed, and a checkpoint after the warm-up.
    let e = refusal(
        &config(0.5, 1000, 6),
        &t.path().join("other-seed"),
        TrainOptions {
            fork_from: Some(warmup.clone()),
            ..TrainOptions::default()
        },
    );
    assert!(e.contains("differs in more than train.epsilon"), "{e}");
    let late = t.path().join("late");
    train(
        &config(0.0, 1000, 5),
        &reg,
        &late,
        &TrainOptions {
            stop_at: Some(500),
            ..TrainOptions::default()
        },
        &mut Quiet,
    )?;
    let e = refusal(
        &config(0.5, 1000, 5),
        &t.path().join("from-late"),
        TrainOptions {
            fork_from: explorllm::checkpoint::latest(&late.join("checkpoints")),
            ..TrainOptions::default()
        },
    );
    assert!(e.contains("after the warm-up"), "{e}");
    Ok(())
}

/// `branch_from`: a run that starts from another run's checkpoint with other
/// learner settings. With the same settings it is the source run (logs
/// included); with others it shares the source's rows up to the checkpoint
/// and then departs, runs to its own budget, says what it changed in
/// branch.json, and resumes after a kill under its own config; a config
/// that differs in more than name, ε, the budget and the learner settings
/// is refused, as is a checkpoint at or past the budget and both starts at
/// once.
#[test]
fn a_branch_continues_another_runs_checkpoint_under_new_learner_settings() -> anyhow::Result<()> {
    let reg = Registry::with_builtins();
    let t = tempfile::tempdir()?;
    let source = t.path().join("source");
    let all = TrainOptions {
        keep_checkpoints: Some(0),
        ..TrainOptions::default()
    };
    train(&config(0.2, 1000, 3), &reg, &source, &all, &mut Quiet)?;
    // The first periodic checkpoint: at the first episode boundary past 400.
    let mut steps: Vec<PathBuf> = std::fs::read_dir(source.join("checkpoints"))?
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("step-")
        })
        .collect();
    steps.sort();
    let from = steps[0].clone();
    let at: u64 = from.file_name().unwrap().to_string_lossy()[5..].parse()?;
    assert!((400..420).contains(&at), "first checkpoint at {at}");
    let opts = |from: &Path| TrainOptions {
        branch_from: Some(from.to_path_buf()),
        ..TrainOptions::default()
    };

    let mut renamed = config(0.2, 1000, 3);
    renamed.name = "toy-branch".into();
    let same = t.path().join("same");
    train(&renamed, &reg, &same, &opts(&from), &mut Quiet)?;
    assert_same_run(&source, &same);
    let note: serde_json::Value =
        serde_json::from_slice(&std::fs::read(same.join("branch.json"))?)?;
    assert_eq!(note["step"], at);

    let other_text = config_text(0.2, 1200, 3).replace("explore = 0.1", "explore = 0.6");
    let other = ExperimentConfig::parse(&other_text, Path::new("<test>"))?;
    let branched = t.path().join("branched");
    let b = train(&other, &reg, &branched, &opts(&from), &mut Quiet)?;
    assert_eq!(b.steps, 1200);
    let rows = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p.join("episodes.csv"))
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect()
    };
    let (src, br) = (rows(&source), rows(&branched));
    let step = |r: &String| r.split(',').next().unwrap().parse::<u64>().unwrap_or(0);
    let shared = src.iter().take_while(|r| step(r) <= at).count();
    assert!(shared > 10, "{shared} rows up to step {at}");
    assert_eq!(src[..shared], br[..shared], "the rows up to the checkpoint");
    assert_ne!(
        src[shared..],
        br[shared..src.len().min(br.len())],
        "the new settings changed nothing"
    );
    assert!(step(br.last().unwrap()) > 1000, "ran to its own budget");

    // Killed after the branch and resumed: its own config, the same run.
    let killed = t.path().join("killed");
    let stop = TrainOptions {
        stop_at: Some(900),
        ..opts(&from)
    };
    assert!(train(&other, &reg, &killed, &stop, &mut Quiet)?.interrupted);
    let resume = TrainOptions {
        resume: true,
        ..opts(&from)
    };
    train(&other, &reg, &killed, &resume, &mut Quiet)?;
    assert_same_run(&branched, &killed);

    let e = refusal(&config(0.2, 1000, 4), &t.path().join("seed"), opts(&from));
    assert!(e.contains("differs in more than name"), "{e}");
    let last = source.join("checkpoints/final");
    let e = refusal(&config(0.2, 1000, 3), &t.path().join("late"), opts(&last));
    assert!(e.contains("at or beyond this run's total_steps"), "{e}");
    let e = refusal(
        &config(0.2, 1000, 3),
        &t.path().join("both"),
        TrainOptions {
            fork_from: Some(from.clone()),
            ..opts(&from)
        },
    );
    assert!(e.contains("exclude each other"), "{e}");
    let e = refusal(&config(0.2, 1000, 3), &t.path().join("none"), opts(&source));
    assert!(e.contains("is not a checkpoint folder"), "{e}");
    Ok(())
}

/// The built-in SAC's options that read the short task's goal-pick flags
/// are refused on the long task, where the flags are all 0 and the options
/// would do nothing (or teach that no pick holds); the search of letter
/// picks is the long task's and loads.
#[test]
fn short_task_only_learner_options_are_refused_on_the_long_task() {
    let sac = |settings: &str| {
        let text = config_text(0.2, 400, 0)
            .replace("task = \"sh\"", "task = \"lh\"")
            .replace("builtin:toy-tabular", "builtin:sac")
            .replace("explore = 0.1\nresidual_sigma = 0.25", settings);
        ExperimentConfig::parse(&text, Path::new("lh.toml")).map(|_| ())
    };
    assert!(sac("residual_argmax_coef = 0.0").is_ok());
    assert!(sac("pick_hold_coef = 0.1").is_ok());
    assert!(sac("residual_argmax_coef = 1.0\nresidual_argmax_picks = \"letters\"").is_ok());
    for (settings, key) in [
        (
            "residual_argmax_coef = 1.0",
            "algorithm.settings.residual_argmax_coef",
        ),
        (
            "residual_argmax_coef = 1.0\nresidual_argmax_picks = \"instructed\"",
            "algorithm.settings.residual_argmax_coef",
        ),
        (
            "pick_hold_coef = 0.1\npick_hold_label = \"instructed\"",
            "algorithm.settings.pick_hold_label",
        ),
    ] {
        let e = sac(settings).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("lh"), "{settings}: {e}");
    }
}

#[test]
fn configs_are_refused_with_the_field_named() {
    let good = config(0.2, 400, 0).to_toml();
    assert!(ExperimentConfig::parse(&good, Path::new("x.toml")).is_ok());
    let bad = good.replace("epsilon = 0.2", "epsilon = 1.5");
    let e = ExperimentConfig::parse(&bad, Path::new("x.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.toml") && e.contains("train.epsilon"), "{e}");
    let bad = good.replace("[train]", "[train]\nepsilonn = 0.1");
    let e = ExperimentConfig::parse(&bad, Path::new("y.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("y.toml") && e.contains("epsilonn"), "{e}");
    let bad = good.replace("builtin:toy-tabular", "toy-tabular");
    let e = ExperimentConfig::parse(&bad, Path::new("z.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("builtin:NAME"), "{e}");
    let bad = good.replace("warmup_steps = 300", "warmup_steps = 3000");
    let e = ExperimentConfig::parse(&bad, Path::new("z.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("train.warmup_steps"), "{e}");
}

/// `train/unchanged_fraction` of every metrics row of a run.
fn unchanged_fractions(run: &Path) -> Vec<f64> {
    std::fs::read_to_string(run.join("metrics.csv"))
        .unwrap()
        .lines()
        .filter_map(|l| {
            let mut f = l.split(',');
            let (_, name, v) = (f.next()?, f.next()?, f.next()?);
            (name == "train/unchanged_fraction").then(|| v.parse().unwrap())
        })
        .collect()
}

#[test]
fn steps_that_change_nothing_the_agent_sees_are_counted() -> anyhow::Result<()> {
    let t = tempfile::tempdir()?;
    let reg = Registry::with_builtins();
    // Without detection noise a place with nothing in hand or a missed pick
    // leaves the observation exactly as it was; with noise every step differs.
    let text = config_text(0.0, 600, 3).replace("noise_px = 2.0", "noise_px = 0.0");
    let exact = ExperimentConfig::parse(&text, Path::new("<test>"))?;
    train(
        &exact,
        &reg,
        &t.path().join("exact"),
        &TrainOptions::default(),
        &mut Quiet,
    )?;
    train(
        &config(0.0, 600, 3),
        &reg,
        &t.path().join("noisy"),
        &TrainOptions::default(),
        &mut Quiet,
    )?;
    let exact = unchanged_fractions(&t.path().join("exact"));
    let noisy = unchanged_fractions(&t.path().join("noisy"));
    assert_eq!(exact.len(), 6, "one row per 100 steps: {exact:?}");
    assert!(exact.iter().all(|f| (0.0..=1.0).contains(f)));
    assert!(
        exact.iter().sum::<f64>() > 0.5,
        "no-op steps not counted: {exact:?}"
    );
    assert!(noisy.iter().all(|&f| f == 0.0), "{noisy:?}");
    Ok(())
}

#[test]
fn a_finished_run_extends_to_a_larger_budget() -> anyhow::Result<()> {
    use explorllm::extend::{Prepared, prepare};
    let reg = Registry::with_builtins();
    let t = tempfile::tempdir()?;
    let straight = t.path().join("straight");
    let s = train(
        &config(0.3, 1500, 3),
        &reg,
        &straight,
        &TrainOptions::default(),
        &mut Quiet,
    )?;
    let resume = TrainOptions {
        resume: true,
        ..TrainOptions::default()
    };
    // Two copies of an 800-step run; one extension is killed half-way.
    let mut extended = vec![];
    for (name, kill) in [("whole", None), ("killed", Some(1200))] {
        let run = t.path().join(name);
        train(
            &config(0.3, 800, 3),
            &reg,
            &run,
            &TrainOptions::default(),
            &mut Quiet,
        )?;
        // Another config, a smaller budget and an unfinished run are refused.
        let mut other = config(0.3, 1500, 3);
        other.train.learning_starts = 101;
        let e = prepare(&other, &run).unwrap_err().to_string();
        assert!(e.contains("another config"), "{e}");
        let e = prepare(&config(0.3, 700, 3), &run).unwrap_err().to_string();
        assert!(e.contains("not above"), "{e}");
        let p = prepare(&config(0.3, 1500, 3), &run)?;
        let Prepared::Extended {
            from_step,
            from_total,
            kept_final,
        } = p
        else {
            panic!("{p:?}")
        };
        assert_eq!((from_step, from_total), (800, 800));
        let kept: serde_json::Value = serde_json::from_slice(&std::fs::read(&kept_final)?)?;
        assert_eq!(kept[0]["train_step"], 800);
        assert!(run.join("extended/done-800.json").exists());
        assert!(!run.join("done.json").exists() && !run.join("checkpoints/final").exists());
        // Prepared once: a second call changes nothing.
        assert_eq!(
            prepare(&config(0.3, 1500, 3), &run)?,
            Prepared::AlreadyPrepared
        );
        if let Some(k) = kill {
            let stopped = train(
                &config(0.3, 1500, 3),
                &reg,
                &run,
                &TrainOptions {
                    resume: true,
                    stop_at: Some(k),
                    ..TrainOptions::default()
                },
                &mut Quiet,
            )?;
            assert!(stopped.interrupted);
            assert_eq!(
                prepare(&config(0.3, 1500, 3), &run)?,
                Prepared::AlreadyPrepared
            );
        }
        let r = train(&config(0.3, 1500, 3), &reg, &run, &resume, &mut Quiet)?;
        assert_eq!(r.steps, 1500);
        assert_eq!(
            r.updates, s.updates,
            "one update per step past learning_starts"
        );
        assert_eq!(r.final_eval[0].train_step, Some(1500));
        // Finished at 1500: extending to 1500 again resumes a finished run.
        assert_eq!(
            prepare(&config(0.3, 1500, 3), &run)?,
            Prepared::AlreadyPrepared
        );
        assert!(train(&config(0.3, 1500, 3), &reg, &run, &resume, &mut Quiet)?.steps == 1500);
        extended.push(run);
    }
    // A kill during the extension loses nothing: the same run.
    assert_same_run(&extended[0], &extended[1]);
    // Up to the cut at step 800 the episodes are the straight run's.
    let rows = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p.join("episodes.csv"))
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect()
    };
    let (a, b) = (rows(&straight), rows(&extended[0]));
    let step = |l: &String| l.split(',').next().unwrap().parse::<u64>().ok();
    let before: Vec<_> = a
        .iter()
        .filter(|l| step(l).is_none_or(|s| s < 800))
        .collect();
    assert!(before.len() > 10);
    assert_eq!(before[..], b.iter().collect::<Vec<_>>()[..before.len()]);
    // The cut episode ends at step 800, and the rows go on to 1500.
    assert_eq!(step(&b[before.len()]), Some(800));
    assert_eq!(b.last().and_then(step), Some(1500));
    // Periodic evaluations at 500, 1000, 1500, none at the cut.
    let evals: Vec<u64> = std::fs::read_to_string(extended[0].join("eval.csv"))?
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(evals, [500, 1000, 1500]);
    Ok(())
}

/// The training episodes of a run, without the step column's header.
fn episode_rows(run: &Path) -> Vec<String> {
    std::fs::read_to_string(run.join("episodes.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(str::to_string)
        .collect()
}

#[test]
fn ao_fraction_draws_each_training_start_and_the_extremes_are_no_and_ao() -> anyhow::Result<()> {
    let t = tempfile::tempdir()?;
    let reg = Registry::with_builtins();
    let run = |name: &str, task_lines: &str| -> anyhow::Result<Vec<String>> {
        let text = config_text(0.2, 500, 5).replace("[task]", &format!("[task]\n{task_lines}"));
        let c = ExperimentConfig::parse(&text, Path::new("<test>"))?;
        let dir = t.path().join(name);
        train(&c, &reg, &dir, &TrainOptions::default(), &mut Quiet)?;
        Ok(episode_rows(&dir))
    };
    let no = run("no", "")?;
    let ao = run("ao", "init = \"ao\"")?;
    assert_ne!(no, ao, "the toy simulator places AO starts differently");
    // Fraction 0 and 1 are the plain NO and AO runs, episode for episode:
    // the draw changes the start and nothing else of the run.
    assert_eq!(run("f0", "ao_fraction = 0.0")?, no);
    assert_eq!(run("f1", "ao_fraction = 1.0")?, ao);
    let half = run("f05", "ao_fraction = 0.5")?;
    assert_ne!(half, no);
    assert_ne!(half, ao);
    // episodes.csv names each episode's start, the draw's (episodes count
    // from 1 in the log, from 0 in the draw).
    let c = ExperimentConfig::parse(
        &config_text(0.2, 500, 5).replace("[task]", "[task]\nao_fraction = 0.5"),
        Path::new("<test>"),
    )?;
    for row in &half {
        let f: Vec<&str> = row.split(',').collect();
        let k: u64 = f[1].parse()?;
        let want = c.task.train_init(c.train.seed, k - 1).as_str();
        assert_eq!(f[8], want, "{row}");
    }
    let start = |r: &String| r.split(',').nth(8).unwrap().to_string();
    assert!(no.iter().all(|r| start(r) == "no") && ao.iter().all(|r| start(r) == "ao"));

    // The draw: a function of the seed and the episode, at the rate asked.
    let c = ExperimentConfig::parse(
        &config_text(0.2, 500, 5).replace("[task]", "[task]\nao_fraction = 0.3"),
        Path::new("<test>"),
    )?;
    let n = 20_000u64;
    let ao_count = (0..n)
        .filter(|&k| c.task.train_init(5, k) == explorllm::config::InitName::Ao)
        .count() as f64;
    // Binomial(20 000, 0.3): σ = 64.8; 5σ bounds.
    assert!(
        (ao_count - 6000.0).abs() < 5.0 * 64.8,
        "{ao_count} AO starts of {n}"
    );
    assert!((0..100).all(|k| c.task.train_init(5, k) == c.task.train_init(5, k)));
    assert!((0..100).any(|k| c.task.train_init(5, k) != c.task.train_init(6, k)));
    Ok(())
}

/// The last value of metric `name` in a run's metrics.csv.
fn last_metric(run: &Path, name: &str) -> Option<f64> {
    std::fs::read_to_string(run.join("metrics.csv"))
        .unwrap()
        .lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f.len() == 3 && f[1] == name).then(|| f[2].parse().unwrap())
        })
        .next_back()
}

#[test]
fn openings_start_long_horizon_episodes_later_and_reach_no_learner() -> anyhow::Result<()> {
    let t = tempfile::tempdir()?;
    let reg = Registry::with_builtins();
    let run = |name: &str, task_lines: &str| -> anyhow::Result<PathBuf> {
        let text = config_text(0.2, 600, 5)
            .replace("task = \"sh\"", &format!("task = \"lh\"\n{task_lines}"));
        let c = ExperimentConfig::parse(&text, Path::new("<test>"))?;
        let dir = t.path().join(name);
        train(&c, &reg, &dir, &TrainOptions::default(), &mut Quiet)?;
        Ok(dir)
    };
    let plain = run("plain", "")?;
    // A fraction of 0 draws no opening: the run is the plain one, episode for episode.
    let none = run("none", "opening_fraction = 0.0")?;
    assert_eq!(episode_rows(&none), episode_rows(&plain));
    assert_eq!(last_metric(&plain, "train/opening_episodes"), None);
    assert_eq!(last_metric(&none, "train/opening_episodes"), Some(0.0));

    let all = run("all", "opening_fraction = 1.0\nopening_places = 2")?;
    let rows = episode_rows(&all);
    assert_ne!(rows, episode_rows(&plain));
    // Training steps are the agent's alone: the budget and the episode
    // lengths add up to it, opening steps aside.
    let lengths: u64 = rows
        .iter()
        .map(|r| r.split(',').nth(3).unwrap().parse::<u64>().unwrap())
        .sum();
    assert_eq!(lengths, 600);
    let episodes = last_metric(&all, "train/opening_episodes").unwrap();
    let steps = last_metric(&all, "train/opening_steps").unwrap();
    let places = last_metric(&all, "train/opening_places").unwrap();
    let short = last_metric(&all, "train/opening_short").unwrap();
    // Every episode opened (the last log row may precede the last episodes).
    assert!(
        episodes >= rows.len() as f64 - 20.0 && episodes > 0.0,
        "{episodes} of {}",
        rows.len()
    );
    // Each opening places at most 2, needs a pick and a place per letter,
    // and leaves at least 2 of the 10 steps.
    assert!(
        places <= 2.0 * episodes && steps >= 2.0 * places,
        "{places} places in {steps} steps"
    );
    assert!(
        steps <= 8.0 * episodes,
        "{steps} steps in {episodes} openings"
    );
    assert!(places > 0.0, "the toy rule policy places letters");
    // episodes.csv names each episode's opening: at most its draw, 0 in a
    // plain run, and the places the agent started after add up to no more
    // than the openings made.
    let opened = |r: &String| r.split(',').nth(9).unwrap().parse::<u32>().unwrap();
    let all_cfg = ExperimentConfig::parse(
        &std::fs::read_to_string(all.join("config.toml"))?,
        Path::new("<test>"),
    )?;
    for (k, r) in rows.iter().enumerate() {
        assert!(
            opened(r) <= all_cfg.task.train_opening(5, k as u64),
            "episode {}: {r}",
            k + 1
        );
    }
    let started_after: u32 = rows.iter().map(opened).sum();
    assert!(started_after > 0);
    let done: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(all.join("done.json"))?)?;
    let total_places = done["counts"]["openings"]["places"].as_u64().unwrap();
    assert!(
        u64::from(started_after) <= total_places,
        "{started_after} > {total_places}"
    );
    assert!(episode_rows(&plain).iter().all(|r| opened(r) == 0));
    // scripts/train-table.py splits each block into plain and opened episodes.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/train-table.py");
    let out = std::process::Command::new("python3")
        .arg(&script)
        .arg(&all)
        .args(["--every", "100"])
        .output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8(out.stdout)?;
    let (mut listed, mut opened_listed) = (0, 0);
    for line in table.lines().skip(2) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let n: usize = cells[1].parse()?;
        let part = |i: usize| -> usize { cells[i].split(',').next().unwrap().parse().unwrap() };
        assert_eq!(part(6) + part(7), n, "{line}");
        listed += n;
        opened_listed += part(7);
    }
    assert_eq!(listed, rows.len(), "{table}");
    assert_eq!(
        opened_listed,
        rows.iter().filter(|r| opened(r) > 0).count(),
        "{table}"
    );
    // Openings that stop short of their draw are counted, not hidden.
    assert!(short <= episodes);
    // With openings the agent's episodes are shorter: they start with letters home.
    assert!(lengths as f64 / rows.len() as f64 <= 10.0);
    assert!(
        rows.len() >= episode_rows(&plain).len(),
        "{} against {}",
        rows.len(),
        episode_rows(&plain).len()
    );

    // The draw: a function of the seed and the episode, at the rate asked,
    // with 1 and 2 places equally often.
    let c = ExperimentConfig::parse(
        &config_text(0.2, 500, 5).replace("task = \"sh\"", "task = \"lh\"\nopening_fraction = 0.3"),
        Path::new("<test>"),
    )?;
    let n = 20_000u64;
    let draws: Vec<u32> = (0..n).map(|k| c.task.train_opening(5, k)).collect();
    let opened = draws.iter().filter(|&&d| d > 0).count() as f64;
    // Binomial(20 000, 0.3): σ = 64.8; 5σ bounds.
    assert!(
        (opened - 6000.0).abs() < 5.0 * 64.8,
        "{opened} openings of {n}"
    );
    let ones = draws.iter().filter(|&&d| d == 1).count() as f64;
    // Of about 6 000 openings half place one letter: σ ≈ 39; 5σ bounds.
    assert!(
        (ones - opened / 2.0).abs() < 5.0 * 39.0,
        "{ones} of {opened}"
    );
    assert!(draws.iter().all(|&d| d <= 2));
    assert!((0..100).any(|k| c.task.train_opening(5, k) != c.task.train_opening(6, k)));

    // Killed and resumed, a run with openings is the run never interrupted:
    // an opening's draws come from the seed and the episode, not from state.
    let text =
        config_text(0.2, 1000, 3).replace("task = \"sh\"", "task = \"lh\"\nopening_fraction = 0.5");
    let cfg = ExperimentConfig::parse(&text, Path::new("<test>"))?;
    let (a, b) = straight_and_killed(&cfg, &t.path().join("resume"), 610)?;
    let resumed = resume(&cfg, &b)?;
    assert_eq!(resumed.steps, 1000);
    assert_same_run(&a, &b);
    Ok(())
}

#[test]
fn the_evaluation_trace_is_every_step_and_agrees_with_the_report() -> anyhow::Result<()> {
    let t = tempfile::tempdir()?;
    let reg = Registry::with_builtins();
    let run = t.path().join("run");
    train(
        &config(0.2, 700, 2),
        &reg,
        &run,
        &TrainOptions::default(),
        &mut Quiet,
    )?;
    for (method, stochastic) in [
        (Method::Agent, false),
        (Method::Agent, true),
        (Method::Cap, false),
    ] {
        let req = EvalRequest {
            method,
            task: explorllm::config::TaskName::Sh,
            init: explorllm::config::InitName::Ao,
            colors: explorllm::config::SplitName::Seen,
            letters: explorllm::config::SplitName::Seen,
            episodes: 20,
            detector: DetectorChoice::Gt,
            seed: 3,
            max_steps: None,
            stochastic,
            sample_after_miss: false,
            critic_grid: None,
            critic_samples: None,
            sim_settings: toml::Table::new(),
            policy: None,
        };
        let rep = eval_request(EvalSource::Checkpoint(&run), &reg, &req)?;
        let tr = &rep.trace;
        assert_eq!(
            tr.len() as f64,
            (rep.mean_steps * 20.0).round(),
            "{method:?}"
        );
        // Episodes in order, steps numbered from 0 within each.
        let mut expect = (0u32, 0u32);
        for s in tr {
            if s.episode != expect.0 {
                assert_eq!(s.episode, expect.0 + 1);
                expect = (s.episode, 0);
            }
            assert_eq!(s.step, expect.1, "{s:?}");
            expect.1 += 1;
        }
        // The success steps, and the episodes with a low-level error, are
        // the report's rates.
        let succeeded = tr.iter().filter(|s| s.success).count() as f64 / 20.0;
        assert!((succeeded - rep.success_rate).abs() < 1e-9, "{method:?}");
        let low = (0..20u32)
            .filter(|&e| {
                let ep: Vec<_> = tr.iter().filter(|s| s.episode == e).collect();
                !ep.iter().any(|s| s.success)
                    && ep
                        .iter()
                        .any(|s| s.error == explorllm_api::StepError::LowLevel)
            })
            .count() as f64
            / 20.0;
        assert!((low - rep.low_level_error_rate).abs() < 1e-9, "{method:?}");
        let attached = tr.iter().filter(|s| s.attached).count();
        let picks = tr
            .iter()
            .filter(|s| s.primitive == explorllm_api::Primitive::Pick)
            .count();
        assert!(attached <= picks && tr.iter().all(|s| !s.label.is_empty()));
        // SH: every step names the instruction's letter and bowl.
        assert!(tr.iter().all(|s| {
            s.goal_pick.as_deref().is_some_and(|l| l.contains("letter"))
                && s.goal_place.as_deref().is_some_and(|l| l.contains("bowl"))
        }));
        if rep.success_rate > 0.0 {
            assert!(attached > 0);
        }
        // The report's pick counts cover every pick and every hold once.
        let g = rep.grasps;
        assert_eq!((g.first_attempts + g.retries) as usize, picks, "{method:?}");
        assert_eq!(
            (g.first_attempts_held + g.retries_held) as usize,
            attached,
            "{method:?}"
        );
        assert!(g.retries_same_pixel <= g.retries);
        assert!(rep.markdown().contains("first attempts"));
    }
    Ok(())
}
