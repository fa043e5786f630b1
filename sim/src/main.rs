//! `sim`: runs a scene and streams its MCAP log.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};
use shearcell_sim::branch;
use shearcell_sim::config::{SceneSpec, load_scene_file, parse_scene};
use shearcell_sim::output::{McapSink, Sink};
use shearcell_sim::protocol::run_split_bottom;
use shearcell_sim::run::{RunOptions, Schedule, run};
use shearcell_sim::scene::{self, DEFAULT_SCENE, EMBEDDED};
use shearcell_sim::snapshot;

use shearcell_proto::LONG_VERSION;

/// Default blow-up threshold: overlap / smaller radius.
const DEFAULT_MAX_OVERLAP: f64 = 0.5;

/// shearcell DEM simulator: runs a scene (a TOML file or an embedded preset) and streams an
/// MCAP log of particle states, contacts, checkpoints and run events.
///
/// Examples:
///   sim --out run.mcap                      run the default scene
///   sim --scene my.toml --out my.mcap       run a scene file
///   sim check my.toml                       validate a scene and print its derived numbers
///   sim presets                             list the embedded scenes
///   sim --preset sweep --prepare-only --out prepared.mcap
///   sim --from prepared.mcap --set contact.mu=0.1 --out mu0.1.mcap   branch a shearing run
///   sim resume killed.mcap --out continued.mcap                     continue a run
#[derive(Debug, Parser)]
#[command(name = "sim", version = LONG_VERSION, long_version = LONG_VERSION, verbatim_doc_comment)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Scene file (TOML, SI units). Without it and without --preset, the default scene runs.
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    scene: Option<PathBuf>,
    /// Embedded scene to run (see `sim presets`).
    #[arg(long, value_name = "NAME", conflicts_with = "from")]
    preset: Option<String>,
    /// Branch: start from the last checkpoint of this log (its scene, its state), e.g. a
    /// prepared packing; the new log names its parent.
    #[arg(long, value_name = "LOG", conflicts_with = "scene")]
    from: Option<PathBuf>,
    /// With --from: change a parameter, KEY=VALUE (repeatable). Keys: contact.mu,
    /// split_bottom.shear_time, split_bottom.rotation_hz, time.end, output.states_every,
    /// output.contacts_every, time.dt_over_tc.
    #[arg(long, value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output log (MCAP). Refuses to overwrite an existing file unless --force.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
    /// Override the scene's end time [s] (box scenes), or its shearing time (split-bottom).
    #[arg(long, value_name = "SECONDS")]
    end: Option<f64>,
    /// Split-bottom scenes: stop after the preparation; the log ends in a checkpoint from which
    /// shearing branches start (`--from`).
    #[arg(long)]
    prepare_only: bool,
    /// Worker threads (default: all cores). Results are identical for any count.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
    /// Stop as blown up when an overlap exceeds this fraction of the smaller radius.
    #[arg(long, value_name = "FRACTION", default_value_t = DEFAULT_MAX_OVERLAP)]
    max_overlap: f64,
    /// Set by `sim resume`: a `--prepare-only` parent is continued as one.
    #[arg(skip)]
    resume: bool,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validate a scene and print the derived numbers (particle count, mass range, contact
    /// duration, restitution, dt, t_c/dt, stability limit).
    Check {
        /// Scene file (TOML).
        #[arg(value_name = "SCENE", required_unless_present = "preset")]
        scene: Option<PathBuf>,
        /// Check an embedded scene instead.
        #[arg(long, value_name = "NAME", conflicts_with = "scene")]
        preset: Option<String>,
    },
    /// List the embedded scenes.
    Presets,
    /// Measure speed: run a scene (or continue a log's last checkpoint) for a number of steps
    /// without output and report particle-steps per second, contacts per second, ns per
    /// contact, memory per particle, Verlet-list rebuild rate and the split of time.
    Bench {
        /// Scene file (TOML).
        #[arg(long, value_name = "FILE", conflicts_with_all = ["preset", "from"])]
        scene: Option<PathBuf>,
        /// Embedded scene.
        #[arg(long, value_name = "NAME", conflicts_with = "from")]
        preset: Option<String>,
        /// Start from the last checkpoint of this log (e.g. a prepared or sheared packing).
        #[arg(long, value_name = "LOG")]
        from: Option<PathBuf>,
        /// Timed steps.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Untimed warm-up steps before them.
        #[arg(long, default_value_t = 200)]
        warmup: u64,
        /// Worker threads (default: all cores).
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// Step one step at a time, each with its own pass for the first half kick and drift,
        /// instead of in stretches of 100 steps with those fused into the previous step's force
        /// evaluation as runs do (the same bits; for measuring what the fusion gains).
        #[arg(long)]
        unfused: bool,
        /// Test every Verlet pair in every step, without the near list of the pairs that can
        /// touch before its next build (the same bits; for measuring what the near list gains).
        #[arg(long)]
        no_near_list: bool,
        /// After the timed steps, also time this many list builds of the final state (each
        /// from the same positions; reported as the median ms per build).
        #[arg(long, value_name = "N", default_value_t = 0)]
        builds: usize,
        /// Step the timed steps in stretches of N, and before each wait for a line on standard
        /// input; after it, print `stretch K SECONDS` (its wall time) on standard output. For
        /// studies/peer-bench/lockstep.py, which steps two binaries in turn, stretch by
        /// stretch, so that a machine whose speed drifts slows both alike.
        #[arg(long, value_name = "N")]
        lockstep: Option<u64>,
    },
    /// Continue a killed, stopped or finished run from the last checkpoint of its log into a
    /// new log that names it as parent; the trajectory is bit-identical to an uninterrupted run.
    Resume {
        /// The log to continue (a log cut off by a crash is fine).
        log: PathBuf,
        /// The new log.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Overwrite the output file if it exists.
        #[arg(long)]
        force: bool,
        /// Hide the progress bar.
        #[arg(long)]
        quiet: bool,
        /// Worker threads (default: all cores).
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
    },
    /// Print the last checkpoint of each log: its state digest (a 64-bit FNV-1a hash of every
    /// position, velocity and spin bit in particle-id order, as `sim bench` prints it), time
    /// and step. Equal digests mean bit-identical states; for checking that a resumed,
    /// requeued or re-run branch ended where another did. Fails (exit 2) on a log without a
    /// checkpoint.
    Digest {
        /// Logs (a log cut off by a crash is fine: its last complete checkpoint counts).
        #[arg(required = true)]
        logs: Vec<PathBuf>,
    },
}

fn load(scene: Option<&PathBuf>, preset: Option<&str>) -> anyhow::Result<SceneSpec> {
    Ok(match (scene, preset) {
        (Some(path), _) => load_scene_file(path)?,
        (None, preset) => {
            let name = preset.unwrap_or(DEFAULT_SCENE);
            let Some(text) = scene::embedded(name) else {
                let names: Vec<&str> = EMBEDDED.iter().map(|(n, _, _)| *n).collect();
                bail!("unknown preset `{name}`; available: {}", names.join(", "));
            };
            parse_scene(text, &format!("preset:{name}"), std::path::Path::new("."))?
        }
    })
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn real_main() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Presets) => {
            for (name, what, _) in EMBEDDED {
                let default = if name == DEFAULT_SCENE { " (default)" } else { "" };
                println!("{name}{default}: {what}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Check { scene, preset }) => {
            let spec = load(scene.as_ref(), preset.as_deref())?;
            let built = scene::build(&spec)?;
            for (k, v) in scene::describe(&spec, &built) {
                println!("{k:<42} {v}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Bench {
            scene,
            preset,
            from,
            steps,
            warmup,
            threads,
            unfused,
            no_near_list,
            builds,
            lockstep,
        }) => {
            let timing = BenchTiming { steps, warmup, threads, unfused, no_near_list, extra_builds: builds, lockstep };
            bench(scene.as_ref(), preset.as_deref(), from.as_ref(), timing)
        }
        Some(Command::Resume { log, out, force, quiet, threads }) => run_scene(RunArgs {
            scene: None,
            preset: None,
            from: Some(log),
            set: Vec::new(),
            out: Some(out),
            force,
            end: None,
            threads,
            quiet,
            prepare_only: false,
            max_overlap: DEFAULT_MAX_OVERLAP,
            resume: true,
        }),
        Some(Command::Digest { logs }) => digest(&logs),
        None => run_scene(cli.run),
    }
}

fn run_scene(args: RunArgs) -> anyhow::Result<ExitCode> {
    let Some(out) = args.out.clone() else {
        bail!("missing --out FILE: where to write the log (for example `sim --out run.mcap`)");
    };
    if out.exists() && !args.force {
        bail!("{} exists; pass --force to overwrite it", out.display());
    }
    if !(args.max_overlap > 0.0 && args.max_overlap.is_finite()) {
        bail!("--max-overlap {} must be a positive fraction", args.max_overlap);
    }
    let parent = match &args.from {
        Some(path) => Some(branch::read_parent(path)?),
        None => None,
    };
    // A resume continues what its parent did: a preparation stops where it ends.
    let prepare_only = args.prepare_only || (args.resume && parent.as_ref().is_some_and(|p| p.prepare_only));
    let mut spec = match &parent {
        Some(p) => branch::parent_spec(p)?,
        None => load(args.scene.as_ref(), args.preset.as_deref())?,
    };
    if !args.set.is_empty() && parent.is_none() {
        bail!("--set changes parameters of a branch; it needs --from LOG (edit the scene file otherwise)");
    }
    let mut changes = Vec::new();
    let inherited = parent.as_ref().map(|p| p.changes.clone()).unwrap_or_default();
    for assignment in inherited.iter().chain(&args.set) {
        changes.push(branch::apply_set(&mut spec, assignment)?);
    }
    if let Some(end) = args.end {
        if !(end.is_finite() && end >= 0.0) {
            bail!("--end {end} must be a non-negative time in seconds");
        }
        // Recorded as a change like `--set`, so that `sim resume` of this log keeps it.
        let key = if spec.split_bottom.is_some() { "split_bottom.shear_time" } else { "time.end" };
        changes.push(branch::apply_set(&mut spec, &format!("{key}={end}"))?);
    }
    if let Some(t) = args.threads {
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().context("cannot set up the thread pool")?;
    }
    let built = scene::build(&spec)?;
    let mut sim = built.sim;
    let mut scene_msg = snapshot::scene_message(&spec, &sim, &built.derived, built.skin);
    if let Some(p) = &parent {
        snapshot::restore(&mut sim, &p.checkpoint)
            .map_err(|e| anyhow::anyhow!("{}: cannot branch: {e}", p.path.display()))?;
        branch::apply_to_restored(&mut sim, &spec);
        scene_msg.parent_log = p.path.display().to_string();
        scene_msg.parent_checkpoint_time_s = p.checkpoint.time_s;
    }
    let mut sink = McapSink::create(&out)?;
    sink.begin(&scene_msg)?;
    for (path, old_value, new_value) in changes {
        let kind = shearcell_proto::v1::event::Kind::ParameterChanged(shearcell_proto::v1::ParameterChanged {
            path,
            old_value,
            new_value,
        });
        sink.event(&shearcell_proto::v1::Event { time_s: sim.time, step: sim.step, kind: Some(kind) })?;
    }
    let stop = Arc::new(AtomicBool::new(false));
    // A second Ctrl-C while the first is being handled exits at once (the log stays readable
    // up to its last complete chunk). SIGTERM never does: batch systems send it more than once
    // (Slurm signals the job script and every process of the job, and the script forwards its
    // own), and each must still end in a checkpoint.
    signal_hook::flag::register_conditional_shutdown(signal_hook::consts::SIGINT, 130, Arc::clone(&stop))?;
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    // Exceeding a file-size limit must be a write error (reported, log valid up to its last
    // complete chunk), not a kill by SIGXFSZ.
    signal_hook::flag::register(signal_hook::consts::SIGXFSZ, Arc::new(AtomicBool::new(false)))?;
    let schedule = Schedule::from_spec(&spec.output, sim.dt);
    let opts = RunOptions {
        end_step: (spec.end_time / sim.dt).round() as u64,
        progress: !args.quiet,
        stop: Some(stop),
        max_overlap_ratio: args.max_overlap,
        phase: spec.name.clone(),
        threads: rayon::current_num_threads() as u32,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
        prepare_only,
    };
    eprintln!(
        "sim: {} ({} particles, dt = {:.3e} s, {} steps) -> {}",
        spec.name,
        sim.particles.len(),
        sim.dt,
        opts.end_step,
        out.display()
    );
    let end = match &spec.split_bottom {
        Some(sb) => run_split_bottom(&mut sim, &mut sink, schedule, &opts, sb, spec.contact.mu, prepare_only)?,
        None => {
            if prepare_only {
                bail!("--prepare-only needs a split-bottom scene (this one has no preparation phase)");
            }
            run(&mut sim, &mut sink, schedule, &opts)?
        }
    };
    let rate = end.steps as f64 * sim.particles.len() as f64 / end.wall_seconds.max(1e-9);
    eprintln!(
        "sim: {:?} after {} steps, t = {:.4} s, {:.1} s wall, {:.3e} particle-steps/s{}",
        end.reason,
        end.steps,
        sim.time,
        end.wall_seconds,
        rate,
        if end.detail.is_empty() { String::new() } else { format!(": {}", end.detail) }
    );
    let a = sim.audit;
    let flows = a.dissipated + a.work_gravity.abs() + a.work_walls.abs();
    eprintln!(
        "sim: energy audit: work of gravity {:.4e} J, of walls {:.4e} J, dissipated {:.4e} J, residual {:.3e} J ({:.2e} of the flows)",
        a.work_gravity,
        a.work_walls,
        a.dissipated,
        sim.audit_residual(),
        sim.audit_residual().abs() / flows.max(f64::MIN_POSITIVE)
    );
    Ok(match end.reason {
        shearcell_proto::v1::StopReason::EndTime => ExitCode::SUCCESS,
        shearcell_proto::v1::StopReason::Signal => ExitCode::from(130),
        _ => ExitCode::from(3),
    })
}

/// `sim digest`: one line per log, `DIGEST t = T s step = S PATH`.
fn digest(logs: &[PathBuf]) -> anyhow::Result<ExitCode> {
    for log in logs {
        let parent = branch::read_parent(log)?;
        let ck = &parent.checkpoint;
        let d = snapshot::checkpoint_digest(ck).map_err(|e| anyhow::anyhow!("{}: {e}", log.display()))?;
        println!("{d:016x}  t = {:.9} s  step = {}  {}", ck.time_s, ck.step, log.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// What `sim bench` times (the options of `Command::Bench`).
struct BenchTiming {
    steps: u64,
    warmup: u64,
    threads: Option<usize>,
    unfused: bool,
    no_near_list: bool,
    extra_builds: usize,
    lockstep: Option<u64>,
}

fn bench(
    scene_path: Option<&PathBuf>,
    preset: Option<&str>,
    from: Option<&PathBuf>,
    timing: BenchTiming,
) -> anyhow::Result<ExitCode> {
    let BenchTiming { steps, warmup, threads, unfused, no_near_list, extra_builds, lockstep } = timing;
    if let Some(t) = threads {
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().context("cannot set up the thread pool")?;
    }
    let parent = from.map(|p| branch::read_parent(p)).transpose()?;
    let spec = match &parent {
        Some(p) => branch::parent_spec(p)?,
        None => load(scene_path, preset)?,
    };
    let mut sim = scene::build(&spec)?.sim;
    sim.pairs.near.enabled = !no_near_list;
    if let Some(p) = &parent {
        snapshot::restore(&mut sim, &p.checkpoint).map_err(|e| anyhow::anyhow!("{}: {e}", p.path.display()))?;
        // A run sorts its particles every `SORT_EVERY_STEPS`; a log written by another version
        // may hold another order, so the timed steps start from this version's.
        sim.sort_spatially();
    }
    if spec.split_bottom.is_some() && parent.is_none() {
        eprintln!(
            "sim bench: note: a fresh split-bottom scene is a falling lattice; bench a prepared log with --from for representative numbers"
        );
    }
    sim.ensure_forces();
    // Stretches of steps between looks at the state, as the run loop's (at most 200 steps
    // between its checks); contacts are counted at the end of each.
    let stretch_steps = match lockstep {
        Some(0) => bail!("sim bench --lockstep: the steps per stretch must be at least 1"),
        Some(n) => n,
        None => 100,
    };
    let advance = |sim: &mut shearcell_sim::Simulation, n: u64| {
        if unfused {
            (0..n).for_each(|_| sim.step());
        } else {
            sim.steps(n);
        }
    };
    advance(&mut sim, warmup);
    sim.timers = Default::default();
    let (builds0, build_s0) = (sim.pairs.builds, sim.pairs.build_seconds);
    let far0 = sim.pairs.far_stats;
    let near0 = sim.pairs.near.clone();
    let (mut contacts, mut samples, mut done) = (0u64, 0u64, 0u64);
    let started = std::time::Instant::now();
    let mut stdin = std::io::stdin().lines();
    while done < steps {
        let n = stretch_steps.min(steps - done);
        if lockstep.is_some() {
            // The driver's turn signal; a closed input ends the timed steps here.
            match stdin.next() {
                Some(Ok(_)) => {}
                _ => bail!("sim bench --lockstep: standard input closed after {done} timed steps"),
            }
        }
        let stretch = std::time::Instant::now();
        advance(&mut sim, n);
        if lockstep.is_some() {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            writeln!(out, "stretch {} {:.6e}", done / stretch_steps, stretch.elapsed().as_secs_f64())?;
            out.flush()?;
        }
        done += n;
        contacts += sim.contact_count() as u64;
        samples += 1;
    }
    // Contacts per step (the mean of the samples) times the steps.
    let contacts = contacts * steps / samples.max(1);
    let wall = started.elapsed().as_secs_f64();
    let t = sim.timers;
    let stepping = t.integration + t.neighbor + t.forces;
    let n = sim.particles.len() as f64;
    let pct = |x: f64| 100.0 * x / stepping;
    println!("scene                      {} ({} particles, dt = {:.3e} s)", spec.name, sim.particles.len(), sim.dt);
    println!("threads                    {}", rayon::current_num_threads());
    println!(
        "steps                      {steps} timed after {warmup} warm-up ({})",
        if unfused {
            "one at a time".to_string()
        } else {
            format!("in stretches of {stretch_steps}, first half kick and drift fused")
        }
    );
    println!("wall time of the steps [s] {stepping:.3}  (loop incl. contact counting {wall:.3})");
    println!("particle-steps per second  {:.4e}", n * steps as f64 / stepping);
    println!(
        "contacts per step          {:.1} ({:.2} per particle; sampled every {stretch_steps} steps)",
        contacts as f64 / steps as f64,
        contacts as f64 / steps as f64 / n
    );
    println!("contact evaluations per s  {:.4e}", contacts as f64 / stepping);
    println!("ns per contact (forces)    {:.1}", 1e9 * t.forces / contacts.max(1) as f64);
    println!("Verlet pairs               {} ({:.2} per particle)", sim.pairs.len(), sim.pairs.len() as f64 / n);
    let ranges = &sim.pairs.ranges;
    println!(
        "force ranges               {} ({} cross pairs, {:.2} % of the list)",
        ranges.bounds.len().saturating_sub(1),
        ranges.cross_count(),
        100.0 * ranges.cross_count() as f64 / sim.pairs.len().max(1) as f64
    );
    let timed: f64 = ranges.seconds.iter().sum();
    if ranges.bounds.len() > 2 && timed > 0.0 {
        let list = |v: Vec<String>| v.join(" / ");
        println!(
            "range balance              particles {}, pairs {}, time since the last build {} %",
            list(ranges.bounds.windows(2).map(|w| (w[1] - w[0]).to_string()).collect()),
            list(ranges.pairs.iter().map(usize::to_string).collect()),
            list(ranges.seconds.iter().map(|s| format!("{:.1}", 100.0 * s / timed)).collect())
        );
    }
    println!(
        "list rebuilds              {} ({:.1} per 1000 steps)",
        sim.pairs.builds - builds0,
        1000.0 * (sim.pairs.builds - builds0) as f64 / steps as f64
    );
    let far = sim.pairs.far_stats;
    println!(
        "far-mover checks           {:.1} per step (list kept on {} steps past skin/2; rebuilt {} times for a missing pair, {} for the budget)",
        (far.checked - far0.checked) as f64 / steps as f64,
        far.kept_steps - far0.kept_steps,
        far.uncovered - far0.uncovered,
        far.over_budget - far0.over_budget
    );
    let near = &sim.pairs.near;
    let near_builds = near.builds - near0.builds;
    println!(
        "near list                  {:.1} builds per 1000 steps, {:.1} % of the pairs tested per step (of those not crossing ranges, at its builds), {:.3} ms per build",
        1000.0 * near_builds as f64 / steps as f64,
        100.0 * (near.kept - near0.kept) as f64
            / ((near.kept + near.filtered) - (near0.kept + near0.filtered)).max(1) as f64,
        1e3 * (near.seconds - near0.seconds) / near_builds.max(1) as f64
    );
    let builds = sim.pairs.builds - builds0;
    println!(
        "neighbor time [ms]         {:.2} per build ({} builds, sorts' included), far-mover checks {:.4} per step",
        1e3 * (sim.pairs.build_seconds - build_s0) / builds.max(1) as f64,
        builds,
        1e3 * (far.seconds - far0.seconds) / steps as f64
    );
    if extra_builds > 0 {
        let mut times: Vec<f64> = (0..extra_builds)
            .map(|_| {
                let t = std::time::Instant::now();
                sim.rebuild_pairs();
                t.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "list build [ms]            {:.2} median of {} builds of the final state ({:.2}..{:.2})",
            1e3 * times[times.len() / 2],
            times.len(),
            1e3 * times[0],
            1e3 * times[times.len() - 1]
        );
    }
    println!("memory per particle [B]    {:.0}", sim.memory_bytes() as f64 / n);
    println!(
        "time split [%]             forces {:.1} (with the second half kick, and the next step's first half kick and drift where fused), neighbor {:.1} (rebuilds, far-mover checks, sorts), integration {:.1} (first half kick and drift where not fused; walls, wraps), output 0 (none in bench)",
        pct(t.forces),
        pct(t.neighbor),
        pct(t.integration),
    );
    println!("state digest               {:016x}  (positions, velocities, spins in id order)", sim.particles.digest());
    Ok(ExitCode::SUCCESS)
}
