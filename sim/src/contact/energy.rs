//! Energy bookkeeping of one contact over one step, for the energy audit.
//!
//! Over a step the contact takes the work −f·v_ij dt from the particles (f on i, v_ij the
//! contact velocity). Part of it is stored in the springs, the rest is dissipated:
//! - normal: the dashpot (and the no-attraction clip) dissipate (k_n δ − f_n) v_n dt, which is
//!   γ_n v_n² dt while unclipped and k_n δ v_n dt while clipped; the stored ½ k_n δ² is measured
//!   from positions, so its mismatch with the integrated spring power is the time-integration
//!   error the audit reports;
//! - tangential: −f_t·v_t dt minus the change of ½ k_t |ξ|² (γ_t |v_t|² dt while sticking up to
//!   O(dt²), the Coulomb work while sliding); a spring dropped when its contact opens
//!   dissipates its ½ k_t |ξ|².
//!
//! Rolling and torsion resistance are not audited.

use glam::DVec3;

use crate::contact::{ContactResult, Geometry, Law};

/// Energy dissipated by a contact in this step [J]; `spring_prev` is the spring carried in (its
/// rotation into the new tangent plane keeps its length).
#[inline]
pub fn dissipated(law: &Law, g: &Geometry, v_ij: DVec3, spring_prev: DVec3, r: &ContactResult, dt: f64) -> f64 {
    let v_n = v_ij.dot(g.n);
    let f_n = r.f_normal.dot(g.n);
    let normal = (law.normal.kn * g.overlap - f_n) * v_n * dt;
    if !law.has_friction() {
        return normal;
    }
    let v_t = v_ij - v_n * g.n;
    let stored = 0.5 * law.tangential.kt * (r.spring.length_squared() - spring_prev.length_squared());
    normal - r.f_tangential.dot(v_t) * dt - stored
}

/// Energy of a tangential spring dropped when its contact opens [J].
#[inline(always)]
pub fn dropped_spring(law: &Law, spring: DVec3) -> f64 {
    0.5 * law.tangential.kt * spring.length_squared()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ContactParams;

    fn law(mu: f64) -> Law {
        Law::from_params(&ContactParams {
            kn: 100.0,
            kt: 30.0,
            gamma_n: 0.01,
            gamma_t: 0.002,
            mu,
            no_attraction: true,
            rolling: None,
            torsion: None,
        })
    }

    #[test]
    fn dashpot_dissipation_is_gamma_vn_squared() {
        let l = law(0.0);
        let g = Geometry { n: DVec3::Z, overlap: 1e-5, lever_i: 1e-3, lever_j: 1e-3 };
        let v = DVec3::new(0.0, 0.0, -0.01);
        let r = l.evaluate(&g, v, DVec3::ZERO, 1e-6);
        let d = dissipated(&l, &g, v, DVec3::ZERO, &r, 1e-6);
        assert!((d - 0.01 * 1e-4 * 1e-6).abs() < 1e-20, "{d}");
    }

    #[test]
    fn sticking_tangential_dissipation_is_gamma_vt_squared_to_order_dt_squared() {
        let l = law(10.0);
        let g = Geometry { n: DVec3::Z, overlap: 1e-5, lever_i: 1e-3, lever_j: 1e-3 };
        let v = DVec3::new(0.02, 0.0, 0.0);
        let dt = 1e-6;
        let r = l.evaluate(&g, v, DVec3::new(1e-7, 0.0, 0.0), dt);
        assert!(!r.sliding);
        let d = dissipated(&l, &g, v, DVec3::new(1e-7, 0.0, 0.0), &r, dt);
        let expect = 0.002 * 4e-4 * dt;
        assert!((d - expect).abs() <= 0.5 * 30.0 * 4e-4 * dt * dt * 1.01, "{d} vs {expect}");
    }

    /// The pair loop's one-pass evaluation books the same dissipation as this module's
    /// definition, for sticking, sliding, fresh and clipped contacts.
    #[test]
    fn evaluate_with_energy_matches_the_definition() {
        let mut rng = crate::rng::Rng::seed_from(11);
        let mut v3 = |s: f64| DVec3::new(rng.uniform_in(-s, s), rng.uniform_in(-s, s), rng.uniform_in(-s, s));
        for mu in [0.0, 0.05, 1.0] {
            let l = law(mu);
            for k in 0..200 {
                let n = v3(1.0).normalize();
                let g = Geometry { n, overlap: 1e-5 * (1 + k % 7) as f64, lever_i: 1e-3, lever_j: 0.8e-3 };
                let v = v3(0.05);
                let prev = if k % 5 == 0 { DVec3::ZERO } else { v3(2e-5) };
                let dt = 1e-6;
                let (r, d) = l.evaluate_with_energy(&g, v, prev, dt);
                assert_eq!(r, l.evaluate(&g, v, prev, dt));
                let want = dissipated(&l, &g, v, prev, &r, dt);
                let scale = (l.normal.kn * g.overlap + r.f_tangential.length()) * v.length() * dt
                    + l.tangential.kt * prev.length_squared();
                assert!((d - want).abs() <= 1e-13 * scale, "mu {mu} case {k}: {d} vs {want}");
            }
        }
    }
}
