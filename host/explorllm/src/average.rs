//! `explorllm average`: one checkpoint whose networks are the mean of
//! several checkpoints of one run (built-in SAC only).
//!
//! Averaging the weights of nearby checkpoints of one run, as stochastic
//! weight averaging does, is a common evaluation-time remedy for a policy
//! whose score moves between checkpoints. The averaged checkpoint is an
//! ordinary checkpoint folder: `eval`, `qmap` and `frames` read it
//! unchanged. Measured on the short task (docs/results/sh-research, "An
//! averaged actor and a faster actor"): averages of checkpoints 5 000 or
//! 1 000 steps apart score level with the newest or below it, because
//! checkpoints place the residual on a letter differently and their mean
//! places it at neither.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::checkpoint::{self, Loaded};
use crate::config::ExperimentConfig;
use crate::error::{Error, Result};
use crate::train::LoopState;

/// File in an averaged checkpoint naming what it averages.
pub const AVERAGE_FILE: &str = "average.json";

/// One source of an average.
#[derive(Debug, Clone, Serialize)]
pub struct Source {
    /// The checkpoint folder.
    pub checkpoint: String,
    /// Its environment step.
    pub step: u64,
}

/// What `average` wrote (also the content of [`AVERAGE_FILE`]).
#[derive(Debug, Clone, Serialize)]
pub struct AverageReport {
    /// The averaged checkpoint folder.
    pub out: String,
    /// Every source, in the order given.
    pub sources: Vec<Source>,
    /// The source whose loop state, config, optimiser moments and replay
    /// buffer the average keeps: the one with the most steps. When it is an
    /// export (`explorllm export`, a run's `agent/`) the average is one too:
    /// evaluation only, marked like it.
    pub base: String,
}

/// Averages the networks of the checkpoints (or run folders, read as their
/// final or latest checkpoint) in `sources` into a new checkpoint folder
/// `out`, which must not exist yet. All must be built-in SAC checkpoints of
/// one run: the same learner configuration and the same training seed.
pub fn average(sources: &[PathBuf], out: &Path) -> Result<AverageReport> {
    if sources.len() < 2 {
        return Err(Error::Usage(
            "average needs at least two checkpoints (for example RUN/checkpoints/step-… and RUN/checkpoints/final)".into(),
        ));
    }
    let name = checkpoint::new_folder_name(out, "what it averages, e.g. avg-40k-45k")?;
    let mut loaded: Vec<(Loaded<LoopState>, ExperimentConfig)> = Vec::new();
    for s in sources {
        let dir = checkpoint::resolve(s)?;
        let c: Loaded<LoopState> = checkpoint::load(&dir)?;
        let config = ExperimentConfig::parse(&c.config_toml, &dir.join(checkpoint::CONFIG_FILE))?;
        crate::qmap::require_builtin_sac(&config, &format!("average ({})", dir.display()))?;
        if let Some((first, fc)) = loaded.first()
            && fc.train.seed != config.train.seed
        {
            return Err(Error::Usage(format!(
                "{} has training seed {} and {} seed {}: weights of different runs do not \
                 average to a policy; pass checkpoints of one run",
                dir.display(),
                config.train.seed,
                first.dir.display(),
                fc.train.seed
            )));
        }
        loaded.push((c, config));
    }
    let base = (0..loaded.len())
        .max_by_key(|&i| (loaded[i].0.loop_state.step, i))
        .expect("at least two sources");
    let (b, _) = &loaded[base];
    let refused = |path: &Path, e: explorllm_rl::RlError| Error::Checkpoint {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut sac =
        explorllm_rl::checkpoint::from_bytes(&b.learner).map_err(|e| refused(&b.dir, e))?;
    let others: Vec<&[u8]> = loaded
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != base)
        .map(|(_, (c, _))| c.learner.as_slice())
        .collect();
    // A refused state names the base; the message says which array or setting.
    explorllm_rl::checkpoint::average_into(&mut sac, &others).map_err(|e| refused(&b.dir, e))?;
    let bytes = explorllm_rl::checkpoint::to_bytes(&sac).map_err(|e| refused(out, e))?;
    let root = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let dir = checkpoint::save(&root, &name, &bytes, &b.loop_state, &b.config_toml, 0)?;
    let report = AverageReport {
        out: out.display().to_string(),
        sources: loaded
            .iter()
            .map(|(c, _)| Source {
                checkpoint: c.dir.display().to_string(),
                step: c.loop_state.step,
            })
            .collect(),
        base: b.dir.display().to_string(),
    };
    let json = serde_json::to_vec_pretty(&report).expect("plain data serialises");
    checkpoint::write_atomic(&dir.join(AVERAGE_FILE), &json)?;
    if crate::export::is_export(&b.dir) {
        // The base had no replay buffer or optimiser moments to keep: the
        // average is evaluation-only too, and marked so that training
        // refuses to start from it.
        let marker = crate::export::ExportReport {
            out: out.display().to_string(),
            source: b.dir.display().to_string(),
            step: b.loop_state.step,
            source_bytes: b.learner.len() as u64,
            bytes: bytes.len() as u64,
            note: crate::export::NOTE,
        };
        let json = serde_json::to_vec_pretty(&marker).expect("plain data serialises");
        checkpoint::write_atomic(&dir.join(crate::export::EXPORT_FILE), &json)?;
    }
    Ok(report)
}
