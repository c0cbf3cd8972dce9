//! Record and replay of LLM answers.
//!
//! Every request is keyed by [`ChatRequest::key`] (SHA-256 of its canonical
//! JSON: model, messages, images, temperature, seed, max tokens, template
//! name and version). A cassette is a JSON file of such entries. Three modes:
//!
//! - `off`: every request goes to the backend; nothing is read or written.
//! - `record`: every request goes to the backend and its answer is written
//!   to the record cassette (the file is rewritten after each entry, so an
//!   interrupted run keeps what it got).
//! - `replay` (the offline default): answers come only from cassettes; a
//!   request that is not in them is an error naming its key — never a
//!   silent live call.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::chat::{ChatRequest, Completion};

/// The cassette format this crate reads and writes.
pub const CASSETTE_FORMAT: &str = "explorllm-cassette/1";

/// Where the answers in a cassette came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Provenance {
    /// Written by hand for the offline mode: not a recording of any model.
    AuthoredOffline,
    /// Recorded from a live model server.
    Recorded,
}

/// One recorded answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// [`ChatRequest::key`] of the request.
    pub key: String,
    /// Template name and version, for people reading the file.
    pub template: String,
    /// Model named in the request.
    pub model: String,
    /// Seed of the request.
    pub seed: u64,
    /// The request's canonical JSON (images as hashes), so a miss can be diffed.
    pub canonical_request: String,
    /// The answer text.
    pub response: String,
}

/// A cassette file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cassette {
    /// Always [`CASSETTE_FORMAT`].
    pub format: String,
    /// Where the answers came from.
    pub provenance: Provenance,
    /// A sentence for people: what this cassette is.
    pub note: String,
    /// The answers, in the order they were made.
    pub entries: Vec<Entry>,
}

impl Cassette {
    /// An empty cassette.
    pub fn new(provenance: Provenance, note: impl Into<String>) -> Self {
        Cassette {
            format: CASSETTE_FORMAT.to_string(),
            provenance,
            note: note.into(),
            entries: Vec::new(),
        }
    }

    /// Reads a cassette file.
    pub fn load(path: &Path) -> Result<Self, CassetteError> {
        let text = std::fs::read_to_string(path).map_err(|e| CassetteError::Io {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
        let c: Cassette = serde_json::from_str(&text).map_err(|e| CassetteError::Format {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
        if c.format != CASSETTE_FORMAT {
            return Err(CassetteError::Format {
                path: path.to_path_buf(),
                detail: format!(
                    "format is {:?}, this build reads {CASSETTE_FORMAT:?}",
                    c.format
                ),
            });
        }
        Ok(c)
    }

    /// Writes the cassette as pretty JSON (entries in insertion order).
    pub fn save(&self, path: &Path) -> Result<(), CassetteError> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| CassetteError::Io {
                path: dir.to_path_buf(),
                detail: e.to_string(),
            })?;
        }
        let mut text = serde_json::to_string_pretty(self).expect("cassettes serialise");
        text.push('\n');
        std::fs::write(path, text).map_err(|e| CassetteError::Io {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })
    }

    /// Adds or replaces the entry for `req`.
    pub fn put(&mut self, req: &ChatRequest, response: &str) {
        let entry = Entry {
            key: req.key(),
            template: format!("{}@{}", req.template.name, req.template.version),
            model: req.model.clone(),
            seed: req.seed,
            canonical_request: req.canonical_json(),
            response: response.to_string(),
        };
        match self.entries.iter_mut().find(|e| e.key == entry.key) {
            Some(old) => *old = entry,
            None => self.entries.push(entry),
        }
    }
}

/// Why a cassette could not answer.
#[derive(Debug, thiserror::Error)]
pub enum CassetteError {
    /// Replay mode met a request that no loaded cassette holds.
    #[error(
        "replay miss: no cassette holds request {key} (template {template}, model {model}, seed {seed}); \
         the prompt, model or seed differ from what was recorded — record it with `--llm-mode record` \
         (needs a model server), or use the shipped model and candidate count"
    )]
    Miss {
        /// The request's key.
        key: String,
        /// Template name and version.
        template: String,
        /// Model named in the request.
        model: String,
        /// Seed of the request.
        seed: u64,
    },
    /// A cassette file could not be read or written.
    #[error("cassette {path}: {detail}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
    /// A cassette file is not valid.
    #[error("cassette {path} is not a valid {CASSETTE_FORMAT} file: {detail}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// Two cassettes answer the same request differently.
    #[error("cassettes disagree on request {key}: {first} and {second} hold different answers")]
    Conflict {
        /// The request's key.
        key: String,
        /// One file.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
}

/// The three record/replay modes (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Live calls only.
    Off,
    /// Live calls, answers written to the record cassette.
    Record,
    /// Cassettes only; a miss is an error.
    Replay,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "off" => Ok(Mode::Off),
            "record" => Ok(Mode::Record),
            "replay" => Ok(Mode::Replay),
            other => Err(format!(
                "unknown LLM mode {other:?}: use off, record or replay"
            )),
        }
    }
}

/// Answers loaded from cassette files, by key.
#[derive(Debug, Default, Clone)]
pub struct CassetteStore {
    answers: BTreeMap<String, (String, PathBuf, Provenance)>,
}

impl CassetteStore {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }

    /// Loads one cassette file into the store.
    pub fn load_file(&mut self, path: &Path) -> Result<(), CassetteError> {
        let cassette = Cassette::load(path)?;
        for e in cassette.entries {
            if let Some((old, first, _)) = self.answers.get(&e.key) {
                if *old != e.response {
                    return Err(CassetteError::Conflict {
                        key: e.key,
                        first: first.clone(),
                        second: path.to_path_buf(),
                    });
                }
                continue;
            }
            self.answers
                .insert(e.key, (e.response, path.to_path_buf(), cassette.provenance));
        }
        Ok(())
    }

    /// Loads every `*.json` cassette directly in `dir`, in name order.
    pub fn load_dir(&mut self, dir: &Path) -> Result<usize, CassetteError> {
        let read = std::fs::read_dir(dir).map_err(|e| CassetteError::Io {
            path: dir.to_path_buf(),
            detail: e.to_string(),
        })?;
        let mut files: Vec<PathBuf> = read
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        for f in &files {
            self.load_file(f)?;
        }
        Ok(files.len())
    }

    /// Number of answers held.
    pub fn len(&self) -> usize {
        self.answers.len()
    }

    /// True when no answer is held.
    pub fn is_empty(&self) -> bool {
        self.answers.is_empty()
    }

    /// The answer to `req`, or a [`CassetteError::Miss`] naming its key.
    pub fn answer(&self, req: &ChatRequest) -> Result<Completion, CassetteError> {
        let key = req.key();
        match self.answers.get(&key) {
            Some((text, path, provenance)) => Ok(Completion {
                text: text.clone(),
                model: req.model.clone(),
                source: format!(
                    "cassette {} ({})",
                    path.file_name().unwrap_or_default().to_string_lossy(),
                    match provenance {
                        Provenance::AuthoredOffline => "authored offline, not a model recording",
                        Provenance::Recorded => "recorded",
                    }
                ),
            }),
            None => Err(CassetteError::Miss {
                key,
                template: format!("{}@{}", req.template.name, req.template.version),
                model: req.model.clone(),
                seed: req.seed,
            }),
        }
    }
}
