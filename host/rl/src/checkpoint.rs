//! Checkpoints: one safetensors file with every array (networks, target,
//! Adam moments, batch-norm statistics, replay buffer) and a small JSON
//! manifest with the rest (config, counters, entropy coefficient, RNG
//! states) and the SHA-256 of the safetensors file.
//!
//! On disk a checkpoint is a directory with `sac.safetensors` and
//! `manifest.json`, each written to a temporary file, synced and renamed; the
//! manifest goes last, so a crash leaves the previous checkpoint or a pair
//! whose hash does not match (refused with a clear error). In memory
//! ([`Algorithm::save_state`](explorllm_api::Algorithm::save_state)) both
//! parts are joined: magic, manifest length, manifest, safetensors bytes.

use crate::adam::{Adam, ScalarAdam};
use crate::buffer::BufferParts;
use crate::config::SacConfig;
use crate::error::RlError;
use crate::kernels::BnStats;
use crate::network::Encoder;
use crate::params::ParamSet;
use crate::sac::Sac;
use candle_core::Tensor;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// Identifies the format in the manifest.
pub const FORMAT: &str = "explorllm-sac-checkpoint";
/// Version of the format this build writes and reads.
pub const VERSION: u32 = 1;
/// File name of the arrays inside a checkpoint directory.
pub const TENSORS_FILE: &str = "sac.safetensors";
/// File name of the manifest inside a checkpoint directory.
pub const MANIFEST_FILE: &str = "manifest.json";
const MAGIC: &[u8; 8] = b"EXSACv1\n";

/// State of one ChaCha generator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    /// Seed, hex.
    pub seed: String,
    /// Stream number.
    pub stream: u64,
    /// Position in the stream, in 32-bit words (decimal, it is a u128).
    pub word_pos: String,
}

impl RngState {
    fn of(r: &ChaCha8Rng) -> Self {
        RngState {
            seed: hex::encode(r.get_seed()),
            stream: r.get_stream(),
            word_pos: r.get_word_pos().to_string(),
        }
    }

    fn restore(&self) -> Result<ChaCha8Rng, RlError> {
        let bad = || RlError::Checkpoint("manifest has a malformed RNG state".into());
        let seed: [u8; 32] = hex::decode(&self.seed)
            .map_err(|_| bad())?
            .try_into()
            .map_err(|_| bad())?;
        let mut r = ChaCha8Rng::from_seed(seed);
        r.set_stream(self.stream);
        r.set_word_pos(self.word_pos.parse().map_err(|_| bad())?);
        Ok(r)
    }
}

/// The manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version.
    pub version: u32,
    /// The learner's configuration.
    pub config: SacConfig,
    /// Seed the learner was built from.
    pub seed: u64,
    /// Transitions observed.
    pub steps: u64,
    /// Gradient steps taken.
    pub updates: u64,
    /// `log α`, as the bits of an f64 (exact).
    pub log_ent_coef_bits: u64,
    /// Adam state of `log α`: steps, and the bits of m and v.
    pub ent_adam: [u64; 3],
    /// The residual dimensions' own `log α` and its Adam state, in the same
    /// form, when the configuration gives them one
    /// (`residual_entropy_dims` > 0); absent otherwise, and in checkpoints
    /// written before the option existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_ent: Option<ResidualEnt>,
    /// Adam steps of the actor and the critic.
    pub adam_steps: [u64; 2],
    /// Adam steps of the grasp critic, when the configuration has one
    /// (`grasp_critic_coef` > 0); absent otherwise, and in checkpoints
    /// written before the option existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_adam_steps: Option<u64>,
    /// The episodes `residual_argmax_after_success` has counted and whether
    /// its search has started, when the configuration sets it; absent
    /// otherwise, and in checkpoints written before the option existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub argmax_gate: Option<SavedGate>,
    /// Generators: act, update, sample.
    pub rng: [RngState; 3],
    /// Names of the arrays, in order.
    pub tensors: Vec<String>,
    /// SHA-256 of the safetensors bytes, hex.
    pub tensors_sha256: String,
}

/// The state of `residual_argmax_after_success`'s switch in a [`Manifest`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedGate {
    /// The outcomes of the episodes counted, oldest first: `1` a success,
    /// `0` not.
    pub outcomes: String,
    /// Whether the search has started.
    pub on: bool,
}

/// The residual dimensions' entropy coefficient in a [`Manifest`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualEnt {
    /// `log α`, as the bits of an f64.
    pub log_ent_coef_bits: u64,
    /// Adam state of `log α`: steps, and the bits of m and v.
    pub ent_adam: [u64; 3],
}

struct Arrays {
    names: Vec<String>,
    bytes: Vec<(Dtype, Vec<usize>, Vec<u8>)>,
}

impl Arrays {
    fn push(&mut self, name: String, dtype: Dtype, shape: Vec<usize>, bytes: Vec<u8>) {
        self.names.push(name);
        self.bytes.push((dtype, shape, bytes));
    }
    fn f32(&mut self, name: String, shape: Vec<usize>, v: &[f32]) {
        self.push(
            name,
            Dtype::F32,
            shape,
            v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        );
    }
    fn u64(&mut self, name: String, v: &[u64]) {
        self.push(
            name,
            Dtype::U64,
            vec![v.len()],
            v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        );
    }
}

fn params_to(arrays: &mut Arrays, set: &ParamSet) -> Result<(), RlError> {
    for (name, var) in set.entries() {
        let v = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
        arrays.f32(name.clone(), var.dims().to_vec(), &v);
    }
    Ok(())
}

/// Every parameter set of `sac`: actor, critic, target critic and, with
/// one, the grasp critic (in the order of their arrays).
fn param_sets(sac: &Sac) -> Vec<&ParamSet> {
    let mut v = vec![&sac.actor_params, &sac.critic_params, &sac.target_params];
    v.extend(sac.grasp.as_ref().map(|g| &g.params));
    v
}

/// Every optimiser of `sac` with the name of its `adam.<group>.*` arrays.
fn optimizers(sac: &Sac) -> Vec<(&'static str, &Adam)> {
    let mut v = vec![("actor", &sac.actor_opt), ("critic", &sac.critic_opt)];
    v.extend(sac.grasp.as_ref().map(|g| ("grasp", &g.opt)));
    v
}

/// As [`optimizers`], mutable.
fn optimizers_mut(sac: &mut Sac) -> Vec<&mut Adam> {
    let mut v = vec![&mut sac.actor_opt, &mut sac.critic_opt];
    v.extend(sac.grasp.as_mut().map(|g| &mut g.opt));
    v
}

/// Every encoder with batch-norm statistics a state may hold, with the
/// name of its `bn.<net>` array.
fn encoders(sac: &Sac) -> Vec<(&'static str, &Encoder)> {
    let mut v = vec![
        ("actor", &sac.actor.encoder),
        ("critic", &sac.critic.encoder),
        ("critic_target", &sac.critic_target.encoder),
    ];
    v.extend(sac.grasp.as_ref().map(|g| ("grasp", &g.net.encoder)));
    v
}

fn encode(sac: &Sac) -> Result<(Manifest, Vec<u8>), RlError> {
    let mut a = Arrays {
        names: Vec::new(),
        bytes: Vec::new(),
    };
    for set in param_sets(sac) {
        params_to(&mut a, set)?;
    }
    for (group, opt) in optimizers(sac) {
        for (i, (m, v)) in opt.m.iter().zip(&opt.v).enumerate() {
            a.f32(format!("adam.{group}.{i}.m"), vec![m.len()], m);
            a.f32(format!("adam.{group}.{i}.v"), vec![v.len()], v);
        }
    }
    for (net, enc) in encoders(sac) {
        if let Some(s) = enc.running() {
            a.f32(format!("bn.{net}"), vec![2 * (6 + 12)], &s.to_vec());
        }
    }
    let b = sac.buffer.to_parts();
    a.push(
        "buffer.obs_crops".into(),
        Dtype::U8,
        vec![b.obs_crops.len()],
        b.obs_crops,
    );
    a.f32(
        "buffer.obs_floats".into(),
        vec![b.obs_floats.len()],
        &b.obs_floats,
    );
    a.u64("buffer.t_obs".into(), &b.t_obs);
    a.u64("buffer.t_next".into(), &b.t_next);
    a.f32("buffer.actions".into(), vec![b.actions.len()], &b.actions);
    a.f32("buffer.rewards".into(), vec![b.rewards.len()], &b.rewards);
    a.f32("buffer.dones".into(), vec![b.dones.len()], &b.dones);
    a.u64("buffer.counters".into(), &b.counters);

    let views: Vec<(String, TensorView)> = a
        .names
        .iter()
        .zip(&a.bytes)
        .map(|(n, (d, s, bytes))| Ok((n.clone(), TensorView::new(*d, s.clone(), bytes)?)))
        .collect::<Result<_, safetensors::SafeTensorError>>()
        .map_err(|e| RlError::Checkpoint(format!("cannot build the array file: {e}")))?;
    let tensors = safetensors::serialize(views, None)
        .map_err(|e| RlError::Checkpoint(format!("cannot serialise arrays: {e}")))?;
    let manifest = Manifest {
        format: FORMAT.into(),
        version: VERSION,
        config: sac.cfg.clone(),
        seed: sac.seed,
        steps: sac.steps,
        updates: sac.updates,
        log_ent_coef_bits: sac.log_ent_coef.to_bits(),
        ent_adam: [
            sac.ent_opt.t,
            sac.ent_opt.m.to_bits(),
            sac.ent_opt.v.to_bits(),
        ],
        residual_ent: sac.residual_ent.as_ref().map(|(l, opt)| ResidualEnt {
            log_ent_coef_bits: l.to_bits(),
            ent_adam: [opt.t, opt.m.to_bits(), opt.v.to_bits()],
        }),
        adam_steps: [sac.actor_opt.t, sac.critic_opt.t],
        grasp_adam_steps: sac.grasp.as_ref().map(|g| g.opt.t),
        argmax_gate: (sac.cfg.residual_argmax_after_success > 0.0).then(|| {
            let (outcomes, on) = sac.argmax_gate.to_saved();
            SavedGate { outcomes, on }
        }),
        rng: [
            RngState::of(&sac.rng_act),
            RngState::of(&sac.rng_update),
            RngState::of(&sac.rng_sample),
        ],
        tensors: a.names,
        tensors_sha256: hex::encode(Sha256::digest(&tensors)),
    };
    Ok((manifest, tensors))
}

/// The whole learner state as one byte string.
pub fn to_bytes(sac: &Sac) -> Result<Vec<u8>, RlError> {
    let (manifest, tensors) = encode(sac)?;
    let m = serde_json::to_vec(&manifest)
        .map_err(|e| RlError::Checkpoint(format!("cannot write the manifest: {e}")))?;
    let mut out = Vec::with_capacity(16 + m.len() + tensors.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(m.len() as u64).to_le_bytes());
    out.extend_from_slice(&m);
    out.extend_from_slice(&tensors);
    Ok(out)
}

/// Builds a learner from a state written by [`to_bytes`] (an
/// `Algorithm::save_state`, e.g. a run checkpoint's `learner.bin`), using the
/// configuration and seed the state records.
pub fn from_bytes(bytes: &[u8]) -> Result<Sac, RlError> {
    let manifest = manifest_of(bytes)?;
    let mut sac = Sac::new(manifest.config.clone(), manifest.seed)?;
    load_bytes(&mut sac, bytes)?;
    Ok(sac)
}

fn manifest_of(bytes: &[u8]) -> Result<Manifest, RlError> {
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(RlError::Checkpoint(
            "not an explorllm SAC state (bad magic bytes): pass bytes written by save_state".into(),
        ));
    }
    let len = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
    if bytes.len() < 16 + len {
        return Err(RlError::Checkpoint(format!(
            "state is truncated: the manifest needs {len} bytes, {} are there",
            bytes.len() - 16
        )));
    }
    serde_json::from_slice(&bytes[16..16 + len])
        .map_err(|e| RlError::Checkpoint(format!("manifest is not valid: {e}")))
}

/// Restores a state written by [`to_bytes`] into `sac`, which must have been
/// built with the same configuration. On error `sac` is unchanged.
pub fn load_bytes(sac: &mut Sac, bytes: &[u8]) -> Result<(), RlError> {
    let manifest = manifest_of(bytes)?;
    let len = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
    apply(sac, &manifest, &bytes[16 + len..])
}

fn write_atomic(path: &Path, data: &[u8]) -> Result<(), RlError> {
    use std::io::Write;
    let io = |source| RlError::Io {
        path: path.display().to_string(),
        source,
    };
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(data).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io)
}

/// Writes a checkpoint directory (created if missing).
pub fn save(sac: &Sac, dir: &Path) -> Result<(), RlError> {
    std::fs::create_dir_all(dir).map_err(|source| RlError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let (manifest, tensors) = encode(sac)?;
    write_atomic(&dir.join(TENSORS_FILE), &tensors)?;
    let m = serde_json::to_vec_pretty(&manifest)
        .map_err(|e| RlError::Checkpoint(format!("cannot write the manifest: {e}")))?;
    write_atomic(&dir.join(MANIFEST_FILE), &m)
}

/// Loads a checkpoint directory into `sac` (built with the same configuration).
pub fn load(sac: &mut Sac, dir: &Path) -> Result<(), RlError> {
    let read = |name: &str| {
        let p = dir.join(name);
        std::fs::read(&p).map_err(|source| RlError::Io {
            path: p.display().to_string(),
            source,
        })
    };
    let m = read(MANIFEST_FILE)?;
    let manifest: Manifest = serde_json::from_slice(&m)
        .map_err(|e| RlError::Checkpoint(format!("{MANIFEST_FILE} is not valid: {e}")))?;
    let tensors = read(TENSORS_FILE)?;
    apply(sac, &manifest, &tensors)
}

/// Builds a learner from a checkpoint directory, using its configuration.
pub fn open(dir: &Path) -> Result<Sac, RlError> {
    let p = dir.join(MANIFEST_FILE);
    let m = std::fs::read(&p).map_err(|source| RlError::Io {
        path: p.display().to_string(),
        source,
    })?;
    let manifest: Manifest = serde_json::from_slice(&m)
        .map_err(|e| RlError::Checkpoint(format!("{MANIFEST_FILE} is not valid: {e}")))?;
    let mut sac = Sac::new(manifest.config.clone(), manifest.seed)?;
    load(&mut sac, dir)?;
    Ok(sac)
}

fn f32s(st: &SafeTensors, name: &str, shape: &[usize]) -> Result<Vec<f32>, RlError> {
    let t = st
        .tensor(name)
        .map_err(|e| RlError::Checkpoint(format!("array {name} is missing: {e}")))?;
    if t.dtype() != Dtype::F32 || t.shape() != shape {
        return Err(RlError::Checkpoint(format!(
            "array {name} is {:?} {:?}, this learner needs f32 {:?}: the checkpoint was written by a learner with another configuration",
            t.dtype(),
            t.shape(),
            shape
        )));
    }
    Ok(t.data()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
        .collect())
}

fn any_len(st: &SafeTensors, name: &str, dtype: Dtype) -> Result<Vec<u8>, RlError> {
    let t = st
        .tensor(name)
        .map_err(|e| RlError::Checkpoint(format!("array {name} is missing: {e}")))?;
    if t.dtype() != dtype || t.shape().len() != 1 {
        return Err(RlError::Checkpoint(format!(
            "array {name} has type {:?} and shape {:?}, expected a vector of {dtype:?}",
            t.dtype(),
            t.shape()
        )));
    }
    Ok(t.data().to_vec())
}

fn to_f32(b: Vec<u8>) -> Vec<f32> {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
        .collect()
}

fn to_u64(b: Vec<u8>) -> Vec<u64> {
    b.chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

/// Checks that `manifest` and `tensors` form one state written by a learner
/// with `sac`'s configuration, and opens the arrays.
fn verified<'a>(
    sac: &Sac,
    manifest: &Manifest,
    tensors: &'a [u8],
) -> Result<SafeTensors<'a>, RlError> {
    if manifest.format != FORMAT || manifest.version != VERSION {
        return Err(RlError::Checkpoint(format!(
            "format {} version {} is not {FORMAT} version {VERSION}",
            manifest.format, manifest.version
        )));
    }
    if manifest.config != sac.cfg {
        let diff: Vec<String> = config_diff(&sac.cfg, &manifest.config)
            .into_iter()
            .map(|(k, have, got)| format!("{k}: learner {have}, checkpoint {got}"))
            .collect();
        return Err(RlError::Checkpoint(format!(
            "checkpoint was written with another configuration ({}); build the learner from the checkpoint's config",
            diff.join("; ")
        )));
    }
    let digest = hex::encode(Sha256::digest(tensors));
    if digest != manifest.tensors_sha256 {
        return Err(RlError::Checkpoint(format!(
            "array data is corrupt or belongs to another manifest (SHA-256 {digest}, manifest says {})",
            manifest.tensors_sha256
        )));
    }
    SafeTensors::deserialize(tensors)
        .map_err(|e| RlError::Checkpoint(format!("array file is not valid safetensors: {e}")))
}

/// The settings in which `have` and `got` differ, each with its value in
/// both (as JSON; "unset (its default)" for an option a manifest leaves out
/// at its default). Every key set on either side is compared, so options
/// left out of a manifest when off (`miss_memory`, `crop_keypoints`, …) are
/// named too.
fn config_diff(have: &SacConfig, got: &SacConfig) -> Vec<(String, String, String)> {
    let have = serde_json::to_value(have).unwrap_or_default();
    let got = serde_json::to_value(got).unwrap_or_default();
    let (serde_json::Value::Object(h), serde_json::Value::Object(g)) = (have, got) else {
        return Vec::new();
    };
    let keys: std::collections::BTreeSet<&String> = h.keys().chain(g.keys()).collect();
    let shown = |v: Option<&serde_json::Value>| {
        v.map_or_else(|| "unset (its default)".to_string(), |v| v.to_string())
    };
    keys.into_iter()
        .filter(|k| h.get(*k) != g.get(*k))
        .map(|k| (k.clone(), shown(h.get(k)), shown(g.get(k))))
        .collect()
}

/// The [`SacConfig`] settings a branch ([`branch_bytes`]) may change: they
/// steer the updates (step sizes, discount, target tracking, batch and
/// update schedule, the entropy targets, augmentation, the weights and
/// labels of the auxiliary losses, the residual search) and leave what the
/// state holds, and what its numbers mean, as they are. Every other setting
/// shapes the networks, the buffer or the observation (`policy`,
/// `net_arch`, `buffer_size`, `miss_memory`, `crop_keypoints`, …) or only
/// initialises what the state already holds (`ent_coef_init`,
/// `residual_ent_coef_init`), and a branch that changes it is refused.
pub const BRANCH_SETTINGS: &[&str] = &[
    "learning_rate",
    "actor_learning_rate",
    "learning_starts",
    "batch_size",
    "tau",
    "gamma",
    "train_freq",
    "gradient_steps",
    "target_entropy",
    "residual_target_entropy",
    "target_update_interval",
    "rotation_augment",
    "pick_hold_coef",
    "pick_hold_label",
    "grasp_critic_coef",
    "grasp_critic_residual",
    "residual_argmax_coef",
    "residual_argmax_grid",
    "residual_argmax_rows",
    "residual_argmax_proximal",
    "residual_argmax_output_only",
    "residual_argmax_after_success",
    "residual_argmax_success_episodes",
    "residual_argmax_picks",
    "adam_beta1",
    "adam_beta2",
    "adam_eps",
];

/// Restores a state written by [`to_bytes`] into `sac`, whose configuration
/// may differ from the state's in the [`BRANCH_SETTINGS`]: a run that
/// branches from another run's checkpoint with other learner settings (a
/// control without an auxiliary loss from the same pre-switch state, a
/// lower learning rate from a given step). Everything the state holds is
/// restored as [`load_bytes`] restores it, and `sac`'s configuration stays:
/// the next [`to_bytes`] records it, so the branch resumes under its own.
/// `residual_argmax_after_success`'s count carries over when both sides set
/// it (at most the last `residual_argmax_success_episodes` outcomes); when
/// only the branch sets it, the count starts at the branch; when the
/// branch does not, the saved count is dropped. A hold head or a grasp
/// critic cannot be added or removed (`pick_hold_coef`, `grasp_critic_coef`
/// from or to 0): that changes the arrays. Returns the names of the
/// settings that differ. On error `sac` is unchanged.
pub fn branch_bytes(sac: &mut Sac, bytes: &[u8]) -> Result<Vec<String>, RlError> {
    let mut manifest = manifest_of(bytes)?;
    let diff = config_diff(&sac.cfg, &manifest.config);
    let refused: Vec<String> = diff
        .iter()
        .filter(|(k, _, _)| !BRANCH_SETTINGS.contains(&k.as_str()))
        .map(|(k, have, got)| format!("{k}: branch {have}, checkpoint {got}"))
        .collect();
    if !refused.is_empty() {
        return Err(RlError::Checkpoint(format!(
            "cannot branch with other settings that shape the networks, the buffer or the \
             observation, or that only initialise what the state holds ({}); a branch may change \
             only {}",
            refused.join("; "),
            BRANCH_SETTINGS.join(", ")
        )));
    }
    for (key, have, got) in [
        (
            "pick_hold_coef",
            sac.cfg.pick_hold_coef,
            manifest.config.pick_hold_coef,
        ),
        (
            "grasp_critic_coef",
            sac.cfg.grasp_critic_coef,
            manifest.config.grasp_critic_coef,
        ),
    ] {
        if (have > 0.0) != (got > 0.0) {
            return Err(RlError::Checkpoint(format!(
                "cannot branch with {key} = {have} from a checkpoint with {key} = {got}: turning \
                 that part on or off adds or removes arrays; a branch may change its weight \
                 between values above 0"
            )));
        }
    }
    let gate = manifest.argmax_gate.take();
    if sac.cfg.residual_argmax_after_success > 0.0
        && let Some(mut g) = gate
    {
        let window = sac.cfg.residual_argmax_success_episodes.max(1);
        if g.outcomes.len() > window {
            g.outcomes = g.outcomes[g.outcomes.len() - window..].to_string();
        }
        manifest.argmax_gate = Some(g);
    }
    manifest.config = sac.cfg.clone();
    let len = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
    apply(sac, &manifest, &bytes[16 + len..])?;
    Ok(diff.into_iter().map(|(k, _, _)| k).collect())
}

fn apply(sac: &mut Sac, manifest: &Manifest, tensors: &[u8]) -> Result<(), RlError> {
    let st = verified(sac, manifest, tensors)?;
    // The configuration matched, so the residual α is there exactly when
    // the configuration asks for one, unless the manifest was edited.
    let residual = match (&manifest.residual_ent, sac.cfg.residual_entropy_dims) {
        (None, 0) => None,
        (Some(r), d) if d > 0 => Some((
            f64::from_bits(r.log_ent_coef_bits),
            ScalarAdam {
                t: r.ent_adam[0],
                m: f64::from_bits(r.ent_adam[1]),
                v: f64::from_bits(r.ent_adam[2]),
            },
        )),
        (have, d) => {
            return Err(RlError::Checkpoint(format!(
                "the manifest {} a residual entropy coefficient but its configuration has \
                 residual_entropy_dims = {d}; the manifest was changed by hand: restore it",
                if have.is_some() { "has" } else { "lacks" }
            )));
        }
    };

    // Decode everything first; only then touch the learner.
    let grasp_steps = match (manifest.grasp_adam_steps, sac.grasp.is_some()) {
        (None, false) => None,
        (Some(t), true) => Some(t),
        (have, _) => {
            return Err(RlError::Checkpoint(format!(
                "the manifest {} the grasp critic's optimiser steps but its configuration has \
                 grasp_critic_coef = {}; the manifest was changed by hand: restore it",
                if have.is_some() { "has" } else { "lacks" },
                sac.cfg.grasp_critic_coef
            )));
        }
    };
    let mut param_values = Vec::new();
    for set in param_sets(sac) {
        let mut vals = Vec::new();
        for (name, var) in set.entries() {
            vals.push(f32s(&st, name, var.dims())?);
        }
        param_values.push(vals);
    }
    let mut moments = Vec::new();
    for (group, opt) in optimizers(sac) {
        let mut mv = Vec::new();
        for (i, m) in opt.m.iter().enumerate() {
            mv.push((
                f32s(&st, &format!("adam.{group}.{i}.m"), &[m.len()])?,
                f32s(&st, &format!("adam.{group}.{i}.v"), &[m.len()])?,
            ));
        }
        moments.push(mv);
    }
    let mut bn = Vec::new();
    for (net, enc) in encoders(sac) {
        bn.push(if enc.running().is_some() {
            Some(BnStats::from_slice(&f32s(&st, &format!("bn.{net}"), &[36])?).expect("36 values"))
        } else {
            None
        });
    }
    let counters: [u64; 4] = to_u64(any_len(&st, "buffer.counters", Dtype::U64)?)
        .try_into()
        .map_err(|_| RlError::Checkpoint("buffer.counters must hold 4 values".into()))?;
    let parts = BufferParts {
        obs_crops: any_len(&st, "buffer.obs_crops", Dtype::U8)?,
        obs_floats: to_f32(any_len(&st, "buffer.obs_floats", Dtype::F32)?),
        t_obs: to_u64(any_len(&st, "buffer.t_obs", Dtype::U64)?),
        t_next: to_u64(any_len(&st, "buffer.t_next", Dtype::U64)?),
        actions: to_f32(any_len(&st, "buffer.actions", Dtype::F32)?),
        rewards: to_f32(any_len(&st, "buffer.rewards", Dtype::F32)?),
        dones: to_f32(any_len(&st, "buffer.dones", Dtype::F32)?),
        counters,
    };
    let mut buffer = sac.buffer.clone();
    buffer.restore(parts)?;
    let rngs = [
        manifest.rng[0].restore()?,
        manifest.rng[1].restore()?,
        manifest.rng[2].restore()?,
    ];

    // Apply.
    for (set, vals) in param_sets(sac).into_iter().zip(param_values) {
        for ((_, var), v) in set.entries().iter().zip(vals) {
            var.set(&Tensor::from_vec(v, var.shape(), var.device())?)?;
        }
    }
    for (opt, mv) in optimizers_mut(sac).into_iter().zip(moments) {
        for (i, (m, v)) in mv.into_iter().enumerate() {
            opt.m[i] = m;
            opt.v[i] = v;
        }
    }
    sac.actor_opt.t = manifest.adam_steps[0];
    sac.critic_opt.t = manifest.adam_steps[1];
    if let (Some(g), Some(t)) = (sac.grasp.as_mut(), grasp_steps) {
        g.opt.t = t;
    }
    for (enc, s) in encoders_mut(sac).into_iter().zip(bn) {
        if let (Some(dst), Some(s)) = (enc.running_mut(), s) {
            *dst = s;
        }
    }
    sac.buffer = buffer;
    let [ra, ru, rs] = rngs;
    sac.rng_act = ra;
    sac.rng_update = ru;
    sac.rng_sample = rs;
    sac.steps = manifest.steps;
    sac.updates = manifest.updates;
    sac.seed = manifest.seed;
    sac.log_ent_coef = f64::from_bits(manifest.log_ent_coef_bits);
    sac.ent_opt.t = manifest.ent_adam[0];
    sac.ent_opt.m = f64::from_bits(manifest.ent_adam[1]);
    sac.ent_opt.v = f64::from_bits(manifest.ent_adam[2]);
    sac.residual_ent = residual;
    if let Some(g) = &manifest.argmax_gate {
        sac.argmax_gate
            .restore(&g.outcomes, g.on)
            .map_err(RlError::Checkpoint)?;
    }
    Ok(())
}

/// Removes from `sac` what only continued training needs, keeping what acts
/// and what judges: the replay buffer is emptied and the Adam moments and
/// step counts of the actor and the critic are zeroed. Networks, target
/// network, batch-norm statistics, entropy coefficients, counters and
/// generators stay, so the actor and the critic give the same outputs as
/// before. The state [`to_bytes`] writes then is a few megabytes (the
/// paper's network: about 1.8 MB of weights) where a run's checkpoint with
/// 100 000 transitions is about 2 GB: small enough to keep an evaluated
/// agent beside its figures. Training from it would restart with an empty
/// buffer and a fresh optimiser, not continue the run; callers are to mark
/// it as an evaluation-only state.
pub fn strip_training_state(sac: &mut Sac) {
    sac.buffer.clear();
    for opt in optimizers_mut(sac) {
        opt.t = 0;
        for m in opt.m.iter_mut().chain(opt.v.iter_mut()) {
            m.iter_mut().for_each(|x| *x = 0.0);
        }
    }
}

/// The encoders whose batch-norm statistics a state holds, in the order of
/// [`encoders`] (`bn.actor`, `bn.critic`, `bn.critic_target`, `bn.grasp`).
fn encoders_mut(sac: &mut Sac) -> Vec<&mut Encoder> {
    let mut v = vec![
        &mut sac.actor.encoder,
        &mut sac.critic.encoder,
        &mut sac.critic_target.encoder,
    ];
    v.extend(sac.grasp.as_mut().map(|g| &mut g.net.encoder));
    v
}

/// Replaces the networks of `sac` (actor, critic, target critic and their
/// batch-norm running statistics) by their mean over `sac` itself and the
/// states in `others`, each written by [`to_bytes`] with `sac`'s
/// configuration; everything else (optimiser moments, replay buffer,
/// counters, entropy coefficients, generators) stays `sac`'s own.
///
/// This is checkpoint averaging as in stochastic weight averaging (Izmailov
/// et al., 2018) and the checkpoint averaging of machine translation: the
/// weights of one run at nearby points of its trajectory, averaged, give a
/// policy nearer the centre of the region those points wander in. States of
/// different runs (seeds) lie in different basins and do not average to a
/// policy; the caller is to pass states of one run. Batch-norm running
/// statistics are averaged too, an approximation to recomputing them for
/// the averaged weights. The result is meant for evaluation: continuing to
/// train it pairs averaged weights with the Adam moments of `sac`'s state.
///
/// Every state is checked (format, configuration, SHA-256, shapes) before
/// `sac` is touched; on error `sac` is unchanged.
pub fn average_into(sac: &mut Sac, others: &[&[u8]]) -> Result<(), RlError> {
    let sets = param_sets(sac);
    let mut sums: Vec<Vec<Vec<f64>>> = Vec::new();
    for set in &sets {
        let mut s = Vec::new();
        for (_, var) in set.entries() {
            let v = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            s.push(v.into_iter().map(f64::from).collect::<Vec<f64>>());
        }
        sums.push(s);
    }
    let nets = encoders(sac);
    let mut bn_sums: Vec<Option<Vec<f64>>> = nets
        .iter()
        .map(|(_, e)| {
            e.running()
                .map(|r| r.to_vec().into_iter().map(f64::from).collect())
        })
        .collect();
    for bytes in others {
        let manifest = manifest_of(bytes)?;
        let len = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
        let st = verified(sac, &manifest, &bytes[16 + len..])?;
        for (set, sum) in sets.iter().zip(&mut sums) {
            for ((name, var), acc) in set.entries().iter().zip(sum.iter_mut()) {
                for (a, x) in acc.iter_mut().zip(f32s(&st, name, var.dims())?) {
                    *a += f64::from(x);
                }
            }
        }
        for ((net, _), acc) in nets.iter().zip(&mut bn_sums) {
            if let Some(acc) = acc {
                for (a, x) in acc.iter_mut().zip(f32s(&st, &format!("bn.{net}"), &[36])?) {
                    *a += f64::from(x);
                }
            }
        }
    }
    let n = (1 + others.len()) as f64;
    let mean = |acc: &[f64]| acc.iter().map(|a| (a / n) as f32).collect::<Vec<f32>>();
    for (set, sum) in sets.iter().zip(&sums) {
        for ((_, var), acc) in set.entries().iter().zip(sum) {
            var.set(&Tensor::from_vec(mean(acc), var.shape(), var.device())?)?;
        }
    }
    for (enc, acc) in encoders_mut(sac).into_iter().zip(bn_sums) {
        if let (Some(dst), Some(acc)) = (enc.running_mut(), acc) {
            *dst = BnStats::from_slice(&mean(&acc)).expect("36 values");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PolicyKind;

    fn cfg() -> SacConfig {
        SacConfig {
            policy: PolicyKind::Attention { objects: 6 },
            batch_size: 8,
            buffer_size: 16,
            learning_starts: 0,
            ..SacConfig::default()
        }
    }

    fn values(set: &ParamSet) -> Vec<Vec<f32>> {
        set.entries()
            .iter()
            .map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
            .collect()
    }

    /// Learners of two seeds differ in every initial weight; their batch-norm
    /// statistics are set by hand so that they differ too.
    fn learner(seed: u64, bn: f32) -> Sac {
        let mut s = Sac::new(cfg(), seed).unwrap();
        let stats = s.actor.encoder.running_mut().unwrap();
        *stats = BnStats::from_slice(&[bn; 36]).unwrap();
        s
    }

    #[test]
    fn average_into_takes_the_mean_of_every_network_and_keeps_the_rest() {
        let (a, b, c) = (learner(1, 1.0), learner(2, 2.0), learner(3, 6.0));
        let mut avg = learner(1, 1.0);
        avg.steps = 77;
        let (sb, sc) = (to_bytes(&b).unwrap(), to_bytes(&c).unwrap());
        average_into(&mut avg, &[&sb, &sc]).unwrap();
        for (set, (x, y, z)) in [
            (
                &avg.actor_params,
                (&a.actor_params, &b.actor_params, &c.actor_params),
            ),
            (
                &avg.critic_params,
                (&a.critic_params, &b.critic_params, &c.critic_params),
            ),
            (
                &avg.target_params,
                (&a.target_params, &b.target_params, &c.target_params),
            ),
        ] {
            let (got, x, y, z) = (values(set), values(x), values(y), values(z));
            assert_ne!(x, y, "seeds 1 and 2 start from different weights");
            for (i, g) in got.iter().enumerate() {
                for (j, g) in g.iter().enumerate() {
                    let want = (x[i][j] + y[i][j] + z[i][j]) / 3.0;
                    assert!(
                        (g - want).abs() <= 1e-6 * want.abs().max(1.0),
                        "{g} vs {want}"
                    );
                }
            }
        }
        assert_eq!(avg.actor.encoder.running().unwrap().to_vec(), vec![3.0; 36]);
        assert_eq!(avg.steps, 77, "counters stay the base learner's");
        // Averaging a learner with itself changes nothing, bit for bit.
        let mut same = learner(2, 2.0);
        average_into(&mut same, &[&sb]).unwrap();
        assert_eq!(values(&same.actor_params), values(&b.actor_params));
    }

    #[test]
    fn a_stripped_state_acts_the_same_and_drops_buffer_and_moments() {
        let c = SacConfig {
            policy: PolicyKind::Mlp { obs_dim: 3 },
            action_dim: 2,
            ..cfg()
        };
        let mut s = Sac::new(c, 4).unwrap();
        for i in 0..12 {
            let o = [i as f32 * 0.1, 0.5, -0.2];
            s.observe_vector(&o, &[0.3, -0.1], -1.0, &o, i % 5 == 4)
                .unwrap();
        }
        s.train(2).unwrap();
        assert!(!s.buffer.is_empty() && s.actor_opt.t > 0);
        let full = to_bytes(&s).unwrap();
        let probe = [0.2f32, -0.4, 0.9];
        let acted = s.act_vector(&probe, true).unwrap();
        let before = (values(&s.actor_params), values(&s.critic_params));
        strip_training_state(&mut s);
        assert!(s.buffer.is_empty());
        assert_eq!((s.actor_opt.t, s.critic_opt.t), (0, 0));
        assert!(s.critic_opt.m.iter().flatten().all(|x| *x == 0.0));
        assert!(s.actor_opt.v.iter().flatten().all(|x| *x == 0.0));
        let slim = to_bytes(&s).unwrap();
        assert!(slim.len() < full.len(), "{} vs {}", slim.len(), full.len());
        // It loads like any state and acts as the learner did.
        let mut back = from_bytes(&slim).unwrap();
        assert_eq!(
            (values(&back.actor_params), values(&back.critic_params)),
            before
        );
        assert_eq!((back.steps, back.updates), (12, 2));
        assert_eq!(back.act_vector(&probe, true).unwrap(), acted);
    }

    #[test]
    fn unset_optional_keys_stay_out_of_the_manifest() {
        let bytes = to_bytes(&learner(1, 1.0)).unwrap();
        let m = serde_json::to_string(&manifest_of(&bytes).unwrap()).unwrap();
        assert!(!m.contains("actor_learning_rate"), "{m}");
        let fast = Sac::new(
            SacConfig {
                actor_learning_rate: Some(1e-3),
                ..cfg()
            },
            1,
        )
        .unwrap();
        let m = serde_json::to_string(&manifest_of(&to_bytes(&fast).unwrap()).unwrap()).unwrap();
        assert!(m.contains("\"actor_learning_rate\":0.001"), "{m}");
    }

    #[test]
    fn average_into_refuses_another_configuration_and_leaves_the_learner_alone() {
        let other = Sac::new(
            SacConfig {
                batch_size: 4,
                ..cfg()
            },
            2,
        )
        .unwrap();
        let mut base = learner(1, 1.0);
        let before = values(&base.actor_params);
        let good = to_bytes(&learner(2, 2.0)).unwrap();
        let e = average_into(&mut base, &[&good, &to_bytes(&other).unwrap()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("batch_size"), "{e}");
        let mut corrupt = good.clone();
        let k = corrupt.len() - 10;
        corrupt[k] ^= 0xff;
        let e = average_into(&mut base, &[&good, &corrupt])
            .unwrap_err()
            .to_string();
        assert!(e.contains("corrupt"), "{e}");
        assert_eq!(
            values(&base.actor_params),
            before,
            "a refused average changes nothing"
        );
    }
}
