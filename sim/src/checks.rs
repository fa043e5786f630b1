//! Derived numbers of a scene and time-step checks.

use crate::config::ContactParams;
use crate::contact::normal::{contact_duration, reduced_mass, restitution};

/// Numbers `sim check` prints and the log records (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DerivedNumbers {
    pub particles: usize,
    pub radius_min: f64,
    pub radius_max: f64,
    pub mass_min: f64,
    pub mass_max: f64,
    /// Contact duration of the lightest pair [s] (None: overdamped).
    pub contact_duration_min: Option<f64>,
    /// Restitution of that pair (closed form, dashpot may pull).
    pub restitution_min_pair: Option<f64>,
    /// Explicit stability limit of the stiffest, most damped pair [s].
    pub dt_limit: f64,
    /// Size-distribution width 1 − ⟨a⟩²/⟨a²⟩.
    pub size_width: f64,
}

/// Stability limit of velocity Verlet for the linear spring-dashpot with reduced mass `m_r`:
/// the undamped oscillator needs dt < 2/ω₀ = 2 sqrt(m_r/k_n), and the explicit dashpot needs
/// dt < 2 m_r/γ_n (the velocity update must not overshoot); the smaller one [s].
pub fn stability_limit(kn: f64, gamma_n: f64, m_r: f64) -> f64 {
    let spring = 2.0 * (m_r / kn).sqrt();
    let dashpot = if gamma_n > 0.0 { 2.0 * m_r / gamma_n } else { f64::INFINITY };
    spring.min(dashpot)
}

/// Size-distribution width 1 − ⟨a⟩²/⟨a²⟩ (paper §2.1).
pub fn size_width(radii: &[f64]) -> f64 {
    if radii.is_empty() {
        return 0.0;
    }
    let n = radii.len() as f64;
    let m1 = radii.iter().sum::<f64>() / n;
    let m2 = radii.iter().map(|a| a * a).sum::<f64>() / n;
    1.0 - m1 * m1 / m2
}

/// Derived numbers for free-particle radii and masses (the lightest pair sets t_c and the
/// stability limit).
pub fn derive(radii: &[f64], masses: &[f64], contact: &ContactParams) -> DerivedNumbers {
    let mass_min = masses.iter().copied().fold(f64::INFINITY, f64::min);
    let mass_max = masses.iter().copied().fold(0.0, f64::max);
    let mr = reduced_mass(mass_min, mass_min);
    DerivedNumbers {
        particles: radii.len(),
        radius_min: radii.iter().copied().fold(f64::INFINITY, f64::min),
        radius_max: radii.iter().copied().fold(0.0, f64::max),
        mass_min,
        mass_max,
        contact_duration_min: contact_duration(contact.kn, contact.gamma_n, mr),
        restitution_min_pair: restitution(contact.kn, contact.gamma_n, mr),
        dt_limit: stability_limit(contact.kn, contact.gamma_n, mr).min(stability_limit(
            contact.kt.max(f64::MIN_POSITIVE),
            contact.gamma_t,
            mr,
        )),
        size_width: size_width(radii),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_radii_half_ratio_width() {
        // Uniform on [a, 2a]: <a> = 1.5a, <a^2> = 7/3 a^2, width = 1 - 2.25*3/7 = 0.0357
        let radii: Vec<f64> = (0..100_001).map(|k| 1.0 + k as f64 / 100_000.0).collect();
        assert!((size_width(&radii) - (1.0 - 2.25 * 3.0 / 7.0)).abs() < 1e-6);
    }
}
