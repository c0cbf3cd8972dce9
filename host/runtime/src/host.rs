//! `PluginHost`: one engine, one linker and the epoch ticker; loads components.

use crate::SandboxLimits;
use crate::adapters::{WasmAlgorithm, WasmDetector, WasmExplorationPolicy, WasmSimBackend};
use crate::bindings;
use crate::inspect::{ComponentReport, inspect};
use crate::state::HostState;
use explorllm_api::{Limit, PluginError, PluginKind};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use std::time::SystemTime;
use wasmtime::component::{Component, HasSelf, InstancePre, Linker};
use wasmtime::{Config, Engine};
use wasmtime_wasi::p2::bindings::{cli, sync::io};

/// Loads plugin components and runs them under one [`SandboxLimits`].
///
/// Creating a host starts one small thread that advances the engine's epoch
/// every `epoch_tick_ms` (this is what enforces the wall-clock deadline);
/// it stops when the host is dropped.
pub struct PluginHost {
    engine: Engine,
    linker: Linker<HostState>,
    limits: SandboxLimits,
    stop_ticker: Arc<AtomicBool>,
    compiled: Mutex<HashMap<FileKey, Component>>,
}

/// A component file as it was when compiled: a file that changed (length or
/// modification time) is compiled again.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct FileKey {
    path: PathBuf,
    len: u64,
    modified: Option<SystemTime>,
}

impl Drop for PluginHost {
    fn drop(&mut self) {
        self.stop_ticker.store(true, Ordering::Relaxed);
    }
}

/// A component that passed the checks, ready to be instantiated.
pub struct LoadedPlugin {
    /// What the component is and imports.
    pub report: ComponentReport,
    pre: InstancePre<HostState>,
    engine: Engine,
    limits: SandboxLimits,
}

/// One Wasm plugin of any kind, adapted to its `explorllm-api` trait.
pub enum WasmPlugin {
    /// World `sim-backend`.
    Sim(WasmSimBackend),
    /// World `object-detector`.
    Detector(WasmDetector),
    /// World `exploration-policy`.
    Policy(WasmExplorationPolicy),
    /// World `rl-algorithm`.
    Algorithm(WasmAlgorithm),
}

struct HasTable;
impl wasmtime::component::HasData for HasTable {
    type Data<'a> = &'a mut wasmtime::component::ResourceTable;
}

fn host_err(what: &str, e: impl std::fmt::Display) -> PluginError {
    PluginError::Host(format!("{what}: {e}"))
}

impl PluginHost {
    /// A host with these limits.
    pub fn new(limits: SandboxLimits) -> Result<Self, PluginError> {
        let mut config = Config::new();
        config
            .wasm_component_model(true)
            .consume_fuel(true)
            .epoch_interruption(true)
            .max_wasm_stack(limits.max_stack_bytes);
        let engine =
            Engine::new(&config).map_err(|e| host_err("cannot create the Wasm engine", e))?;
        let mut linker = Linker::new(&engine);
        link_allowed(&mut linker).map_err(|e| host_err("cannot link the host interfaces", e))?;
        let stop_ticker = Arc::new(AtomicBool::new(false));
        let (weak, stop, tick) = (
            engine.weak(),
            stop_ticker.clone(),
            Duration::from_millis(limits.epoch_tick_ms.max(1)),
        );
        std::thread::Builder::new()
            .name("explorllm-epoch".into())
            .spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(tick);
                    match weak.upgrade() {
                        Some(engine) => engine.increment_epoch(),
                        None => break,
                    }
                }
            })
            .map_err(|e| host_err("cannot start the epoch ticker thread", e))?;
        Ok(PluginHost {
            engine,
            linker,
            limits,
            stop_ticker,
            compiled: Mutex::new(HashMap::new()),
        })
    }

    /// The limits this host applies.
    pub fn limits(&self) -> &SandboxLimits {
        &self.limits
    }

    /// Compiles and checks a component file (see [`PluginHost::load_bytes`]).
    /// A file is compiled once per host: loading it again (a detector
    /// re-created every episode, a config checked before the run) reuses the
    /// compiled code as long as the file's length and modification time are
    /// unchanged; the checks run every time.
    pub fn load(&self, path: &Path) -> Result<LoadedPlugin, PluginError> {
        let meta = std::fs::metadata(path)
            .map_err(|e| host_err(&format!("cannot read plugin {}", path.display()), e))?;
        let key = FileKey {
            path: std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf()),
            len: meta.len(),
            modified: meta.modified().ok(),
        };
        let cached = self.compiled.lock().ok().and_then(|m| m.get(&key).cloned());
        let component = match cached {
            Some(c) => c,
            None => {
                let bytes = std::fs::read(path)
                    .map_err(|e| host_err(&format!("cannot read plugin {}", path.display()), e))?;
                let c = self.compile(&bytes)?;
                if let Ok(mut m) = self.compiled.lock() {
                    m.insert(key, c.clone());
                }
                c
            }
        };
        self.check(component)
    }

    /// Compiles a component and checks it before anything runs: its world
    /// and package version ([`Limit::Version`]) and its imports against the
    /// allow-list ([`Limit::Import`]); then type-checks it against the world.
    pub fn load_bytes(&self, bytes: &[u8]) -> Result<LoadedPlugin, PluginError> {
        let component = self.compile(bytes)?;
        self.check(component)
    }

    fn compile(&self, bytes: &[u8]) -> Result<Component, PluginError> {
        Component::new(&self.engine, bytes).map_err(|e| {
            host_err(
                "not a WebAssembly component (build it for wasm32-wasip2 as a cdylib)",
                format!("{e:#}"),
            )
        })
    }

    fn check(&self, component: Component) -> Result<LoadedPlugin, PluginError> {
        let report = inspect(&self.engine, &component)?;
        let pre = self
            .linker
            .instantiate_pre(&component)
            .map_err(|e| PluginError::Sandbox {
                limit: Limit::Import,
                detail: format!("the component's imports cannot be satisfied: {e:#}"),
            })?;
        Ok(LoadedPlugin {
            report,
            pre,
            engine: self.engine.clone(),
            limits: self.limits.clone(),
        })
    }

    /// Loads a component file and adapts it to its kind's trait.
    pub fn open(&self, path: &Path) -> Result<WasmPlugin, PluginError> {
        self.load(path)?.into_plugin()
    }
}

fn mismatch(kind: PluginKind, e: wasmtime::Error) -> PluginError {
    PluginError::Sandbox {
        limit: Limit::Version,
        detail: format!(
            "the component's exports do not match world {kind} of {}@{}: {e:#}",
            explorllm_api::WIT_PACKAGE,
            explorllm_api::WIT_VERSION
        ),
    }
}

impl LoadedPlugin {
    /// Instantiates it as the adapter of its kind; the first instance is
    /// created now (so a guest that traps at start-up is reported here) and
    /// its `info` read.
    pub fn into_plugin(self) -> Result<WasmPlugin, PluginError> {
        let kind = self.report.kind;
        let (engine, limits) = (self.engine, self.limits);
        Ok(match kind {
            PluginKind::SimBackend => WasmPlugin::Sim(WasmSimBackend::new(
                engine,
                limits,
                bindings::sim::SimBackendPre::new(self.pre).map_err(|e| mismatch(kind, e))?,
            )?),
            PluginKind::ObjectDetector => WasmPlugin::Detector(WasmDetector::new(
                engine,
                limits,
                bindings::detector::ObjectDetectorPre::new(self.pre)
                    .map_err(|e| mismatch(kind, e))?,
            )?),
            PluginKind::ExplorationPolicy => WasmPlugin::Policy(WasmExplorationPolicy::new(
                engine,
                limits,
                bindings::policy::ExplorationPolicyPre::new(self.pre)
                    .map_err(|e| mismatch(kind, e))?,
            )?),
            PluginKind::RlAlgorithm => WasmPlugin::Algorithm(WasmAlgorithm::new(
                engine,
                limits,
                bindings::algorithm::RlAlgorithmPre::new(self.pre)
                    .map_err(|e| mismatch(kind, e))?,
            )?),
        })
    }
}

impl WasmPlugin {
    /// The plugin's kind.
    pub fn kind(&self) -> PluginKind {
        match self {
            WasmPlugin::Sim(_) => PluginKind::SimBackend,
            WasmPlugin::Detector(_) => PluginKind::ObjectDetector,
            WasmPlugin::Policy(_) => PluginKind::ExplorationPolicy,
            WasmPlugin::Algorithm(_) => PluginKind::RlAlgorithm,
        }
    }

    fn wrong(self, want: PluginKind) -> PluginError {
        PluginError::InvalidInput(format!(
            "the component is of world {}, not {want}; name it in the config section of its kind",
            self.kind()
        ))
    }

    /// The sim backend, or an error naming what it is instead.
    pub fn into_sim(self) -> Result<WasmSimBackend, PluginError> {
        match self {
            WasmPlugin::Sim(p) => Ok(p),
            other => Err(other.wrong(PluginKind::SimBackend)),
        }
    }

    /// The detector, or an error naming what it is instead.
    pub fn into_detector(self) -> Result<WasmDetector, PluginError> {
        match self {
            WasmPlugin::Detector(p) => Ok(p),
            other => Err(other.wrong(PluginKind::ObjectDetector)),
        }
    }

    /// The exploration policy, or an error naming what it is instead.
    pub fn into_policy(self) -> Result<WasmExplorationPolicy, PluginError> {
        match self {
            WasmPlugin::Policy(p) => Ok(p),
            other => Err(other.wrong(PluginKind::ExplorationPolicy)),
        }
    }

    /// The algorithm, or an error naming what it is instead.
    pub fn into_algorithm(self) -> Result<WasmAlgorithm, PluginError> {
        match self {
            WasmPlugin::Algorithm(p) => Ok(p),
            other => Err(other.wrong(PluginKind::RlAlgorithm)),
        }
    }
}

/// Defines exactly the interfaces of the allow-list
/// ([`crate::inspect::ALLOWED_WASI`] and this package's `types`), nothing else.
fn link_allowed(l: &mut Linker<HostState>) -> wasmtime::Result<()> {
    use wasmtime_wasi::cli::{WasiCli, WasiCliView};
    bindings::wit::add_to_linker::<HostState, HasSelf<HostState>>(l, |s| s)?;
    io::error::add_to_linker::<HostState, HasTable>(l, |s| s.table())?;
    io::poll::add_to_linker::<HostState, HasTable>(l, |s| s.table())?;
    io::streams::add_to_linker::<HostState, HasTable>(l, |s| s.table())?;
    cli::exit::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::environment::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::stdin::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::stdout::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::stderr::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::terminal_input::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::terminal_output::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::terminal_stdin::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::terminal_stdout::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    cli::terminal_stderr::add_to_linker::<HostState, WasiCli>(l, HostState::cli)?;
    use wasmtime_wasi::p2::bindings::random;
    use wasmtime_wasi::random::WasiRandom;
    random::random::add_to_linker::<HostState, WasiRandom>(l, HostState::random)?;
    random::insecure::add_to_linker::<HostState, WasiRandom>(l, HostState::random)?;
    random::insecure_seed::add_to_linker::<HostState, WasiRandom>(l, HostState::random)?;
    Ok(())
}
