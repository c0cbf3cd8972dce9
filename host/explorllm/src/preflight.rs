//! Up-front checks of the plugins a config names: every plugin a command
//! will use is created and configured once before any work starts, so that
//! an unknown built-in, a missing or wrong component (another world or WIT
//! version) or settings the plugin refuses stop the command at once with one
//! error naming the config file and the key (e.g. `[sim].plugin`).
//!
//! Creating a plugin is cheap for the built-ins; a Wasm component is
//! compiled once per process (the runtime caches compiled components), so
//! the command's own creation of the same plugin afterwards costs little.

use std::path::Path;

use crate::config::{ConfigError, ExperimentConfig, PluginSection};
use crate::eval::{DetectorChoice, Method};
use crate::plugins::{Registry, RegistryError};

/// One plugin slot of a config.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// `[sim]`.
    Sim,
    /// `[sim]` with `[eval.sim_settings]` set over its settings: the
    /// simulator of the periodic and final evaluations.
    EvalSim,
    /// `[detector]`, the training detector.
    Detector,
    /// `[eval.detector]` (the training detector when the section is absent).
    EvalDetector,
    /// `[perception]`.
    Perception,
    /// `[policy]`.
    Policy,
    /// `[algorithm]`.
    Algorithm,
    /// `[planner]`.
    Planner,
}

impl Slot {
    /// The section as written in the config, e.g. `[eval.detector]`.
    pub fn section(self) -> &'static str {
        match self {
            Slot::Sim => "[sim]",
            Slot::EvalSim => "[eval.sim_settings]",
            Slot::Detector => "[detector]",
            Slot::EvalDetector => "[eval.detector]",
            Slot::Perception => "[perception]",
            Slot::Policy => "[policy]",
            Slot::Algorithm => "[algorithm]",
            Slot::Planner => "[planner]",
        }
    }
}

/// The slots `explorllm train` uses: everything but the planner, and the
/// policy only when ε > 0 (plain SAC never calls it).
pub fn training_slots(config: &ExperimentConfig) -> Vec<Slot> {
    let mut v = vec![Slot::Sim, Slot::Perception, Slot::Detector];
    if !config.eval.sim_settings.is_empty() {
        v.push(Slot::EvalSim);
    }
    v.push(Slot::EvalDetector);
    if config.train.epsilon > 0.0 {
        v.push(Slot::Policy);
    }
    v.push(Slot::Algorithm);
    v
}

/// The slots `explorllm eval` uses for `method` with `detector`.
pub fn eval_slots(method: Method, detector: DetectorChoice) -> Vec<Slot> {
    let mut v = vec![
        Slot::Sim,
        Slot::Perception,
        match detector {
            DetectorChoice::Gt => Slot::Detector,
            DetectorChoice::Pixel => Slot::EvalDetector,
        },
    ];
    match method {
        Method::Cap => v.push(Slot::Policy),
        Method::Agent => v.push(Slot::Algorithm),
        Method::Socratic | Method::InnerMonologue => {
            v.push(Slot::Algorithm);
            v.push(Slot::Planner);
        }
    }
    v
}

/// The settings key of a section the registry refused, and the error.
fn refusal(path: &Path, section: &str, e: RegistryError) -> ConfigError {
    let key = match e {
        RegistryError::Configure { .. } => "settings",
        RegistryError::UnknownBuiltin { .. } | RegistryError::Wasm { .. } => "plugin",
    };
    ConfigError::Plugin {
        path: path.to_path_buf(),
        key: format!("{section}.{key}"),
        error: e,
    }
}

/// The settings text a section's plugin is created with by the training
/// loop: the table, plus the episode-seed key when one is named. The
/// learner's comes from [`crate::train::learner_settings`], as the trainer's.
fn settings(section: &PluginSection) -> String {
    let extra: Vec<(&str, toml::Value)> = match &section.episode_seed_key {
        Some(key) => vec![(key.as_str(), toml::Value::Integer(0))],
        None => Vec::new(),
    };
    section.settings_text(&extra)
}

/// Creates and configures the plugin of every slot in `slots`; the first
/// that fails gives the error, naming `path` and the key.
pub fn check(
    config: &ExperimentConfig,
    path: &Path,
    registry: &Registry,
    slots: &[Slot],
) -> Result<(), ConfigError> {
    for &slot in slots {
        let section = slot.section();
        let fail = |e| refusal(path, section, e);
        match slot {
            Slot::Sim => {
                registry
                    .sim(&config.sim.plugin, &settings(&config.sim))
                    .map_err(fail)?;
            }
            Slot::EvalSim => {
                let c = config.for_evaluation();
                registry
                    .sim(&c.sim.plugin, &settings(&c.sim))
                    .map_err(|e| match e {
                        // The keys at fault are the evaluation's.
                        RegistryError::Configure { .. } => ConfigError::Plugin {
                            path: path.to_path_buf(),
                            key: "[eval.sim_settings]".into(),
                            error: e,
                        },
                        e => refusal(path, Slot::Sim.section(), e),
                    })?;
            }
            Slot::Detector => {
                registry
                    .detector(&config.detector.plugin, &settings(&config.detector))
                    .map_err(fail)?;
            }
            Slot::EvalDetector => {
                // Absent: the training detector, checked as such.
                let (d, section) = match &config.eval.detector {
                    Some(d) => (d, section),
                    None => (&config.detector, Slot::Detector.section()),
                };
                registry
                    .detector(&d.plugin, &settings(d))
                    .map_err(|e| refusal(path, section, e))?;
            }
            Slot::Perception => {
                registry
                    .perception(&config.perception.plugin, &settings(&config.perception))
                    .map_err(fail)?;
            }
            Slot::Policy => {
                registry
                    .policy(&config.policy.plugin, &settings(&config.policy))
                    .map_err(fail)?;
            }
            Slot::Algorithm => {
                registry
                    .algorithm(
                        &config.algorithm.plugin,
                        &crate::train::learner_settings(config),
                    )
                    .map_err(fail)?;
            }
            Slot::Planner => {
                registry.planner(&config.planner.plugin).map_err(fail)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(sim: &str, sim_settings: &str) -> ExperimentConfig {
        let text = format!(
            r#"
name = "preflight"
[task]
task = "sh"
[train]
total_steps = 10
epsilon = 0.2
[sim]
plugin = "{sim}"
[sim.settings]
{sim_settings}
[detector]
plugin = "builtin:toy-ground-truth"
[policy]
plugin = "builtin:toy-rule"
[algorithm]
plugin = "builtin:toy-tabular"
"#
        );
        ExperimentConfig::parse(&text, Path::new("exp.toml")).unwrap()
    }

    fn refused(c: &ExperimentConfig) -> String {
        check(
            c,
            Path::new("exp.toml"),
            &Registry::with_builtins(),
            &training_slots(c),
        )
        .unwrap_err()
        .to_string()
    }

    #[test]
    fn a_good_config_passes() {
        let c = config("builtin:toy-tabletop", "");
        check(
            &c,
            Path::new("exp.toml"),
            &Registry::with_builtins(),
            &training_slots(&c),
        )
        .unwrap();
    }

    #[test]
    fn an_unknown_builtin_names_the_file_the_key_and_the_choices() {
        let e = refused(&config("builtin:toy-tabeltop", ""));
        assert!(e.starts_with("config exp.toml: `[sim].plugin`"), "{e}");
        assert!(
            e.contains("toy-tabeltop") && e.contains("rapier-tabletop"),
            "{e}"
        );
    }

    #[test]
    fn a_missing_component_names_the_file_the_key_and_the_path() {
        let e = refused(&config("wasm:/no/such/sim.wasm", ""));
        assert!(e.starts_with("config exp.toml: `[sim].plugin`"), "{e}");
        assert!(
            e.contains("/no/such/sim.wasm") && e.contains("does not exist"),
            "{e}"
        );
    }

    #[test]
    fn refused_settings_name_the_settings_key() {
        let e = refused(&config("builtin:toy-tabletop", "speed = 3"));
        assert!(e.starts_with("config exp.toml: `[sim].settings`"), "{e}");
        assert!(e.contains("speed"), "{e}");
        let mut c = config("builtin:toy-tabletop", "");
        c.algorithm.settings.insert("alpha".into(), 2.0.into());
        let e = refused(&c);
        assert!(
            e.starts_with("config exp.toml: `[algorithm].settings`"),
            "{e}"
        );
    }

    /// Evaluation-only simulator settings are checked when training
    /// starts, and a refused key names `[eval.sim_settings]`, not `[sim]`.
    #[test]
    fn refused_evaluation_sim_settings_name_their_own_key() {
        let mut c = config("builtin:toy-tabletop", "");
        c.eval.sim_settings.insert("speed".into(), 3.into());
        assert!(training_slots(&c).contains(&Slot::EvalSim));
        let e = refused(&c);
        assert!(
            e.starts_with("config exp.toml: `[eval.sim_settings]`"),
            "{e}"
        );
        assert!(e.contains("speed"), "{e}");
        c.eval.sim_settings.clear();
        assert!(!training_slots(&c).contains(&Slot::EvalSim));
    }

    #[test]
    fn plain_rl_does_not_need_the_policy_but_cap_does() {
        let mut c = config("builtin:toy-tabletop", "");
        c.policy.plugin = crate::PluginSpec::Builtin("nope".into());
        c.train.epsilon = 0.0;
        check(
            &c,
            Path::new("exp.toml"),
            &Registry::with_builtins(),
            &training_slots(&c),
        )
        .unwrap();
        let e = check(
            &c,
            Path::new("exp.toml"),
            &Registry::with_builtins(),
            &eval_slots(Method::Cap, DetectorChoice::Gt),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("`[policy].plugin`"), "{e}");
    }
}
