//! The LLM command interpreter and long-horizon planner: answers are
//! checked against their format, and names not in the scene are refused
//! with the scene's labels.

use explorllm_api::{BBox, Goal, ObjectKind, PolicyObject, TaskKind};
use explorllm_llm::chat::{ChatRequest, Completion};
use explorllm_llm::language::{LanguageError, interpret, plan};
use explorllm_llm::llm::{Backend, Llm, LlmError};
use explorllm_llm::prompts::Prompts;

/// Answers every request with one fixed text.
struct Fixed(String);

impl Backend for Fixed {
    fn describe(&self) -> String {
        "fixed".into()
    }
    fn complete(&mut self, req: &ChatRequest) -> Result<Completion, LlmError> {
        Ok(Completion {
            text: self.0.clone(),
            model: req.model.clone(),
            source: "fixed".into(),
        })
    }
}

fn objects() -> Vec<PolicyObject> {
    let o = |label: &str, kind, name: &str, color: &str| PolicyObject {
        label: label.into(),
        kind,
        name: name.into(),
        color: color.into(),
        centre: Default::default(),
        bbox: BBox::default(),
        present: true,
    };
    vec![
        o("blue letter O", ObjectKind::Letter, "O", "blue"),
        o("green letter R", ObjectKind::Letter, "R", "green"),
        o("yellow letter V", ObjectKind::Letter, "V", "yellow"),
        o("blue bowl", ObjectKind::Bowl, "bowl", "blue"),
        o("green bowl", ObjectKind::Bowl, "bowl", "green"),
        o("yellow bowl", ObjectKind::Bowl, "bowl", "yellow"),
    ]
}

fn prompts() -> Prompts {
    Prompts::open(&explorllm_runtime::plugins_build::repo_root().join("prompts")).unwrap()
}

fn ask(answer: &str) -> Result<explorllm_llm::language::Interpretation, LanguageError> {
    let mut llm = Llm::live(Box::new(Fixed(answer.into())));
    interpret(
        &mut llm,
        &prompts(),
        "m",
        "put the O in the green bowl",
        &objects(),
    )
}

#[test]
fn interpreter_checks_the_schema() {
    let ok = ask("```json\n{\"task\": \"short-horizon\", \"pick\": 0, \"place\": 4}\n```").unwrap();
    assert_eq!(ok.task, TaskKind::ShortHorizon);
    assert_eq!(
        ok.goal,
        Goal {
            pick: Some(0),
            place: Some(4)
        }
    );
    let lh = ask("{\"task\": \"long-horizon\", \"pick\": null, \"place\": null}").unwrap();
    assert_eq!(lh.task, TaskKind::LongHorizon);
    for (bad, needle) in [
        ("no json here", "no JSON"),
        ("{\"task\": \"medium\"}", "`task`"),
        (
            "{\"task\": \"short-horizon\", \"pick\": 4, \"place\": 4}",
            "not a letter",
        ),
        (
            "{\"task\": \"short-horizon\", \"pick\": 0, \"place\": 9}",
            "not an object index",
        ),
        ("{\"task\": \"short-horizon\", \"pick\": 0}", "needs both"),
        (
            "{\"task\": \"short-horizon\", \"pick\": \"O\", \"place\": 4}",
            "not an index",
        ),
    ] {
        let e = ask(bad).unwrap_err().to_string();
        assert!(e.contains(needle), "{bad}: {e}");
    }
    match ask("{\"error\": \"the red bowl\", \"objects\": []}") {
        Err(LanguageError::NotInScene { missing, scene }) => {
            assert_eq!(missing, "the red bowl");
            assert_eq!(scene.len(), 6);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn planner_parses_and_checks_commands() {
    let mut llm = Llm::live(Box::new(Fixed(
        "1. Pick the O and place it in the blue bowl.\n2. Pick the R and place it in the green bowl\n".into(),
    )));
    let placed = [false, false, true, false, false, false];
    let cmds = plan(
        &mut llm,
        &prompts(),
        "m",
        "Put all letters in the bowl of the corresponding color",
        &objects(),
        &placed,
    )
    .unwrap();
    assert_eq!(
        cmds,
        vec![
            "Pick the O and place it in the blue bowl".to_string(),
            "Pick the R and place it in the green bowl".to_string()
        ]
    );
    let mut llm = Llm::live(Box::new(Fixed(
        "Pick the T and place it in the blue bowl".into(),
    )));
    let e = plan(&mut llm, &prompts(), "m", "x", &objects(), &placed).unwrap_err();
    assert!(matches!(e, LanguageError::NotInScene { .. }), "{e}");
    let mut llm = Llm::live(Box::new(Fixed("First move the O.".into())));
    let e = plan(&mut llm, &prompts(), "m", "x", &objects(), &placed).unwrap_err();
    assert!(e.to_string().contains("is not"), "{e}");
}
