//! Force PDFs in the shear band (paper §3.2–3.3, Figs. 4–8), overall and along the
//! eigendirections of the local strain rate.
//!
//! - Contacts: particle–particle contacts whose contact point lies in a band bin, over the
//!   window's snapshots; no tangential PDFs for μ_p = 0.
//! - Normalisation: f_n* = |f_n| / ⟨|f_n|⟩ and f_t* = |f_t| / ⟨|f_t|⟩, the means over all
//!   contacts of the same bin and snapshot (the overall network "at the same pressure"); the
//!   direction sets use the same normalisation, as the paper's Figs. 5, 7, 8.
//! - Directions: a contact is in the compressive (tensile, neutral) set when
//!   |n · e| ≥ cos θ_c, e the eigenvector of the smallest (largest, middle) eigenvalue of the
//!   strain-rate tensor of its bin (time-averaged over the window), n its normal.
//! - Histograms in f* from 0 to `F_MAX` in bins of `BIN`; P = count / (N · width) with the
//!   Poisson error √count / (N · width); contacts beyond `F_MAX` count in N (the PDF stays
//!   normalised over all contacts) and are reported as overflow.
//! - Summaries: mean, variance, weak fraction (f* < 1), and the exponential tail slope β of
//!   P ∝ exp(−β f*) from a weighted least-squares fit of ln P over f* in [`TAIL_FROM`,
//!   `TAIL_TO`] (bins with ≥ 5 counts); standard errors from the blocks.

use polars::prelude::*;

use crate::aggregate::{f64s, sums_by, u32s};
use crate::analysis::Options;
use crate::analysis::{RunResult, for_each_snapshot, progress_bar, setup};
use crate::cg::contact_items;
use crate::classify::{set_column, snapshot_frame};
use crate::steady::block_se;

pub const F_MAX: f64 = 6.0;
pub const BIN: f64 = 0.1;
pub const TAIL_FROM: f64 = 1.5;
pub const TAIL_TO: f64 = 4.0;
/// Default cone half-angle θ_c [deg] of the direction sets.
pub const THETA_DEFAULT_DEG: f64 = 30.0;

pub const SETS: [&str; 4] = ["all", "compressive", "tensile", "neutral"];
pub const COMPONENTS: [&str; 2] = ["normal", "tangential"];

/// Counts and moments of f* for one set and component.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    pub counts: Vec<f64>,
    pub n: f64,
    pub sum: f64,
    pub sum_sq: f64,
    pub weak: f64,
    pub overflow: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            counts: vec![0.0; (F_MAX / BIN).round() as usize],
            n: 0.0,
            sum: 0.0,
            sum_sq: 0.0,
            weak: 0.0,
            overflow: 0.0,
        }
    }
}

impl Histogram {
    pub fn mean(&self) -> f64 {
        self.sum / self.n
    }

    pub fn variance(&self) -> f64 {
        self.sum_sq / self.n - self.mean().powi(2)
    }

    pub fn weak_fraction(&self) -> f64 {
        self.weak / self.n
    }

    /// P(f*) of bin k and its Poisson error.
    pub fn pdf(&self, k: usize) -> (f64, f64) {
        let norm = self.n * BIN;
        (self.counts[k] / norm, self.counts[k].sqrt() / norm)
    }

    /// Exponential tail slope β (P ∝ exp(−β f*)) over [TAIL_FROM, TAIL_TO]; NaN with fewer
    /// than 3 usable bins.
    pub fn tail_slope(&self) -> f64 {
        let (mut sw, mut sx, mut sy, mut sxx, mut sxy, mut used) = (0.0, 0.0, 0.0, 0.0, 0.0, 0);
        for (k, &c) in self.counts.iter().enumerate() {
            let x = (k as f64 + 0.5) * BIN;
            if !(TAIL_FROM..=TAIL_TO).contains(&x) || c < 5.0 {
                continue;
            }
            // Weight 1/var(ln P) = count.
            let (w, y) = (c, (c / (self.n * BIN)).ln());
            sw += w;
            sx += w * x;
            sy += w * y;
            sxx += w * x * x;
            sxy += w * x * y;
            used += 1;
        }
        if used < 3 {
            return f64::NAN;
        }
        let det = sw * sxx - sx * sx;
        -(sw * sxy - sx * sy) / det
    }
}

/// Histograms per set × component, for one θ_c.
pub type PdfSet = [[Histogram; 2]; 4];

fn empty_set() -> PdfSet {
    std::array::from_fn(|_| std::array::from_fn(|_| Histogram::default()))
}

/// PDFs of a run: the whole window and each block, for every θ_c asked for (the first is the
/// main one).
#[derive(Debug, Clone)]
pub struct Pdfs {
    pub thetas_deg: Vec<f64>,
    /// [theta][..] whole window.
    pub window: Vec<PdfSet>,
    /// [block][theta][..].
    pub blocks: Vec<Vec<PdfSet>>,
}

/// Third pass over the window: the band contacts into the histograms.
pub fn compute(res: &RunResult, opts: &Options, thetas_deg: &[f64]) -> anyhow::Result<Pdfs> {
    compute_progress(res, opts, thetas_deg, false)
}

/// [`compute`], with a bar over the snapshots of the pass on stderr where `progress` is set
/// (the `analyze` command sets it when stderr is a terminal). The result is the same.
///
/// Each snapshot's contacts are classified as `classify` writes them (one frame), and the band's
/// particle–particle contacts are histogrammed by a polars `group_by` over (component, set,
/// binned f*), summing the count, Σ f*, Σ f*² and the weak count of each group (`add_snapshot`).
pub fn compute_progress(res: &RunResult, opts: &Options, thetas_deg: &[f64], progress: bool) -> anyhow::Result<Pdfs> {
    let (grid, _, _, statics) = setup(&res.index, opts)?;
    let bar = progress_bar(progress, res.window.snapshots as u64, "pdf: pass 3");
    let nb = res.blocks.len().max(1);
    let mut blocks: Vec<Vec<PdfSet>> = (0..nb).map(|_| thetas_deg.iter().map(|_| empty_set()).collect()).collect();
    let window = &res.window;
    let pass = for_each_snapshot(&res.index, window, nb, |b, _states, contacts| {
        let items = contact_items(&grid, &statics, contacts).map_err(anyhow::Error::msg)?;
        let frame = snapshot_frame(res, &grid, contacts.time_s, b, &items, thetas_deg)?;
        add_snapshot(&frame, thetas_deg, &mut blocks[b])?;
        bar.inc(1);
        Ok(())
    });
    bar.finish_and_clear();
    pass?;
    let mut total: Vec<PdfSet> = thetas_deg.iter().map(|_| empty_set()).collect();
    for block in &blocks {
        for (t, set) in block.iter().enumerate() {
            for s in 0..4 {
                for c in 0..2 {
                    let (into, from) = (&mut total[t][s][c], &set[s][c]);
                    for (a, b) in into.counts.iter_mut().zip(&from.counts) {
                        *a += b;
                    }
                    into.n += from.n;
                    into.sum += from.sum;
                    into.sum_sq += from.sum_sq;
                    into.weak += from.weak;
                    into.overflow += from.overflow;
                }
            }
        }
    }
    Ok(Pdfs { thetas_deg: thetas_deg.to_vec(), window: total, blocks })
}

/// Adds the band contacts of one classified snapshot (`classify::snapshot_frame`) to `sets` (one
/// per θ_c): particle–particle contacts in band bins, f_n* always, f_t* where it is defined
/// (not for μ_p = 0). The contacts are laid out long, one row per (component, set at a θ_c it
/// belongs to), and one `group_by` over (component, set, k = ⌊f*/BIN⌋) sums Σ 1, Σ f*, Σ f*²
/// and Σ [f* < 1] per group.
pub fn add_snapshot(frame: &DataFrame, thetas_deg: &[f64], sets: &mut [PdfSet]) -> PolarsResult<()> {
    let bools = |name: &str| -> PolarsResult<Vec<bool>> {
        Ok(frame.column(name)?.bool()?.iter().map(|v| v == Some(true)).collect())
    };
    let (in_band, wall) = (bools("in_band")?, bools("wall")?);
    let fn_star: Vec<Option<f64>> = frame.column("fn_star")?.f64()?.iter().collect();
    let ft_star: Vec<Option<f64>> = frame.column("ft_star")?.f64()?.iter().collect();
    // members[t * 3 + d]: the contact is in direction set d + 1 at θ_c index t.
    let mut members = Vec::new();
    for &theta in thetas_deg {
        for name in &SETS[1..] {
            members.push(bools(&set_column(name, theta))?);
        }
    }
    let n_sets = 4 * thetas_deg.len();
    let (mut key, mut k, mut x, mut xx, mut weak) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for row in (0..frame.height()).filter(|&r| in_band[r] && !wall[r]) {
        for (c, value) in [(0, fn_star[row]), (1, ft_star[row])] {
            let Some(v) = value else { continue };
            // f* >= 0: the cast truncates, which is the floor.
            let bin = (v / BIN) as i64;
            for set in 0..n_sets {
                let (t, s) = (set / 4, set % 4);
                if s == 0 || members[t * 3 + s - 1][row] {
                    key.push((c * n_sets + set) as u32);
                    k.push(bin);
                    x.push(v);
                    xx.push(v * v);
                    weak.push(if v < 1.0 { 1.0 } else { 0.0 });
                }
            }
        }
    }
    let rows = key.len();
    let long = DataFrame::new(
        rows,
        vec![
            Column::new("key".into(), key),
            Column::new("k".into(), k),
            Column::new("x".into(), x),
            Column::new("xx".into(), xx),
            Column::new("weak".into(), weak),
        ],
    )?;
    let g = sums_by(long, &["key", "k"], &["x", "xx", "weak"])?;
    let (keys, ks) = (u32s(&g, "key")?, g.column("k")?.i64()?.iter().map(|v| v.unwrap_or(-1)).collect::<Vec<_>>());
    let (n, sum, sq, wk) = (f64s(&g, "rows")?, f64s(&g, "x")?, f64s(&g, "xx")?, f64s(&g, "weak")?);
    for (row, (&key, &k)) in keys.iter().zip(&ks).enumerate() {
        let (c, set) = (key as usize / n_sets, key as usize % n_sets);
        let h = &mut sets[set / 4][set % 4][c];
        h.n += n[row];
        h.sum += sum[row];
        h.sum_sq += sq[row];
        h.weak += wk[row];
        match usize::try_from(k) {
            Ok(k) if k < h.counts.len() => h.counts[k] += n[row],
            _ => h.overflow += n[row],
        }
    }
    Ok(())
}

type Summary = (&'static str, fn(&Histogram) -> f64);
const SUMMARIES: [Summary; 6] = [
    ("mean", Histogram::mean),
    // P(f*) of the first bin, f* in [0, 0.1): the weak-force head of Figs. 4-8, P(f* = 0.05).
    ("p_head", |h| h.pdf(0).0),
    ("variance", Histogram::variance),
    ("weak_fraction", Histogram::weak_fraction),
    ("tail_slope", Histogram::tail_slope),
    ("count", |h| h.n),
];

/// One row of the PDF table: set, component and the named numbers.
pub type PdfRow = (String, String, Vec<(String, f64)>);

/// Rows of the PDF table for the main θ_c: set, component, bin edges, count, P, error.
pub fn pdf_rows(p: &Pdfs) -> Vec<PdfRow> {
    let mut rows = Vec::new();
    for (s, set) in SETS.iter().enumerate() {
        for (c, comp) in COMPONENTS.iter().enumerate() {
            let h = &p.window[0][s][c];
            if h.n == 0.0 {
                continue;
            }
            for k in 0..h.counts.len() {
                let (pdf, se) = h.pdf(k);
                rows.push((
                    set.to_string(),
                    comp.to_string(),
                    vec![
                        ("f_star_lo".to_owned(), k as f64 * BIN),
                        ("f_star_hi".to_owned(), (k + 1) as f64 * BIN),
                        ("f_star".to_owned(), (k as f64 + 0.5) * BIN),
                        ("count".to_owned(), h.counts[k]),
                        ("pdf".to_owned(), pdf),
                        ("pdf_se".to_owned(), se),
                    ],
                ));
            }
        }
    }
    rows
}

/// Summary numbers with block errors: `{component}_{set}_{summary}` and `_se`, plus the
/// compressive − tensile difference of the means, for θ_c index `t`.
pub fn summary(p: &Pdfs, t: usize) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (c, comp) in COMPONENTS.iter().enumerate() {
        for (s, set) in SETS.iter().enumerate() {
            for (name, q) in SUMMARIES {
                let h = &p.window[t][s][c];
                out.push((format!("{comp}_{set}_{name}"), if h.n > 0.0 { q(h) } else { f64::NAN }));
                if name != "count" {
                    let blocks: Vec<f64> =
                        p.blocks.iter().map(|b| if b[t][s][c].n > 0.0 { q(&b[t][s][c]) } else { f64::NAN }).collect();
                    out.push((format!("{comp}_{set}_{name}_se"), block_se(&blocks)));
                }
            }
        }
        let diff = |set: &PdfSet| set[1][c].mean() - set[2][c].mean();
        out.push((format!("{comp}_compressive_minus_tensile"), diff(&p.window[t])));
        let blocks: Vec<f64> = p.blocks.iter().map(|b| diff(&b[t])).collect();
        out.push((format!("{comp}_compressive_minus_tensile_se"), block_se(&blocks)));
    }
    out
}
