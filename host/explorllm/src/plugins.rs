//! Plugin selection: `builtin:NAME` or `wasm:PATH` per kind, and the
//! registry that turns such a string (plus its settings) into a trait object.
//!
//! The registry holds factories. This crate registers its own built-ins
//! ([`crate::toy`], [`crate::perception::DefaultPerception`] and, in
//! [`crate::builtins`], the simulator, detectors, SAC and the Wasm loaders); the binary
//! adds the other crates' built-ins and a Wasm loader, so that this crate
//! stays testable on its own.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use explorllm_api::{Algorithm, Detector, ExplorationPolicy, PluginError, PluginInfo, SimBackend};
use serde::{Deserialize, Serialize};

use crate::perception::Perception;
use crate::planner::Planner;

/// Where a plugin comes from.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum PluginSpec {
    /// A native built-in, by name.
    Builtin(String),
    /// A WebAssembly component file.
    Wasm(PathBuf),
}

impl PluginSpec {
    /// Parses `builtin:NAME` or `wasm:PATH`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let text = text.trim();
        if let Some(name) = text.strip_prefix("builtin:") {
            if name.is_empty() {
                return Err("`builtin:` needs a name, e.g. `builtin:sac`".into());
            }
            Ok(PluginSpec::Builtin(name.to_string()))
        } else if let Some(path) = text.strip_prefix("wasm:") {
            if path.is_empty() {
                return Err("`wasm:` needs a path, e.g. `wasm:policies/sh.wasm`".into());
            }
            Ok(PluginSpec::Wasm(PathBuf::from(path)))
        } else {
            Err(format!(
                "`{text}` is not a plugin; write `builtin:NAME` or `wasm:PATH`"
            ))
        }
    }

    /// The same spec with a relative Wasm path made relative to `dir`.
    pub fn resolved(&self, dir: &Path) -> Self {
        match self {
            PluginSpec::Wasm(p) if p.is_relative() => PluginSpec::Wasm(dir.join(p)),
            other => other.clone(),
        }
    }
}

impl std::fmt::Display for PluginSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PluginSpec::Builtin(n) => write!(f, "builtin:{n}"),
            PluginSpec::Wasm(p) => write!(f, "wasm:{}", p.display()),
        }
    }
}

impl Serialize for PluginSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for PluginSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        PluginSpec::parse(&text).map_err(serde::de::Error::custom)
    }
}

/// Why a plugin could not be created.
#[derive(Debug, thiserror::Error)]
pub enum RegistryError {
    /// No built-in of that kind has that name.
    #[error("there is no built-in {kind} called `{name}`; built-ins of this kind: {known}")]
    UnknownBuiltin {
        /// Plugin kind.
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: String,
    },
    /// `wasm:` was asked for but no loader is registered, or the file is missing.
    #[error("cannot load {kind} from {path}: {reason}")]
    Wasm {
        /// Plugin kind.
        kind: &'static str,
        /// The component file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The plugin refused its settings (or failed to start).
    #[error("{kind} {spec} refused its settings: {reason}")]
    Configure {
        /// Plugin kind.
        kind: &'static str,
        /// The spec.
        spec: String,
        /// The plugin's error (in the message, not a separate source, so
        /// that a reported chain says it once).
        reason: PluginError,
    },
}

/// A built-in as `explorllm plugins list` shows it.
#[derive(Debug, Clone)]
pub struct BuiltinEntry {
    /// The kind, e.g. `simulator backend`.
    pub kind: &'static str,
    /// The config section(s) that can name it, e.g. `[sim]`.
    pub section: &'static str,
    /// The name after `builtin:`.
    pub name: String,
    /// What the plugin reports (name, version, description), when it has `info`.
    pub info: Option<PluginInfo>,
    /// Why it could not be made with empty settings, if it could not.
    pub error: Option<String>,
}

type Factory<T> = Arc<dyn Fn(&str) -> Result<Box<T>, PluginError> + Send + Sync>;
type WasmFactory<T> = Arc<dyn Fn(&Path) -> Result<Box<T>, PluginError> + Send + Sync>;

/// Factories for one plugin kind.
struct Kind<T: ?Sized> {
    name: &'static str,
    builtins: BTreeMap<String, Factory<T>>,
    wasm: Option<WasmFactory<T>>,
}

impl<T: ?Sized> Clone for Kind<T> {
    fn clone(&self) -> Self {
        Kind {
            name: self.name,
            builtins: self.builtins.clone(),
            wasm: self.wasm.clone(),
        }
    }
}

impl<T: ?Sized> Kind<T> {
    fn new(name: &'static str) -> Self {
        Kind {
            name,
            builtins: BTreeMap::new(),
            wasm: None,
        }
    }

    fn create(
        &self,
        spec: &PluginSpec,
        settings: &str,
        configure: impl Fn(&mut T, &str) -> Result<(), PluginError>,
    ) -> Result<Box<T>, RegistryError> {
        match spec {
            PluginSpec::Builtin(name) => {
                let f = self
                    .builtins
                    .get(name)
                    .ok_or_else(|| RegistryError::UnknownBuiltin {
                        kind: self.name,
                        name: name.clone(),
                        known: self.builtins.keys().cloned().collect::<Vec<_>>().join(", "),
                    })?;
                f(settings).map_err(|reason| RegistryError::Configure {
                    kind: self.name,
                    spec: spec.to_string(),
                    reason,
                })
            }
            PluginSpec::Wasm(path) => {
                if !path.exists() {
                    return Err(RegistryError::Wasm {
                        kind: self.name,
                        path: path.clone(),
                        reason: "the file does not exist".into(),
                    });
                }
                let loader = self.wasm.as_ref().ok_or_else(|| RegistryError::Wasm {
                    kind: self.name,
                    path: path.clone(),
                    reason: "this build registers no Wasm loader for this kind".into(),
                })?;
                let mut p = loader(path).map_err(|e| RegistryError::Wasm {
                    kind: self.name,
                    path: path.clone(),
                    reason: e.to_string(),
                })?;
                configure(&mut p, settings).map_err(|reason| RegistryError::Configure {
                    kind: self.name,
                    spec: spec.to_string(),
                    reason,
                })?;
                Ok(p)
            }
        }
    }
}

/// Every factory a config can name.
#[derive(Clone)]
pub struct Registry {
    sims: Kind<dyn SimBackend>,
    detectors: Kind<dyn Detector>,
    policies: Kind<dyn ExplorationPolicy>,
    algorithms: Kind<dyn Algorithm>,
    perceptions: Kind<dyn Perception>,
    planners: Kind<dyn Planner>,
}

impl Default for Registry {
    fn default() -> Self {
        Self::with_builtins()
    }
}

impl Registry {
    /// An empty registry.
    pub fn empty() -> Self {
        Registry {
            sims: Kind::new("simulator backend"),
            detectors: Kind::new("detector"),
            policies: Kind::new("exploration policy"),
            algorithms: Kind::new("algorithm"),
            perceptions: Kind::new("perception"),
            planners: Kind::new("planner"),
        }
    }

    /// A registry with this crate's own built-ins: the toy tabletop family
    /// (see [`crate::toy`]), the project's perception, the template planner,
    /// and everything [`crate::builtins::register`] adds.
    pub fn with_builtins() -> Self {
        let mut r = Self::empty();
        crate::toy::register(&mut r);
        crate::builtins::register(&mut r);
        r.add_perception("default", || {
            Ok(Box::new(crate::perception::DefaultPerception::default()))
        });
        r.add_planner("template", || Ok(Box::new(crate::planner::TemplatePlanner)));
        r
    }

    /// Registers a built-in SimBackend: `f` makes a fresh one and the
    /// registry then passes it the settings through `configure`.
    pub fn add_sim(
        &mut self,
        name: &str,
        f: impl Fn() -> Result<Box<dyn SimBackend>, PluginError> + Send + Sync + 'static,
    ) {
        self.add_sim_with_settings(name, move |s| {
            let mut p = f()?;
            p.configure(s)?;
            Ok(p)
        });
    }

    /// Registers a built-in SimBackend whose factory takes the settings text itself.
    pub fn add_sim_with_settings(
        &mut self,
        name: &str,
        f: impl Fn(&str) -> Result<Box<dyn SimBackend>, PluginError> + Send + Sync + 'static,
    ) {
        self.sims.builtins.insert(name.into(), Arc::new(f));
    }
    /// Registers a built-in Detector: `f` makes a fresh one and the
    /// registry then passes it the settings through `configure`.
    pub fn add_detector(
        &mut self,
        name: &str,
        f: impl Fn() -> Result<Box<dyn Detector>, PluginError> + Send + Sync + 'static,
    ) {
        self.add_detector_with_settings(name, move |s| {
            let mut p = f()?;
            p.configure(s)?;
            Ok(p)
        });
    }

    /// Registers a built-in Detector whose factory takes the settings text itself.
    pub fn add_detector_with_settings(
        &mut self,
        name: &str,
        f: impl Fn(&str) -> Result<Box<dyn Detector>, PluginError> + Send + Sync + 'static,
    ) {
        self.detectors.builtins.insert(name.into(), Arc::new(f));
    }
    /// Registers a built-in ExplorationPolicy: `f` makes a fresh one and the
    /// registry then passes it the settings through `configure`.
    pub fn add_policy(
        &mut self,
        name: &str,
        f: impl Fn() -> Result<Box<dyn ExplorationPolicy>, PluginError> + Send + Sync + 'static,
    ) {
        self.add_policy_with_settings(name, move |s| {
            let mut p = f()?;
            p.configure(s)?;
            Ok(p)
        });
    }

    /// Registers a built-in ExplorationPolicy whose factory takes the settings text itself.
    pub fn add_policy_with_settings(
        &mut self,
        name: &str,
        f: impl Fn(&str) -> Result<Box<dyn ExplorationPolicy>, PluginError> + Send + Sync + 'static,
    ) {
        self.policies.builtins.insert(name.into(), Arc::new(f));
    }
    /// Registers a built-in Algorithm: `f` makes a fresh one and the
    /// registry then passes it the settings through `configure`.
    pub fn add_algorithm(
        &mut self,
        name: &str,
        f: impl Fn() -> Result<Box<dyn Algorithm>, PluginError> + Send + Sync + 'static,
    ) {
        self.add_algorithm_with_settings(name, move |s| {
            let mut p = f()?;
            p.configure(s)?;
            Ok(p)
        });
    }

    /// Registers a built-in Algorithm whose factory takes the settings text itself.
    pub fn add_algorithm_with_settings(
        &mut self,
        name: &str,
        f: impl Fn(&str) -> Result<Box<dyn Algorithm>, PluginError> + Send + Sync + 'static,
    ) {
        self.algorithms.builtins.insert(name.into(), Arc::new(f));
    }
    /// Registers a built-in Perception: `f` makes a fresh one and the
    /// registry then passes it the settings through `configure`.
    pub fn add_perception(
        &mut self,
        name: &str,
        f: impl Fn() -> Result<Box<dyn Perception>, PluginError> + Send + Sync + 'static,
    ) {
        self.add_perception_with_settings(name, move |s| {
            let mut p = f()?;
            p.configure(s)?;
            Ok(p)
        });
    }

    /// Registers a built-in Perception whose factory takes the settings text itself.
    pub fn add_perception_with_settings(
        &mut self,
        name: &str,
        f: impl Fn(&str) -> Result<Box<dyn Perception>, PluginError> + Send + Sync + 'static,
    ) {
        self.perceptions.builtins.insert(name.into(), Arc::new(f));
    }
    /// Registers a built-in Planner: `f` makes a fresh one and the
    /// registry then passes it the settings through `configure`.
    pub fn add_planner(
        &mut self,
        name: &str,
        f: impl Fn() -> Result<Box<dyn Planner>, PluginError> + Send + Sync + 'static,
    ) {
        self.add_planner_with_settings(name, move |s| {
            let p = f()?;
            let _ = s;
            Ok(p)
        });
    }

    /// Registers a built-in Planner whose factory takes the settings text itself.
    pub fn add_planner_with_settings(
        &mut self,
        name: &str,
        f: impl Fn(&str) -> Result<Box<dyn Planner>, PluginError> + Send + Sync + 'static,
    ) {
        self.planners.builtins.insert(name.into(), Arc::new(f));
    }

    /// Registers the Wasm loaders (normally the runtime crate's adapters).
    pub fn set_wasm_loaders(
        &mut self,
        sim: impl Fn(&Path) -> Result<Box<dyn SimBackend>, PluginError> + Send + Sync + 'static,
        detector: impl Fn(&Path) -> Result<Box<dyn Detector>, PluginError> + Send + Sync + 'static,
        policy: impl Fn(&Path) -> Result<Box<dyn ExplorationPolicy>, PluginError>
        + Send
        + Sync
        + 'static,
        algorithm: impl Fn(&Path) -> Result<Box<dyn Algorithm>, PluginError> + Send + Sync + 'static,
    ) {
        self.sims.wasm = Some(Arc::new(sim));
        self.detectors.wasm = Some(Arc::new(detector));
        self.policies.wasm = Some(Arc::new(policy));
        self.algorithms.wasm = Some(Arc::new(algorithm));
    }

    /// Names of every built-in, per kind, for `plugins list`-style output.
    pub fn builtin_names(&self) -> Vec<(&'static str, Vec<String>)> {
        vec![
            (self.sims.name, self.sims.builtins.keys().cloned().collect()),
            (
                self.detectors.name,
                self.detectors.builtins.keys().cloned().collect(),
            ),
            (
                self.policies.name,
                self.policies.builtins.keys().cloned().collect(),
            ),
            (
                self.algorithms.name,
                self.algorithms.builtins.keys().cloned().collect(),
            ),
            (
                self.perceptions.name,
                self.perceptions.builtins.keys().cloned().collect(),
            ),
            (
                self.planners.name,
                self.planners.builtins.keys().cloned().collect(),
            ),
        ]
    }

    /// Every built-in with what it says about itself (`info`, made with
    /// empty settings), for `explorllm plugins list`. Perception and planner
    /// built-ins have no `info`; they are listed with the crate's version.
    pub fn describe_builtins(&self) -> Vec<BuiltinEntry> {
        fn entries<T: ?Sized>(
            kind: &Kind<T>,
            section: &'static str,
            info: impl Fn(&T) -> Option<PluginInfo>,
        ) -> Vec<BuiltinEntry> {
            kind.builtins
                .iter()
                .map(|(name, make)| {
                    let made = make("");
                    BuiltinEntry {
                        kind: kind.name,
                        section,
                        name: name.clone(),
                        info: made.as_ref().ok().and_then(|p| info(p)),
                        error: made.err().map(|e| e.to_string()),
                    }
                })
                .collect()
        }
        let mut v = entries(&self.sims, "[sim]", |p| Some(p.info()));
        v.extend(entries(
            &self.detectors,
            "[detector] or [eval.detector]",
            |p| Some(p.info()),
        ));
        v.extend(entries(&self.policies, "[policy]", |p| Some(p.info())));
        v.extend(entries(&self.algorithms, "[algorithm]", |p| Some(p.info())));
        v.extend(entries(&self.perceptions, "[perception]", |_| None));
        v.extend(entries(&self.planners, "[planner]", |_| None));
        v
    }

    /// Creates and configures a simulator backend.
    pub fn sim(
        &self,
        spec: &PluginSpec,
        settings: &str,
    ) -> Result<Box<dyn SimBackend>, RegistryError> {
        self.sims.create(spec, settings, |p, s| p.configure(s))
    }
    /// Creates and configures a detector.
    pub fn detector(
        &self,
        spec: &PluginSpec,
        settings: &str,
    ) -> Result<Box<dyn Detector>, RegistryError> {
        self.detectors.create(spec, settings, |p, s| p.configure(s))
    }
    /// Creates and configures an exploration policy.
    pub fn policy(
        &self,
        spec: &PluginSpec,
        settings: &str,
    ) -> Result<Box<dyn ExplorationPolicy>, RegistryError> {
        self.policies.create(spec, settings, |p, s| p.configure(s))
    }
    /// Creates and configures an algorithm.
    pub fn algorithm(
        &self,
        spec: &PluginSpec,
        settings: &str,
    ) -> Result<Box<dyn Algorithm>, RegistryError> {
        self.algorithms
            .create(spec, settings, |p, s| p.configure(s))
    }
    /// Creates and configures a perception.
    pub fn perception(
        &self,
        spec: &PluginSpec,
        settings: &str,
    ) -> Result<Box<dyn Perception>, RegistryError> {
        self.perceptions
            .create(spec, settings, |p, s| p.configure(s))
    }
    /// Creates a planner.
    pub fn planner(&self, spec: &PluginSpec) -> Result<Box<dyn Planner>, RegistryError> {
        self.planners.create(spec, "", |_, _| Ok(()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_refuse() {
        assert_eq!(
            PluginSpec::parse("builtin:sac").unwrap(),
            PluginSpec::Builtin("sac".into())
        );
        assert_eq!(
            PluginSpec::parse("wasm:a/b.wasm").unwrap(),
            PluginSpec::Wasm("a/b.wasm".into())
        );
        assert!(
            PluginSpec::parse("sac")
                .unwrap_err()
                .contains("builtin:NAME")
        );
        assert!(PluginSpec::parse("builtin:").is_err());
        assert_eq!(
            PluginSpec::Wasm("x.wasm".into()).resolved(Path::new("/cfg")),
            PluginSpec::Wasm("/cfg/x.wasm".into())
        );
    }

    #[test]
    fn unknown_builtin_lists_the_known_ones() {
        let r = Registry::with_builtins();
        let err = r
            .algorithm(&PluginSpec::Builtin("nope".into()), "")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("nope") && err.contains("toy-tabular"), "{err}");
        let err = r
            .policy(&PluginSpec::Wasm("/does/not/exist.wasm".into()), "")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("does not exist"), "{err}");
    }

    #[test]
    fn the_default_perception_takes_a_crop_scale_and_refuses_others() {
        let r = Registry::with_builtins();
        let spec = PluginSpec::Builtin("default".into());
        assert!(r.perception(&spec, "").is_ok());
        assert!(r.perception(&spec, "crop_scale = 2").is_ok());
        for bad in ["crop_scale = 0", "crop_scale = 5", "crop = 2"] {
            let err = r.perception(&spec, bad).err().unwrap().to_string();
            assert!(err.contains("crop"), "{bad}: {err}");
        }
    }
}
