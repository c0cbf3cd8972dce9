//! The command interpreter on many phrasings of both tasks, and on refusals.

use explorllm_api::{Goal, ObjectKind, TaskKind};
use explorllm_perception::{
    InterpretError, InterpretWithLlm, SceneObject, interpret, interpret_or_ask, llm_prompt,
    parse_llm_reply,
};

/// blue O (0), yellow R (1), green V (2), yellow bowl (3), green bowl (4), blue bowl (5).
fn scene() -> Vec<SceneObject> {
    let letter = |c: &str, n: &str| SceneObject {
        label: format!("{c} letter {n}"),
        kind: ObjectKind::Letter,
        name: n.into(),
        color: c.into(),
    };
    let bowl = |c: &str| SceneObject {
        label: format!("{c} bowl"),
        kind: ObjectKind::Bowl,
        name: "bowl".into(),
        color: c.into(),
    };
    vec![
        letter("blue", "O"),
        letter("yellow", "R"),
        letter("green", "V"),
        bowl("yellow"),
        bowl("green"),
        bowl("blue"),
    ]
}

fn sh(pick: u32, place: u32) -> (TaskKind, Goal) {
    (
        TaskKind::ShortHorizon,
        Goal {
            pick: Some(pick),
            place: Some(place),
        },
    )
}

#[test]
fn short_and_long_horizon_phrasings() {
    let s = scene();
    let lh = (TaskKind::LongHorizon, Goal::default());
    let cases: &[(&str, (TaskKind, Goal))] = &[
        ("Pick the O and place it in the green bowl", sh(0, 4)),
        ("pick the R and place it in the blue bowl.", sh(1, 5)),
        ("Pick the V and place it in the yellow bowl", sh(2, 3)),
        ("put the O in the green bowl", sh(0, 4)),
        ("place letter R into the blue bowl", sh(1, 5)),
        ("Move the letter V to the yellow bowl!", sh(2, 3)),
        (
            "Could you put the blue O into the yellow bowl, please?",
            sh(0, 3),
        ),
        ("drop the green letter V in the blue bowl", sh(2, 5)),
        ("Pick up R and put it in the green bowl", sh(1, 4)),
        ("put the o in the green bowl", sh(0, 4)),
        ("place the letter r in the bowl that is blue", sh(1, 5)),
        ("O -> yellow bowl", sh(0, 3)),
        (
            "Take the 'V' and drop it into the green-coloured bowl",
            sh(2, 4),
        ),
        ("put the letter O inside the bowl which is yellow", sh(0, 3)),
        ("PLACE THE V IN THE BLUE BOWL", sh(2, 5)),
        (
            "Put the grey... no wait, the yellow bowl gets the R",
            sh(1, 3),
        ),
        ("Put all letters in the bowl of the corresponding color", lh),
        ("sort all letters into matching bowls", lh),
        ("Put every letter into the bowl with the same colour", lh),
        ("move each letter to its bowl", lh),
        ("put the letters in their bowls", lh),
        ("Match the letters to the bowls by colour", lh),
        ("place all the letters in the bowls of the same color", lh),
        (
            "Put all letters in the bowl of the corresponding colour.",
            lh,
        ),
    ];
    for (text, want) in cases {
        let got = interpret(text, &s).unwrap_or_else(|e| panic!("{text:?}: {e}"));
        assert_eq!((got.task, got.goal), *want, "{text:?}");
    }
    assert!(cases.len() >= 24);
}

#[test]
fn refusals_say_why_and_list_the_scene() {
    let s = scene();
    let listed =
        "blue letter O, yellow letter R, green letter V, yellow bowl, green bowl, blue bowl";
    type Case = (&'static str, fn(&InterpretError) -> bool, &'static str);
    let cases: &[Case] = &[
        ("", |e| matches!(e, InterpretError::Empty), "empty"),
        ("   ?! ", |e| matches!(e, InterpretError::Empty), "empty"),
        (
            "Pick the T and place it in the blue bowl",
            |e| matches!(e, InterpretError::Absent { .. }),
            "letter T",
        ),
        (
            "put the O in the pink bowl",
            |e| matches!(e, InterpretError::Absent { .. }),
            "pink bowl",
        ),
        (
            "put the green O in the blue bowl",
            |e| matches!(e, InterpretError::Absent { .. }),
            "green letter O",
        ),
        (
            "pick the G and place it in the orange bowl",
            |e| matches!(e, InterpretError::Absent { .. }),
            "letter G",
        ),
        (
            "pick the O and the R and put them in the blue bowl",
            |e| matches!(e, InterpretError::Ambiguous { .. }),
            "2 letters",
        ),
        (
            "put the O in the green bowl or the blue bowl",
            |e| matches!(e, InterpretError::Ambiguous { .. }),
            "2 bowls",
        ),
        (
            "don't put the O in the green bowl",
            |e| matches!(e, InterpretError::Negated { .. }),
            "negated",
        ),
        (
            "do not move the R to the blue bowl",
            |e| matches!(e, InterpretError::Negated { .. }),
            "negated",
        ),
        (
            "pick the O",
            |e| matches!(e, InterpretError::NotATask { .. }),
            "cannot read",
        ),
        (
            "put it in the blue bowl",
            |e| matches!(e, InterpretError::NotATask { .. }),
            "cannot read",
        ),
        (
            "put the R in a bowl",
            |e| matches!(e, InterpretError::NotATask { .. }),
            "cannot read",
        ),
        (
            "make me a sandwich",
            |e| matches!(e, InterpretError::NotATask { .. }),
            "cannot read",
        ),
        (
            "put all letters in the blue bowl",
            |e| matches!(e, InterpretError::NotATask { .. }),
            "cannot read",
        ),
        (
            "stack the bowls",
            |e| matches!(e, InterpretError::NotATask { .. }),
            "cannot read",
        ),
    ];
    for (text, is, contains) in cases {
        let e = interpret(text, &s).expect_err(text);
        assert!(is(&e), "{text:?} gave {e:?}");
        let msg = e.to_string();
        assert!(msg.contains(contains), "{text:?}: {msg}");
        if !matches!(e, InterpretError::Empty | InterpretError::Negated { .. }) {
            assert!(
                msg.contains(listed),
                "{text:?} does not list the scene: {msg}"
            );
        }
    }
}

#[test]
fn same_letter_twice_needs_its_colour() {
    let mut s = scene();
    s[2] = SceneObject {
        label: "green letter O".into(),
        kind: ObjectKind::Letter,
        name: "O".into(),
        color: "green".into(),
    };
    let e = interpret("put the O in the blue bowl", &s).unwrap_err();
    assert!(matches!(e, InterpretError::Ambiguous { .. }), "{e}");
    let g = interpret("put the green O in the blue bowl", &s).unwrap();
    assert_eq!(
        g.goal,
        Goal {
            pick: Some(2),
            place: Some(5)
        }
    );
}

/// A scripted reply stands in for the remote model; what is under test is
/// the prompt, the schema check and the fallback order.
struct Scripted {
    reply: Result<String, String>,
    prompts: Vec<String>,
}

impl InterpretWithLlm for Scripted {
    fn complete(&mut self, prompt: &str) -> Result<String, String> {
        self.prompts.push(prompt.to_string());
        self.reply.clone()
    }
}

#[test]
fn the_llm_is_asked_only_when_no_template_fits_and_its_json_is_checked() {
    let s = scene();
    let mut llm = Scripted {
        reply: Ok("```json\n{\"task\": \"short-horizon\", \"pick\": 2, \"place\": 3}\n```".into()),
        prompts: vec![],
    };
    // A template fits: no LLM call.
    let g = interpret_or_ask("put the O in the green bowl", &s, Some(&mut llm)).unwrap();
    assert_eq!(
        g.goal,
        Goal {
            pick: Some(0),
            place: Some(4)
        }
    );
    assert!(llm.prompts.is_empty());
    // Free text: the LLM answers.
    let g = interpret_or_ask(
        "the pointy one belongs with the sunflower-coloured dish",
        &s,
        Some(&mut llm),
    )
    .unwrap();
    assert_eq!((g.task, g.goal), sh(2, 3));
    assert_eq!(llm.prompts.len(), 1);
    assert!(
        llm.prompts[0].contains("2: green letter V") && llm.prompts[0].contains("\"required\"")
    );
    // Absent objects are refused without asking.
    assert!(interpret_or_ask("put the T in the blue bowl", &s, Some(&mut llm)).is_err());
    assert_eq!(llm.prompts.len(), 1);
    // Without an LLM, free text is refused.
    assert!(interpret_or_ask("the pointy one belongs with the dish", &s, None).is_err());
    // A failing client is an error, not a panic.
    let mut down = Scripted {
        reply: Err("timeout".into()),
        prompts: vec![],
    };
    let e = interpret_or_ask("tidy up", &s, Some(&mut down)).unwrap_err();
    assert!(e.to_string().contains("timeout"));
    assert!(llm_prompt("x", &s).contains("5: blue bowl"));
}

#[test]
fn llm_replies_that_break_the_schema_are_refused() {
    let s = scene();
    let ok = parse_llm_reply(r#"{"task":"long-horizon","pick":null,"place":null}"#, &s).unwrap();
    assert_eq!(ok.task, TaskKind::LongHorizon);
    for bad in [
        "no json here",
        "{not json}",
        r#"[1, 2]"#,
        r#"{"task":"short-horizon","pick":0}"#,
        r#"{"task":"short-horizon","pick":0,"place":4,"why":"because"}"#,
        r#"{"task":"medium","pick":0,"place":4}"#,
        r#"{"task":"short-horizon","pick":3,"place":4}"#,
        r#"{"task":"short-horizon","pick":0,"place":1}"#,
        r#"{"task":"short-horizon","pick":0,"place":9}"#,
        r#"{"task":"short-horizon","pick":-1,"place":4}"#,
        r#"{"task":"short-horizon","pick":0.5,"place":4}"#,
        r#"{"task":"short-horizon","pick":"0","place":4}"#,
        r#"{"task":"short-horizon","pick":null,"place":4}"#,
        r#"{"task":"long-horizon","pick":0,"place":null}"#,
    ] {
        assert!(parse_llm_reply(bad, &s).is_err(), "accepted {bad}");
    }
}
