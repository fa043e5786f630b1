//! One run (one log, or a log and its `sim resume` continuations) → time-averaged fields per
//! bin, the band fit per row and block standard errors.
//!
//! Two streaming passes over the logs, so memory is one snapshot plus the bins of each block:
//! 1. scene, events and the times of the snapshots (messages are not decoded): shear start,
//!    the diagnostics series for the steady-state window (`steady`);
//! 2. particle and contact snapshots of the window, paired by step, summed into the block
//!    they fall in (`cg`).

use std::collections::BTreeSet;
use std::path::PathBuf;

use anyhow::{Context, bail};
use shearcell_proto::{LogReader, Topic, v1};

use crate::band::{BandCriterion, ErfFit, fit_rows, in_band};
use crate::cg::{BinSums, Binning, Statics, Weighting, add_contacts, add_particles};
use crate::fields::{BinFields, FieldParams, compute};
use crate::grid::Grid;
use crate::steady::{DiagnosticSample, TransientSeries, block_of, describe_transient, transient_end};

/// What the user can choose; `None` means the documented default.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Radial and vertical bin widths [m]; default 2 mean particle diameters.
    pub dr_m: Option<f64>,
    pub dz_m: Option<f64>,
    /// Window bounds [s] overriding the MSER start and the last snapshot.
    pub from_time_s: Option<f64>,
    pub to_time_s: Option<f64>,
    /// Blocks for the standard errors.
    pub blocks: usize,
    /// Band criterion: half-width in units of W, minimum packing fraction, wall clearance [m]
    /// (default 1.5 mean diameters).
    pub band_width_factor: f64,
    pub band_min_packing: f64,
    pub wall_clearance_m: Option<f64>,
    /// Particles per snapshot for a bin to count as filled.
    pub min_particles: f64,
    /// How particle volumes are assigned to the bins.
    pub weighting: Weighting,
    /// The diagnostics series whose initial transients the window leaves out (default: all).
    pub transient: Vec<TransientSeries>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            dr_m: None,
            dz_m: None,
            from_time_s: None,
            to_time_s: None,
            blocks: 5,
            band_width_factor: 1.0,
            band_min_packing: 0.45,
            wall_clearance_m: None,
            min_particles: 1.0,
            weighting: Weighting::Centre,
            transient: TransientSeries::ALL.to_vec(),
        }
    }
}

/// What pass 1 found.
#[derive(Debug, Clone)]
pub struct RunIndex {
    pub logs: Vec<PathBuf>,
    pub scene: v1::Scene,
    pub mu: f64,
    pub shear_start_s: f64,
    /// Snapshots present in both the particle and the contact channel: (log time [ns], time [s]).
    pub snapshots: Vec<(u64, f64)>,
    /// The diagnostics events after shearing started, in time order.
    pub diagnostics: Vec<DiagnosticSample>,
    /// Energy audit after shearing started: (time [s], residual [J], |W_gravity| + |W_walls| +
    /// dissipated [J]), cumulative as logged.
    pub audit: Vec<(f64, f64, f64)>,
    /// Wall time of the logged runs [s] (sum of their RunStopped events).
    pub wall_s: f64,
    pub highest_centre_m: f64,
}

/// Steady-state window.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    pub from_s: f64,
    pub to_s: f64,
    /// How the start was chosen.
    pub criterion: String,
    pub snapshots: usize,
}

/// Result of one run.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub index: RunIndex,
    pub grid: Grid,
    pub params: FieldParams,
    pub criterion: BandCriterion,
    pub window: Window,
    /// How particle volumes were assigned to the bins.
    pub weighting: Weighting,
    /// Fields of the whole window, and of each block.
    pub fields: Vec<BinFields>,
    pub blocks: Vec<Vec<BinFields>>,
    pub fits: Vec<Option<ErfFit>>,
    pub block_fits: Vec<Vec<Option<ErfFit>>>,
    /// Band mask from the whole window's fit (used for the blocks too).
    pub band: Vec<bool>,
    /// Contacts and particle snapshots read.
    pub contacts_read: u64,
}

/// μ_p of the shearing phase (the branch's `contact.mu`).
pub fn scene_mu(scene: &v1::Scene) -> f64 {
    match &scene.split_bottom {
        Some(sb) => sb.mu_shear,
        None => scene.contact.as_ref().map_or(0.0, |c| c.mu),
    }
}

/// The logs of one run (a log and its `sim resume` continuations, given in any order) with
/// their scenes, sorted by the checkpoint time each starts from; at least one.
pub fn run_parts(logs: &[PathBuf]) -> anyhow::Result<Vec<(f64, PathBuf, v1::Scene)>> {
    if logs.is_empty() {
        bail!("no log given");
    }
    let mut scenes = Vec::new();
    for log in logs {
        let mut r = LogReader::open(log)?.with_topics(&[Topic::Scene]);
        let m =
            r.next_message()?.with_context(|| format!("{}: no /scene message: not a shearcell log", log.display()))?;
        let s: v1::Scene = r.decode(&m)?;
        scenes.push((s.parent_checkpoint_time_s, log.clone(), s));
    }
    scenes.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(scenes)
}

/// Pass 1 over the logs of one run (given in any order; sorted by the time they start from).
pub fn index_run(logs: &[PathBuf]) -> anyhow::Result<RunIndex> {
    let scenes = run_parts(logs)?;
    let scene = scenes[0].2.clone();
    let mu = scene_mu(&scene);
    for (_, log, s) in &scenes {
        if s.dt_s != scene.dt_s {
            bail!(
                "{}: dt = {} s but {} has dt = {} s: not parts of one run",
                log.display(),
                s.dt_s,
                scenes[0].1.display(),
                scene.dt_s
            );
        }
        if scene_mu(s) != mu {
            bail!(
                "{}: μ_p = {} but {} has μ_p = {mu}: not parts of one run",
                log.display(),
                scene_mu(s),
                scenes[0].1.display()
            );
        }
    }
    if scene.split_bottom.is_none() {
        bail!("{}: the scene has no [split_bottom] cell; the field analysis needs one", scenes[0].1.display());
    }
    let (mut shear_start, mut diag, mut audit, mut wall_s) = (None, Vec::new(), Vec::new(), 0.0);
    let (mut p_steps, mut c_steps) = (BTreeSet::new(), BTreeSet::new());
    let mut times = std::collections::BTreeMap::new();
    let mut highest = f64::NEG_INFINITY;
    for (_, log, _) in &scenes {
        let mut r = LogReader::open(log)?.with_topics(&[Topic::Events, Topic::Particles, Topic::Contacts]);
        let mut first_particles = true;
        while let Some(m) = r.next_message()? {
            let t = m.log_time_ns as f64 * 1e-9;
            match m.topic {
                Topic::Events => {
                    let e: v1::Event = r.decode(&m)?;
                    match e.kind {
                        Some(v1::event::Kind::RotationStarted(_)) => shear_start = Some(e.time_s),
                        Some(v1::event::Kind::Diagnostics(d)) => {
                            diag.push(DiagnosticSample {
                                t_s: e.time_s,
                                kinetic_j: d.kinetic_translational_j + d.kinetic_rotational_j,
                                contacts: d.contacts as f64,
                                elastic_j: d.elastic_normal_j + d.elastic_tangential_j,
                                work_walls_j: d.work_walls_j,
                            });
                            let flows = d.work_gravity_j.abs() + d.work_walls_j.abs() + d.dissipated_j;
                            audit.push((e.time_s, d.residual_j, flows));
                        }
                        Some(v1::event::Kind::RunStopped(s)) => wall_s += s.wall_s,
                        _ => {}
                    }
                }
                Topic::Particles => {
                    if first_particles {
                        // The fill height, from the first snapshot of each log.
                        let s: v1::ParticleStates = r.decode(&m)?;
                        highest = s.position_m.chunks_exact(3).map(|p| p[2]).fold(highest, f64::max);
                        first_particles = false;
                    }
                    p_steps.insert(m.log_time_ns);
                    times.insert(m.log_time_ns, t);
                }
                Topic::Contacts => {
                    c_steps.insert(m.log_time_ns);
                }
                _ => {}
            }
        }
    }
    let shear_start_s = match shear_start {
        Some(t) => t,
        None => {
            let t = scenes[0].2.parent_checkpoint_time_s;
            eprintln!(
                "analyze: {}: no RotationStarted event (a continuation?); taking shearing to start at its parent checkpoint, t = {t} s",
                scenes[0].1.display()
            );
            t
        }
    };
    let snapshots: Vec<(u64, f64)> =
        p_steps.intersection(&c_steps).map(|s| (*s, times[s])).filter(|&(_, t)| t > shear_start_s - 1e-9).collect();
    diag.retain(|d| d.t_s > shear_start_s - 1e-9);
    diag.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    diag.dedup_by(|a, b| (a.t_s - b.t_s).abs() < 1e-12);
    audit.retain(|d| d.0 > shear_start_s - 1e-9);
    audit.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(RunIndex {
        logs: scenes.into_iter().map(|(_, l, _)| l).collect(),
        scene,
        mu,
        shear_start_s,
        snapshots,
        diagnostics: diag,
        audit,
        wall_s,
        highest_centre_m: highest,
    })
}

/// The steady window from MSER on the diagnostics, or the user's bounds.
pub fn choose_window(index: &RunIndex, opts: &Options) -> anyhow::Result<Window> {
    let Some(&(_, last)) = index.snapshots.last() else {
        bail!(
            "{}: no particle and contact snapshots of the same step after shearing starts (the analysis pairs them; \
             logs written before the output schedule aligned contacts with states need output.contacts_every to be \
             a multiple of output.states_every and a rerun)",
            index.logs[0].display()
        );
    };
    let (from, criterion) = match (opts.from_time_s, transient_end(&index.diagnostics, &opts.transient)) {
        (Some(t), _) => (t, "user bounds (--from-time)".to_string()),
        (None, Some((cut, set_by))) => {
            let t = index.diagnostics.get(cut).map_or(index.shear_start_s, |d| d.t_s);
            (t, describe_transient(&opts.transient, set_by))
        }
        (None, None) => bail!("no series to judge the transient on: give --transient-series or --from-time"),
    };
    let to = opts.to_time_s.unwrap_or(last);
    let n = index.snapshots.iter().filter(|s| s.1 >= from - 1e-9 && s.1 <= to + 1e-9).count();
    if n == 0 {
        bail!("{}: no snapshot in the window {from} s .. {to} s", index.logs[0].display());
    }
    Ok(Window { from_s: from, to_s: to, criterion, snapshots: n })
}

/// Grid, field parameters and band criterion of a run.
pub fn setup(index: &RunIndex, opts: &Options) -> anyhow::Result<(Grid, FieldParams, BandCriterion, Statics)> {
    let scene = &index.scene;
    let sb = scene.split_bottom.as_ref().expect("checked by index_run");
    let statics = Statics::from_scene(scene).map_err(|e| anyhow::anyhow!("{}: {e}", index.logs[0].display()))?;
    let free: Vec<f64> = statics
        .radius_m
        .iter()
        .zip(&statics.glued)
        .zip(&statics.known)
        .filter(|((_, g), k)| !**g && **k)
        .map(|((r, _), _)| *r)
        .collect();
    if free.is_empty() {
        bail!("{}: no free particles in the scene", index.logs[0].display());
    }
    let d_mean = 2.0 * free.iter().sum::<f64>() / free.len() as f64;
    let a_max = free.iter().copied().fold(0.0, f64::max);
    let dr = opts.dr_m.unwrap_or(2.0 * d_mean);
    let dz = opts.dz_m.unwrap_or(2.0 * d_mean);
    let z_top = index.highest_centre_m + a_max;
    let grid = Grid::covering(sb.r_inner_m, sb.r_outer_m, 0.0, z_top, dr, dz, sb.sector_deg)
        .map_err(|e| anyhow::anyhow!("bins: {e}"))?;
    let params = FieldParams {
        omega_drive_rad_per_s: Some(2.0 * std::f64::consts::PI * sb.rotation_hz),
        d_mean_m: d_mean,
        density_kg_per_m3: scene.density_kg_per_m3,
        min_particles: opts.min_particles,
    };
    let criterion = BandCriterion {
        width_factor: opts.band_width_factor,
        min_packing: opts.band_min_packing,
        wall_clearance_m: opts.wall_clearance_m.unwrap_or(1.5 * d_mean),
        r_inner_m: sb.r_inner_m,
        r_outer_m: sb.r_outer_m,
        z_bottom_m: 0.0,
    };
    Ok((grid, params, criterion, statics))
}

/// Calls `visit(block, states, contacts)` for every snapshot of the window, in time order,
/// each step once even where continuation logs overlap.
pub fn for_each_snapshot(
    index: &RunIndex,
    window: &Window,
    blocks: usize,
    mut visit: impl FnMut(usize, &v1::ParticleStates, &v1::Contacts) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let mut done = 0u64;
    let mut last_step: Option<u64> = None;
    let inside = |t: f64| t >= window.from_s - 1e-9 && t <= window.to_s + 1e-9;
    for log in &index.logs {
        let mut r = LogReader::open(log)?.with_topics(&[Topic::Particles, Topic::Contacts]);
        let (mut states, mut contacts): (Option<v1::ParticleStates>, Option<v1::Contacts>) = (None, None);
        while let Some(m) = r.next_message()? {
            let t = m.log_time_ns as f64 * 1e-9;
            if !inside(t) || last_step.is_some_and(|s| m.log_time_ns <= s) {
                continue;
            }
            match m.topic {
                Topic::Particles => states = Some(r.decode(&m)?),
                Topic::Contacts => contacts = Some(r.decode(&m)?),
                _ => continue,
            }
            if let (Some(s), Some(c)) = (&states, &contacts)
                && s.step == c.step
            {
                let block = block_of(s.time_s, window.from_s, window.to_s, blocks);
                visit(block, s, c).with_context(|| format!("{}", log.display()))?;
                last_step = Some(m.log_time_ns);
                done += 1;
                states = None;
                contacts = None;
            }
        }
    }
    if done == 0 {
        bail!("{}: no paired particle/contact snapshot in the window", index.logs[0].display());
    }
    Ok(())
}

/// A spinner on stderr while a pass of unknown length runs (`show`: stderr is a terminal;
/// otherwise hidden, and nothing is printed).
pub fn progress_spinner(show: bool, message: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(message.to_string());
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    spinner
}

/// A bar on stderr over the `len` snapshots of a pass, labelled `what` (`show`: stderr is a
/// terminal; otherwise hidden, and nothing is printed).
pub fn progress_bar(show: bool, len: u64, what: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(
        "{prefix} [{bar:30}] {pos}/{len} snapshots, elapsed {elapsed_precise}, left {eta_precise}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_prefix(what.to_string());
    bar
}

/// The whole analysis of one run.
pub fn analyze_run(logs: &[PathBuf], opts: &Options) -> anyhow::Result<RunResult> {
    analyze_run_progress(logs, opts, false)
}

/// [`analyze_run`], with a spinner over the first pass and a bar over the snapshots of the
/// second on stderr where `progress` is set (the `analyze` command sets it when stderr is a
/// terminal). The result is the same.
pub fn analyze_run_progress(logs: &[PathBuf], opts: &Options, progress: bool) -> anyhow::Result<RunResult> {
    if opts.blocks == 0 {
        bail!("--blocks must be at least 1");
    }
    let spinner = progress_spinner(progress, "fields: pass 1 of 2, reading the events and snapshot times");
    let index = index_run(logs);
    spinner.finish_and_clear();
    let index = index?;
    let window = choose_window(&index, opts)?;
    let (grid, params, criterion, statics) = setup(&index, opts)?;
    let nb = opts.blocks.min(window.snapshots);
    let mut sums = vec![vec![BinSums::default(); grid.len()]; nb];
    let mut counts = vec![0usize; nb];
    let mut contacts_read = 0u64;
    let bar = progress_bar(progress, window.snapshots as u64, "fields: pass 2 of 2");
    let mut binning = Binning::new(opts.weighting);
    let pass = for_each_snapshot(&index, &window, nb, |b, s, c| {
        binning.begin_snapshot(&statics);
        add_particles(&grid, &statics, s, &mut sums[b], &mut binning).map_err(anyhow::Error::msg)?;
        contacts_read +=
            add_contacts(&grid, &statics, c, &mut sums[b], &mut binning).map_err(anyhow::Error::msg)? as u64;
        counts[b] += 1;
        bar.inc(1);
        Ok(())
    });
    bar.finish_and_clear();
    pass?;
    let mut total = vec![BinSums::default(); grid.len()];
    for block in &sums {
        for (t, s) in total.iter_mut().zip(block) {
            t.add(s);
        }
    }
    let n_total: usize = counts.iter().sum();
    let fields = compute(&grid, &total, n_total, &params);
    let fits = fit_rows(&grid, &fields);
    let band: Vec<bool> = fields.iter().map(|f| in_band(f, fits[grid.ik(f.bin).1].as_ref(), &criterion)).collect();
    let blocks: Vec<Vec<BinFields>> =
        sums.iter().zip(&counts).filter(|(_, n)| **n > 0).map(|(s, n)| compute(&grid, s, *n, &params)).collect();
    let block_fits = blocks.iter().map(|f| fit_rows(&grid, f)).collect();
    let window = Window { snapshots: n_total, ..window };
    Ok(RunResult {
        index,
        grid,
        params,
        criterion,
        window,
        weighting: opts.weighting,
        fields,
        blocks,
        fits,
        block_fits,
        band,
        contacts_read,
    })
}

/// Volume-weighted mean of `q` over the band bins (finite values only).
pub fn band_mean(fields: &[BinFields], band: &[bool], q: impl Fn(&BinFields) -> f64) -> f64 {
    let (mut s, mut w) = (0.0, 0.0);
    for (f, &b) in fields.iter().zip(band) {
        let v = q(f);
        if b && v.is_finite() {
            s += f.volume_m3 * v;
            w += f.volume_m3;
        }
    }
    if w > 0.0 { s / w } else { f64::NAN }
}

/// The highest row with a valid fit whose band bins exist: the "surface" band position.
pub fn surface_row(result: &RunResult) -> Option<usize> {
    (0..result.grid.nz).rev().find(|&k| {
        result.fits[k].is_some()
            && (0..result.grid.nr)
                .any(|i| result.fields[k * result.grid.nr + i].packing_fraction >= result.criterion.min_packing)
    })
}

/// Energy-audit residual of the shearing phase relative to the energy that flowed (work of
/// gravity and walls, dissipation), between the first and last diagnostics after shear start.
pub fn audit_residual(index: &RunIndex) -> f64 {
    match (index.audit.first(), index.audit.last()) {
        (Some(a), Some(b)) if b.2 > a.2 => (b.1 - a.1).abs() / (b.2 - a.2),
        _ => f64::NAN,
    }
}
