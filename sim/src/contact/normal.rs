//! Normal force: linear spring and dashpot, f_n = k_n δ − γ_n v_n along n (paper §2.1; Luding
//! 2008 eq. 1), with v_n = v_ij·n < 0 when approaching.

/// Normal spring-dashpot constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalLaw {
    /// k_n [N/m].
    pub kn: f64,
    /// γ_n [kg/s].
    pub gamma_n: f64,
    /// Clip the force at zero when the dashpot would pull.
    pub no_attraction: bool,
}

/// Magnitude of the normal force on i along n [N] for overlap `overlap` [m] and normal
/// relative velocity `v_n` [m/s].
#[inline(always)]
pub fn normal_force(law: &NormalLaw, overlap: f64, v_n: f64) -> f64 {
    let f = law.kn * overlap - law.gamma_n * v_n;
    if law.no_attraction { f.max(0.0) } else { f }
}

/// Reduced mass m_i m_j/(m_i + m_j) [kg]; an infinite-mass partner (wall, glued particle) is
/// passed as `f64::INFINITY`.
pub fn reduced_mass(m_i: f64, m_j: f64) -> f64 {
    if m_j.is_infinite() {
        m_i
    } else if m_i.is_infinite() {
        m_j
    } else {
        m_i * m_j / (m_i + m_j)
    }
}

/// Closed-form contact duration t_c = π/ω with ω = sqrt(k_n/m_r − (γ_n/2m_r)²) [s]; `None`
/// when the pair is overdamped (ω² ≤ 0).
pub fn contact_duration(kn: f64, gamma_n: f64, m_r: f64) -> Option<f64> {
    let w2 = kn / m_r - (gamma_n / (2.0 * m_r)).powi(2);
    (w2 > 0.0).then(|| std::f64::consts::PI / w2.sqrt())
}

/// Closed-form normal restitution coefficient e_n = exp(−γ_n t_c / (2 m_r)) (dashpot allowed to
/// pull at the end of the contact).
pub fn restitution(kn: f64, gamma_n: f64, m_r: f64) -> Option<f64> {
    contact_duration(kn, gamma_n, m_r).map(|tc| (-gamma_n * tc / (2.0 * m_r)).exp())
}

/// Maximum overlap of an undamped head-on impact at speed `v0`: v0 sqrt(m_r/k_n) [m].
pub fn max_overlap_undamped(kn: f64, m_r: f64, v0: f64) -> f64 {
    v0 * (m_r / kn).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_attraction_clips_pulling_dashpot() {
        let law = NormalLaw { kn: 100.0, gamma_n: 0.002, no_attraction: true };
        // separating fast at tiny overlap: spring 1e-6 N, dashpot -0.002*1 = -2e-3 N
        assert_eq!(normal_force(&law, 1e-8, 1.0), 0.0);
        let free = NormalLaw { no_attraction: false, ..law };
        assert!((normal_force(&free, 1e-8, 1.0) - (1e-6 - 2e-3)).abs() < 1e-15);
    }

    #[test]
    fn paper_smallest_pair_duration_and_restitution() {
        // a_min = 2/3 * 1.1 mm, rho = 2000: t_c ≈ 0.40 ms, e_n ≈ 0.78 (design note §3)
        let a = 1.1e-3 * 2.0 / 3.0;
        let m = crate::state::sphere_mass(a, 2000.0);
        let mr = reduced_mass(m, m);
        let tc = contact_duration(100.0, 0.002, mr).unwrap();
        let e = restitution(100.0, 0.002, mr).unwrap();
        assert!((tc - 0.40e-3).abs() < 0.01e-3, "tc {tc}");
        assert!((e - 0.78).abs() < 0.01, "e {e}");
    }

    #[test]
    fn overdamped_pair_has_no_duration() {
        assert!(contact_duration(1.0, 10.0, 1e-3).is_none());
    }
}
