//! The simulation state and one time step, as named phases:
//! kick (half), drift, re-neighbor if needed, forces, kick (half).
//!
//! Time integration is velocity Verlet (kick-drift-kick) for translation and rotation, as
//! LAMMPS `fix nve/sphere`: second order for position-dependent forces; the dashpots see the
//! half-step velocities, which keeps the scheme second order in the positions and makes the
//! velocity-dependent part first order in the velocities at fixed damping (the error-order
//! tests measure it).
//!
//! Every phase is deterministic for any rayon thread count: pair forces are owned by their pair
//! slot, and each particle sums its pairs in a fixed (ascending-partner) order.

use glam::DVec3;
use rayon::prelude::*;

use crate::boundary::PeriodicBox;
use crate::contact::{Law, SpinSprings, contact_velocity, pair_geometry, plane_geometry, reduced_radius};
use crate::neighbor::{PairList, PairOut};
use crate::rng::Rng;
use crate::state::{Kind, Particles};
use crate::walls::{Wall, WallOut, WallSprings};

/// Everything that evolves, plus the constants of the step.
#[derive(Debug, Clone)]
pub struct Simulation {
    pub particles: Particles,
    pub law: Law,
    /// Time step [s].
    pub dt: f64,
    /// Simulation time [s] (accumulated, checkpointed).
    pub time: f64,
    pub step: u64,
    /// Gravity [m/s²].
    pub gravity: DVec3,
    pub walls: Vec<Wall>,
    /// Springs of particle p on wall w at `p * wall_stride + w`.
    pub wall_springs: Vec<WallSprings>,
    pub wall_out: Vec<WallOut>,
    pub pbc: PeriodicBox,
    pub pairs: PairList,
    pub rng: Rng,
    forces_valid: bool,
}

impl Simulation {
    pub fn new(
        particles: Particles,
        law: Law,
        dt: f64,
        gravity: DVec3,
        walls: Vec<Wall>,
        pbc: PeriodicBox,
        skin: f64,
    ) -> Self {
        let stride = walls.len().max(1);
        let n = particles.len();
        Self {
            particles,
            law,
            dt,
            time: 0.0,
            step: 0,
            gravity,
            walls,
            wall_springs: vec![WallSprings::default(); n * stride],
            wall_out: vec![WallOut::default(); n * stride],
            pbc,
            pairs: PairList::new(skin, law.has_spin_resistance()),
            rng: Rng::seed_from(0),
            forces_valid: false,
        }
    }

    /// Slots per particle in `wall_springs` / `wall_out`.
    pub fn wall_stride(&self) -> usize {
        self.walls.len().max(1)
    }

    /// Evaluates forces at the current state if they are not known (first step, or after
    /// a state was restored without forces).
    pub fn ensure_forces(&mut self) {
        if !self.forces_valid {
            if self.pairs.needs_rebuild(&self.particles, &self.pbc) {
                self.pairs.rebuild(&self.particles, &self.pbc);
            }
            // No time has passed since the springs were last set: evaluate without advancing
            // them by v_t dt (as LAMMPS does in its setup force call).
            self.evaluate_forces(0.0);
        }
    }

    /// Marks the stored forces as those of the current state (after a checkpoint restore).
    pub fn set_forces_valid(&mut self) {
        self.forces_valid = true;
    }

    /// Advances one time step.
    pub fn step(&mut self) {
        self.ensure_forces();
        let h = 0.5 * self.dt;
        self.kick(h);
        self.drift();
        if self.pairs.needs_rebuild(&self.particles, &self.pbc) {
            self.pairs.rebuild(&self.particles, &self.pbc);
        }
        self.compute_forces();
        self.kick(h);
        self.step += 1;
    }

    /// v += F/m h, ω += τ/I h for free particles.
    fn kick(&mut self, h: f64) {
        let p = &mut self.particles;
        p.vel
            .par_iter_mut()
            .zip(p.omega.par_iter_mut())
            .zip(p.force.par_iter().zip(p.torque.par_iter()))
            .zip(p.inv_mass.par_iter().zip(p.inv_inertia.par_iter()))
            .for_each(|(((v, w), (f, t)), (im, ii))| {
                if *im != 0.0 {
                    *v += *f * (*im * h);
                    *w += *t * (*ii * h);
                }
            });
    }

    /// x += v dt; glued particles take their wall's velocity; walls move; periodic wrap.
    fn drift(&mut self) {
        let dt = self.dt;
        let walls = &self.walls;
        let pbc = self.pbc;
        let p = &mut self.particles;
        p.pos.par_iter_mut().zip(p.vel.par_iter_mut()).zip(p.kind.par_iter()).for_each(|((x, v), kind)| {
            if let Kind::Glued(w) = kind {
                *v = walls[*w as usize].velocity;
            }
            *x = pbc.wrap(*x + *v * dt);
        });
        for w in &mut self.walls {
            if w.moves() {
                w.displacement += w.velocity * dt;
            }
        }
        self.time += dt;
    }

    /// Forces and torques of all contacts and gravity at the current state, advancing every
    /// spring by v_t dt (the force evaluation of a step).
    pub fn compute_forces(&mut self) {
        self.evaluate_forces(self.dt);
    }

    /// Forces and torques with the springs advanced by v_t `spring_dt` before the Coulomb cut
    /// (`spring_dt` = dt within a step, 0 for an evaluation at an instant already integrated).
    pub fn evaluate_forces(&mut self, spring_dt: f64) {
        let law = self.law;
        let dt = spring_dt;
        let pbc = self.pbc;
        let p = &self.particles;
        // Phase 1: every pair slot computes its own force and updates its own springs.
        let pairs = &mut self.pairs;
        let zipped =
            pairs.i.par_iter().zip(pairs.j.par_iter()).zip(pairs.spring.par_iter_mut()).zip(pairs.out.par_iter_mut());
        if law.has_spin_resistance() {
            zipped.zip(pairs.spin.par_iter_mut()).for_each(|((((&i, &j), spring), out), spin)| {
                *out = pair_contact(&law, &pbc, p, (i as usize, j as usize), spring, Some(spin), dt);
            });
        } else {
            zipped.for_each(|(((&i, &j), spring), out)| {
                *out = pair_contact(&law, &pbc, p, (i as usize, j as usize), spring, None, dt);
            });
        }
        // Phase 2: every particle gathers its pairs in CSR order, then its walls and gravity.
        let stride = self.walls.len().max(1);
        let nw = self.walls.len();
        let walls = &self.walls;
        let gravity = self.gravity;
        let pairs = &self.pairs;
        let p = &mut self.particles;
        let (pos, vel, omega, radius, mass) = (&p.pos, &p.vel, &p.omega, &p.radius, &p.mass);
        p.force
            .par_iter_mut()
            .zip(p.torque.par_iter_mut())
            .zip(self.wall_springs.par_chunks_mut(stride).zip(self.wall_out.par_chunks_mut(stride)))
            .enumerate()
            .for_each(|(a, ((force, torque), (wsprings, wouts)))| {
                let mut f = mass[a] * gravity;
                let mut t = DVec3::ZERO;
                for &e in &pairs.entries[pairs.offsets[a] as usize..pairs.offsets[a + 1] as usize] {
                    let o = &pairs.out[(e >> 1) as usize];
                    if !o.touching {
                        continue;
                    }
                    if e & 1 == 0 {
                        f += o.f_normal + o.f_tangential;
                        t += o.torque_i;
                    } else {
                        f -= o.f_normal + o.f_tangential;
                        t += o.torque_j;
                    }
                }
                for w in 0..nw {
                    let wall = &walls[w];
                    match plane_geometry(pos[a], radius[a], wall.point(), wall.normal) {
                        None => {
                            wsprings[w] = WallSprings::default();
                            wouts[w] = WallOut::default();
                        }
                        Some(g) => {
                            let v_ij = contact_velocity(&g, vel[a], wall.velocity, omega[a], DVec3::ZERO);
                            let r = law.evaluate(&g, v_ij, wsprings[w].tangential, dt);
                            wsprings[w].tangential = r.spring;
                            if law.has_spin_resistance() {
                                let fn_mag = r.f_normal.dot(g.n);
                                t += law.spin_torque(&g, radius[a], omega[a], fn_mag, &mut wsprings[w].spin, dt);
                            }
                            wouts[w] = WallOut {
                                touching: true,
                                sliding: r.sliding,
                                overlap: g.overlap,
                                f_normal: r.f_normal,
                                f_tangential: r.f_tangential,
                            };
                            f += r.f_normal + r.f_tangential;
                            t += r.torque_i;
                        }
                    }
                }
                *force = f;
                *torque = t;
            });
        self.forces_valid = true;
    }

    /// Number of touching contacts (pairs and walls).
    pub fn contact_count(&self) -> usize {
        self.pairs.out.iter().filter(|o| o.touching).count() + self.wall_out.iter().filter(|o| o.touching).count()
    }

    /// Elastic energy stored in the normal springs, ½ k_n δ² [J].
    pub fn elastic_normal(&self) -> f64 {
        let kn = self.law.normal.kn;
        let pp: f64 = self.pairs.out.iter().filter(|o| o.touching).map(|o| 0.5 * kn * o.overlap * o.overlap).sum();
        let pw: f64 = self.wall_out.iter().filter(|o| o.touching).map(|o| 0.5 * kn * o.overlap * o.overlap).sum();
        pp + pw
    }

    /// Elastic energy stored in the tangential springs, ½ k_t |ξ|² [J].
    pub fn elastic_tangential(&self) -> f64 {
        let kt = self.law.tangential.kt;
        let pp: f64 = self.pairs.spring.iter().map(|s| 0.5 * kt * s.length_squared()).sum();
        let pw: f64 = self.wall_springs.iter().map(|s| 0.5 * kt * s.tangential.length_squared()).sum();
        pp + pw
    }

    /// Potential energy in gravity, −Σ m g·x over free particles [J] (meaningful when gravity
    /// is normal to the periodic axes).
    pub fn potential_gravity(&self) -> f64 {
        let p = &self.particles;
        (0..p.len()).filter(|&i| p.kind[i] == Kind::Free).map(|i| -p.mass[i] * self.gravity.dot(p.pos[i])).sum()
    }

    /// Largest overlap relative to the smaller radius of the pair.
    pub fn max_overlap_ratio(&self) -> f64 {
        let p = &self.particles;
        let pp = (0..self.pairs.len())
            .filter(|&k| self.pairs.out[k].touching)
            .map(|k| {
                self.pairs.out[k].overlap / p.radius[self.pairs.i[k] as usize].min(p.radius[self.pairs.j[k] as usize])
            })
            .fold(0.0, f64::max);
        let stride = self.wall_stride();
        let pw = self
            .wall_out
            .iter()
            .enumerate()
            .filter(|(_, o)| o.touching)
            .map(|(k, o)| o.overlap / p.radius[k / stride])
            .fold(0.0, f64::max);
        pp.max(pw)
    }
}

/// One particle pair's contact at the current state: force, torques, updated springs. Returns
/// an empty result (and zeroes the springs) when the pair does not touch.
#[inline]
fn pair_contact(
    law: &Law,
    pbc: &PeriodicBox,
    p: &Particles,
    (i, j): (usize, usize),
    spring: &mut DVec3,
    spin: Option<&mut SpinSprings>,
    dt: f64,
) -> PairOut {
    let r_ij = pbc.min_image(p.pos[i] - p.pos[j]);
    let Some(g) = pair_geometry(r_ij, p.radius[i], p.radius[j]) else {
        *spring = DVec3::ZERO;
        if let Some(s) = spin {
            *s = SpinSprings::default();
        }
        return PairOut::default();
    };
    let v_ij = contact_velocity(&g, p.vel[i], p.vel[j], p.omega[i], p.omega[j]);
    let r = law.evaluate(&g, v_ij, *spring, dt);
    *spring = r.spring;
    let (mut torque_i, mut torque_j) = (r.torque_i, r.torque_j);
    if let Some(s) = spin {
        let a_red = reduced_radius(p.radius[i], p.radius[j]);
        let t = law.spin_torque(&g, a_red, p.omega[i] - p.omega[j], r.f_normal.dot(g.n), s, dt);
        torque_i += t;
        torque_j -= t;
    }
    PairOut {
        touching: true,
        sliding: r.sliding,
        overlap: g.overlap,
        n: g.n,
        f_normal: r.f_normal,
        f_tangential: r.f_tangential,
        torque_i,
        torque_j,
    }
}
