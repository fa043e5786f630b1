//! The paper's contact law (linear spring-dashpot with Coulomb friction; Luding 2008, as in
//! MercuryDPM) as small pure functions shared by particle–particle and particle–wall contacts.
//!
//! Conventions (design note §3): the unit normal `n` points from the partner j to particle i;
//! the overlap is δ = a_i + a_j − |r_i − r_j| (for a wall, δ = a_i − distance to the plane); the
//! contact point is r_i − (a_i − δ/2) n; the relative velocity of the contact point is
//! v_ij = v_i − v_j − (a_i − δ/2) ω_i × n − (a_j − δ/2) ω_j × n; forces are those on i.

pub mod batch;
pub mod energy;
pub mod normal;
pub mod spin;
pub mod tangential;

use glam::DVec3;

pub use normal::{NormalLaw, normal_force};
pub use spin::{SpinSprings, reduced_radius, spin_torque};
pub use tangential::{TangentialLaw, TangentialResult, rotate_spring, tangential_force};

use crate::config::ContactParams;

/// Geometry of one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Unit normal, from partner to i.
    pub n: DVec3,
    /// Overlap δ [m] (> 0 in contact).
    pub overlap: f64,
    /// Lever of i, a_i − δ/2 [m].
    pub lever_i: f64,
    /// Lever of the partner, a_j − δ/2 [m] (0 for a plane wall).
    pub lever_j: f64,
}

/// Geometry of a sphere pair; `r_ij` = r_i − r_j with periodic images already resolved.
/// Returns `None` when the spheres do not overlap.
#[inline(always)]
pub fn pair_geometry(r_ij: DVec3, a_i: f64, a_j: f64) -> Option<Geometry> {
    let d2 = r_ij.length_squared();
    let sum = a_i + a_j;
    if d2 >= sum * sum {
        return None;
    }
    let d = d2.sqrt();
    let overlap = sum - d;
    Some(Geometry { n: r_ij * (1.0 / d), overlap, lever_i: a_i - 0.5 * overlap, lever_j: a_j - 0.5 * overlap })
}

/// Geometry of a sphere (centre `r_i`, radius `a_i`) on the plane through `point` with unit
/// normal `normal` pointing into the domain. `None` when not touching (or behind the plane by
/// more than its radius).
#[inline(always)]
pub fn plane_geometry(r_i: DVec3, a_i: f64, point: DVec3, normal: DVec3) -> Option<Geometry> {
    let dist = (r_i - point).dot(normal);
    let overlap = a_i - dist;
    if overlap <= 0.0 || dist <= 0.0 {
        return None;
    }
    Some(Geometry { n: normal, overlap, lever_i: a_i - 0.5 * overlap, lever_j: 0.0 })
}

/// Relative velocity of the contact point, v_ij (design note §3).
#[inline(always)]
pub fn contact_velocity(g: &Geometry, v_i: DVec3, v_j: DVec3, w_i: DVec3, w_j: DVec3) -> DVec3 {
    // (a_i − δ/2) ω_i × n + (a_j − δ/2) ω_j × n with one cross product.
    v_i - v_j - (g.lever_i * w_i + g.lever_j * w_j).cross(g.n)
}

/// Everything one contact produces in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactResult {
    /// Normal force on i [N] (along n).
    pub f_normal: DVec3,
    /// Tangential force on i [N].
    pub f_tangential: DVec3,
    /// Torque on i [N m]: −(a_i − δ/2) n × f_t.
    pub torque_i: DVec3,
    /// Torque on the partner [N m]: −(a_j − δ/2) n × f_t.
    pub torque_j: DVec3,
    /// Spring after this step [m].
    pub spring: DVec3,
    pub sliding: bool,
}

/// The contact law with its per-scene constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub normal: NormalLaw,
    pub tangential: TangentialLaw,
    /// Rolling resistance (same spring-dashpot-slider form), off when `None`.
    pub rolling: Option<TangentialLaw>,
    /// Torsion resistance, off when `None`.
    pub torsion: Option<TangentialLaw>,
}

impl Law {
    pub fn from_params(p: &ContactParams) -> Self {
        Self {
            normal: NormalLaw { kn: p.kn, gamma_n: p.gamma_n, no_attraction: p.no_attraction },
            tangential: TangentialLaw { kt: p.kt, gamma_t: p.gamma_t, mu: p.mu },
            rolling: p.rolling.map(|r| TangentialLaw { kt: r.k, gamma_t: r.gamma, mu: r.mu }),
            torsion: p.torsion.map(|r| TangentialLaw { kt: r.k, gamma_t: r.gamma, mu: r.mu }),
        }
    }

    /// True when rolling or torsion resistance is on (and their springs are kept).
    pub fn has_spin_resistance(&self) -> bool {
        self.rolling.is_some() || self.torsion.is_some()
    }

    /// Rolling and torsion torque on i (the partner gets the opposite) for the geometry `g`,
    /// reduced radius `a_red`, relative spin `w_rel` = ω_i − ω_j and normal force `fn_mag`.
    #[inline]
    pub fn spin_torque(
        &self,
        g: &Geometry,
        a_red: f64,
        w_rel: DVec3,
        fn_mag: f64,
        springs: &mut SpinSprings,
        dt: f64,
    ) -> DVec3 {
        spin_torque(self.rolling.as_ref(), self.torsion.as_ref(), g.n, a_red, w_rel, fn_mag, springs, dt)
    }

    /// True when tangential forces (and springs) exist at all.
    pub fn has_friction(&self) -> bool {
        self.tangential.mu > 0.0
    }

    /// One step of one contact: normal force, then the spring carried from the last step
    /// (`spring_prev`, zero for a new contact) rotated into the tangent plane, advanced by
    /// v_t dt, and cut back to the Coulomb limit.
    #[inline(always)]
    pub fn evaluate(&self, g: &Geometry, v_ij: DVec3, spring_prev: DVec3, dt: f64) -> ContactResult {
        self.evaluate_with_energy(g, v_ij, spring_prev, dt).0
    }

    /// `evaluate` together with the energy the contact dissipated in the step [J] (the
    /// definition is `energy::dissipated`; here the products it shares with the force are
    /// computed once, which matters in the pair loop).
    #[inline(always)]
    pub fn evaluate_with_energy(&self, g: &Geometry, v_ij: DVec3, spring_prev: DVec3, dt: f64) -> (ContactResult, f64) {
        let v_n = v_ij.dot(g.n);
        let fn_mag = normal_force(&self.normal, g.overlap, v_n);
        let f_normal = fn_mag * g.n;
        // Dashpot (and no-attraction clip): (k_n δ − f_n) v_n dt.
        let normal_loss = (self.normal.kn * g.overlap - fn_mag) * v_n * dt;
        if !self.has_friction() {
            let r = ContactResult {
                f_normal,
                f_tangential: DVec3::ZERO,
                torque_i: DVec3::ZERO,
                torque_j: DVec3::ZERO,
                spring: DVec3::ZERO,
                sliding: false,
            };
            return (r, normal_loss);
        }
        let v_t = v_ij - v_n * g.n;
        let spring = rotate_spring(spring_prev, g.n) + v_t * dt;
        let t = tangential_force(&self.tangential, spring, v_t, fn_mag);
        let nxf = g.n.cross(t.force);
        let r = ContactResult {
            f_normal,
            f_tangential: t.force,
            torque_i: -g.lever_i * nxf,
            torque_j: -g.lever_j * nxf,
            spring: t.spring,
            sliding: t.sliding,
        };
        // Tangential: −f_t·v_t dt minus the change of ½ k_t |ξ|² (the rotation keeps |ξ|).
        let stored = 0.5 * self.tangential.kt * (t.spring.length_squared() - spring_prev.length_squared());
        (r, normal_loss - t.force.dot(v_t) * dt - stored)
    }
}
