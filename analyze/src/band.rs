//! The shear band per height: a least-squares fit of ω(r)/Ω to ½ + ½ erf((r − R_c)/W)
//! (Fenistein et al. 2004), and the criterion for the bins that are "in the band".
//!
//! Band bins (documented in every output): the row's fit converged with R_c inside the radial
//! range and 0 < W < the range; the bin centre lies within `width_factor`·W of R_c; the bin is
//! filled with packing fraction ≥ `min_packing` (leaves out the dilute surface layer); and the
//! bin centre is at least `wall_clearance_m` from the bottom and the two cylinders (leaves out
//! the layers of glued particles).

use crate::fields::BinFields;
use crate::grid::Grid;

/// erf(x), from libm (the msun algorithm, below 1 ulp; it replaced a series and continued
/// fraction of our own that was within 77 ulp and 9 times slower: results/analysis-numerics.md).
pub fn erf(x: f64) -> f64 {
    libm::erf(x)
}

/// The fitted profile ½ + ½ erf((r − R_c)/W).
pub fn profile(r: f64, r_c: f64, w: f64) -> f64 {
    0.5 + 0.5 * erf((r - r_c) / w)
}

/// Result of fitting one row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErfFit {
    pub r_c_m: f64,
    pub w_m: f64,
    /// Standard errors from the fit's covariance (residual variance × (JᵀJ)⁻¹) [m].
    pub r_c_se_m: f64,
    pub w_se_m: f64,
    /// Root-mean-square residual [1] and number of points.
    pub rms: f64,
    pub points: usize,
}

/// The least-squares problem of `fit_erf` for the levenberg-marquardt crate: residuals
/// profile(r; R_c, W) − y and their Jacobian in (R_c, W).
struct ErfProblem<'a> {
    pts: &'a [(f64, f64)],
    params: nalgebra::Vector2<f64>,
}

impl levenberg_marquardt::LeastSquaresProblem<f64, nalgebra::Dyn, nalgebra::U2> for ErfProblem<'_> {
    type ResidualStorage = nalgebra::Owned<f64, nalgebra::Dyn>;
    type JacobianStorage = nalgebra::Owned<f64, nalgebra::Dyn, nalgebra::U2>;
    type ParameterStorage = nalgebra::Owned<f64, nalgebra::U2>;

    fn set_params(&mut self, x: &nalgebra::Vector2<f64>) {
        self.params = *x;
    }

    fn params(&self) -> nalgebra::Vector2<f64> {
        self.params
    }

    fn residuals(&self) -> Option<nalgebra::DVector<f64>> {
        let (r_c, w) = (self.params[0], self.params[1]);
        (w > 0.0).then(|| {
            nalgebra::DVector::from_iterator(self.pts.len(), self.pts.iter().map(|&(r, y)| profile(r, r_c, w) - y))
        })
    }

    fn jacobian(&self) -> Option<nalgebra::OMatrix<f64, nalgebra::Dyn, nalgebra::U2>> {
        let (r_c, w) = (self.params[0], self.params[1]);
        if w <= 0.0 {
            return None;
        }
        let mut j = nalgebra::OMatrix::<f64, nalgebra::Dyn, nalgebra::U2>::zeros(self.pts.len());
        for (k, &(r, _)) in self.pts.iter().enumerate() {
            let x = (r - r_c) / w;
            let e = (-x * x).exp() / (w * std::f64::consts::PI.sqrt());
            j[(k, 0)] = -e;
            j[(k, 1)] = -e * x;
        }
        Some(j)
    }
}

/// Levenberg–Marquardt fit of (r, y) to `profile` (the levenberg-marquardt crate, MINPACK's
/// algorithm, to its tolerances of 1e-15). None when there are fewer than 4 points, the data do
/// not cross ½, or the fit fails to converge.
pub fn fit_erf(points: &[(f64, f64)]) -> Option<ErfFit> {
    let pts: Vec<(f64, f64)> = points.iter().copied().filter(|(r, y)| r.is_finite() && y.is_finite()).collect();
    if pts.len() < 4 {
        return None;
    }
    // Start: R_c where the data first cross ½; W from the 25 %–75 % crossings.
    let crossing = |level: f64| -> Option<f64> {
        pts.windows(2).find_map(|w| {
            let ((r0, y0), (r1, y1)) = (w[0], w[1]);
            ((y0 - level) * (y1 - level) <= 0.0 && y0 != y1).then(|| r0 + (level - y0) * (r1 - r0) / (y1 - y0))
        })
    };
    let span = pts.last()?.0 - pts[0].0;
    let r_c0 = crossing(0.5)?;
    let w0 = match (crossing(0.25), crossing(0.75)) {
        (Some(a), Some(b)) if (b - a).abs() > 0.0 => (b - a).abs() / (2.0 * 0.476_936_276),
        _ => span / 10.0,
    };
    let problem = ErfProblem { pts: &pts, params: nalgebra::Vector2::new(r_c0, w0) };
    let (problem, report) = levenberg_marquardt::LevenbergMarquardt::new()
        .with_ftol(1e-15)
        .with_xtol(1e-15)
        .with_gtol(1e-15)
        .minimize(problem);
    let (r_c, w) = (problem.params[0], problem.params[1]);
    if !(report.termination.was_successful() && w > 0.0 && w.is_finite() && r_c.is_finite()) {
        return None;
    }
    let cost: f64 = pts.iter().map(|&(r, y)| (y - profile(r, r_c, w)).powi(2)).sum();
    // JᵀJ = [[a, b], [b, c]] at the solution, J the Jacobian of the model in (R_c, W).
    let sqrt_pi = std::f64::consts::PI.sqrt();
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for &(r, _) in &pts {
        let x = (r - r_c) / w;
        let e = (-x * x).exp() / (w * sqrt_pi);
        let (j0, j1) = (-e, -e * x);
        a += j0 * j0;
        b += j0 * j1;
        c += j1 * j1;
    }
    let n = pts.len();
    let det = a * c - b * b;
    let s2 = cost / (n as f64 - 2.0);
    let (se_r, se_w) = if det > 0.0 { ((s2 * c / det).sqrt(), (s2 * a / det).sqrt()) } else { (f64::NAN, f64::NAN) };
    Some(ErfFit { r_c_m: r_c, w_m: w, r_c_se_m: se_r, w_se_m: se_w, rms: (cost / n as f64).sqrt(), points: n })
}

/// The band criterion's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandCriterion {
    pub width_factor: f64,
    pub min_packing: f64,
    pub wall_clearance_m: f64,
    /// Radii of the inner and outer cylinder and height of the bottom [m].
    pub r_inner_m: f64,
    pub r_outer_m: f64,
    pub z_bottom_m: f64,
}

impl BandCriterion {
    pub fn describe(&self) -> String {
        format!(
            "band bins: |r - R_c(z)| <= {} W(z) from the erf fit of omega/Omega per row, packing fraction >= {}, \
             centre >= {:.3e} m from the bottom and both cylinders",
            self.width_factor, self.min_packing, self.wall_clearance_m
        )
    }
}

/// Fit per row of `fields`; `None` where the fit fails or is not a band inside the range.
pub fn fit_rows(grid: &Grid, fields: &[BinFields]) -> Vec<Option<ErfFit>> {
    let r_lo = grid.r0;
    let r_hi = grid.r0 + grid.nr as f64 * grid.dr;
    (0..grid.nz)
        .map(|k| {
            let pts: Vec<(f64, f64)> = (0..grid.nr)
                .map(|i| &fields[k * grid.nr + i])
                .filter(|f| f.filled)
                .map(|f| (f.r_m, f.omega_over_drive))
                .collect();
            fit_erf(&pts).filter(|f| f.r_c_m > r_lo && f.r_c_m < r_hi && f.w_m < r_hi - r_lo)
        })
        .collect()
}

/// Whether bin `f` is in the band given its row's fit.
pub fn in_band(f: &BinFields, fit: Option<&ErfFit>, c: &BandCriterion) -> bool {
    let Some(fit) = fit else { return false };
    f.filled
        && (f.r_m - fit.r_c_m).abs() <= c.width_factor * fit.w_m
        && f.packing_fraction >= c.min_packing
        && f.z_m - c.z_bottom_m >= c.wall_clearance_m
        && f.r_m - c.r_inner_m >= c.wall_clearance_m
        && c.r_outer_m - f.r_m >= c.wall_clearance_m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_reference_values() {
        // Reference values of erf (Abramowitz & Stegun Table 7.1, and erf(3) = 1 − 2.209e-5).
        for (x, e) in [
            (0.0, 0.0),
            (0.1, 0.112_462_916_018_284_9),
            (0.5, 0.520_499_877_813_046_5),
            (1.0, 0.842_700_792_949_714_9),
            (2.0, 0.995_322_265_018_952_7),
            (2.5, 0.999_593_047_982_555),
            (3.0, 0.999_977_909_503_001_4),
            (4.0, 0.999_999_984_582_742_1),
        ] {
            assert!((erf(x) - e).abs() < 2e-15, "erf({x}) = {} vs {e}", erf(x));
            assert!((erf(-x) + e).abs() < 2e-15);
        }
    }

    #[test]
    fn an_exact_erf_profile_is_fitted_back() {
        let pts: Vec<(f64, f64)> =
            (0..20).map(|i| 0.01 + 0.0025 * i as f64).map(|r| (r, profile(r, 0.0361, 0.0042))).collect();
        let f = fit_erf(&pts).unwrap();
        assert!((f.r_c_m - 0.0361).abs() < 1e-10 && (f.w_m - 0.0042).abs() < 1e-10, "{f:?}");
        assert!(f.rms < 1e-10);
    }

    #[test]
    fn a_flat_profile_has_no_band() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (0.01 * i as f64, 0.9)).collect();
        assert!(fit_erf(&pts).is_none());
    }
}
