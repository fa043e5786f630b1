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

/// `fields`, `sweep` and `figures` on a log without a split-bottom cell, and bad options:
/// exit code 2 with a message naming the file or the option and its allowed range.
#[test]
fn field_analysis_errors_name_the_file_and_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("box.mcap");
    let mut w = shearcell_proto::LogWriter::create(&log).unwrap();
    w.write_scene(&shearcell_proto::v1::Scene { name: "box".into(), ..Default::default() }).unwrap();
    w.finish().unwrap();
    let out = dir.path().join("out");
    let (l, o) = (log.to_str().unwrap(), out.to_str().unwrap());
    for cmd in ["fields", "sweep", "figures"] {
        let (code, t) = analyze(&[cmd, l, "--out", o]);
        assert_eq!(code, Some(2), "{cmd}: {t}");
        assert!(t.contains("box.mcap") && t.contains("[split_bottom]") && !t.contains("panicked"), "{cmd}: {t}");
    }
    for (args, expect) in [
        (vec!["--dr=0"], "--dr 0: must be a positive length"),
        (vec!["--blocks", "0"], "--blocks 0"),
        (vec!["--theta-c", "95"], "--theta-c 95: must be in (0, 90)"),
        (vec!["--band-min-packing", "1.5"], "--band-min-packing 1.5: must be in [0, 1)"),
        (vec!["--from-time", "2", "--to-time", "1"], "--from-time 2 must not be after --to-time 1"),
        (vec!["--transient-series", "kinetic,torque"], "invalid value 'torque' for '--transient-series <SERIES>'"),
    ] {
        let mut a = vec!["fields", l, "--out", o];
        a.extend(args);
        let (code, t) = analyze(&a);
        assert_eq!(code, Some(2), "{t}");
        assert!(t.contains(expect), "expected `{expect}` in: {t}");
    }
    let (code, t) = analyze(&["sweep", "--out", o]);
    assert_eq!(code, Some(2));
    assert!(t.contains("<LOGS>"), "{t}");
}
