//! Helpers for the end-to-end tests.

use std::path::{Path, PathBuf};

use shearcell_sim::config::parse_scene;
use shearcell_sim::output::{McapSink, Sink};
use shearcell_sim::run::{RunOptions, Schedule, run};
use shearcell_sim::scene;
use shearcell_sim::snapshot;

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// The Python interpreter with `mcap` and `mcap-protobuf-support`: `$SHEARCELL_PYTHON`, else
/// the workspace's `.venv` (made by `.ci/test`). Panics with the fix when neither exists.
pub fn python() -> PathBuf {
    if let Ok(p) = std::env::var("SHEARCELL_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = workspace().join(".venv/bin/python");
    assert!(
        venv.exists(),
        "no Python with the MCAP reader: run `bash .ci/test` (it creates .venv with mcap==1.6.0 and mcap-protobuf-support==0.6.0) or set SHEARCELL_PYTHON"
    );
    venv
}

/// Runs the embedded scene `preset` for `end_s` seconds into `out`.
pub fn run_preset(preset: &str, end_s: f64, out: &Path) {
    let text = scene::embedded(preset).expect("preset");
    let mut spec = parse_scene(text, &format!("preset:{preset}"), Path::new(".")).expect("scene");
    spec.end_time = end_s;
    let built = scene::build(&spec).expect("build");
    let mut sim = built.sim;
    let mut sink = McapSink::create(out).expect("create log");
    sink.begin(&snapshot::scene_message(&spec, &sim, &built.derived, built.skin)).expect("scene");
    let schedule = Schedule::from_spec(&spec.output, sim.dt);
    let opts = RunOptions {
        end_step: (end_s / sim.dt).round() as u64,
        max_overlap_ratio: 0.5,
        phase: preset.into(),
        ..Default::default()
    };
    run(&mut sim, &mut sink, schedule, &opts).expect("run");
}
