//! Checkpoints: a folder per checkpoint holding the learner's own state
//! (`learner.bin`, from `Algorithm::save_state`), the loop's state
//! (`loop.json`) and the run's config (`config.toml`). A checkpoint folder
//! is written under a temporary name and renamed into place, and the
//! `latest` pointer is replaced atomically too, so a kill at any moment
//! leaves either the old or the new checkpoint, never half of one.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

use serde::{Serialize, de::DeserializeOwned};

use crate::error::{Error, Result};

/// File of the learner state inside a checkpoint.
pub const LEARNER_FILE: &str = "learner.bin";
/// File of the loop state inside a checkpoint.
pub const LOOP_FILE: &str = "loop.json";
/// File of the config inside a checkpoint.
pub const CONFIG_FILE: &str = "config.toml";
/// Periodic checkpoints kept besides `final` and `warmup` by default (older
/// ones are deleted; `train --keep-checkpoints` sets another number).
pub const KEEP: usize = 2;
/// Name of the checkpoint taken at the end of the warm-up (see
/// `TrainOptions::keep_warmup`): the state at the last episode boundary at
/// or before step W, from which runs with another ε can start. It appears
/// only once the run has passed W, renamed from [`WARMUP_PENDING`].
pub const WARMUP: &str = "warmup";
/// The warm-up checkpoint while the run may still reach another episode
/// boundary at or before W.
pub const WARMUP_PENDING: &str = "warmup-pending";

/// Renames the checkpoint `from` under `root` to `to` (replacing it), in
/// one step as far as readers of `to` can tell.
pub fn promote(root: &Path, from: &str, to: &str) -> Result<()> {
    let (src, dst) = (root.join(from), root.join(to));
    if dst.exists() {
        std::fs::remove_dir_all(&dst).map_err(|e| Error::io("cannot replace", &dst, e))?;
    }
    std::fs::rename(&src, &dst).map_err(|e| Error::io("cannot rename into", &dst, e))
}

/// Writes `bytes` to `path` through a temporary sibling, fsync and rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let tmp = path.with_extension(format!(
        "{}tmp",
        path.extension()
            .map(|e| format!("{}.", e.to_string_lossy()))
            .unwrap_or_default()
    ));
    let mut f = std::fs::File::create(&tmp).map_err(|e| Error::io("cannot create", &tmp, e))?;
    f.write_all(bytes)
        .map_err(|e| Error::io("cannot write", &tmp, e))?;
    f.sync_all()
        .map_err(|e| Error::io("cannot sync", &tmp, e))?;
    fault_pause();
    std::fs::rename(&tmp, path).map_err(|e| Error::io("cannot rename into", path, e))
}

/// Environment variable of the fault-injection hook (see `fault_pause`).
pub const FAULT_PAUSE_ENV: &str = "EXPLORLLM_FAULT_PAUSE_MS";

/// Fault-injection hook for `scripts/fault-inject.py`: when
/// `EXPLORLLM_FAULT_PAUSE_MS` is set to a number of milliseconds, every
/// atomic write pauses that long between writing its temporary file and
/// renaming it into place, so that a SIGKILL can land inside a checkpoint
/// write. Unset, it costs one cached environment read per process.
fn fault_pause() {
    static PAUSE: OnceLock<Option<Duration>> = OnceLock::new();
    let pause = PAUSE.get_or_init(|| {
        std::env::var(FAULT_PAUSE_ENV)
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .map(Duration::from_millis)
    });
    if let Some(d) = pause {
        std::thread::sleep(*d);
    }
}

/// Writes a checkpoint named `name` under `root` (e.g. `run/checkpoints`).
/// A periodic one (named by [`step_name`]) becomes `latest`, and periodic
/// ones beyond the newest `keep` are pruned (`keep = 0` keeps them all);
/// `final` and [`WARMUP`] are kept beside them.
pub fn save<L: Serialize>(
    root: &Path,
    name: &str,
    learner: &[u8],
    loop_state: &L,
    config_toml: &str,
    keep: usize,
) -> Result<PathBuf> {
    std::fs::create_dir_all(root).map_err(|e| Error::io("cannot create", root, e))?;
    let dir = root.join(name);
    let tmp = root.join(format!(".{name}.tmp"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| Error::io("cannot remove", &tmp, e))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| Error::io("cannot create", &tmp, e))?;
    let json = serde_json::to_vec_pretty(loop_state).map_err(|e| Error::Checkpoint {
        path: dir.clone(),
        message: format!("cannot serialise the loop state: {e}"),
    })?;
    write_atomic(&tmp.join(LEARNER_FILE), learner)?;
    write_atomic(&tmp.join(LOOP_FILE), &json)?;
    write_atomic(&tmp.join(CONFIG_FILE), config_toml.as_bytes())?;
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(|e| Error::io("cannot replace", &dir, e))?;
    }
    std::fs::rename(&tmp, &dir).map_err(|e| Error::io("cannot rename into", &dir, e))?;
    if name.starts_with("step-") {
        write_atomic(&root.join("latest"), name.as_bytes())?;
        prune(root, keep)?;
    }
    Ok(dir)
}

fn prune(root: &Path, keep: usize) -> Result<()> {
    if keep == 0 {
        return Ok(());
    }
    let mut steps: Vec<String> = std::fs::read_dir(root)
        .map_err(|e| Error::io("cannot list", root, e))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with("step-"))
        .collect();
    steps.sort();
    if steps.len() > keep {
        for n in &steps[..steps.len() - keep] {
            let p = root.join(n);
            std::fs::remove_dir_all(&p).map_err(|e| Error::io("cannot remove", &p, e))?;
        }
    }
    Ok(())
}

/// The name of a periodic checkpoint at `step` (sorts by step).
pub fn step_name(step: u64) -> String {
    format!("step-{step:012}")
}

/// The newest periodic checkpoint under `root`, if any.
pub fn latest(root: &Path) -> Option<PathBuf> {
    let name = std::fs::read_to_string(root.join("latest")).ok()?;
    let dir = root.join(name.trim());
    dir.join(LOOP_FILE).exists().then_some(dir)
}

/// Resolves what a user passed to `eval`: a checkpoint folder, or a run
/// folder (its `checkpoints/final`, else its exported `agent` when the
/// checkpoints were deleted after the run finished, else its latest
/// checkpoint).
pub fn resolve(path: &Path) -> Result<PathBuf> {
    if path.join(LOOP_FILE).exists() {
        return Ok(path.to_path_buf());
    }
    let root = path.join("checkpoints");
    if root.join("final").join(LOOP_FILE).exists() {
        return Ok(root.join("final"));
    }
    let agent = path.join(crate::train::AGENT_DIR);
    if agent.join(LOOP_FILE).exists() && path.join("done.json").exists() {
        return Ok(agent);
    }
    latest(&root).ok_or_else(|| Error::Checkpoint {
        path: path.to_path_buf(),
        message: "is neither a checkpoint folder (with loop.json) nor a run folder with checkpoints; pass the --out folder of `explorllm train` or one of its checkpoints/*".into(),
    })
}

/// Checks `out`, the folder a command is to write a new checkpoint to
/// (`average`, `export`), and returns its name: it must not exist yet and
/// may not bear a name that training and `eval RUN` read as one of a run's
/// own checkpoints. `hint` says what to name it after instead.
pub fn new_folder_name(out: &Path, hint: &str) -> Result<String> {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .ok_or_else(|| Error::Usage(format!("--out {} has no folder name", out.display())))?;
    if name.starts_with("step-")
        || [WARMUP, WARMUP_PENDING, "final", "latest"].contains(&name.as_str())
    {
        return Err(Error::Usage(format!(
            "--out may not be named `{name}`: training and `eval RUN` read that name as one of \
             the run's own checkpoints; name it after {hint}"
        )));
    }
    if out.exists() {
        return Err(Error::Usage(format!(
            "{} exists already; remove it or pass another --out",
            out.display()
        )));
    }
    Ok(name)
}

/// A loaded checkpoint.
pub struct Loaded<L> {
    /// Its folder.
    pub dir: PathBuf,
    /// The learner state bytes.
    pub learner: Vec<u8>,
    /// The loop state.
    pub loop_state: L,
    /// The config text.
    pub config_toml: String,
}

/// Reads a checkpoint folder.
pub fn load<L: DeserializeOwned>(dir: &Path) -> Result<Loaded<L>> {
    let read =
        |f: &str| std::fs::read(dir.join(f)).map_err(|e| Error::io("cannot read", dir.join(f), e));
    let learner = read(LEARNER_FILE)?;
    let loop_state = serde_json::from_slice(&read(LOOP_FILE)?).map_err(|e| Error::Checkpoint {
        path: dir.to_path_buf(),
        message: format!("loop.json is corrupt or from another version: {e}"),
    })?;
    let config_toml = String::from_utf8(read(CONFIG_FILE)?).map_err(|_| Error::Checkpoint {
        path: dir.to_path_buf(),
        message: "config.toml is not UTF-8".into(),
    })?;
    Ok(Loaded {
        dir: dir.to_path_buf(),
        learner,
        loop_state,
        config_toml,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn save_load_latest_and_prune() {
        let t = tempfile::tempdir().unwrap();
        let root = t.path().join("checkpoints");
        for s in [10u64, 20, 30] {
            save(&root, &step_name(s), &[s as u8], &s, "name = 'x'", KEEP).unwrap();
        }
        let l = latest(&root).unwrap();
        assert!(l.ends_with(step_name(30)));
        let c: Loaded<u64> = load(&l).unwrap();
        assert_eq!((c.learner, c.loop_state), (vec![30u8], 30));
        assert!(
            !root.join(step_name(10)).exists(),
            "old checkpoints are pruned"
        );
        assert_eq!(resolve(t.path()).unwrap(), l);
        save(&root, WARMUP, &[2], &2u64, "", KEEP).unwrap();
        assert!(
            latest(&root).unwrap().ends_with(step_name(30)),
            "warmup is not latest"
        );
        save(&root, &step_name(40), &[40], &40u64, "", KEEP).unwrap();
        assert!(root.join(WARMUP).exists(), "warmup is never pruned");
        save(&root, "final", &[1], &1u64, "", KEEP).unwrap();
        assert!(resolve(t.path()).unwrap().ends_with("final"));
        assert!(resolve(&t.path().join("nope")).is_err());
    }

    #[test]
    fn keep_sets_how_many_periodic_checkpoints_stay() {
        let t = tempfile::tempdir().unwrap();
        let count = |root: &Path| {
            std::fs::read_dir(root)
                .unwrap()
                .filter(|e| {
                    e.as_ref()
                        .unwrap()
                        .file_name()
                        .to_string_lossy()
                        .starts_with("step-")
                })
                .count()
        };
        for (keep, left) in [(0, 5), (1, 1), (3, 3)] {
            let root = t.path().join(format!("keep{keep}"));
            for s in 1..=5u64 {
                save(&root, &step_name(s), &[s as u8], &s, "", keep).unwrap();
            }
            assert_eq!(count(&root), left, "keep = {keep}");
            assert!(latest(&root).unwrap().ends_with(step_name(5)));
        }
    }
}
