//! band.rs's erf, profile and fit_erf as they were at aa04fdf (the baseline).

/// erf(x) to about 1e-15: Taylor series for |x| < 2.5, continued fraction of erfc beyond.
pub fn erf(x: f64) -> f64 {
    if x.is_nan() {
        return x;
    }
    let a = x.abs();
    let v = if a < 2.5 {
        let (mut term, mut sum, x2) = (a, a, a * a);
        for n in 1..200 {
            term *= -x2 / n as f64;
            let add = term / (2 * n + 1) as f64;
            sum += add;
            if add.abs() < 1e-17 * sum.abs() {
                break;
            }
        }
        sum * 2.0 / std::f64::consts::PI.sqrt()
    } else if a > 27.0 {
        1.0
    } else {
        // erfc(a) = exp(−a²)/√π · 1/(a + (1/2)/(a + 1/(a + (3/2)/(a + 2/(a + …))))), evaluated
        // from the tail.
        let mut f = a;
        for k in (1..80).rev() {
            f = a + (k as f64 * 0.5) / f;
        }
        1.0 - (-a * a).exp() / (std::f64::consts::PI.sqrt() * f)
    };
    v.copysign(x)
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

/// Levenberg–Marquardt fit of (r, y) to `profile`. None when there are fewer than 4 points,
/// the data do not cross ½, or the fit fails to converge.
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
    let mut r_c = crossing(0.5)?;
    let mut w = match (crossing(0.25), crossing(0.75)) {
        (Some(a), Some(b)) if (b - a).abs() > 0.0 => (b - a).abs() / (2.0 * 0.476_936_276),
        _ => span / 10.0,
    };
    let ssr = |r_c: f64, w: f64| pts.iter().map(|&(r, y)| (y - profile(r, r_c, w)).powi(2)).sum::<f64>();
    let mut cost = ssr(r_c, w);
    let mut lambda = 1e-3;
    let sqrt_pi = std::f64::consts::PI.sqrt();
    // Normal equations: JᵀJ = [[a, b], [b, c]] and Jᵀ(y − model), J the Jacobian of the model.
    let normal = |r_c: f64, w: f64| -> ([f64; 3], [f64; 2]) {
        let (mut a, mut b, mut c, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(r, y) in &pts {
            let x = (r - r_c) / w;
            let e = (-x * x).exp() / (w * sqrt_pi);
            let (j0, j1) = (-e, -e * x);
            let res = y - profile(r, r_c, w);
            a += j0 * j0;
            b += j0 * j1;
            c += j1 * j1;
            g0 += j0 * res;
            g1 += j1 * res;
        }
        ([a, b, c], [g0, g1])
    };
    let mut converged = false;
    for _ in 0..200 {
        let ([a, b, c], [g0, g1]) = normal(r_c, w);
        let (a2, c2) = (a * (1.0 + lambda), c * (1.0 + lambda));
        let det = a2 * c2 - b * b;
        if det.abs() < f64::MIN_POSITIVE {
            break;
        }
        let d0 = (c2 * g0 - b * g1) / det;
        let d1 = (a2 * g1 - b * g0) / det;
        let (nr, nw) = (r_c + d0, w + d1);
        let new_cost = if nw > 0.0 { ssr(nr, nw) } else { f64::INFINITY };
        if new_cost <= cost {
            let small = d0.abs() < 1e-12 * (1.0 + r_c.abs()) && d1.abs() < 1e-12 * (1.0 + w.abs());
            (r_c, w, cost) = (nr, nw, new_cost);
            lambda = (lambda * 0.3).max(1e-12);
            if small || cost < 1e-30 {
                converged = true;
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e12 {
                converged = true; // no further descent: at the minimum to rounding
                break;
            }
        }
    }
    if !(converged && w > 0.0 && w.is_finite() && r_c.is_finite()) {
        return None;
    }
    let n = pts.len();
    let ([a, b, c], _) = normal(r_c, w);
    let det = a * c - b * b;
    let s2 = cost / (n as f64 - 2.0);
    let (se_r, se_w) = if det > 0.0 { ((s2 * c / det).sqrt(), (s2 * a / det).sqrt()) } else { (f64::NAN, f64::NAN) };
    Some(ErfFit { r_c_m: r_c, w_m: w, r_c_se_m: se_r, w_se_m: se_w, rms: (cost / n as f64).sqrt(), points: n })
}
