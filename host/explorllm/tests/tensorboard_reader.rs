//! Our event files, read by TensorBoard's own reader (skipped, with a
//! message, when `tensorboard` is not importable in python3).

use explorllm::tfevents::EventWriter;

/// True when python3 can import tensorboard (scripts/test.sh installs it);
/// otherwise says that the check is skipped.
fn tensorboard_available() -> bool {
    let probe = std::process::Command::new("python3")
        .args(["-c", "import tensorboard"])
        .output();
    let ok = probe.map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        eprintln!(
            "skipped: python3 cannot import tensorboard (pip install tensorboard to run this check)"
        );
    }
    ok
}

/// Loads the event files under `dir` into TensorBoard's `EventAccumulator`
/// as `a`, runs the Python `body` after it and returns what it printed.
fn read_with_tensorboard(dir: &std::path::Path, body: &str) -> anyhow::Result<String> {
    let script = format!(
        "from tensorboard.backend.event_processing.event_accumulator import EventAccumulator\n\
         a = EventAccumulator({:?}); a.Reload()\n{body}",
        dir.display().to_string()
    );
    let out = std::process::Command::new("python3")
        .args(["-c", &script])
        .output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn tensorboard_reads_our_scalars() -> anyhow::Result<()> {
    if !tensorboard_available() {
        return Ok(());
    }
    let t = tempfile::tempdir()?;
    let mut w = EventWriter::create(t.path())?;
    for step in [10u64, 20, 30] {
        w.scalars(
            step,
            &[
                ("train/recent_return", step as f32 / 10.0),
                ("eval/success_rate", 0.5),
            ],
        )?;
    }
    w.flush()?;
    let text = read_with_tensorboard(
        t.path(),
        "s = a.Scalars('train/recent_return')\n\
         print(sorted(a.Tags()['scalars']), [(e.step, e.value) for e in s])\n",
    )?;
    assert!(
        text.contains("['eval/success_rate', 'train/recent_return']"),
        "{text}"
    );
    assert!(text.contains("[(10, 1.0), (20, 2.0), (30, 3.0)]"), "{text}");
    Ok(())
}

#[test]
fn tensorboard_drops_what_a_resumed_session_logs_again() -> anyhow::Result<()> {
    if !tensorboard_available() {
        return Ok(());
    }
    let t = tempfile::tempdir()?;
    // The first session logs 10..40, then is killed; its checkpoint was at 20.
    let mut w = EventWriter::create(t.path())?;
    w.session_start(0)?;
    for step in [10u64, 20, 30, 40] {
        w.scalars(step, &[("train/recent_return", step as f32 / 10.0)])?;
    }
    w.flush()?;
    drop(w);
    // The resumed session starts after step 20; its first row is at 40 (the
    // old session's 30 must go too, which TensorBoard's out-of-order check
    // alone would keep).
    let mut w = EventWriter::create(t.path())?;
    w.session_start(21)?;
    for step in [40u64, 50] {
        w.scalars(step, &[("train/recent_return", -(step as f32))])?;
    }
    w.flush()?;
    let text = read_with_tensorboard(
        t.path(),
        "print([(e.step, e.value) for e in a.Scalars('train/recent_return')])\n",
    )?;
    assert!(
        text.contains("[(10, 1.0), (20, 2.0), (40, -40.0), (50, -50.0)]"),
        "{text}"
    );
    Ok(())
}
