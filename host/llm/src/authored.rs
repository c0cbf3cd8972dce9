//! The hand-written answers the shipped cassettes are recorded from.
//!
//! They live as Markdown files under `prompts/cassettes/authored/`:
//! `{sh|lh}/high-level/{seed}.md`, `pick-affordance/{seed}.md`,
//! `place-affordance/{seed}.md`, and `{seed}.repair{n}.md` for the n-th
//! repair round. They were written for the offline mode, to cover the
//! qualities and defects the paper describes; they are not recordings of
//! any hosted model, and the cassettes made from them say so
//! ([`Provenance::AuthoredOffline`]).

use std::path::{Path, PathBuf};

use explorllm_api::TaskKind;

use crate::cassette::Provenance;
use crate::chat::{ChatRequest, Completion, Role};
use crate::llm::{Backend, LlmError};
use crate::prompts::task_tag;

/// Answers requests from the authored files of one task.
#[derive(Debug, Clone)]
pub struct AuthoredBackend {
    dir: PathBuf,
    task: TaskKind,
}

impl AuthoredBackend {
    /// Answers for `task` from `dir` (normally `prompts/cassettes/authored`).
    pub fn new(dir: &Path, task: TaskKind) -> Self {
        AuthoredBackend {
            dir: dir.to_path_buf(),
            task,
        }
    }

    /// The file that answers `req`.
    pub fn file_for(&self, req: &ChatRequest) -> Result<PathBuf, LlmError> {
        let base = req
            .template
            .name
            .strip_suffix("+repair")
            .unwrap_or(&req.template.name);
        let folder = match base {
            "high-level" => self.dir.join(task_tag(self.task)).join("high-level"),
            "pick-affordance" | "place-affordance" => self.dir.join(base),
            other => {
                return Err(LlmError::Authored(format!(
                    "no authored answers for template {other:?}"
                )));
            }
        };
        let round = req
            .messages
            .iter()
            .filter(|m| m.role == Role::Assistant)
            .count();
        let name = if round == 0 {
            format!("{}.md", req.seed)
        } else {
            format!("{}.repair{round}.md", req.seed)
        };
        Ok(folder.join(name))
    }
}

impl Backend for AuthoredBackend {
    fn describe(&self) -> String {
        format!("authored offline answers in {}", self.dir.display())
    }

    fn complete(&mut self, req: &ChatRequest) -> Result<Completion, LlmError> {
        let file = self.file_for(req)?;
        let text = std::fs::read_to_string(&file).map_err(|e| {
            LlmError::Authored(format!(
                "{}: {e} (the authored answers cover seeds 0..N of each template)",
                file.display()
            ))
        })?;
        // The files start with a comment block for people; the answer is what follows `---`.
        let answer = match text.split_once("\n---\n") {
            Some((_, answer)) => answer.to_string(),
            None => text,
        };
        Ok(Completion {
            text: answer,
            model: req.model.clone(),
            source: format!("authored {}", file.display()),
        })
    }

    fn provenance(&self) -> Provenance {
        Provenance::AuthoredOffline
    }
}
