//! Tangential force: spring ξ kept per contact with tangential viscosity and the Coulomb limit,
//! f_t = −k_t ξ − γ_t v_t, |f_t| ≤ μ_p f_n (paper §2.1; Luding 2008 eqs. 4–6). The order within a
//! step follows LAMMPS `linear_history` (and MercuryDPM up to the time level of the update):
//! rotate ξ into the current tangent plane keeping its length, add v_t dt, evaluate the force,
//! and if it exceeds the Coulomb limit, scale it back onto the limit and reset ξ to match:
//! ξ = −(f_t + γ_t v_t)/k_t.

use glam::DVec3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialLaw {
    /// k_t [N/m].
    pub kt: f64,
    /// γ_t [kg/s].
    pub gamma_t: f64,
    /// μ_p [1].
    pub mu: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialResult {
    /// Tangential force on i [N].
    pub force: DVec3,
    /// Spring after the Coulomb cut [m].
    pub spring: DVec3,
    pub sliding: bool,
}

/// Projects `spring` onto the plane normal to `n` and rescales it to its old length.
#[inline(always)]
pub fn rotate_spring(spring: DVec3, n: DVec3) -> DVec3 {
    let len2 = spring.length_squared();
    if len2 == 0.0 {
        return DVec3::ZERO;
    }
    let projected = spring - spring.dot(n) * n;
    let plen2 = projected.length_squared();
    if plen2 == 0.0 {
        // The contact turned by 90° in one step: no meaningful direction is left.
        return DVec3::ZERO;
    }
    projected * (len2 / plen2).sqrt()
}

/// Tangential force for the (already rotated and advanced) spring `spring`, tangential velocity
/// `v_t` and normal force magnitude `fn_mag`, with the Coulomb cut.
#[inline(always)]
pub fn tangential_force(law: &TangentialLaw, spring: DVec3, v_t: DVec3, fn_mag: f64) -> TangentialResult {
    let trial = -law.kt * spring - law.gamma_t * v_t;
    let limit = law.mu * fn_mag;
    let t2 = trial.length_squared();
    if t2 <= limit * limit {
        return TangentialResult { force: trial, spring, sliding: false };
    }
    let force = trial * (limit / t2.sqrt());
    let spring = -(force + law.gamma_t * v_t) / law.kt;
    TangentialResult { force, spring, sliding: true }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: TangentialLaw = TangentialLaw { kt: 2.0, gamma_t: 0.5, mu: 0.5 };

    #[test]
    fn rotation_keeps_length_and_lies_in_plane() {
        let n = DVec3::new(1.0, 1.0, 0.0).normalize();
        let s = DVec3::new(0.3, -0.1, 0.2);
        let r = rotate_spring(s, n);
        assert!(r.dot(n).abs() < 1e-15);
        assert!((r.length() - s.length()).abs() < 1e-15);
    }

    #[test]
    fn sticking_contact_is_spring_plus_dashpot() {
        let t = tangential_force(&LAW, DVec3::new(1e-3, 0.0, 0.0), DVec3::new(0.0, 1e-3, 0.0), 1.0);
        assert!(!t.sliding);
        assert_eq!(t.force, DVec3::new(-2e-3, -0.5e-3, 0.0));
    }

    #[test]
    fn sliding_contact_sits_on_coulomb_limit_and_spring_matches_it() {
        let v_t = DVec3::new(0.0, 0.1, 0.0);
        let t = tangential_force(&LAW, DVec3::new(1.0, 0.0, 0.0), v_t, 1.0);
        assert!(t.sliding);
        assert!((t.force.length() - 0.5).abs() < 1e-15);
        let again = -LAW.kt * t.spring - LAW.gamma_t * v_t;
        assert!((again - t.force).length() < 1e-15);
    }
}
