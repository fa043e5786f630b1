//! The first half of a velocity-Verlet step for one block of particles: the half kick
//! v += F/m h, ω += τ/I h (free particles), the work of gravity over the drift, the drift
//! x += v dt with the periodic wrap (glued particles move rigidly with their wall), the
//! Verlet list's rebuild check and, in a sector, which particles left it through a face.
//!
//! Blocks are the force evaluation's owner blocks (`neighbor::OWNER_BLOCK` particles), so the
//! same code runs either as its own pass over the particles (`Simulation::step`) or fused into
//! the end of the previous step's force evaluation, block by block, while the block's data are
//! still in cache (`Simulation::steps`): the per-block sums are the same bits either way.

use glam::DVec3;

use crate::boundary::{PeriodicBox, Sector};
use crate::state::Kind;
use crate::walls::{Motion, Wall};

/// What one block of particles reports from its drift.
#[derive(Debug, Clone, Default)]
pub struct DriftBlock {
    /// Work of gravity over the drift [J], summed in slot order.
    pub work_gravity: f64,
    /// The particles that moved more than half the skin since the last build (slots, ascending).
    pub far: Vec<u32>,
    /// Free particles that wrapped across the periodic box, with the box edges they moved by.
    pub box_wraps: Vec<(usize, [i8; 3])>,
    /// Particles that left the sector (slots, ascending) and through which face
    /// (`Sector::crossing`, ±1), to be moved back by `Simulation::wrap_sector`.
    pub sector_wraps: Vec<(u32, i8)>,
    /// The largest squared speed in the block after the kick [m²/s²] (each particle moved by
    /// at most its speed times dt): infinite where some speed is not a number.
    pub max_speed2: f64,
}

/// The constants of one drift.
#[derive(Debug, Clone)]
pub struct Drift<'a> {
    /// Time step and half step [s].
    pub dt: f64,
    pub h: f64,
    /// Gravity [m/s²].
    pub gravity: DVec3,
    pub walls: &'a [Wall],
    /// Rotation of each wall's material over the step (cos, sin of Ω dt).
    pub turn: Vec<(f64, f64)>,
    pub pbc: PeriodicBox,
    /// Positions at the last build (empty: no list, nothing to check) and (skin/2)² [m²].
    pub reference: &'a [DVec3],
    pub limit2: f64,
    /// The angular-periodic sector, if any.
    pub sector: Option<Sector>,
}

/// The per-particle properties a drift reads, as slices of one block.
#[derive(Debug, Clone, Copy)]
pub struct BlockProps<'a> {
    pub force: &'a [DVec3],
    pub torque: &'a [DVec3],
    pub mass: &'a [f64],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    pub kind: &'a [Kind],
    /// The previous step's second half kick, by this half step [s], to apply first (fused
    /// into the force evaluation, whose forces `force` and `torque` are): the same bits as
    /// its own pass over the block before the drift, without the pass.
    pub finish_kick: Option<f64>,
}

impl<'a> Drift<'a> {
    pub fn new(
        dt: f64,
        h: f64,
        gravity: DVec3,
        walls: &'a [Wall],
        (pbc, sector): (PeriodicBox, Option<Sector>),
        reference: &'a [DVec3],
        limit2: f64,
    ) -> Self {
        let turn = walls
            .iter()
            .map(|w| match w.motion {
                Motion::RotateZ { omega, .. } => ((omega * dt).cos(), (omega * dt).sin()),
                Motion::Translate { .. } => (1.0, 0.0),
            })
            .collect();
        Self { dt, h, gravity, walls, turn, pbc, reference, limit2, sector }
    }

    /// Kicks and drifts the block of particles from slot `first` (positions `xs`, velocities
    /// `vs`, spins `ws`, properties `p`, all of the block's length).
    pub fn block(
        &self,
        first: usize,
        xs: &mut [DVec3],
        vs: &mut [DVec3],
        ws: &mut [DVec3],
        p: BlockProps<'_>,
    ) -> DriftBlock {
        // Inlined apart with and without a sector, so the loop without one holds no trace of it.
        match &self.sector {
            Some(sec) => self.kick_and_drift(first, xs, vs, ws, p, Some(sec)),
            None => self.kick_and_drift(first, xs, vs, ws, p, None),
        }
    }

    /// `block` for a frame with or without a `sector`.
    #[inline(always)]
    fn kick_and_drift(
        &self,
        first: usize,
        xs: &mut [DVec3],
        vs: &mut [DVec3],
        ws: &mut [DVec3],
        p: BlockProps<'_>,
        sector: Option<&Sector>,
    ) -> DriftBlock {
        let mut out = DriftBlock::default();
        let (dt, h, gravity, pbc) = (self.dt, self.h, self.gravity, self.pbc);
        let r = first..first + xs.len();
        let refs = if self.reference.is_empty() { &[][..] } else { &self.reference[r.clone()] };
        let (fs, ts, ms) = (&p.force[..xs.len()], &p.torque[..xs.len()], &p.mass[..xs.len()]);
        let (ims, iis, ks) = (&p.inv_mass[..xs.len()], &p.inv_inertia[..xs.len()], &p.kind[..xs.len()]);
        let parts = xs.iter_mut().zip(vs.iter_mut()).zip(ws.iter_mut());
        let props = fs.iter().zip(ts).zip(ms.iter().zip(ims).zip(iis.iter().zip(ks)));
        for (l, (((x, v), w), ((f, t), ((m, &im), (ii, k))))) in parts.zip(props).enumerate() {
            if im != 0.0 {
                if let Some(h) = p.finish_kick {
                    *v += *f * (im * h);
                    *w += *t * (ii * h);
                }
                *v += *f * (im * h);
                *w += *t * (ii * h);
                out.work_gravity += m * gravity.dot(*v) * dt;
            }
            let moved = match *k {
                Kind::Glued(k) => {
                    let wall = &self.walls[k as usize];
                    *x = match wall.motion {
                        Motion::Translate { velocity } => *x + velocity * dt,
                        Motion::RotateZ { .. } if wall.velocity_at(*x) != DVec3::ZERO => {
                            let (c, s) = self.turn[k as usize];
                            DVec3::new(c * x.x - s * x.y, s * x.x + c * x.y, x.z)
                        }
                        Motion::RotateZ { .. } => *x,
                    };
                    *v = wall.velocity_at(*x);
                    *w = wall.spin_at(*x);
                    *x
                }
                _ => {
                    let moved = *x + *v * dt;
                    *x = pbc.wrap(moved);
                    if *x != moved {
                        let sign = |a: f64, b: f64| (b > a) as i8 - (b < a) as i8;
                        out.box_wraps.push((r.start + l, [sign(moved.x, x.x), sign(moved.y, x.y), sign(moved.z, x.z)]));
                    }
                    moved
                }
            };
            if let Some(x0) = refs.get(l)
                && (moved - *x0).length_squared() > self.limit2
            {
                out.far.push((first + l) as u32);
            }
            let v2 = v.length_squared();
            out.max_speed2 = if v2.is_nan() { f64::INFINITY } else { out.max_speed2.max(v2) };
            if let Some(sec) = sector {
                let k = sec.crossing(*x);
                if k != 0 {
                    out.sector_wraps.push(((first + l) as u32, k as i8));
                }
            }
        }
        out
    }
}
