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
    #[inline]
    pub fn min_image(&self, mut d: DVec3) -> DVec3 {
        for k in 0..3 {
            if self.periodic[k] {
                let l = self.len[k];
                if d[k] > 0.5 * l {
                    d[k] -= l;
                } else if d[k] < -0.5 * l {
                    d[k] += l;
                }
            }
        }
        d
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
