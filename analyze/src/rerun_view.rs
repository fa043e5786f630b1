//! `analyze rerun` (cargo feature `rerun`): a log as an offline Rerun recording (.rrd) of the
//! shear band, with the viewer blueprint embedded.
//!
//! Entities (`ENTITY_PATHS`, also listed in `viewer-configs/entity-paths.txt`):
//! - `cell/particles/free`: free particles as 3D points with their radii, coloured by ω/Ω of
//!   each particle (v_φ / r / Ω) or by the shear rate γ̇ of its bin (`--color shear-rate`);
//! - `cell/particles/glued`: the glued wall particles, grey;
//! - `cell/cutaway`: the free particles of a thin wedge in the middle of the sector (the r–z
//!   cross-section of the band seen in 3D);
//! - `cell/forces/strong`: the strong force network, a segment between the centres of every
//!   particle pair with f* = |f_n|/⟨|f_n|⟩ above the threshold, coloured and thickened by f*;
//! - `cell/walls`: outlines of the cylinders, the split and the sector faces, and (blue) the
//!   middle plane of the cut-away wedge (static);
//! - `maps/omega_over_Omega`, `maps/shear_rate`: the (r, z) maps of the time-averaged fields as
//!   images, one pixel per bin, r to the right and z up, up to the highest filled row, empty
//!   bins transparent (static).
//!
//! The timeline `sim_time` is the simulation time in seconds.
//!
//! The embedded blueprint (`blueprint_messages`) is the layout of `viewer-configs/shearcell.rbl`
//! with the cameras set from this run's cell: the 3D views look at the whole sector (the cell
//! from outside its φ = 0 face and above, the cut-away wedge square on), the panels beside the
//! views are collapsed, and the time panel follows the data, so the viewer opens at the last
//! snapshot (the end of the steady window) instead of at the start of shearing.

use std::path::Path;

use anyhow::Context;
use rerun::blueprint::components::{BackgroundKind, Eye3DKind, PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial2DView,
    Spatial3DView, TimePanel, Vertical,
};
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::{Background, EyeControls3D, LineGrid3D};
use rerun::external::re_sdk_types::datatypes::Vec3D;
use rerun::log::LogMsg;
use shearcell_proto::v1;

use crate::analysis::{Options, RunResult, Window, analyze_run_progress, for_each_snapshot, progress_bar, setup};
use crate::cg::{contact_items, f_star, mean_normal_force};
use crate::export::Selection;

pub const TIMELINE: &str = "sim_time";
pub const FREE: &str = "cell/particles/free";
pub const GLUED: &str = "cell/particles/glued";
pub const CUTAWAY: &str = "cell/cutaway";
pub const STRONG: &str = "cell/forces/strong";
pub const WALLS: &str = "cell/walls";
pub const MAP_OMEGA: &str = "maps/omega_over_Omega";
pub const MAP_SHEAR: &str = "maps/shear_rate";
pub const ENTITY_PATHS: [&str; 7] = [FREE, GLUED, CUTAWAY, STRONG, WALLS, MAP_OMEGA, MAP_SHEAR];

/// The application id of the recordings (a blueprint file applies to recordings of its id).
pub const APPLICATION: &str = "shearcell";

/// Background of every view: light grey, on which the dark end of viridis, the grey walls and
/// the red strong network all show.
const BACKGROUND: [u8; 3] = [236, 236, 236];
const WALL_GREY: [u8; 3] = [150, 150, 150];
const CUT_PLANE_BLUE: [u8; 3] = [60, 110, 200];
const GLUED_GREY: [u8; 3] = [120, 120, 120];

/// What colours the free particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorBy {
    Omega,
    ShearRate,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RerunOptions {
    pub snapshots: Selection,
    pub color: ColorBy,
    /// Strong-network threshold on f*.
    pub strong_threshold: f64,
    /// Full opening angle of the cut-away wedge [deg].
    pub cutaway_deg: f64,
    /// Progress bars on stderr (the command sets this when stderr is a terminal).
    pub progress: bool,
}

/// What was written (for messages and tests).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RerunSummary {
    pub snapshots: usize,
    pub points: usize,
    pub segments: usize,
}

fn viridis(x: f64) -> rerun::Color {
    let [r, g, b] = crate::colormap::viridis(x);
    rerun::Color::from_rgb(r, g, b)
}

fn rgb([r, g, b]: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(r, g, b)
}

/// Colour of a strong contact: orange at the threshold, red, dark red from 3 above it (a
/// yellow-orange-red ramp, which reads on the light background and differs from viridis).
pub fn strong_colour(f_star: f64, threshold: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 3] = [[253.0, 141.0, 60.0], [227.0, 26.0, 28.0], [128.0, 0.0, 38.0]];
    let t = ((f_star - threshold) / 3.0).clamp(0.0, 1.0);
    let t = if t.is_finite() { t } else { 0.0 };
    let (a, b, u) = if t <= 0.5 { (STOPS[0], STOPS[1], 2.0 * t) } else { (STOPS[1], STOPS[2], 2.0 * t - 1.0) };
    std::array::from_fn(|i| (a[i] + u * (b[i] - a[i])).round() as u8)
}

/// Half-width of a strong contact's line in UI points (so that it stays visible at any zoom):
/// 0.6 at the threshold, growing to 2.1 at 3 above it.
pub fn strong_radius_points(f_star: f64, threshold: f64) -> f32 {
    (0.6 + 0.5 * (f_star - threshold).clamp(0.0, 3.0)) as f32
}

/// The cell as the cameras and view titles see it.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub r_inner_m: f64,
    pub r_outer_m: f64,
    /// Opening angle of the sector [rad] (2π: a full ring).
    pub sector_rad: f64,
    /// Top of the packing [m] (of the highest filled row of bins).
    pub top_m: f64,
    /// Full opening angle of the cut-away wedge [rad].
    pub cutaway_rad: f64,
    pub strong_threshold: f64,
    pub color: ColorBy,
    /// Largest time-averaged shear rate of a bin [1/s] (the top of the shear-rate colours).
    pub max_rate_per_s: f64,
}

/// A camera: where the eye is and what it looks at (z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eye {
    pub position: [f64; 3],
    pub target: [f64; 3],
}

fn add(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

impl Layout {
    fn full_ring(&self) -> bool {
        self.sector_rad >= 2.0 * std::f64::consts::PI - 1e-9
    }

    /// Axis-aligned bounds of the cell (the sector between the cylinders, bottom to top).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let (mut lo, mut hi) =
            ([f64::INFINITY, f64::INFINITY, 0.0], [f64::NEG_INFINITY, f64::NEG_INFINITY, self.top_m]);
        for k in 0..=128 {
            let a = self.sector_rad * k as f64 / 128.0;
            for r in [self.r_inner_m, self.r_outer_m] {
                let (x, y) = (r * a.cos(), r * a.sin());
                lo = [lo[0].min(x), lo[1].min(y), 0.0];
                hi = [hi[0].max(x), hi[1].max(y), self.top_m];
            }
        }
        (lo, hi)
    }

    fn centre_and_diagonal(&self) -> ([f64; 3], f64) {
        let (lo, hi) = self.bounds();
        let d = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.4 * self.top_m];
        (c, (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
    }

    /// The 3D view of the whole cell: from outside the φ = 0 face (the sector lies towards +y),
    /// a little to +x and above, so that the face's (r, z) section of the band, the top
    /// surface and the outer wall show; a full ring from the side and above.
    pub fn cell_eye(&self) -> Eye {
        let (c, diag) = self.centre_and_diagonal();
        let dir = if self.full_ring() { [0.0, -1.0, 0.9] } else { [0.3, -1.0, 0.6] };
        Eye { position: add(c, unit(dir), 0.92 * diag), target: c }
    }

    /// The strong network: as the cell, from higher up, so that the network inside shows
    /// through the gaps between its lines.
    pub fn strong_eye(&self) -> Eye {
        let (c, diag) = self.centre_and_diagonal();
        let dir = if self.full_ring() { [0.0, -1.0, 1.4] } else { [0.3, -1.0, 1.2] };
        Eye { position: add(c, unit(dir), 0.96 * diag), target: c }
    }

    /// The cut-away wedge square on: the eye on the normal of the wedge's middle plane, on the
    /// side of smaller φ, a little above mid-height.
    pub fn cutaway_eye(&self) -> Eye {
        let mid = self.mid_angle();
        let rm = 0.5 * (self.r_inner_m + self.r_outer_m);
        let target = [rm * mid.cos(), rm * mid.sin(), 0.5 * self.top_m];
        let normal = [mid.sin(), -mid.cos(), 0.0];
        let position =
            add(add(target, normal, 0.95 * (self.r_outer_m - self.r_inner_m)), [0.0, 0.0, 1.0], 0.2 * self.top_m);
        Eye { position, target }
    }

    /// Azimuth of the cut-away wedge's middle [rad].
    pub fn mid_angle(&self) -> f64 {
        if self.full_ring() { 0.0 } else { 0.5 * self.sector_rad }
    }

    fn titles(&self) -> [String; 5] {
        let cell = match self.color {
            ColorBy::Omega => "cell: particles by ω/Ω, 0 purple (static) → 1 yellow (rotating)".to_string(),
            ColorBy::ShearRate => format!(
                "cell: particles by the shear rate of their bin, 0 purple → {:.3} 1/s yellow",
                self.max_rate_per_s
            ),
        };
        let cut = format!(
            "cut-away: the {:.0}° wedge at φ = {:.0}°, the band's (r, z) section; blue: its plane",
            self.cutaway_rad.to_degrees(),
            self.mid_angle().to_degrees()
        );
        let t = self.strong_threshold;
        let strong = format!("strong network f* > {t}: orange → dark red, thicker, up to f* = {}", t + 3.0);
        let omega = "ω/Ω of the (r, z) bins: 0 purple → 1 yellow; r →, z ↑".to_string();
        let shear = format!("shear rate of the (r, z) bins: 0 → {:.3} 1/s; r →, z ↑", self.max_rate_per_s);
        [cell, cut, strong, omega, shear]
    }
}

fn vec3(v: [f64; 3]) -> Vec3D {
    Vec3D([v[0] as f32, v[1] as f32, v[2] as f32])
}

fn eye_controls(e: Eye) -> EyeControls3D {
    EyeControls3D::new()
        .with_kind(Eye3DKind::Orbital)
        .with_position(vec3(e.position))
        .with_look_target(vec3(e.target))
        .with_eye_up(vec3([0.0, 0.0, 1.0]))
}

fn blueprint_path(view: &ContainerLike) -> String {
    match view {
        ContainerLike::View(v) => v.blueprint_path().to_string(),
        _ => unreachable!("only views are asked for their path"),
    }
}

/// The embedded blueprint as log messages of its own blueprint store, and the command that
/// activates it. Layout: on the left the cell in 3D (free and glued particles, walls) above
/// the two (r, z) maps side by side; on the right the cut-away wedge above the strong network.
/// The views' cameras, backgrounds and grids are view properties, which the SDK's blueprint
/// builder of 0.36 does not set for 2D and 3D views: they are logged into the same store.
pub fn blueprint_messages(layout: &Layout) -> anyhow::Result<(Vec<LogMsg>, BlueprintActivationCommand)> {
    let [t_cell, t_cut, t_strong, t_omega, t_shear] = layout.titles();
    let cell: ContainerLike = Spatial3DView::new(t_cell)
        .with_origin("/cell")
        .with_contents(["/cell/particles/**".to_string(), format!("/{WALLS}/**")])
        .into();
    let cut: ContainerLike = Spatial3DView::new(t_cut)
        .with_origin("/cell")
        .with_contents([format!("/{CUTAWAY}/**"), format!("/{WALLS}/**")])
        .into();
    let strong: ContainerLike = Spatial3DView::new(t_strong)
        .with_origin("/cell")
        .with_contents([format!("/{STRONG}/**"), format!("/{WALLS}/**")])
        .into();
    let omega: ContainerLike = Spatial2DView::new(t_omega).with_origin(format!("/{MAP_OMEGA}")).into();
    let shear: ContainerLike = Spatial2DView::new(t_shear).with_origin(format!("/{MAP_SHEAR}")).into();
    let eyes = [
        (blueprint_path(&cell), layout.cell_eye()),
        (blueprint_path(&cut), layout.cutaway_eye()),
        (blueprint_path(&strong), layout.strong_eye()),
    ];
    let flat = [blueprint_path(&omega), blueprint_path(&shear)];
    let left = Vertical::new([cell, Horizontal::new([omega, shear]).into()]).with_row_shares([2.0, 1.0]);
    let right = Vertical::new([cut, strong]);
    let bp = Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([3.0, 2.0]))
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_state(PanelState::Collapsed)
                .with_timeline(TIMELINE)
                .with_play_state(PlayState::Following),
        );
    // The SDK's messages of the layout, taken from a recording held in memory.
    let (tmp, storage) = rerun::RecordingStreamBuilder::new(APPLICATION).memory()?;
    bp.send(&tmp, BlueprintActivation { make_active: true, make_default: true })?;
    let mut msgs = Vec::new();
    let mut activation = None;
    let mut store_info = false;
    for m in storage.take() {
        match m {
            LogMsg::BlueprintActivationCommand(cmd) => activation = Some(cmd),
            // The store's description once (the SDK's memory sink repeats it).
            LogMsg::SetStoreInfo(_) if store_info => {}
            m if m.store_id().is_blueprint() => {
                store_info |= matches!(m, LogMsg::SetStoreInfo(_));
                msgs.push(m);
            }
            _ => {}
        }
    }
    let activation = activation.context("the rerun SDK sent no blueprint activation")?;
    // The view properties, into the same blueprint store.
    let (props, storage) = rerun::RecordingStreamBuilder::new(APPLICATION)
        .recording_id(activation.blueprint_id.recording_id().clone())
        .blueprint()
        .memory()?;
    props.set_time_sequence("blueprint", 0);
    let background = Background::new(BackgroundKind::SolidColor).with_color(rgb(BACKGROUND));
    for (path, eye) in eyes {
        props.log(format!("{path}/EyeControls3D"), &eye_controls(eye))?;
        props.log(format!("{path}/Background"), &background)?;
        props.log(format!("{path}/LineGrid3D"), &LineGrid3D::new().with_visible(false))?;
    }
    for path in flat {
        props.log(format!("{path}/Background"), &background)?;
    }
    msgs.extend(storage.take().into_iter().filter(|m| !matches!(m, LogMsg::SetStoreInfo(_))));
    Ok((msgs, activation))
}

/// Pixels (RGBA, top row first) of an (r, z) map of `values` (one per bin, row-major from the
/// bottom row, `nr` per row): viridis of `value / scale`, transparent where a bin is not
/// filled or its value is not finite, and only the rows up to the highest one with a filled
/// bin (all rows if none is filled). Returns the pixels and the number of rows kept.
pub fn map_pixels(nr: usize, values: &[f64], filled: &[bool], scale: f64) -> (Vec<u8>, usize) {
    let nz = values.len() / nr.max(1);
    let rows = (0..nz).filter(|&row| (0..nr).any(|i| filled[row * nr + i])).max().map_or(nz, |r| r + 1);
    let mut bytes = Vec::with_capacity(4 * nr * rows);
    for row in (0..rows).rev() {
        for i in 0..nr {
            let (v, f) = (values[row * nr + i], filled[row * nr + i]);
            if f && v.is_finite() {
                let [r, g, b] = crate::colormap::viridis(if scale > 0.0 { v / scale } else { 0.0 });
                bytes.extend([r, g, b, 255]);
            } else {
                bytes.extend([0, 0, 0, 0]);
            }
        }
    }
    (bytes, rows)
}

fn map_image(res: &RunResult, q: impl Fn(&crate::fields::BinFields) -> f64, scale: f64) -> rerun::Image {
    let g = &res.grid;
    let values: Vec<f64> = res.fields.iter().map(&q).collect();
    let filled: Vec<bool> = res.fields.iter().map(|f| f.filled).collect();
    let (bytes, rows) = map_pixels(g.nr, &values, &filled, scale);
    rerun::Image::from_rgba32(bytes, [g.nr as u32, rows as u32])
}

/// Height [m] of the top of the highest row of bins with a filled bin (the packing's top as
/// the time-averaged fields see it); the whole grid where none is filled.
fn packing_top(res: &RunResult) -> f64 {
    let g = &res.grid;
    let filled: Vec<bool> = res.fields.iter().map(|f| f.filled).collect();
    let (_, rows) = map_pixels(g.nr, &vec![0.0; filled.len()], &filled, 1.0);
    g.z0 + rows as f64 * g.dz
}

/// The static outlines: the cylinders (bottom and top arcs), the split, the sector faces, and
/// the middle plane of the cut-away wedge; with one colour per strip.
fn wall_outlines(scene: &v1::Scene, top: f64, mid: f64) -> (Vec<Vec<[f32; 3]>>, Vec<rerun::Color>) {
    let Some(sb) = &scene.split_bottom else { return (Vec::new(), Vec::new()) };
    let sector = sb.sector_deg.to_radians();
    let arc = |r: f64, z: f64| -> Vec<[f32; 3]> {
        (0..=64)
            .map(|k| sector * k as f64 / 64.0)
            .map(|a| [(r * a.cos()) as f32, (r * a.sin()) as f32, z as f32])
            .collect()
    };
    let face = |a: f64| {
        let (c, s) = (a.cos(), a.sin());
        let p = |r: f64, z: f64| [(r * c) as f32, (r * s) as f32, z as f32];
        vec![
            p(sb.r_inner_m, 0.0),
            p(sb.r_outer_m, 0.0),
            p(sb.r_outer_m, top),
            p(sb.r_inner_m, top),
            p(sb.r_inner_m, 0.0),
        ]
    };
    let mut strips = Vec::new();
    for r in [sb.r_inner_m, sb.r_outer_m] {
        strips.push(arc(r, 0.0));
        strips.push(arc(r, top));
    }
    strips.push(arc(sb.r_split_m, 0.0));
    if sb.sector_deg < 360.0 {
        for a in [0.0, sector] {
            strips.push(face(a));
        }
    }
    let mut colours = vec![rgb(WALL_GREY); strips.len()];
    strips.push(face(mid));
    colours.push(rgb(CUT_PLANE_BLUE));
    (strips, colours)
}

/// Writes the recording of `logs` (one run) to `out`.
pub fn write_recording(logs: &[std::path::PathBuf], out: &Path, opts: &RerunOptions) -> anyhow::Result<RerunSummary> {
    let analysis = Options::default();
    let res = analyze_run_progress(logs, &analysis, opts.progress)?;
    let index = &res.index;
    let (grid, params, _, statics) = setup(index, &analysis)?;
    let omega_drive = params.omega_drive_rad_per_s.unwrap_or(f64::NAN);
    let sb = index.scene.split_bottom.unwrap_or_default();
    let top = packing_top(&res);
    let max_rate = res.fields.iter().map(|f| f.gamma_dot_per_s).filter(|x| x.is_finite()).fold(0.0, f64::max);
    let layout = Layout {
        r_inner_m: sb.r_inner_m,
        r_outer_m: sb.r_outer_m,
        sector_rad: sb.sector_deg.to_radians(),
        top_m: top,
        cutaway_rad: opts.cutaway_deg.to_radians(),
        strong_threshold: opts.strong_threshold,
        color: opts.color,
        max_rate_per_s: max_rate,
    };
    let rec = rerun::RecordingStreamBuilder::new(APPLICATION)
        .save(out)
        .with_context(|| format!("cannot create {}", out.display()))?;
    let (blueprint, activation) = blueprint_messages(&layout)?;
    rec.send_blueprint(blueprint, activation);
    // The static parts first, so that every frame the viewer shows has them.
    let (strips, colours) = wall_outlines(&index.scene, top, layout.mid_angle());
    rec.log_static(WALLS, &rerun::LineStrips3D::new(strips).with_colors(colours))?;
    rec.log_static(MAP_OMEGA, &map_image(&res, |f| f.omega_over_drive, 1.0))?;
    rec.log_static(MAP_SHEAR, &map_image(&res, |f| f.gamma_dot_per_s, max_rate))?;
    // Snapshots to draw.
    let times: Vec<f64> = {
        let mut all = Vec::new();
        for log in &index.logs {
            let mut rd = shearcell_proto::LogReader::open(log)?.with_topics(&[shearcell_proto::Topic::Contacts]);
            while let Some(m) = rd.next_message()? {
                all.push(m.log_time_ns as f64 * 1e-9);
            }
        }
        all
    };
    let (first, last) = match (times.first(), times.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => anyhow::bail!("{}: no contact snapshots", index.logs[0].display()),
    };
    let (from, to) = match opts.snapshots {
        Selection::All => (first, last),
        Selection::First => (first, first),
        Selection::Last => (last, last),
        Selection::Range(a, b) => (a, b),
    };
    let window = Window { from_s: from, to_s: to, criterion: "rerun selection".to_string(), snapshots: 0 };
    let mid = layout.mid_angle();
    let half_cut = 0.5 * opts.cutaway_deg.to_radians();
    let chosen = times.iter().filter(|t| **t >= from - 1e-9 && **t <= to + 1e-9).count();
    let bar = progress_bar(opts.progress, chosen as u64, "rerun: writing");
    let mut summary = RerunSummary::default();
    let pass = for_each_snapshot(index, &window, 1, |_, s, c| {
        rec.set_duration_secs(TIMELINE, s.time_s);
        let (mut free, mut free_r, mut free_c) = (Vec::new(), Vec::new(), Vec::new());
        let (mut glued, mut glued_r) = (Vec::new(), Vec::new());
        let (mut cut, mut cut_r, mut cut_c) = (Vec::new(), Vec::new(), Vec::new());
        for (k, &id) in s.id.iter().enumerate() {
            let id = id as usize;
            let p = [s.position_m[3 * k], s.position_m[3 * k + 1], s.position_m[3 * k + 2]];
            let v = [s.velocity_m_per_s[3 * k], s.velocity_m_per_s[3 * k + 1]];
            let pf = [p[0] as f32, p[1] as f32, p[2] as f32];
            let a = statics.radius_m.get(id).copied().unwrap_or(0.0) as f32;
            if statics.glued.get(id).copied().unwrap_or(false) {
                glued.push(pf);
                glued_r.push(a);
                continue;
            }
            let r = p[0].hypot(p[1]);
            let value = match opts.color {
                ColorBy::Omega => {
                    if r > 0.0 {
                        (-p[1] * v[0] + p[0] * v[1]) / (r * r) / omega_drive
                    } else {
                        0.0
                    }
                }
                ColorBy::ShearRate => grid.index(r, p[2]).map_or(0.0, |b| res.fields[b].gamma_dot_per_s / max_rate),
            };
            let col = viridis(value);
            free.push(pf);
            free_r.push(a);
            free_c.push(col);
            let phi = p[1].atan2(p[0]);
            if (phi - mid).abs() <= half_cut {
                cut.push(pf);
                cut_r.push(a);
                cut_c.push(col);
            }
        }
        summary.points += free.len() + glued.len();
        rec.log(FREE, &rerun::Points3D::new(free).with_radii(free_r).with_colors(free_c))?;
        rec.log(GLUED, &rerun::Points3D::new(glued).with_radii(glued_r).with_colors([rgb(GLUED_GREY)]))?;
        rec.log(CUTAWAY, &rerun::Points3D::new(cut).with_radii(cut_r).with_colors(cut_c))?;
        let items = contact_items(&grid, &statics, c).map_err(anyhow::Error::msg)?;
        let means = mean_normal_force(&grid, &items).map_err(anyhow::Error::msg)?;
        let (mut strips, mut colours, mut radii) = (Vec::new(), Vec::new(), Vec::new());
        for item in items.iter().filter(|i| !i.wall) {
            let fs = f_star(item, &means);
            if fs < opts.strong_threshold {
                continue;
            }
            let [Some(a), Some(b)] = item.ends else { continue };
            let to32 = |x: [f64; 3]| [x[0] as f32, x[1] as f32, x[2] as f32];
            strips.push(vec![to32(a.centre_m), to32(b.centre_m)]);
            colours.push(rgb(strong_colour(fs, opts.strong_threshold)));
            radii.push(rerun::Radius::new_ui_points(strong_radius_points(fs, opts.strong_threshold)));
        }
        summary.segments += strips.len();
        rec.log(STRONG, &rerun::LineStrips3D::new(strips).with_colors(colours).with_radii(radii))?;
        summary.snapshots += 1;
        bar.inc(1);
        Ok(())
    });
    bar.finish_and_clear();
    pass?;
    rec.flush_blocking().map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blueprint script and the recording use the same entity paths.
    #[test]
    fn entity_paths_match_the_viewer_configs_list() {
        let list = include_str!("../../viewer-configs/entity-paths.txt");
        let listed: Vec<&str> = list.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')).collect();
        assert_eq!(listed, ENTITY_PATHS);
    }

    fn demo_layout(sector_deg: f64) -> Layout {
        Layout {
            r_inner_m: 0.00735,
            r_outer_m: 0.055,
            sector_rad: sector_deg.to_radians(),
            top_m: 0.022,
            cutaway_rad: 6f64.to_radians(),
            strong_threshold: 1.5,
            color: ColorBy::Omega,
            max_rate_per_s: 3.0,
        }
    }

    /// The maps keep the rows up to the highest filled one; empty bins are transparent.
    #[test]
    fn maps_are_cropped_to_the_packing() {
        // 2 bins per row, 4 rows; rows 2 and 3 (the top) empty, bin 1 of row 0 empty.
        let values = [0.0, f64::NAN, 1.0, 0.5, f64::NAN, f64::NAN, f64::NAN, f64::NAN];
        let filled = [true, false, true, true, false, false, false, false];
        let (px, rows) = map_pixels(2, &values, &filled, 1.0);
        assert_eq!(rows, 2);
        assert_eq!(px.len(), 2 * 2 * 4);
        // Top row first: row 1 (1.0 yellow, 0.5 teal), then row 0 (0.0 purple, empty).
        assert_eq!(&px[0..4], &[253, 231, 37, 255]);
        assert_eq!(&px[4..8], &[33, 145, 140, 255]);
        assert_eq!(&px[8..12], &[68, 1, 84, 255]);
        assert_eq!(px[15], 0, "an empty bin is transparent");
        // Nothing filled: the whole grid, all transparent.
        let (px, rows) = map_pixels(2, &[f64::NAN; 4], &[false; 4], 1.0);
        assert_eq!(rows, 2);
        assert!(px.chunks(4).all(|p| p[3] == 0));
    }

    /// The cameras look at the cell from outside it, from above its bottom, and the cut-away
    /// camera at the wedge square on.
    #[test]
    fn cameras_frame_the_cell() {
        for sector in [60.0, 90.0, 360.0] {
            let l = demo_layout(sector);
            let (lo, hi) = l.bounds();
            for e in [l.cell_eye(), l.strong_eye(), l.cutaway_eye()] {
                assert!((0..3).all(|i| e.target[i] >= lo[i] && e.target[i] <= hi[i]), "{sector}: {e:?}");
                assert!(e.position[2] > e.target[2], "{sector}: looks down");
                let r = e.position[0].hypot(e.position[1]);
                let phi = e.position[1].atan2(e.position[0]);
                let inside = r > l.r_inner_m && r < l.r_outer_m && phi >= 0.0 && phi <= l.sector_rad;
                assert!(!inside || e.position[2] > l.top_m, "{sector}: eye inside the cell {e:?}");
            }
            let e = l.cutaway_eye();
            let (mid, d) = (l.mid_angle(), [e.position[0] - e.target[0], e.position[1] - e.target[1]]);
            let along = d[0] * mid.cos() + d[1] * mid.sin();
            assert!(along.abs() < 1e-12, "{sector}: the wedge's camera is on its plane's normal");
        }
    }

    #[test]
    fn strong_contacts_get_warmer_darker_and_thicker_with_f_star() {
        assert_eq!(strong_colour(1.5, 1.5), [253, 141, 60]);
        assert_eq!(strong_colour(4.5, 1.5), [128, 0, 38]);
        assert_eq!(strong_colour(100.0, 1.5), [128, 0, 38]);
        assert!(strong_radius_points(1.5, 1.5) < strong_radius_points(3.0, 1.5));
        assert_eq!(strong_radius_points(9.0, 1.5), strong_radius_points(4.5, 1.5));
    }

    /// The blueprint is one blueprint store, with the views' cameras in it and the time panel
    /// following the data.
    #[test]
    fn blueprint_is_one_store_with_its_view_properties() {
        let (msgs, activation) = blueprint_messages(&demo_layout(60.0)).unwrap();
        assert!(activation.make_active && activation.blueprint_id.is_blueprint());
        assert!(msgs.iter().all(|m| *m.store_id() == activation.blueprint_id));
        assert_eq!(msgs.iter().filter(|m| matches!(m, LogMsg::SetStoreInfo(_))).count(), 1);
        let text = format!("{msgs:?}");
        for needle in ["EyeControls3D", "Background", "LineGrid3D", "time_panel", "viewport"] {
            assert!(text.contains(needle), "no {needle} in the blueprint");
        }
    }
}
