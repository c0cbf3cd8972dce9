//! Building generated source into a Wasm component, offline and contained.
//!
//! The fixed template crate (`plugins/policy-template`) is copied into a
//! fresh temporary directory, the three generated files replace
//! `generated/src/{high_level,pick,place}.rs`, and
//! `cargo build --offline --target wasm32-wasip2 --release` runs there with
//! a scrubbed environment, in its own process group, under a timeout and
//! (on Linux) under resource limits that every compiler process inherits
//! (set by `ulimit` in a `/bin/sh` that then `exec`s cargo):
//! address space and the size of any file written, so that generated code
//! cannot make the compiler eat the machine's memory or disk (a `static` of
//! a few GiB is evaluated at compile time and written into the object
//! files). The build shares one target directory across candidates, so only the
//! generated crate and the component recompile (warm builds take seconds),
//! and finished components are cached by a hash of everything that goes
//! into them.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use sha2::{Digest, Sha256};

use super::screen::{Rejection, screen};

/// The line put before every generated file, so generated code needs no imports.
pub const PRELUDE_LINE: &str = "use explorllm_policy_sdk::prelude::*;";

/// Version of the way sources are inserted into the template; part of the cache key.
pub const TEMPLATE_LAYOUT_VERSION: u32 = 2;

/// One candidate's three generated files.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Sources {
    /// `high_level` (the high-level program).
    pub high_level: String,
    /// `pick_affordance` (low level, pick).
    pub pick: String,
    /// `place_affordance` (low level, place).
    pub place: String,
}

impl Sources {
    /// `(module name, source)` in a fixed order.
    pub fn modules(&self) -> [(&'static str, &str); 3] {
        [
            ("high_level", &self.high_level),
            ("pick", &self.pick),
            ("place", &self.place),
        ]
    }
}

/// Where the template lives and how builds run.
#[derive(Debug, Clone)]
pub struct BuildConfig {
    /// The `plugins/` directory of the repository (holds `sdk`, `policy-sdk`,
    /// `policy-template`, `Cargo.lock`).
    pub plugins_dir: PathBuf,
    /// Shared cargo target directory of candidate builds.
    pub target_dir: PathBuf,
    /// Where finished components are kept, named by their source hash.
    pub cache_dir: PathBuf,
    /// Wall-clock limit of one build. Default 300 s: a cold build of the
    /// template's dependencies takes about 40 s on 2 cores, a warm one about 1 s.
    pub timeout: Duration,
    /// Address-space limit of cargo and each compiler process, bytes
    /// (`ulimit -v`, Linux only; `None` = no limit). Default 4 GiB: a cold
    /// build of the template's dependencies peaks at about 0.6 GiB resident
    /// and 2 GiB of address space per process on 2 cores.
    pub memory_limit_bytes: Option<u64>,
    /// Largest file any build process may write, bytes (`ulimit -f`,
    /// Linux only; `None` = no limit). Default 256 MiB: the largest file of
    /// a cold template build (wasmparser's rlib) is about 25 MiB.
    pub file_size_limit_bytes: Option<u64>,
}

/// Default of [`BuildConfig::memory_limit_bytes`].
pub const DEFAULT_BUILD_MEMORY_LIMIT: u64 = 4 << 30;
/// Default of [`BuildConfig::file_size_limit_bytes`].
pub const DEFAULT_BUILD_FILE_SIZE_LIMIT: u64 = 256 << 20;

impl BuildConfig {
    /// The defaults for a repository at `repo_root`: target and cache
    /// directories under `$HOME/.cache/explorllm/`.
    pub fn for_repo(repo_root: &Path) -> Self {
        let base = std::env::var_os("HOME")
            .map(PathBuf::from)
            .unwrap_or_else(std::env::temp_dir)
            .join(".cache/explorllm");
        BuildConfig {
            plugins_dir: repo_root.join("plugins"),
            target_dir: base.join("policy-target"),
            cache_dir: base.join("policy-cache"),
            timeout: Duration::from_secs(300),
            memory_limit_bytes: Some(DEFAULT_BUILD_MEMORY_LIMIT),
            file_size_limit_bytes: Some(DEFAULT_BUILD_FILE_SIZE_LIMIT),
        }
    }
}

/// A built component.
#[derive(Debug, Clone, PartialEq)]
pub struct Built {
    /// The component file (in the cache directory).
    pub wasm: PathBuf,
    /// Hex SHA-256 naming this build.
    pub hash: String,
    /// Seconds the build took (0 when it came from the cache).
    pub seconds: f64,
    /// True when the component was already in the cache.
    pub cached: bool,
}

/// Why a candidate did not become a component.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompileError {
    /// The static screen refused a module; nothing was compiled.
    #[error("{module}.rs: {rejection}")]
    Rejected {
        /// Which generated file.
        module: String,
        /// What was refused.
        rejection: Rejection,
    },
    /// rustc refused the code; `errors` is normalised (see [`normalise_errors`]).
    #[error("the generated code does not compile:\n{errors}")]
    Failed {
        /// The compiler's error lines, with temporary paths removed.
        errors: String,
    },
    /// The build ran past its time limit and was killed.
    #[error("the build ran past its {0:?} limit and was killed")]
    Timeout(Duration),
    /// A compiler process hit the build's memory or file-size limit (see
    /// [`BuildConfig::memory_limit_bytes`]); the code asks the compiler for
    /// more than a policy needs, e.g. a huge `static` array.
    #[error(
        "the build hit its {limit} limit: {detail}; the generated code asks the compiler for more than a policy needs (e.g. a huge static array)"
    )]
    OverLimit {
        /// Which limit: `memory` or `file size`.
        limit: &'static str,
        /// The compiler's own words.
        detail: String,
    },
    /// The template, the toolchain or the file system failed us.
    #[error("cannot build policy components: {0}")]
    Setup(String),
}

/// Only one build at a time per process: the shared target directory holds
/// one output file per crate name.
static BUILD_LOCK: Mutex<()> = Mutex::new(());

/// Template files hashed into every cache key, relative to `plugins/`.
const TEMPLATE_INPUTS: &[&str] = &[
    "Cargo.lock",
    "policy-template/Cargo.toml",
    "policy-template/src/lib.rs",
    "policy-template/generated/Cargo.toml",
    "policy-template/generated/src/lib.rs",
    "policy-sdk/Cargo.toml",
    "policy-sdk/src/lib.rs",
    "policy-sdk/src/state.rs",
    "policy-sdk/src/image.rs",
    "sdk/Cargo.toml",
    "sdk/src/lib.rs",
    "sdk/src/conv.rs",
    "../wit/explorllm-plugin.wit",
];

/// Builds policy components from the template.
#[derive(Debug, Clone)]
pub struct Builder {
    cfg: BuildConfig,
}

impl Builder {
    /// A builder; checks that the template is where `cfg` says.
    pub fn new(cfg: BuildConfig) -> Result<Self, CompileError> {
        let lib = cfg.plugins_dir.join("policy-template/src/lib.rs");
        if !lib.is_file() {
            return Err(CompileError::Setup(format!(
                "the policy template is missing ({} not found); pass the repository root",
                lib.display()
            )));
        }
        Ok(Builder { cfg })
    }

    /// The configuration in use.
    pub fn config(&self) -> &BuildConfig {
        &self.cfg
    }

    /// The cache key of `sources`: SHA-256 over the layout version, the
    /// template's inputs and the three sources.
    pub fn hash(&self, sources: &Sources) -> Result<String, CompileError> {
        let mut h = Sha256::new();
        h.update(format!("layout {TEMPLATE_LAYOUT_VERSION}\n"));
        for rel in TEMPLATE_INPUTS {
            let path = self.cfg.plugins_dir.join(rel);
            let bytes = std::fs::read(&path).unwrap_or_default();
            h.update(format!("{rel} {}\n", bytes.len()));
            h.update(&bytes);
        }
        for (name, src) in sources.modules() {
            h.update(format!("{name} {}\n", src.len()));
            h.update(src.as_bytes());
        }
        Ok(hex::encode(h.finalize()))
    }

    /// Screens `sources`, then builds (or fetches from the cache) their component.
    pub fn build(&self, sources: &Sources) -> Result<Built, CompileError> {
        for (module, src) in sources.modules() {
            screen(src).map_err(|rejection| CompileError::Rejected {
                module: module.to_string(),
                rejection,
            })?;
        }
        let hash = self.hash(sources)?;
        let cached = self.cfg.cache_dir.join(format!("{hash}.wasm"));
        if cached.is_file() {
            return Ok(Built {
                wasm: cached,
                hash,
                seconds: 0.0,
                cached: true,
            });
        }
        let _guard = BUILD_LOCK.lock().unwrap_or_else(|p| p.into_inner());
        let start = Instant::now();
        let dir = tempfile::Builder::new()
            .prefix("explorllm-policy-")
            .tempdir()
            .map_err(|e| CompileError::Setup(format!("cannot make a temporary directory: {e}")))?;
        // A package name per source hash gives every build its own output
        // file, so two processes sharing the target directory cannot copy
        // each other's component.
        let package = format!("explorllm-policy-{}", &hash[..16]);
        self.write_workspace(dir.path(), sources, &package)?;
        self.run_cargo(dir.path(), &package)?;
        let out = self
            .cfg
            .target_dir
            .join("wasm32-wasip2/release")
            .join(format!("{}.wasm", package.replace('-', "_")));
        std::fs::create_dir_all(&self.cfg.cache_dir).map_err(|e| {
            CompileError::Setup(format!(
                "cannot create {}: {e}",
                self.cfg.cache_dir.display()
            ))
        })?;
        let tmp = self.cfg.cache_dir.join(format!("{hash}.wasm.part"));
        std::fs::copy(&out, &tmp)
            .and_then(|_| std::fs::rename(&tmp, &cached))
            .map_err(|e| CompileError::Setup(format!("cannot store {}: {e}", out.display())))?;
        Ok(Built {
            wasm: cached,
            hash,
            seconds: start.elapsed().as_secs_f64(),
            cached: false,
        })
    }

    /// Lays out the build: a root manifest (workspace, profile), the copied
    /// template with absolute paths to the SDKs, the generated files, the lock file.
    fn write_workspace(
        &self,
        dir: &Path,
        sources: &Sources,
        package: &str,
    ) -> Result<(), CompileError> {
        let io = |what: &str, e: std::io::Error| CompileError::Setup(format!("{what}: {e}"));
        let plugins = std::fs::canonicalize(&self.cfg.plugins_dir)
            .map_err(|e| io("cannot resolve the plugins directory", e))?;
        let abs = |p: PathBuf| p.to_string_lossy().replace('\\', "/");
        let sdk = abs(plugins.join("sdk"));
        let policy_sdk = abs(plugins.join("policy-sdk"));
        let api = abs(plugins.join("../host/api"));
        let api = std::fs::canonicalize(&api).map(abs).unwrap_or(api);
        let template = plugins.join("policy-template");
        let component = dir.join("component");
        let generated = component.join("generated");
        std::fs::create_dir_all(component.join("src")).map_err(|e| io("mkdir", e))?;
        std::fs::create_dir_all(generated.join("src")).map_err(|e| io("mkdir", e))?;

        let read = |p: PathBuf| {
            std::fs::read_to_string(&p).map_err(|e| io(&format!("cannot read {}", p.display()), e))
        };
        let manifest = read(template.join("Cargo.toml"))?
            .replace(
                "name = \"explorllm-policy-template\"",
                &format!("name = \"{package}\""),
            )
            .replace("path = \"../sdk\"", &format!("path = \"{sdk}\""))
            .replace("path = \"../../host/api\"", &format!("path = \"{api}\""))
            .replace(
                "path = \"../policy-sdk\"",
                &format!("path = \"{policy_sdk}\""),
            );
        let gen_manifest = read(template.join("generated/Cargo.toml"))?.replace(
            "path = \"../../policy-sdk\"",
            &format!("path = \"{policy_sdk}\""),
        );
        let write = |p: PathBuf, text: &str| {
            std::fs::write(&p, text).map_err(|e| io(&format!("cannot write {}", p.display()), e))
        };
        write(component.join("Cargo.toml"), &manifest)?;
        write(
            component.join("src/lib.rs"),
            &read(template.join("src/lib.rs"))?,
        )?;
        write(generated.join("Cargo.toml"), &gen_manifest)?;
        write(
            generated.join("src/lib.rs"),
            &read(template.join("generated/src/lib.rs"))?,
        )?;
        for (name, src) in sources.modules() {
            write(
                generated.join(format!("src/{name}.rs")),
                &format!("{PRELUDE_LINE}\n{src}\n"),
            )?;
        }
        write(dir.join("Cargo.toml"), ROOT_MANIFEST)?;
        let lock = plugins.join("Cargo.lock");
        if lock.is_file() {
            write(dir.join("Cargo.lock"), &read(lock)?)?;
        }
        Ok(())
    }

    fn run_cargo(&self, dir: &Path, package: &str) -> Result<(), CompileError> {
        let mut cmd = limited_command(
            cargo_program(),
            self.cfg.memory_limit_bytes,
            self.cfg.file_size_limit_bytes,
        );
        cmd.current_dir(dir)
            .args([
                "build",
                "--offline",
                "--target",
                "wasm32-wasip2",
                "--release",
                "--message-format=short",
                "-p",
                package,
            ])
            .env_clear()
            .env("CARGO_TARGET_DIR", &self.cfg.target_dir)
            .env("CARGO_NET_OFFLINE", "true")
            .env("CARGO_TERM_COLOR", "never")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        // Only what finds the toolchain and the offline registry survives.
        for key in [
            "PATH",
            "HOME",
            "CARGO_HOME",
            "RUSTUP_HOME",
            "RUSTUP_TOOLCHAIN",
        ] {
            if let Some(v) = std::env::var_os(key) {
                cmd.env(key, v);
            }
        }
        #[cfg(target_os = "linux")]
        {
            use std::os::unix::process::CommandExt;
            cmd.process_group(0);
        }
        let mut child = cmd
            .spawn()
            .map_err(|e| CompileError::Setup(format!("cannot run cargo: {e}")))?;
        // Drain the pipes on threads so a chatty build cannot block on a full pipe.
        let mut stderr = child.stderr.take().expect("piped");
        let mut stdout = child.stdout.take().expect("piped");
        let err_reader = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = std::io::Read::read_to_string(&mut stderr, &mut s);
            s
        });
        let out_reader = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = std::io::Read::read_to_string(&mut stdout, &mut s);
            s
        });
        let deadline = Instant::now() + self.cfg.timeout;
        let status = loop {
            match child.try_wait() {
                Ok(Some(status)) => break status,
                Ok(None) if Instant::now() >= deadline => {
                    kill_group(&mut child);
                    let _ = child.wait();
                    return Err(CompileError::Timeout(self.cfg.timeout));
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(20)),
                Err(e) => return Err(CompileError::Setup(format!("waiting for cargo: {e}"))),
            }
        };
        let stderr = err_reader.join().unwrap_or_default();
        let _ = out_reader.join();
        if status.success() {
            return Ok(());
        }
        if let Some(e) = over_limit(&stderr) {
            if let (
                CompileError::OverLimit {
                    limit: "file size", ..
                },
                Some(cap),
            ) = (&e, self.cfg.file_size_limit_bytes)
            {
                remove_truncated(&self.cfg.target_dir, cap);
            }
            return Err(e);
        }
        let errors = normalise_errors(&stderr);
        if errors.is_empty() {
            return Err(CompileError::Setup(format!(
                "cargo failed without compiler errors ({status}); its output ends:\n{}{}",
                tail(&stderr, 20),
                offline_hint(&stderr)
            )));
        }
        Err(CompileError::Failed { errors })
    }
}

/// What to do when the offline build could not resolve a dependency: the
/// candidate builds never touch the network, so the plugins' crates must be
/// in cargo's cache first (a fresh clone has not fetched them yet).
fn offline_hint(stderr: &str) -> &'static str {
    if stderr.contains("offline") && !stderr.contains("error[E") {
        "\nhint: the plugins' dependencies are not in cargo's cache; fetch them once \
         (`cargo fetch --manifest-path plugins/Cargo.toml`, or build the plugins with \
         `cargo build --manifest-path plugins/Cargo.toml --target wasm32-wasip2 --release`, \
         as scripts/main.sh does) and run this again"
    } else {
        ""
    }
}

/// The workspace manifest of a candidate build: no build scripts anywhere in
/// the generated crate, the plugins' release profile.
const ROOT_MANIFEST: &str = r#"[workspace]
resolver = "3"
members = ["component", "component/generated"]

[workspace.package]
version = "0.1.0"
edition = "2024"
rust-version = "1.95"
license = "Apache-2.0"

[workspace.lints.rust]
unsafe_code = "deny"
missing_docs = "warn"

[workspace.lints.clippy]
all = { level = "warn", priority = -1 }

[profile.release]
opt-level = 3
debug = false
strip = "debuginfo"
panic = "abort"
codegen-units = 1
"#;

/// Recognises a compiler killed by one of the build's resource limits:
/// an allocation refused under `RLIMIT_AS` (rustc prints `memory
/// allocation of N bytes failed`, or LLVM `out of memory`, then aborts;
/// constant evaluation reports `tried to allocate more memory than
/// available to compiler`) or
/// a write past `RLIMIT_FSIZE` (`SIGXFSZ`, or `File too large` when the
/// signal is ignored).
fn over_limit(stderr: &str) -> Option<CompileError> {
    // (what the output says, which limit, what to report instead of the
    // line: a signal line carries the whole rustc command line).
    const KILLED: Option<&str> =
        Some("a compiler process was killed by SIGXFSZ for writing past it");
    const SIGNS: [(&str, &str, Option<&str>); 8] = [
        ("memory allocation of", "memory", None),
        ("more memory than available to compiler", "memory", None),
        ("LLVM ERROR: out of memory", "memory", None),
        ("Cannot allocate memory", "memory", None),
        // Cargo names the signal by number only: 25 is SIGXFSZ on Linux.
        ("(signal: 25", "file size", KILLED),
        ("SIGXFSZ", "file size", KILLED),
        ("File too large", "file size", None),
        ("File size limit exceeded", "file size", None),
    ];
    SIGNS.iter().find_map(|&(needle, limit, fixed)| {
        let line = stderr.lines().find(|l| l.contains(needle))?;
        let detail = fixed.unwrap_or(line.trim()).to_string();
        Some(CompileError::OverLimit { limit, detail })
    })
}

/// Removes what a compiler killed at the file-size limit leaves in the
/// shared target directory: files that reached the limit (a write stops
/// exactly there, and a legitimate output is smaller) and the temporary
/// `rmeta*` directories they were written in, when left empty.
fn remove_truncated(target_dir: &Path, cap: u64) {
    let mut stack = vec![target_dir.to_path_buf()];
    let mut dirs = Vec::new();
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let Ok(meta) = e.metadata() else { continue };
            if meta.is_dir() {
                if e.file_name().to_string_lossy().starts_with("rmeta") {
                    dirs.push(e.path());
                }
                stack.push(e.path());
            } else if meta.len() >= cap {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    for d in dirs {
        // Only succeeds when empty.
        let _ = std::fs::remove_dir(d);
    }
}

/// A command that runs `program` under the build's resource limits. On
/// Linux `/bin/sh` sets them with `ulimit` (`-v` in KiB, `-f` in 512-byte
/// blocks, as POSIX `sh` counts) and `exec`s the program, so cargo keeps
/// the shell's process id and process group and every compiler process it
/// starts inherits the limits; no unsafe code is needed. Elsewhere, or
/// without limits, the program runs directly.
fn limited_command(program: PathBuf, memory: Option<u64>, file_size: Option<u64>) -> Command {
    if !cfg!(target_os = "linux") || (memory.is_none() && file_size.is_none()) {
        return Command::new(program);
    }
    let mut script = String::new();
    if let Some(b) = memory {
        script.push_str(&format!("ulimit -v {} && ", (b / 1024).max(1)));
    }
    if let Some(b) = file_size {
        script.push_str(&format!("ulimit -f {} && ", (b / 512).max(1)));
    }
    script.push_str("exec \"$0\" \"$@\"");
    let mut cmd = Command::new("/bin/sh");
    cmd.arg("-c").arg(script).arg(program);
    cmd
}

/// `cargo` from `$CARGO` (set when running under cargo) or the PATH.
fn cargo_program() -> PathBuf {
    std::env::var_os("CARGO")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("cargo"))
}

fn kill_group(child: &mut std::process::Child) {
    let pid = child.id();
    // The child was spawned as the leader of its own process group: kill
    // the group (cargo and its rustc children), but only after checking
    // that the group is really the child's, and with `--` so that the
    // negative id cannot be read as an option (procps `kill -KILL -N`
    // without `--` misparses N and can signal every process).
    if pid > 1 && process_group_of(pid) == Some(pid) {
        let _ = Command::new("kill")
            .args(["-s", "KILL", "--", &format!("-{pid}")])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
    }
    let _ = child.kill();
}

/// The process group of `pid`, from `/proc/PID/stat` (Linux); `None` elsewhere.
fn process_group_of(pid: u32) -> Option<u32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name: state, ppid, pgrp, ...
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(2)?.parse().ok()
}

fn tail(text: &str, n: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// The compiler's error lines in a form that does not depend on where the
/// build ran: `pick.rs:3:5: error[E0425]: cannot find value ...`, with line
/// numbers counted in the generated file as the model wrote it (the
/// prelude line removed), at most 20 lines, warnings dropped.
pub fn normalise_errors(stderr: &str) -> String {
    let mut out = Vec::new();
    for line in stderr.lines() {
        let line = line.trim();
        let Some(pos) = line.find(": error") else {
            continue;
        };
        let (location, message) = line.split_at(pos);
        let message = &message[2..];
        // location = ".../generated/src/pick.rs:4:5"
        let mut parts = location.rsplitn(3, ':');
        let col = parts.next().unwrap_or("");
        let row = parts.next().unwrap_or("");
        let file = parts.next().unwrap_or(location);
        let name = file.rsplit('/').next().unwrap_or(file);
        let located = match row.parse::<usize>() {
            Ok(r) if file.contains("generated/src/") && name != "lib.rs" => {
                format!("{name}:{}:{col}", r.saturating_sub(1).max(1))
            }
            Ok(r) => format!("{name}:{r}:{col}"),
            Err(_) => name.to_string(),
        };
        out.push(format!("{located}: {message}"));
        if out.len() == 20 {
            break;
        }
    }
    out.join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_lose_their_temporary_paths() {
        let stderr = "   Compiling explorllm-policy-generated v0.1.0 (/tmp/explorllm-policy-abc/component/generated)\n\
component/generated/src/pick.rs:4:5: error[E0425]: cannot find value `foo` in this scope\n\
component/generated/src/pick.rs:9:1: warning: unused variable: `x`\n\
/tmp/explorllm-policy-abc/component/generated/src/high_level.rs:2:10: error[E0308]: mismatched types\n\
error: could not compile `explorllm-policy-generated` (lib) due to 2 previous errors\n";
        assert_eq!(
            normalise_errors(stderr),
            "pick.rs:3:5: error[E0425]: cannot find value `foo` in this scope\n\
high_level.rs:1:10: error[E0308]: mismatched types"
        );
    }

    #[test]
    fn an_unfetched_dependency_says_how_to_fetch_it() {
        let stderr = "error: failed to select a version for the requirement `wit-bindgen = \"^0.64.1\"`\n\
As a reminder, you're using offline mode (--offline) which can sometimes cause surprising resolution failures\n";
        assert!(offline_hint(stderr).contains("cargo fetch --manifest-path plugins/Cargo.toml"));
        let compiler = "error[E0425]: cannot find value `foo`\nnote: built offline\n";
        assert_eq!(offline_hint(compiler), "");
        assert_eq!(offline_hint("error: linker `cc` not found\n"), "");
    }
}
