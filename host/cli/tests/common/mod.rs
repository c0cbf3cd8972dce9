//! Helpers the CLI integration tests share: the repository root and the
//! `explorllm` binary run from it.
#![allow(dead_code)] // each test crate uses its own subset

use std::path::PathBuf;
use std::process::Command;

/// The repository root (the tests run the binary from there).
pub fn repo() -> PathBuf {
    explorllm_runtime::plugins_build::repo_root()
}

/// Runs `explorllm ARGS` from the repository root.
pub fn output(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("the explorllm binary runs")
}

/// Runs a command that must succeed; returns its standard output.
pub fn explorllm(args: &[&str]) -> String {
    let out = output(args);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "explorllm {args:?} failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The error output of a command that must fail.
pub fn explorllm_refused(args: &[&str]) -> String {
    let out = output(args);
    assert!(!out.status.success(), "explorllm {args:?} was accepted");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The last line of a command's output, parsed as the JSON it must be.
pub fn last_json(stdout: &str) -> serde_json::Value {
    let line = stdout.lines().last().expect("some output");
    serde_json::from_str(line).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {line}"))
}

/// Sets `key` in the table at the dotted `path`, creating tables on the way.
pub fn set_key(cfg: &mut toml::Table, path: &str, key: &str, v: toml::Value) {
    let mut t = cfg;
    for part in path.split('.') {
        t = t
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .unwrap_or_else(|| panic!("{part} of {path} is not a table"));
    }
    t.insert(key.into(), v);
}

/// `examples/sh-quick.toml` cut to a plain-SAC run of `steps` steps on the
/// rapier3d simulator (ε = 0, so no exploration policy is needed; no warm-up
/// or periodic evaluation; updates from step 20 on minibatches of 8; one
/// checkpoint at the end; a final evaluation of 2 NO episodes): seconds of
/// training, for tests of plumbing rather than learning.
pub fn tiny_sh_quick(steps: i64) -> toml::Table {
    let text = std::fs::read_to_string(repo().join("examples/sh-quick.toml")).unwrap();
    let mut cfg: toml::Table = text.parse().unwrap();
    use toml::Value::{Array, Float, Integer, String as S};
    let mut set = |path: &str, key: &str, v: toml::Value| set_key(&mut cfg, path, key, v);
    set("train", "total_steps", Integer(steps));
    set("train", "warmup_steps", Integer(0));
    set("train", "epsilon", Float(0.0));
    set("train", "learning_starts", Integer(20));
    set("train", "log_every", Integer(steps / 2));
    set("train", "checkpoint_every", Integer(steps));
    set("eval", "every", Integer(0));
    set("eval", "episodes", Integer(2));
    set("eval", "inits", Array(vec![S("no".into())]));
    set("algorithm.settings", "buffer_size", Integer(steps));
    set("algorithm.settings", "batch_size", Integer(8));
    cfg
}
