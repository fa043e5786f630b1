//! The split-bottom ring shear cell (paper §2.2, Fig. 1): an inner cylinder R_i (static), an
//! outer cylinder R_o and the bottom outside the split R_s rotating at Ω = 2π f_o about z, the
//! bottom inside R_s static, a free top surface; walls roughened by glued particles that move
//! with their wall; an angular-periodic sector of opening Θ (none for a full ring).
//!
//! Insertion is overlap-free: glued particles by random sequential addition on the three
//! surfaces (bottom, inner and outer cylinder, shared out by area), free particles on a
//! jittered cubic lattice above and between them, away from the sector faces. Reproducible for
//! a given seed. No glued particle reaches closer than a_max to the split circle, so that the
//! moving and the static bottom never pinch a free particle between two glued ones (a lane of
//! at least one particle diameter; the paper does not say how its glued layer meets the split).
//! The rotation is off here; the protocol switches it on after the preparation.

use std::collections::HashMap;

use glam::DVec3;

use crate::boundary::Sector;
use crate::config::{ConfigError, SplitBottomSpec};
use crate::rng::Rng;
use crate::state::{Kind, Particles};
use crate::walls::{Motion, Shape, Wall};

/// Wall indices of the cell.
pub const WALL_INNER: u32 = 0;
pub const WALL_OUTER: u32 = 1;
pub const WALL_BOTTOM: u32 = 2;

/// Packing fraction assumed to estimate the fill height of the settled bed.
const SETTLED_PACKING_FRACTION: f64 = 0.6;

/// Walls of the cell with the rotation rate `omega` [rad/s] on the moving parts.
pub fn walls(sb: &SplitBottomSpec, omega: f64) -> Vec<Wall> {
    vec![
        Wall {
            name: "inner cylinder".into(),
            shape: Shape::CylinderOutside { radius: sb.r_inner },
            motion: Motion::Translate { velocity: DVec3::ZERO },
            displacement: DVec3::ZERO,
        },
        Wall {
            name: "outer cylinder".into(),
            shape: Shape::CylinderInside { radius: sb.r_outer },
            motion: Motion::RotateZ { omega, r_min: 0.0 },
            displacement: DVec3::ZERO,
        },
        Wall {
            name: "split bottom".into(),
            shape: Shape::Plane { point0: DVec3::ZERO, normal: DVec3::Z },
            motion: Motion::RotateZ { omega, r_min: sb.r_split },
            displacement: DVec3::ZERO,
        },
    ]
}

/// Sets the rotation rate of the moving walls (outer cylinder, bottom outside the split).
pub fn set_rotation(walls: &mut [Wall], omega: f64) {
    for w in walls {
        if let Motion::RotateZ { omega: o, .. } = &mut w.motion {
            *o = omega;
        }
    }
}

/// The sector of the cell (`None` for a full ring).
pub fn sector(sb: &SplitBottomSpec) -> Option<Sector> {
    (sb.sector_deg < 360.0).then(|| Sector::new(sb.sector_deg.to_radians()))
}

/// Mean of a³ for radii uniform in [lo, hi] [m³].
fn mean_cube(lo: f64, hi: f64) -> f64 {
    if hi == lo { lo.powi(3) } else { (hi.powi(4) - lo.powi(4)) / (4.0 * (hi - lo)) }
}

/// Estimated height of the settled bed of free particles [m].
pub fn fill_height(sb: &SplitBottomSpec) -> f64 {
    let theta = sb.sector_deg.to_radians();
    let volume = sb.particles as f64 * 4.0 / 3.0 * std::f64::consts::PI * mean_cube(sb.radius_min, sb.radius_max);
    let area = 0.5 * theta * (sb.r_outer.powi(2) - sb.r_inner.powi(2));
    volume / SETTLED_PACKING_FRACTION / area
}

/// Overlap checks for random sequential addition (grid hash, cell = 2 a_max).
struct Occupancy {
    cell: f64,
    grid: HashMap<(i64, i64, i64), Vec<(DVec3, f64)>>,
}

impl Occupancy {
    fn key(&self, x: DVec3) -> (i64, i64, i64) {
        ((x.x / self.cell).floor() as i64, (x.y / self.cell).floor() as i64, (x.z / self.cell).floor() as i64)
    }
    fn free(&self, x: DVec3, a: f64) -> bool {
        let (i, j, k) = self.key(x);
        for di in -1..=1 {
            for dj in -1..=1 {
                for dk in -1..=1 {
                    if let Some(v) = self.grid.get(&(i + di, j + dj, k + dk))
                        && v.iter().any(|(y, b)| (x - *y).length_squared() < (a + b) * (a + b))
                    {
                        return false;
                    }
                }
            }
        }
        true
    }
    fn insert(&mut self, x: DVec3, a: f64) {
        let k = self.key(x);
        self.grid.entry(k).or_default().push((x, a));
    }
}

/// Free and glued particles of the cell, glued ones with `Kind::Glued(wall)`.
pub fn populate(sb: &SplitBottomSpec, density: f64, file: &str) -> Result<(Particles, Rng), ConfigError> {
    let mut rng = Rng::seed_from(sb.seed);
    let theta = sb.sector_deg.to_radians();
    let sector = sector(sb);
    let (a_lo, a_hi) = (sb.radius_min, sb.radius_max);
    let h = fill_height(sb);
    let n_free = sb.particles;
    let n_glued = (sb.glued_fraction / (1.0 - sb.glued_fraction) * n_free as f64).round() as usize;
    let area_bottom = 0.5 * theta * (sb.r_outer.powi(2) - sb.r_inner.powi(2));
    let (area_inner, area_outer) = (theta * sb.r_inner * h, theta * sb.r_outer * h);
    let total = area_bottom + area_inner + area_outer;
    let n_bottom = (n_glued as f64 * area_bottom / total).round() as usize;
    let n_inner = ((n_glued as f64 * area_inner / total).round() as usize).min(n_glued - n_bottom);
    let counts = [(WALL_BOTTOM, n_bottom), (WALL_INNER, n_inner), (WALL_OUTER, n_glued - n_bottom - n_inner)];
    let mut occ = Occupancy { cell: 2.0 * a_hi, grid: HashMap::new() };
    let mut glued: Vec<(DVec3, f64, u32)> = Vec::with_capacity(n_glued);
    for (wall, count) in counts {
        let mut placed = 0;
        let mut attempts = 0usize;
        while placed < count {
            attempts += 1;
            if attempts > 200 * count + 1000 {
                return Err(ConfigError::Range {
                    file: file.to_owned(),
                    field: "split_bottom.glued_fraction".into(),
                    value: sb.glued_fraction.to_string(),
                    allowed: format!(
                        "only {placed} of {count} glued particles fit on the {} without overlap; lower the fraction",
                        ["inner cylinder", "outer cylinder", "bottom"][wall as usize]
                    ),
                });
            }
            let a = rng.uniform_in(a_lo, a_hi);
            let phi = rng.uniform_in(0.0, theta);
            let x = match wall {
                WALL_BOTTOM => {
                    let (r0, r1) = (sb.r_inner + a, sb.r_outer - a);
                    let r = rng.uniform_in(r0 * r0, r1 * r1).sqrt();
                    if (r - sb.r_split).abs() < a + a_hi {
                        // Keep a free lane along the split: glued particles of the moving and the
                        // static part would otherwise pinch free particles between them.
                        continue;
                    }
                    DVec3::new(r * phi.cos(), r * phi.sin(), a)
                }
                WALL_INNER => {
                    let r = sb.r_inner + a;
                    DVec3::new(r * phi.cos(), r * phi.sin(), rng.uniform_in(a, h.max(2.0 * a)))
                }
                _ => {
                    let r = sb.r_outer - a;
                    DVec3::new(r * phi.cos(), r * phi.sin(), rng.uniform_in(a, h.max(2.0 * a)))
                }
            };
            if occ.free(x, a) {
                occ.insert(x, a);
                glued.push((x, a, wall));
                placed += 1;
            }
        }
    }
    // Free particles: jittered cubic lattice between the glued layers, layer by layer upwards.
    let spacing = 2.0 * a_hi * 1.0001;
    let (r_lo, r_hi) = (sb.r_inner + 2.0 * a_hi + 0.5 * spacing, sb.r_outer - 2.0 * a_hi - 0.5 * spacing);
    let x_lo = if theta <= std::f64::consts::FRAC_PI_2 { 0.0 } else { -sb.r_outer };
    let y_lo = if theta <= std::f64::consts::PI { 0.0 } else { -sb.r_outer };
    let nx = ((sb.r_outer - x_lo) / spacing) as usize + 1;
    let ny = ((sb.r_outer - y_lo) / spacing) as usize + 1;
    let mut layer_sites = Vec::new();
    for iy in 0..ny {
        for ix in 0..nx {
            let c = DVec3::new(x_lo + (ix as f64 + 0.5) * spacing, y_lo + (iy as f64 + 0.5) * spacing, 0.0);
            let r = c.truncate().length();
            let inside = r >= r_lo && r <= r_hi;
            let clear_of_faces = match &sector {
                None => true,
                Some(s) => {
                    let phi = c.y.atan2(c.x).rem_euclid(std::f64::consts::TAU);
                    let (d0, d1) = s.face_distances(c);
                    phi < theta && d0 >= 0.5 * spacing && d1 >= 0.5 * spacing
                }
            };
            if inside && clear_of_faces {
                layer_sites.push(c);
            }
        }
    }
    if layer_sites.is_empty() {
        return Err(ConfigError::Invalid {
            file: file.to_owned(),
            message: "the cell is too small for one lattice site between the glued layers".into(),
        });
    }
    let mut particles = Particles::default();
    let z0 = 2.0 * a_hi + 0.5 * spacing;
    for k in 0..n_free {
        let (layer, site) = (k / layer_sites.len(), k % layer_sites.len());
        let a = rng.uniform_in(a_lo, a_hi);
        let slack = 0.5 * spacing - a;
        let c = layer_sites[site] + DVec3::new(0.0, 0.0, z0 + layer as f64 * spacing);
        let jitter =
            DVec3::new(rng.uniform_in(-slack, slack), rng.uniform_in(-slack, slack), rng.uniform_in(-slack, slack));
        particles.push(k as u32, c + jitter, DVec3::ZERO, DVec3::ZERO, a, density, Kind::Free);
    }
    for (k, (x, a, wall)) in glued.into_iter().enumerate() {
        particles.push((n_free + k) as u32, x, DVec3::ZERO, DVec3::ZERO, a, density, Kind::Glued(wall));
    }
    Ok((particles, rng))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(n: usize) -> SplitBottomSpec {
        SplitBottomSpec {
            r_inner: 0.0147,
            r_split: 0.085,
            r_outer: 0.11,
            sector_deg: 90.0,
            rotation_hz: 0.01,
            particles: n,
            glued_fraction: 0.03,
            radius_min: 1.1e-3 * 2.0 / 3.0,
            radius_max: 1.1e-3 * 4.0 / 3.0,
            seed: 3,
            settle_ke_ratio: 1e-3,
            settle_max: 1.0,
            settle_max_speed: None,
            shear_time: 1.0,
        }
    }

    #[test]
    fn insertion_is_overlap_free_inside_the_cell_and_reproducible() {
        let sb = spec(3000);
        let (p, _) = populate(&sb, 2000.0, "t").unwrap();
        let (q, _) = populate(&sb, 2000.0, "t").unwrap();
        assert_eq!(p.pos, q.pos);
        let glued = p.kind.iter().filter(|k| matches!(k, Kind::Glued(_))).count();
        assert_eq!(p.len() - glued, 3000);
        let frac = glued as f64 / p.len() as f64;
        assert!((frac - 0.03).abs() < 0.002, "glued fraction {frac}");
        let theta = sb.sector_deg.to_radians();
        for i in 0..p.len() {
            let x = p.pos[i];
            let r = x.truncate().length();
            let phi = x.y.atan2(x.x);
            assert!(
                r - p.radius[i] >= sb.r_inner - 1e-12 && r + p.radius[i] <= sb.r_outer + 1e-12,
                "particle {i} r {r}"
            );
            assert!((0.0..theta).contains(&phi) && x.z - p.radius[i] >= -1e-12, "particle {i} at {x}");
        }
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d = (p.pos[i] - p.pos[j]).length();
                assert!(d >= p.radius[i] + p.radius[j] - 1e-12, "overlap {i} {j}");
            }
        }
    }
}
