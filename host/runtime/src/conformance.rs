//! The checks every implementation of a plugin kind must pass, native or
//! Wasm alike (in the spirit of Stable-Baselines3's `check_env`). Each
//! `check_*` makes one call of every export on fixed sample inputs,
//! validates what comes back ([`crate::validate`]) and checks determinism;
//! it returns a one-line summary per call. `explorllm plugins check` runs
//! them as its smoke test, and the conformance tests run a native
//! implementation and its Wasm build through them and compare the results.

use crate::{ComponentReport, PluginHost, WasmPlugin, validate};
use explorllm_api::*;
use std::path::Path;

/// One export's call and what it gave.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CallReport {
    /// The export called.
    pub export: String,
    /// What it returned, in one line.
    pub summary: String,
}

fn report(export: &str, summary: impl Into<String>) -> CallReport {
    CallReport {
        export: export.to_string(),
        summary: summary.into(),
    }
}

fn refused(export: &str, why: String) -> PluginError {
    PluginError::Sandbox {
        limit: Limit::InvalidValue,
        detail: format!("`{export}` returned an invalid value: {why}"),
    }
}

fn not_deterministic(export: &str) -> PluginError {
    PluginError::Sandbox {
        limit: Limit::InvalidValue,
        detail: format!(
            "`{export}` gave different results for the same inputs: it must be deterministic"
        ),
    }
}

/// The short-horizon task of the paper, seen split, NO start.
pub fn sample_task() -> TaskConfig {
    TaskConfig {
        task: TaskKind::ShortHorizon,
        init: InitMode::NoOverlap,
        colors: Split::Seen,
        letters: Split::Seen,
        max_steps: 10,
    }
}

/// A 224 × 224 state with the paper's six objects (3 letters, 3 bowls).
pub fn sample_policy_state() -> PolicyState {
    let letters = ["O", "R", "V"];
    let colours = ["yellow", "green", "blue"];
    let objects = (0..NUM_OBJECTS)
        .map(|i| {
            let (kind, name, colour) = if i < 3 {
                (ObjectKind::Letter, letters[i].to_string(), colours[i])
            } else {
                (ObjectKind::Bowl, "bowl".to_string(), colours[(i + 1) % 3])
            };
            let centre = Point {
                x: 30.0 + 32.0 * i as f32,
                y: 60.0 + 20.0 * (i % 3) as f32,
            };
            let half = if i < 3 { 8.0 } else { 14.0 };
            PolicyObject {
                label: if i < 3 {
                    format!("{colour} letter {name}")
                } else {
                    format!("{colour} bowl")
                },
                kind,
                name,
                color: colour.to_string(),
                centre,
                bbox: BBox {
                    min: Point {
                        x: centre.x - half,
                        y: centre.y - half,
                    },
                    max: Point {
                        x: centre.x + half,
                        y: centre.y + half,
                    },
                },
                present: true,
            }
        })
        .collect();
    PolicyState {
        task: TaskKind::ShortHorizon,
        instruction: "pick the yellow letter O and place it in the blue bowl".into(),
        goal: Goal {
            pick: Some(0),
            place: Some(4),
        },
        objects,
        holding: None,
        last_action: None,
        step: 0,
    }
}

/// An image of `size` × `size` pixels with a 40 %-wide square of material
/// (yellow, 2 cm high) in the middle, on a grey table.
pub fn sample_image(size: u32) -> RgbdImage {
    let n = (size * size) as usize;
    let mut rgb = vec![200u8; n * 3];
    let mut depth = vec![0.0f32; n];
    let (lo, hi) = (size * 3 / 10, size * 7 / 10);
    for r in lo..hi {
        for c in lo..hi {
            let k = (r * size + c) as usize;
            rgb[k * 3..k * 3 + 3].copy_from_slice(&[230, 200, 40]);
            depth[k] = 0.02;
        }
    }
    RgbdImage {
        width: size,
        height: size,
        rgb,
        depth,
    }
}

/// An observation of [`NUM_OBJECTS`] slots with [`CROP_SIZE`] crops, all present.
pub fn sample_agent_observation() -> AgentObservation {
    let n = NUM_OBJECTS;
    AgentObservation {
        num_objects: n as u32,
        crop_size: CROP_SIZE as u32,
        crops: (0..n * CROP_SIZE * CROP_SIZE * CROP_CHANNELS)
            .map(|i| (i % 7) as f32 / 7.0)
            .collect(),
        centres: (0..n * 2).map(|i| i as f32 / (n * 2) as f32).collect(),
        in_hand: vec![0.0; n],
        goal: (0..n * 2).map(|i| f32::from(i == 0 || i == 9)).collect(),
        index: (0..n).map(|i| i as f32 / (n - 1) as f32).collect(),
        present: vec![1.0; n],
        missed: Vec::new(),
    }
}

/// A transition between two sample observations.
pub fn sample_transition() -> Transition {
    Transition {
        observation: sample_agent_observation(),
        action: vec![0.5; ACTION_DIM],
        reward: -0.1,
        next_observation: sample_agent_observation(),
        terminated: false,
        truncated: false,
    }
}

/// configure(""), reset twice with one seed (must agree), one pick step at
/// the first object's centre.
pub fn check_sim(sim: &mut dyn SimBackend) -> Result<Vec<CallReport>, PluginError> {
    let mut out = vec![report("info", sim.info().name)];
    validate::info(&sim.info()).map_err(|w| refused("info", w))?;
    sim.configure("")?;
    out.push(report("configure", "empty settings accepted"));
    let task = sample_task();
    let first = sim.reset(7, &task)?;
    validate::observation(&first).map_err(|w| refused("reset", w))?;
    let again = sim.reset(7, &task)?;
    if again != first {
        return Err(not_deterministic("reset"));
    }
    out.push(report(
        "reset",
        format!(
            "{}x{} image, {} objects: {}",
            first.image.width,
            first.image.height,
            first.objects.len(),
            first.instruction
        ),
    ));
    let position = first.objects.first().map(|o| o.centre).unwrap_or(Point {
        x: first.image.width as f32 / 2.0,
        y: first.image.height as f32 / 2.0,
    });
    let r = sim.step(&SimAction {
        primitive: Primitive::Pick,
        position,
    })?;
    validate::step(&r).map_err(|w| refused("step", w))?;
    out.push(report(
        "step",
        format!(
            "pick at ({:.1}, {:.1}): reward {}, attached {}",
            position.x, position.y, r.reward, r.info.attached
        ),
    ));
    Ok(out)
}

/// configure(""), detect on `observation` for `labels` twice (must agree).
pub fn check_detector(
    det: &mut dyn Detector,
    observation: &SimObservation,
    labels: &[String],
) -> Result<Vec<CallReport>, PluginError> {
    let mut out = vec![report("info", det.info().name)];
    validate::info(&det.info()).map_err(|w| refused("info", w))?;
    det.configure("")?;
    out.push(report("configure", "empty settings accepted"));
    let found = det.detect(observation, labels)?;
    validate::detections(labels, &found).map_err(|w| refused("detect", w))?;
    if det.detect(observation, labels)? != found {
        return Err(not_deterministic("detect"));
    }
    let names: Vec<&str> = found.iter().map(|d| d.label.as_str()).collect();
    out.push(report(
        "detect",
        format!(
            "{} of {} labels found: [{}]",
            found.len(),
            labels.len(),
            names.join(", ")
        ),
    ));
    Ok(out)
}

/// [`check_detector`] on [`sample_image`] with two labels.
pub fn check_detector_sample(det: &mut dyn Detector) -> Result<Vec<CallReport>, PluginError> {
    let observation = SimObservation {
        image: sample_image(64),
        ..SimObservation::default()
    };
    check_detector(
        det,
        &observation,
        &["yellow letter O".to_string(), "blue bowl".to_string()],
    )
}

/// configure(""), high-level and low-level on `state` and `crop`, twice each (must agree).
pub fn check_policy(
    p: &mut dyn ExplorationPolicy,
    state: &PolicyState,
    crop: &RgbdImage,
) -> Result<Vec<CallReport>, PluginError> {
    let mut out = vec![report("info", p.info().name)];
    validate::info(&p.info()).map_err(|w| refused("info", w))?;
    p.configure("")?;
    out.push(report("configure", "empty settings accepted"));
    let a = p.high_level(state)?;
    validate::high_level(state, &a).map_err(|w| refused("high-level", w))?;
    if p.high_level(state)? != a {
        return Err(not_deterministic("high-level"));
    }
    out.push(report(
        "high-level",
        format!(
            "{:?} object {} ({})",
            a.primitive, a.object, state.objects[a.object as usize].label
        ),
    ));
    let m = p.low_level(state, a, crop)?;
    validate::affordance(crop, &m).map_err(|w| refused("low-level", w))?;
    if p.low_level(state, a, crop)? != m {
        return Err(not_deterministic("low-level"));
    }
    let best = m.values.iter().copied().fold(0.0f32, f32::max);
    out.push(report(
        "low-level",
        format!("{}x{} affordance map, peak {best:.3}", m.width, m.height),
    ));
    Ok(out)
}

/// [`check_policy`] on [`sample_policy_state`] and a [`CROP_SIZE`] sample crop.
pub fn check_policy_sample(p: &mut dyn ExplorationPolicy) -> Result<Vec<CallReport>, PluginError> {
    check_policy(p, &sample_policy_state(), &sample_image(CROP_SIZE as u32))
}

/// configure(""), act (stochastic and deterministic), observe, update,
/// save-state, load-state of that state and act again: the restored learner
/// must act as the saved one did.
pub fn check_algorithm(alg: &mut dyn Algorithm) -> Result<Vec<CallReport>, PluginError> {
    let mut out = vec![report("info", alg.info().name)];
    validate::info(&alg.info()).map_err(|w| refused("info", w))?;
    alg.configure("")?;
    out.push(report("configure", "empty settings accepted"));
    let obs = sample_agent_observation();
    let a = alg.act(&obs, false)?;
    validate::action(&a).map_err(|w| refused("act", w))?;
    let d = alg.act(&obs, true)?;
    validate::action(&d).map_err(|w| refused("act", w))?;
    out.push(report(
        "act",
        format!("{} values, first {:.3}", a.len(), a[0]),
    ));
    alg.observe(&sample_transition())?;
    out.push(report("observe", "one transition stored"));
    let m = alg.update()?;
    validate::metrics(&m).map_err(|w| refused("update", w))?;
    out.push(report("update", format!("{} metrics", m.len())));
    match alg.save_state() {
        Ok(state) => {
            let next = alg.act(&obs, false)?;
            alg.load_state(&state)?;
            if alg.act(&obs, false)? != next {
                return Err(not_deterministic("load-state then act"));
            }
            out.push(report("save-state", format!("{} bytes", state.len())));
            out.push(report(
                "load-state",
                "restored learner acts as the saved one",
            ));
        }
        Err(PluginError::Unsupported(why)) => {
            out.push(report("save-state", format!("unsupported: {why}")))
        }
        Err(e) => return Err(e),
    }
    Ok(out)
}

/// What checking one component file found: `explorllm plugins check`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckOutcome {
    /// The file checked.
    pub file: String,
    /// True when the component loaded and every smoke call passed.
    pub ok: bool,
    /// World, version, imports and exports, once the component was read.
    pub report: Option<ComponentReport>,
    /// What the plugin says about itself, once instantiated.
    pub plugin: Option<PluginInfo>,
    /// The smoke calls that passed, in order.
    pub calls: Vec<CallReport>,
    /// The limit that refused or stopped it (`error` for other failures).
    pub limit: Option<String>,
    /// Why it was refused, in one line.
    pub reason: Option<String>,
    /// The error itself, for callers that match on it.
    #[serde(skip)]
    pub error: Option<PluginError>,
}

/// Runs the kind's conformance check on an opened Wasm plugin.
pub fn smoke(plugin: &mut WasmPlugin) -> Result<Vec<CallReport>, PluginError> {
    match plugin {
        WasmPlugin::Sim(p) => check_sim(p),
        WasmPlugin::Detector(p) => check_detector_sample(p),
        WasmPlugin::Policy(p) => check_policy_sample(p),
        WasmPlugin::Algorithm(p) => check_algorithm(p),
    }
}

/// The plugin's self-description.
pub fn info_of(plugin: &WasmPlugin) -> PluginInfo {
    match plugin {
        WasmPlugin::Sim(p) => p.info(),
        WasmPlugin::Detector(p) => p.info(),
        WasmPlugin::Policy(p) => p.info(),
        WasmPlugin::Algorithm(p) => p.info(),
    }
}

/// Loads `path` (world, version and import checks), instantiates it and
/// makes one smoke call of each export ([`smoke`]) under `host`'s limits.
pub fn check_component(host: &PluginHost, path: &Path) -> CheckOutcome {
    let mut out = CheckOutcome {
        file: path.display().to_string(),
        ok: false,
        report: None,
        plugin: None,
        calls: Vec::new(),
        limit: None,
        reason: None,
        error: None,
    };
    let result = (|| -> Result<(), PluginError> {
        let loaded = host.load(path)?;
        out.report = Some(loaded.report.clone());
        let mut plugin = loaded.into_plugin()?;
        out.plugin = Some(info_of(&plugin));
        out.calls = smoke(&mut plugin)?;
        Ok(())
    })();
    match result {
        Ok(()) => out.ok = true,
        Err(e) => {
            out.limit = Some(e.limit().map_or("error", |l| l.as_str()).to_string());
            out.reason = Some(e.to_string().replace('\n', " "));
            out.error = Some(e);
        }
    }
    out
}
