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
use shearcell_sim::protocol::{phase_end_step, planned_steps, rebase_phase_to_dt, run_split_bottom};
use shearcell_sim::run::{RunOptions, Schedule, run};
use shearcell_sim::scene::{self, DEFAULT_SCENE, EMBEDDED};
use shearcell_sim::snapshot;

use shearcell_proto::LONG_VERSION;

mod bench;
use bench::{BenchTiming, bench};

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
        /// Split the force evaluation into R ranges (default: one per worker thread) whatever
        /// the thread count, e.g. 16 ranges on 1 thread: the work, cross pairs and balance of
        /// a 16-thread step, without 16 cores (the same bits; studies/scaling-model). With
        /// several counts (`--ranges 1,16`) the timed stretches take them in turn, each split
        /// anew by pair counts at its turn, and a line per count (`in turn R=...`) reports
        /// what its stretches took, measured in the same minutes as the others.
        #[arg(long, value_name = "R,R,...", value_delimiter = ',')]
        ranges: Vec<usize>,
        /// After the timed steps, split the final list into each of these numbers of ranges by
        /// pair counts (as a first build does) and print, per count: the cross pairs, their share
        /// of the list, their owners, and the largest range's share of the phase-2 pairs, e.g.
        /// `--split-report 1,2,4,8,16,32` (counted, not timed; changes nothing).
        #[arg(long, value_name = "R,R,...", value_delimiter = ',')]
        split_report: Vec<usize>,
        /// Time the work without the waits for a core: every timer less its thread's run delay
        /// (Linux, /proc/thread-self/schedstat), for a machine whose cores other processes
        /// keep busy. Rates then mean steps per second of CPU (the loop's wall time is kept).
        #[arg(long)]
        on_cpu: bool,
        /// Before each timed stretch (and after each spatial sort), put the particles in the
        /// order of compact columns of W × W cells that `--split-report` estimates
        /// (`column_ranks`), so that the ranges are blocks of space instead of slabs: to time
        /// that split. Another order sums in another order: the trajectory changes.
        #[arg(long, value_name = "W")]
        column_order: Option<u64>,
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
            ranges,
            split_report,
            on_cpu,
            column_order,
        }) => {
            shearcell_sim::engine::clock::set_on_cpu(on_cpu);
            let timing = BenchTiming {
                steps,
                warmup,
                threads,
                unfused,
                no_near_list,
                extra_builds: builds,
                lockstep,
                ranges,
                split_report,
                column_order,
            };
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
        rebase_phase_to_dt(&mut sim, p.scene.dt_s);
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
        // A single-phase scene's run is its one phase (from step 0, unless a branch changed dt).
        end_step: phase_end_step(&sim, spec.end_time),
        progress: !args.quiet,
        stop: Some(stop),
        max_overlap_ratio: args.max_overlap,
        phase: spec.name.clone(),
        threads: rayon::current_num_threads() as u32,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
        prepare_only,
    };
    let planned = match &spec.split_bottom {
        Some(sb) => planned_steps(&sim, sb, prepare_only),
        None => format!("{} steps", opts.end_step.saturating_sub(sim.step)),
    };
    eprintln!(
        "sim: {} ({} particles, dt = {:.3e} s, {planned}) -> {}",
        spec.name,
        sim.particles.len(),
        sim.dt,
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
