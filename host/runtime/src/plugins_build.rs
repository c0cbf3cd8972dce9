//! Builds the `plugins/` workspace for `wasm32-wasip2`, once per process
//! and once at a time across processes (a file lock), into its own target
//! directory `plugins/target` — never the host's, whose lock the calling
//! `cargo test` already holds.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The Wasm target the plugins are built for.
pub const WASM_TARGET: &str = "wasm32-wasip2";

/// Why the plugins could not be built.
#[derive(Debug, Clone, thiserror::Error)]
pub enum BuildError {
    /// The Rust target is not installed.
    #[error(
        "the {WASM_TARGET} target is not installed: run scripts/setup.sh (it runs `rustup target add {WASM_TARGET}`)"
    )]
    TargetMissing,
    /// cargo could not be started or the lock file not taken.
    #[error("cannot build the plugins: {0}")]
    Io(String),
    /// cargo ran and failed.
    #[error(
        "building the plugins failed (cargo build --manifest-path plugins/Cargo.toml --target {WASM_TARGET} --release):\n{0}"
    )]
    Failed(String),
}

/// The root of the checkout being tested: the first folder above the
/// `CARGO_MANIFEST_DIR` that cargo sets for a test or example run that holds
/// `wit/explorllm-plugin.wit` and `plugins/Cargo.toml`; without that variable
/// (an installed binary), the checkout this crate was compiled in.
///
/// Looking at run time matters when checkouts share one target directory
/// (`scripts/env.sh` does): cargo may reuse a test binary compiled in another
/// checkout, and a path fixed at compile time would then read that
/// checkout's files, or fail where it has gone.
pub fn repo_root() -> PathBuf {
    let find = |start: &Path| {
        start
            .ancestors()
            .find(|d| {
                d.join("wit/explorllm-plugin.wit").is_file()
                    && d.join("plugins/Cargo.toml").is_file()
            })
            .map(Path::to_path_buf)
    };
    std::env::var_os("CARGO_MANIFEST_DIR")
        .and_then(|d| find(Path::new(&d)))
        .or_else(|| find(Path::new(env!("CARGO_MANIFEST_DIR"))))
        .unwrap_or_else(|| PathBuf::from("."))
}

/// The `plugins/` workspace of this checkout.
pub fn plugins_dir() -> PathBuf {
    repo_root().join("plugins")
}

/// Where the built components are: `plugins/target/wasm32-wasip2/release`.
pub fn wasm_dir() -> PathBuf {
    plugins_dir()
        .join("target")
        .join(WASM_TARGET)
        .join("release")
}

/// The component of the plugin crate `crate_name` (e.g. `policy-scripted`).
pub fn artifact(crate_name: &str) -> PathBuf {
    wasm_dir().join(format!("{}.wasm", crate_name.replace('-', "_")))
}

/// Builds the plugins workspace unless this process already did; returns
/// [`wasm_dir`]. cargo itself skips what is up to date.
pub fn ensure_built() -> Result<PathBuf, BuildError> {
    static BUILT: OnceLock<Result<PathBuf, BuildError>> = OnceLock::new();
    BUILT.get_or_init(build).clone()
}

fn build() -> Result<PathBuf, BuildError> {
    let dir = plugins_dir();
    let target = dir.join("target");
    std::fs::create_dir_all(&target)
        .map_err(|e| BuildError::Io(format!("{}: {e}", target.display())))?;
    let lock = File::create(target.join(".explorllm-build.lock"))
        .map_err(|e| BuildError::Io(format!("cannot create the build lock: {e}")))?;
    lock.lock()
        .map_err(|e| BuildError::Io(format!("cannot take the build lock: {e}")))?;
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let output = Command::new(cargo)
        .args([
            "build",
            "--quiet",
            "--release",
            "--target",
            WASM_TARGET,
            "--manifest-path",
        ])
        .arg(dir.join("Cargo.toml"))
        .env("CARGO_TARGET_DIR", &target)
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .output()
        .map_err(|e| BuildError::Io(format!("cannot run cargo: {e}")))?;
    drop(lock);
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        if stderr.contains("may not be installed") || stderr.contains("can't find crate for `core`")
        {
            return Err(BuildError::TargetMissing);
        }
        let tail: Vec<&str> = stderr.lines().rev().take(40).collect();
        return Err(BuildError::Failed(
            tail.into_iter().rev().collect::<Vec<_>>().join("\n"),
        ));
    }
    Ok(wasm_dir())
}
