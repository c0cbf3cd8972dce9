//! The one door every prompt goes through: a [`Backend`] that can answer
//! (a live server, or the hand-written offline answers) behind the
//! record/replay [`Mode`].

use std::path::PathBuf;

use crate::cassette::{Cassette, CassetteError, CassetteStore, Mode, Provenance};
use crate::chat::{ChatRequest, Completion};
use crate::client::{ChatClient, ClientError};

/// Why a completion could not be had.
#[derive(Debug, thiserror::Error)]
pub enum LlmError {
    /// The live client failed.
    #[error(transparent)]
    Client(#[from] ClientError),
    /// The cassettes could not answer (a replay miss names the key).
    #[error(transparent)]
    Cassette(#[from] CassetteError),
    /// `off` or `record` mode without anything to ask.
    #[error(
        "LLM mode {0:?} needs a model to ask: set OPENAI_BASE_URL (and OPENAI_API_KEY), \
         or use --llm-mode replay with the shipped cassettes"
    )]
    NoBackend(Mode),
    /// The hand-written offline answers have no file for this request.
    #[error("authored answers: {0}")]
    Authored(String),
}

/// Something that answers chat requests.
pub trait Backend: Send {
    /// A short description for reports, e.g. `live http://127.0.0.1:8000/v1`.
    fn describe(&self) -> String;
    /// Answers one request.
    fn complete(&mut self, req: &ChatRequest) -> Result<Completion, LlmError>;
    /// The provenance a recording of this backend's answers must carry.
    fn provenance(&self) -> Provenance {
        Provenance::Recorded
    }
}

impl Backend for ChatClient {
    fn describe(&self) -> String {
        format!("live {}", self.url())
    }
    fn complete(&mut self, req: &ChatRequest) -> Result<Completion, LlmError> {
        Ok(ChatClient::complete(self, req)?)
    }
}

/// Record/replay around an optional backend.
pub struct Llm {
    mode: Mode,
    backend: Option<Box<dyn Backend>>,
    store: CassetteStore,
    record: Option<(Cassette, PathBuf)>,
    calls: usize,
}

impl std::fmt::Debug for Llm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Llm")
            .field("mode", &self.mode)
            .field("backend", &self.backend.as_ref().map(|b| b.describe()))
            .field("cassette_answers", &self.store.len())
            .finish()
    }
}

impl Llm {
    /// Replay only, from `store`.
    pub fn replay(store: CassetteStore) -> Self {
        Llm {
            mode: Mode::Replay,
            backend: None,
            store,
            record: None,
            calls: 0,
        }
    }

    /// Live calls to `backend`, nothing recorded.
    pub fn live(backend: Box<dyn Backend>) -> Self {
        Llm {
            mode: Mode::Off,
            backend: Some(backend),
            store: CassetteStore::new(),
            record: None,
            calls: 0,
        }
    }

    /// Live calls to `backend`, every answer written to the cassette at `path`
    /// (entries already there are kept unless re-asked).
    pub fn record(backend: Box<dyn Backend>, path: PathBuf, note: &str) -> Result<Self, LlmError> {
        let cassette = if path.exists() {
            Cassette::load(&path)?
        } else {
            Cassette::new(backend.provenance(), note)
        };
        Ok(Llm {
            mode: Mode::Record,
            backend: Some(backend),
            store: CassetteStore::new(),
            record: Some((cassette, path)),
            calls: 0,
        })
    }

    /// The mode in force.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Requests answered so far.
    pub fn calls(&self) -> usize {
        self.calls
    }

    /// One line saying where answers come from.
    pub fn describe(&self) -> String {
        match (&self.mode, &self.backend) {
            (Mode::Replay, _) => format!("replay of {} cassette answers", self.store.len()),
            (m, Some(b)) => format!("{m:?} via {}", b.describe()).to_lowercase(),
            (m, None) => format!("{m:?} without backend").to_lowercase(),
        }
    }

    /// Answers `req` according to the mode.
    pub fn complete(&mut self, req: &ChatRequest) -> Result<Completion, LlmError> {
        let out = match self.mode {
            Mode::Replay => self.store.answer(req)?,
            Mode::Off => self
                .backend
                .as_mut()
                .ok_or(LlmError::NoBackend(Mode::Off))?
                .complete(req)?,
            Mode::Record => {
                let backend = self
                    .backend
                    .as_mut()
                    .ok_or(LlmError::NoBackend(Mode::Record))?;
                let answer = backend.complete(req)?;
                if let Some((cassette, path)) = &mut self.record {
                    cassette.put(req, &answer.text);
                    cassette.save(path)?;
                }
                answer
            }
        };
        self.calls += 1;
        Ok(out)
    }
}
