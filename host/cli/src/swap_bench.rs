//! `explorllm bench swap`: what one call of each plugin kind costs natively
//! and as a Wasm component, timed through the same trait objects the
//! training loop uses (so the Wasm side includes the sandbox guard, the
//! value conversions across the boundary and the output validation).
//!
//! Each pair is the same code on both sides (`explorllm-toy`'s plugins and
//! their components, the pixel detector and its component) unless the row
//! says otherwise, and both sides are timed in one process, interleaved
//! round by round, so that a loaded machine slows both alike.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use explorllm::{PluginSpec, Registry};
use explorllm_api::{
    CROP_SIZE, InitMode, Point, Primitive, SimAction, SimObservation, Split, TaskConfig, TaskKind,
};
use explorllm_runtime::conformance::{
    sample_agent_observation, sample_image, sample_policy_state, sample_transition,
};
use explorllm_runtime::plugins_build;
use serde::Serialize;

/// Arguments of `explorllm bench swap`.
#[derive(clap::Args, Debug)]
pub struct BenchSwapArgs {
    /// sim | detector | policy | algorithm | all.
    #[arg(long, default_value = "all")]
    kind: String,
    /// Timed calls per side and call (the rapier scenes and the pixel
    /// detector take a tenth as many, at least 20).
    #[arg(long, default_value_t = 500)]
    iters: usize,
    /// Folder of the components (default: plugins/target/wasm32-wasip2/release, built if needed).
    #[arg(long)]
    wasm_dir: Option<PathBuf>,
    /// Print only the JSON lines.
    #[arg(long)]
    json: bool,
}

/// One timed call, native against Wasm.
#[derive(Debug, Serialize)]
struct Row {
    kind: &'static str,
    call: &'static str,
    native: String,
    wasm: String,
    iters: usize,
    native_median_us: f64,
    wasm_median_us: f64,
    /// wasm / native.
    ratio: f64,
    note: &'static str,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times `a` and `b` `iters` times each, alternating, after a warm-up of a
/// tenth as many; returns the two medians in microseconds.
fn pair(
    iters: usize,
    mut a: impl FnMut(usize) -> Result<()>,
    mut b: impl FnMut(usize) -> Result<()>,
) -> Result<(f64, f64)> {
    for i in 0..(iters / 10).max(2) {
        a(i)?;
        b(i)?;
    }
    let (mut ta, mut tb) = (Vec::with_capacity(iters), Vec::with_capacity(iters));
    for i in 0..iters {
        let t = Instant::now();
        a(i)?;
        ta.push(t.elapsed().as_secs_f64() * 1e6);
        let t = Instant::now();
        b(i)?;
        tb.push(t.elapsed().as_secs_f64() * 1e6);
    }
    Ok((median(ta), median(tb)))
}

fn sh() -> TaskConfig {
    TaskConfig {
        task: TaskKind::ShortHorizon,
        init: InitMode::NoOverlap,
        colors: Split::Seen,
        letters: Split::Seen,
        max_steps: 1000,
    }
}

fn wasm(dir: &std::path::Path, file: &str) -> PluginSpec {
    PluginSpec::Wasm(dir.join(file))
}

/// `builtin:NAME`, or `wasm:FILE` without the folder.
fn short(spec: &PluginSpec) -> String {
    match spec {
        PluginSpec::Wasm(p) => format!(
            "wasm:{}",
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
        other => other.to_string(),
    }
}

fn row(
    kind: &'static str,
    call: &'static str,
    native: &PluginSpec,
    wasm: &PluginSpec,
    iters: usize,
    (n, w): (f64, f64),
    note: &'static str,
) -> Row {
    Row {
        kind,
        call,
        native: short(native),
        wasm: short(wasm),
        iters,
        native_median_us: n,
        wasm_median_us: w,
        ratio: w / n,
        note,
    }
}

/// A pick at the goal letter's centre, then a place at the goal bowl's.
fn goal_actions(obs: &SimObservation) -> [SimAction; 2] {
    let at = |i: Option<u32>| {
        i.and_then(|i| obs.objects.get(i as usize))
            .map_or(Point { x: 112.0, y: 112.0 }, |o| o.centre)
    };
    [
        SimAction {
            primitive: Primitive::Pick,
            position: at(obs.goal.pick),
        },
        SimAction {
            primitive: Primitive::Place,
            position: at(obs.goal.place),
        },
    ]
}

fn bench_sim(reg: &Registry, dir: &std::path::Path, iters: usize) -> Result<Vec<Row>> {
    let (ns, ws) = (
        PluginSpec::Builtin("toy-tabletop".into()),
        wasm(dir, "sim_kinematic.wasm"),
    );
    let mut a = reg.sim(&ns, "")?;
    let mut b = reg.sim(&ws, "")?;
    let t = pair(
        iters,
        |i| {
            a.reset(i as u64, &sh())?;
            Ok(())
        },
        |i| {
            b.reset(i as u64, &sh())?;
            Ok(())
        },
    )?;
    let mut rows = vec![row(
        "sim",
        "reset",
        &ns,
        &ws,
        iters,
        t,
        "renders 224x224 RGB-D + mask",
    )];
    let obs = a.reset(0, &sh())?;
    b.reset(0, &sh())?;
    let acts = goal_actions(&obs);
    // Steps alternate pick and place on one scene; every 2nd step resets
    // both (untimed) so the scene never runs out of its step cap.
    let mut k = [0usize; 2];
    let mut step = |sim: &mut Box<dyn explorllm_api::SimBackend>, side: usize| -> Result<()> {
        let j = k[side];
        k[side] += 1;
        let r = sim.step(&acts[j % 2])?;
        if j % 2 == 1 || r.terminated || r.truncated {
            sim.reset(0, &sh())?;
        }
        Ok(())
    };
    let mut a2 = a;
    let mut b2 = b;
    let (mut ta, mut tb) = (Vec::new(), Vec::new());
    for _ in 0..(iters / 10).max(2) {
        step(&mut a2, 0)?;
        step(&mut b2, 1)?;
    }
    for _ in 0..iters {
        let t0 = Instant::now();
        step(&mut a2, 0)?;
        let t1 = Instant::now();
        step(&mut b2, 1)?;
        let t2 = Instant::now();
        ta.push((t1 - t0).as_secs_f64() * 1e6);
        tb.push((t2 - t1).as_secs_f64() * 1e6);
    }
    rows.push(row(
        "sim",
        "step (+ reset every 2nd)",
        &ns,
        &ws,
        iters,
        (median(ta), median(tb)),
        "pick then place on the goal; the median is a step without its reset",
    ));
    Ok(rows)
}

fn bench_detector(reg: &Registry, dir: &std::path::Path, iters: usize) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    // The pixel detector on rapier scenes.
    let (ns, ws) = (
        PluginSpec::Builtin("pixel".into()),
        wasm(dir, "detector_pixel.wasm"),
    );
    let mut rapier = reg.sim(&PluginSpec::Builtin("rapier-tabletop".into()), "")?;
    let scenes: Vec<SimObservation> = (0..4)
        .map(|s| rapier.reset(s, &sh()))
        .collect::<Result<_, _>>()?;
    let labels: Vec<String> = scenes[0].objects.iter().map(|o| o.label.clone()).collect();
    let mut a = reg.detector(&ns, "")?;
    let mut b = reg.detector(&ws, "")?;
    let n = (iters / 10).max(20);
    let t = pair(
        n,
        |i| {
            a.detect(&scenes[i % scenes.len()], &labels)?;
            Ok(())
        },
        |i| {
            b.detect(&scenes[i % scenes.len()], &labels)?;
            Ok(())
        },
    )?;
    rows.push(row(
        "detector",
        "detect (rapier scene)",
        &ns,
        &ws,
        n,
        t,
        "segmentation + silhouettes over 224x224",
    ));
    Ok(rows)
}

fn bench_policy(reg: &Registry, dir: &std::path::Path, iters: usize) -> Result<Vec<Row>> {
    let (ns, ws) = (
        PluginSpec::Builtin("toy-rule".into()),
        wasm(dir, "policy_rule.wasm"),
    );
    let mut a = reg.policy(&ns, "")?;
    let mut b = reg.policy(&ws, "")?;
    let state = sample_policy_state();
    let crop = sample_image(CROP_SIZE as u32);
    let t = pair(
        iters,
        |_| {
            a.high_level(&state)?;
            Ok(())
        },
        |_| {
            b.high_level(&state)?;
            Ok(())
        },
    )?;
    let mut rows = vec![row("policy", "high_level", &ns, &ws, iters, t, "6 objects")];
    let act = a.high_level(&state)?;
    let t = pair(
        iters,
        |_| {
            a.low_level(&state, act, &crop)?;
            Ok(())
        },
        |_| {
            b.low_level(&state, act, &crop)?;
            Ok(())
        },
    )?;
    rows.push(row(
        "policy",
        "low_level",
        &ns,
        &ws,
        iters,
        t,
        "28x28 crop in, 28x28 map out",
    ));
    // A generated policy (the template's shipped example, built by the same
    // pipeline as LLM candidates) has no native build: its row times it
    // against the native rule policy, which is other code.
    let gs = wasm(dir, "explorllm_policy_template.wasm");
    if let PluginSpec::Wasm(p) = &gs
        && p.exists()
    {
        let mut g = reg.policy(&gs, "")?;
        let t = pair(
            iters,
            |_| {
                a.low_level(&state, act, &crop)?;
                Ok(())
            },
            |_| {
                g.low_level(&state, act, &crop)?;
                Ok(())
            },
        )?;
        rows.push(row(
            "policy",
            "low_level (generated)",
            &ns,
            &gs,
            iters,
            t,
            "not the same code: a generated policy (policy-sdk) vs the native rule policy",
        ));
    }
    Ok(rows)
}

fn bench_algorithm(reg: &Registry, dir: &std::path::Path, iters: usize) -> Result<Vec<Row>> {
    let (ns, ws) = (
        PluginSpec::Builtin("toy-tabular".into()),
        wasm(dir, "algorithm_tabular.wasm"),
    );
    let mut a = reg.algorithm(&ns, "seed = 1")?;
    let mut b = reg.algorithm(&ws, "seed = 1")?;
    let obs = sample_agent_observation();
    let tr = sample_transition();
    let t = pair(
        iters,
        |_| {
            a.act(&obs, false)?;
            Ok(())
        },
        |_| {
            b.act(&obs, false)?;
            Ok(())
        },
    )?;
    let mut rows = vec![row(
        "algorithm",
        "act",
        &ns,
        &ws,
        iters,
        t,
        "observation: 6 crops of 28x28x4",
    )];
    let t = pair(
        iters,
        |_| {
            a.observe(&tr)?;
            Ok(())
        },
        |_| {
            b.observe(&tr)?;
            Ok(())
        },
    )?;
    rows.push(row(
        "algorithm",
        "observe",
        &ns,
        &ws,
        iters,
        t,
        "a transition carries two observations",
    ));
    let t = pair(
        iters,
        |_| {
            a.update()?;
            Ok(())
        },
        |_| {
            b.update()?;
            Ok(())
        },
    )?;
    rows.push(row(
        "algorithm",
        "update",
        &ns,
        &ws,
        iters,
        t,
        "16 replayed transitions",
    ));
    Ok(rows)
}

/// Runs `explorllm bench swap`.
pub fn run(args: BenchSwapArgs) -> Result<ExitCode> {
    let dir = match args.wasm_dir {
        Some(d) => d,
        None => plugins_build::ensure_built().context("building the plugins")?,
    };
    let reg = Registry::with_builtins();
    let kinds: Vec<&str> = match args.kind.as_str() {
        "all" => vec!["sim", "detector", "policy", "algorithm"],
        k @ ("sim" | "detector" | "policy" | "algorithm") => vec![k],
        other => anyhow::bail!("--kind {other}: use sim, detector, policy, algorithm or all"),
    };
    let iters = args.iters.max(10);
    let mut rows = Vec::new();
    for k in kinds {
        rows.extend(match k {
            "sim" => bench_sim(&reg, &dir, iters)?,
            "detector" => bench_detector(&reg, &dir, iters)?,
            "policy" => bench_policy(&reg, &dir, iters)?,
            _ => bench_algorithm(&reg, &dir, iters)?,
        });
    }
    if !args.json {
        println!(
            "| kind | call | native | wasm | calls | native µs | wasm µs | wasm/native | note |"
        );
        println!("|---|---|---|---|---:|---:|---:|---:|---|");
        for r in &rows {
            println!(
                "| {} | {} | `{}` | `{}` | {} | {:.1} | {:.1} | {:.2} | {} |",
                r.kind,
                r.call,
                r.native,
                r.wasm,
                r.iters,
                r.native_median_us,
                r.wasm_median_us,
                r.ratio,
                r.note
            );
        }
    }
    for r in &rows {
        println!("{}", serde_json::to_string(r)?);
    }
    Ok(ExitCode::SUCCESS)
}
