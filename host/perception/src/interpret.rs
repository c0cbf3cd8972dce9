//! The command interpreter: instruction text → task template + object
//! indices.
//!
//! [`interpret`] is deterministic and covers both task templates of the
//! paper and their common paraphrases:
//! - short horizon, "Pick the {letter} and place it in the {colour} bowl":
//!   one letter (`O`, `letter R`, `the blue V`) and one `{colour} bowl`
//!   (or `bowl that is {colour}`);
//! - long horizon, "Put all letters in the bowl of the corresponding
//!   colour": the letters in the plural (`all letters`, `every letter`,
//!   `the letters`) with a colour-matching cue (`corresponding`, `matching`,
//!   `same colour`, `their`/`its` bowl, `match`, `sort`).
//!
//! It refuses, with a message that says why and lists the scene, an
//! instruction that names an object not in the scene, more than one letter,
//! a negation, or neither template. Free text that fits no template can go
//! to an LLM through [`InterpretWithLlm`]; its JSON answer is validated
//! against [`INTERPRETATION_SCHEMA`] before it is used.

use explorllm_api::{Goal, ObjectKind, ObjectTruth, PolicyObject, TaskKind};
use serde_json::Value;

/// One object of the scene as the interpreter knows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneObject {
    /// Full label, e.g. `blue letter O`.
    pub label: String,
    /// Letter or bowl.
    pub kind: ObjectKind,
    /// The letter (`O`) or `bowl`.
    pub name: String,
    /// Colour name.
    pub color: String,
}

impl From<&PolicyObject> for SceneObject {
    fn from(o: &PolicyObject) -> Self {
        SceneObject {
            label: o.label.clone(),
            kind: o.kind,
            name: o.name.clone(),
            color: o.color.clone(),
        }
    }
}

impl From<&ObjectTruth> for SceneObject {
    fn from(o: &ObjectTruth) -> Self {
        SceneObject {
            label: o.label.clone(),
            kind: o.kind,
            name: o.name.clone(),
            color: o.color.clone(),
        }
    }
}

/// What an instruction asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interpretation {
    /// Which template it is.
    pub task: TaskKind,
    /// The marked objects (both `None` for the long-horizon task).
    pub goal: Goal,
}

/// Why an instruction was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InterpretError {
    /// Nothing to interpret.
    #[error("the instruction is empty; say e.g. \"pick the O and place it in the blue bowl\"")]
    Empty,
    /// Fits neither template.
    #[error(
        "cannot read {instruction:?} as a task: name one letter and one coloured bowl \
         (\"put the O in the green bowl\") or ask for all letters in their matching bowls; \
         the scene has: {scene}"
    )]
    NotATask {
        /// The instruction.
        instruction: String,
        /// The scene's objects.
        scene: String,
    },
    /// Names something the scene does not have.
    #[error("the instruction asks for {wanted}, but the scene has no such object; it has: {scene}")]
    Absent {
        /// What was asked for, e.g. `the letter T`.
        wanted: String,
        /// The scene's objects.
        scene: String,
    },
    /// Names more than one candidate where one is needed.
    #[error("the instruction is ambiguous: {what}; the scene has: {scene}")]
    Ambiguous {
        /// What is ambiguous.
        what: String,
        /// The scene's objects.
        scene: String,
    },
    /// A negated instruction ("don't ...") is not a task.
    #[error(
        "{instruction:?} is negated; the tasks are positive (say what to do, not what not to do)"
    )]
    Negated {
        /// The instruction.
        instruction: String,
    },
    /// The LLM failed or answered something the schema refuses.
    #[error("the LLM interpretation was refused: {0}")]
    Llm(String),
}

/// The LLM hook: a client that completes a prompt and returns the model's
/// text, which must be JSON matching [`INTERPRETATION_SCHEMA`]. The LLM
/// crate implements it over its client and cassettes.
pub trait InterpretWithLlm {
    /// Sends `prompt`; returns the reply text or a description of the failure.
    fn complete(&mut self, prompt: &str) -> Result<String, String>;
}

/// JSON Schema of the LLM's answer. `pick` is the index of the letter to
/// move and `place` the index of the bowl; both `null` for the long task.
pub const INTERPRETATION_SCHEMA: &str = r#"{
  "type": "object",
  "properties": {
    "task": { "enum": ["short-horizon", "long-horizon"] },
    "pick": { "type": ["integer", "null"], "minimum": 0 },
    "place": { "type": ["integer", "null"], "minimum": 0 }
  },
  "required": ["task", "pick", "place"],
  "additionalProperties": false
}"#;

const COLORS: [&str; 12] = [
    "yellow", "green", "blue", "cyan", "orange", "pink", "red", "purple", "brown", "gray", "grey",
    "white",
];
const BOWL_WORDS: [&str; 5] = ["bowl", "bowls", "container", "dish", "cup"];
const NEGATIONS: [&str; 5] = ["not", "don", "dont", "never", "without"];
const MATCH_CUES: [&str; 16] = [
    "corresponding",
    "matching",
    "matched",
    "match",
    "same",
    "own",
    "respective",
    "their",
    "its",
    "color",
    "colour",
    "colors",
    "colours",
    "sort",
    "according",
    "coloured",
];
const QUANTIFIERS: [&str; 3] = ["all", "every", "each"];

fn scene_list(objects: &[SceneObject]) -> String {
    if objects.is_empty() {
        "nothing".into()
    } else {
        objects
            .iter()
            .map(|o| o.label.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

fn normal_color(w: &str) -> Option<&'static str> {
    COLORS
        .iter()
        .find(|c| **c == w)
        .map(|c| if *c == "grey" { "gray" } else { c })
}

/// A letter named in the instruction: the letter and the colour before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct LetterMention {
    letter: char,
    color: Option<&'static str>,
}

fn letter_mentions(orig: &[&str], lower: &[String]) -> Vec<LetterMention> {
    let mut out: Vec<LetterMention> = Vec::new();
    for (j, &tok) in orig.iter().enumerate() {
        if tok.chars().count() != 1 || !tok.chars().all(|c| c.is_ascii_alphabetic()) {
            continue;
        }
        let prev = j.checked_sub(1).map(|p| lower[p].as_str());
        let after_cue = matches!(prev, Some("the" | "letter" | "up"));
        let upper = tok.chars().all(|c| c.is_ascii_uppercase());
        // "a"/"A" is the article and "I" the pronoun unless a cue precedes them.
        let article = (tok.eq_ignore_ascii_case("a") || tok == "I") && !after_cue;
        if article || !(upper || after_cue) {
            continue;
        }
        // "the letter X" / "the blue X" / "the blue letter X": colour word
        // just before, skipping "letter".
        let mut k = j;
        if k > 0 && lower[k - 1] == "letter" {
            k -= 1;
        }
        let color = k.checked_sub(1).and_then(|p| normal_color(&lower[p]));
        let m = LetterMention {
            letter: tok
                .chars()
                .next()
                .map(|c| c.to_ascii_uppercase())
                .unwrap_or('?'),
            color,
        };
        if !out
            .iter()
            .any(|o| o.letter == m.letter && (o.color == m.color || m.color.is_none()))
        {
            out.push(m);
        }
    }
    out
}

/// Colours of the bowls named: `{colour} [coloured] bowl` or `bowl that is
/// {colour}` / `bowl coloured {colour}`.
fn bowl_colors(lower: &[String]) -> (bool, Vec<&'static str>) {
    let mut any = false;
    let mut out: Vec<&'static str> = Vec::new();
    for j in 0..lower.len() {
        if !BOWL_WORDS.contains(&lower[j].as_str()) {
            continue;
        }
        any = true;
        let before = (j.saturating_sub(3)..j)
            .rev()
            .find_map(|p| normal_color(&lower[p]));
        let after = || {
            (j + 1..(j + 5).min(lower.len()))
                .take_while(|&p| !BOWL_WORDS.contains(&lower[p].as_str()))
                .find_map(|p| normal_color(&lower[p]))
        };
        if let Some(c) = before.or_else(after)
            && !out.contains(&c)
        {
            out.push(c);
        }
    }
    (any, out)
}

/// Interprets `instruction` over the scene's objects (see the module docs).
pub fn interpret(
    instruction: &str,
    objects: &[SceneObject],
) -> Result<Interpretation, InterpretError> {
    let orig: Vec<&str> = instruction
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .collect();
    if orig.is_empty() {
        return Err(InterpretError::Empty);
    }
    let lower: Vec<String> = orig.iter().map(|w| w.to_lowercase()).collect();
    let scene = || scene_list(objects);
    if lower.iter().any(|w| NEGATIONS.contains(&w.as_str())) {
        return Err(InterpretError::Negated {
            instruction: instruction.trim().into(),
        });
    }
    let letters = letter_mentions(&orig, &lower);
    let plural = lower.iter().any(|w| w == "letters")
        || lower
            .windows(2)
            .any(|p| QUANTIFIERS.contains(&p[0].as_str()) && p[1] == "letter");
    let cue = lower.iter().any(|w| MATCH_CUES.contains(&w.as_str()));
    let (bowl_named, colors) = bowl_colors(&lower);

    if plural && letters.is_empty() {
        if cue && colors.is_empty() {
            return Ok(Interpretation {
                task: TaskKind::LongHorizon,
                goal: Goal::default(),
            });
        }
        return Err(InterpretError::NotATask {
            instruction: instruction.trim().into(),
            scene: scene(),
        });
    }
    if letters.len() > 1 {
        let names: Vec<String> = letters.iter().map(|m| m.letter.to_string()).collect();
        return Err(InterpretError::Ambiguous {
            what: format!(
                "it names {} letters ({}), a task moves one",
                letters.len(),
                names.join(", ")
            ),
            scene: scene(),
        });
    }
    let (Some(m), true) = (letters.first(), bowl_named) else {
        return Err(InterpretError::NotATask {
            instruction: instruction.trim().into(),
            scene: scene(),
        });
    };
    let color = match colors.as_slice() {
        [c] => *c,
        [] => {
            return Err(InterpretError::NotATask {
                instruction: instruction.trim().into(),
                scene: scene(),
            });
        }
        many => {
            return Err(InterpretError::Ambiguous {
                what: format!(
                    "it names {} bowls ({}), a task has one target",
                    many.len(),
                    many.join(", ")
                ),
                scene: scene(),
            });
        }
    };
    let letter_name = m.letter.to_string();
    let candidates: Vec<usize> = (0..objects.len())
        .filter(|&i| {
            let o = &objects[i];
            o.kind == ObjectKind::Letter
                && o.name.eq_ignore_ascii_case(&letter_name)
                && m.color.is_none_or(|c| o.color.eq_ignore_ascii_case(c))
        })
        .collect();
    let wanted_letter = match m.color {
        Some(c) => format!("the {c} letter {}", m.letter),
        None => format!("the letter {}", m.letter),
    };
    let pick = match candidates.as_slice() {
        [i] => *i,
        [] => {
            return Err(InterpretError::Absent {
                wanted: wanted_letter,
                scene: scene(),
            });
        }
        _ => {
            return Err(InterpretError::Ambiguous {
                what: format!(
                    "{wanted_letter} matches {} objects; name its colour",
                    candidates.len()
                ),
                scene: scene(),
            });
        }
    };
    let place = objects
        .iter()
        .position(|o| o.kind == ObjectKind::Bowl && o.color.eq_ignore_ascii_case(color))
        .ok_or_else(|| InterpretError::Absent {
            wanted: format!("the {color} bowl"),
            scene: scene(),
        })?;
    Ok(Interpretation {
        task: TaskKind::ShortHorizon,
        goal: Goal {
            pick: Some(pick as u32),
            place: Some(place as u32),
        },
    })
}

/// The prompt sent to the LLM for an instruction the parser cannot read.
pub fn llm_prompt(instruction: &str, objects: &[SceneObject]) -> String {
    let mut p = String::from(
        "You map a robot instruction to one of two tabletop tasks.\n\
         short-horizon: move one letter into one bowl (pick = the letter's index, place = the bowl's index).\n\
         long-horizon: put every letter into the bowl of its own colour (pick and place are null).\n\
         Objects in the scene (index: label):\n",
    );
    for (i, o) in objects.iter().enumerate() {
        p.push_str(&format!("{i}: {}\n", o.label));
    }
    p.push_str(&format!(
        "Instruction: {instruction:?}\n\
         Answer with one JSON object and nothing else, matching this JSON Schema:\n{INTERPRETATION_SCHEMA}\n"
    ));
    p
}

/// Validates an LLM reply against [`INTERPRETATION_SCHEMA`] and the scene:
/// exactly the keys `task`, `pick`, `place`; a short-horizon answer picks a
/// letter and places into a bowl; a long-horizon answer has both `null`.
/// A Markdown code fence around the JSON is tolerated.
pub fn parse_llm_reply(
    reply: &str,
    objects: &[SceneObject],
) -> Result<Interpretation, InterpretError> {
    let err = |s: String| InterpretError::Llm(s);
    let start = reply
        .find('{')
        .ok_or_else(|| err(format!("no JSON object in {reply:?}")))?;
    let end = reply
        .rfind('}')
        .ok_or_else(|| err(format!("no JSON object in {reply:?}")))?;
    if end < start {
        return Err(err(format!("no JSON object in {reply:?}")));
    }
    let v: Value =
        serde_json::from_str(&reply[start..=end]).map_err(|e| err(format!("not JSON: {e}")))?;
    let obj = v
        .as_object()
        .ok_or_else(|| err("the answer is not a JSON object".into()))?;
    if let Some(k) = obj
        .keys()
        .find(|k| !["task", "pick", "place"].contains(&k.as_str()))
    {
        return Err(err(format!("unexpected key {k:?}")));
    }
    let index = |key: &str, kind: ObjectKind| -> Result<Option<u32>, InterpretError> {
        match obj.get(key) {
            None => Err(err(format!("missing key {key:?}"))),
            Some(Value::Null) => Ok(None),
            Some(Value::Number(n)) => {
                let i = n
                    .as_u64()
                    .ok_or_else(|| err(format!("{key} must be a non-negative integer, got {n}")))?;
                let o = objects.get(i as usize).ok_or_else(|| {
                    err(format!(
                        "{key} = {i} but the scene has {} objects",
                        objects.len()
                    ))
                })?;
                if o.kind != kind {
                    return Err(err(format!(
                        "{key} = {i} is the {}, not a {kind:?}",
                        o.label
                    )));
                }
                Ok(Some(i as u32))
            }
            Some(other) => Err(err(format!(
                "{key} must be an integer or null, got {other}"
            ))),
        }
    };
    let pick = index("pick", ObjectKind::Letter)?;
    let place = index("place", ObjectKind::Bowl)?;
    let task = match obj.get("task").and_then(Value::as_str) {
        Some("short-horizon") => TaskKind::ShortHorizon,
        Some("long-horizon") => TaskKind::LongHorizon,
        other => {
            return Err(err(format!(
                "task must be short-horizon or long-horizon, got {other:?}"
            )));
        }
    };
    match (task, pick, place) {
        (TaskKind::ShortHorizon, Some(_), Some(_)) | (TaskKind::LongHorizon, None, None) => {
            Ok(Interpretation {
                task,
                goal: Goal { pick, place },
            })
        }
        (TaskKind::ShortHorizon, _, _) => Err(err(
            "a short-horizon answer needs both pick and place".into(),
        )),
        (TaskKind::LongHorizon, _, _) => {
            Err(err("a long-horizon answer has pick and place null".into()))
        }
    }
}

/// The parser first; an instruction that fits no template goes to `llm`
/// when one is given. Refusals for absent objects, ambiguity and negation
/// are final: an LLM must not invent a target the scene does not have.
pub fn interpret_or_ask(
    instruction: &str,
    objects: &[SceneObject],
    llm: Option<&mut dyn InterpretWithLlm>,
) -> Result<Interpretation, InterpretError> {
    match (interpret(instruction, objects), llm) {
        (Err(InterpretError::NotATask { .. }), Some(llm)) => {
            let reply = llm
                .complete(&llm_prompt(instruction, objects))
                .map_err(InterpretError::Llm)?;
            parse_llm_reply(&reply, objects)
        }
        (result, _) => result,
    }
}
