//! Logs written by the `sim` binary, as a user runs it, are decoded by the official MCAP
//! Python reader (`tests/python/check_log.py`) through the schemas embedded in the file.
//! (Here and not in `tests/` because only this package's tests get a freshly built `sim`.)

use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// `$SHEARCELL_PYTHON`, else the workspace's `.venv` made by `.ci/test`.
fn python() -> PathBuf {
    let p =
        std::env::var("SHEARCELL_PYTHON").map(PathBuf::from).unwrap_or_else(|_| workspace().join(".venv/bin/python"));
    assert!(
        p.exists(),
        "no Python with the MCAP reader at {}: run `bash .ci/test` or set SHEARCELL_PYTHON",
        p.display()
    );
    p
}

/// Runs `sim ARGS` into a fresh log and returns the Python reader's JSON and our counts.
fn sim_and_check(args: &[&str]) -> (String, std::collections::BTreeMap<&'static str, u64>) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(args)
        .args(["--out", log.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let py = Command::new(python()).arg(workspace().join("tests/python/check_log.py")).arg(&log).output().unwrap();
    let json = String::from_utf8_lossy(&py.stdout).into_owned();
    assert!(py.status.success(), "python reader failed: {json}{}", String::from_utf8_lossy(&py.stderr));
    let mut r = shearcell_proto::LogReader::open(&log).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    while let Some(m) = r.next_message().unwrap() {
        *counts.entry(m.topic.name()).or_insert(0) += 1;
    }
    (json, counts)
}

fn assert_same_counts(json: &str, ours: &std::collections::BTreeMap<&'static str, u64>) {
    for (topic, n) in ours {
        assert!(json.contains(&format!("\"{topic}\": {n}")), "{topic}: {n} messages expected in {json}");
    }
}

#[test]
fn box_scene_log_is_decoded_by_python_reader() {
    let (json, ours) = sim_and_check(&["--preset", "box-demo", "--end", "0.02"]);
    assert!(ours["/particles"] >= 2 && ours["/checkpoint"] >= 1);
    assert_same_counts(&json, &ours);
}

#[test]
fn split_bottom_log_is_decoded_by_python_reader() {
    let scene = workspace().join("tests/data/scenes/tiny-split-bottom.toml");
    let (json, ours) = sim_and_check(&["--scene", scene.to_str().unwrap()]);
    assert_same_counts(&json, &ours);
    assert!(json.contains("\"split_bottom\""), "the scene carries the cell: {json}");
    assert!(ours["/checkpoint"] >= 2, "prepared and final checkpoints");
}
