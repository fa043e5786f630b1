//! Logs written by `sim` are read back by the official MCAP Python reader, decoding every
//! message through the schemas embedded in the file.

use std::process::Command;

use shearcell_tests::{python, run_preset, workspace};

fn check(path: &std::path::Path, cut: bool) -> serde_like::Summary {
    let mut cmd = Command::new(python());
    cmd.arg(workspace().join("tests/python/check_log.py")).arg(path);
    if cut {
        cmd.arg("--cut");
    }
    let o = cmd.output().expect("run python");
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "python reader failed: {stdout}{}", String::from_utf8_lossy(&o.stderr));
    serde_like::Summary::parse(&stdout)
}

/// Minimal reading of the script's JSON counts (`"/topic": N` pairs inside "counts").
mod serde_like {
    #[derive(Debug)]
    pub struct Summary {
        pub raw: String,
    }
    impl Summary {
        pub fn parse(s: &str) -> Self {
            Self { raw: s.to_owned() }
        }
        pub fn count(&self, topic: &str) -> u64 {
            let counts = &self.raw[self.raw.find("\"counts\"").expect("counts")..];
            let counts = &counts[..counts.find('}').expect("end of counts")];
            let key = format!("\"{topic}\": ");
            counts.find(&key).map_or(0, |k| {
                let rest = &counts[k + key.len()..];
                rest[..rest.find(|c: char| !c.is_ascii_digit()).unwrap_or(rest.len())].parse().expect("count")
            })
        }
    }
}

fn rust_counts(path: &std::path::Path) -> std::collections::BTreeMap<&'static str, u64> {
    let mut r = shearcell_proto::LogReader::open(path).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    while let Some(m) = r.next_message().unwrap() {
        *counts.entry(m.topic.name()).or_insert(0) += 1;
    }
    counts
}

#[test]
fn python_reader_decodes_every_message_of_a_sim_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    run_preset("box-demo", 0.05, &log);
    let ours = rust_counts(&log);
    let theirs = check(&log, false);
    assert_eq!(ours.len(), 5);
    for (topic, n) in &ours {
        assert_eq!(theirs.count(topic), *n, "{topic}: {}", theirs.raw);
    }
    for schema in [
        "shearcell.v1.Scene",
        "shearcell.v1.ParticleStates",
        "shearcell.v1.Contacts",
        "shearcell.v1.Checkpoint",
        "shearcell.v1.Event",
    ] {
        assert!(theirs.raw.contains(schema), "{schema} missing: {}", theirs.raw);
    }
}

#[test]
fn python_reader_reads_a_cut_log_up_to_its_last_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    run_preset("box-demo", 0.05, &log);
    let bytes = std::fs::read(&log).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let ours = rust_counts(&cut);
    let theirs = check(&cut, true);
    assert!(ours["/particles"] >= 1);
    for (topic, n) in &ours {
        assert_eq!(theirs.count(topic), *n, "{topic}: {}", theirs.raw);
    }
}
