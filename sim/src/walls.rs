//! Planar walls moving rigidly with a prescribed velocity.

use glam::DVec3;

use crate::config::WallSpec;
use crate::contact::SpinSprings;

#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    pub name: String,
    /// Point on the plane at t = 0 [m].
    pub point0: DVec3,
    /// Unit normal into the domain.
    pub normal: DVec3,
    /// Velocity [m/s].
    pub velocity: DVec3,
    /// Displacement since t = 0 [m], accumulated step by step (checkpointed).
    pub displacement: DVec3,
}

impl Wall {
    pub fn from_spec(s: &WallSpec) -> Self {
        Self {
            name: s.name.clone(),
            point0: s.point,
            normal: s.normal,
            velocity: s.velocity,
            displacement: DVec3::ZERO,
        }
    }

    /// Current point on the plane [m].
    #[inline]
    pub fn point(&self) -> DVec3 {
        self.point0 + self.displacement
    }

    /// True when the wall moves at all (static walls skip the kinematics).
    pub fn moves(&self) -> bool {
        self.velocity != DVec3::ZERO
    }
}

/// Result of one particle–wall contact in the last force evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallOut {
    pub touching: bool,
    pub sliding: bool,
    pub overlap: f64,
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
