//! From prompt to component: ask for the three programs of a candidate,
//! extract the code, screen it, build it, and on compile errors send them
//! back for a bounded number of repair rounds (paper Fig. 3, "candidate
//! policy code is generated").

pub mod compile;
pub mod extract;
pub mod screen;

use explorllm_api::TaskKind;
use serde::Serialize;

use crate::chat::ChatRequest;
use crate::llm::{Llm, LlmError};
use crate::prompts::{Program, PromptError, Prompts};
use compile::{Builder, Built, CompileError, Sources};

/// Default number of repair rounds after a compile error (per candidate).
/// Code-as-Policies style pipelines rarely gain past two.
pub const DEFAULT_REPAIR_ROUNDS: u32 = 2;

/// Why generation stopped (as opposed to a candidate failing, which is a result).
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// The LLM (or its cassettes) could not answer; a replay miss names the key.
    #[error(transparent)]
    Llm(#[from] LlmError),
    /// A prompt could not be made.
    #[error(transparent)]
    Prompt(#[from] PromptError),
    /// The build machinery itself is broken (not the candidate's code).
    #[error(transparent)]
    Setup(CompileError),
}

/// What became of one program of a candidate.
#[derive(Debug, Clone, Serialize)]
pub struct ProgramRecord {
    /// Which program.
    pub program: Program,
    /// Cassette keys of the requests made for it, first request first.
    pub keys: Vec<String>,
    /// The code as last extracted (empty when none was found).
    pub source: String,
    /// Repair rounds spent on it.
    pub repairs: u32,
}

/// How a candidate ended.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "status", rename_all = "kebab-case")]
pub enum BuildOutcome {
    /// A component was built.
    Built {
        /// Component file.
        wasm: String,
        /// Source hash.
        hash: String,
        /// Build seconds of the last build (0 from the cache).
        seconds: f64,
        /// True when it came from the cache.
        cached: bool,
    },
    /// The screen refused the code: it was never compiled.
    Rejected {
        /// The reason, with the file and line.
        reason: String,
    },
    /// It still did not compile after the repair rounds.
    CompileFailed {
        /// The last compiler errors.
        errors: String,
    },
    /// The build was killed at its time limit.
    TimedOut {
        /// What happened.
        detail: String,
    },
    /// A compiler process hit the build's memory or file-size limit.
    OverLimit {
        /// Which limit and the compiler's words.
        detail: String,
    },
    /// An answer held no code.
    NoCode {
        /// Which program.
        program: Program,
    },
}

impl BuildOutcome {
    /// The component, when one was built.
    pub fn wasm(&self) -> Option<&str> {
        match self {
            BuildOutcome::Built { wasm, .. } => Some(wasm),
            _ => None,
        }
    }

    /// One word for tables.
    pub fn word(&self) -> &'static str {
        match self {
            BuildOutcome::Built { .. } => "built",
            BuildOutcome::Rejected { .. } => "rejected",
            BuildOutcome::CompileFailed { .. } => "compile-error",
            BuildOutcome::TimedOut { .. } => "build-timeout",
            BuildOutcome::OverLimit { .. } => "build-over-limit",
            BuildOutcome::NoCode { .. } => "no-code",
        }
    }
}

/// One generated candidate.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// Candidate number (0-based), also the sampling seed of its requests.
    pub seed: u64,
    /// Its three programs.
    pub programs: Vec<ProgramRecord>,
    /// Build rounds run (1 + repairs that led to a rebuild).
    pub builds: u32,
    /// How it ended.
    pub outcome: BuildOutcome,
}

/// Asks for, screens, builds and repairs candidates.
pub struct Generator<'a> {
    /// Where answers come from.
    pub llm: &'a mut Llm,
    /// The templates.
    pub prompts: &'a Prompts,
    /// The component builder.
    pub builder: &'a Builder,
    /// Model named in requests.
    pub model: String,
    /// Repair rounds allowed per candidate.
    pub repair_rounds: u32,
}

struct Conversation {
    request: ChatRequest,
    answer: String,
    record: ProgramRecord,
}

impl Generator<'_> {
    /// Generates candidate `seed` for `task`. A candidate that fails to
    /// build is a result (its [`BuildOutcome`] says why); only an LLM,
    /// prompt or toolchain failure is an error.
    pub fn candidate(&mut self, task: TaskKind, seed: u64) -> Result<Candidate, GenerateError> {
        let mut convs = Vec::new();
        for program in Program::ALL {
            let request = self.prompts.request(program, task, &self.model, seed)?;
            let answer = self.llm.complete(&request)?.text;
            let record = ProgramRecord {
                program,
                keys: vec![request.key()],
                source: extract::extract_code(&answer).unwrap_or_default(),
                repairs: 0,
            };
            convs.push(Conversation {
                request,
                answer,
                record,
            });
        }
        let mut builds = 0;
        let mut repairs_left = self.repair_rounds;
        loop {
            if let Some(c) = convs.iter().find(|c| c.record.source.trim().is_empty()) {
                let program = c.record.program;
                return Ok(finish(
                    seed,
                    convs,
                    builds,
                    BuildOutcome::NoCode { program },
                ));
            }
            let sources = Sources {
                high_level: convs[0].record.source.clone(),
                pick: convs[1].record.source.clone(),
                place: convs[2].record.source.clone(),
            };
            builds += 1;
            let errors = match self.builder.build(&sources) {
                Ok(Built {
                    wasm,
                    hash,
                    seconds,
                    cached,
                }) => {
                    let outcome = BuildOutcome::Built {
                        wasm: wasm.to_string_lossy().into_owned(),
                        hash,
                        seconds,
                        cached,
                    };
                    return Ok(finish(seed, convs, builds, outcome));
                }
                Err(CompileError::Rejected { module, rejection }) => {
                    let reason = format!("{module}.rs: {rejection}");
                    return Ok(finish(
                        seed,
                        convs,
                        builds,
                        BuildOutcome::Rejected { reason },
                    ));
                }
                Err(CompileError::Timeout(d)) => {
                    let detail = format!("killed after {d:?}");
                    return Ok(finish(
                        seed,
                        convs,
                        builds,
                        BuildOutcome::TimedOut { detail },
                    ));
                }
                Err(e @ CompileError::OverLimit { .. }) => {
                    let detail = e.to_string();
                    return Ok(finish(
                        seed,
                        convs,
                        builds,
                        BuildOutcome::OverLimit { detail },
                    ));
                }
                Err(e @ CompileError::Setup(_)) => return Err(GenerateError::Setup(e)),
                Err(CompileError::Failed { errors }) => errors,
            };
            if repairs_left == 0 {
                return Ok(finish(
                    seed,
                    convs,
                    builds,
                    BuildOutcome::CompileFailed { errors },
                ));
            }
            repairs_left -= 1;
            for conv in convs.iter_mut() {
                let mine = errors_for(conv.record.program, &errors);
                if mine.is_empty() {
                    continue;
                }
                let request = self.prompts.repair(&conv.request, &conv.answer, &mine)?;
                let answer = self.llm.complete(&request)?.text;
                conv.record.keys.push(request.key());
                conv.record.source = extract::extract_code(&answer).unwrap_or_default();
                conv.record.repairs += 1;
                conv.request = request;
                conv.answer = answer;
            }
        }
    }
}

fn finish(seed: u64, convs: Vec<Conversation>, builds: u32, outcome: BuildOutcome) -> Candidate {
    Candidate {
        seed,
        programs: convs.into_iter().map(|c| c.record).collect(),
        builds,
        outcome,
    }
}

/// The compiler error lines that concern `program`: those in its file, and
/// those elsewhere (the fixed template) that name its function. When no
/// line is attributable to any program, every program gets them all.
pub fn errors_for(program: Program, errors: &str) -> String {
    let file = match program {
        Program::HighLevel => "high_level.rs:",
        Program::Pick => "pick.rs:",
        Program::Place => "place.rs:",
    };
    let attributable = |line: &str| {
        Program::ALL.iter().any(|p| {
            let f = match p {
                Program::HighLevel => "high_level.rs:",
                Program::Pick => "pick.rs:",
                Program::Place => "place.rs:",
            };
            line.starts_with(f) || line.contains(p.function())
        })
    };
    let lines: Vec<&str> = errors.lines().collect();
    if !lines.iter().any(|l| attributable(l)) {
        return errors.to_string();
    }
    lines
        .into_iter()
        .filter(|l| {
            l.starts_with(file)
                || (!l.starts_with(file) && !is_generated_file(l) && l.contains(program.function()))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn is_generated_file(line: &str) -> bool {
    ["high_level.rs:", "pick.rs:", "place.rs:"]
        .iter()
        .any(|f| line.starts_with(f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_routed_to_their_program() {
        let e = "pick.rs:3:5: error[E0425]: cannot find value `foo` in this scope\n\
lib.rs:120:20: error[E0425]: cannot find function `place_affordance` in module `place`";
        assert_eq!(
            errors_for(Program::Pick, e),
            "pick.rs:3:5: error[E0425]: cannot find value `foo` in this scope"
        );
        assert!(errors_for(Program::Place, e).contains("place_affordance"));
        assert_eq!(errors_for(Program::HighLevel, e), "");
        let unknown = "lib.rs:1:1: error: something odd";
        assert_eq!(errors_for(Program::HighLevel, unknown), unknown);
    }
}
