//! Walls: planes and coaxial cylinders about the z axis, each moving rigidly (translation, or
//! rotation about z, optionally only outside a split radius as the split bottom of the paper).
//! Walls are contact partners of infinite mass; the velocity of the wall material at the
//! contact point enters the contact velocity.

use glam::DVec3;

use crate::config::WallSpec;
use crate::contact::{Geometry, SpinSprings, plane_geometry};

/// The surface of a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Plane through `point0` (+ displacement) with unit `normal` pointing into the domain.
    Plane { point0: DVec3, normal: DVec3 },
    /// Cylinder of radius `radius` about the z axis, particles outside it (r > R): the inner
    /// cylinder of a ring cell.
    CylinderOutside { radius: f64 },
    /// Cylinder of radius `radius` about the z axis, particles inside it (r < R): the outer
    /// cylinder of a ring cell.
    CylinderInside { radius: f64 },
}

/// How the wall material moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Rigid translation with `velocity` [m/s] (zero: static).
    Translate { velocity: DVec3 },
    /// Rotation about the z axis at `omega` [rad/s] of the material at cylindrical radius
    /// r >= `r_min` [m]; the material inside r_min is static (the split bottom).
    RotateZ { omega: f64, r_min: f64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    pub name: String,
    pub shape: Shape,
    pub motion: Motion,
    /// Displacement of a translating wall since t = 0 [m] (checkpointed).
    pub displacement: DVec3,
}

impl Wall {
    pub fn from_spec(s: &WallSpec) -> Self {
        Self {
            name: s.name.clone(),
            shape: Shape::Plane { point0: s.point, normal: s.normal },
            motion: Motion::Translate { velocity: s.velocity },
            displacement: DVec3::ZERO,
        }
    }

    /// True when the wall material moves at all (static walls skip the kinematics).
    pub fn moves(&self) -> bool {
        match self.motion {
            Motion::Translate { velocity } => velocity != DVec3::ZERO,
            Motion::RotateZ { omega, .. } => omega != 0.0,
        }
    }

    /// Velocity of the wall material at `x` [m/s].
    #[inline]
    pub fn velocity_at(&self, x: DVec3) -> DVec3 {
        match self.motion {
            Motion::Translate { velocity } => velocity,
            Motion::RotateZ { omega, r_min } => {
                if x.x * x.x + x.y * x.y >= r_min * r_min {
                    DVec3::new(-omega * x.y, omega * x.x, 0.0)
                } else {
                    DVec3::ZERO
                }
            }
        }
    }

    /// Angular velocity of the wall material at `x` [rad/s] (the spin of a particle glued there).
    #[inline]
    pub fn spin_at(&self, x: DVec3) -> DVec3 {
        match self.motion {
            Motion::Translate { .. } => DVec3::ZERO,
            Motion::RotateZ { omega, r_min } => {
                if x.x * x.x + x.y * x.y >= r_min * r_min {
                    DVec3::new(0.0, 0.0, omega)
                } else {
                    DVec3::ZERO
                }
            }
        }
    }

    /// Contact geometry of a sphere (centre `x`, radius `a`) with this wall, `None` when apart.
    #[inline]
    pub fn geometry(&self, x: DVec3, a: f64) -> Option<Geometry> {
        match self.shape {
            Shape::Plane { point0, normal } => plane_geometry(x, a, point0 + self.displacement, normal),
            Shape::CylinderOutside { radius } => {
                cylinder_may_touch(x, radius, radius + a).then(|| cylinder_geometry(x, a, radius, 1.0)).flatten()
            }
            Shape::CylinderInside { radius } => {
                cylinder_may_touch(x, radius - a, radius).then(|| cylinder_geometry(x, a, radius, -1.0)).flatten()
            }
        }
    }

    /// False only when a sphere (centre `x`, radius `a`) is apart from this wall by at least
    /// `margin` [m]: its distance from the surface, computed as `geometry` computes it, is at
    /// least a + `margin` (so with `margin` = 0 it is false exactly where `geometry` is `None`
    /// from being too far; a sphere on the wrong side of the surface counts as within).
    pub fn within(&self, x: DVec3, a: f64, margin: f64) -> bool {
        let dist = match self.shape {
            Shape::Plane { point0, normal } => (x - (point0 + self.displacement)).dot(normal),
            Shape::CylinderOutside { radius } => cylinder_distance(x, radius, 1.0).1,
            Shape::CylinderInside { radius } => cylinder_distance(x, radius, -1.0).1,
        };
        dist < a + margin
    }

    /// How far the surface has moved along its own normal since t = 0 [m] (planes translate;
    /// the cylinders' surfaces stay put whatever their material does).
    pub fn normal_offset(&self) -> f64 {
        match self.shape {
            Shape::Plane { normal, .. } => self.displacement.dot(normal),
            Shape::CylinderOutside { .. } | Shape::CylinderInside { .. } => 0.0,
        }
    }

    /// Advances the wall's own kinematic state by `dt` [s].
    pub fn advance(&mut self, dt: f64) {
        if let Motion::Translate { velocity } = self.motion {
            self.displacement += velocity * dt;
        }
    }
}

/// False when a centre at `x` is surely not at a cylindrical radius strictly between `r_lo`
/// and `r_hi` [m]: a test on r² with a relative margin of 1e-9 (far above the rounding of r),
/// so that a particle far from a cylinder costs no square root or division (the compiler would
/// otherwise compute them ahead for every particle). The exact test follows in
/// `cylinder_geometry`.
#[inline(always)]
fn cylinder_may_touch(x: DVec3, r_lo: f64, r_hi: f64) -> bool {
    let r2 = x.x * x.x + x.y * x.y;
    let lo = r_lo.max(0.0);
    r2 < r_hi * r_hi * (1.0 + 1e-9) && r2 > lo * lo * (1.0 - 1e-9)
}

/// Sphere against a z-axis cylinder of radius `radius`; `side` = +1 for particles outside it,
/// −1 for particles inside. The normal points from the wall to the particle (radially).
#[inline(never)]
fn cylinder_geometry(x: DVec3, a: f64, radius: f64, side: f64) -> Option<Geometry> {
    let (r, dist) = cylinder_distance(x, radius, side);
    let overlap = a - dist;
    if overlap <= 0.0 || dist <= 0.0 || r == 0.0 {
        return None;
    }
    let n = DVec3::new(side * x.x / r, side * x.y / r, 0.0);
    Some(Geometry { n, overlap, lever_i: a - 0.5 * overlap, lever_j: 0.0 })
}

/// The cylindrical radius r of `x` and its distance from a z-cylinder of radius `radius` [m] on
/// side `side` (+1 outside, −1 inside): what `cylinder_geometry` and `Wall::within` both test.
#[inline(always)]
fn cylinder_distance(x: DVec3, radius: f64, side: f64) -> (f64, f64) {
    let r = (x.x * x.x + x.y * x.y).sqrt();
    (r, side * (r - radius))
}

/// The particles that may touch a wall (a wall "Verlet list", one flag per particle), so that a
/// force evaluation tests only those: on the shared bed 4 % of the particles lie near its floor,
/// and the wall pass over all of them cost 10 % of a step's instructions.
///
/// A particle is a candidate when, at the refresh, its position at the last pair-list build lies
/// within a + `margin` of some wall (`margin` = the Verlet skin) or it keeps wall state (a spring
/// or a touching output) to clear. The flags stay valid while no particle has moved more than
/// skin/2 since the pair list was built (the list's own rebuild trigger; each build refreshes
/// them) and no plane has moved more than skin/4 along its normal since the refresh: a particle
/// that is not a candidate is then still apart from every wall by at least skin/4 and keeps no
/// wall state, so skipping it changes no bit. (A refresh between builds from the current
/// positions would not do: a particle may have moved skin/2 away from a wall since the build
/// and come back skin/2 past its build position, a whole skin, before the next build.) Particles wrapped across a periodic boundary are marked as candidates until
/// the next refresh. Derived state: never checkpointed.
#[derive(Debug, Clone, Default)]
pub struct WallCandidates {
    /// Per particle: may touch a wall, or keeps wall state.
    near: Vec<bool>,
    /// Pair-list build the flags belong to.
    build: u64,
    /// Margin [m] (the skin at the refresh).
    margin: f64,
    /// The walls' shapes and normal offsets at the refresh.
    shapes: Vec<Shape>,
    offsets: Vec<f64>,
    valid: bool,
}

impl WallCandidates {
    /// True when the flags can be used for `n` particles, pair-list build `build` and these
    /// walls with a list of skin `skin` [m].
    pub fn is_current(&self, walls: &[Wall], n: usize, build: u64, skin: f64) -> bool {
        self.valid
            && self.near.len() == n
            && self.build == build
            && self.margin == skin
            && self.shapes.len() == walls.len()
            && walls
                .iter()
                .zip(&self.shapes)
                .zip(&self.offsets)
                .all(|((w, shape), off)| w.shape == *shape && (w.normal_offset() - off).abs() <= 0.25 * skin)
    }

    /// Recomputes the flags from positions `pos` and radii `radius`; `kept(p)` says whether
    /// particle p keeps wall state. `build` is the pair list's build, `skin` its skin [m].
    pub fn refresh(
        &mut self,
        walls: &[Wall],
        pos: &[DVec3],
        radius: &[f64],
        kept: impl Fn(usize) -> bool + Sync,
        build: u64,
        skin: f64,
    ) {
        use rayon::prelude::*;
        self.near.resize(pos.len(), false);
        self.near.par_iter_mut().enumerate().for_each(|(p, near)| {
            *near = kept(p) || walls.iter().any(|w| w.within(pos[p], radius[p], skin));
        });
        self.build = build;
        self.margin = skin;
        self.shapes = walls.iter().map(|w| w.shape).collect();
        self.offsets = walls.iter().map(Wall::normal_offset).collect();
        self.valid = true;
    }

    /// Marks particle `p` as a candidate until the next refresh (after it wrapped).
    pub fn mark(&mut self, p: usize) {
        if let Some(near) = self.near.get_mut(p) {
            *near = true;
        }
    }

    /// The flags, one per particle.
    pub fn near(&self) -> &[bool] {
        &self.near
    }

    /// Bytes held (capacities).
    pub fn memory_bytes(&self) -> usize {
        self.near.capacity() + (self.shapes.capacity() * std::mem::size_of::<Shape>()) + self.offsets.capacity() * 8
    }

    /// Number of candidates.
    pub fn count(&self) -> usize {
        self.near.iter().filter(|&&b| b).count()
    }
}

/// What one particle–wall contact keeps from the last force evaluation (kept small: there is
/// one per particle and wall); `Simulation::wall_view` adds the geometry back.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallOut {
    pub touching: bool,
    pub sliding: bool,
    /// Total contact force on the particle [N].
    pub force: DVec3,
}

/// A particle–wall contact as of the last force evaluation, with its geometry recomputed from
/// the (unchanged) position.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallContact {
    pub touching: bool,
    pub sliding: bool,
    /// Overlap δ [m].
    pub overlap: f64,
    /// Unit normal from the wall to the particle.
    pub n: DVec3,
    /// Normal and tangential force on the particle [N].
    pub f_normal: DVec3,
    pub f_tangential: DVec3,
}

/// Springs of one particle–wall contact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallSprings {
    /// Tangential spring ξ [m].
    pub tangential: DVec3,
    /// Rolling and torsion springs (zero unless those resistances are on).
    pub spin: SpinSprings,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The r² pre-test of the cylinders rejects only spheres that the exact test rejects too:
    /// centres swept across both edges of the contact band (radius R, R + a outside; R − a, R
    /// inside), down to steps of a few ulps of r, give the same geometry with and without it.
    #[test]
    fn cylinder_pre_test_keeps_every_touching_sphere() {
        let a = 0.37e-3;
        for (shape, side, edges) in [
            (Shape::CylinderOutside { radius: 0.0104 }, 1.0, [0.0104, 0.0104 + a]),
            (Shape::CylinderInside { radius: 0.0411 }, -1.0, [0.0411 - a, 0.0411]),
        ] {
            let wall = Wall {
                name: "c".into(),
                shape,
                motion: Motion::RotateZ { omega: 0.0, r_min: 0.0 },
                displacement: DVec3::ZERO,
            };
            let radius = match shape {
                Shape::CylinderOutside { radius } | Shape::CylinderInside { radius } => radius,
                Shape::Plane { .. } => unreachable!(),
            };
            let mut touching = 0;
            for edge in edges {
                for step in [1e-6, 1e-12, 1e-15, 4e-17] {
                    for k in -40i32..=40 {
                        for phi in [0.0f64, 0.7, 2.9, -1.3] {
                            let r = edge + k as f64 * step;
                            let x = DVec3::new(r * phi.cos(), r * phi.sin(), 0.01);
                            let exact = cylinder_geometry(x, a, radius, side);
                            assert_eq!(wall.geometry(x, a), exact, "r = {r:e}, φ = {phi}");
                            touching += exact.is_some() as usize;
                        }
                    }
                }
            }
            assert!(touching > 500, "{touching} touching centres probed");
        }
    }

    #[test]
    fn cylinders_push_radially_towards_the_gap() {
        let inner = Wall {
            name: "in".into(),
            shape: Shape::CylinderOutside { radius: 1.0 },
            motion: Motion::RotateZ { omega: 0.0, r_min: 0.0 },
            displacement: DVec3::ZERO,
        };
        let g = inner.geometry(DVec3::new(0.0, 1.05, 0.3), 0.1).unwrap();
        assert!((g.overlap - 0.05).abs() < 1e-12 && (g.n - DVec3::Y).length() < 1e-15);
        let outer = Wall { shape: Shape::CylinderInside { radius: 2.0 }, ..inner.clone() };
        let g = outer.geometry(DVec3::new(1.95, 0.0, 0.0), 0.1).unwrap();
        assert!((g.overlap - 0.05).abs() < 1e-12 && (g.n + DVec3::X).length() < 1e-15);
        assert!(outer.geometry(DVec3::new(1.5, 0.0, 0.0), 0.1).is_none());
    }

    #[test]
    fn split_bottom_rotates_only_outside_split() {
        let w = Wall {
            name: "bottom".into(),
            shape: Shape::Plane { point0: DVec3::ZERO, normal: DVec3::Z },
            motion: Motion::RotateZ { omega: 2.0, r_min: 0.5 },
            displacement: DVec3::ZERO,
        };
        assert_eq!(w.velocity_at(DVec3::new(0.4, 0.0, 0.0)), DVec3::ZERO);
        assert_eq!(w.velocity_at(DVec3::new(0.6, 0.0, 0.0)), DVec3::new(0.0, 1.2, 0.0));
        assert_eq!(w.spin_at(DVec3::new(0.0, 0.7, 0.0)), DVec3::new(0.0, 0.0, 2.0));
    }
}
