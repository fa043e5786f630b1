//! Property-based fuzzing of the scene parser (and the scene build) and the particle CSV
//! reader: mutated copies of valid inputs must give a scene or a clear error naming the file,
//! never a panic. Deterministic (fixed seed); SHEARCELL_FUZZ_ITERS sets the count (default
//! 2000 each in CI).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use shearcell_sim::config::parse_scene;
use shearcell_sim::rng::Rng;
use shearcell_sim::scene::{self, particle_file::parse_particle_csv};

fn iters() -> usize {
    std::env::var("SHEARCELL_FUZZ_ITERS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000)
}

/// Pieces that make mutations land on meaningful tokens.
const TOKENS: [&str; 16] = [
    "-1",
    "0",
    "1e308",
    "nan",
    "inf",
    "\"x\"",
    "[",
    "]",
    "=",
    "\n",
    "[[walls]]",
    "true",
    "1e-30",
    "-0.0",
    "#",
    "[split_bottom]",
];

fn mutate(rng: &mut Rng, text: &str) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..1 + (rng.next_u64() % 3) as usize {
        if s.is_empty() {
            break;
        }
        let k = (rng.next_u64() as usize) % s.len();
        match rng.next_u64() % 4 {
            0 => {
                s.remove(k);
            }
            1 => {
                let t = TOKENS[(rng.next_u64() as usize) % TOKENS.len()];
                for (o, c) in t.chars().enumerate() {
                    s.insert(k + o, c);
                }
            }
            2 => {
                // Replace a number-looking run by a token.
                let end = (k..s.len())
                    .find(|&e| !(s[e].is_ascii_digit() || s[e] == '.' || s[e] == 'e' || s[e] == '-'))
                    .unwrap_or(s.len());
                let t = TOKENS[(rng.next_u64() as usize) % TOKENS.len()];
                s.splice(k..end, t.chars());
            }
            _ => {
                let n = 1 + (rng.next_u64() % 20) as usize;
                s.drain(k..(k + n).min(s.len()));
            }
        }
    }
    s.into_iter().collect()
}

#[test]
fn mutated_scenes_never_panic() {
    let mut rng = Rng::seed_from(11);
    let bases = [scene::embedded("box-demo").unwrap(), scene::embedded("demo").unwrap()];
    let (mut ok, mut err) = (0, 0);
    let started = std::time::Instant::now();
    for i in 0..iters() {
        let text = mutate(&mut rng, bases[i % 2]);
        let outcome = catch_unwind(AssertUnwindSafe(|| match parse_scene(&text, "fuzz.toml", Path::new(".")) {
            Err(e) => Err(e.to_string()),
            // Building checks ranges that need the particles; keep the expensive ones small.
            Ok(spec) if spec.split_bottom.as_ref().is_some_and(|sb| sb.particles > 5000) => Ok(()),
            Ok(spec) if matches!(&spec.particles, shearcell_sim::config::ParticleSource::Generate(g) if g.count > 5000) => {
                Ok(())
            }
            Ok(spec) => scene::build(&spec).map(|_| ()).map_err(|e| e.to_string()),
        }));
        match outcome {
            Ok(Ok(())) => ok += 1,
            Ok(Err(e)) => {
                assert!(e.contains("fuzz.toml") || e.contains(".csv"), "error must name the file: {e}");
                err += 1;
            }
            Err(_) => panic!("scene parser or build panicked on mutation {i}:\n{text}"),
        }
    }
    eprintln!(
        "fuzz scenes: {} in {:.1} s: {ok} built, {err} clear errors, 0 panics",
        iters(),
        started.elapsed().as_secs_f64()
    );
}

#[test]
fn mutated_particle_csvs_never_panic() {
    let mut rng = Rng::seed_from(12);
    let base = "id,x,y,z,radius,vx,vy,vz,wx,wy,wz,fixed\n1,0.01,0.02,0.03,0.001,0,0,0,0,0,0,0\n2,0.02,0.02,0.03,0.0011,0.1,0,0,0,0,1,1\n3,0.03,0.02,0.03,0.0009,0,0,0,0,0,0,false\n";
    let (mut ok, mut err) = (0, 0);
    for i in 0..iters() {
        let text = mutate(&mut rng, base);
        match catch_unwind(AssertUnwindSafe(|| {
            parse_particle_csv(&text, "fuzz.csv").map(|r| r.len()).map_err(|e| e.to_string())
        })) {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                assert!(e.contains("fuzz.csv"), "error must name the file: {e}");
                err += 1;
            }
            Err(_) => panic!("CSV reader panicked on mutation {i}:\n{text}"),
        }
    }
    eprintln!("fuzz csv: {} cases: {ok} read, {err} clear errors, 0 panics", iters());
}
