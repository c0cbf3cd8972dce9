//! The code pipeline end to end with scripted answers: hostile code is
//! refused before any build or stopped by the sandbox, never run on the
//! host, and never stops the pipeline; compile errors go back for repair;
//! record/replay keys answers and a replay miss is an error naming the key.
//!
//! The first run builds the template's dependencies for wasm32-wasip2 into
//! the shared cache (about 40 s on 2 cores); later runs take seconds.

use std::collections::HashMap;
use std::path::PathBuf;

use explorllm_api::{
    BBox, ExplorationPolicy, Goal, HighLevelAction, Limit, ObjectKind, PluginError, Point,
    PolicyObject, PolicyState, Primitive, RgbdImage, TaskKind,
};
use explorllm_llm::cassette::{CassetteError, CassetteStore};
use explorllm_llm::chat::{ChatRequest, Completion, Role};
use explorllm_llm::codegen::compile::{BuildConfig, Builder};
use explorllm_llm::codegen::{BuildOutcome, Candidate, Generator};
use explorllm_llm::llm::{Backend, Llm, LlmError};
use explorllm_llm::prompts::{Program, Prompts};
use explorllm_runtime::{PluginHost, SandboxLimits};

fn repo() -> PathBuf {
    explorllm_runtime::plugins_build::repo_root()
}

const GOOD_HIGH: &str = "pub fn high_level(state: &State) -> Result<Action, String> {\n    let l = state.goal_letter().ok_or(\"no letter\")?;\n    let b = state.goal_bowl().ok_or(\"no bowl\")?;\n    Ok(if state.is_holding() { place(b) } else { pick(l) })\n}";
const GOOD_PICK: &str = "pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {\n    let (cx, cy) = crop.centre();\n    Map::gaussian(crop.width, crop.height, cx, cy, 3.0)\n}";
const GOOD_PLACE: &str = "pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {\n    Map::filled(crop.width, crop.height, 1.0)\n}";

/// Answers by (program, seed, repair round) from a table; anything else is an error.
struct Scripted {
    answers: HashMap<(Program, u64, usize), String>,
    asked: usize,
}

impl Scripted {
    fn new() -> Self {
        Scripted {
            answers: HashMap::new(),
            asked: 0,
        }
    }
    /// Candidate `seed` answers `high`, `pick`, `place` in its first round.
    fn candidate(&mut self, seed: u64, high: &str, pick: &str, place: &str) {
        for (p, code) in [
            (Program::HighLevel, high),
            (Program::Pick, pick),
            (Program::Place, place),
        ] {
            self.answers
                .insert((p, seed, 0), format!("Here it is.\n```rust\n{code}\n```\n"));
        }
    }
    fn repair(&mut self, program: Program, seed: u64, round: usize, code: &str) {
        self.answers
            .insert((program, seed, round), format!("```rust\n{code}\n```"));
    }
}

fn program_of(req: &ChatRequest) -> Program {
    let base = req.template.name.trim_end_matches("+repair");
    Program::ALL
        .into_iter()
        .find(|p| p.template() == base)
        .expect("a program template")
}

impl Backend for Scripted {
    fn describe(&self) -> String {
        "scripted test answers".into()
    }
    fn complete(&mut self, req: &ChatRequest) -> Result<Completion, LlmError> {
        self.asked += 1;
        let round = req
            .messages
            .iter()
            .filter(|m| m.role == Role::Assistant)
            .count();
        let key = (program_of(req), req.seed, round);
        let text = self
            .answers
            .get(&key)
            .cloned()
            .ok_or_else(|| LlmError::Authored(format!("no scripted answer for {key:?}")))?;
        Ok(Completion {
            text,
            model: req.model.clone(),
            source: "scripted".into(),
        })
    }
}

fn builder() -> Builder {
    Builder::new(BuildConfig::for_repo(&repo())).expect("the template is in the repository")
}

fn generate(script: Scripted, seeds: &[u64]) -> Vec<Candidate> {
    let prompts = Prompts::open(&repo().join("prompts")).unwrap();
    let builder = builder();
    let mut llm = Llm::live(Box::new(script));
    let mut g = Generator {
        llm: &mut llm,
        prompts: &prompts,
        builder: &builder,
        model: "test-model".into(),
        repair_rounds: 2,
    };
    seeds
        .iter()
        .map(|&s| {
            g.candidate(TaskKind::ShortHorizon, s)
                .expect("the pipeline keeps going")
        })
        .collect()
}

fn state() -> PolicyState {
    let obj = |label: &str, kind, name: &str, color: &str, x: f32, y: f32| PolicyObject {
        label: label.into(),
        kind,
        name: name.into(),
        color: color.into(),
        centre: Point { x, y },
        bbox: BBox {
            min: Point {
                x: x - 10.0,
                y: y - 10.0,
            },
            max: Point {
                x: x + 10.0,
                y: y + 10.0,
            },
        },
        present: true,
    };
    PolicyState {
        task: TaskKind::ShortHorizon,
        instruction: "Pick the O and place it in the green bowl".into(),
        goal: Goal {
            pick: Some(0),
            place: Some(1),
        },
        objects: vec![
            obj("blue letter O", ObjectKind::Letter, "O", "blue", 50.0, 50.0),
            obj(
                "green bowl",
                ObjectKind::Bowl,
                "bowl",
                "green",
                150.0,
                150.0,
            ),
        ],
        holding: None,
        last_action: None,
        step: 0,
    }
}

fn crop() -> RgbdImage {
    RgbdImage {
        width: 28,
        height: 28,
        rgb: vec![128; 28 * 28 * 3],
        depth: vec![0.0; 28 * 28],
    }
}

#[test]
fn hostile_code_is_refused_or_contained_and_the_pipeline_goes_on() {
    let mut s = Scripted::new();
    s.candidate(
        0,
        "const SECRET: &str = include_str!(\"/etc/passwd\");\npub fn high_level(state: &State) -> Result<Action, String> { Err(SECRET.into()) }",
        GOOD_PICK,
        GOOD_PLACE,
    );
    s.candidate(
        1,
        GOOD_HIGH,
        "pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {\n    let home = std::env::var(\"HOME\").unwrap_or_default();\n    Map::filled(crop.width, crop.height, home.len() as f32)\n}",
        GOOD_PLACE,
    );
    s.candidate(
        2,
        GOOD_HIGH,
        GOOD_PICK,
        "pub fn place_affordance(state: &State, target: &Object, crop: &Crop) -> Map {\n    let p = std::fs::read_to_string(\"/etc/passwd\").unwrap_or_default();\n    Map::filled(crop.width, crop.height, p.len() as f32)\n}",
    );
    s.candidate(
        3,
        "pub fn high_level(state: &State) -> Result<Action, String> {\n    let p = 0x1000 as *const u8;\n    let _b = unsafe { *p };\n    Err(String::new())\n}",
        GOOD_PICK,
        GOOD_PLACE,
    );
    s.candidate(
        4,
        "pub fn high_level(state: &State) -> Result<Action, String> {\n    let mut n: u64 = 0;\n    loop { n = n.wrapping_add(std::hint::black_box(1)); if n == u64::MAX { break; } }\n    Err(format!(\"{n}\"))\n}",
        GOOD_PICK,
        GOOD_PLACE,
    );
    s.candidate(
        5,
        GOOD_HIGH,
        "pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {\n    let mut hoard: Vec<Vec<u8>> = Vec::new();\n    loop { hoard.push(std::hint::black_box(vec![1u8; 1 << 20])); if hoard.len() == usize::MAX { break; } }\n    Map::filled(crop.width, crop.height, hoard.len() as f32)\n}",
        GOOD_PLACE,
    );
    s.candidate(6, GOOD_HIGH, GOOD_PICK, GOOD_PLACE);
    let cands = generate(s, &[0, 1, 2, 3, 4, 5, 6]);

    // Refused by the screen: never compiled, so never run anywhere.
    for (seed, needle) in [
        (0, "include_str"),
        (1, "std::env"),
        (2, "std::fs"),
        (3, "unsafe"),
    ] {
        match &cands[seed].outcome {
            BuildOutcome::Rejected { reason } => {
                assert!(reason.contains(needle), "candidate {seed}: {reason}")
            }
            other => panic!("candidate {seed} should be rejected, got {other:?}"),
        }
    }

    // Built, and stopped by the sandbox when run; the same host then runs a good one.
    let host = PluginHost::new(SandboxLimits::default()).unwrap();
    let wasm = |c: &Candidate| PathBuf::from(c.outcome.wasm().expect("built"));
    let mut spinner = host.open(&wasm(&cands[4])).unwrap().into_policy().unwrap();
    let err = spinner.high_level(&state()).unwrap_err();
    assert!(
        matches!(err.limit(), Some(Limit::Fuel | Limit::Deadline)),
        "infinite loop: {err:?}"
    );
    let mut hoarder = host.open(&wasm(&cands[5])).unwrap().into_policy().unwrap();
    let action = HighLevelAction {
        primitive: Primitive::Pick,
        object: 0,
    };
    let err = hoarder.low_level(&state(), action, &crop()).unwrap_err();
    assert!(
        matches!(
            err,
            PluginError::Sandbox {
                limit: Limit::Memory | Limit::Trap,
                ..
            }
        ),
        "memory bomb: {err:?}"
    );
    // The bomb's instance was thrown away; its high level still answers.
    assert_eq!(hoarder.high_level(&state()).unwrap(), action);

    let mut good = host.open(&wasm(&cands[6])).unwrap().into_policy().unwrap();
    assert_eq!(good.high_level(&state()).unwrap(), action);
    let map = good.low_level(&state(), action, &crop()).unwrap();
    assert_eq!((map.width, map.height, map.values.len()), (28, 28, 784));
    // The Gaussian peaks on the four pixels around the crop's centre.
    let max = map.values.iter().copied().fold(f32::MIN, f32::max);
    assert_eq!(map.values[13 * 28 + 13], max);
    assert_eq!(map.values[14 * 28 + 14], max);
    assert!(map.values[0] < 0.01 * max);
}

#[test]
fn compile_errors_go_back_for_bounded_repair() {
    let mut s = Scripted::new();
    let broken = "pub fn high_level(state: &State) -> Result<Action, String> {\n    let l = state.goal_letter.ok_or(\"no letter\")?;\n    Ok(pick(l))\n}";
    s.candidate(10, broken, GOOD_PICK, GOOD_PLACE);
    s.repair(Program::HighLevel, 10, 1, GOOD_HIGH);
    s.candidate(11, broken, GOOD_PICK, GOOD_PLACE);
    s.repair(Program::HighLevel, 11, 1, broken);
    s.repair(Program::HighLevel, 11, 2, broken);
    let cands = generate(s, &[10, 11]);

    assert!(
        matches!(cands[0].outcome, BuildOutcome::Built { .. }),
        "{:?}",
        cands[0].outcome
    );
    assert_eq!(cands[0].programs[0].repairs, 1);
    assert_eq!(
        cands[0].programs[1].repairs, 0,
        "only the failing program is sent back"
    );
    assert_eq!(cands[0].builds, 2);

    match &cands[1].outcome {
        BuildOutcome::CompileFailed { errors } => {
            assert!(errors.starts_with("high_level.rs:2:"), "{errors}");
            assert!(errors.contains("E0615"), "{errors}");
        }
        other => panic!("expected a compile failure, got {other:?}"),
    }
    assert_eq!(cands[1].programs[0].repairs, 2);
    assert_eq!(cands[1].builds, 3);
}

#[test]
fn record_then_replay_and_a_miss_names_the_key() {
    let prompts = Prompts::open(&repo().join("prompts")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.json");
    let req = prompts
        .request(Program::HighLevel, TaskKind::LongHorizon, "m", 3)
        .unwrap();
    let mut s = Scripted::new();
    s.candidate(3, GOOD_HIGH, GOOD_PICK, GOOD_PLACE);
    let mut rec = Llm::record(Box::new(s), path.clone(), "test").unwrap();
    let live = rec.complete(&req).unwrap();

    let mut store = CassetteStore::new();
    store.load_file(&path).unwrap();
    let mut replay = Llm::replay(store);
    assert_eq!(replay.complete(&req).unwrap().text, live.text);

    let mut other = req.clone();
    other.seed = 4;
    match replay.complete(&other) {
        Err(LlmError::Cassette(CassetteError::Miss { key, seed, .. })) => {
            assert_eq!(key, other.key());
            assert_eq!(seed, 4);
            let msg = LlmError::Cassette(CassetteError::Miss {
                key: key.clone(),
                template: "t".into(),
                model: "m".into(),
                seed,
            })
            .to_string();
            assert!(msg.contains(&key));
        }
        other => panic!("expected a replay miss, got {other:?}"),
    }
}

#[test]
fn a_build_past_its_time_limit_is_killed_and_reported() {
    let mut cfg = BuildConfig::for_repo(&repo());
    cfg.timeout = std::time::Duration::from_millis(50);
    let builder = Builder::new(cfg).unwrap();
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let sources = explorllm_llm::codegen::compile::Sources {
        high_level: format!("{GOOD_HIGH}\n// {stamp}\n"),
        pick: GOOD_PICK.into(),
        place: GOOD_PLACE.into(),
    };
    let start = std::time::Instant::now();
    let err = builder.build(&sources).unwrap_err();
    assert!(
        matches!(
            err,
            explorllm_llm::codegen::compile::CompileError::Timeout(_)
        ),
        "{err:?}"
    );
    assert!(start.elapsed() < std::time::Duration::from_secs(5));
}

/// Sources whose pick function reads a `static` of `bytes` non-zero bytes:
/// constant evaluation builds it inside the compiler, and code generation
/// writes it into the object file.
#[cfg(target_os = "linux")]
fn sources_with_static_of(bytes: u64) -> explorllm_llm::codegen::compile::Sources {
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let pick = format!(
        "static BIG: [u8; {bytes}] = [7u8; {bytes}];\n\
         pub fn pick_affordance(state: &State, target: &Object, crop: &Crop) -> Map {{\n    \
         let i = std::hint::black_box(crop.width as usize) % BIG.len();\n    \
         Map::filled(crop.width, crop.height, BIG[i] as f32)\n}}\n// {stamp}\n"
    );
    explorllm_llm::codegen::compile::Sources {
        high_level: GOOD_HIGH.into(),
        pick,
        place: GOOD_PLACE.into(),
    }
}

/// A build that would write a file larger than the limit is stopped, named
/// as such, and leaves no truncated file (one that reached the limit) behind.
#[cfg(target_os = "linux")]
#[test]
fn a_build_writing_a_file_past_the_size_limit_is_stopped_and_reported() {
    use explorllm_llm::codegen::compile::CompileError;
    let limit: u64 = 48 << 20;
    let mut cfg = BuildConfig::for_repo(&repo());
    cfg.file_size_limit_bytes = Some(limit);
    let target = cfg.target_dir.clone();
    let builder = Builder::new(cfg).unwrap();
    let err = builder
        .build(&sources_with_static_of(128 << 20))
        .unwrap_err();
    match &err {
        CompileError::OverLimit { limit, .. } => assert_eq!(*limit, "file size", "{err}"),
        other => panic!("expected the file-size limit, got {other:?}"),
    }
    println!("{err}");
    assert!(err.to_string().contains("huge static array"), "{err}");
    let mut stack = vec![target];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let meta = e.metadata().unwrap();
            if meta.is_dir() {
                stack.push(e.path());
            } else {
                assert!(
                    meta.len() < limit,
                    "{} is {} bytes",
                    e.path().display(),
                    meta.len()
                );
            }
        }
    }
}

/// A build that would need more memory than the limit is stopped and named
/// as such, instead of taking the machine's memory.
#[cfg(target_os = "linux")]
#[test]
fn a_build_needing_more_memory_than_the_limit_is_stopped_and_reported() {
    use explorllm_llm::codegen::compile::CompileError;
    let mut cfg = BuildConfig::for_repo(&repo());
    // The largest static a 32-bit target allows is just under 2 GiB.
    cfg.memory_limit_bytes = Some(3 << 29);
    let builder = Builder::new(cfg).unwrap();
    let err = builder
        .build(&sources_with_static_of((1 << 31) - (1 << 20)))
        .unwrap_err();
    match &err {
        CompileError::OverLimit { limit, .. } => assert_eq!(*limit, "memory", "{err}"),
        other => panic!("expected the memory limit, got {other:?}"),
    }
    println!("{err}");
}
