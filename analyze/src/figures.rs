//! `analyze figures`: PNG and SVG counterparts of the paper's Figs. 2–8 and a map of ω(r, z)/Ω
//! per run, drawn with plotters and the bundled DejaVu Sans (no system fonts needed).
//!
//! - fig2a/fig2b: σ_dev and F_dev of the weak and strong sub-networks (and the whole) against p,
//!   one point per band bin, colour = μ_p;
//! - fig3a/fig3b: s_D and F_dev against μ_p for all/weak/strong, with block standard errors
//!   (μ_p = 0 is drawn at 10⁻³ on the logarithmic axis);
//! - fig4, fig5, fig6: P(f_n*) overall, P(f_n*) along the compressive direction, P(f_t*)
//!   overall, one line per μ_p, linear beside log-linear (the paper's inset, drawn beside the
//!   linear chart so that neither hides the other);
//! - fig7, fig8: P(f_n*) and P(f_t*) along the compressive (red) and tensile (blue) directions
//!   and overall (green), one panel per μ_p;
//! - band-map-mu-X: ω/Ω in the (r, z) bins with the fitted R_c(z) and the band bins outlined;
//! - band-views-mu-X: the particles of the window's last snapshot, coloured by ω/Ω as in the
//!   Rerun recording (`analyze rerun`): the cell from above and a thin (r, z) slice with R_c(z).

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::Context;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::analysis::RunResult;
use crate::cg::{ALL, STRONG, WEAK};
use crate::figure_data::FigureData;
use crate::pdf::Pdfs;

/// Everything drawn for one μ_p.
#[derive(Debug)]
pub struct RunFigures {
    pub res: RunResult,
    pub pdfs: Pdfs,
    /// The sweep row (`sweep::sweep_row` + PDF summaries).
    pub row: Vec<(String, f64)>,
}

const FONT: &str = "sans-serif";
static REGISTER: Once = Once::new();

/// Registers the bundled DejaVu Sans as the `sans-serif` family (once per process).
pub fn register_font() {
    REGISTER.call_once(|| {
        // The bytes are a valid TrueType font shipped with the `dejavu` crate.
        if plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_err() {
            eprintln!("analyze: the bundled font could not be registered; figures will have no text");
        }
    });
}

const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

fn mu_label(mu: f64) -> String {
    format!("μp = {mu}")
}

type Res = anyhow::Result<()>;

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing: {e:?}")
}

/// Range of finite values with a margin; (0, 1) when empty.
fn range(values: impl Iterator<Item = f64>, from_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if from_zero {
        lo = lo.min(0.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1e-300));
    (lo - if from_zero && lo == 0.0 { 0.0 } else { pad }, hi + pad)
}

/// Band bins of a run: (p, value) for `q`.
fn band_points(r: &FigureData, q: impl Fn(&crate::figure_data::MapBin) -> f64) -> Vec<(f64, f64)> {
    r.bins
        .iter()
        .filter(|b| b.in_band)
        .map(|b| (b.p_pa[ALL], q(b)))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

fn fig2<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[FigureData], fabric: bool) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let q = |net: usize| move |b: &crate::figure_data::MapBin| if fabric { b.f_dev[net] } else { b.sigma_dev_pa[net] };
    let all: Vec<(f64, f64)> =
        runs.iter().flat_map(|r| [ALL, WEAK, STRONG].into_iter().flat_map(move |n| band_points(r, q(n)))).collect();
    let (x0, x1) = range(all.iter().map(|p| p.0), true);
    let (y0, y1) = range(all.iter().map(|p| p.1), true);
    let (title, ylab) = if fabric {
        ("Fig. 2(b): deviatoric fabric of the sub-networks (band bins)", "F_dev [1]")
    } else {
        ("Fig. 2(a): deviatoric stress of the sub-networks (band bins)", "σ_dev [Pa]")
    };
    // The legend has a column of its own to the right: the points fill the chart's corners.
    let body = root.titled(title, (FONT, 20)).map_err(err)?;
    let (w, _) = body.dim_in_pixel();
    let (plot, side) = body.split_horizontally(w.saturating_sub(150));
    let mut chart = ChartBuilder::on(&plot)
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart.configure_mesh().x_desc("pressure p [Pa]").y_desc(ylab).label_style((FONT, 14)).draw().map_err(err)?;
    for (k, r) in runs.iter().enumerate() {
        let c = colour(k);
        let strong = band_points(r, q(STRONG));
        chart.draw_series(strong.iter().map(|&(x, y)| Circle::new((x, y), 4, c.filled()))).map_err(err)?;
        let weak = band_points(r, q(WEAK));
        chart.draw_series(weak.iter().map(|&(x, y)| TriangleMarker::new((x, y), 5, c.stroke_width(1)))).map_err(err)?;
        let whole = band_points(r, q(ALL));
        chart.draw_series(whole.iter().map(|&(x, y)| Cross::new((x, y), 4, c.stroke_width(1)))).map_err(err)?;
    }
    let text = |s: &str, x: i32, y: i32| side.draw_text(s, &(FONT, 14).into_text_style(&side), (x, y));
    let mut y = 20;
    for (k, r) in runs.iter().enumerate() {
        side.draw(&Circle::new((14, y + 7), 5, colour(k).filled())).map_err(err)?;
        text(&mu_label(r.mu), 28, y).map_err(err)?;
        y += 22;
    }
    y += 14;
    side.draw(&Circle::new((14, y + 7), 4, BLACK.filled())).map_err(err)?;
    text("strong", 28, y).map_err(err)?;
    side.draw(&TriangleMarker::new((14, y + 29), 5, BLACK.stroke_width(1))).map_err(err)?;
    text("weak", 28, y + 22).map_err(err)?;
    side.draw(&Cross::new((14, y + 51), 4, BLACK.stroke_width(1))).map_err(err)?;
    text("all contacts", 28, y + 44).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// μ_p on the log axis (0 drawn at 1e-3).
fn mu_x(mu: f64) -> f64 {
    mu.max(1e-3)
}

fn fig3<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[FigureData], fabric: bool) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let names: [(&str, &str); 3] = if fabric {
        [("f_dev", "all"), ("f_dev_strong", "strong"), ("f_dev_weak", "weak")]
    } else {
        [("mu_macro", "all"), ("s_d_strong", "strong"), ("s_d_weak", "weak")]
    };
    let vals = runs.iter().flat_map(|r| names.iter().map(move |(n, _)| r.get(n) + r.get(&format!("{n}_se")).max(0.0)));
    let (_, y1) = range(vals, true);
    let (title, ylab) = if fabric {
        ("Fig. 3(b): F_dev against particle friction", "F_dev [1]")
    } else {
        ("Fig. 3(a): s_D = σ_dev/p against particle friction", "s_D [1]")
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((5e-4..2.0f64).log_scale(), 0.0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("particle friction μp (μp = 0 drawn at 0.001)")
        .y_desc(ylab)
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    for (k, (name, label)) in names.iter().enumerate() {
        let c = [BLACK, RED, BLUE][k];
        let pts: Vec<(f64, f64, f64)> = runs
            .iter()
            .map(|r| (mu_x(r.mu), r.get(name), r.get(&format!("{name}_se"))))
            .filter(|p| p.1.is_finite())
            .collect();
        chart
            .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), c.stroke_width(2)))
            .map_err(err)?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 4, c.filled()))).map_err(err)?;
        chart
            .draw_series(
                pts.iter()
                    .filter(|p| p.2.is_finite())
                    .map(|p| ErrorBar::new_vertical(p.0, p.1 - p.2, p.1, p.1 + p.2, c.stroke_width(1), 8)),
            )
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// One curve of a PDF figure: its label, its colour and the (f*, P) of its non-empty bins.
type PdfLine<'a> = (String, RGBColor, &'a [(f64, f64)]);

/// One PDF figure, lines given as (label, colour, (f*, P) of the non-empty bins): the linear chart on the left and
/// the log-linear one (the paper's inset) beside it on the right, so that neither covers the
/// other; the legend sits in the log-linear chart's lower left corner, which the curves (all
/// falling from P ≈ 1 at small f*) leave empty.
fn pdf_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    xlab: &str,
    lines: &[PdfLine<'_>],
    font: u32,
) -> Res
where
    DB::ErrorType: 'static,
{
    let pts: Vec<&[(f64, f64)]> = lines.iter().map(|l| l.2).collect();
    let (_, y1) = range(pts.iter().flat_map(|p| p.iter()).map(|p| p.1), true);
    let body = area.titled(title, (FONT, font + 5)).map_err(err)?;
    let (w, _) = body.dim_in_pixel();
    let (left, right) = body.split_horizontally((w as f64 * 0.56) as u32);
    let mut chart = ChartBuilder::on(&left)
        .margin(8)
        .x_label_area_size(font * 3)
        .y_label_area_size(font * 4)
        .build_cartesian_2d(0.0..4.0f64, 0.0..y1)
        .map_err(err)?;
    chart.configure_mesh().x_desc(xlab).y_desc("P(f*)").label_style((FONT, font)).draw().map_err(err)?;
    for (l, p) in lines.iter().zip(&pts) {
        chart.draw_series(LineSeries::new(p.iter().copied(), l.1.stroke_width(2))).map_err(err)?;
    }
    let ymin = pts.iter().flat_map(|p| p.iter()).map(|p| p.1).filter(|v| *v > 0.0).fold(f64::INFINITY, f64::min);
    let ymin = if ymin.is_finite() { ymin.max(y1 * 1e-6) } else { 1e-4 };
    let mut c2 = ChartBuilder::on(&right)
        .margin(8)
        .x_label_area_size(font * 3)
        .y_label_area_size(font * 4)
        .build_cartesian_2d(0.0..6.0f64, (ymin * 0.5..y1 * 1.5).log_scale())
        .map_err(err)?;
    c2.configure_mesh()
        .x_desc(xlab)
        .y_desc("P(f*), log scale")
        .label_style((FONT, font))
        .y_labels(5)
        .x_labels(4)
        .draw()
        .map_err(err)?;
    for (l, p) in lines.iter().zip(&pts) {
        let c = l.1;
        c2.draw_series(LineSeries::new(p.iter().copied().filter(|q| q.1 > 0.0), c.stroke_width(1)))
            .map_err(err)?
            .label(l.0.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    c2.configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .label_font((FONT, font.saturating_sub(1).max(9)))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Which PDF figure: (set index, component index).
fn fig_pdf<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[FigureData],
    set: usize,
    comp: usize,
    title: &str,
) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let lines: Vec<PdfLine<'_>> = runs
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.pdf[set][comp].is_empty())
        .map(|(k, r)| (mu_label(r.mu), colour(k), r.pdf[set][comp].as_slice()))
        .collect();
    let xlab = if comp == 0 { "f_n* = f_n / <f_n>" } else { "f_t* = f_t / <f_t>" };
    pdf_chart(root, title, xlab, &lines, 14)?;
    root.present().map_err(err)?;
    Ok(())
}

fn fig_directions<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[FigureData],
    comp: usize,
    title: &str,
) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let shown: Vec<&FigureData> = runs.iter().filter(|r| !r.pdf[0][comp].is_empty()).collect();
    let (title_area, body) = root.split_vertically(36);
    title_area.titled(title, (FONT, 20)).map_err(err)?;
    if shown.is_empty() {
        body.draw_text("no contacts with this force component", &(FONT, 16).into_text_style(&body), (20, 20))
            .map_err(err)?;
        root.present().map_err(err)?;
        return Ok(());
    }
    let cols = shown.len().min(3);
    let rows = shown.len().div_ceil(cols);
    let panels = body.split_evenly((rows, cols));
    for (r, panel) in shown.iter().zip(panels.iter()) {
        let w = &r.pdf;
        let lines = vec![
            ("compressive".to_owned(), RED, w[1][comp].as_slice()),
            ("tensile".to_owned(), BLUE, w[2][comp].as_slice()),
            ("overall".to_owned(), GREEN, w[0][comp].as_slice()),
        ];
        let xlab = if comp == 0 { "f_n*" } else { "f_t*" };
        pdf_chart(panel, &mu_label(r.mu), xlab, &lines, 11)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

fn colour_map(x: f64) -> RGBColor {
    let [r, g, b] = crate::colormap::viridis(x);
    RGBColor(r, g, b)
}

fn band_map<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, r: &FigureData) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let g = &r.grid;
    let mm = 1e3;
    let (main, bar) = root.split_horizontally(root.dim_in_pixel().0 - 110);
    let (r0, r1) = (g.r0_m * mm, (g.r0_m + g.nr as f64 * g.dr_m) * mm);
    let (z0, z1) = (g.z0_m * mm, (g.z0_m + g.nz as f64 * g.dz_m) * mm);
    let mut chart = ChartBuilder::on(&main)
        .caption(format!("ω/Ω in the (r, z) bins, {}; R_c(z) (white), band bins outlined", mu_label(r.mu)), (FONT, 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(r0..r1, z0..z1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("r [mm]")
        .y_desc("z [mm]")
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    let rect = |f: &crate::figure_data::MapBin| {
        let (a, b) = ((g.r0_m + f.i as f64 * g.dr_m) * mm, (g.z0_m + f.k as f64 * g.dz_m) * mm);
        [(a, b), (a + g.dr_m * mm, b + g.dz_m * mm)]
    };
    // Unfilled bins have no ω/Ω (NaN).
    chart
        .draw_series(
            r.bins
                .iter()
                .filter(|f| f.omega_over_drive.is_finite())
                .map(|f| Rectangle::new(rect(f), colour_map(f.omega_over_drive).filled())),
        )
        .map_err(err)?;
    chart
        .draw_series(r.bins.iter().filter(|f| f.in_band).map(|f| Rectangle::new(rect(f), BLACK.stroke_width(2))))
        .map_err(err)?;
    let centres: Vec<(f64, f64)> = r.centres_m.iter().map(|&(rc, z)| (rc * mm, z * mm)).collect();
    chart.draw_series(LineSeries::new(centres.iter().copied(), WHITE.stroke_width(2))).map_err(err)?;
    chart.draw_series(centres.iter().map(|&p| Circle::new(p, 4, WHITE.filled()))).map_err(err)?;
    colour_bar(&bar)?;
    root.present().map_err(err)?;
    Ok(())
}

/// One particle of a snapshot for `band_views`: position [m], radius [m], ω/Ω, glued.
#[derive(Debug, Clone, Copy, Default)]
pub struct ViewParticle {
    pub position_m: [f64; 3],
    pub radius_m: f64,
    pub omega_over_drive: f64,
    pub glued: bool,
}

/// The particles of one snapshot (the last of the run's window) for `band_views`.
#[derive(Debug, Clone, Default)]
pub struct Snapshot3d {
    pub time_s: f64,
    pub points: Vec<ViewParticle>,
}

/// Reads the last snapshot of the run's window for `band_views`.
pub fn last_snapshot(res: &RunResult) -> anyhow::Result<Snapshot3d> {
    let (_, _, _, statics) = crate::analysis::setup(&res.index, &crate::analysis::Options::default())?;
    let omega = res.params.omega_drive_rad_per_s.unwrap_or(f64::NAN);
    let last = res.window.to_s;
    let window = crate::analysis::Window { from_s: last, to_s: last, ..res.window.clone() };
    let mut out = Snapshot3d::default();
    crate::analysis::for_each_snapshot(&res.index, &window, 1, |_, s, _| {
        out.time_s = s.time_s;
        out.points.clear();
        for (k, &id) in s.id.iter().enumerate() {
            let p = [s.position_m[3 * k], s.position_m[3 * k + 1], s.position_m[3 * k + 2]];
            let (vx, vy) = (s.velocity_m_per_s[3 * k], s.velocity_m_per_s[3 * k + 1]);
            let r2 = p[0] * p[0] + p[1] * p[1];
            let w = if r2 > 0.0 { (-p[1] * vx + p[0] * vy) / r2 / omega } else { 0.0 };
            out.points.push(ViewParticle {
                position_m: p,
                radius_m: statics.radius_m.get(id as usize).copied().unwrap_or(f64::NAN),
                omega_over_drive: w,
                glued: statics.glued.get(id as usize).copied().unwrap_or(false),
            });
        }
        Ok(())
    })?;
    Ok(out)
}

/// Half-angle [rad] of the slice drawn in the (r, z) panel of `band_views`, about the middle of
/// the sector.
const SLICE_HALF_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

fn particle_colour(p: &ViewParticle) -> RGBColor {
    if p.glued { RGBColor(150, 150, 150) } else { colour_map(p.omega_over_drive) }
}

/// The band in the particles of the window's last snapshot, coloured by ω/Ω (the colours of
/// the Rerun recording; glued particles grey): (a) the cell seen from above, each particle
/// where it is, the top of the packing drawn last, so the band shows as the ring where the
/// colour turns; (b) the particles of a 6° slice through the middle of the sector in the
/// (r, z) plane, drawn to scale, with the fitted centre R_c(z) of the band; a colour bar.
fn band_views<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &RunFigures, snap: &Snapshot3d) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let mm = 1e3;
    let res = &run.res;
    let g = &res.grid;
    let sb = res.index.scene.split_bottom.unwrap_or_default();
    let title = format!(
        "{}, t = {:.2} s: particles coloured by ω/Ω (glued grey) — (a) from above, (b) a 6° slice in the (r, z) plane",
        mu_label(res.index.mu),
        snap.time_s
    );
    let body = root.titled(&title, (FONT, 17)).map_err(err)?;
    let (w, _) = body.dim_in_pixel();
    let (panels, bar) = body.split_horizontally(w.saturating_sub(110));
    let (pw, _) = panels.dim_in_pixel();
    let (top, slice) = panels.split_horizontally(pw * 9 / 20);
    let r_out = sb.r_outer_m * mm;
    let sector = g.sector_rad;
    // (a) From above: x, y over the sector.
    let (x0, x1) = ((r_out * sector.cos()).min(0.0) - 1.0, r_out + 1.0);
    let y1 = r_out * sector.sin().max(if sector > std::f64::consts::FRAC_PI_2 { 1.0 } else { 0.0 }) + 1.0;
    let mut a = ChartBuilder::on(&top)
        .caption("(a) from above", (FONT, 15))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, -1.0..y1)
        .map_err(err)?;
    a.configure_mesh().disable_mesh().x_desc("x [mm]").y_desc("y [mm]").label_style((FONT, 13)).draw().map_err(err)?;
    // Pixels per mm, to draw the particles to scale.
    let scale_a = a.plotting_area().dim_in_pixel().0 as f64 / (x1 - x0);
    let mut by_height: Vec<&ViewParticle> = snap.points.iter().collect();
    by_height.sort_by(|p, q| p.position_m[2].total_cmp(&q.position_m[2]));
    a.draw_series(by_height.iter().map(|p| {
        let radius = (p.radius_m * mm * scale_a).round().max(1.0) as i32;
        Circle::new((p.position_m[0] * mm, p.position_m[1] * mm), radius, particle_colour(p).filled())
    }))
    .map_err(err)?;
    // The split at the bottom, dashed: the band starts there.
    let split: Vec<(f64, f64)> = (0..=60)
        .map(|k| {
            let phi = sector * k as f64 / 60.0;
            (sb.r_split_m * mm * phi.cos(), sb.r_split_m * mm * phi.sin())
        })
        .collect();
    a.draw_series(split.chunks(2).map(|c| PathElement::new(c.to_vec(), WHITE.stroke_width(2)))).map_err(err)?;
    // (b) The slice in (r, z).
    let (r0, r1) = (g.r0 * mm, (g.r0 + g.nr as f64 * g.dr) * mm);
    let z_top = snap.points.iter().map(|p| p.position_m[2] + p.radius_m).fold(0.0f64, f64::max) * mm;
    // The same mm per pixel on both axes (the panel's size less its caption, labels and margins),
    // unless the packing is taller than that.
    let (sw, sh) = slice.dim_in_pixel();
    let aspect = (sh as f64 - 100.0).max(1.0) / (sw as f64 - 70.0).max(1.0);
    let (z0, z1) = (g.z0 * mm, (z_top + 1.0).max(g.z0 * mm + aspect * (r1 - r0)));
    let mut b = ChartBuilder::on(&slice)
        .caption("(b) slice through the middle of the sector; black: R_c(z) of the erf fit", (FONT, 15))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(r0..r1, z0..z1)
        .map_err(err)?;
    b.configure_mesh().disable_mesh().x_desc("r [mm]").y_desc("z [mm]").label_style((FONT, 13)).draw().map_err(err)?;
    let scale_b = b.plotting_area().dim_in_pixel().0 as f64 / (r1 - r0);
    let mid = 0.5 * sector;
    b.draw_series(
        snap.points
            .iter()
            .filter(|p| {
                let phi = p.position_m[1].atan2(p.position_m[0]);
                (phi - mid).abs() <= SLICE_HALF_RAD
            })
            .map(|p| {
                let r = (p.position_m[0].powi(2) + p.position_m[1].powi(2)).sqrt() * mm;
                let radius = (p.radius_m * mm * scale_b).round().max(1.0) as i32;
                Circle::new((r, p.position_m[2] * mm), radius, particle_colour(p).filled())
            }),
    )
    .map_err(err)?;
    let centres: Vec<(f64, f64)> =
        (0..g.nz).filter_map(|k| res.fits[k].map(|f| (f.r_c_m * mm, g.z_center(k) * mm))).collect();
    b.draw_series(LineSeries::new(centres.iter().copied(), BLACK.stroke_width(3))).map_err(err)?;
    b.draw_series(centres.iter().map(|&p| Circle::new(p, 5, BLACK.filled()))).map_err(err)?;
    colour_bar(&bar)?;
    root.present().map_err(err)?;
    Ok(())
}

/// A vertical ω/Ω colour bar (viridis, 0 to 1) filling `bar`.
fn colour_bar<DB: DrawingBackend>(bar: &DrawingArea<DB, Shift>) -> Res
where
    DB::ErrorType: 'static,
{
    let mut cb = ChartBuilder::on(bar)
        .margin_top(50)
        .margin_bottom(57)
        .margin_right(10)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..1.0f64, 0.0..1.0f64)
        .map_err(err)?;
    cb.configure_mesh().disable_mesh().disable_x_axis().y_desc("ω/Ω").label_style((FONT, 13)).draw().map_err(err)?;
    cb.draw_series((0..100).map(|k| {
        let y = k as f64 / 100.0;
        Rectangle::new([(0.0, y), (1.0, y + 0.01)], colour_map(y + 0.005).filled())
    }))
    .map_err(err)?;
    Ok(())
}

/// Renders `draw` into NAME.png and NAME.svg under `dir`.
macro_rules! both {
    ($dir:expr, $name:expr, $size:expr, $out:expr, |$root:ident| $body:expr) => {{
        let png: PathBuf = $dir.join(format!("{}.png", $name));
        let svg: PathBuf = $dir.join(format!("{}.svg", $name));
        {
            let $root = BitMapBackend::new(&png, $size).into_drawing_area();
            $body.with_context(|| format!("drawing {}", png.display()))?;
        }
        {
            let $root = SVGBackend::new(&svg, $size).into_drawing_area();
            $body.with_context(|| format!("drawing {}", svg.display()))?;
        }
        $out.push(png);
        $out.push(svg);
    }};
}

/// Draws Figs. 2–8 and every run's ω/Ω band map into `dir`; returns the files written.
pub fn draw_all(runs: &[FigureData], dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    register_font();
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut out = Vec::new();
    let size = (900u32, 640u32);
    let wide = (1100u32, 560u32);
    both!(dir, "fig2a-sigma-dev-vs-p", size, out, |root| fig2(&root, runs, false));
    both!(dir, "fig2b-fabric-dev-vs-p", size, out, |root| fig2(&root, runs, true));
    both!(dir, "fig3a-s-d-vs-mu", size, out, |root| fig3(&root, runs, false));
    both!(dir, "fig3b-fabric-dev-vs-mu", size, out, |root| fig3(&root, runs, true));
    both!(dir, "fig4-pdf-normal", wide, out, |root| fig_pdf(&root, runs, 0, 0, "Fig. 4: P(f_n*) of the band contacts"));
    both!(dir, "fig5-pdf-normal-compressive", wide, out, |root| fig_pdf(
        &root,
        runs,
        1,
        0,
        "Fig. 5: P(f_n*) along the compressive direction"
    ));
    both!(dir, "fig6-pdf-tangential", wide, out, |root| fig_pdf(
        &root,
        runs,
        0,
        1,
        "Fig. 6: P(f_t*) of the band contacts"
    ));
    let big = (1500u32, 960u32);
    both!(dir, "fig7-pdf-normal-directions", big, out, |root| fig_directions(
        &root,
        runs,
        0,
        "Fig. 7: P(f_n*) compressive (red), tensile (blue), overall (green)"
    ));
    both!(dir, "fig8-pdf-tangential-directions", big, out, |root| fig_directions(
        &root,
        runs,
        1,
        "Fig. 8: P(f_t*) compressive (red), tensile (blue), overall (green)"
    ));
    for r in runs {
        let name = format!("band-map-mu-{}", r.mu);
        both!(dir, name, (900u32, 520u32), out, |root| band_map(&root, r));
    }
    Ok(out)
}

/// Draws every run's particle views (`band-views-mu-X`, the last snapshot of its window, read
/// from its logs) into `dir`; returns the files written.
pub fn draw_views(runs: &[RunFigures], dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    register_font();
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut out = Vec::new();
    for r in runs {
        let snap = last_snapshot(&r.res)?;
        let name = format!("band-views-mu-{}", r.res.index.mu);
        both!(dir, name, (1400u32, 640u32), out, |root| band_views(&root, r, &snap));
    }
    Ok(out)
}
