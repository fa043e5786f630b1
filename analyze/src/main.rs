//! `analyze`: reads shearcell logs and writes tables.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use shearcell_analyze::analysis::{Options, analyze_run_progress};
use shearcell_analyze::export::{Format, Selection, What, export};
use shearcell_analyze::steady::TransientSeries;
use shearcell_analyze::{sweep, tables};

use shearcell_proto::LONG_VERSION;

/// shearcell analysis: reads MCAP logs written by `sim` and writes tables (CSV, Parquet) and
/// figures (PNG, SVG).
///
/// Without a subcommand, `analyze LOG... [--pdf] [--out DIR]` analyses one run (a log and any
/// `sim resume` continuations of it) as `analyze fields` does, writes its tables to DIR
/// (default: next to the first log, run.mcap -> run.analysis/) and prints the result: the
/// window, the shear band at the surface, the band averages of p, mu_macro, F_v, F_dev,
/// coordination and I with block errors, and with --pdf the force-PDF summary.
///
/// Examples:
///   analyze run.mcap --pdf                          the result of one run, tables in run.analysis/
///   analyze info run.mcap
///   analyze export run.mcap --what contacts --snapshots last --out contacts.parquet
///   analyze fields run.mcap --out fields/          coarse-grained fields and the shear band
///   analyze sweep runs/mu-*.mcap --out sweep/       one row per friction coefficient
///   analyze figures runs/mu-*.mcap --out figures/   Figs. 2-8 and omega/Omega maps (PNG, SVG)
///   analyze figures --tables res/mu-* --out figures/  the same from committed tables (no logs)
///   analyze rerun run.mcap --out run.rrd            3D recording (build with --features rerun)
///   analyze vtk run.mcap --out vtk/                 VTK files and .pvd series for ParaView
#[derive(Debug, Parser)]
#[command(name = "analyze", version = LONG_VERSION, long_version = LONG_VERSION, verbatim_doc_comment)]
#[command(args_conflicts_with_subcommands = true, subcommand_value_name = "COMMAND")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

/// `analyze LOG... [--pdf] [--out DIR]`: one run, analysed and summarised.
#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Log(s) of one run (a log and its `sim resume` continuations).
    logs: Vec<PathBuf>,
    /// Output folder of the tables (default: the first log's name with `.analysis`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also the force PDFs of the band contacts and their summary (as `fields --pdf`).
    #[arg(long)]
    pdf: bool,
    #[command(flatten)]
    analysis: AnalysisArgs,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum WhatArg {
    /// Particle states: id, position, velocity, angular velocity.
    Particles,
    /// Contacts: pair, normal, contact point, branch vector, forces, spring, overlap, sliding.
    Contacts,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ColorArg {
    /// omega/Omega of each particle.
    Omega,
    /// The time-averaged shear rate of the particle's bin, over its maximum.
    ShearRate,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum FormatArg {
    Csv,
    Parquet,
}

/// Binning, window and band options shared by `fields` and `sweep`.
#[derive(Debug, Clone, clap::Args)]
struct AnalysisArgs {
    /// Radial bin width [m] (default: 2 mean particle diameters).
    #[arg(long, value_name = "M")]
    dr: Option<f64>,
    /// Vertical bin width [m] (default: 2 mean particle diameters).
    #[arg(long, value_name = "M")]
    dz: Option<f64>,
    /// Start of the averaging window [s] (default: shear start plus the transient found by the
    /// MSER rule on the series of --transient-series, the latest of their cuts).
    #[arg(long, value_name = "S")]
    from_time: Option<f64>,
    /// Diagnostics series whose initial transient the default window leaves out, comma
    /// separated: `kinetic` (energy), `contacts` (count), `elastic` (energy of the contacts,
    /// which follows the stresses) and `wall-power` (the drive's torque times its rate). The
    /// stresses can relax long after the flow has settled (the paper cell at μ_p = 1: 2 s for
    /// the first two, 8-9 s for the last two). `kinetic,contacts` is the rule of analyses before
    /// this option.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        value_name = "SERIES",
        default_value = "kinetic,contacts,elastic,wall-power"
    )]
    transient_series: Vec<TransientArg>,
    /// End of the averaging window [s] (default: the last snapshot).
    #[arg(long, value_name = "S")]
    to_time: Option<f64>,
    /// Blocks for the standard errors (consecutive, equal time spans).
    #[arg(long, default_value_t = 5)]
    blocks: usize,
    /// Band bins lie within this many widths W of the band centre R_c(z).
    #[arg(long, default_value_t = 1.0)]
    band_width_factor: f64,
    /// Band bins need at least this packing fraction (leaves out the dilute surface).
    #[arg(long, default_value_t = 0.45)]
    band_min_packing: f64,
    /// Band bin centres keep this distance [m] from the bottom and the cylinders (default:
    /// 1.5 mean particle diameters).
    #[arg(long, value_name = "M")]
    wall_clearance: Option<f64>,
    /// Cone half-angle θ_c [deg] of the compressive/tensile/neutral contact sets
    /// (|n·e| >= cos θ_c); the PDF summaries are also given at 20° and 45° to show its influence.
    #[arg(long, value_name = "DEG", default_value_t = shearcell_analyze::pdf::THETA_DEFAULT_DEG)]
    theta_c: f64,
    /// How a particle's volume, mass, momentum and contact ends go to the bins: `centre`, wholly
    /// to the bin of its centre; `partial-volume`, shared among the bins it overlaps by the
    /// fraction of its volume in each (the paper's weighting, Eq. 2). The PDFs and the weak/strong
    /// split use the contact points and are the same under both.
    #[arg(long, value_enum, default_value_t = WeightingArg::Centre)]
    weighting: WeightingArg,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum TransientArg {
    Kinetic,
    Contacts,
    Elastic,
    WallPower,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum WeightingArg {
    Centre,
    PartialVolume,
}

impl AnalysisArgs {
    fn options(&self) -> anyhow::Result<Options> {
        for (name, v) in [("--dr", self.dr), ("--dz", self.dz), ("--wall-clearance", self.wall_clearance)] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                anyhow::bail!("{name} {v}: must be a positive length in metres");
            }
        }
        if !(self.band_width_factor > 0.0 && self.band_width_factor.is_finite()) {
            anyhow::bail!("--band-width-factor {}: must be positive", self.band_width_factor);
        }
        if !(0.0..1.0).contains(&self.band_min_packing) {
            anyhow::bail!("--band-min-packing {}: must be in [0, 1)", self.band_min_packing);
        }
        if self.blocks == 0 {
            anyhow::bail!("--blocks 0: need at least 1 block");
        }
        if !(self.theta_c > 0.0 && self.theta_c < 90.0) {
            anyhow::bail!("--theta-c {}: must be in (0, 90) degrees", self.theta_c);
        }
        if let (Some(a), Some(b)) = (self.from_time, self.to_time)
            && a > b
        {
            anyhow::bail!("--from-time {a} must not be after --to-time {b}");
        }
        Ok(Options {
            dr_m: self.dr,
            dz_m: self.dz,
            from_time_s: self.from_time,
            to_time_s: self.to_time,
            blocks: self.blocks,
            band_width_factor: self.band_width_factor,
            band_min_packing: self.band_min_packing,
            wall_clearance_m: self.wall_clearance,
            transient: self
                .transient_series
                .iter()
                .map(|s| match s {
                    TransientArg::Kinetic => TransientSeries::Kinetic,
                    TransientArg::Contacts => TransientSeries::Contacts,
                    TransientArg::Elastic => TransientSeries::Elastic,
                    TransientArg::WallPower => TransientSeries::WallPower,
                })
                .collect(),
            weighting: match self.weighting {
                WeightingArg::Centre => shearcell_analyze::cg::Weighting::Centre,
                WeightingArg::PartialVolume => shearcell_analyze::cg::Weighting::PartialVolume,
            },
            ..Options::default()
        })
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Coarse-grained fields of one run (a log and any `sim resume` continuations of it):
    /// time-averaged over the steady window in toroidal (r, z) bins, with block standard
    /// errors; the shear band per height from an erf fit of omega/Omega. Writes
    /// DIR/fields.{csv,parquet} (one row per bin), DIR/band.{csv,parquet} (one row per height)
    /// and DIR/fields.txt (window, bins, criteria, conventions).
    Fields {
        /// Log(s) of one run.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Also the force PDFs of the band contacts, overall and along the strain-rate
        /// eigendirections: DIR/pdf.{csv,parquet} (P(f*) with Poisson errors) and
        /// DIR/pdf-summary.{csv,parquet} (mean, variance, weak fraction, tail slope per set,
        /// with block errors, for θ_c and 20°, 45°).
        #[arg(long)]
        pdf: bool,
        #[command(flatten)]
        analysis: AnalysisArgs,
    },
    /// Friction sweep table: logs are grouped into runs by (mu_p, dt); one row per run with band
    /// averages of mu_macro, s_D and F_dev for all/weak/strong contacts, F_v, coordination,
    /// packing fraction, pressure, shear rate, inertial number, R_c and W at the surface, each
    /// with its block standard error. Writes DIR/sweep.{csv,parquet} and DIR/sweep.txt and
    /// prints the table.
    Sweep {
        /// Logs of the sweep (any order; continuations join their run).
        #[arg(required = true)]
        logs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        analysis: AnalysisArgs,
    },
    /// Print what a log holds: scene, channels and message counts, time range, how it ended.
    Info {
        /// Log file (MCAP).
        log: PathBuf,
    },
    /// The paper's figures from the logs of a sweep (or of one run): PNG and SVG of Figs. 2-8
    /// (sub-network deviators against p, s_D and F_dev against mu_p, force PDFs overall and
    /// along the strain-rate eigendirections, each linear beside log-linear), an omega/Omega map
    /// of the (r, z) bins and a view of the particles (from above, an (r, z) slice) for every
    /// mu_p. Text uses the bundled DejaVu Sans (no system fonts).
    ///
    /// With `--tables DIR...` instead of logs, the figures come from the committed tables of
    /// each run (DIR holds fields.csv, band.csv and pdf.csv of `analyze fields --pdf` and
    /// sweep/sweep.csv of `analyze sweep`), the same to the byte as from its logs, without the
    /// particle views (they need a snapshot).
    Figures {
        /// Logs (grouped into runs by (mu_p, dt) as for `sweep`).
        #[arg(required_unless_present = "tables", conflicts_with = "tables")]
        logs: Vec<PathBuf>,
        /// Analysis folders of runs (one per mu_p) to draw from instead of logs.
        #[arg(long, num_args = 1.., value_name = "DIR")]
        tables: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        analysis: AnalysisArgs,
    },
    /// A Rerun recording (.rrd) of one run for 3D viewing: particles coloured by omega/Omega
    /// (or the bin's shear rate), glued particles, a cut-away wedge, the strong force network,
    /// wall outlines, the (r, z) maps of omega/Omega and shear rate, on the timeline `sim_time`;
    /// the viewer layout is embedded. Needs a build with `--features rerun`.
    Rerun {
        /// Log(s) of one run.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
        /// Output recording (.rrd).
        #[arg(long)]
        out: PathBuf,
        /// Snapshots: first, last, all, or a time range T0:T1 in seconds.
        #[arg(long, default_value = "all", value_parser = clap::value_parser!(Selection))]
        snapshots: Selection,
        /// Colour of the free particles.
        #[arg(long, value_enum, default_value = "omega")]
        color: ColorArg,
        /// Strong network: contacts with f* = |f_n|/<|f_n|> above this value.
        #[arg(long, default_value_t = 1.5)]
        strong: f64,
        /// Opening angle of the cut-away wedge in the middle of the sector [deg].
        #[arg(long, default_value_t = 6.0)]
        cutaway: f64,
    },
    /// VTK XML files and .pvd time series for ParaView: per snapshot particles_NNNNNN.vtu (points
    /// with radius_m, id, kind, velocity, omega, omega_over_Omega, shear_rate_per_s) and
    /// contacts_NNNNNN.vtu (lines with f_n_N, f_t_N, f_star, sliding), walls.vtp (surfaces with
    /// rotating), particles.pvd and contacts.pvd (timestep = simulated time). State script:
    /// viewer-configs/paraview-state.py.
    Vtk {
        /// Log(s) of one run.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Snapshots: first, last, all, or a time range T0:T1 in seconds (inclusive).
        #[arg(long, default_value = "all", value_parser = clap::value_parser!(Selection))]
        snapshots: Selection,
    },
    /// Write particle states or contacts of chosen snapshots to CSV or Parquet (one row per
    /// particle or contact and snapshot; vector columns split into _x, _y, _z with units).
    /// The window's contacts classified as the statistics classify them, one row per contact
    /// of each snapshot, for your own statistics: time, block, particle and partner, the (r, z)
    /// bin and whether it is a band bin, |f_n|, |f_t|, f* = |f_n|/<|f_n|> of its bin and
    /// snapshot, strong (f* >= 1), ft*, the normal, branch vector and force in cylindrical
    /// components, and the compressive/tensile/neutral sets at θ_c, 20° and 45°. The rows with
    /// in_band and not wall are the contacts of the force PDFs. Parquet or CSV by the extension
    /// (docs/analysis.md has a polars example).
    Classify {
        /// Log(s) of one run.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
        /// Output file (.parquet or .csv).
        #[arg(long)]
        out: PathBuf,
        /// Output format (overrides the extension).
        #[arg(long, value_enum)]
        format: Option<FormatArg>,
        #[command(flatten)]
        analysis: AnalysisArgs,
    },
    Export {
        /// Log file (MCAP).
        log: PathBuf,
        /// What to export.
        #[arg(long, value_enum, default_value = "particles")]
        what: WhatArg,
        /// Snapshots: first, last, all, or a time range T0:T1 in seconds (inclusive).
        #[arg(long, default_value = "last", value_parser = clap::value_parser!(Selection))]
        snapshots: Selection,
        /// Output file; the format follows its extension (.csv, .parquet) unless --format.
        #[arg(long)]
        out: PathBuf,
        /// Output format (overrides the extension).
        #[arg(long, value_enum)]
        format: Option<FormatArg>,
    },
}

#[cfg(feature = "rerun")]
fn rerun_command(
    logs: &[PathBuf],
    out: &std::path::Path,
    snapshots: Selection,
    color: ColorArg,
    strong: f64,
    cutaway: f64,
) -> anyhow::Result<()> {
    use shearcell_analyze::rerun_view::{ColorBy, RerunOptions, write_recording};
    let color = match color {
        ColorArg::Omega => ColorBy::Omega,
        ColorArg::ShearRate => ColorBy::ShearRate,
    };
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let opts = RerunOptions { snapshots, color, strong_threshold: strong, cutaway_deg: cutaway, progress };
    let s = write_recording(logs, out, &opts)?;
    eprintln!(
        "analyze: wrote {} ({} snapshots, {} particle points, {} strong-force segments)",
        out.display(),
        s.snapshots,
        s.points,
        s.segments
    );
    Ok(())
}

#[cfg(not(feature = "rerun"))]
fn rerun_command(_: &[PathBuf], _: &std::path::Path, _: Selection, _: ColorArg, _: f64, _: f64) -> anyhow::Result<()> {
    anyhow::bail!(
        "this analyze was built without Rerun support; build it with \
         `cargo build --release -p shearcell-analyze --features rerun` (the rerun crates take ~10 min to compile)"
    )
}

/// θ_c and the two comparison angles.
fn thetas(theta_c: f64) -> Vec<f64> {
    let mut t = vec![theta_c];
    t.extend([20.0, 45.0].into_iter().filter(|x| *x != theta_c));
    t
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// The default output folder of `analyze LOG`: `run.mcap` -> `run.analysis` beside it.
fn default_out(log: &std::path::Path) -> PathBuf {
    log.with_extension("analysis")
}

/// `analyze fields` and the default form: the fields, band and (with `pdf`) PDF tables of one
/// run in `out`, the description in `out/fields.txt`; returns the run and its PDFs.
fn fields_command(
    logs: &[PathBuf],
    out: &std::path::Path,
    pdf: bool,
    analysis: &AnalysisArgs,
) -> anyhow::Result<(shearcell_analyze::analysis::RunResult, Option<shearcell_analyze::pdf::Pdfs>)> {
    let opts = analysis.options()?;
    // Progress bars over the passes on a terminal; nothing on a captured stderr.
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let t0 = std::time::Instant::now();
    let res = analyze_run_progress(logs, &opts, progress)?;
    let secs = t0.elapsed().as_secs_f64();
    let mut fields = tables::fields_frame(&res)?;
    let mut band = tables::band_frame(&res)?;
    tables::write_both(&mut fields, out, "fields")?;
    tables::write_both(&mut band, out, "band")?;
    let mut text = tables::describe(&res);
    let pdfs = if pdf {
        let p = shearcell_analyze::pdf::compute_progress(&res, &opts, &thetas(analysis.theta_c), progress)?;
        tables::write_both(&mut tables::pdf_frame(&p)?, out, "pdf")?;
        tables::write_both(&mut tables::pdf_summary_frame(&p)?, out, "pdf-summary")?;
        text += &format!("pdf: {} band contacts (theta_c = {} deg)\n", p.window[0][0][0].n, analysis.theta_c);
        Some(p)
    } else {
        None
    };
    std::fs::write(out.join("fields.txt"), &text)?;
    eprint!("{text}");
    eprintln!(
        "analyze: {} bins ({} in the band), {:.0} contacts/s; wrote {}/fields.*, band.*{}",
        res.fields.len(),
        res.band.iter().filter(|b| **b).count(),
        res.contacts_read as f64 / secs,
        out.display(),
        if pdf { ", pdf.*, pdf-summary.*" } else { "" }
    );
    Ok((res, pdfs))
}

fn real_main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let Some(command) = cli.command else {
        let RunArgs { logs, out, pdf, analysis } = cli.run;
        let Some(first) = logs.first() else {
            anyhow::bail!(
                "no log given: `analyze LOG... [--pdf] [--out DIR]` analyses one run, or name a \
                 subcommand (info, export, fields, sweep, figures, rerun, vtk); see `analyze --help`"
            );
        };
        let out = out.unwrap_or_else(|| default_out(first));
        let (res, pdfs) = fields_command(&logs, &out, pdf, &analysis)?;
        print!("{}", shearcell_analyze::summary::run_summary(&res, pdfs.as_ref()));
        println!(
            "tables: {}/ (fields, band{}; conventions in fields.txt)",
            out.display(),
            if pdf { ", pdf, pdf-summary" } else { "" }
        );
        return Ok(());
    };
    match command {
        Command::Info { log } => {
            let i = shearcell_analyze::info::info(&log)?;
            if let Some(s) = &i.scene {
                println!(
                    "scene: {} (from {}), sim {} git {}",
                    s.name, s.scene_source, s.software_version, s.git_revision
                );
                println!(
                    "particles: {}, dt = {:e} s, end time {} s",
                    s.particles.as_ref().map_or(0, |p| p.id.len()),
                    s.dt_s,
                    s.end_time_s
                );
                if let Some(sb) = &s.split_bottom {
                    println!(
                        "split_bottom: r_inner = {} m, r_split = {} m, r_outer = {} m, sector {} deg, rotation_hz = {} 1/s, \
                         mu_shear = {}, shear_time = {} s, {} free + {} glued particles",
                        sb.r_inner_m,
                        sb.r_split_m,
                        sb.r_outer_m,
                        sb.sector_deg,
                        sb.rotation_hz,
                        sb.mu_shear,
                        sb.shear_s,
                        sb.free_particles,
                        sb.glued_particles
                    );
                }
            }
            for (topic, n) in &i.counts {
                println!("{topic:<12} {n} messages");
            }
            if let (Some(a), Some(b)) = (i.first_time_s, i.last_time_s) {
                println!("time: {a} .. {b} s");
            }
            if let (Some(a), Some(b)) = (&i.first_diagnostics, &i.last_diagnostics) {
                let flows = |d: &shearcell_proto::v1::Diagnostics| {
                    d.work_gravity_j.abs() + d.work_walls_j.abs() + d.dissipated_j
                };
                let (res, flow) = (b.residual_j - a.residual_j, flows(b) - flows(a));
                println!(
                    "energy audit over the log: residual {res:.3e} J of {flow:.3e} J flowed ({:.2} %); {} contacts at the end",
                    100.0 * res.abs() / flow.max(f64::MIN_POSITIVE),
                    b.contacts
                );
            }
            match (&i.stop, i.summary.complete, i.summary.truncated_at) {
                (Some(s), true, _) => println!(
                    "ended: {:?} {} ({:.1} s wall)",
                    shearcell_proto::v1::StopReason::try_from(s.reason).unwrap_or_default(),
                    s.detail,
                    s.wall_s
                ),
                (_, _, Some(at)) => {
                    println!("ended: file cut off at byte {at} (every complete chunk before it was read)")
                }
                _ => println!("ended: no stop event"),
            }
        }
        Command::Fields { logs, out, pdf, analysis } => {
            fields_command(&logs, &out, pdf, &analysis)?;
        }
        Command::Sweep { logs, out, analysis } => {
            let opts = analysis.options()?;
            let results = sweep::sweep(&logs, &opts)?;
            let mut rows = Vec::new();
            for r in &results {
                let p = shearcell_analyze::pdf::compute(r, &opts, &thetas(analysis.theta_c))?;
                let mut row = sweep::sweep_row(r);
                row.extend(shearcell_analyze::pdf::summary(&p, 0));
                rows.push(row);
            }
            let mut df = tables::frame_of(&rows)?;
            tables::write_both(&mut df, &out, "sweep")?;
            let table = sweep::print_table(&rows);
            let mut text = String::new();
            for r in &results {
                text += &tables::describe(r);
                text += "\n";
            }
            text += &table;
            std::fs::write(out.join("sweep.txt"), &text)?;
            print!("{table}");
            eprintln!("analyze: wrote {}/sweep.csv, sweep.parquet, sweep.txt", out.display());
        }
        Command::Figures { logs, tables, out, analysis } => {
            use shearcell_analyze::figure_data::FigureData;
            use shearcell_analyze::figures::{RunFigures, draw_all, draw_views};
            let mut files = Vec::new();
            if tables.is_empty() {
                let opts = analysis.options()?;
                let mut runs = Vec::new();
                for res in sweep::sweep(&logs, &opts)? {
                    let pdfs = shearcell_analyze::pdf::compute(&res, &opts, &thetas(analysis.theta_c))?;
                    let mut row = sweep::sweep_row(&res);
                    row.extend(shearcell_analyze::pdf::summary(&pdfs, 0));
                    runs.push(RunFigures { res, pdfs, row });
                }
                let data: Vec<FigureData> = runs.iter().map(FigureData::from_run).collect::<anyhow::Result<_>>()?;
                files.extend(draw_all(&data, &out)?);
                files.extend(draw_views(&runs, &out)?);
            } else {
                let mut data: Vec<FigureData> =
                    tables.iter().map(|d| FigureData::from_tables(d, None)).collect::<anyhow::Result<_>>()?;
                // As from logs: one run per mu_p, in increasing mu_p.
                data.sort_by(|a, b| a.mu.total_cmp(&b.mu));
                if let Some(w) = data.windows(2).find(|w| w[0].mu == w[1].mu) {
                    anyhow::bail!("--tables: two folders with mu_p = {} (one run per mu_p)", w[0].mu);
                }
                files.extend(draw_all(&data, &out)?);
            }
            eprintln!("analyze: wrote {} figure files to {}", files.len(), out.display());
        }
        Command::Rerun { logs, out, snapshots, color, strong, cutaway } => {
            if !(strong.is_finite() && strong >= 0.0) {
                anyhow::bail!("--strong {strong}: must be a non-negative f* threshold");
            }
            if !(cutaway > 0.0 && cutaway <= 360.0) {
                anyhow::bail!("--cutaway {cutaway}: must be in (0, 360] degrees");
            }
            rerun_command(&logs, &out, snapshots, color, strong, cutaway)?;
        }
        Command::Vtk { logs, out, snapshots } => {
            use std::io::IsTerminal;
            let opts = shearcell_analyze::vtk::VtkOptions { snapshots, progress: std::io::stderr().is_terminal() };
            let s = shearcell_analyze::vtk::write_run(&logs, &out, &opts)?;
            for note in &s.notes {
                eprintln!("analyze: {note}");
            }
            eprintln!("analyze: {}", s.describe(&out));
        }
        Command::Classify { logs, out, format, analysis } => {
            let format = match format {
                Some(FormatArg::Csv) => Format::Csv,
                Some(FormatArg::Parquet) => Format::Parquet,
                None => Format::from_path(&out)?,
            };
            let opts = analysis.options()?;
            let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
            let res = analyze_run_progress(&logs, &opts, progress)?;
            let s = shearcell_analyze::classify::write(&res, &opts, &thetas(analysis.theta_c), &out, format, progress)?;
            eprintln!(
                "analyze: wrote {} classified contacts from {} snapshots of the window {:.4}..{:.4} s ({} band bins) to {}",
                s.rows,
                s.snapshots,
                res.window.from_s,
                res.window.to_s,
                res.band.iter().filter(|b| **b).count(),
                out.display()
            );
        }
        Command::Export { log, what, snapshots, out, format } => {
            let format = match format {
                Some(FormatArg::Csv) => Format::Csv,
                Some(FormatArg::Parquet) => Format::Parquet,
                None => Format::from_path(&out)?,
            };
            let what = match what {
                WhatArg::Particles => What::Particles,
                WhatArg::Contacts => What::Contacts,
            };
            let s = export(&log, &out, what, snapshots, format)?;
            eprintln!("analyze: wrote {} rows from {} snapshots to {}", s.rows, s.snapshots, out.display());
        }
    }
    Ok(())
}
