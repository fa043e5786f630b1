//! What Figs. 2–8 and the ω/Ω band map draw for one μ_p, read from the tables that
//! `analyze fields --pdf` and `analyze sweep` write (`fields.csv`, `band.csv`, `pdf.csv`,
//! `sweep/sweep.csv`). A run's logs give the same frames in memory (`from_run`), so the figures
//! drawn from a run's logs and from its committed tables are the same to the byte, and the
//! figures of branches run on different days (whose logs are not kept) can be drawn together:
//! `analyze figures --tables DIR...`.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use polars::prelude::{CsvReadOptions, DataFrame, DataType, SerReader};

use crate::figures::RunFigures;
use crate::pdf::{COMPONENTS, SETS};

/// The (r, z) grid of a fields table: its first bin's lower corner [m], bin sizes [m], counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapGrid {
    pub r0_m: f64,
    pub dr_m: f64,
    pub nr: usize,
    pub z0_m: f64,
    pub dz_m: f64,
    pub nz: usize,
}

/// One bin of the fields table, as far as the figures need it. Networks are indexed as
/// `cg::{ALL, WEAK, STRONG}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapBin {
    pub i: usize,
    pub k: usize,
    pub in_band: bool,
    /// NaN where the bin is not filled.
    pub omega_over_drive: f64,
    pub p_pa: [f64; 3],
    pub sigma_dev_pa: [f64; 3],
    pub f_dev: [f64; 3],
}

/// What the figures draw for one μ_p.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureData {
    pub mu: f64,
    /// The sweep row: `sweep::sweep_row` and the PDF summaries at the main θ_c.
    pub row: Vec<(String, f64)>,
    pub grid: MapGrid,
    pub bins: Vec<MapBin>,
    /// (R_c [m], z [m]) of every height with a valid erf fit, bottom to top.
    pub centres_m: Vec<(f64, f64)>,
    /// (f*, P) of the non-empty f* bins, indexed [set][component] as `pdf::SETS`,
    /// `pdf::COMPONENTS`, at the main θ_c; empty where the table has no such rows.
    pub pdf: Vec<Vec<Vec<(f64, f64)>>>,
}

impl FigureData {
    pub fn get(&self, name: &str) -> f64 {
        self.row.iter().find(|(k, _)| k == name).map_or(f64::NAN, |(_, v)| *v)
    }

    /// From a run analysed from its logs: the frames `analyze fields --pdf` writes.
    pub fn from_run(run: &RunFigures) -> anyhow::Result<FigureData> {
        let fields = crate::tables::fields_frame(&run.res)?;
        let band = crate::tables::band_frame(&run.res)?;
        let pdf = crate::tables::pdf_frame(&run.pdfs)?;
        from_frames(run.res.index.mu, run.row.clone(), &fields, &band, &pdf).context("the run's tables")
    }

    /// From a folder that `analyze fields --pdf --out DIR` and `analyze sweep --out DIR/sweep`
    /// wrote (the layout of `results/paper-cell/mu-*/` and `results/friction-sweep/mu-*/`, whose
    /// sweep row may instead be one row of a sweep table given as `sweep`).
    pub fn from_tables(dir: &Path, sweep: Option<&Path>) -> anyhow::Result<FigureData> {
        let fields = read_csv(&dir.join("fields.csv"))?;
        let band = read_csv(&dir.join("band.csv"))?;
        let pdf = read_csv(&dir.join("pdf.csv"))?;
        let sweep_path = sweep.map_or_else(|| dir.join("sweep").join("sweep.csv"), Path::to_path_buf);
        let rows = sweep_rows(&read_csv(&sweep_path)?).with_context(|| format!("{}", sweep_path.display()))?;
        let [row] = <[_; 1]>::try_from(rows).map_err(|rows: Vec<_>| {
            anyhow::anyhow!("{}: {} rows, expected the one row of this run", sweep_path.display(), rows.len())
        })?;
        let mu = row.iter().find(|(k, _)| k == "mu_p").map(|(_, v)| *v);
        let Some(mu) = mu.filter(|m| m.is_finite()) else { bail!("{}: no finite mu_p column", sweep_path.display()) };
        from_frames(mu, row, &fields, &band, &pdf).with_context(|| format!("the tables in {}", dir.display()))
    }
}

/// A CSV table written by `tables::write_both`, every column inferred from all its rows.
pub fn read_csv(path: &Path) -> anyhow::Result<DataFrame> {
    let path: PathBuf = path.to_path_buf();
    if !path.is_file() {
        bail!("{}: no such table (written by `analyze fields --pdf` / `analyze sweep`)", path.display());
    }
    CsvReadOptions::default()
        .with_has_header(true)
        .with_infer_schema_length(None)
        .try_into_reader_with_file_path(Some(path.clone()))
        .and_then(|r| r.finish())
        .with_context(|| format!("reading {}", path.display()))
}

/// A numeric column as f64, nulls as NaN.
fn column(df: &DataFrame, name: &str) -> anyhow::Result<Vec<f64>> {
    let c = df.column(name).map_err(|_| anyhow::anyhow!("no column `{name}`"))?;
    let c = c.cast(&DataType::Float64).with_context(|| format!("column `{name}` is not numeric"))?;
    Ok(c.f64()?.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

fn strings(df: &DataFrame, name: &str) -> anyhow::Result<Vec<String>> {
    let c = df.column(name).map_err(|_| anyhow::anyhow!("no column `{name}`"))?;
    let c = c.cast(&DataType::String)?;
    Ok(c.str()?.iter().map(|v| v.unwrap_or("").to_owned()).collect())
}

/// Every row of a sweep table as (name, value) in column order.
fn sweep_rows(df: &DataFrame) -> anyhow::Result<Vec<Vec<(String, f64)>>> {
    let names: Vec<String> = df.get_column_names().iter().map(|n| n.to_string()).collect();
    let cols: Vec<Vec<f64>> = names.iter().map(|n| column(df, n)).collect::<anyhow::Result<_>>()?;
    Ok((0..df.height()).map(|r| names.iter().zip(&cols).map(|(n, c)| (n.clone(), c[r])).collect()).collect())
}

/// Index of a bin from a float column that holds whole numbers.
fn index(v: f64, what: &str) -> anyhow::Result<usize> {
    if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v < 1e9 {
        Ok(v as usize)
    } else {
        bail!("{what} = {v}: not a bin index")
    }
}

/// The figures' numbers from the fields, band and PDF frames.
pub fn from_frames(
    mu: f64,
    row: Vec<(String, f64)>,
    fields: &DataFrame,
    band: &DataFrame,
    pdf: &DataFrame,
) -> anyhow::Result<FigureData> {
    let (bi, bk) = (column(fields, "bin_r")?, column(fields, "bin_z")?);
    let (r, z) = (column(fields, "r_m")?, column(fields, "z_m")?);
    let in_band = column(fields, "in_band")?;
    let omega = column(fields, "omega_over_Omega")?;
    let nets = ["", "_weak", "_strong"];
    let per_net = |q: &str, unit: &str| -> anyhow::Result<Vec<Vec<f64>>> {
        nets.iter().map(|n| column(fields, &format!("{q}{n}{unit}"))).collect()
    };
    let (p, sd, fd) = (per_net("p", "_pa")?, per_net("sigma_dev", "_pa")?, per_net("f_dev", "")?);
    let mut bins = Vec::with_capacity(fields.height());
    for b in 0..fields.height() {
        let three = |q: &[Vec<f64>]| [q[0][b], q[1][b], q[2][b]];
        bins.push(MapBin {
            i: index(bi[b], "bin_r")?,
            k: index(bk[b], "bin_z")?,
            in_band: in_band[b] != 0.0,
            omega_over_drive: omega[b],
            p_pa: three(&p),
            sigma_dev_pa: three(&sd),
            f_dev: three(&fd),
        });
    }
    let grid = grid_of(&bins, &r, &z)?;
    let (zc, valid, rc) = (column(band, "z_m")?, column(band, "valid")?, column(band, "r_c_m")?);
    let centres_m = (0..band.height()).filter(|&k| valid[k] != 0.0).map(|k| (rc[k], zc[k])).collect();
    let mut curves = vec![vec![Vec::new(); COMPONENTS.len()]; SETS.len()];
    if pdf.height() > 0 {
        let (set, comp) = (strings(pdf, "set")?, strings(pdf, "component")?);
        let (f, count, dens) = (column(pdf, "f_star")?, column(pdf, "count")?, column(pdf, "pdf")?);
        for k in 0..pdf.height() {
            let s = SETS.iter().position(|n| *n == set[k]);
            let c = COMPONENTS.iter().position(|n| *n == comp[k]);
            let (Some(s), Some(c)) = (s, c) else {
                bail!(
                    "pdf row {k}: set `{}`, component `{}` (expected one of {SETS:?}, {COMPONENTS:?})",
                    set[k],
                    comp[k]
                )
            };
            if count[k] > 0.0 {
                curves[s][c].push((f[k], dens[k]));
            }
        }
    }
    Ok(FigureData { mu, row, grid, bins, centres_m, pdf: curves })
}

/// The grid from the bins' indices and centres (every bin of the grid is a row of the table).
fn grid_of(bins: &[MapBin], r: &[f64], z: &[f64]) -> anyhow::Result<MapGrid> {
    let nr = bins.iter().map(|b| b.i + 1).max().unwrap_or(0);
    let nz = bins.iter().map(|b| b.k + 1).max().unwrap_or(0);
    if nr < 2 || nz < 2 || bins.len() != nr * nz {
        bail!("fields table: {} rows for a grid of {nr} × {nz} bins (needs every bin, at least 2 × 2)", bins.len());
    }
    let at = |i: usize, k: usize| bins.iter().position(|b| b.i == i && b.k == k);
    let (Some(a), Some(b), Some(t)) = (at(0, 0), at(nr - 1, 0), at(0, nz - 1)) else {
        bail!("fields table: corner bins missing")
    };
    let dr = (r[b] - r[a]) / (nr - 1) as f64;
    let dz = (z[t] - z[a]) / (nz - 1) as f64;
    if !(dr > 0.0 && dz > 0.0) {
        bail!("fields table: bin sizes dr = {dr} m, dz = {dz} m from its centres");
    }
    Ok(MapGrid { r0_m: r[a] - 0.5 * dr, dr_m: dr, nr, z0_m: z[a] - 0.5 * dz, dz_m: dz, nz })
}
