//! `explorllm bench sac` prints one JSON line last, for the paper network
//! and with `--keypoints` for the network with the crop keypoints, and says
//! which it timed.

use std::process::Command;

fn bench(extra: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_explorllm"))
        .args([
            "bench",
            "sac",
            "--batch",
            "8",
            "--updates",
            "2",
            "--warmup",
            "1",
            "--fill",
            "32",
            "--threads",
            "1",
            "--json",
        ])
        .args(extra)
        .output()
        .expect("run explorllm");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let last = text.lines().last().expect("a JSON line");
    serde_json::from_str(last).expect("the last line is JSON")
}

#[test]
fn bench_sac_times_the_network_it_names() {
    for (extra, keypoints) in [(&[][..], false), (&["--keypoints"][..], true)] {
        let v = bench(extra);
        assert_eq!(v["crop_keypoints"], keypoints, "{v}");
        assert_eq!(v["updates"], 2, "{v}");
        assert!(v["updates_per_s"].as_f64().unwrap() > 0.0, "{v}");
    }
}
