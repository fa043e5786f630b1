//! The analysis' former numerics (erf by series and continued fraction, Jacobi eigen-decomposition,
//! a hand-written Levenberg-Marquardt fit of the band's erf profile; src/old_*.rs as they were in
//! analyze at aa04fdf) against the maintained crates that replaced them (libm, nalgebra,
//! levenberg-marquardt): accuracy and time per call. Output: results/analysis-numerics.md.
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{Dyn, Matrix3, OMatrix, OVector, Owned, U2, Vector2};
#[allow(dead_code)]
mod old_band;
#[allow(dead_code)]
mod old_tensor;
use old_band::{erf, fit_erf, profile};
use old_tensor::eigen_symmetric;
use std::time::Instant;

struct Rng(u64);
impl Rng {
    fn u(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn g(&mut self) -> f64 {
        let (a, b) = (self.u().max(1e-300), self.u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

struct Erf {
    pts: Vec<(f64, f64)>,
    p: Vector2<f64>,
}
impl LeastSquaresProblem<f64, Dyn, U2> for Erf {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U2>;
    type ParameterStorage = Owned<f64, U2>;
    fn set_params(&mut self, x: &Vector2<f64>) {
        self.p = *x;
    }
    fn params(&self) -> Vector2<f64> {
        self.p
    }
    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        let (rc, w) = (self.p[0], self.p[1]);
        Some(OVector::<f64, Dyn>::from_iterator(self.pts.len(), self.pts.iter().map(|&(r, y)| profile(r, rc, w) - y)))
    }
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U2>> {
        let (rc, w) = (self.p[0], self.p[1]);
        let mut j = OMatrix::<f64, Dyn, U2>::zeros(self.pts.len());
        for (k, &(r, _)) in self.pts.iter().enumerate() {
            let x = (r - rc) / w;
            let e = (-x * x).exp() / (w * std::f64::consts::PI.sqrt());
            j[(k, 0)] = -e;
            j[(k, 1)] = -e * x;
        }
        Some(j)
    }
}

fn main() {
    // 1. erf
    let n = 2_000_000;
    let xs: Vec<f64> = (0..n).map(|k| -6.0 + 12.0 * k as f64 / n as f64).collect();
    let (mut maxd, mut maxulp) = (0.0f64, 0u64);
    for &x in &xs {
        let (a, b) = (erf(x), libm::erf(x));
        maxd = maxd.max((a - b).abs());
        maxulp = maxulp.max((a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs());
    }
    let t = Instant::now();
    let s1: f64 = xs.iter().map(|&x| erf(x)).sum();
    let ours = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let s2: f64 = xs.iter().map(|&x| libm::erf(x)).sum();
    let theirs = t.elapsed().as_secs_f64();
    println!("erf: {n} points in [-6, 6]: max |ours - libm| = {maxd:.3e}, max {maxulp} ulp; ns per call ours {:.1}, libm {:.1} (sums {s1:.6} {s2:.6})", 1e9 * ours / n as f64, 1e9 * theirs / n as f64);

    // 2. eigen
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let m = 200_000;
    let mats: Vec<[[f64; 3]; 3]> = (0..m)
        .map(|k| {
            let mut a = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in i..3 {
                    let v = rng.g() * if k % 3 == 0 { 1e-3 } else { 1.0 };
                    a[i][j] = v;
                    a[j][i] = v;
                }
            }
            if k % 5 == 0 {
                a[0][1] = 0.0;
                a[1][0] = 0.0; // partly diagonal
            }
            a
        })
        .collect();
    let (mut maxval, mut maxvec) = (0.0f64, 0.0f64);
    for a in &mats {
        let e = eigen_symmetric(a);
        let na = Matrix3::from_fn(|i, j| a[i][j]);
        let se = na.symmetric_eigen();
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&i, &j| se.eigenvalues[i].total_cmp(&se.eigenvalues[j]));
        let scale = e.values.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        for k in 0..3 {
            maxval = maxval.max((e.values[k] - se.eigenvalues[idx[k]]).abs() / scale);
            let v = se.eigenvectors.column(idx[k]);
            let d = (e.vectors[k][0] * v[0] + e.vectors[k][1] * v[1] + e.vectors[k][2] * v[2]).abs();
            // Only where the eigenvalue is separated from the others (else the vector is not unique).
            let gap = (0..3).filter(|&l| l != k).map(|l| (e.values[k] - e.values[l]).abs()).fold(f64::INFINITY, f64::min);
            if gap > 1e-6 * scale {
                maxvec = maxvec.max(1.0 - d);
            }
        }
    }
    let t = Instant::now();
    let mut acc = 0.0;
    for a in &mats {
        acc += eigen_symmetric(a).values[0];
    }
    let ours = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut acc2 = 0.0;
    for a in &mats {
        acc2 += Matrix3::from_fn(|i, j| a[i][j]).symmetric_eigen().eigenvalues.min();
    }
    let theirs = t.elapsed().as_secs_f64();
    println!("eigen: {m} random symmetric 3x3: max |dlambda|/max|lambda| = {maxval:.3e}, max 1-|e.e'| = {maxvec:.3e}; ns per matrix ours {:.0}, nalgebra {:.0} ({acc:.3} {acc2:.3})", 1e9 * ours / m as f64, 1e9 * theirs / m as f64);

    // 3. erf fits: profiles like the band's (R_c 20-40 mm, W 2-8 mm, 12-25 bins of 2 mm, noise 0-3 %).
    let (mut maxr, mut maxw, mut fails_ours, mut fails_theirs, mut worse, mut better) = (0.0f64, 0.0f64, 0, 0, 0, 0);
    let mut crossing_fails = 0;
    let mut t_ours = 0.0;
    let mut t_theirs = 0.0;
    let fits = 20_000;
    for k in 0..fits {
        let (rc, w) = (0.02 + 0.02 * rng.u(), 0.002 + 0.006 * rng.u());
        let nb = 12 + (k % 14);
        let noise = 0.03 * rng.u();
        let pts: Vec<(f64, f64)> = (0..nb).map(|b| {
            let r = 0.008 + 0.002 * (b as f64 + 0.5);
            (r, profile(r, rc, w) + noise * rng.g())
        }).collect();
        let t = Instant::now();
        let ours = fit_erf(&pts);
        t_ours += t.elapsed().as_secs_f64();
        let Some(o) = ours else {
            fails_ours += 1;
            let crosses = pts.windows(2).any(|w| (w[0].1 - 0.5) * (w[1].1 - 0.5) <= 0.0 && w[0].1 != w[1].1);
            if crosses {
                let problem = Erf { pts: pts.clone(), p: Vector2::new(rc, w) };
                let (res, report) = LevenbergMarquardt::new().minimize(problem);
                if fails_ours <= 5 || report.termination.was_successful() && res.p[1] > 0.0 && fails_ours % 200 == 0 {
                    eprintln!("ours failed with a crossing: nb {nb} noise {noise:.3} true ({rc:.4}, {w:.4}); crate {:?} -> ({:.4}, {:.4})", report.termination, res.p[0], res.p[1]);
                }
                if report.termination.was_successful() && res.p[1] > 0.0 { crossing_fails += 1; }
            }
            continue;
        };
        // The crate, from the same kind of start (our start rule is internal: start 10 % off ours).
        let t = Instant::now();
        let problem = Erf { pts: pts.clone(), p: Vector2::new(o.r_c_m * 1.1, o.w_m * 0.9) };
        let (res, report) = LevenbergMarquardt::new().with_ftol(1e-15).with_xtol(1e-15).with_gtol(1e-15).minimize(problem);
        t_theirs += t.elapsed().as_secs_f64();
        if !report.termination.was_successful() {
            fails_theirs += 1;
            continue;
        }
        let (r2, w2) = (res.p[0], res.p[1]);
        let ssr = |rc: f64, w: f64| pts.iter().map(|&(r, y)| (y - profile(r, rc, w)).powi(2)).sum::<f64>();
        if ssr(r2, w2) < ssr(o.r_c_m, o.w_m) * (1.0 - 1e-12) {
            worse += 1;
        }
        if ssr(o.r_c_m, o.w_m) < ssr(r2, w2) * (1.0 - 1e-12) {
            better += 1;
        }
        maxr = maxr.max((r2 - o.r_c_m).abs() / o.r_c_m);
        maxw = maxw.max((w2 - o.w_m).abs() / o.w_m);
    }
    println!(
        "erf fits: {fits} noisy band profiles: ours gave no fit for {fails_ours} ({crossing_fails} of them with a 1/2 crossing that the crate fits from the true values; the rest have no crossing, so no start); on the other {}: max rel diff R_c {maxr:.3e}, W {maxw:.3e}; the crate failed {fails_theirs}; the crate's SSR lower in {worse}, ours lower in {better} (beyond 1e-12 relative); us per fit ours {:.1}, crate {:.1}",
        fits - fails_ours,
        1e6 * t_ours / fits as f64,
        1e6 * t_theirs / (fits - fails_ours) as f64
    );
}
