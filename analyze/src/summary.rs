//! The short result of one run that `analyze LOG [--pdf]` prints: the window, the band at the
//! surface row, the band averages with their block errors and, with the PDFs, their summary.
//!
//! Every number comes from the same rows as the sweep table (`sweep::sweep_row`,
//! `pdf::summary`), so the printed result and `sweep.csv` can never disagree.

use crate::analysis::RunResult;
use crate::pdf::Pdfs;

/// Band averages printed, as (column of the sweep row, label, unit, scale to the printed unit).
const BAND: [(&str, &str, &str, f64); 6] = [
    ("p_pa", "p", "Pa", 1.0),
    ("mu_macro", "mu_macro", "", 1.0),
    ("f_v", "F_v", "", 1.0),
    ("f_dev", "F_dev", "", 1.0),
    ("coordination", "coordination", "", 1.0),
    ("inertial_number", "I", "", 1.0),
];

/// PDF summaries printed per force component, as (suffix of the `pdf::summary` column, label).
/// The mean of the whole set is 1 by the normalisation of f*; those of the compressive and
/// tensile sets are what the paper's Figs. 7 and 8 compare.
const PDF: [(&str, &str); 6] = [
    ("all_variance", "variance"),
    ("all_weak_fraction", "weak fraction"),
    ("all_p_head", "P(f* = 0.05)"),
    ("all_tail_slope", "tail slope"),
    ("compressive_mean", "mean compressive"),
    ("tensile_mean", "tensile"),
];

fn get(row: &[(String, f64)], name: &str) -> f64 {
    row.iter().find(|(k, _)| k == name).map_or(f64::NAN, |(_, v)| *v)
}

/// `value ± error` with the error's leading digits deciding the precision (two significant
/// digits of the error, at least 3 of the value when the error is not finite).
pub fn value_with_error(v: f64, se: f64) -> String {
    if !v.is_finite() {
        return "n/a".to_owned();
    }
    if !(se.is_finite() && se > 0.0) {
        return format!("{v:.4} ± n/a");
    }
    let decimals = (1.0 - se.log10().floor()).clamp(0.0, 12.0) as usize;
    format!("{v:.decimals$} ± {se:.decimals$}")
}

/// The short result of a run; `pdf` adds the PDF summary at the first θ_c of the PDFs.
pub fn run_summary(res: &RunResult, pdf: Option<&Pdfs>) -> String {
    let row = crate::sweep::sweep_row(res);
    let w = &res.window;
    let mut s = format!(
        "run: mu_p = {}, {} log(s), shear started at {:.3} s\nwindow: {:.3} .. {:.3} s, {} snapshots in {} blocks ({})\n",
        res.index.mu,
        res.index.logs.len(),
        res.index.shear_start_s,
        w.from_s,
        w.to_s,
        w.snapshots,
        res.blocks.len(),
        w.criterion
    );
    let band_bins = res.band.iter().filter(|b| **b).count();
    let z = get(&row, "surface_z_m");
    if z.is_finite() {
        s += &format!(
            "band at the surface row (z = {:.1} mm): R_c = {} mm, W = {} mm; {band_bins} band bins\n",
            1e3 * z,
            value_with_error(1e3 * get(&row, "r_c_surface_m"), 1e3 * get(&row, "r_c_surface_se_m")),
            value_with_error(1e3 * get(&row, "w_surface_m"), 1e3 * get(&row, "w_surface_se_m")),
        );
    } else {
        s += &format!("band: no row of bins could be fitted (no shear band in the window); {band_bins} band bins\n");
    }
    s += "band averages (± block standard error):\n";
    for (col, label, unit, scale) in BAND {
        let v = value_with_error(scale * get(&row, col), scale * get(&row, &format!("{col}_se")));
        s += &format!("  {label:<13} {v}{}\n", if unit.is_empty() { String::new() } else { format!(" {unit}") });
    }
    if let Some(p) = pdf {
        let pr = crate::pdf::summary(p, 0);
        s += &format!(
            "force PDFs of the band contacts (f* = force over its mean, docs/analysis.md; theta_c = {} deg):\n",
            p.thetas_deg.first().copied().unwrap_or(f64::NAN)
        );
        for comp in crate::pdf::COMPONENTS {
            let count = get(&pr, &format!("{comp}_all_count"));
            if count.is_nan() || count <= 0.0 {
                s += &format!("  {comp:<10} no contacts\n");
                continue;
            }
            let mut parts = Vec::new();
            for (suffix, label) in PDF {
                let name = format!("{comp}_{suffix}");
                parts.push(format!("{label} {}", value_with_error(get(&pr, &name), get(&pr, &format!("{name}_se")))));
            }
            let name = format!("{comp}_compressive_minus_tensile");
            parts.push(format!("difference {}", value_with_error(get(&pr, &name), get(&pr, &format!("{name}_se")))));
            s += &format!("  {comp:<10} {}\n", parts.join(", "));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::value_with_error;

    #[test]
    fn value_with_error_keeps_two_digits_of_the_error() {
        assert_eq!(value_with_error(0.122004, 0.001022), "0.1220 ± 0.0010");
        assert_eq!(value_with_error(90.1022, 0.5256), "90.10 ± 0.53");
        assert_eq!(value_with_error(1234.4, 25.0), "1234 ± 25");
        assert_eq!(value_with_error(f64::NAN, 0.1), "n/a");
        assert_eq!(value_with_error(1.5, f64::NAN), "1.5000 ± n/a");
    }
}
