//! Rendered episode frames for people: the simulator's top-down RGB frame
//! with the exploration policy's low-level affordance map laid over the
//! chosen object's crop, the crop's outline, and the point the host sampled
//! from the map. One PNG per step, captioned with what was done and how it went,
//! and beside it the learner's view of the same step: its crops, colour
//! above height, as the perception cut them (`crop_scale` included).

use std::path::{Path, PathBuf};

use explorllm_api::{
    AffordanceMap, AgentObservation, CROP_CHANNELS, CROP_SIZE, ExplorationPolicy, Primitive,
    RgbdImage, StepError,
};
use plotters::prelude::*;
use rand_chacha::ChaCha8Rng;

use crate::affordance::RepairCounts;
use crate::config::ExperimentConfig;
use crate::env::Env;
use crate::error::{Error, Result};
use crate::explore::{ExplorationStep, exploration_step};
use crate::plugins::Registry;
use crate::rng::{derive_seed, stream};
use crate::train::build_env;

/// Height of the caption band above the frame, pixels.
const CAPTION_PX: u32 = 28;

/// Colour of a normalised affordance value `t ∈ [0, 1]`: dark red through
/// orange to pale yellow (an "inferno"-like ramp that stays visible on the
/// grey table and the coloured objects).
fn ramp(t: f32) -> (u8, u8, u8) {
    let t = t.clamp(0.0, 1.0);
    let r = (80.0 + 175.0 * (t * 2.0).min(1.0)) as u8;
    let g = (255.0 * (t * 1.4 - 0.3).clamp(0.0, 1.0)) as u8;
    let b = (220.0 * (t * 2.5 - 1.5).clamp(0.0, 1.0)) as u8;
    (r, g, b)
}

/// One step of a rendered episode.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedStep {
    /// The PNG written.
    pub path: PathBuf,
    /// The caption drawn above the frame.
    pub caption: String,
}

/// A drawing error on `path`, as an I/O error saying `what` failed.
fn png_err(what: &'static str, path: &Path, e: &dyn std::fmt::Display) -> Error {
    Error::io(what, path, std::io::Error::other(e.to_string()))
}

/// Draws `img` with `map` over the crop whose top-left pixel is `origin`, the
/// sampled crop point `(u, v)`, and `caption`, scaled up `scale`×, to `path`.
fn draw_frame(
    img: &RgbdImage,
    origin: (i64, i64),
    map: &AffordanceMap,
    point: (f32, f32),
    caption: &str,
    scale: u32,
    path: &Path,
) -> Result<()> {
    crate::plot::ensure_font();
    let (w, h) = (img.width, img.height);
    let (ox, oy) = origin;
    let max = map
        .values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f32, f32::max);
    let value_at = |x: i64, y: i64| -> Option<f32> {
        let (cx, cy) = (x - ox, y - oy);
        let n = CROP_SIZE as i64;
        if !(0..n).contains(&cx) || !(0..n).contains(&cy) || max <= 0.0 {
            return None;
        }
        let v = *map.values.get((cy * n + cx) as usize)?;
        (v.is_finite() && v > 0.0).then_some(v / max)
    };
    let err = |e: &dyn std::fmt::Display| png_err("cannot draw the frame", path, e);
    let root = BitMapBackend::new(path, (w * scale, h * scale + CAPTION_PX)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize * 3;
            let (mut r, mut g, mut b) = (
                f32::from(img.rgb[i]),
                f32::from(img.rgb[i + 1]),
                f32::from(img.rgb[i + 2]),
            );
            if let Some(t) = value_at(i64::from(x), i64::from(y)) {
                let (hr, hg, hb) = ramp(t);
                let a = 0.25 + 0.55 * t;
                r = r * (1.0 - a) + f32::from(hr) * a;
                g = g * (1.0 - a) + f32::from(hg) * a;
                b = b * (1.0 - a) + f32::from(hb) * a;
            }
            let c = RGBColor(r as u8, g as u8, b as u8);
            let (px, py) = ((x * scale) as i32, (y * scale + CAPTION_PX) as i32);
            root.draw(&Rectangle::new(
                [(px, py), (px + scale as i32, py + scale as i32)],
                c.filled(),
            ))
            .map_err(|e| err(&e))?;
        }
    }
    let s = scale as i32;
    let top = CAPTION_PX as i32;
    let (x0, y0) = (ox as i32 * s, oy as i32 * s + top);
    let side = CROP_SIZE as i32 * s;
    root.draw(&Rectangle::new(
        [(x0, y0), (x0 + side, y0 + side)],
        WHITE.stroke_width(1),
    ))
    .map_err(|e| err(&e))?;
    let (px, py) = (
        ((ox as f32 + point.0) * scale as f32) as i32,
        ((oy as f32 + point.1) * scale as f32) as i32 + top,
    );
    let cyan = RGBColor(0, 230, 255);
    for (a, b) in [((px - 6, py), (px + 6, py)), ((px, py - 6), (px, py + 6))] {
        root.draw(&PathElement::new(vec![a, b], cyan.stroke_width(2)))
            .map_err(|e| err(&e))?;
    }
    root.draw(&Text::new(
        caption.to_string(),
        (6, 6),
        ("sans-serif", 15).into_font().color(&BLACK),
    ))
    .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Draws the learner's crops of `agent` to `path`: one column per object
/// slot, colour above and height (black = table, white = the 0.15 m
/// workspace top) below, each crop pixel a `scale`-wide square, the slot's
/// label under it (`-` for a masked slot).
pub fn draw_agent_crops(
    agent: &AgentObservation,
    labels: &[String],
    scale: u32,
    path: &Path,
) -> Result<()> {
    crate::plot::ensure_font();
    let err = |e: &dyn std::fmt::Display| png_err("cannot draw the learner's crops", path, e);
    let n = agent.crop_size as usize;
    let slots = agent.num_objects as usize;
    let px = n * n * CROP_CHANNELS;
    if agent.crops.len() != slots * px {
        return Err(err(&format!(
            "{} crop values for {slots} slots of {n}²×{CROP_CHANNELS}",
            agent.crops.len()
        )));
    }
    let (cell, gap, label_h) = (n as u32 * scale, 6u32, 18u32);
    let width = slots as u32 * (cell + gap) + gap;
    let height = 2 * cell + 3 * gap + label_h;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let s = scale as i32;
    for slot in 0..slots {
        let crop = &agent.crops[slot * px..(slot + 1) * px];
        let x0 = (gap + slot as u32 * (cell + gap)) as i32;
        for r in 0..n {
            for c in 0..n {
                let v = &crop[(r * n + c) * CROP_CHANNELS..(r * n + c + 1) * CROP_CHANNELS];
                let byte = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
                let colour = RGBColor(byte(v[0]), byte(v[1]), byte(v[2]));
                let h = byte(v[3]);
                for (row0, fill) in [
                    (gap as i32, colour),
                    ((2 * gap + cell) as i32, RGBColor(h, h, h)),
                ] {
                    let (px, py) = (x0 + c as i32 * s, row0 + r as i32 * s);
                    root.draw(&Rectangle::new([(px, py), (px + s, py + s)], fill.filled()))
                        .map_err(|e| err(&e))?;
                }
            }
        }
        let present = agent.present.get(slot).is_some_and(|&p| p > 0.5);
        let label = match labels.get(slot) {
            Some(l) if present && !l.is_empty() => l.as_str(),
            _ => "-",
        };
        root.draw(&Text::new(
            label.to_string(),
            (x0, (2 * cell + 3 * gap) as i32),
            ("sans-serif", 12).into_font().color(&BLACK),
        ))
        .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Runs `episodes` episodes of the exploration policy alone (as CaP does)
/// and writes two PNGs per step into `out`: `episode{k}-step{t}.png` (the
/// frame) and `episode{k}-step{t}-learner.png` ([`draw_agent_crops`]).
/// Frames show the state *before* each action, with the map the policy made
/// for it and the point sampled from it; the caption tells the outcome.
pub fn render_policy_episodes(
    env: &mut Env,
    policy: &mut dyn ExplorationPolicy,
    episodes: u32,
    seed: u64,
    scale: u32,
    out: &Path,
) -> Result<Vec<RenderedStep>> {
    std::fs::create_dir_all(out)
        .map_err(|e| Error::io("cannot create the frames folder", out, e))?;
    let mut rng: ChaCha8Rng = stream(seed, "frames");
    let mut repairs = RepairCounts::default();
    let mut written = Vec::new();
    for k in 0..episodes {
        env.reset(derive_seed(seed, "frames-episode", u64::from(k)))?;
        let max = env.task().max_steps;
        for t in 0..max {
            let state = env.policy_state();
            let ExplorationStep {
                high_level: hl,
                map,
                point: (u, v),
                action,
            } = exploration_step(
                policy,
                env.perception(),
                env.perceived(),
                &state,
                &mut rng,
                &mut repairs,
            )
            .map_err(|e| Error::plugin(format!("exploration policy, episode {k} step {t}"), e))?;
            let slot = hl.object as usize;
            let label = env.perceived().objects[slot].label.clone();
            // The frame shows what the policy saw, so keep it before stepping.
            let image = env.observation().image.clone();
            let origin = env.perceived().crop_origins[slot];
            let learner = env.perceived().agent.clone();
            let labels: Vec<String> = env
                .perceived()
                .objects
                .iter()
                .map(|o| o.label.clone())
                .collect();
            let step = env.step(&action)?;
            let r = &step.result;
            let outcome = if r.info.success {
                "task done"
            } else {
                match r.info.error {
                    StepError::None if hl.primitive == Primitive::Pick && r.info.attached => {
                        "attached"
                    }
                    StepError::None => "ok",
                    StepError::LowLevel => "low-level error",
                    StepError::HighLevel => "high-level error",
                }
            };
            let verb = match hl.primitive {
                Primitive::Pick => "pick",
                Primitive::Place => "place in",
            };
            let caption = format!(
                "episode {k} step {t}: {verb} {label}: {outcome} (reward {:+.2})",
                r.reward
            );
            let path = out.join(format!("episode{k}-step{t}.png"));
            draw_frame(&image, origin, &map, (u, v), &caption, scale, &path)?;
            let crops = out.join(format!("episode{k}-step{t}-learner.png"));
            draw_agent_crops(&learner, &labels, scale.max(3), &crops)?;
            written.push(RenderedStep { path, caption });
            if r.terminated || r.truncated {
                break;
            }
        }
    }
    Ok(written)
}

/// Loads `config`, builds its environment and exploration policy, and
/// renders `episodes` episodes of the policy into `out` (see
/// [`render_policy_episodes`]).
pub fn render_from_config(
    config: &ExperimentConfig,
    registry: &Registry,
    episodes: u32,
    seed: u64,
    scale: u32,
    out: &Path,
) -> Result<Vec<RenderedStep>> {
    // Evaluation scenes: `[eval.sim_settings]` over the simulator's.
    let config = &config.for_evaluation();
    let mut task = config.task.train_task();
    task.max_steps = config.task.eval_steps(config.task.task);
    let detector = config
        .eval
        .detector
        .clone()
        .unwrap_or(config.detector.clone());
    let mut env = build_env(config, registry, task, &detector)?;
    let mut policy = registry.policy(&config.policy.plugin, &config.policy.settings_text(&[]))?;
    render_policy_episodes(&mut env, policy.as_mut(), episodes, seed, scale, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use explorllm_api::NUM_OBJECTS;

    /// Width and height from a PNG's IHDR chunk.
    fn png_size(path: &Path) -> (u32, u32) {
        let b = std::fs::read(path).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
        let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        (be(16), be(20))
    }

    #[test]
    fn learner_crops_are_drawn_one_column_per_slot_and_bad_lengths_refused() {
        let dir = tempfile::tempdir().unwrap();
        let n = CROP_SIZE;
        let mut agent = AgentObservation {
            num_objects: NUM_OBJECTS as u32,
            crop_size: n as u32,
            crops: vec![0.5; NUM_OBJECTS * n * n * CROP_CHANNELS],
            present: vec![1.0; NUM_OBJECTS],
            ..Default::default()
        };
        let labels: Vec<String> = (0..NUM_OBJECTS).map(|i| format!("object {i}")).collect();
        let path = dir.path().join("crops.png");
        draw_agent_crops(&agent, &labels, 3, &path).unwrap();
        let cell = n as u32 * 3;
        assert_eq!(
            png_size(&path),
            (NUM_OBJECTS as u32 * (cell + 6) + 6, 2 * cell + 18 + 18)
        );
        agent.crops.pop();
        let err = draw_agent_crops(&agent, &labels, 3, &path).unwrap_err();
        assert!(err.to_string().contains("crop values"), "{err}");
    }
}
