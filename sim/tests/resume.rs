//! Crash safety: runs killed with SIGKILL at several points are resumed from the last complete
//! checkpoint of their cut-off log, and end bit for bit where an uninterrupted run ends.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use shearcell_proto::{LogReader, Topic, v1};

fn scene() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/scenes/small-box.toml")
}

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sim"))
}

/// How many checkpoints a (possibly cut-off, possibly still growing) log holds.
fn checkpoint_count(log: &Path) -> usize {
    let Ok(r) = LogReader::open(log) else { return 0 };
    let mut r = r.with_topics(&[Topic::Checkpoint]);
    let mut n = 0;
    while let Ok(Some(_)) = r.next_message() {
        n += 1;
    }
    n
}

/// The last checkpoint in a (possibly cut-off) log, if any.
fn last_checkpoint(log: &Path) -> Option<v1::Checkpoint> {
    let mut r = LogReader::open(log).ok()?.with_topics(&[Topic::Checkpoint]);
    let mut last = None;
    while let Ok(Some(m)) = r.next_message() {
        last = Some(r.decode::<v1::Checkpoint>(&m).unwrap());
    }
    last
}

fn bits(c: &v1::Checkpoint) -> Vec<u64> {
    [&c.position_m, &c.velocity_m_per_s, &c.angular_velocity_rad_per_s, &c.force_n, &c.torque_n_m]
        .iter()
        .flat_map(|v| v.iter().map(|x| x.to_bits()))
        .chain([c.time_s.to_bits(), c.step])
        .collect()
}

#[test]
fn sigkill_at_several_points_then_resume_is_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight.mcap");
    let o = sim()
        .args(["--scene", scene().to_str().unwrap(), "--out", straight.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = last_checkpoint(&straight).unwrap();
    let mut resumed_from = Vec::new();
    // Each run is killed once its log holds a given number of checkpoints (of 16), found by
    // polling the log: on a loaded machine a fixed delay may kill every run before its first
    // checkpoint (a 1000-ms kill did, beside two simulations, at nice 10).
    for (k, checkpoints) in [1usize, 4, 8, 12].into_iter().enumerate() {
        let killed = dir.path().join(format!("killed{k}.mcap"));
        let mut child = sim()
            .args(["--scene", scene().to_str().unwrap(), "--out", killed.to_str().unwrap(), "--quiet"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(300);
        while checkpoint_count(&killed) < checkpoints
            && child.try_wait().unwrap().is_none()
            && Instant::now() < deadline
        {
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = child.kill(); // SIGKILL on Unix; the run may also have finished already
        let _ = child.wait();
        let Some(ck) = last_checkpoint(&killed) else { continue };
        let resumed = dir.path().join(format!("resumed{k}.mcap"));
        let o = sim()
            .args(["resume", killed.to_str().unwrap(), "--out", resumed.to_str().unwrap(), "--quiet"])
            .output()
            .unwrap();
        assert!(o.status.success(), "resume {k}: {}", String::from_utf8_lossy(&o.stderr));
        let end = last_checkpoint(&resumed).unwrap();
        assert_eq!(
            bits(&end),
            bits(&reference),
            "kill after {checkpoints} checkpoints (the last at step {}) did not resume bit for bit",
            ck.step
        );
        resumed_from.push(ck.step);
    }
    eprintln!("resumed from checkpoints at steps {resumed_from:?} of {}", reference.step);
    assert!(resumed_from.len() >= 2, "too few kills left a checkpoint: {resumed_from:?}");
    assert!(resumed_from.iter().any(|&s| s < reference.step), "no kill happened before the end: {resumed_from:?}");
}

#[test]
fn resume_of_a_log_without_checkpoint_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("x.mcap");
    std::fs::write(&empty, b"\x89MCAP0\r\n").unwrap();
    let o = sim()
        .args(["resume", empty.to_str().unwrap(), "--out", dir.path().join("y.mcap").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let t = String::from_utf8_lossy(&o.stderr);
    assert!(t.contains("x.mcap") && t.contains("no /scene message"), "{t}");
}

/// SIGTERM and SIGINT: the run finishes its step, writes a checkpoint and a stop event (reason:
/// signal), closes the log properly and exits with 130.
#[test]
fn sigterm_stops_cleanly_with_checkpoint_and_stop_event() {
    stops_cleanly_on("-TERM", 1);
}

#[test]
fn sigint_stops_cleanly_with_checkpoint_and_stop_event() {
    stops_cleanly_on("-INT", 1);
}

/// Sends `signal` `times` times to a running box scene and checks the clean stop: exit 130, a
/// closed log, a stop event of reason signal, and the last checkpoint at the stop event's step.
fn stops_cleanly_on(signal: &str, times: usize) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("term.mcap");
    let mut child = sim()
        .args(["--scene", scene().to_str().unwrap(), "--out", log.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    for k in 0..times {
        let status = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
        // A later signal may find the run already gone.
        assert!(status.success() || k > 0);
    }
    let code = child.wait().unwrap().code();
    let (stop, complete) = common::stop_event(&log);
    assert!(complete, "the log must be closed properly");
    let stop = stop.expect("stop event");
    if code == Some(0) {
        // The run had already finished: nothing to interrupt on this machine.
        assert_eq!(stop.reason, v1::StopReason::EndTime as i32);
        return;
    }
    assert_eq!(code, Some(130));
    assert_eq!(stop.reason, v1::StopReason::Signal as i32, "{}", stop.detail);
    let ck = last_checkpoint(&log).unwrap();
    assert!(ck.step > 0);
    let mut r = LogReader::open(&log).unwrap().with_topics(&[Topic::Events]);
    let mut last_event_step = 0;
    while let Some(m) = r.next_message().unwrap() {
        last_event_step = r.decode::<v1::Event>(&m).unwrap().step;
    }
    assert_eq!(ck.step, last_event_step, "the last checkpoint is the stop's (at the stop event's step)");
}

/// A log that hits a write error (here the file-size limit of `ulimit -f`, as a full disk
/// would): the run stops with a clear error naming the file, and the log is readable up to its
/// last complete chunk.
#[test]
fn write_error_stops_the_run_clearly_and_keeps_the_log_readable() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("limited.mcap");
    let cmd = format!(
        "ulimit -f 256; exec '{}' --scene '{}' --out '{}' --quiet",
        env!("CARGO_BIN_EXE_sim"),
        scene().display(),
        log.display()
    );
    let o = Command::new("bash").args(["-c", &cmd]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write log file") && err.contains("limited.mcap"), "{err}");
    let size = std::fs::metadata(&log).unwrap().len();
    assert!(size <= 256 * 1024, "the limit held: {size} bytes");
    let mut r = LogReader::open(&log).unwrap();
    let mut n = 0;
    while r.next_message().unwrap().is_some() {
        n += 1;
    }
    assert!(n > 3, "complete chunks before the limit are readable ({n} messages)");
    assert!(!r.summary().complete && r.summary().truncated_at.is_some());
}

/// Regression: `sim resume` rebuilt the scene from the stored TOML and lost the run's `--end`
/// and `--set` changes (a 4-s branch resumed as an 8-s one, with the preset's μ in its scene).
/// Changes are now events that every descendant applies again and records in turn.
#[test]
fn resume_keeps_the_end_override_and_set_changes() {
    let dir = tempfile::tempdir().unwrap();
    let short = dir.path().join("short.mcap");
    let o = sim()
        .args(["--scene", scene().to_str().unwrap(), "--end", "0.02", "--out", short.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let branch = dir.path().join("branch.mcap");
    let o = sim()
        .args(["--from", short.to_str().unwrap(), "--set", "contact.mu=0.1", "--out", branch.to_str().unwrap()])
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let resumed = dir.path().join("resumed.mcap");
    let o = sim()
        .args(["resume", branch.to_str().unwrap(), "--out", resumed.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for log in [&short, &branch, &resumed] {
        let mut r = LogReader::open(log).unwrap().with_topics(&[Topic::Scene]);
        let m = r.next_message().unwrap().unwrap();
        let s: v1::Scene = r.decode(&m).unwrap();
        assert_eq!(s.end_time_s, 0.02, "{}", log.display());
        let mu = if log == &short { 0.5 } else { 0.1 };
        assert_eq!(s.contact.unwrap().mu, mu, "{}", log.display());
        let t = last_checkpoint(log).unwrap().time_s;
        assert!((t - 0.02).abs() < 1e-5, "{}: last checkpoint at {t} s", log.display());
    }
}

/// Runs `sim ARGS --quiet`, asserts it succeeded, and returns the last checkpoint of its `--out`.
fn run(args: &[&str]) -> v1::Checkpoint {
    let o = sim().args(args).arg("--quiet").output().unwrap();
    assert!(o.status.success(), "sim {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    last_checkpoint(Path::new(args.iter().skip_while(|a| **a != "--out").nth(1).unwrap())).unwrap()
}

/// The walls' rotation rates in a checkpoint [rad/s], of the walls that rotate.
fn rotating_wall_omegas(c: &v1::Checkpoint) -> Vec<f64> {
    c.wall_omega_rad_per_s.iter().copied().filter(|w| *w != 0.0).collect()
}

/// Regression: `--set contact.mu` on a branch from a checkpoint taken while the run was going
/// (a box scene, or a split-bottom cell while shearing) and `--set split_bottom.rotation_hz`
/// on a shearing checkpoint were recorded in the new log but did not act: restoring the
/// checkpoint put the parent's friction and wall rotation back. A branch without changes stays
/// bit for bit the run it came from.
#[test]
fn set_on_a_running_checkpoint_changes_friction_and_rotation() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    // A box scene (mu = 0.5) run to 0.02 s, then continued to 0.04 s with mu = 0 and unchanged.
    run(&["--scene", scene().to_str().unwrap(), "--end", "0.02", "--out", &p("box.mcap")]);
    let same = run(&["--from", &p("box.mcap"), "--end", "0.04", "--out", &p("same.mcap")]);
    let whole = run(&["--scene", scene().to_str().unwrap(), "--end", "0.04", "--out", &p("whole.mcap")]);
    assert_eq!(bits(&same), bits(&whole), "a branch without changes is the run it came from");
    let frictionless =
        run(&["--from", &p("box.mcap"), "--end", "0.04", "--set", "contact.mu=0", "--out", &p("mu0.mcap")]);
    assert_eq!((same.mu, frictionless.mu), (0.5, 0.0), "the checkpoints' friction");
    assert_ne!(bits(&frictionless), bits(&same), "mu = 0 must change the trajectory");
    // A split-bottom cell (0.25 1/s) sheared 0.04 s, then continued at another rate.
    let tiny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/scenes/tiny-split-bottom.toml");
    let sheared = run(&["--scene", tiny.to_str().unwrap(), "--out", &p("tiny.mcap")]);
    assert_eq!(sheared.phase, "shear");
    let tau = std::f64::consts::TAU;
    assert!(rotating_wall_omegas(&sheared).iter().all(|w| *w == tau * 0.25), "{:?}", sheared.wall_omega_rad_per_s);
    let slower = run(&[
        "--from",
        &p("tiny.mcap"),
        "--set",
        "split_bottom.rotation_hz=0.1",
        "--set",
        "contact.mu=0.2",
        "--set",
        "split_bottom.shear_time=0.06",
        "--out",
        &p("slower.mcap"),
    ]);
    let omegas = rotating_wall_omegas(&slower);
    assert!(!omegas.is_empty() && omegas.iter().all(|w| *w == tau * 0.1), "{:?}", slower.wall_omega_rad_per_s);
    assert_eq!(slower.mu, 0.2);
}

/// Runs `cmd` and asserts it succeeded, showing its stderr otherwise.
fn succeeds(cmd: &mut Command) {
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{cmd:?}: {}", String::from_utf8_lossy(&o.stderr));
}

/// The first field of `sim digest LOG`: the state digest of the log's last checkpoint.
fn digest_of(log: &Path) -> String {
    let o = sim().arg("digest").arg(log).output().unwrap();
    assert!(o.status.success(), "sim digest {}: {}", log.display(), String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap().split_whitespace().next().unwrap().to_owned()
}

fn kinds_of_events(log: &Path) -> Vec<String> {
    let mut r = LogReader::open(log).unwrap().with_topics(&[Topic::Events]);
    let mut out = Vec::new();
    while let Some(m) = r.next_message().unwrap() {
        let e: v1::Event = r.decode(&m).unwrap();
        let name = match e.kind {
            Some(v1::event::Kind::PreparationFinished(_)) => "prepared",
            Some(v1::event::Kind::RotationStarted(_)) => "rotation",
            Some(v1::event::Kind::FrictionSwitchedOn(_)) => "friction",
            _ => continue,
        };
        out.push(name.to_owned());
    }
    out
}

/// Regression: `sim resume` of a `--prepare-only` run cut off while settling went on past the
/// preparation and sheared the cell (the resume did not know the run was a preparation), so a
/// campaign's preparation job, requeued after a time-limit signal, would have ended sheared.
/// The run-started event now records `prepare_only` and a resume of such a log stops where the
/// preparation ends, bit for bit where the uninterrupted preparation ends; a resume of a
/// finished preparation does nothing.
#[test]
fn resume_of_an_interrupted_preparation_stops_at_the_prepared_state() {
    let dir = tempfile::tempdir().unwrap();
    // The tiny cell with a preparation long enough (0.8 s of settling) to be interrupted.
    let tiny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/scenes/tiny-split-bottom.toml");
    let text = std::fs::read_to_string(tiny).unwrap();
    let text = text
        .replace("settle_max = 0.15", "settle_max = 0.8")
        .replace("settle_ke_ratio = 1e-2", "settle_ke_ratio = 1e-12");
    let scene = dir.path().join("slow-settling.toml");
    std::fs::write(&scene, text).unwrap();
    let p = |name: &str| dir.path().join(name);
    let prepare = |out: &Path| {
        let mut c = sim();
        c.args(["--scene", scene.to_str().unwrap(), "--prepare-only", "--threads", "1", "--quiet", "--out"]).arg(out);
        c
    };
    succeeds(&mut prepare(&p("straight.mcap")));
    assert_eq!(last_checkpoint(&p("straight.mcap")).unwrap().phase, "prepared");
    // Interrupted by SIGTERM (as a batch system's time-limit signal), then resumed.
    let mut child = prepare(&p("cut.mcap")).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(400));
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    assert_eq!(child.wait().unwrap().code(), Some(130), "the preparation must still be running after 0.4 s");
    assert_eq!(last_checkpoint(&p("cut.mcap")).unwrap().phase, "prepare");
    succeeds(sim().args(["resume", p("cut.mcap").to_str().unwrap(), "--quiet", "--out"]).arg(p("resumed.mcap")));
    assert_eq!(last_checkpoint(&p("resumed.mcap")).unwrap().phase, "prepared");
    assert_eq!(kinds_of_events(&p("resumed.mcap")), ["prepared"], "a resumed preparation must not start shearing");
    assert_eq!(digest_of(&p("resumed.mcap")), digest_of(&p("straight.mcap")));
    // A resume of the finished preparation: no step, the same state, still not sheared.
    succeeds(sim().args(["resume", p("resumed.mcap").to_str().unwrap(), "--quiet", "--out"]).arg(p("again.mcap")));
    assert!(kinds_of_events(&p("again.mcap")).is_empty());
    assert_eq!(digest_of(&p("again.mcap")), digest_of(&p("straight.mcap")));
    // A branch of it shears, as before.
    succeeds(sim().args(["--from", p("resumed.mcap").to_str().unwrap(), "--quiet", "--out"]).arg(p("branch.mcap")));
    assert_eq!(last_checkpoint(&p("branch.mcap")).unwrap().phase, "shear");
}

/// Regression: a second SIGTERM while the first was being handled killed the run at once,
/// without its stop checkpoint. Slurm signals the job script and every process of the job (and
/// the script forwards its own), so a requeued branch lost the steps since its last periodic
/// checkpoint. Repeated SIGTERMs now end as one does; a second Ctrl-C still exits at once.
#[test]
fn repeated_sigterm_still_stops_with_a_checkpoint() {
    stops_cleanly_on("-TERM", 3);
}

/// `sim digest` prints the same digest for bit-identical states (here, one run and the same run
/// cut by SIGTERM and resumed), a different one otherwise, and fails naming a log without a
/// checkpoint.
#[test]
fn digest_tells_identical_final_states_apart_from_others() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name);
    let run = |extra: &[&str], out: &Path| {
        let o = sim()
            .args(["--scene", scene().to_str().unwrap(), "--quiet"])
            .args(extra)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["--end", "0.03", "--threads", "1"], &p("a.mcap"));
    run(&["--end", "0.03", "--threads", "3"], &p("b.mcap"));
    run(&["--end", "0.02"], &p("c.mcap"));
    assert_eq!(digest_of(&p("a.mcap")), digest_of(&p("b.mcap")));
    assert_ne!(digest_of(&p("a.mcap")), digest_of(&p("c.mcap")));
    assert_eq!(digest_of(&p("a.mcap")).len(), 16);
    std::fs::write(p("empty.mcap"), b"\x89MCAP0\r\n").unwrap();
    let o = sim().arg("digest").arg(p("empty.mcap")).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let t = String::from_utf8_lossy(&o.stderr);
    assert!(t.contains("empty.mcap"), "{t}");
}

/// Regression: a branch that changed the time step (`--set time.dt_over_tc`) counted the end of
/// its phase in steps of the new dt from a phase start counted in steps of the old one, so it
/// ended too early or too late: the paper cell sheared 18 s at t_c/20 and continued for 3 s at
/// t_c/50 would have run 14 s. The end is now the phase's duration in seconds, whatever dt each
/// part of it ran at, and it survives a checkpoint: a branch of the branch, without a dt change,
/// ends bit for bit where the direct branch ends.
#[test]
fn a_branch_that_changes_dt_ends_after_the_phase_duration_in_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    // A single-phase box (t_c/50) run to 0.02 s, continued to 0.04 s at t_c/20 and at t_c/100.
    let boxed = run(&["--scene", scene().to_str().unwrap(), "--end", "0.02", "--out", &p("box.mcap")]);
    let dt_box = boxed.time_s / boxed.step as f64;
    for (ratio, factor) in [("0.05", 2.5), ("0.01", 0.5)] {
        let out = p(&format!("box-{ratio}.mcap"));
        let b = run(&[
            "--from",
            &p("box.mcap"),
            "--end",
            "0.04",
            "--set",
            &format!("time.dt_over_tc={ratio}"),
            "--out",
            &out,
        ]);
        let dt = dt_box * factor;
        assert!((b.time_s - 0.04).abs() <= 0.51 * dt, "t_c/dt = 1/{ratio}: ended at {} s, not 0.04 s", b.time_s);
        let steps = ((0.04 - boxed.time_s) / dt).round() as u64;
        assert_eq!(b.step, boxed.step + steps, "t_c/dt = 1/{ratio}");
    }
    // The tiny split-bottom cell sheared 0.04 s at t_c/50, then at t_c/20 to 0.06 s of shearing.
    let tiny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/scenes/tiny-split-bottom.toml");
    let sheared = run(&["--scene", tiny.to_str().unwrap(), "--out", &p("tiny.mcap")]);
    assert_eq!(sheared.phase, "shear");
    let dt_tiny =
        (sheared.time_s - shear_start_time_s(&p("tiny.mcap"))) / (sheared.step - sheared.phase_start_step) as f64;
    let dt = 2.5 * dt_tiny;
    let set_dt = ["--set", "time.dt_over_tc=0.05"];
    let direct = run(&[
        &["--from", &p("tiny.mcap")][..],
        &set_dt,
        &["--set", "split_bottom.shear_time=0.06", "--out", &p("direct.mcap")],
    ]
    .concat());
    assert!(
        (direct.time_s - (sheared.time_s + 0.02)).abs() <= 0.51 * (dt + dt_tiny),
        "sheared to {} s, then 0.02 s more at t_c/20 ended at {} s",
        sheared.time_s,
        direct.time_s
    );
    // The start line says how many steps the branch will run (it said the scene's end time over
    // dt, for a split-bottom cell not the count of any phase).
    let o = sim()
        .args(["--from", &p("tiny.mcap"), "--set", "time.dt_over_tc=0.05", "--set", "split_bottom.shear_time=0.06"])
        .args(["--quiet", "--out", &p("direct-again.mcap")])
        .output()
        .unwrap();
    let line = String::from_utf8_lossy(&o.stderr).lines().next().unwrap_or_default().to_owned();
    assert!(line.contains(&format!(", {} steps of shearing)", direct.step - sheared.step)), "{line}");
    // The same in two parts: the dt change to 0.05 s of shearing, then on to 0.06 s.
    run(&[
        &["--from", &p("tiny.mcap")][..],
        &set_dt,
        &["--set", "split_bottom.shear_time=0.05", "--out", &p("first.mcap")],
    ]
    .concat());
    let second =
        run(&["--from", &p("first.mcap"), "--set", "split_bottom.shear_time=0.06", "--out", &p("second.mcap")]);
    assert_eq!(bits(&second), bits(&direct), "a branch of the dt branch must end where the direct branch ends");
}

/// The time [s] at which the shearing of a split-bottom log started (its rotation-started event).
fn shear_start_time_s(log: &str) -> f64 {
    let mut r = LogReader::open(Path::new(log)).unwrap().with_topics(&[Topic::Events]);
    while let Some(m) = r.next_message().unwrap() {
        let e: v1::Event = r.decode(&m).unwrap();
        if let Some(v1::event::Kind::RotationStarted(_)) = e.kind {
            return e.time_s;
        }
    }
    panic!("{log}: no rotation-started event");
}
