//! Writer and tolerant reader: round trip, cut files, corrupt files.

use std::path::Path;

use prost::Message;
use shearcell_proto::{LogReader, LogWriter, ReadError, Topic, v1};

const SNAPSHOTS: usize = 40;

/// Writes a log with a scene and `SNAPSHOTS` particle snapshots of 500 particles, one chunk each.
fn write_log(path: &Path) {
    let mut w = LogWriter::create(path).unwrap();
    w.write_scene(&v1::Scene {
        name: "test".into(),
        scene_toml: "version = 1".into(),
        format_version: 1,
        ..Default::default()
    })
    .unwrap();
    for s in 0..SNAPSHOTS {
        let n = 500u32;
        let states = v1::ParticleStates {
            time_s: s as f64 * 0.01,
            step: s as u64 * 100,
            id: (0..n).collect(),
            position_m: (0..3 * n).map(|k| (k as f64 * 0.37 + s as f64).sin()).collect(),
            velocity_m_per_s: (0..3 * n).map(|k| (k as f64 * 0.11).cos()).collect(),
            angular_velocity_rad_per_s: vec![0.5; 3 * n as usize],
        };
        w.write_particles(&states).unwrap();
        w.write_event(&v1::Event {
            time_s: states.time_s,
            step: states.step,
            kind: Some(v1::event::Kind::CheckpointWritten(v1::CheckpointWritten { step: states.step })),
        })
        .unwrap();
        w.flush().unwrap();
    }
    w.finish().unwrap();
}

fn read_all(path: &Path) -> Result<(Vec<shearcell_proto::LogMessage>, shearcell_proto::ReadSummary), ReadError> {
    let mut r = LogReader::open(path)?;
    let mut out = Vec::new();
    while let Some(m) = r.next_message()? {
        out.push(m);
    }
    Ok((out, r.summary().clone()))
}

#[test]
fn roundtrip_returns_every_message_decoded() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.mcap");
    write_log(&path);
    let (msgs, summary) = read_all(&path).unwrap();
    assert!(summary.complete);
    assert_eq!(summary.truncated_at, None);
    assert_eq!(msgs.len(), 1 + 2 * SNAPSHOTS);
    assert_eq!(msgs[0].topic, Topic::Scene);
    let scene = v1::Scene::decode(msgs[0].data.as_slice()).unwrap();
    assert_eq!(scene.name, "test");
    let states: Vec<v1::ParticleStates> = msgs
        .iter()
        .filter(|m| m.topic == Topic::Particles)
        .map(|m| v1::ParticleStates::decode(m.data.as_slice()).unwrap())
        .collect();
    assert_eq!(states.len(), SNAPSHOTS);
    assert_eq!(states[7].step, 700);
    assert_eq!(states[7].position_m[5], (5.0f64 * 0.37 + 7.0).sin());
    assert_eq!(msgs[1].log_time_ns, 0);
    assert_eq!(msgs[3].log_time_ns, 10_000_000);
}

#[test]
fn topic_filter_skips_other_channels() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.mcap");
    write_log(&path);
    let mut r = LogReader::open(&path).unwrap().with_topics(&[Topic::Events]);
    let mut n = 0;
    while let Some(m) = r.next_message().unwrap() {
        assert_eq!(m.topic, Topic::Events);
        n += 1;
    }
    assert_eq!(n, SNAPSHOTS);
}

#[test]
fn cut_file_yields_every_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.mcap");
    write_log(&path);
    let bytes = std::fs::read(&path).unwrap();
    let (full, _) = read_all(&path).unwrap();
    for fraction in [0.5, 0.9] {
        let cut_at = (bytes.len() as f64 * fraction) as usize;
        let cut = dir.path().join(format!("cut{fraction}.mcap"));
        std::fs::write(&cut, &bytes[..cut_at]).unwrap();
        let (msgs, summary) = read_all(&cut).unwrap_or_else(|e| panic!("cut at {fraction}: {e}"));
        let expected: Vec<_> = full.iter().filter(|m| m.record_offset + m.record_len <= cut_at as u64).collect();
        assert!(!summary.complete);
        assert!(summary.truncated_at.is_some());
        assert!(expected.len() > 5 && expected.len() < full.len(), "{} of {}", expected.len(), full.len());
        assert_eq!(msgs.len(), expected.len(), "cut at {fraction}");
        for (a, b) in msgs.iter().zip(&expected) {
            assert_eq!(a.data, b.data);
        }
    }
}

#[test]
fn flipped_bytes_give_error_naming_file_and_offset() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.mcap");
    write_log(&path);
    let (full, _) = read_all(&path).unwrap();
    let mut chunks: Vec<u64> = full.iter().map(|m| m.record_offset).collect();
    chunks.dedup();
    let target = chunks[3];
    let mut bytes = std::fs::read(&path).unwrap();
    for k in 0..8 {
        bytes[target as usize + 9 + 60 + k] ^= 0x5a;
    }
    let bad = dir.path().join("flipped.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let err = read_all(&bad).unwrap_err();
    let text = err.to_string();
    match err {
        ReadError::Corrupt { offset, .. } => assert_eq!(offset, target),
        other => panic!("expected Corrupt, got {other:?}"),
    }
    assert!(text.contains("flipped.mcap") && text.contains(&format!("at byte {target}")), "{text}");
}

#[test]
fn not_an_mcap_file_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    assert!(LogReader::open(&empty).unwrap_err().to_string().contains("empty file"));
    let text = dir.path().join("text.mcap");
    std::fs::write(&text, b"hello, this is not a log").unwrap();
    assert!(LogReader::open(&text).unwrap_err().to_string().contains("bad magic"));
}

#[test]
fn embedded_descriptor_names_every_schema() {
    let fds = prost_types_free_parse(shearcell_proto::DESCRIPTOR_SET);
    for t in Topic::ALL {
        let short = t.schema_name().rsplit('.').next().unwrap();
        assert!(fds.contains(short), "descriptor set lacks {short}");
    }
}

/// The descriptor set is binary protobuf; message names appear in it as plain strings.
fn prost_types_free_parse(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Regression: a chunk still open when the writer died starts with the placeholder length
/// u64::MAX; the reader must take it as the cut-off point, not as corruption.
#[test]
fn unfinished_chunk_with_placeholder_length_reads_as_truncated() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.mcap");
    write_log(&path);
    let (full, _) = read_all(&path).unwrap();
    let end_of_data = full.iter().map(|m| m.record_offset + m.record_len).max().unwrap() as usize;
    let mut bytes = std::fs::read(&path).unwrap()[..end_of_data].to_vec();
    bytes.push(0x06); // chunk opcode
    bytes.extend_from_slice(&u64::MAX.to_le_bytes());
    bytes.extend_from_slice(&[0u8; 300]); // part of the unfinished chunk
    let cut = dir.path().join("open-chunk.mcap");
    std::fs::write(&cut, &bytes).unwrap();
    let (msgs, summary) = read_all(&cut).unwrap();
    assert_eq!(msgs.len(), full.len());
    assert_eq!(summary.truncated_at, Some(end_of_data as u64));
}
