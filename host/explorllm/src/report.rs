//! `explorllm report SWEEP_DIR`: paper-style tables and training curves
//! from a sweep folder.
//!
//! Inputs: every run of `sweep.json` (its `config.toml`, `episodes.csv`,
//! `eval.csv`, `final.json`), and any evaluation reports saved under
//! `SWEEP_DIR/evals/` (files of JSON lines or arrays of `EvalReport`, as
//! `explorllm eval --json --save` writes) for the baselines, the agents'
//! sampled actions, the checkpoint table and Table 3. Table 1 takes a saved
//! evaluation of one of the sweep's agents only if it is of the run's end.
//!
//! Outputs in `SWEEP_DIR/report/`: `report.md`, `report.json`,
//! `curves_return.png` (training return per ε, mean ± std over seeds),
//! `curves_eval_success.png` (periodic evaluation success per ε) and, where
//! the runs' kept checkpoints were evaluated (`explorllm eval
//! RUN/checkpoints/step-N --save SWEEP_DIR/evals/checkpoints.jsonl`),
//! `curves_checkpoint_<setting>.png` (their success per ε, with the run's
//! final evaluation as the last point).
//!
//! Quantities: *training return* of a run is the mean return of its last
//! `train.window` episodes (paper Table 2 reports the return at the end of
//! the post-warm-up budget); *final success* is the run's final evaluation;
//! *steps to 0.8* is the first periodic evaluation step with success ≥ 0.8
//! (a run that never gets there counts as its full length: a censored value,
//! so the table marks it as a lower bound);
//! *eval AUC* is the mean periodic evaluation success over the run (higher =
//! faster convergence). Each is aggregated over seeds as mean ± sample std
//! and as IQM with a 95 % bootstrap interval, over finished runs only (the
//! `seeds` column counts them); the curves include unfinished runs.
//!
//! *Checkpoint success* is the finer convergence measure: the periodic
//! evaluations are short (`[eval].periodic_episodes`, 20 in the paper
//! configs, a standard error of about 0.1 at success 0.5), while a saved
//! evaluation of a kept checkpoint has the final evaluation's length. Only
//! evaluations of the protocol of the run's own final evaluation count: the
//! agent's mode (not `--stochastic`, not `--critic-grid` or `--critic-samples`), the same detector,
//! seen colours and letters. They are matched to a run by ε and seed and to
//! a column by `train_step / train.checkpoint_every` (checkpoints are taken
//! at the first episode boundary after each multiple; the final evaluation
//! is the column of `train.total_steps`); one evaluation per
//! run, setting and column counts, the run's own final evaluation first,
//! then the saved ones in file order.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::ExperimentConfig;
use crate::error::{Error, Result};
use crate::eval::EvalReport;
use crate::logs::read_csv;
use crate::plot::{Series, line_chart};
use crate::stats::{Summary, mean, std};
use crate::sweep::load_plan;

/// Success threshold behind "steps to 0.8".
pub const CONVERGED_SUCCESS: f64 = 0.8;
/// Bins of the training-return curves.
pub const CURVE_BINS: usize = 40;

/// What one run left behind.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    /// ε.
    pub epsilon: f64,
    /// Seed.
    pub seed: u64,
    /// Warm-up steps.
    pub warmup: u64,
    /// Total steps.
    pub total: u64,
    /// (step, return, success) per episode.
    pub episodes: Vec<(u64, f64, bool)>,
    /// (step, success rate) per periodic evaluation, of the first
    /// evaluated initialisation only.
    pub evals: Vec<(u64, f64)>,
    /// Steps between periodic evaluations (`[eval].every`; 0 = none).
    pub eval_every: u64,
    /// Final evaluations (empty when unfinished).
    pub final_eval: Vec<EvalReport>,
    /// Window of the training return.
    pub window: usize,
    /// Steps between checkpoints (`train.checkpoint_every`).
    pub checkpoint_every: u64,
}

fn parse<T: std::str::FromStr>(s: &str, path: &Path) -> Result<T> {
    s.parse()
        .map_err(|_| Error::Usage(format!("{}: `{s}` is not a number", path.display())))
}

/// Reads one run folder.
pub fn load_run(dir: &Path) -> Result<RunData> {
    let config = ExperimentConfig::load(&dir.join("config.toml"))?;
    let mut episodes = Vec::new();
    let ep = dir.join("episodes.csv");
    if ep.exists() {
        for r in read_csv(&ep)?.1 {
            episodes.push((parse(&r[0], &ep)?, parse(&r[2], &ep)?, r[4] == "1"));
        }
    }
    let mut evals = Vec::new();
    let ev = dir.join("eval.csv");
    if ev.exists() {
        let rows = read_csv(&ev)?.1;
        let first_init = rows.first().map(|r| r[1].clone());
        for r in rows.iter().filter(|r| Some(&r[1]) == first_init.as_ref()) {
            evals.push((parse(&r[0], &ev)?, parse(&r[3], &ev)?));
        }
    }
    let fj = dir.join("final.json");
    let final_eval = if fj.exists() {
        let b = std::fs::read(&fj).map_err(|e| Error::io("cannot read", &fj, e))?;
        serde_json::from_slice(&b).map_err(|e| Error::Usage(format!("{}: {e}", fj.display())))?
    } else {
        vec![]
    };
    Ok(RunData {
        epsilon: config.train.epsilon,
        seed: config.train.seed,
        warmup: config.train.warmup_steps,
        total: config.train.total_steps,
        episodes,
        evals,
        eval_every: config.eval.every,
        final_eval,
        window: config.train.window,
        checkpoint_every: config.train.checkpoint_every,
    })
}

/// Reads every evaluation report under `dir` (JSON arrays or JSON lines).
pub fn load_evals(dir: &Path) -> Result<Vec<EvalReport>> {
    let mut out = Vec::new();
    if !dir.exists() {
        return Ok(out);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io("cannot list", dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json" || x == "jsonl"))
        .collect();
    files.sort();
    for f in files {
        let text = std::fs::read_to_string(&f).map_err(|e| Error::io("cannot read", &f, e))?;
        if let Ok(v) = serde_json::from_str::<Vec<EvalReport>>(&text) {
            out.extend(v);
            continue;
        }
        for line in text.lines().filter(|l| l.trim_start().starts_with('{')) {
            out.push(serde_json::from_str(line).map_err(|e| {
                Error::Usage(format!("{}: not an evaluation report: {e}", f.display()))
            })?);
        }
    }
    Ok(out)
}

/// One row of an aggregated table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Row label.
    pub label: String,
    /// Column name → summary over seeds.
    pub cells: BTreeMap<String, Summary>,
}

/// Everything `report.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Runs found, and how many finished.
    pub runs: (usize, usize),
    /// Table 1: success and low-level error rates per method and setting.
    pub table1: Vec<Row>,
    /// Table 2: training return per ε, with convergence measures.
    pub table2: Vec<Row>,
    /// Table 3: the SH agents driven by a planner (Socratic Models, Inner
    /// Monologue) on the LH task over seen / unseen splits, one row per
    /// method, ε and initialisation.
    pub table3: Vec<Row>,
    /// Success of the kept checkpoints per ε (mode, the final evaluation's
    /// protocol); cells keyed `"<setting> @ <step>"` (e.g. `SH-NO @ 40000`,
    /// the step being the column's multiple of `train.checkpoint_every`).
    #[serde(default)]
    pub checkpoints: Vec<Row>,
}

fn eps_label(e: f64) -> String {
    format!("{}", (e * 100.0).round())
}

const SETTINGS: [&str; 4] = ["SH-NO", "SH-AO", "LH-NO", "LH-AO"];

/// A method's row label; agents evaluated with sampled actions get their own row.
fn row_label(e: &EvalReport) -> String {
    if e.stochastic {
        format!("{}, sampled actions", e.method)
    } else {
        e.method.clone()
    }
}

fn setting(r: &EvalReport) -> String {
    format!("{}-{}", r.task.to_uppercase(), r.init.to_uppercase())
}

/// Aggregates the sweep in `dir` and writes `dir/report/`.
pub fn report(dir: &Path) -> Result<Report> {
    let plan = load_plan(dir)?;
    let mut runs = Vec::new();
    for r in &plan.runs {
        runs.push(load_run(&dir.join(&r.dir))?);
    }
    let finished = runs.iter().filter(|r| !r.final_eval.is_empty()).count();
    let evals = load_evals(&dir.join("evals"))?;
    let mut by_eps: BTreeMap<u64, Vec<&RunData>> = BTreeMap::new();
    for r in &runs {
        by_eps
            .entry((r.epsilon * 1000.0).round() as u64)
            .or_default()
            .push(r);
    }

    // Table 1.
    let mut table1 = Vec::new();
    for group in by_eps.values() {
        let mut cells = BTreeMap::new();
        for s in SETTINGS {
            let reps: Vec<&EvalReport> = group
                .iter()
                .flat_map(|r| r.final_eval.iter())
                .filter(|e| setting(e) == s && e.colors == "seen" && e.letters == "seen")
                .collect();
            if !reps.is_empty() {
                cells.insert(
                    format!("success {s}"),
                    Summary::of(&reps.iter().map(|e| e.success_rate).collect::<Vec<_>>()),
                );
                cells.insert(
                    format!("low-level {s}"),
                    Summary::of(
                        &reps
                            .iter()
                            .map(|e| e.low_level_error_rate)
                            .collect::<Vec<_>>(),
                    ),
                );
            }
        }
        table1.push(Row {
            label: crate::train::method_name(group[0].epsilon),
            cells,
        });
    }
    let mut methods: BTreeMap<String, Vec<&EvalReport>> = BTreeMap::new();
    // Baselines, and agents evaluated with sampled actions (`eval
    // --stochastic`): the runs' own final evaluations take the mode.
    // An agent's saved evaluation counts only if it is of the run's end (one
    // of an earlier checkpoint belongs to the checkpoint table), or of an
    // agent this sweep does not hold.
    let at_end = |e: &EvalReport| {
        let run = runs
            .iter()
            .find(|r| e.epsilon == Some(r.epsilon) && e.train_seed == Some(r.seed));
        match (run, e.train_step) {
            (Some(r), Some(s)) => s >= r.total,
            _ => true,
        }
    };
    for e in evals.iter().filter(|e| {
        e.colors == "seen"
            && e.letters == "seen"
            && (e.stochastic || !e.method.starts_with("ExploRLLM ("))
            && at_end(e)
    }) {
        methods.entry(row_label(e)).or_default().push(e);
    }
    for (m, reps) in &methods {
        let mut cells = BTreeMap::new();
        for s in SETTINGS {
            let v: Vec<&&EvalReport> = reps.iter().filter(|e| setting(e) == s).collect();
            if !v.is_empty() {
                cells.insert(
                    format!("success {s}"),
                    Summary::of(&v.iter().map(|e| e.success_rate).collect::<Vec<_>>()),
                );
                cells.insert(
                    format!("low-level {s}"),
                    Summary::of(&v.iter().map(|e| e.low_level_error_rate).collect::<Vec<_>>()),
                );
            }
        }
        table1.push(Row {
            label: m.clone(),
            cells,
        });
    }

    // Table 2.
    let mut table2 = Vec::new();
    for group in by_eps.values() {
        // Only finished runs: the end-of-run return and the AUC of a run cut
        // short are not comparable with a whole run's (the curves show them).
        let group: Vec<&RunData> = group
            .iter()
            .copied()
            .filter(|r| !r.final_eval.is_empty())
            .collect();
        let Some(first) = group.first() else {
            continue;
        };
        let ret: Vec<f64> = group
            .iter()
            .filter(|r| !r.episodes.is_empty())
            .map(|r| {
                let k = r.episodes.len().saturating_sub(r.window);
                mean(&r.episodes[k..].iter().map(|e| e.1).collect::<Vec<_>>())
            })
            .collect();
        let auc: Vec<f64> = group
            .iter()
            .filter(|r| !r.evals.is_empty())
            .map(|r| mean(&r.evals.iter().map(|e| e.1).collect::<Vec<_>>()))
            .collect();
        let to80: Vec<f64> = group
            .iter()
            .filter(|r| !r.evals.is_empty())
            .map(|r| {
                r.evals
                    .iter()
                    .find(|e| e.1 >= CONVERGED_SUCCESS)
                    .map(|e| e.0 as f64)
                    .unwrap_or(r.total as f64)
            })
            .collect();
        let mut cells = BTreeMap::new();
        if !ret.is_empty() {
            cells.insert("training return".to_string(), Summary::of(&ret));
        }
        if !auc.is_empty() {
            cells.insert("eval AUC".to_string(), Summary::of(&auc));
            cells.insert("steps to 0.8".to_string(), Summary::of(&to80));
        }
        table2.push(Row {
            label: eps_label(first.epsilon),
            cells,
        });
    }
    if let Some(cap) = methods.get("CaP") {
        let v: Vec<f64> = cap.iter().map(|e| e.mean_return).collect();
        let mut cells = BTreeMap::new();
        cells.insert("training return".to_string(), Summary::of(&v));
        table2.push(Row {
            label: "Exploration Policy (eval return)".into(),
            cells,
        });
    }

    // Table 3.
    let mut table3 = Vec::new();
    let mut t3: BTreeMap<String, BTreeMap<String, Vec<f64>>> = BTreeMap::new();
    for e in evals.iter().filter(|e| {
        e.task == "lh"
            && (e.method.starts_with("Socratic") || e.method.starts_with("Inner"))
            && at_end(e)
    }) {
        let col = match (e.colors.as_str(), e.letters.as_str()) {
            ("seen", "seen") => "Seen",
            ("unseen", "seen") => "Unseen Color",
            ("seen", "unseen") => "Unseen Letters",
            _ => "Unseen Both",
        };
        // One row per initialisation: NO and AO are different tasks.
        t3.entry(format!("{}, {}", row_label(e), e.init.to_uppercase()))
            .or_default()
            .entry(col.into())
            .or_default()
            .push(e.success_rate);
    }
    for (m, cols) in t3 {
        table3.push(Row {
            label: m,
            cells: cols
                .into_iter()
                .map(|(k, v)| (k, Summary::of(&v)))
                .collect(),
        });
    }

    let checkpoints = checkpoint_table(&by_eps, &evals);
    let rep = Report {
        runs: (runs.len(), finished),
        table1,
        table2,
        table3,
        checkpoints,
    };
    let out = dir.join("report");
    std::fs::create_dir_all(&out).map_err(|e| Error::io("cannot create", &out, e))?;
    curves(&by_eps, &out)?;
    checkpoint_curves(&rep.checkpoints, &out)?;
    crate::checkpoint::write_atomic(
        &out.join("report.json"),
        &serde_json::to_vec_pretty(&rep).expect("a report serialises"),
    )?;
    crate::checkpoint::write_atomic(
        &out.join("report.md"),
        markdown(&rep, &plan.name).as_bytes(),
    )?;
    Ok(rep)
}

/// The settings and steps of a checkpoint-table key (`"SH-NO @ 40000"`).
fn split_key(key: &str) -> Option<(&str, u64)> {
    let (s, step) = key.split_once(" @ ")?;
    Some((s, step.parse().ok()?))
}

/// Checkpoint success per ε (see the module doc): one row per ε, one cell
/// per setting and checkpoint column, over the seeds evaluated there.
pub fn checkpoint_table(by_eps: &BTreeMap<u64, Vec<&RunData>>, evals: &[EvalReport]) -> Vec<Row> {
    let mut rows = Vec::new();
    for group in by_eps.values() {
        let mut per_cell: BTreeMap<(String, u64), Vec<f64>> = BTreeMap::new();
        for run in group {
            // The protocol is the run's own final evaluation's.
            let Some(detector) = run.final_eval.first().map(|e| e.detector.clone()) else {
                continue;
            };
            let every = run.checkpoint_every.max(1);
            let own = evals.iter().filter(|e| {
                e.mode == crate::eval::Method::Agent
                    && !e.stochastic
                    && e.critic_grid.is_none()
                    && e.critic_samples.is_none()
                    && e.detector == detector
                    && e.epsilon == Some(run.epsilon)
                    && e.train_seed == Some(run.seed)
            });
            let mut seen = std::collections::BTreeSet::new();
            for e in run.final_eval.iter().chain(own) {
                let Some(step) = e.train_step else { continue };
                if e.colors != "seen" || e.letters != "seen" {
                    continue;
                }
                // The final evaluation is a column of its own (the run's
                // length need not be a multiple of the interval).
                let col = if step >= run.total {
                    run.total
                } else {
                    (step / every) * every
                };
                let key = (setting(e), col);
                if seen.insert(key.clone()) {
                    per_cell.entry(key).or_default().push(e.success_rate);
                }
            }
        }
        // Only the final column: no checkpoint was evaluated; no table.
        if per_cell
            .keys()
            .map(|k| k.1)
            .collect::<std::collections::BTreeSet<_>>()
            .len()
            < 2
        {
            continue;
        }
        rows.push(Row {
            label: eps_label(group[0].epsilon),
            cells: per_cell
                .into_iter()
                .map(|((s, step), v)| (format!("{s} @ {step}"), Summary::of(&v)))
                .collect(),
        });
    }
    rows
}

fn checkpoint_curves(rows: &[Row], out: &Path) -> Result<()> {
    for s in SETTINGS {
        let series: Vec<Series> = rows
            .iter()
            .filter_map(|r| {
                let pts: Vec<(f64, &Summary)> = r
                    .cells
                    .iter()
                    .filter_map(|(k, v)| split_key(k).filter(|k| k.0 == s).map(|k| (k.1 as f64, v)))
                    .collect();
                (!pts.is_empty()).then(|| Series {
                    name: format!("ε = {}", r.label.parse::<f64>().unwrap_or(0.0) / 100.0),
                    points: pts.iter().map(|&(x, v)| (x, v.mean)).collect(),
                    band: Some(
                        pts.iter()
                            .map(|&(x, v)| (x, v.mean - v.std, v.mean + v.std))
                            .collect(),
                    ),
                })
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        line_chart(
            &out.join(format!("curves_checkpoint_{}.png", s.to_lowercase())),
            &format!("{s} success of the kept checkpoints per ε (mean ± std over seeds)"),
            "environment steps",
            "success rate",
            &series,
        )?;
    }
    Ok(())
}

/// The periodic-evaluation curve of a group of runs (one ε, several seeds):
/// (step, mean, std, seeds) per scheduled evaluation. A run evaluates at the
/// first episode boundary after each multiple of `[eval].every`, so seeds
/// evaluate a few steps apart; the evaluations are matched by their multiple
/// of `every`, not by their exact step.
pub fn eval_curve(group: &[&RunData]) -> Vec<(f64, f64, f64, usize)> {
    let mut slots: BTreeMap<u64, (Vec<u64>, Vec<f64>)> = BTreeMap::new();
    for r in group {
        for &(s, v) in &r.evals {
            let key = s.checked_div(r.eval_every).unwrap_or(s);
            let e = slots.entry(key).or_default();
            e.0.push(s);
            e.1.push(v);
        }
    }
    slots
        .values()
        .map(|(steps, v)| {
            let x = steps.iter().sum::<u64>() as f64 / steps.len() as f64;
            (x, mean(v), std(v), v.len())
        })
        .collect()
}

fn curves(by_eps: &BTreeMap<u64, Vec<&RunData>>, out: &Path) -> Result<()> {
    let mut ret_series = Vec::new();
    let mut eval_series = Vec::new();
    for group in by_eps.values() {
        let total = group.iter().map(|r| r.total).max().unwrap_or(1).max(1);
        let width = (total as f64 / CURVE_BINS as f64).max(1.0);
        let mut per_bin: Vec<Vec<f64>> = vec![Vec::new(); CURVE_BINS];
        for r in group {
            let mut sums = vec![(0.0, 0usize); CURVE_BINS];
            for &(s, ret, _) in &r.episodes {
                let b = (((s as f64 - 1.0).max(0.0)) / width) as usize;
                let b = b.min(CURVE_BINS - 1);
                sums[b].0 += ret;
                sums[b].1 += 1;
            }
            for (b, (s, n)) in sums.into_iter().enumerate() {
                if n > 0 {
                    per_bin[b].push(s / n as f64);
                }
            }
        }
        let mut pts = Vec::new();
        let mut band = Vec::new();
        for (b, v) in per_bin.iter().enumerate() {
            if v.is_empty() {
                continue;
            }
            let x = (b as f64 + 0.5) * width;
            let (m, s) = (mean(v), std(v));
            pts.push((x, m));
            band.push((x, m - s, m + s));
        }
        let name = format!("ε = {}", group[0].epsilon);
        ret_series.push(Series {
            name: name.clone(),
            points: pts,
            band: Some(band),
        });
        let curve = eval_curve(group);
        eval_series.push(Series {
            name,
            points: curve.iter().map(|&(x, m, _, _)| (x, m)).collect(),
            band: Some(
                curve
                    .iter()
                    .map(|&(x, m, s, _)| (x, m - s, m + s))
                    .collect(),
            ),
        });
    }
    line_chart(
        &out.join("curves_return.png"),
        "Training return per ε (mean ± std over seeds)",
        "environment steps",
        "episode return",
        &ret_series,
    )?;
    line_chart(
        &out.join("curves_eval_success.png"),
        "Evaluation success per ε (mean ± std over seeds)",
        "environment steps",
        "success rate",
        &eval_series,
    )?;
    Ok(())
}

fn cell(row: &Row, key: &str) -> String {
    row.cells
        .get(key)
        .map(|s| s.mean_std())
        .unwrap_or_else(|| "–".into())
}

/// Renders the report as Markdown.
pub fn markdown(rep: &Report, name: &str) -> String {
    let mut md = format!(
        "# Report: {name}\n\n{} runs, {} finished. Mean ± sample std over seeds; IQM with a 95 % bootstrap interval in report.json.\n\n",
        rep.runs.0, rep.runs.1
    );
    md.push_str("## Table 1: overall success rate and low-level error rate\n\n| Method | SH NO | SH AO | LH NO | LH AO | LL SH NO | LL SH AO | LL LH NO | LL LH AO |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in &rep.table1 {
        md.push_str(&format!("| {} |", r.label));
        for s in SETTINGS {
            md.push_str(&format!(" {} |", cell(r, &format!("success {s}"))));
        }
        for s in SETTINGS {
            md.push_str(&format!(" {} |", cell(r, &format!("low-level {s}"))));
        }
        md.push('\n');
    }
    md.push_str("\n## Table 2: training return and convergence per ε (finished runs)\n\n| Explore ε (%) | seeds | training return | IQM [95 % CI] | eval AUC | steps to 0.8 (run length if never reached) |\n|---|---|---|---|---|---|\n");
    for r in &rep.table2 {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            r.label,
            r.cells
                .get("training return")
                .map(|s| s.n.to_string())
                .unwrap_or_else(|| "–".into()),
            cell(r, "training return"),
            r.cells
                .get("training return")
                .map(|s| s.iqm_text())
                .unwrap_or_else(|| "–".into()),
            cell(r, "eval AUC"),
            r.cells
                .get("steps to 0.8")
                .map(|s| format!("{:.0}±{:.0}", s.mean, s.std))
                .unwrap_or_else(|| "–".into()),
        ));
    }
    md.push_str("\n## Table 3: success rate of SH ExploRLLM driven by a planner (LH task; a row per initialisation)\n\n| Method | Seen | Unseen Color | Unseen Letters |\n|---|---|---|---|\n");
    for r in &rep.table3 {
        md.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            r.label,
            cell(r, "Seen"),
            cell(r, "Unseen Color"),
            cell(r, "Unseen Letters")
        ));
    }
    if !rep.checkpoints.is_empty() {
        md.push_str("\n## Success of the kept checkpoints (the final evaluation's protocol)\n\nMean ± sample std over the seeds evaluated there (n); the last column is the runs' final evaluation.\n");
        for s in SETTINGS {
            let steps: std::collections::BTreeSet<u64> = rep
                .checkpoints
                .iter()
                .flat_map(|r| r.cells.keys().filter_map(|k| split_key(k)))
                .filter(|k| k.0 == s)
                .map(|k| k.1)
                .collect();
            if steps.is_empty() {
                continue;
            }
            md.push_str(&format!("\n{s}:\n\n| Explore ε (%) |"));
            for st in &steps {
                md.push_str(&format!(" {st} |"));
            }
            md.push_str(&format!("\n|---|{}\n", "---|".repeat(steps.len())));
            for r in &rep.checkpoints {
                md.push_str(&format!("| {} |", r.label));
                for st in &steps {
                    let c = r
                        .cells
                        .get(&format!("{s} @ {st}"))
                        .map(|v| format!("{} (n = {})", v.mean_std(), v.n))
                        .unwrap_or_else(|| "–".into());
                    md.push_str(&format!(" {c} |"));
                }
                md.push('\n');
            }
            md.push_str(&format!(
                "\n![{s} checkpoints](curves_checkpoint_{}.png)\n",
                s.to_lowercase()
            ));
        }
    }
    md.push_str("\n## Curves\n\n![training return](curves_return.png)\n\n![evaluation success](curves_eval_success.png)\n");
    md
}
