//! `analyze sweep`: one row per μ_p from the logs of a friction sweep (Fig. 3's data).
//!
//! Logs are grouped into runs by their μ_p (a branch and its continuations form one run). Each
//! band quantity is the volume-weighted mean over the band bins of the per-bin value; its
//! standard error is the block standard error of the same mean (band mask of the whole window).

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::analysis::{Options, RunResult, analyze_run, band_mean, surface_row};
use crate::cg::{ALL, STRONG, WEAK};
use crate::fields::BinFields;
use crate::steady::block_se;

type Quantity = (&'static str, fn(&BinFields) -> f64);

/// Band quantities of the sweep table.
pub const QUANTITIES: [Quantity; 18] = [
    ("mu_macro", |f| f.mu_macro(ALL)),
    ("s_d_weak", |f| f.s_d(WEAK)),
    ("s_d_strong", |f| f.s_d(STRONG)),
    ("mu_macro_weak", |f| f.mu_macro(WEAK)),
    ("mu_macro_strong", |f| f.mu_macro(STRONG)),
    ("f_dev", |f| f.net[ALL].f_dev),
    ("f_dev_weak", |f| f.net[WEAK].f_dev),
    ("f_dev_strong", |f| f.net[STRONG].f_dev),
    ("f_v", |f| f.net[ALL].f_v),
    ("f_v_weak", |f| f.net[WEAK].f_v),
    ("f_v_strong", |f| f.net[STRONG].f_v),
    ("coordination", |f| f.coordination),
    ("packing_fraction", |f| f.packing_fraction),
    ("p_pa", |f| f.net[ALL].p_pa),
    ("sigma_dev_pa", |f| f.net[ALL].sigma_dev_pa),
    ("gamma_dot_per_s", |f| f.gamma_dot_per_s),
    ("inertial_number", |f| f.inertial_number),
    ("weak_fraction", |f| f.net[WEAK].ends / f.net[ALL].ends),
];

/// Groups logs into runs by (μ_p, dt): a branch and its continuations share both; logs that
/// differ in either are different runs (a friction sweep, or a time-step ladder). Sorted by
/// μ_p, then dt.
pub fn group_runs(logs: &[PathBuf]) -> anyhow::Result<Vec<(f64, Vec<PathBuf>)>> {
    let mut groups: BTreeMap<(u64, u64), (f64, f64, Vec<PathBuf>)> = BTreeMap::new();
    for log in logs {
        let mut r = shearcell_proto::LogReader::open(log)?.with_topics(&[shearcell_proto::Topic::Scene]);
        let m = r
            .next_message()?
            .ok_or_else(|| anyhow::anyhow!("{}: no /scene message: not a shearcell log", log.display()))?;
        let scene: shearcell_proto::v1::Scene = r.decode(&m)?;
        let mu = crate::analysis::scene_mu(&scene);
        groups.entry((mu.to_bits(), scene.dt_s.to_bits())).or_insert((mu, scene.dt_s, Vec::new())).2.push(log.clone());
    }
    let mut v: Vec<(f64, f64, Vec<PathBuf>)> = groups.into_values().collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    Ok(v.into_iter().map(|(mu, _, logs)| (mu, logs)).collect())
}

/// One sweep row from an analysed run: `mu_p`, `snapshots`, window, then value and `_se` for
/// each quantity, R_c and W at the surface row.
pub fn sweep_row(res: &RunResult) -> Vec<(String, f64)> {
    let mut row = vec![
        ("mu_p".to_owned(), res.index.mu),
        ("dt_s".to_owned(), res.index.scene.dt_s),
        ("tc_over_dt".to_owned(), res.index.scene.derived.as_ref().map_or(f64::NAN, |d| d.steps_per_contact)),
        ("snapshots".to_owned(), res.window.snapshots as f64),
        ("window_from_s".to_owned(), res.window.from_s),
        ("window_to_s".to_owned(), res.window.to_s),
        ("band_bins".to_owned(), res.band.iter().filter(|b| **b).count() as f64),
        ("shear_s".to_owned(), res.index.snapshots.last().map_or(f64::NAN, |s| s.1 - res.index.shear_start_s)),
        ("sim_wall_s".to_owned(), res.index.wall_s),
        ("energy_residual_rel".to_owned(), crate::analysis::audit_residual(&res.index)),
    ];
    for (name, q) in QUANTITIES {
        row.push((name.to_owned(), band_mean(&res.fields, &res.band, q)));
        let blocks: Vec<f64> = res.blocks.iter().map(|b| band_mean(b, &res.band, q)).collect();
        row.push((format!("{name}_se"), block_se(&blocks)));
    }
    let nan = f64::NAN;
    let surface = surface_row(res);
    let fit = surface.and_then(|k| res.fits[k]);
    let se = |q: fn(&crate::band::ErfFit) -> f64| -> f64 {
        let Some(k) = surface else { return nan };
        block_se(&res.block_fits.iter().map(|b| b[k].as_ref().map_or(nan, q)).collect::<Vec<_>>())
    };
    row.push(("surface_z_m".to_owned(), surface.map_or(nan, |k| res.grid.z_center(k))));
    row.push(("r_c_surface_m".to_owned(), fit.map_or(nan, |f| f.r_c_m)));
    row.push(("r_c_surface_se_m".to_owned(), se(|f| f.r_c_m)));
    row.push(("w_surface_m".to_owned(), fit.map_or(nan, |f| f.w_m)));
    row.push(("w_surface_se_m".to_owned(), se(|f| f.w_m)));
    row
}

/// Analyses every μ_p group.
pub fn sweep(logs: &[PathBuf], opts: &Options) -> anyhow::Result<Vec<RunResult>> {
    let groups = group_runs(logs)?;
    let mut out = Vec::new();
    for (mu, logs) in groups {
        eprintln!("analyze: mu_p = {mu}: {} log(s)", logs.len());
        out.push(analyze_run(&logs, opts)?);
    }
    Ok(out)
}

/// The sweep table as text (value ± standard error) for the terminal.
pub fn print_table(rows: &[Vec<(String, f64)>]) -> String {
    let cols = [
        "mu_macro",
        "s_d_strong",
        "s_d_weak",
        "f_dev",
        "f_dev_strong",
        "f_dev_weak",
        "f_v",
        "coordination",
        "packing_fraction",
    ];
    let mut s = format!("{:>7} {:>5}", "mu_p", "snaps");
    for c in cols {
        s += &format!(" {c:>20}");
    }
    s += &format!(" {:>20} {:>20}\n", "R_c_surface_mm", "W_surface_mm");
    for row in rows {
        let get = |n: &str| row.iter().find(|(k, _)| k == n).map_or(f64::NAN, |(_, v)| *v);
        s += &format!("{:>7} {:>5}", get("mu_p"), get("snapshots"));
        for c in cols {
            s += &format!(" {:>20}", format!("{:.4} ± {:.4}", get(c), get(&format!("{c}_se"))));
        }
        s += &format!(
            " {:>20} {:>20}\n",
            format!("{:.2} ± {:.2}", 1e3 * get("r_c_surface_m"), 1e3 * get("r_c_surface_se_m")),
            format!("{:.2} ± {:.2}", 1e3 * get("w_surface_m"), 1e3 * get("w_surface_se_m"))
        );
    }
    s
}
