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
