//! Sweeps over ε and seeds. A sweep folder holds `sweep.json` (the plan),
//! `runs/<eps>-<seed>/config.toml` per run, and each run's outputs next to
//! its config. Tasks are idempotent: a finished run (`done.json`) is
//! skipped, an interrupted one resumes from its latest checkpoint. Runs go
//! to local worker threads, or `--slurm` writes a job-array script plus a
//! manifest with one line per run.
//!
//! Runs that differ only in ε are the same run up to step W (Algorithm 1
//! applies ε only after the warm-up), so a local sweep trains the warm-up
//! once per seed: one run of the seed (its donor, see `warmup_donor`) keeps
//! its warm-up checkpoint and the seed's other runs start from it
//! (`TrainOptions::fork_from`), which saves
//! W steps of every such run and changes none of their results. For Slurm
//! the warm-ups are a job array of their own, one task per seed, which the
//! runs' array waits for (see [`write_slurm`]).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use serde::{Deserialize, Serialize};

use crate::config::ExperimentConfig;
use crate::error::{Error, Result};
use crate::plugins::Registry;
use crate::train::{Quiet, TrainOptions, TrainSummary, train};

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// Position in the plan (the Slurm array index).
    pub index: usize,
    /// ε of this run.
    pub epsilon: f64,
    /// Seed of this run.
    pub seed: u64,
    /// The run folder, relative to the sweep folder.
    pub dir: PathBuf,
    /// The run folder (relative to the sweep folder) of the run with the
    /// same seed whose warm-up this run starts from, when shared.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warmup_from: Option<PathBuf>,
}

/// The plan of a sweep (`sweep.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// Name of the base config.
    pub name: String,
    /// The ε values.
    pub eps: Vec<f64>,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// The runs, ε-major.
    pub runs: Vec<RunSpec>,
    /// Periodic checkpoints each run keeps (`train --keep-checkpoints`;
    /// `None` = [`crate::checkpoint::KEEP`]). A storage choice of this
    /// invocation, not part of the plan: not saved in `sweep.json`.
    #[serde(skip)]
    pub keep_checkpoints: Option<usize>,
}

/// Parses `0,0.1,0.5`.
pub fn parse_eps(text: &str) -> std::result::Result<Vec<f64>, String> {
    let v: std::result::Result<Vec<f64>, _> =
        text.split(',').map(|s| s.trim().parse::<f64>()).collect();
    let v = v.map_err(|e| format!("--eps `{text}`: {e}; write e.g. 0,0.2,0.5"))?;
    if let Some(bad) = v.iter().find(|e| !(0.0..=1.0).contains(*e)) {
        return Err(format!("--eps: {bad} is outside [0, 1]"));
    }
    if v.is_empty() {
        return Err("--eps needs at least one value".into());
    }
    Ok(v)
}

/// Parses `0..6` (end exclusive) or `0,1,5`.
pub fn parse_seeds(text: &str) -> std::result::Result<Vec<u64>, String> {
    let bad =
        |e: std::num::ParseIntError| format!("--seeds `{text}`: {e}; write e.g. 0..6 or 0,1,2");
    if let Some((a, b)) = text.split_once("..") {
        let (a, b): (u64, u64) = (
            a.trim().parse().map_err(bad)?,
            b.trim().parse().map_err(bad)?,
        );
        if b <= a {
            return Err(format!("--seeds `{text}` is empty (the end is exclusive)"));
        }
        Ok((a..b).collect())
    } else {
        text.split(',')
            .map(|s| s.trim().parse().map_err(bad))
            .collect()
    }
}

/// The folder name of a run.
pub fn run_name(epsilon: f64, seed: u64) -> String {
    format!("eps{epsilon:.2}-seed{seed}")
}

/// Writes the plan and one config per run under `dir` (existing run
/// configs must match, so a sweep can be re-planned and continued). With
/// `share_warmup` (and W > 0), each unfinished run of a seed names the
/// run whose warm-up it starts from (see `warmup_donor`).
pub fn plan(
    base: &ExperimentConfig,
    eps: &[f64],
    seeds: &[u64],
    dir: &Path,
    share_warmup: bool,
) -> Result<SweepPlan> {
    let share = share_warmup && base.train.warmup_steps > 0;
    let mut runs = Vec::new();
    for &e in eps {
        for &s in seeds {
            let rel = PathBuf::from("runs").join(run_name(e, s));
            let mut c = base.clone();
            c.train.epsilon = e;
            c.train.seed = s;
            c.name = format!("{}-{}", base.name, run_name(e, s));
            c.validate(&dir.join(&rel).join("config.toml"))?;
            let run_dir = dir.join(&rel);
            std::fs::create_dir_all(&run_dir)
                .map_err(|er| Error::io("cannot create", &run_dir, er))?;
            let path = run_dir.join("config.toml");
            let text = c.to_toml();
            if path.exists() {
                let old = std::fs::read_to_string(&path)
                    .map_err(|er| Error::io("cannot read", &path, er))?;
                if old != text {
                    return Err(Error::Usage(format!(
                        "{} exists with another config; use a fresh sweep folder or restore the old base config",
                        path.display()
                    )));
                }
            } else {
                crate::checkpoint::write_atomic(&path, text.as_bytes())?;
            }
            let warmup_from = share
                .then(|| warmup_donor(base, eps, s, dir))
                .flatten()
                .filter(|d| *d != rel && !run_dir.join("done.json").exists());
            runs.push(RunSpec {
                index: runs.len(),
                epsilon: e,
                seed: s,
                dir: rel,
                warmup_from,
            });
        }
    }
    let p = SweepPlan {
        name: base.name.clone(),
        eps: eps.to_vec(),
        seeds: seeds.to_vec(),
        runs,
        keep_checkpoints: None,
    };
    let json = serde_json::to_vec_pretty(&p).expect("a plan serialises");
    crate::checkpoint::write_atomic(&dir.join("sweep.json"), &json)?;
    Ok(p)
}

/// The run of seed `seed` whose warm-up the seed's other runs start from:
/// the first (in the order of `eps`) that has kept its warm-up, else the
/// first that can still keep it (not finished, and not resumable only from
/// a checkpoint past the warm-up), else none. So a sweep re-planned over
/// runs trained earlier, or by another binary, still shares where it can.
fn warmup_donor(base: &ExperimentConfig, eps: &[f64], seed: u64, dir: &Path) -> Option<PathBuf> {
    let rel = |e: f64| PathBuf::from("runs").join(run_name(e, seed));
    if let Some(&e) = eps.iter().find(|&&e| {
        warmup_checkpoint(dir, &rel(e))
            .join(crate::checkpoint::LOOP_FILE)
            .exists()
    }) {
        return Some(rel(e));
    }
    eps.iter().copied().map(rel).find(|r| {
        let run = dir.join(r);
        if run.join("done.json").exists() {
            return false;
        }
        let latest = crate::checkpoint::latest(&run.join("checkpoints"));
        let step = latest
            .as_ref()
            .and_then(|p| p.file_name())
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("step-"))
            .and_then(|n| n.parse::<u64>().ok());
        match (latest, step) {
            (None, _) => true,
            (Some(_), Some(s)) => s <= base.train.warmup_steps,
            (Some(_), None) => false,
        }
    })
}

/// Reads `sweep.json`.
pub fn load_plan(dir: &Path) -> Result<SweepPlan> {
    let p = dir.join("sweep.json");
    let text = std::fs::read(&p).map_err(|e| Error::io("cannot read", &p, e))?;
    serde_json::from_slice(&text)
        .map_err(|e| Error::Usage(format!("{} is not a sweep plan: {e}", p.display())))
}

/// Runs one planned run (skipped when done, resumed when interrupted). A
/// run that others start from keeps its warm-up checkpoint; a run planned
/// to start from another's warm-up does so when that checkpoint exists and
/// trains its own warm-up otherwise.
pub fn run_one(
    dir: &Path,
    plan: &SweepPlan,
    run: &RunSpec,
    registry: &Registry,
) -> Result<TrainSummary> {
    let run_dir = dir.join(&run.dir);
    let config = ExperimentConfig::load(&run_dir.join("config.toml"))?;
    let keep_warmup = plan
        .runs
        .iter()
        .any(|r| r.warmup_from.as_ref() == Some(&run.dir));
    let fork_from = run
        .warmup_from
        .as_ref()
        .map(|d| warmup_checkpoint(dir, d))
        .filter(|c| c.join(crate::checkpoint::LOOP_FILE).exists());
    train(
        &config,
        registry,
        &run_dir,
        &TrainOptions {
            resume: true,
            stop_at: None,
            keep_warmup,
            fork_from,
            branch_from: None,
            stop_after_warmup: false,
            keep_checkpoints: plan.keep_checkpoints,
            checkpoint_every: None,
        },
        &mut Quiet,
    )
}

/// The warm-up checkpoint of the run in `run` (relative to the sweep folder `dir`).
pub fn warmup_checkpoint(dir: &Path, run: &Path) -> PathBuf {
    dir.join(run)
        .join("checkpoints")
        .join(crate::checkpoint::WARMUP)
}

/// Called as each run of a local sweep ends: (runs done, runs in total, the run, its result).
pub type RunProgress<'a> = dyn Fn(usize, usize, &RunSpec, &Result<TrainSummary>) + Sync + 'a;

/// Where a run of a local sweep stands.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Slot {
    Pending,
    Running,
    Ended,
}

/// Whether `run` can start now: it shares no warm-up, or its warm-up
/// checkpoint is there, or its donor has ended without one, or the run has
/// checkpoints of its own to resume.
fn ready(dir: &Path, plan: &SweepPlan, slots: &[Slot], run: &RunSpec) -> bool {
    let Some(from) = &run.warmup_from else {
        return true;
    };
    let donor_ended = plan
        .runs
        .iter()
        .position(|r| &r.dir == from)
        .is_none_or(|i| slots[i] == Slot::Ended);
    donor_ended
        || warmup_checkpoint(dir, from)
            .join(crate::checkpoint::LOOP_FILE)
            .exists()
        || crate::checkpoint::latest(&dir.join(&run.dir).join("checkpoints")).is_some()
        || dir.join(&run.dir).join("done.json").exists()
}

/// Runs the plan on `workers` local threads; `progress(done, total, run,
/// result)` is called as each run ends. Returns one result per run. Each
/// worker takes the first run in plan order that can start; a run sharing
/// a warm-up waits until its donor has passed step W.
pub fn run_local(
    dir: &Path,
    plan: &SweepPlan,
    registry: &Registry,
    workers: usize,
    progress: &RunProgress<'_>,
) -> Vec<(RunSpec, Result<TrainSummary>)> {
    let slots = Mutex::new(vec![Slot::Pending; plan.runs.len()]);
    let done = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let take = || -> Option<usize> {
        loop {
            {
                let mut s = slots
                    .lock()
                    .expect("no worker panics while holding the lock");
                if !s.contains(&Slot::Pending) {
                    return None;
                }
                let pick = (0..s.len())
                    .find(|&i| s[i] == Slot::Pending && ready(dir, plan, &s, &plan.runs[i]));
                if let Some(i) = pick {
                    s[i] = Slot::Running;
                    return Some(i);
                }
            }
            std::thread::sleep(std::time::Duration::from_millis(200));
        }
    };
    std::thread::scope(|s| {
        for _ in 0..workers.max(1) {
            s.spawn(|| {
                while let Some(i) = take() {
                    let run = &plan.runs[i];
                    let r = run_one(dir, plan, run, registry);
                    slots
                        .lock()
                        .expect("no worker panics while holding the lock")[i] = Slot::Ended;
                    let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                    progress(d, plan.runs.len(), run, &r);
                    results
                        .lock()
                        .expect("no worker panics while holding the lock")
                        .push((run.clone(), r));
                }
            });
        }
    });
    let mut v = results.into_inner().expect("workers are done");
    v.sort_by_key(|(r, _)| r.index);
    v
}

/// What [`write_slurm`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmFiles {
    /// `manifest.tsv`: index, ε, seed, run folder and command of every run.
    pub manifest: PathBuf,
    /// `sweep.sbatch`: a job array running line `$SLURM_ARRAY_TASK_ID` of the manifest.
    pub script: PathBuf,
    /// `warmups.tsv` and `warmups.sbatch` (one warm-up per seed), when shared.
    pub warmups: Option<(PathBuf, PathBuf)>,
    /// `submit.sh`: submits the arrays in order, the runs after the warm-ups.
    pub submit: PathBuf,
}

/// A job array over the tab-separated `manifest` (command in column 5).
fn array_script(
    job: &str,
    sweep: &Path,
    slurm: &Path,
    manifest: &Path,
    tasks: usize,
    about: &str,
) -> String {
    format!(
        "#!/bin/bash\n\
         # {about} for the sweep in {sweep}: one task per line of {manifest}.\n\
         # Tasks are idempotent: a finished run is skipped, an interrupted one resumes,\n\
         # so the array (or single tasks of it) can simply be submitted again.\n\
         #SBATCH --job-name={job}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=2\n\
         #SBATCH --mem=8G\n\
         #SBATCH --time=04:00:00\n\
         #SBATCH --output={slurm}/%A_%a.out\n\
         set -euo pipefail\n\
         line=$(grep -v '^#' {manifest} | awk -F'\\t' -v i=\"$SLURM_ARRAY_TASK_ID\" '$1 == i {{print $5}}')\n\
         if [ -z \"$line\" ]; then echo \"no task $SLURM_ARRAY_TASK_ID in the manifest\" >&2; exit 1; fi\n\
         echo \"$line\"\n\
         eval \"$line\"\n",
        sweep = sweep.display(),
        manifest = manifest.display(),
        slurm = slurm.display(),
        last = tasks.saturating_sub(1),
    )
}

/// Writes the Slurm files of `plan` into `slurm_dir` (see [`SlurmFiles`]);
/// `binary` is how a node calls explorllm. With `share_warmup` (W > 0 and
/// more than one ε), a first array trains one warm-up per seed into
/// `warmups/seed<S>` and stops at W (`--keep-warmup --stop-after-warmup`),
/// and every run of the second array starts from its seed's warm-up
/// (`--fork-from`); `submit.sh` makes the second depend on the first.
pub fn write_slurm(
    dir: &Path,
    plan: &SweepPlan,
    slurm_dir: &Path,
    binary: &str,
    share_warmup: bool,
) -> Result<SlurmFiles> {
    std::fs::create_dir_all(slurm_dir).map_err(|e| Error::io("cannot create", slurm_dir, e))?;
    let abs = std::fs::canonicalize(dir).map_err(|e| Error::io("cannot resolve", dir, e))?;
    let slurm_abs =
        std::fs::canonicalize(slurm_dir).map_err(|e| Error::io("cannot resolve", slurm_dir, e))?;
    let warmup_steps = match plan.runs.first() {
        Some(r) => {
            ExperimentConfig::load(&abs.join(&r.dir).join("config.toml"))?
                .train
                .warmup_steps
        }
        None => 0,
    };
    let share = share_warmup && warmup_steps > 0 && plan.eps.len() > 1;
    let header = "# index\tepsilon\tseed\trun_dir\tcommand\n";
    // One warm-up per seed, trained with the config of the seed's first run.
    let mut warmup_lines = String::from(header);
    let mut warmup_of = std::collections::BTreeMap::new();
    if share {
        for r in &plan.runs {
            if warmup_of.contains_key(&r.seed) {
                continue;
            }
            let w = abs.join("warmups").join(format!("seed{}", r.seed));
            warmup_lines.push_str(&format!(
                "{}\t{}\t{}\t{}\t{binary} train {}/config.toml --out {} --resume --keep-warmup --stop-after-warmup --quiet\n",
                warmup_of.len(),
                r.epsilon,
                r.seed,
                w.display(),
                abs.join(&r.dir).display(),
                w.display()
            ));
            warmup_of.insert(r.seed, w);
        }
    }
    let mut manifest = String::from(header);
    for r in &plan.runs {
        let run_dir = abs.join(&r.dir);
        let fork = warmup_of
            .get(&r.seed)
            .map(|w| {
                format!(
                    " --fork-from {}/checkpoints/{}",
                    w.display(),
                    crate::checkpoint::WARMUP
                )
            })
            .unwrap_or_default();
        let keep = plan
            .keep_checkpoints
            .map(|k| format!(" --keep-checkpoints {k}"))
            .unwrap_or_default();
        manifest.push_str(&format!(
            "{}\t{}\t{}\t{}\t{binary} train {}/config.toml --out {} --resume{fork}{keep} --quiet\n",
            r.index,
            r.epsilon,
            r.seed,
            run_dir.display(),
            run_dir.display(),
            run_dir.display()
        ));
    }
    let mpath = slurm_dir.join("manifest.tsv");
    crate::checkpoint::write_atomic(&mpath, manifest.as_bytes())?;
    let spath = slurm_dir.join("sweep.sbatch");
    let script = array_script(
        &plan.name,
        &abs,
        &slurm_abs,
        &slurm_abs.join("manifest.tsv"),
        plan.runs.len(),
        "Job array",
    );
    crate::checkpoint::write_atomic(&spath, script.as_bytes())?;
    let mut submit = String::from(
        "#!/bin/bash\n# Submits the sweep's job arrays in order.\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\n",
    );
    let warmups = if share {
        let wm = slurm_dir.join("warmups.tsv");
        crate::checkpoint::write_atomic(&wm, warmup_lines.as_bytes())?;
        let ws = slurm_dir.join("warmups.sbatch");
        let script = array_script(
            &format!("{}-warmup", plan.name),
            &abs,
            &slurm_abs,
            &slurm_abs.join("warmups.tsv"),
            warmup_of.len(),
            "Warm-ups (one per seed, stopping at W)",
        );
        crate::checkpoint::write_atomic(&ws, script.as_bytes())?;
        submit.push_str(
            "# The runs start from their seed's warm-up, so they wait for all of them.\n\
             jid=$(sbatch --parsable warmups.sbatch)\n\
             sbatch --dependency=afterok:\"${jid%%;*}\" sweep.sbatch\n",
        );
        Some((wm, ws))
    } else {
        submit.push_str("sbatch sweep.sbatch\n");
        None
    };
    let sub = slurm_dir.join("submit.sh");
    crate::checkpoint::write_atomic(&sub, submit.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&sub, std::fs::Permissions::from_mode(0o755))
            .map_err(|e| Error::io("cannot make executable", &sub, e))?;
    }
    Ok(SlurmFiles {
        manifest: mpath,
        script: spath,
        warmups,
        submit: sub,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_eps_and_seeds() {
        assert_eq!(parse_eps("0,0.1, 0.9").unwrap(), vec![0.0, 0.1, 0.9]);
        assert!(parse_eps("0,2").is_err());
        assert_eq!(parse_seeds("0..6").unwrap(), vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(parse_seeds("3,5").unwrap(), vec![3, 5]);
        assert!(parse_seeds("5..5").is_err());
    }
}
