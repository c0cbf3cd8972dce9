//! The shipped prompts and cassettes are consistent: the few-shot examples
//! are the code compiled with the plugins, the cassettes say what they
//! are, and replaying them builds every shipped candidate offline — the
//! path `explorllm policies generate` takes on a fresh clone.

use std::path::PathBuf;

use explorllm_api::TaskKind;
use explorllm_llm::cassette::{Cassette, CassetteStore, Provenance};
use explorllm_llm::codegen::compile::{BuildConfig, Builder, PRELUDE_LINE};
use explorllm_llm::codegen::{BuildOutcome, Generator};
use explorllm_llm::llm::Llm;
use explorllm_llm::prompts::{Program, Prompts};

/// The model name the shipped cassettes' requests carry.
const OFFLINE_MODEL: &str = "offline-authored";
/// Candidates shipped per task.
const SHIPPED: u64 = 5;

fn repo() -> PathBuf {
    explorllm_runtime::plugins_build::repo_root()
}

#[test]
fn few_shot_examples_are_the_compiled_template_code() {
    for f in ["high_level", "pick", "place"] {
        let example =
            std::fs::read_to_string(repo().join(format!("prompts/examples/{f}.rs"))).unwrap();
        let compiled = std::fs::read_to_string(
            repo().join(format!("plugins/policy-template/generated/src/{f}.rs")),
        )
        .unwrap();
        let body = compiled
            .strip_prefix(PRELUDE_LINE)
            .map(|s| s.trim_start_matches('\n'))
            .expect("the generated copy starts with the prelude line");
        assert_eq!(
            body, example,
            "prompts/examples/{f}.rs and its copy in the template differ"
        );
    }
}

#[test]
fn shipped_cassettes_declare_they_are_not_model_recordings() {
    for task in ["sh", "lh"] {
        let c = Cassette::load(&repo().join(format!("prompts/cassettes/{task}.json"))).unwrap();
        assert_eq!(c.provenance, Provenance::AuthoredOffline);
        assert!(
            c.note.contains("NOT recordings of a hosted model"),
            "{}",
            c.note
        );
        assert!(c.entries.iter().all(|e| e.model == OFFLINE_MODEL));
    }
}

#[test]
fn shipped_cassettes_replay_every_candidate_offline() {
    let prompts = Prompts::open(&repo().join("prompts")).unwrap();
    let builder = Builder::new(BuildConfig::for_repo(&repo())).unwrap();
    for (tag, task) in [
        ("sh", TaskKind::ShortHorizon),
        ("lh", TaskKind::LongHorizon),
    ] {
        let mut store = CassetteStore::new();
        store
            .load_file(&repo().join(format!("prompts/cassettes/{tag}.json")))
            .unwrap();
        // Every first-round request is answered (a stale cassette fails here, naming the key).
        for seed in 0..SHIPPED {
            for p in Program::ALL {
                let req = prompts.request(p, task, OFFLINE_MODEL, seed).unwrap();
                store.answer(&req).unwrap_or_else(|e| {
                    panic!("{tag} candidate {seed} {p:?}: {e}; re-record (prompts/README.md)")
                });
            }
        }
        let mut llm = Llm::replay(store);
        let mut g = Generator {
            llm: &mut llm,
            prompts: &prompts,
            builder: &builder,
            model: OFFLINE_MODEL.into(),
            repair_rounds: 2,
        };
        for seed in 0..SHIPPED {
            let c = g.candidate(task, seed).unwrap();
            assert!(
                matches!(c.outcome, BuildOutcome::Built { .. }),
                "{tag} candidate {seed}: {:?}",
                c.outcome
            );
            let repairs: u32 = c.programs.iter().map(|p| p.repairs).sum();
            assert_eq!(repairs, u32::from(seed == 4), "{tag} candidate {seed}");
        }
    }
}
