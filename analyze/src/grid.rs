//! Toroidal (r, z) bins over the cell's sector: bin (i, k) holds the points with
//! r0 + i·dr ≤ r < r0 + (i+1)·dr and z0 + k·dz ≤ z < z0 + (k+1)·dz at any angle of the sector.

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Inner radius [m] and radial bin width [m], number of radial bins.
    pub r0: f64,
    pub dr: f64,
    pub nr: usize,
    /// Lowest height [m], vertical bin width [m], number of rows.
    pub z0: f64,
    pub dz: f64,
    pub nz: usize,
    /// Opening angle of the simulated sector [rad] (2π for a full ring).
    pub sector_rad: f64,
}

impl Grid {
    /// Bins of width `dr` × `dz` covering r0..r1 and z0..z1 (the last bin may reach beyond r1/z1).
    pub fn covering(r0: f64, r1: f64, z0: f64, z1: f64, dr: f64, dz: f64, sector_deg: f64) -> Result<Self, String> {
        if !(dr > 0.0 && dz > 0.0 && dr.is_finite() && dz.is_finite()) {
            return Err(format!("bin widths must be positive (dr = {dr} m, dz = {dz} m)"));
        }
        if !(r1 > r0 && z1 > z0) {
            return Err(format!("empty binning range r {r0}..{r1} m, z {z0}..{z1} m"));
        }
        if !(sector_deg > 0.0 && sector_deg <= 360.0) {
            return Err(format!("sector angle {sector_deg}° must be in (0, 360]"));
        }
        // A range that is a whole number of widths up to rounding gets no sliver bin.
        let nr = ((r1 - r0) / dr - 1e-9).ceil().max(1.0) as usize;
        let nz = ((z1 - z0) / dz - 1e-9).ceil().max(1.0) as usize;
        if nr * nz > 1_000_000 {
            return Err(format!("{nr} × {nz} bins: widths too small for the range"));
        }
        Ok(Self { r0, dr, nr, z0, dz, nz, sector_rad: sector_deg.to_radians() })
    }

    pub fn len(&self) -> usize {
        self.nr * self.nz
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bin of a point at radius `r` and height `z`, if inside the grid. Index = k·nr + i.
    pub fn index(&self, r: f64, z: f64) -> Option<usize> {
        let i = ((r - self.r0) / self.dr).floor();
        let k = ((z - self.z0) / self.dz).floor();
        if i >= 0.0 && k >= 0.0 && (i as usize) < self.nr && (k as usize) < self.nz {
            Some(k as usize * self.nr + i as usize)
        } else {
            None
        }
    }

    /// Bin of a point, clamped into the grid when it lies within one bin width outside (contact
    /// points of wall contacts sit on the boundary, a fraction of an overlap beyond it).
    pub fn index_clamped(&self, r: f64, z: f64) -> Option<usize> {
        let i = ((r - self.r0) / self.dr).floor();
        let k = ((z - self.z0) / self.dz).floor();
        let ok = |x: f64, n: usize| x >= -1.0 && x <= n as f64;
        if !(ok(i, self.nr) && ok(k, self.nz)) {
            return None;
        }
        let clamp = |x: f64, n: usize| (x.max(0.0) as usize).min(n - 1);
        Some(clamp(k, self.nz) * self.nr + clamp(i, self.nr))
    }

    /// (radial, vertical) indices of bin `b`.
    pub fn ik(&self, b: usize) -> (usize, usize) {
        (b % self.nr, b / self.nr)
    }

    pub fn r_center(&self, i: usize) -> f64 {
        self.r0 + (i as f64 + 0.5) * self.dr
    }

    pub fn z_center(&self, k: usize) -> f64 {
        self.z0 + (k as f64 + 0.5) * self.dz
    }

    /// Volume of bin `b` [m³]: sector × annulus × height.
    pub fn volume(&self, b: usize) -> f64 {
        let (i, _) = self.ik(b);
        let (a, c) = (self.r0 + i as f64 * self.dr, self.r0 + (i + 1) as f64 * self.dr);
        0.5 * self.sector_rad * (c * c - a * a) * self.dz
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    #[test]
    fn bins_partition_the_range_and_their_volumes_add_up() {
        let g = Grid::covering(0.01, 0.05, 0.0, 0.02, 0.004, 0.005, 60.0).unwrap();
        assert_eq!((g.nr, g.nz), (10, 4));
        let total: f64 = (0..g.len()).map(|b| g.volume(b)).sum();
        let exact = PI / 6.0 * (0.05f64.powi(2) - 0.01f64.powi(2)) * 0.02;
        assert!((total - exact).abs() < 1e-15, "{total} {exact}");
        assert_eq!(g.index(0.0105, 0.0001), Some(0));
        assert_eq!(g.index(0.0495, 0.0199), Some(g.len() - 1));
        assert_eq!(g.index(0.0095, 0.01), None);
        assert_eq!(g.index(0.03, 0.021), None);
        let b = g.index(0.031, 0.012).unwrap();
        assert_eq!(g.ik(b), (5, 2));
    }
}
