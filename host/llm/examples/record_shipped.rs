//! Re-records the shipped cassettes `prompts/cassettes/{sh,lh}.json` from
//! the hand-written offline answers in `prompts/cassettes/authored/`, by
//! running the real generation pipeline (prompts, extraction, screen,
//! build, repair rounds) with those answers as the backend. Run it after
//! any change to a template, an example, the API text or a prompt image:
//!
//! ```text
//! cargo run -p explorllm-llm --example record_shipped
//! ```
//!
//! The cassettes it writes say, in their metadata, that their answers were
//! written by hand and are not recordings of a hosted model.

use std::path::Path;

use explorllm_api::TaskKind;
use explorllm_llm::authored::AuthoredBackend;
use explorllm_llm::codegen::compile::{BuildConfig, Builder};
use explorllm_llm::codegen::{DEFAULT_REPAIR_ROUNDS, Generator};
use explorllm_llm::llm::Llm;
use explorllm_llm::prompts::{Prompts, task_tag};

/// The model name the shipped requests carry: it names the authored answers.
const OFFLINE_MODEL: &str = "offline-authored";
/// Candidates per task.
const CANDIDATES: u64 = 5;
/// The note every shipped cassette carries.
const NOTE: &str = "Written by hand for the offline mode to cover good candidates and the defects the \
paper names (the O picked at its centre; a place map that ignores the held letter's shape). These are \
NOT recordings of a hosted model.";

fn main() -> anyhow::Result<()> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let prompts = Prompts::open(&repo.join("prompts"))?;
    let builder = Builder::new(BuildConfig::for_repo(&repo))?;
    for task in [TaskKind::ShortHorizon, TaskKind::LongHorizon] {
        let path = prompts
            .dir()
            .join(format!("cassettes/{}.json", task_tag(task)));
        // Start from nothing so that stale answers do not survive.
        if path.exists() {
            std::fs::remove_file(&path)?;
        }
        let backend = AuthoredBackend::new(&prompts.dir().join("cassettes/authored"), task);
        let mut llm = Llm::record(Box::new(backend), path.clone(), NOTE)?;
        let mut g = Generator {
            llm: &mut llm,
            prompts: &prompts,
            builder: &builder,
            model: OFFLINE_MODEL.into(),
            repair_rounds: DEFAULT_REPAIR_ROUNDS,
        };
        for seed in 0..CANDIDATES {
            let c = g.candidate(task, seed)?;
            println!("{} candidate {seed}: {}", task_tag(task), c.outcome.word());
        }
        println!("wrote {}", path.display());
    }
    Ok(())
}
