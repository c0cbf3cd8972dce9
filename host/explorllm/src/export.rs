//! `explorllm export`: a checkpoint for evaluation only, without what only
//! continued training needs (built-in SAC only).
//!
//! A run's checkpoint holds the replay buffer: about 2 GB at the paper's
//! 100 000 transitions, too large to keep beside a result. The exported
//! folder keeps the networks (actor, critic, target, batch-norm
//! statistics), the entropy coefficients, counters, the loop state and the
//! config, and drops the buffer and the optimiser moments: a few megabytes
//! that `eval`, `qmap` and `frames` read like any checkpoint and that act
//! exactly as the source does. Training cannot start from it (`--fork-from`
//! refuses it; it is never a run's `latest`), because a run continued from
//! an empty buffer and a fresh optimiser would not be the same run.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::checkpoint::{self, Loaded};
use crate::config::ExperimentConfig;
use crate::error::{Error, Result};
use crate::train::LoopState;

/// File in an exported checkpoint naming its source; its presence marks
/// the folder as evaluation-only.
pub const EXPORT_FILE: &str = "export.json";

/// What `export` wrote (also the content of [`EXPORT_FILE`]).
#[derive(Debug, Clone, Serialize)]
pub struct ExportReport {
    /// The exported checkpoint folder.
    pub out: String,
    /// The checkpoint it was exported from.
    pub source: String,
    /// Its environment step.
    pub step: u64,
    /// Bytes of the source's learner state.
    pub source_bytes: u64,
    /// Bytes of the exported learner state.
    pub bytes: u64,
    /// What the export keeps and drops.
    pub note: &'static str,
}

/// The note every export carries.
pub const NOTE: &str = "evaluation only: networks, batch-norm statistics, entropy coefficients, \
     counters and loop state of the source; replay buffer and optimiser moments dropped, so \
     training cannot continue from it";

/// True when `dir` is a folder written by [`export`].
pub fn is_export(dir: &Path) -> bool {
    dir.join(EXPORT_FILE).is_file()
}

/// Exports the checkpoint `source` (a checkpoint folder, or a run folder:
/// its final or latest checkpoint) into the new folder `out`. Files beside
/// the learner state that describe it (an average's `average.json`) come
/// along.
pub fn export(source: &Path, out: &Path) -> Result<ExportReport> {
    let name = checkpoint::new_folder_name(out, "the agent it holds, e.g. agent-100k")?;
    let dir = checkpoint::resolve(source)?;
    let c: Loaded<LoopState> = checkpoint::load(&dir)?;
    let config = ExperimentConfig::parse(&c.config_toml, &dir.join(checkpoint::CONFIG_FILE))?;
    crate::qmap::require_builtin_sac(&config, &format!("export ({})", dir.display()))?;
    let refused = |path: &Path, e: explorllm_rl::RlError| Error::Checkpoint {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut sac = explorllm_rl::checkpoint::from_bytes(&c.learner).map_err(|e| refused(&dir, e))?;
    explorllm_rl::checkpoint::strip_training_state(&mut sac);
    let bytes = explorllm_rl::checkpoint::to_bytes(&sac).map_err(|e| refused(out, e))?;
    let root = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let written = checkpoint::save(&root, &name, &bytes, &c.loop_state, &c.config_toml, 0)?;
    let average = dir.join(crate::average::AVERAGE_FILE);
    if average.is_file() {
        let text = std::fs::read(&average).map_err(|e| Error::io("cannot read", &average, e))?;
        checkpoint::write_atomic(&written.join(crate::average::AVERAGE_FILE), &text)?;
    }
    let report = ExportReport {
        out: out.display().to_string(),
        source: dir.display().to_string(),
        step: c.loop_state.step,
        source_bytes: c.learner.len() as u64,
        bytes: bytes.len() as u64,
        note: NOTE,
    };
    let json = serde_json::to_vec_pretty(&report).expect("plain data serialises");
    checkpoint::write_atomic(&written.join(EXPORT_FILE), &json)?;
    Ok(report)
}
