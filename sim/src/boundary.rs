//! Periodic box: wrapping of positions and the minimum-image convention.

use glam::DVec3;

/// A box `[min, min + len)` that is periodic along the flagged axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox {
    pub min: DVec3,
    /// Edge lengths [m].
    pub len: DVec3,
    pub periodic: [bool; 3],
}

impl PeriodicBox {
    pub fn new(min: DVec3, max: DVec3, periodic: [bool; 3]) -> Self {
        Self { min, len: max - min, periodic }
    }

    pub fn any_periodic(&self) -> bool {
        self.periodic.iter().any(|&p| p)
    }

    /// The separation vector `d` replaced by its nearest periodic image.
    #[inline(always)]
    pub fn min_image(&self, d: DVec3) -> DVec3 {
        // Written out per axis: an indexed loop over the components costs several times more in
        // the pair loop, where this runs once per pair and step.
        #[inline(always)]
        fn nearest(x: f64, l: f64, periodic: bool) -> f64 {
            if !periodic {
                x
            } else if x > 0.5 * l {
                x - l
            } else if x < -0.5 * l {
                x + l
            } else {
                x
            }
        }
        DVec3::new(
            nearest(d.x, self.len.x, self.periodic[0]),
            nearest(d.y, self.len.y, self.periodic[1]),
            nearest(d.z, self.len.z, self.periodic[2]),
        )
    }

    /// True when `p` lies in [min, min + len) along every periodic axis.
    #[inline]
    pub fn contains(&self, p: DVec3) -> bool {
        (0..3).all(|k| !self.periodic[k] || (p[k] >= self.min[k] && p[k] < self.min[k] + self.len[k]))
    }

    /// `p` wrapped into the box along the periodic axes (particles move far less than a box
    /// length per step, so one shift is enough).
    #[inline]
    pub fn wrap(&self, mut p: DVec3) -> DVec3 {
        for k in 0..3 {
            if self.periodic[k] {
                if p[k] < self.min[k] {
                    p[k] += self.len[k];
                } else if p[k] >= self.min[k] + self.len[k] {
                    p[k] -= self.len[k];
                }
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_image_picks_nearest_copy() {
        let b = PeriodicBox::new(DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0), [true, false, false]);
        let d = b.min_image(DVec3::new(0.9, 0.9, 0.0));
        assert!((d.x + 0.1).abs() < 1e-15 && d.y == 0.9);
    }

    #[test]
    fn wrap_moves_into_box() {
        let b = PeriodicBox::new(DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0), [true, true, false]);
        let p = b.wrap(DVec3::new(-0.25, 1.25, 3.0));
        assert_eq!(p, DVec3::new(0.75, 0.25, 3.0));
    }
}

/// Angular-periodic sector φ ∈ [0, Θ) about the z axis (Θ < 2π; a full ring needs no images).
/// A particle leaving through one face enters through the other with its position, velocity,
/// spin and springs rotated by ∓Θ; a partner seen across a face is its image rotated by ±Θ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sector {
    /// Opening angle Θ [rad].
    pub theta: f64,
    cos: f64,
    sin: f64,
}

impl Sector {
    pub fn new(theta: f64) -> Self {
        Self { theta, cos: theta.cos(), sin: theta.sin() }
    }

    /// `v` rotated about z by `k` Θ, k ∈ {−1, 0, 1}.
    #[inline]
    pub fn rotate(&self, v: DVec3, k: i32) -> DVec3 {
        let s = match k {
            0 => return v,
            1 => self.sin,
            -1 => -self.sin,
            _ => panic!("sector rotation by {k} sectors"),
        };
        DVec3::new(self.cos * v.x - s * v.y, s * v.x + self.cos * v.y, v.z)
    }

    /// Azimuth of `x` in [−π, π) [rad].
    #[inline]
    fn azimuth(x: DVec3) -> f64 {
        x.y.atan2(x.x)
    }

    /// How many sectors `x` lies ahead of the cell: +1 beyond φ = Θ, −1 behind φ = 0, else 0.
    #[inline]
    pub fn crossing(&self, x: DVec3) -> i32 {
        if self.theta <= std::f64::consts::PI {
            // Half-plane tests, no trigonometry: behind the face φ = 0 when y < 0 on the x > 0
            // side, beyond φ = Θ when the point is on the far side of the face line.
            let beyond = self.sin * x.x - self.cos * x.y <= 0.0;
            let behind = x.y < 0.0;
            match (behind, beyond) {
                (false, false) => 0,
                (true, false) => -1,
                (false, true) => 1,
                // Both: the region opposite the sector; pick the nearer face.
                (true, true) => {
                    let phi = Self::azimuth(x);
                    if phi < 0.5 * (self.theta - std::f64::consts::TAU) { 1 } else { -1 }
                }
            }
        } else {
            let mut phi = Self::azimuth(x);
            if phi < 0.0 {
                phi += std::f64::consts::TAU;
            }
            if phi >= self.theta { if phi - self.theta < std::f64::consts::TAU - phi { 1 } else { -1 } } else { 0 }
        }
    }

    /// Distances [m] of `x` from the two faces (φ = 0, φ = Θ), measured in the plane normal to z
    /// (to the face half-planes).
    #[inline]
    pub fn face_distances(&self, x: DVec3) -> (f64, f64) {
        let half_plane = |ux: f64, uy: f64| {
            // distance of (x, y) to the half-line from the origin along (ux, uy)
            let along = x.x * ux + x.y * uy;
            if along > 0.0 { (x.y * ux - x.x * uy).abs() } else { (x.x * x.x + x.y * x.y).sqrt() }
        };
        (half_plane(1.0, 0.0), half_plane(self.cos, self.sin))
    }
}

#[cfg(test)]
mod sector_tests {
    use super::*;

    #[test]
    fn crossing_detects_both_faces() {
        let s = Sector::new(std::f64::consts::FRAC_PI_2);
        assert_eq!(s.crossing(DVec3::new(1.0, 0.5, 0.0)), 0);
        assert_eq!(s.crossing(DVec3::new(1.0, -0.01, 0.0)), -1);
        assert_eq!(s.crossing(DVec3::new(-0.01, 1.0, 0.0)), 1);
        let wide = Sector::new(4.0);
        assert_eq!(wide.crossing(DVec3::new(-1.0, -0.5, 0.0)), 0);
        assert_eq!(wide.crossing(DVec3::new(0.2, -1.0, 0.0)), 1);
    }

    #[test]
    fn rotation_round_trips() {
        let s = Sector::new(0.7);
        let v = DVec3::new(0.3, -0.2, 0.9);
        let back = s.rotate(s.rotate(v, 1), -1);
        assert!((back - v).length() < 1e-15);
        let r = s.rotate(DVec3::X, 1);
        assert!((r.y.atan2(r.x) - 0.7).abs() < 1e-15);
    }
}
