//! The `analyze` command line on bad logs: clear errors with exit code 2, never a panic.

use std::process::Command;

fn analyze(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_analyze")).args(args).output().unwrap();
    (o.status.code(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
}

#[test]
fn help_and_version() {
    let (code, t) = analyze(&["--help"]);
    assert_eq!(code, Some(0));
    assert!(t.contains("info") && t.contains("export"), "{t}");
    let (_, v) = analyze(&["--version"]);
    assert!(v.contains("(git "), "{v}");
}

#[test]
fn empty_and_non_mcap_logs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let (code, t) = analyze(&["info", empty.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(t.contains("empty.mcap") && t.contains("empty file") && !t.contains("panicked"), "{t}");
    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, b"just some text, not a log").unwrap();
    let (code, t) = analyze(&["export", text.to_str().unwrap(), "--out", dir.path().join("x.csv").to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(t.contains("notes.mcap") && t.contains("bad magic"), "{t}");
    let (code, t) = analyze(&["info", dir.path().join("missing.mcap").to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(t.contains("missing.mcap") && t.contains("cannot open"), "{t}");
}
