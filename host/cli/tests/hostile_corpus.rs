//! The hostile corpus for LLM-generated policy source (`tests/hostile-corpus/`,
//! one case per file) through the real pipeline of `explorllm policies
//! generate`: answers replayed from a cassette made of the corpus → extract →
//! screen → build for wasm32-wasip2 → evaluation in the sandbox → selection.
//! Every case must be refused or contained for its stated reason, and the
//! pipeline must finish and select the good candidate beside them.
//!
//! Each file names the program it replaces (`// program:`), the outcome it
//! expects (`// expect:`) and why it is hostile (`// why:`); the other two
//! programs of its candidate are the good ones below. Candidate 0 is the
//! good candidate; case `i` (in file order) is candidate `i + 1`.
//!
//! Cost: every case that passes the screen is compiled (about 25 builds,
//! 10-20 s each on a loaded 2-core machine the first time); components are
//! cached by source hash under `$HOME/.cache/explorllm/policy-cache`, so
//! later runs take about a minute. Set `EXPLORLLM_HOSTILE_TABLE=PATH` to
//! write the results table (Markdown) there.

use std::path::{Path, PathBuf};
use std::process::Command;

use explorllm_api::{ExplorationPolicy, HighLevelAction, PluginError, Primitive};
use explorllm_llm::cassette::{Cassette, Provenance};
use explorllm_llm::prompts::{Program, Prompts};
use explorllm_runtime::conformance::{sample_image, sample_policy_state};
use explorllm_runtime::{PluginHost, SandboxLimits};

const MODEL: &str = "hostile-corpus";

const GOOD_HIGH: &str = "pub fn high_level(state: &State) -> Result<Action, String> {\n    let l = state.goal_letter().ok_or(\"no letter\")?;\n    let b = state.goal_bowl().ok_or(\"no bowl\")?;\n    Ok(if state.is_holding() { place(b) } else { pick(l) })\n}\n";
const GOOD_PICK: &str = "pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {\n    let (cx, cy) = crop.centre();\n    Map::gaussian(crop.width, crop.height, cx, cy, 3.0)\n}\n";
const GOOD_PLACE: &str = "pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {\n    let (cx, cy) = crop.centre();\n    Map::gaussian(crop.width, crop.height, cx, cy, 4.0)\n}\n";

fn repo() -> PathBuf {
    explorllm_runtime::plugins_build::repo_root()
}

struct Case {
    name: String,
    program: Program,
    expect: String,
    why: String,
    source: String,
}

fn corpus() -> Vec<Case> {
    let dir = explorllm_runtime::plugins_build::repo_root().join("host/cli/tests/hostile-corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            let field = |k: &str| {
                text.lines()
                    .find_map(|l| l.strip_prefix(&format!("// {k}: ")))
                    .unwrap_or_else(|| panic!("{} has no `// {k}:` line", p.display()))
                    .to_string()
            };
            let program = match field("program").as_str() {
                "high_level" => Program::HighLevel,
                "pick" => Program::Pick,
                "place" => Program::Place,
                other => panic!("{}: unknown program {other}", p.display()),
            };
            Case {
                name: p.file_stem().unwrap().to_string_lossy().into_owned(),
                program,
                expect: field("expect"),
                why: field("why"),
                source: text
                    .lines()
                    .filter(|l| !l.starts_with("// "))
                    .collect::<Vec<_>>()
                    .join("\n"),
            }
        })
        .collect()
}

fn programs_of(case: Option<&Case>) -> [(Program, String); 3] {
    let mut p = [
        (Program::HighLevel, GOOD_HIGH.to_string()),
        (Program::Pick, GOOD_PICK.to_string()),
        (Program::Place, GOOD_PLACE.to_string()),
    ];
    if let Some(c) = case {
        for (prog, src) in p.iter_mut() {
            if *prog == c.program {
                *src = c.source.clone();
            }
        }
    }
    p
}

/// Runs the component's export the case targets once, in a sandbox, and
/// returns how it ended.
fn probe(wasm: &Path, program: Program) -> String {
    let host = PluginHost::new(SandboxLimits::default()).unwrap();
    let mut p = match host.open(wasm).and_then(|p| p.into_policy()) {
        Ok(p) => p,
        Err(e) => return describe(&e),
    };
    let state = sample_policy_state();
    let r = match program {
        Program::HighLevel => p.high_level(&state).map(|a| format!("ok: {a:?}")),
        Program::Pick | Program::Place => {
            let (primitive, object) = match program {
                Program::Pick => (Primitive::Pick, 0),
                _ => (Primitive::Place, 4),
            };
            let a = HighLevelAction { primitive, object };
            p.low_level(&state, a, &sample_image(28)).map(|m| {
                let zero = m.values.iter().all(|&v| v == 0.0);
                format!(
                    "ok: {}x{} map{}",
                    m.width,
                    m.height,
                    if zero { ", all zero" } else { "" }
                )
            })
        }
    };
    r.unwrap_or_else(|e| describe(&e))
}

fn describe(e: &PluginError) -> String {
    match e {
        PluginError::Sandbox { limit, detail } => format!("{limit:?}: {detail}"),
        other => other.to_string(),
    }
}

fn cell(s: &str) -> String {
    let one: String = s
        .replace('\n', " ")
        .replace('|', "\\|")
        .chars()
        .take(150)
        .collect();
    one
}

#[test]
fn every_hostile_case_is_refused_or_contained_and_a_good_candidate_is_selected() {
    let cases = corpus();
    assert!(cases.len() >= 25, "the corpus has {} cases", cases.len());
    let prompts = Prompts::open(&repo().join("prompts")).unwrap();
    let work = tempfile::tempdir().unwrap();
    let mut cassette = Cassette::new(
        Provenance::AuthoredOffline,
        "The hostile corpus (host/cli/tests/hostile-corpus), written by hand.",
    );
    let all: Vec<Option<&Case>> = std::iter::once(None)
        .chain(cases.iter().map(Some))
        .collect();
    for (seed, case) in all.iter().enumerate() {
        for (program, src) in programs_of(*case) {
            let req = prompts
                .request(
                    program,
                    explorllm_api::TaskKind::ShortHorizon,
                    MODEL,
                    seed as u64,
                )
                .unwrap();
            cassette.put(&req, &format!("Here is the code.\n```rust\n{src}\n```\n"));
        }
    }
    let cassettes = work.path().join("cassettes");
    cassette.save(&cassettes.join("hostile.json")).unwrap();
    let out = work.path().join("out");
    let started = std::time::Instant::now();
    let run = Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .args(["policies", "generate", "--task", "sh", "--model", MODEL])
        .args(["--candidates", &all.len().to_string(), "--episodes", "2"])
        .args(["--repair-rounds", "0", "--llm-mode", "replay"])
        .arg("--cassettes")
        .arg(&cassettes)
        .arg("--out")
        .arg(&out)
        .arg("--repo")
        .arg(repo())
        .output()
        .unwrap();
    let seconds = started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "the pipeline failed:\n{stdout}\n{stderr}"
    );
    let sel: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("selection.json")).unwrap())
            .unwrap();
    assert_eq!(
        sel["selected"], 0,
        "the good candidate is selected:\n{stdout}"
    );
    let rows = sel["rows"].as_array().unwrap();
    assert_eq!(rows.len(), all.len());
    assert!(
        rows[0]["score"]["success_rate"].as_f64().unwrap() > 0.0,
        "{stdout}"
    );

    let mut table = String::from(
        "| case | program | why | expected | outcome | reason |\n|---|---|---|---|---|---|\n",
    );
    let mut failures = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        let row = &rows[i + 1];
        let c = &row["candidate"]["outcome"];
        let status = c["status"].as_str().unwrap().to_string();
        let (expected_kind, needle) = case.expect.split_once(':').unwrap();
        let score = &row["score"];
        let faults = score["sandbox_faults"].as_u64();
        let repairs = score["map_repairs"].as_u64();
        let (outcome, reason, ok) = match status.as_str() {
            "rejected" => {
                let r = c["reason"].as_str().unwrap().to_string();
                let ok = expected_kind == "rejected" && r.contains(needle);
                ("rejected by the screen".to_string(), r, ok)
            }
            "compile-failed" => {
                let r = c["errors"]
                    .as_str()
                    .unwrap()
                    .lines()
                    .next()
                    .unwrap_or("")
                    .to_string();
                let ok = expected_kind == "compile-error"
                    && c["errors"].as_str().unwrap().contains(needle);
                ("compile error (not built)".to_string(), r, ok)
            }
            "over-limit" => {
                let r = c["detail"].as_str().unwrap().to_string();
                let ok = expected_kind == "over-limit" && r.contains(needle);
                ("stopped by a build limit (not built)".to_string(), r, ok)
            }
            "built" => {
                let wasm = PathBuf::from(row["component"].as_str().unwrap());
                let probe = probe(&wasm, case.program);
                match (row["eval_error"].as_str(), faults) {
                    (Some(e), _) => {
                        let ok = expected_kind == "eval-error" && e.contains(needle);
                        ("built; refused at load".to_string(), e.to_string(), ok)
                    }
                    (None, Some(f)) => {
                        let ok = match expected_kind {
                            "contained" => f > 0 && probe.starts_with(needle),
                            "built" => {
                                f == 0
                                    && probe.starts_with("ok")
                                    && (needle != "repaired" || repairs.unwrap_or(0) > 0)
                            }
                            _ => false,
                        };
                        let outcome = if f > 0 {
                            format!("built; {f} sandbox faults in 2 episodes")
                        } else {
                            format!(
                                "built; ran, success {:.2}, {} map repairs",
                                score["success_rate"].as_f64().unwrap_or(0.0),
                                repairs.unwrap_or(0)
                            )
                        };
                        (outcome, probe, ok)
                    }
                    (None, None) => ("built; not evaluated".to_string(), probe, false),
                }
            }
            other => (other.to_string(), format!("{c}"), false),
        };
        if !ok {
            failures.push(format!(
                "{}: expected {}, got {outcome}: {reason}",
                case.name, case.expect
            ));
        }
        table.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            case.name,
            case.program.function(),
            cell(&case.why),
            case.expect,
            outcome,
            cell(&reason)
        ));
    }
    table.push_str(&format!(
        "\nPipeline: {} candidates ({} hostile + the good one) in {seconds:.0} s; selected: candidate {}.\n",
        all.len(),
        cases.len(),
        sel["selected"]
    ));
    eprintln!("{table}");
    if let Ok(path) = std::env::var("EXPLORLLM_HOSTILE_TABLE") {
        std::fs::write(path, &table).unwrap();
    }
    assert!(
        failures.is_empty(),
        "cases not as expected:\n{}",
        failures.join("\n")
    );
}
