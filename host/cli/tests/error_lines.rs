//! `explorllm train` with a config it cannot use stops with one line on
//! stderr that names the file and the field, each cause said once.

use std::path::Path;
use std::process::Command;

fn train_error(config: &Path, out: &Path) -> String {
    let run = Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .arg("train")
        .arg(config)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr).trim().to_string();
    assert_eq!(stderr.lines().count(), 1, "not one line:\n{stderr}");
    stderr
}

#[test]
fn config_and_plugin_errors_are_one_line_naming_file_and_field() {
    let t = tempfile::tempdir().unwrap();
    let toy = std::fs::read_to_string(
        explorllm_runtime::plugins_build::repo_root().join("examples/toy-quick.toml"),
    )
    .unwrap();
    let write = |name: &str, text: &str| {
        let p = t.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let out = t.path().join("run");
    let missing = t.path().join("missing.toml");
    let e = train_error(&missing, &out);
    assert!(
        e.contains("missing.toml") && e.contains("cannot read config"),
        "{e}"
    );
    assert_eq!(e.matches("No such file").count(), 1, "the cause once: {e}");

    let cases = [
        (
            "unknown.toml",
            toy.replace("epsilon = 0.2", "epsilonn = 0.2"),
            "train.epsilonn",
        ),
        (
            "range.toml",
            toy.replace("epsilon = 0.2", "epsilon = 1.5"),
            "train.epsilon",
        ),
        (
            "plugin.toml",
            toy.replace("\"builtin:toy-rule\"", "\"wasm:/nonexistent/policy.wasm\""),
            "[policy].plugin",
        ),
    ];
    for (name, text, field) in cases {
        assert_ne!(text, toy, "{name}: the edit applies");
        let e = train_error(&write(name, &text), &out);
        assert!(e.contains(name) && e.contains(field), "{name}: {e}");
    }
}
