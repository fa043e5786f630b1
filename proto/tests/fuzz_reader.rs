//! Property-based fuzzing of the log reader: thousands of mutated copies of a valid log
//! (flipped bytes, cut, duplicated or inserted runs, patched length fields) must each read to
//! an orderly end or a clear error, never a panic. Deterministic (fixed seed); the iteration
//! count is set by SHEARCELL_FUZZ_ITERS (default 3000 in CI).

use std::panic::{AssertUnwindSafe, catch_unwind};

use shearcell_proto::{LogReader, LogWriter, v1};

/// SplitMix64: a tiny deterministic generator for the mutations.
struct Mix(u64);
impl Mix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn valid_log(path: &std::path::Path) {
    let mut w = LogWriter::create(path).unwrap();
    w.write_scene(&v1::Scene { name: "fuzz".into(), scene_toml: "version = 1".into(), ..Default::default() }).unwrap();
    for s in 0..6u64 {
        w.write_particles(&v1::ParticleStates {
            time_s: s as f64,
            step: s,
            id: (0..50).collect(),
            position_m: (0..150).map(|k| k as f64 * 1e-3).collect(),
            velocity_m_per_s: vec![0.1; 150],
            angular_velocity_rad_per_s: vec![0.0; 150],
        })
        .unwrap();
        w.write_event(&v1::Event {
            time_s: s as f64,
            step: s,
            kind: Some(v1::event::Kind::CheckpointWritten(v1::CheckpointWritten { step: s })),
        })
        .unwrap();
        w.flush().unwrap();
    }
    w.finish().unwrap();
}

fn mutate(rng: &mut Mix, bytes: &[u8]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for _ in 0..1 + rng.below(4) {
        match rng.below(6) {
            0 => {
                let k = rng.below(b.len());
                b[k] ^= 1 << rng.below(8);
            }
            1 => b.truncate(rng.below(b.len())),
            2 => {
                let (a, n) = (rng.below(b.len()), 1 + rng.below(64));
                let run: Vec<u8> = b[a..(a + n).min(b.len())].to_vec();
                let at = rng.below(b.len());
                b.splice(at..at, run);
            }
            3 if b.len() >= 8 => {
                // Patch a plausible record-length field with an extreme value.
                let k = rng.below(b.len() - 7);
                let v = [0u64, 1, u64::MAX, u64::MAX / 2, 1 << 40, rng.next()][rng.below(6)];
                b[k..k + 8].copy_from_slice(&v.to_le_bytes());
            }
            4 => {
                let k = rng.below(b.len());
                b[k] = rng.next() as u8;
            }
            _ => {
                let k = rng.below(b.len());
                b.drain(k..(k + 1 + rng.below(32)).min(b.len()));
            }
        }
        if b.is_empty() {
            break;
        }
    }
    b
}

#[test]
fn mutated_logs_never_panic_the_reader() {
    let iters: usize = std::env::var("SHEARCELL_FUZZ_ITERS").ok().and_then(|s| s.parse().ok()).unwrap_or(3000);
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.mcap");
    valid_log(&good);
    let bytes = std::fs::read(&good).unwrap();
    let mut rng = Mix(2026);
    let case = dir.path().join("case.mcap");
    let (mut ok, mut err) = (0, 0);
    let started = std::time::Instant::now();
    for i in 0..iters {
        let m = mutate(&mut rng, &bytes);
        std::fs::write(&case, &m).unwrap();
        let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<usize, String> {
            let mut r = LogReader::open(&case).map_err(|e| e.to_string())?;
            let mut n = 0;
            while let Some(msg) = r.next_message().map_err(|e| e.to_string())? {
                // Decoding may fail on mutated payloads; it must not panic either.
                let _ = r.decode::<v1::ParticleStates>(&msg);
                n += 1;
            }
            Ok(n)
        }));
        match outcome {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                assert!(e.contains("case.mcap"), "error must name the file: {e}");
                err += 1;
            }
            Err(_) => {
                let keep = dir.path().join(format!("panic-{i}.mcap"));
                std::fs::write(&keep, &m).unwrap();
                panic!("reader panicked on mutation {i} (kept as {})", keep.display());
            }
        }
    }
    eprintln!(
        "fuzz_reader: {iters} mutated logs in {:.1} s: {ok} read to an end, {err} clear errors, 0 panics",
        started.elapsed().as_secs_f64()
    );
}
