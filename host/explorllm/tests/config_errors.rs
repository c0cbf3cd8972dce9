//! A config that cannot be used is refused with one line naming the file
//! and the field: unreadable files, unknown keys, wrong types, missing
//! fields and out-of-range values.

use std::path::{Path, PathBuf};

use explorllm::ExperimentConfig;

fn toy_text() -> String {
    let p = explorllm_runtime::plugins_build::repo_root().join("examples/toy-quick.toml");
    std::fs::read_to_string(p).unwrap()
}

/// Writes `text` as a config and returns the error `load` gives.
fn error_of(text: &str) -> (PathBuf, String) {
    let dir = tempfile::tempdir().unwrap().keep();
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let e = ExperimentConfig::load(&path).expect_err("the config is refused");
    (path, e.to_string())
}

fn assert_one_line(msg: &str, path: &Path, field: &str) {
    assert!(!msg.contains('\n'), "not one line:\n{msg}");
    assert!(
        msg.contains(&path.display().to_string()),
        "no file in: {msg}"
    );
    assert!(msg.contains(field), "no `{field}` in: {msg}");
}

#[test]
fn unknown_keys_name_the_file_the_line_and_the_dotted_key() {
    let text = toy_text().replace("epsilon = 0.2", "epsilonn = 0.2");
    let (path, msg) = error_of(&text);
    assert_one_line(&msg, &path, "`train.epsilonn`");
    assert!(msg.contains("unknown field"), "{msg}");

    let text = toy_text().replace("[eval]", "[evaluation]");
    let (path, msg) = error_of(&text);
    assert_one_line(&msg, &path, "evaluation");

    let text = toy_text().replace(
        "noise_px = 2.0",
        "noise_px = 2.0\n[detector.setings]\nx = 1",
    );
    let (path, msg) = error_of(&text);
    assert_one_line(&msg, &path, "detector.setings");

    // A comment after a table header is not part of the table's name.
    let text = toy_text().replace("[train]", "[train]   # the schedule");
    let text = text.replace("epsilon = 0.2", "epsilonn = 0.2");
    let (path, msg) = error_of(&text);
    assert_one_line(&msg, &path, "`train.epsilonn`");
}

#[test]
fn wrong_types_and_missing_fields_name_the_field() {
    let text = toy_text().replace("total_steps = 3000", "total_steps = \"many\"");
    let (path, msg) = error_of(&text);
    assert_one_line(&msg, &path, "`train.total_steps`");

    let text = toy_text().replace("total_steps = 3000\n", "");
    let (path, msg) = error_of(&text);
    assert_one_line(&msg, &path, "total_steps");

    let text = toy_text().replace("max_steps = 10", "max_steps = -3");
    let (path, msg) = error_of(&text);
    assert_one_line(&msg, &path, "`task.max_steps`");

    let (path, msg) = error_of("name = \"x\"\n[task\n");
    assert_one_line(&msg, &path, "line 2");
}

#[test]
fn out_of_range_values_name_the_field_and_the_range() {
    for (from, to, field) in [
        ("epsilon = 0.2", "epsilon = 1.5", "`train.epsilon`"),
        ("epsilon = 0.2", "epsilon = nan", "`train.epsilon`"),
        (
            "warmup_steps = 500",
            "warmup_steps = 5000",
            "`train.warmup_steps`",
        ),
        (
            "checkpoint_every = 1000",
            "checkpoint_every = 0",
            "`train.checkpoint_every`",
        ),
        ("max_steps = 10", "max_steps = 100000", "`task.max_steps`"),
        ("episodes = 50", "episodes = 0", "`eval.episodes`"),
    ] {
        let text = toy_text().replace(from, to);
        assert_ne!(text, toy_text(), "{from} is in the example");
        let (path, msg) = error_of(&text);
        assert_one_line(&msg, &path, field);
    }
}

#[test]
fn unreadable_configs_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    // A folder, a file that is not UTF-8, a file that does not exist.
    let folder = dir.path().join("a-folder.toml");
    std::fs::create_dir(&folder).unwrap();
    let binary = dir.path().join("binary.toml");
    std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x80]).unwrap();
    let missing = dir.path().join("missing.toml");
    for path in [folder, binary, missing] {
        let msg = ExperimentConfig::load(&path).unwrap_err().to_string();
        assert_one_line(&msg, &path, "cannot read config");
    }
}

/// Every config shipped in `examples/` loads, including the keys the
/// algorithm's settings table carries.
#[test]
fn every_shipped_example_loads() {
    let dir = explorllm_runtime::plugins_build::repo_root().join("examples");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let c = ExperimentConfig::load(&p).unwrap_or_else(|e| panic!("{e}"));
            assert!(c.train.total_steps > 0, "{}", p.display());
            n += 1;
        }
    }
    assert!(
        n >= 10,
        "only {n} example configs found in {}",
        dir.display()
    );
}

/// `eval_max_steps` caps the task trained on; the other task keeps its own
/// default (an SH agent driven through the LH task by a planner needs ≥ 6 steps).
#[test]
fn the_evaluation_cap_belongs_to_the_trained_task() {
    use explorllm::config::TaskName;
    let dir = explorllm_runtime::plugins_build::repo_root().join("examples");
    let sh = ExperimentConfig::load(&dir.join("sh-paper.toml")).unwrap();
    let mut capped = sh.task.clone();
    capped.eval_max_steps = Some(3);
    assert_eq!(capped.eval_steps(TaskName::Sh), 3);
    assert_eq!(capped.eval_steps(TaskName::Lh), 15);
    assert_eq!(sh.task.eval_steps(TaskName::Sh), 5);
    let lh = ExperimentConfig::load(&dir.join("lh-paper.toml")).unwrap();
    assert_eq!(lh.task.eval_steps(TaskName::Lh), 15);
    assert_eq!(lh.task.eval_steps(TaskName::Sh), 5);
}

#[test]
fn ao_fraction_is_a_probability_and_needs_init_no() {
    let with = |line: &str| toy_text().replace("[task]", &format!("[task]\n{line}"));
    let (path, msg) = error_of(&with("ao_fraction = 1.5"));
    assert_one_line(&msg, &path, "task.ao_fraction");
    assert!(msg.contains("outside [0, 1]"), "{msg}");
    let (path, msg) = error_of(&with("ao_fraction = -0.1"));
    assert_one_line(&msg, &path, "task.ao_fraction");
    let (path, msg) = error_of(&with("ao_fraction = 0.5\ninit = \"ao\""));
    assert_one_line(&msg, &path, "task.ao_fraction");
    assert!(msg.contains("init = \"no\""), "{msg}");
    // A valid fraction is kept through the resolved config's round trip.
    let c = ExperimentConfig::parse(&with("ao_fraction = 0.25"), Path::new("ok.toml")).unwrap();
    assert_eq!(c.task.ao_fraction, Some(0.25));
    let again = ExperimentConfig::parse(&c.to_toml(), Path::new("again.toml")).unwrap();
    assert_eq!(again.task.ao_fraction, Some(0.25));
    assert!(
        !ExperimentConfig::parse(&toy_text(), Path::new("t.toml"))
            .unwrap()
            .to_toml()
            .contains("ao_fraction")
    );
}

#[test]
fn openings_are_a_probability_on_the_long_horizon_task_only() {
    let lh = |lines: &str| {
        toy_text()
            .replace("task = \"sh\"", "task = \"lh\"")
            .replace("[task]", &format!("[task]\n{lines}"))
    };
    let (path, msg) = error_of(&lh("opening_fraction = 1.5"));
    assert_one_line(&msg, &path, "task.opening_fraction");
    assert!(msg.contains("outside [0, 1]"), "{msg}");
    let (path, msg) = error_of(&toy_text().replace("[task]", "[task]\nopening_fraction = 0.5"));
    assert_one_line(&msg, &path, "task.opening_fraction");
    assert!(msg.contains("task = \"lh\""), "no way out in: {msg}");
    let (path, msg) = error_of(&lh("opening_places = 2"));
    assert_one_line(&msg, &path, "task.opening_places");
    assert!(msg.contains("opening_fraction"), "{msg}");
    let (path, msg) = error_of(&lh("opening_fraction = 0.5\nopening_places = 0"));
    assert_one_line(&msg, &path, "task.opening_places");
    let (path, msg) =
        error_of(&lh("opening_fraction = 0.5").replace("max_steps = 10", "max_steps = 2"));
    assert_one_line(&msg, &path, "task.opening_fraction");
    assert!(msg.contains("max_steps"), "{msg}");
    // Valid keys survive the resolved config's round trip; unset, they are not written.
    let c = ExperimentConfig::parse(
        &lh("opening_fraction = 0.25\nopening_places = 1"),
        Path::new("ok.toml"),
    )
    .unwrap();
    let again = ExperimentConfig::parse(&c.to_toml(), Path::new("again.toml")).unwrap();
    assert_eq!(again.task.opening_fraction, Some(0.25));
    assert_eq!(again.task.opening_places, Some(1));
    assert!(c.to_toml().contains("opening_fraction"));
    let plain = ExperimentConfig::parse(&lh(""), Path::new("t.toml")).unwrap();
    assert!(!plain.to_toml().contains("opening"));
    assert_eq!(plain.task.train_opening(0, 0), 0);
}

#[test]
fn the_instructed_hold_label_is_refused_on_the_long_horizon_task() {
    let dir = explorllm_runtime::plugins_build::repo_root().join("examples");
    let with = |file: &str, label: &str| {
        std::fs::read_to_string(dir.join(file)).unwrap().replace(
            "[algorithm.settings]",
            &format!("[algorithm.settings]\npick_hold_coef = 0.1\npick_hold_label = \"{label}\""),
        )
    };
    let (path, msg) = error_of(&with("lh-paper.toml", "instructed"));
    assert_one_line(&msg, &path, "algorithm.settings.pick_hold_label");
    assert!(msg.contains("\"any\""), "no way out in: {msg}");
    // The any-object label on LH, and the instructed label on SH, are fine.
    for (file, label) in [("lh-paper.toml", "any"), ("sh-paper.toml", "instructed")] {
        let c = ExperimentConfig::parse(&with(file, label), Path::new("ok.toml"));
        assert!(c.is_ok(), "{file} with {label}: {:?}", c.err());
    }
}

/// The miss memory is filled by the environment (`[perception.settings]`)
/// and read by the built-in SAC (`[algorithm.settings]`): one without the
/// other is refused when the config loads, naming the key to set.
#[test]
fn the_miss_memory_needs_the_perception_and_the_learner_together() {
    let dir = explorllm_runtime::plugins_build::repo_root().join("examples");
    let base = std::fs::read_to_string(
        dir.join("sh-paper-research-crop2-resent-a001-hold01-instructed-missmem.toml"),
    )
    .unwrap();
    let c = ExperimentConfig::parse(&base, Path::new("ok.toml")).unwrap();
    assert_eq!(c.perception.settings["miss_memory"].as_bool(), Some(true));
    assert_eq!(c.algorithm.settings["miss_memory"].as_bool(), Some(true));
    let drop = |key_comment: &str| -> String {
        base.lines()
            .filter(|l| !(l.starts_with("miss_memory") && l.contains(key_comment)))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let (path, msg) = error_of(&drop("set with [perception.settings]"));
    assert_one_line(&msg, &path, "algorithm.settings.miss_memory");
    assert!(msg.contains("set both"), "{msg}");
    let (path, msg) = error_of(&drop("the last missed pick"));
    assert_one_line(&msg, &path, "perception.settings.miss_memory");
    assert!(msg.contains("set both"), "{msg}");
}

/// The built-in SAC takes its `learning_starts` from `[train]`; a second,
/// different value in `[algorithm.settings]` is refused by name, and the
/// same value is accepted.
#[test]
fn a_second_learning_starts_for_the_builtin_sac_must_agree_with_train() {
    let dir = explorllm_runtime::plugins_build::repo_root().join("examples");
    let base = std::fs::read_to_string(dir.join("sh-quick.toml")).unwrap();
    assert!(
        base.contains("plugin = \"builtin:sac\""),
        "sh-quick uses the built-in SAC"
    );
    let with = |v: u64| {
        base.replace(
            "[algorithm.settings]",
            &format!("[algorithm.settings]\nlearning_starts = {v}"),
        )
    };
    assert!(with(100).contains("learning_starts = 100\n"));
    let (path, msg) = error_of(&with(40));
    assert_one_line(&msg, &path, "algorithm.settings.learning_starts");
    assert!(msg.contains("train.learning_starts = 100"), "{msg}");
    ExperimentConfig::parse(&with(100), Path::new("ok.toml")).expect("the same value is accepted");
}

#[test]
fn uniform_residual_is_a_probability_and_stays_out_of_a_default_config() {
    let with = |line: &str| toy_text().replace("[train]", &format!("[train]\n{line}"));
    for bad in [
        "uniform_residual = 1.5",
        "uniform_residual = -0.1",
        "uniform_residual = nan",
    ] {
        let (path, msg) = error_of(&with(bad));
        assert_one_line(&msg, &path, "train.uniform_residual");
        assert!(msg.contains("outside [0, 1]"), "{msg}");
    }
    let c = ExperimentConfig::parse(&with("uniform_residual = 0.3"), Path::new("ok.toml")).unwrap();
    assert_eq!(c.train.uniform_residual, Some(0.3));
    let again = ExperimentConfig::parse(&c.to_toml(), Path::new("again.toml")).unwrap();
    assert_eq!(again.train.uniform_residual, Some(0.3));
    // Absent, the resolved config does not name it, so runs and
    // checkpoints written before the option compare equal.
    assert!(
        !ExperimentConfig::parse(&toy_text(), Path::new("t.toml"))
            .unwrap()
            .to_toml()
            .contains("uniform_residual")
    );
}
