//! Optional rolling and torsion resistance (Luding 2008, Granular Matter 10:235, eqs. 9–14),
//! off by default as in the paper. Each is a spring-dashpot-slider on a relative velocity made
//! from the spins, with the same update as the tangential spring (rotate/align, advance by
//! v dt, Coulomb-like cut at μ f_n), and acts only through torques (a couple: τ_j = −τ_i).
//!
//! With the reduced radius a' = a_i a_j/(a_i + a_j) (a' = a_i on a wall):
//! rolling velocity v_r = −a' (ω_i − ω_j) × n, torque on i −a' n × f_r;
//! torsion velocity v_o = a' ((ω_i − ω_j)·n) n, torque on i a' f_o.

use glam::DVec3;

use crate::contact::tangential::{TangentialLaw, rotate_spring, tangential_force};

/// Rolling and torsion springs of one contact [m].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SpinSprings {
    pub rolling: DVec3,
    pub torsion: DVec3,
}

impl SpinSprings {
    pub fn is_zero(&self) -> bool {
        self.rolling == DVec3::ZERO && self.torsion == DVec3::ZERO
    }
}

/// Reduced radius a_i a_j/(a_i + a_j) [m]; pass `f64::INFINITY` for a wall.
#[inline]
pub fn reduced_radius(a_i: f64, a_j: f64) -> f64 {
    if a_j.is_infinite() { a_i } else { a_i * a_j / (a_i + a_j) }
}

/// `spring` turned onto the normal line, keeping its length and its side.
#[inline]
pub fn align_to_normal(spring: DVec3, n: DVec3) -> DVec3 {
    let along = spring.dot(n);
    if along == 0.0 { DVec3::ZERO } else { along.signum() * spring.length() * n }
}

/// Torque on i from rolling and torsion resistance; updates `springs`. `w_rel` = ω_i − ω_j.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn spin_torque(
    rolling: Option<&TangentialLaw>,
    torsion: Option<&TangentialLaw>,
    n: DVec3,
    a_red: f64,
    w_rel: DVec3,
    fn_mag: f64,
    springs: &mut SpinSprings,
    dt: f64,
) -> DVec3 {
    let mut torque = DVec3::ZERO;
    if let Some(law) = rolling {
        let v_r = -a_red * w_rel.cross(n);
        let r = tangential_force(law, rotate_spring(springs.rolling, n) + v_r * dt, v_r, fn_mag);
        springs.rolling = r.spring;
        torque -= a_red * n.cross(r.force);
    }
    if let Some(law) = torsion {
        let v_o = a_red * w_rel.dot(n) * n;
        let r = tangential_force(law, align_to_normal(springs.torsion, n) + v_o * dt, v_o, fn_mag);
        springs.torsion = r.spring;
        torque += a_red * r.force;
    }
    torque
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: TangentialLaw = TangentialLaw { kt: 10.0, gamma_t: 0.0, mu: 0.1 };

    #[test]
    fn rolling_torque_opposes_relative_rolling() {
        let mut s = SpinSprings::default();
        let w = DVec3::new(0.0, 3.0, 0.0);
        let t = spin_torque(Some(&LAW), None, DVec3::Z, 1e-3, w, 1.0, &mut s, 1e-4);
        assert!(t.dot(w) < 0.0, "{t}");
        assert_eq!(t.z, 0.0);
    }

    #[test]
    fn torsion_torque_opposes_relative_twist_and_is_capped() {
        let mut s = SpinSprings::default();
        let w = DVec3::new(0.0, 0.0, 1e6);
        let t = spin_torque(None, Some(&LAW), DVec3::Z, 1e-3, w, 1.0, &mut s, 1.0);
        assert!(t.z < 0.0);
        assert!((t.z.abs() - 1e-3 * LAW.mu * 1.0).abs() < 1e-15, "capped at a' mu f_n: {t}");
    }

    #[test]
    fn align_keeps_length_and_side() {
        let a = align_to_normal(DVec3::new(0.1, 0.0, -0.2), DVec3::Z);
        assert!((a.length() - DVec3::new(0.1, 0.0, -0.2).length()).abs() < 1e-15 && a.z < 0.0 && a.x == 0.0);
    }
}
