//! Compile time of one candidate with a warm dependency cache: the time
//! from generated source to a finished component when the template's
//! dependencies are already built in the shared target directory (the
//! normal case after the first candidate). Each round changes the source
//! (a unique comment), so the component cache never answers.
//!
//! ```text
//! cargo run --release -p explorllm-llm --example bench_compile -- [ROUNDS] [cold]
//! ```
//!
//! With `cold`, a fresh, empty target directory is used, so round 0 (the
//! `first_s` figure) is the cost of the very first candidate on a machine.
//!
//! Prints one JSON line last: `{"rounds":…, "median_s":…, "max_s":…, "first_s":…}`.

use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use explorllm_llm::codegen::compile::{BuildConfig, Builder, Sources};

fn main() -> anyhow::Result<()> {
    let rounds: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(5);
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut cfg = BuildConfig::for_repo(&repo);
    let cold = std::env::args().nth(2).as_deref() == Some("cold");
    let scratch = tempfile::tempdir()?;
    if cold {
        cfg.target_dir = scratch.path().join("target");
        cfg.cache_dir = scratch.path().join("cache");
    }
    let builder = Builder::new(cfg)?;
    let read = |f: &str| std::fs::read_to_string(repo.join(format!("prompts/examples/{f}.rs")));
    let (high, pick, place) = (read("high_level")?, read("pick")?, read("place")?);
    let stamp = SystemTime::now().duration_since(UNIX_EPOCH)?.as_nanos();
    // Round 0 warms the dependency cache if it is cold; it is reported apart.
    let mut times = Vec::new();
    for i in 0..=rounds {
        let sources = Sources {
            high_level: format!("{high}\n// bench {stamp} {i}\n"),
            pick: pick.clone(),
            place: place.clone(),
        };
        let built = builder.build(&sources)?;
        assert!(!built.cached, "a fresh source must not come from the cache");
        println!("round {i}: {:.2} s", built.seconds);
        times.push(built.seconds);
    }
    let first = times.remove(0);
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let max = sorted.last().copied().unwrap_or(0.0);
    println!(
        "{{\"rounds\":{rounds},\"cold\":{cold},\"median_s\":{median:.3},\"max_s\":{max:.3},\"first_s\":{first:.3}}}"
    );
    Ok(())
}
