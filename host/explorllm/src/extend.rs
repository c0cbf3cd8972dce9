//! Continuing a finished run to a larger budget (`train --extend-to N`).
//!
//! A finished run holds `checkpoints/final` (the state at its last step,
//! replay buffer included), `final.json` (its final evaluations), `agent/`
//! (built-in SAC: the final checkpoint for evaluation only) and
//! `done.json`. Extending it to `N` steps:
//!
//! 1. checks that the run's own config is the given one but for
//!    `train.total_steps`, which must grow;
//! 2. turns `checkpoints/final` into the periodic checkpoint of its step
//!    (`checkpoints/step-…`, its `config.toml` now with `total_steps = N`)
//!    and points `checkpoints/latest` at it;
//! 3. writes the new `config.toml`;
//! 4. moves `final.json`, the exported `agent/` and `done.json` to
//!    `extended/final-<steps>.json`, `extended/agent-<steps>` and
//!    `extended/done-<steps>.json`, so the shorter run's final evaluation
//!    and agent stay beside the longer one's.
//!
//! The training loop then resumes from that checkpoint as after a kill.
//! Every step is safe to repeat: a call interrupted between two of them is
//! completed by the next one, and a run already prepared (its `config.toml`
//! says `N`, no `done.json`) is left alone and simply resumed.
//!
//! The result is not the same run as one trained to `N` from the start: the
//! shorter run cut its last episode at its budget (it is logged as an
//! episode of that length), and its final evaluations drew no randomness of
//! the run, so the later steps see the same states a straight run would
//! only up to that cut.

use std::path::{Path, PathBuf};

use crate::checkpoint;
use crate::config::ExperimentConfig;
use crate::error::{Error, Result};

/// Folder (inside the run) that keeps the shorter runs' `done.json` and
/// `final.json`.
pub const HISTORY_DIR: &str = "extended";

/// What [`prepare`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Prepared {
    /// The finished run was turned into a resumable one at `from_step`.
    Extended {
        /// The step of the shorter run's final checkpoint.
        from_step: u64,
        /// The shorter run's `total_steps`.
        from_total: u64,
        /// Where its `final.json` went.
        kept_final: PathBuf,
    },
    /// Nothing to do: the folder was already prepared for this budget
    /// (an earlier call stopped after preparing it, or training was
    /// interrupted since); resume it.
    AlreadyPrepared,
}

/// Makes the finished run in `out` resumable to `config.train.total_steps`
/// (see the module docs). `config` is the run's config with the new budget.
pub fn prepare(config: &ExperimentConfig, out: &Path) -> Result<Prepared> {
    let new_total = config.train.total_steps;
    let stored_path = out.join("config.toml");
    let stored_text = std::fs::read_to_string(&stored_path).map_err(|e| {
        Error::io(
            "cannot read (is this a run folder? --extend-to continues a finished run)",
            &stored_path,
            e,
        )
    })?;
    let stored = ExperimentConfig::parse(&stored_text, &stored_path)?;
    let mut as_extended = stored.clone();
    as_extended.train.total_steps = new_total;
    let new_toml = config.to_toml();
    if as_extended.to_toml() != new_toml {
        return Err(Error::Usage(format!(
            "{} was trained with another config than the one given (besides train.total_steps); \
             extend it with its own config.toml",
            out.display()
        )));
    }
    let done = out.join("done.json");
    let root = out.join("checkpoints");
    if !done.exists() {
        if stored.train.total_steps == new_total {
            return Ok(Prepared::AlreadyPrepared);
        }
        return Err(Error::Usage(format!(
            "{} is not a finished run (no done.json); finish it first with --resume, \
             then extend it",
            out.display()
        )));
    }
    // The shorter budget, from its summary: the config may already say N
    // when an earlier call stopped half-way.
    let old_total = read_u64(&done, "steps")?;
    if new_total == old_total && stored.train.total_steps == new_total {
        // Finished at this budget already; resuming says so.
        return Ok(Prepared::AlreadyPrepared);
    }
    if new_total <= old_total {
        return Err(Error::Usage(format!(
            "--extend-to {new_total} is not above the run's {old_total} steps"
        )));
    }
    // 2. final -> step-N (or an earlier call already moved it).
    let final_dir = root.join("final");
    let from_step = match read_u64(&final_dir.join(checkpoint::LOOP_FILE), "step") {
        Ok(s) => s,
        Err(final_err) => match checkpoint::latest(&root)
            .and_then(|d| read_u64(&d.join(checkpoint::LOOP_FILE), "step").ok())
        {
            // An earlier call renamed final already; latest points at it.
            Some(s) if s >= old_total => s,
            _ => return Err(final_err),
        },
    };
    let name = checkpoint::step_name(from_step);
    let step_dir = root.join(&name);
    if final_dir.exists() {
        checkpoint::promote(&root, "final", &name)?;
    }
    checkpoint::write_atomic(&step_dir.join(checkpoint::CONFIG_FILE), new_toml.as_bytes())?;
    checkpoint::write_atomic(&root.join("latest"), name.as_bytes())?;
    // 3. The run's config.
    checkpoint::write_atomic(&stored_path, new_toml.as_bytes())?;
    // 4. The shorter run's results, kept; done.json last, so that until it
    // moves a repeated call completes this one.
    let history = out.join(HISTORY_DIR);
    std::fs::create_dir_all(&history).map_err(|e| Error::io("cannot create", &history, e))?;
    let kept_final = history.join(format!("final-{old_total}.json"));
    let final_json = out.join("final.json");
    if final_json.exists() {
        std::fs::rename(&final_json, &kept_final)
            .map_err(|e| Error::io("cannot rename into", &kept_final, e))?;
    }
    let agent = out.join(crate::train::AGENT_DIR);
    if agent.exists() {
        let kept_agent = history.join(format!("agent-{old_total}"));
        std::fs::rename(&agent, &kept_agent)
            .map_err(|e| Error::io("cannot rename into", &kept_agent, e))?;
    }
    let kept_done = history.join(format!("done-{old_total}.json"));
    std::fs::rename(&done, &kept_done)
        .map_err(|e| Error::io("cannot rename into", &kept_done, e))?;
    Ok(Prepared::Extended {
        from_step,
        from_total: old_total,
        kept_final,
    })
}

/// The unsigned integer `key` of the JSON object in `path`.
fn read_u64(path: &Path, key: &str) -> Result<u64> {
    let bytes = std::fs::read(path)
        .map_err(|e| Error::io("cannot read (it is needed to continue the run)", path, e))?;
    let v: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| Error::Checkpoint {
        path: path.to_path_buf(),
        message: format!("is corrupt: {e}"),
    })?;
    v.get(key)
        .and_then(serde_json::Value::as_u64)
        .ok_or_else(|| Error::Checkpoint {
            path: path.to_path_buf(),
            message: format!("has no `{key}`"),
        })
}
