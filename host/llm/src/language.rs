//! The two language-only uses of the LLM: interpreting a free-text
//! instruction into the goal (template `command-interpreter`, JSON output
//! checked against its schema) and splitting a long-horizon instruction
//! into short-horizon commands (template `long-horizon-planner`, the
//! Socratic Models decomposition). The deterministic parser and the
//! template planner cover the paper's two task templates offline; these
//! paths are for free text, through the same record/replay front.

use std::collections::BTreeMap;

use explorllm_api::{Goal, ObjectKind, PolicyObject, TaskKind};
use serde_json::Value;

use crate::llm::{Llm, LlmError};
use crate::prompts::{PromptError, Prompts};

/// Why an instruction could not be turned into a goal or a plan.
#[derive(Debug, thiserror::Error)]
pub enum LanguageError {
    /// The model or its cassettes failed.
    #[error(transparent)]
    Llm(#[from] LlmError),
    /// The prompt could not be made.
    #[error(transparent)]
    Prompt(#[from] PromptError),
    /// The model's answer does not follow the requested format.
    #[error(
        "the model's answer does not follow the {template} format: {detail}; answer was: {answer}"
    )]
    Format {
        /// Which template.
        template: &'static str,
        /// What is wrong.
        detail: String,
        /// The answer, shortened.
        answer: String,
    },
    /// The instruction names something that is not in the scene.
    #[error("the instruction names {missing}, which is not in the scene; the scene has: {}", scene.join(", "))]
    NotInScene {
        /// What is missing, as the model put it.
        missing: String,
        /// The labels in the scene.
        scene: Vec<String>,
    },
}

/// An interpreted instruction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interpretation {
    /// Which task the instruction is.
    pub task: TaskKind,
    /// The goal (both `None` for the long-horizon task).
    pub goal: Goal,
}

fn object_list(objects: &[PolicyObject]) -> String {
    objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.present)
        .map(|(i, o)| format!("{i}: {}", o.label))
        .collect::<Vec<_>>()
        .join("\n")
}

fn short(text: &str) -> String {
    let t: String = text.chars().take(200).collect();
    if text.chars().count() > 200 {
        format!("{t}…")
    } else {
        t
    }
}

/// The first JSON object in `text` (models sometimes wrap it in prose or a fence).
fn first_json_object(text: &str) -> Option<Value> {
    let start = text.find('{')?;
    let end = text.rfind('}')?;
    serde_json::from_str(text.get(start..=end)?).ok()
}

/// Interprets `instruction` over `objects` with the `command-interpreter`
/// template. The answer must be `{"task": "short-horizon"|"long-horizon",
/// "pick": index|null, "place": index|null}`, with a short-horizon pick
/// naming a present letter and place a present bowl; or `{"error": ...}`
/// when the instruction names something absent.
pub fn interpret(
    llm: &mut Llm,
    prompts: &Prompts,
    model: &str,
    instruction: &str,
    objects: &[PolicyObject],
) -> Result<Interpretation, LanguageError> {
    const T: &str = "command-interpreter";
    let mut vars = BTreeMap::new();
    vars.insert("objects", object_list(objects));
    vars.insert("instruction", instruction.trim().to_string());
    let req = prompts.custom(T, &vars, model, 0)?;
    let answer = llm.complete(&req)?.text;
    let bad = |detail: String| LanguageError::Format {
        template: T,
        detail,
        answer: short(&answer),
    };
    let v = first_json_object(&answer).ok_or_else(|| bad("no JSON object".into()))?;
    let scene: Vec<String> = objects
        .iter()
        .filter(|o| o.present)
        .map(|o| o.label.clone())
        .collect();
    if let Some(missing) = v.get("error") {
        return Err(LanguageError::NotInScene {
            missing: missing.as_str().unwrap_or("an object").to_string(),
            scene,
        });
    }
    let task = match v.get("task").and_then(Value::as_str) {
        Some("short-horizon") => TaskKind::ShortHorizon,
        Some("long-horizon") => TaskKind::LongHorizon,
        other => {
            return Err(bad(format!(
                "`task` is {other:?}, not short-horizon or long-horizon"
            )));
        }
    };
    let index = |key: &str, kind: ObjectKind| -> Result<Option<u32>, LanguageError> {
        match v.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::Number(n)) => {
                let i = n
                    .as_u64()
                    .filter(|&i| (i as usize) < objects.len())
                    .ok_or_else(|| bad(format!("`{key}` = {n} is not an object index")))?;
                let o = &objects[i as usize];
                if !o.present || o.kind != kind {
                    return Err(bad(format!(
                        "`{key}` = {i} is {}, not a {}",
                        o.label,
                        match kind {
                            ObjectKind::Letter => "letter",
                            ObjectKind::Bowl => "bowl",
                        }
                    )));
                }
                Ok(Some(i as u32))
            }
            Some(other) => Err(bad(format!("`{key}` is {other}, not an index or null"))),
        }
    };
    let goal = Goal {
        pick: index("pick", ObjectKind::Letter)?,
        place: index("place", ObjectKind::Bowl)?,
    };
    match task {
        TaskKind::ShortHorizon if goal.pick.is_none() || goal.place.is_none() => Err(bad(
            "a short-horizon goal needs both `pick` and `place`".into(),
        )),
        TaskKind::LongHorizon if goal.pick.is_some() || goal.place.is_some() => Err(bad(
            "a long-horizon instruction has no single `pick`/`place`".into(),
        )),
        _ => Ok(Interpretation { task, goal }),
    }
}

/// Splits a long-horizon instruction into short-horizon commands with the
/// `long-horizon-planner` template. `placed[i]` marks letters already in
/// their bowl (Inner Monologue's feedback), shown to the model. Every
/// returned line is checked: it must read "Pick the {letter} and place it
/// in the {color} bowl" for a letter and a bowl in the scene.
pub fn plan(
    llm: &mut Llm,
    prompts: &Prompts,
    model: &str,
    instruction: &str,
    objects: &[PolicyObject],
    placed: &[bool],
) -> Result<Vec<String>, LanguageError> {
    const T: &str = "long-horizon-planner";
    let listing = objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.present)
        .map(|(i, o)| {
            if placed.get(i).copied().unwrap_or(false) {
                format!("{i}: {} (already in its bowl)", o.label)
            } else {
                format!("{i}: {}", o.label)
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let mut vars = BTreeMap::new();
    vars.insert("objects", listing);
    vars.insert("instruction", instruction.trim().to_string());
    let req = prompts.custom(T, &vars, model, 0)?;
    let answer = llm.complete(&req)?.text;
    let mut commands = Vec::new();
    for line in answer.lines() {
        let line = line
            .trim()
            .trim_start_matches(|c: char| c.is_ascii_digit() || c == '.' || c == '-' || c == ')')
            .trim()
            .trim_end_matches('.');
        if line.is_empty() || line.starts_with("```") {
            continue;
        }
        let parsed = line
            .strip_prefix("Pick the ")
            .and_then(|r| r.split_once(" and place it in the "))
            .and_then(|(letter, rest)| rest.strip_suffix(" bowl").map(|c| (letter, c)));
        let Some((letter, color)) = parsed else {
            return Err(LanguageError::Format {
                template: T,
                detail: format!(
                    "line {line:?} is not \"Pick the {{letter}} and place it in the {{color}} bowl\""
                ),
                answer: short(&answer),
            });
        };
        let has_letter = objects.iter().any(|o| {
            o.present && o.kind == ObjectKind::Letter && o.name.eq_ignore_ascii_case(letter.trim())
        });
        let has_bowl = objects.iter().any(|o| {
            o.present && o.kind == ObjectKind::Bowl && o.color.eq_ignore_ascii_case(color.trim())
        });
        if !has_letter || !has_bowl {
            return Err(LanguageError::NotInScene {
                missing: if has_letter {
                    format!("the {color} bowl")
                } else {
                    format!("the letter {letter}")
                },
                scene: objects
                    .iter()
                    .filter(|o| o.present)
                    .map(|o| o.label.clone())
                    .collect(),
            });
        }
        commands.push(format!(
            "Pick the {} and place it in the {} bowl",
            letter.trim(),
            color.trim()
        ));
    }
    Ok(commands)
}
