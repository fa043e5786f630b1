//! The `sim` command line: help, version, check, bad inputs, a short run.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sim")).args(args).output().expect("run sim")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn bad(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/bad").join(name)
}

#[test]
fn help_explains_options_and_subcommands() {
    let o = sim(&["--help"]);
    assert!(o.status.success());
    let t = text(&o);
    for needle in ["--out", "--scene", "--preset", "--end", "--threads", "check", "presets"] {
        assert!(t.contains(needle), "help lacks {needle}:\n{t}");
    }
}

#[test]
fn version_names_the_git_revision() {
    let t = text(&sim(&["--version"]));
    assert!(t.starts_with("sim ") && t.contains("(git "), "{t}");
}

#[test]
fn check_prints_derived_numbers_of_default_scene() {
    let o = sim(&["check", "--preset", "box-demo"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for needle in ["particles", "mass range", "contact duration", "restitution", "t_c/dt", "dt [s]"] {
        assert!(t.contains(needle), "check lacks {needle}:\n{t}");
    }
    assert!(t.contains("50.00"), "default t_c/dt is 50:\n{t}");
}

#[test]
fn bad_inputs_are_refused_with_their_stated_message() {
    // (scene, the file the message must name, further fragments)
    let cases: [(&str, &str, &[&str]); 11] = [
        ("empty_csv.toml", "empty.csv", &["empty file", "x,y,z,radius"]),
        ("overlapping.toml", "overlapping.toml", &["particles 0 and 1 overlap", "at most 0.5"]),
        ("behind_wall.toml", "behind_wall.toml", &["particle 1", "behind wall 0"]),
        ("out_of_box.toml", "out_of_box.toml", &["outside the periodic box along x"]),
        ("unknown_field.toml", "unknown_field.toml", &["unknown field", "dtt"]),
        ("negative_kn.toml", "negative_kn.toml", &["contact.kn", "must be finite and > 0"]),
        ("wrong_type.toml", "wrong_type.toml", &["density", "invalid type"]),
        ("unstable_dt.toml", "unstable_dt.toml", &["time.dt", "stability limit"]),
        ("nan_csv.toml", "nan.csv", &["nan.csv, line 3", "not finite"]),
        ("zero_radius_csv.toml", "zero_radius.csv", &["zero_radius.csv, line 2", "must be > 0"]),
        ("empty.toml", "empty.toml", &["empty scene file"]),
    ];
    for (file, named, needles) in cases {
        let path = bad(file);
        let o = sim(&["check", path.to_str().unwrap()]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: {t}");
        assert!(!t.contains("panicked"), "{file}: {t}");
        assert!(t.contains(named), "{file}: message must name {named}: {t}");
        for n in needles {
            assert!(t.contains(n), "{file}: expected `{n}` in: {t}");
        }
    }
}

#[test]
fn run_refuses_to_overwrite_and_needs_out() {
    let dir = tempfile::tempdir().unwrap();
    let t = text(&sim(&["--end", "0"]));
    assert!(t.contains("missing --out"), "{t}");
    let out = dir.path().join("exists.mcap");
    std::fs::write(&out, b"keep me").unwrap();
    let o = sim(&["--out", out.to_str().unwrap(), "--end", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--force"));
    assert_eq!(std::fs::read(&out).unwrap(), b"keep me");
}

#[test]
fn unwritable_output_is_a_clear_error() {
    let o = sim(&["--out", "/nonexistent-dir/run.mcap", "--end", "0", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(t.contains("cannot create log file /nonexistent-dir/run.mcap"), "{t}");
}

#[test]
fn short_default_run_writes_a_log() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    let o = sim(&["--preset", "box-demo", "--out", out.to_str().unwrap(), "--end", "0.02", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let mut r = shearcell_proto::LogReader::open(&out).unwrap();
    let mut topics = std::collections::BTreeSet::new();
    while let Some(m) = r.next_message().unwrap() {
        topics.insert(m.topic.name());
    }
    assert!(r.summary().complete);
    assert_eq!(topics.len(), 5, "{topics:?}");
}

fn scene_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/scenes").join(name)
}

#[test]
fn prepare_then_branch_with_changed_friction() {
    let dir = tempfile::tempdir().unwrap();
    let prepared = dir.path().join("prepared.mcap");
    let scene = scene_file("tiny-split-bottom.toml");
    let o =
        sim(&["--scene", scene.to_str().unwrap(), "--prepare-only", "--out", prepared.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let branch = dir.path().join("mu0.1.mcap");
    let o = sim(&[
        "--from",
        prepared.to_str().unwrap(),
        "--set",
        "contact.mu=0.1",
        "--out",
        branch.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let mut r = shearcell_proto::LogReader::open(&branch).unwrap();
    let (mut scene_msg, mut changed, mut friction) = (None, None, None);
    while let Some(m) = r.next_message().unwrap() {
        match m.topic {
            shearcell_proto::Topic::Scene => scene_msg = Some(r.decode::<shearcell_proto::v1::Scene>(&m).unwrap()),
            shearcell_proto::Topic::Events => match r.decode::<shearcell_proto::v1::Event>(&m).unwrap().kind {
                Some(shearcell_proto::v1::event::Kind::ParameterChanged(p)) => changed = Some(p),
                Some(shearcell_proto::v1::event::Kind::FrictionSwitchedOn(f)) => friction = Some(f.mu),
                _ => {}
            },
            _ => {}
        }
    }
    let scene_msg = scene_msg.unwrap();
    assert_eq!(scene_msg.parent_log, prepared.display().to_string());
    assert!(scene_msg.parent_checkpoint_time_s > 0.0);
    let changed = changed.expect("ParameterChanged event");
    assert_eq!(
        (changed.path.as_str(), changed.old_value.as_str(), changed.new_value.as_str()),
        ("contact.mu", "0.5", "0.1")
    );
    assert_eq!(friction, Some(0.1));
}

#[test]
fn set_without_from_is_refused() {
    let t = text(&sim(&["--preset", "box-demo", "--set", "contact.mu=0.1", "--out", "/tmp/never.mcap"]));
    assert!(t.contains("needs --from"), "{t}");
}

#[test]
fn bench_reports_rates_memory_and_time_split() {
    let o = sim(&["bench", "--preset", "box-demo", "--steps", "30", "--warmup", "5", "--threads", "1"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for needle in [
        "particle-steps per second",
        "contact evaluations per s",
        "ns per contact",
        "memory per particle",
        "list rebuilds",
        "time split",
        "forces",
    ] {
        assert!(t.contains(needle), "bench lacks `{needle}`:\n{t}");
    }
}

/// `sim bench --lockstep N`: one stretch of N steps per line read, its time printed after it,
/// the same final state as a bench without it; closed input and N = 0 are refused.
#[test]
fn bench_lockstep_steps_a_stretch_per_line_with_the_same_bits() {
    use std::io::Write;
    let args = ["bench", "--preset", "box-demo", "--steps", "30", "--warmup", "5", "--threads", "1"];
    let digest = |t: &str| t.lines().find(|l| l.starts_with("state digest")).map(str::to_string);
    let plain = text(&sim(&args));
    // `sim bench --lockstep 10` given `lines` on its standard input.
    let lockstep = |lines: &[u8]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_sim"))
            .args(args)
            .args(["--lockstep", "10"])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("run sim");
        child.stdin.take().unwrap().write_all(lines).unwrap();
        child.wait_with_output().unwrap()
    };
    let o = lockstep(b"go\ngo\ngo\n");
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    let stretches: Vec<&str> = t.lines().filter(|l| l.starts_with("stretch ")).collect();
    assert_eq!(stretches.len(), 3, "{t}");
    for (k, line) in stretches.iter().enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(f[1], k.to_string(), "{t}");
        assert!(f[2].parse::<f64>().is_ok_and(|s| s > 0.0), "{t}");
    }
    assert!(digest(&t).is_some() && digest(&t) == digest(&plain), "{t}\n{plain}");
    let o = lockstep(b"go\n");
    assert!(!o.status.success() && text(&o).contains("standard input closed after 10 timed steps"), "{}", text(&o));
    let t = text(&sim(&[&args[..], &["--lockstep", "0"]].concat()));
    assert!(t.contains("at least 1"), "{t}");
}

/// Bad logs given to `sim resume`: a corrupted one is refused naming the file and byte offset;
/// a truncated one resumes from its last complete checkpoint.
#[test]
fn resume_of_corrupted_log_is_refused_and_truncated_log_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.mcap");
    let scene = scene_file("small-box.toml");
    let o = sim(&["--scene", scene.to_str().unwrap(), "--out", good.to_str().unwrap(), "--quiet", "--end", "0.02"]);
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(&good).unwrap();
    let mut bad = bytes.clone();
    let mid = bad.len() / 2;
    for b in &mut bad[mid..mid + 16] {
        *b ^= 0xa5;
    }
    let corrupted = dir.path().join("corrupted.mcap");
    std::fs::write(&corrupted, &bad).unwrap();
    let o =
        sim(&["resume", corrupted.to_str().unwrap(), "--out", dir.path().join("x.mcap").to_str().unwrap(), "--quiet"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("corrupted.mcap") && (t.contains("at byte") || t.contains("cannot decode")), "{t}");
    let truncated = dir.path().join("truncated.mcap");
    std::fs::write(&truncated, &bytes[..bytes.len() * 3 / 4]).unwrap();
    let o =
        sim(&["resume", truncated.to_str().unwrap(), "--out", dir.path().join("y.mcap").to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
}
