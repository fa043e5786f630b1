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
//!   particle pair with f* = |f_n|/⟨|f_n|⟩ above the threshold, coloured by f*;
//! - `cell/walls`: outlines of the cylinders, the split and the sector faces (static);
//! - `maps/omega_over_Omega`, `maps/shear_rate`: the (r, z) maps of the time-averaged fields as
//!   images, one pixel per bin, r to the right and z up (static).
//!
//! The timeline `sim_time` is the simulation time in seconds.

use std::path::Path;

use anyhow::Context;
use shearcell_proto::v1;

use crate::analysis::{Options, RunResult, Window, analyze_run, for_each_snapshot, setup};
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

/// The viewer layout: the 3D band with everything, a 3D view of the cut-away and the walls, and
/// the two (r, z) maps.
pub fn blueprint() -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Blueprint, Horizontal, Spatial2DView, Spatial3DView, Vertical};
    let band = Spatial3DView::new("shear band (3D)").with_origin("/cell").with_contents(["$origin/**"]);
    let cut = Spatial3DView::new("cut-away").with_origin("/cell").with_contents([
        format!("/{CUTAWAY}/**"),
        format!("/{WALLS}/**"),
        format!("/{STRONG}/**"),
    ]);
    let omega = Spatial2DView::new("ω/Ω (r, z)").with_origin(format!("/{MAP_OMEGA}"));
    let shear = Spatial2DView::new("shear rate (r, z)").with_origin(format!("/{MAP_SHEAR}"));
    Blueprint::new(Horizontal::new([band.into(), Vertical::new([cut.into(), omega.into(), shear.into()]).into()]))
}

fn map_image(res: &RunResult, q: impl Fn(&crate::fields::BinFields) -> f64) -> rerun::Image {
    let g = &res.grid;
    let vals: Vec<f64> = res.fields.iter().map(&q).collect();
    let max = vals.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
    let mut bytes = Vec::with_capacity(3 * g.len());
    for row in (0..g.nz).rev() {
        for i in 0..g.nr {
            let v = vals[row * g.nr + i];
            let c = if v.is_finite() {
                viridis(if max > 0.0 { v / max } else { 0.0 })
            } else {
                rerun::Color::from_rgb(255, 255, 255)
            };
            let [r, gg, b, _] = c.to_array();
            bytes.extend([r, gg, b]);
        }
    }
    rerun::Image::from_rgb24(bytes, [g.nr as u32, g.nz as u32])
}

fn wall_outlines(scene: &v1::Scene, top: f64) -> Vec<Vec<[f32; 3]>> {
    let Some(sb) = &scene.split_bottom else { return Vec::new() };
    let sector = sb.sector_deg.to_radians();
    let arc = |r: f64, z: f64| -> Vec<[f32; 3]> {
        (0..=64)
            .map(|k| sector * k as f64 / 64.0)
            .map(|a| [(r * a.cos()) as f32, (r * a.sin()) as f32, z as f32])
            .collect()
    };
    let mut strips = Vec::new();
    for r in [sb.r_inner_m, sb.r_outer_m] {
        strips.push(arc(r, 0.0));
        strips.push(arc(r, top));
    }
    strips.push(arc(sb.r_split_m, 0.0));
    if sb.sector_deg < 360.0 {
        for a in [0.0, sector] {
            let (c, s) = (a.cos(), a.sin());
            let p = |r: f64, z: f64| [(r * c) as f32, (r * s) as f32, z as f32];
            strips.push(vec![
                p(sb.r_inner_m, 0.0),
                p(sb.r_outer_m, 0.0),
                p(sb.r_outer_m, top),
                p(sb.r_inner_m, top),
                p(sb.r_inner_m, 0.0),
            ]);
        }
    }
    strips
}

/// Writes the recording of `logs` (one run) to `out`.
pub fn write_recording(logs: &[std::path::PathBuf], out: &Path, opts: &RerunOptions) -> anyhow::Result<RerunSummary> {
    let analysis = Options::default();
    let res = analyze_run(logs, &analysis)?;
    let index = &res.index;
    let (grid, params, _, statics) = setup(index, &analysis)?;
    let omega_drive = params.omega_drive_rad_per_s.unwrap_or(f64::NAN);
    let rec = rerun::RecordingStreamBuilder::new("shearcell")
        .with_blueprint(blueprint())
        .save(out)
        .with_context(|| format!("cannot create {}", out.display()))?;
    let sb = index.scene.split_bottom.unwrap_or_default();
    let top = grid.z0 + grid.nz as f64 * grid.dz;
    rec.log_static(
        WALLS,
        &rerun::LineStrips3D::new(wall_outlines(&index.scene, top))
            .with_colors([rerun::Color::from_rgb(160, 160, 160)]),
    )?;
    rec.log_static(MAP_OMEGA, &map_image(&res, |f| f.omega_over_drive))?;
    rec.log_static(MAP_SHEAR, &map_image(&res, |f| f.gamma_dot_per_s))?;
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
    let window = Window { from_s: from, to_s: to, criterion: "rerun selection", snapshots: 0 };
    let mid = 0.5 * sb.sector_deg.to_radians();
    let half_cut = 0.5 * opts.cutaway_deg.to_radians();
    let max_rate = res.fields.iter().map(|f| f.gamma_dot_per_s).filter(|x| x.is_finite()).fold(0.0, f64::max);
    let mut summary = RerunSummary::default();
    for_each_snapshot(index, &window, 1, |_, s, c| {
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
        rec.log(
            GLUED,
            &rerun::Points3D::new(glued).with_radii(glued_r).with_colors([rerun::Color::from_rgb(120, 120, 120)]),
        )?;
        rec.log(CUTAWAY, &rerun::Points3D::new(cut).with_radii(cut_r).with_colors(cut_c))?;
        let items = contact_items(&grid, &statics, c).map_err(anyhow::Error::msg)?;
        let means = mean_normal_force(&grid, &items);
        let (mut strips, mut colours) = (Vec::new(), Vec::new());
        for item in items.iter().filter(|i| !i.wall) {
            let fs = f_star(item, &means);
            if fs < opts.strong_threshold {
                continue;
            }
            let [Some(a), Some(b)] = item.ends else { continue };
            let to32 = |x: [f64; 3]| [x[0] as f32, x[1] as f32, x[2] as f32];
            strips.push(vec![to32(a.centre_m), to32(b.centre_m)]);
            colours.push(viridis((fs - opts.strong_threshold) / 3.0));
        }
        summary.segments += strips.len();
        rec.log(
            STRONG,
            &rerun::LineStrips3D::new(strips).with_colors(colours).with_radii([rerun::Radius::new_scene_units(1.5e-4)]),
        )?;
        summary.snapshots += 1;
        Ok(())
    })?;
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
}
