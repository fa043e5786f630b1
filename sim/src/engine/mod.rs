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

use crate::boundary::{PeriodicBox, Sector};

use crate::contact::{Geometry, Law, SpinSprings, contact_velocity, energy};
use crate::drift::{BlockProps, Drift, DriftBlock};
use crate::neighbor::{OWNER_BLOCK, PairList, PairOut, spatial_order};
use crate::rng::Rng;
use crate::state::{Kind, Particles, reorder_strided};
use crate::walls::{Wall, WallCandidates, WallContact, WallOut};

mod awake;
pub mod clock;
mod pairs;
mod prefetch;
mod shared;
use clock::Stamp;
pub use pairs::CrossResult;
use pairs::{
    BlockAudit, BlockPairs, ListView, PENDING, PairFrame, SEP_GENERAL, SEP_PLAIN, SEP_SECTOR, SEP_SHIFTED, Separation,
    StateView, add_partner_side, cross_chunk,
};
use shared::{Arrays, ChunkParts, Layout, RangeParts, Region};

/// The particles are put into a spatial (row-of-cells) order at the start of every step whose number
/// is a multiple of this (as LAMMPS `atom_modify sort`, whose default is also 1000 steps): a
/// fixed schedule, so that a run resumed from a checkpoint (which stores the storage order)
/// sorts at the same steps and stays bit-identical.
pub const SORT_EVERY_STEPS: u64 = 1000;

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
    pub wall_springs: Vec<DVec3>,
    /// Rolling and torsion springs on the walls, laid out as `wall_springs`; empty unless the
    /// law has rolling or torsion resistance.
    pub wall_spin: Vec<SpinSprings>,
    pub wall_out: Vec<WallOut>,
    /// The particles that may touch a wall (derived, refreshed at each pair-list build).
    pub wall_candidates: WallCandidates,
    /// Running energy audit (checkpointed).
    pub audit: EnergyAudit,
    pub pbc: PeriodicBox,
    /// Angular-periodic sector about z (split-bottom cells), `None` for boxes and full rings.
    pub sector: Option<Sector>,
    pub pairs: PairList,
    pub rng: Rng,
    /// Protocol phase (`prepare`, `shear`; empty for single-phase scenes), checkpointed.
    pub phase: String,
    /// Step at which the current phase began (or, after a branch that changed dt, the branch
    /// point: see `protocol::rebase_phase_to_dt`).
    pub phase_start_step: u64,
    /// Seconds of the current phase that ran before `phase_start_step` at another dt; 0 unless
    /// a branch changed dt during the phase. Checkpointed.
    pub phase_elapsed_before_s: f64,
    /// Largest speed [m/s] a free particle keeps after a step (`None`: no cap). Set only while a
    /// split-bottom cell settles (`split_bottom.settle_max_speed`), as deposition in a viscous
    /// medium would; the kinetic energy it removes counts as dissipated in the energy audit.
    pub speed_cap: Option<f64>,
    /// Wall-clock time spent in each phase of the step (for `sim bench`; not state).
    pub timers: StepTimers,
    /// Results of the cross pairs within a force evaluation (scratch, kept to reuse its memory).
    cross: Vec<CrossResult>,
    /// The first half of the next step, already done for every particle by the last force
    /// evaluation (`steps`): what its blocks reported, for `finish_drift`.
    drifted: Option<Vec<DriftBlock>>,
    /// The far movers of the last drift (scratch, kept to reuse its memory).
    far: Vec<u32>,
    forces_valid: bool,
    /// The pair and wall outputs of the last evaluation (touching flags, forces) are not those of
    /// the current state: it was restored from a checkpoint, which does not hold them, and no
    /// evaluation has run since. The elastic energy and the contact count are then taken from
    /// the geometry (`elastic_normal`, `contact_count`).
    outputs_stale: bool,
    /// The force and torque sums already hold their starting values, gravity and zero (the
    /// last evaluation was fused with a drift, which set them block by block once its kicks
    /// had read them, while they were in cache): the next evaluation skips that pass.
    forces_preset: bool,
    /// Keeps a worker awake between the evaluations of `steps` (`awake`).
    spinner: awake::Spinner,
}

/// Energy bookkeeping since the audit started [J]: the work of gravity and of the prescribed
/// motions (walls, glued and fixed particles) against the change of kinetic and elastic energy
/// plus what the contacts dissipated. The residual is the time-integration error.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnergyAudit {
    /// Kinetic plus elastic energy when the audit started.
    pub initial_energy: f64,
    pub work_gravity: f64,
    pub work_walls: f64,
    pub dissipated: f64,
    /// False until `start_audit` (or a restored checkpoint) set `initial_energy`.
    pub started: bool,
}

/// Scales the velocity of every free particle faster than `cap` [m/s] down to `cap`; returns the
/// kinetic energy removed [J], summed deterministically.
fn cap_speeds(p: &mut Particles, cap: f64) -> f64 {
    let cap2 = cap * cap;
    let removed: Vec<f64> = p
        .vel
        .par_iter_mut()
        .zip(p.mass.par_iter().zip(p.inv_mass.par_iter()))
        .map(|(v, (m, im))| {
            let v2 = v.length_squared();
            if *im == 0.0 || v2 <= cap2 {
                return 0.0;
            }
            *v *= cap / v2.sqrt();
            0.5 * m * (v2 - cap2)
        })
        .collect();
    block_sum(&removed, |e| *e)
}

/// Deterministic sum for any thread count: fixed blocks summed in parallel, then in order.
fn block_sum<T: Sync>(items: &[T], f: impl Fn(&T) -> f64 + Sync) -> f64 {
    const BLOCK: usize = 4096;
    let partial: Vec<f64> = items.par_chunks(BLOCK).map(|c| c.iter().map(&f).sum::<f64>()).collect();
    partial.iter().sum()
}

/// Accumulated time per phase of the step [s]: wall time, or on-CPU time (`clock`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimers {
    /// The first half kick, the drift (with the rebuild check), wall motion and periodic wraps,
    /// in one pass.
    pub integration: f64,
    /// Verlet-list rebuilds, the far-mover checks and the spatial sorts (the displacement
    /// check is part of the drift).
    pub neighbor: f64,
    /// Contact forces, gravity, the per-particle gather and the second half kick (fused into
    /// the gather).
    pub forces: f64,
    /// Of `forces`: the parallel regions of the force evaluations, and in them,
    /// summed over the jobs, the cross pairs' chunks (phase 1, without the wait for the last
    /// chunk) and the ranges (phase 2, each from the end of that wait to its last block) [s].
    pub region: f64,
    pub cross_pairs: f64,
    pub ranges: f64,
    /// The slowest range of each evaluation, summed over the evaluations [s].
    pub slowest_range: f64,
    /// Force evaluations timed.
    pub evaluations: u64,
    /// Of `forces`: making the near list usable (its builds) [s].
    pub near: f64,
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
            wall_springs: vec![DVec3::ZERO; n * stride],
            wall_spin: vec![SpinSprings::default(); if law.has_spin_resistance() { n * stride } else { 0 }],
            wall_out: vec![WallOut::default(); n * stride],
            wall_candidates: WallCandidates::default(),
            audit: EnergyAudit::default(),
            pbc,
            sector: None,
            pairs: PairList::with_springs(
                skin,
                law.has_friction() || law.has_spin_resistance(),
                law.has_spin_resistance(),
            ),
            rng: Rng::seed_from(0),
            phase: String::new(),
            phase_start_step: 0,
            phase_elapsed_before_s: 0.0,
            speed_cap: None,
            timers: StepTimers::default(),
            cross: Vec::new(),
            drifted: None,
            spinner: Default::default(),
            far: Vec::new(),
            forces_valid: false,
            outputs_stale: false,
            forces_preset: false,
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
            if self.pairs.needs_rebuild(&self.particles) {
                self.rebuild_pairs();
            }
            // No time has passed since the springs were last set: evaluate without advancing
            // them by v_t dt (as LAMMPS does in its setup force call).
            self.evaluate_forces(0.0, None);
        }
    }

    /// Sets the friction coefficient μ_p; tangential springs are kept only while it is > 0 (or
    /// rolling/torsion resistance is on).
    pub fn set_friction(&mut self, mu: f64) {
        self.law.tangential.mu = mu;
        self.pairs.set_springs_enabled(self.law.has_friction() || self.law.has_spin_resistance());
    }

    /// Rebuilds the Verlet list (with sector images when the cell has a sector).
    pub fn rebuild_pairs(&mut self) {
        self.pairs.rebuild(&self.particles, &self.pbc, self.sector.as_ref());
    }

    /// Sets the velocity and spin of every glued particle to those of its wall's material
    /// (after a wall's motion changed, e.g. the rotation started).
    pub fn sync_glued(&mut self) {
        let p = &mut self.particles;
        for i in 0..p.len() {
            if let Kind::Glued(w) = p.kind[i] {
                let wall = &self.walls[w as usize];
                p.vel[i] = wall.velocity_at(p.pos[i]);
                p.omega[i] = wall.spin_at(p.pos[i]);
            }
        }
    }

    /// Angular momentum of the free particles about the z axis through the origin, orbital
    /// plus spin [kg m²/s].
    pub fn angular_momentum_z(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Free)
            .map(|i| {
                let (x, v) = (p.pos[i], p.vel[i]);
                p.mass[i] * (x.x * v.y - x.y * v.x)
                    + crate::state::sphere_inertia(p.mass[i], p.radius[i]) * p.omega[i].z
            })
            .sum()
    }

    /// Marks the stored forces as those of the current state (after a checkpoint restore, whose
    /// pair and wall outputs are not known until the next evaluation).
    pub fn set_forces_valid(&mut self) {
        self.forces_valid = true;
        self.outputs_stale = true;
    }

    /// Puts the particles into a spatially coherent order (`neighbor::spatial_order` on cells
    /// of the interaction range) and rebuilds the pair list; the dynamics are unchanged up to
    /// the order of floating-point sums.
    pub fn sort_spatially(&mut self) {
        let reach = 2.0 * self.particles.radius_max() + self.pairs.skin;
        let order = spatial_order(&self.particles.pos, reach);
        self.apply_order(&order);
    }

    /// Reorders every per-particle array so that new slot `s` holds old slot `order[s]`
    /// (particles, wall springs and outputs, pair springs), then rebuilds the pair list.
    pub fn apply_order(&mut self, order: &[u32]) {
        let n = self.particles.len();
        let mut inverse = vec![0u32; n];
        for (new, &old) in order.iter().enumerate() {
            inverse[old as usize] = new as u32;
        }
        self.particles.permute(order);
        let stride = self.wall_stride();
        self.wall_springs = reorder_strided(&self.wall_springs, order, stride);
        if !self.wall_spin.is_empty() {
            self.wall_spin = reorder_strided(&self.wall_spin, order, stride);
        }
        self.wall_out = reorder_strided(&self.wall_out, order, stride);
        self.pairs.permute(&inverse, self.sector.as_ref());
        self.rebuild_pairs();
    }

    /// Advances one time step.
    ///
    /// Steps run inside the rayon pool (`rayon::scope`): the step's parallel regions are then
    /// joins of a worker that is already running, not jobs injected from outside, each of which
    /// cost two thread wake-ups (the pool's workers and then the caller; 0.25–0.45 ms per
    /// region at 2 threads on this project's VMs, against a 4-ms step).
    pub fn step(&mut self) {
        rayon::scope(|_| self.step_fused(false));
    }

    /// Advances `n` time steps, the same bits as `n` calls of `step`; nothing may look at the
    /// state in between. Each step's force evaluation then also does the first half of the
    /// next step (half kick, drift, rebuild check) block by block while the block's data are in
    /// cache, instead of a pass of its own over every particle (except before a step that
    /// sorts the particles, and while speeds are capped, which must come between the two).
    pub fn steps(&mut self, n: u64) {
        rayon::scope(|s| {
            for k in 0..n {
                let fuse = k + 1 < n && !(self.step + 1).is_multiple_of(SORT_EVERY_STEPS) && self.speed_cap.is_none();
                self.step_fused(fuse);
                if k + 1 < n {
                    self.spinner.start(s);
                }
            }
            self.spinner.stop_now();
        });
    }

    /// One step; with `fuse_next`, its force evaluation also does the first half of the next.
    fn step_fused(&mut self, fuse_next: bool) {
        let secs = |a: Stamp, b: Stamp| a.until(&b);
        if self.step.is_multiple_of(SORT_EVERY_STEPS) {
            assert!(self.drifted.is_none(), "a sort must come before the step's drift");
            let t = Stamp::now();
            self.sort_spatially();
            self.timers.neighbor += t.elapsed();
        }
        let h = 0.5 * self.dt;
        if self.drifted.is_none() {
            self.ensure_forces();
        }
        let t0 = Stamp::now();
        let unbuilt = match self.drifted.take() {
            Some(blocks) => self.finish_drift(blocks),
            None => self.kick_drift(h),
        };
        let t1 = Stamp::now();
        if self.needs_build(unbuilt) {
            self.rebuild_pairs();
        }
        let t2 = Stamp::now();
        self.drifted = self.evaluate(self.dt, Some(h), fuse_next);
        if let Some(cap) = self.speed_cap {
            self.audit.dissipated += cap_speeds(&mut self.particles, cap);
        }
        let t3 = Stamp::now();
        self.timers.integration += secs(t0, t1);
        self.timers.neighbor += secs(t1, t2);
        self.timers.forces += secs(t2, t3);
        self.step += 1;
    }

    /// Bytes held by the state, the pair list and the wall contacts (capacities).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let p = &self.particles;
        let v3 = size_of::<DVec3>();
        let particles = p.id.capacity() * 4
            + (p.pos.capacity() + p.vel.capacity() + p.omega.capacity() + p.force.capacity() + p.torque.capacity())
                * v3
            + (p.radius.capacity() + p.mass.capacity() + p.inv_mass.capacity() + p.inv_inertia.capacity()) * 8
            + p.kind.capacity() * size_of::<Kind>();
        let pairs = self.pairs.memory_bytes();
        let walls = self.wall_springs.capacity() * size_of::<DVec3>()
            + self.wall_spin.capacity() * size_of::<SpinSprings>()
            + self.wall_out.capacity() * size_of::<WallOut>()
            + self.wall_candidates.memory_bytes();
        particles + pairs + walls
    }

    /// One pass over the particles in blocks of `OWNER_BLOCK` (`drift::Drift::block`): the
    /// first half kick (v += F/m h, ω += τ/I h for free particles), the work of gravity over
    /// the drift (Σ m g·v dt with the kicked velocities, exactly −ΔPE of the drift), the drift
    /// x += v dt with the periodic wrap (glued particles move rigidly with their wall, rotating
    /// walls by an exact rotation) and the displacement check; then `finish_drift` (and its
    /// result).
    fn kick_drift(&mut self, h: f64) -> bool {
        let (reference, limit2) = self.pairs.displacement_reference();
        let n = self.particles.len();
        let reference = if reference.len() == n { reference } else { &[][..] };
        let drift = Drift::new(self.dt, h, self.gravity, &self.walls, (self.pbc, self.sector), reference, limit2);
        let Particles { pos, vel, omega, force, torque, mass, inv_mass, inv_inertia, kind, .. } = &mut self.particles;
        let (force, torque, mass, inv_mass, inv_inertia, kind) =
            (&*force, &*torque, &*mass, &*inv_mass, &*inv_inertia, &*kind);
        let blocks: Vec<DriftBlock> = pos
            .par_chunks_mut(OWNER_BLOCK)
            .zip(vel.par_chunks_mut(OWNER_BLOCK))
            .zip(omega.par_chunks_mut(OWNER_BLOCK))
            .enumerate()
            .map(|(b, ((xs, vs), ws))| {
                let r = b * OWNER_BLOCK..b * OWNER_BLOCK + xs.len();
                let props = BlockProps {
                    force: &force[r.clone()],
                    torque: &torque[r.clone()],
                    mass: &mass[r.clone()],
                    inv_mass: &inv_mass[r.clone()],
                    inv_inertia: &inv_inertia[r.clone()],
                    kind: &kind[r.clone()],
                    finish_kick: None,
                };
                drift.block(r.start, xs, vs, ws, props)
            })
            .collect();
        self.finish_drift(blocks)
    }

    /// What follows the particles' drift: the work of gravity into the audit (block by block,
    /// in slot order), the pair list told of the periodic wraps, the walls advanced, the
    /// particles wrapped across sector faces, the time advanced; the far movers (particles that
    /// moved more than half the skin since the last build) kept in `far` and made wall
    /// candidates. Returns true when the list has no reference positions (it is not built for
    /// these particles).
    fn finish_drift(&mut self, blocks: Vec<DriftBlock>) -> bool {
        let dt = self.dt;
        let pbc = self.pbc;
        let mut far = std::mem::take(&mut self.far);
        far.clear();
        let mut sector_wraps = Vec::new();
        let max_speed2 = blocks.iter().map(|b| b.max_speed2).fold(0.0, f64::max);
        self.pairs.near.add_travel(max_speed2.sqrt() * dt);
        for block in blocks {
            self.audit.work_gravity += block.work_gravity;
            far.extend_from_slice(&block.far);
            sector_wraps.extend_from_slice(&block.sector_wraps);
            for (idx, w) in block.box_wraps {
                self.wall_candidates.mark(idx);
                let delta = DVec3::new(w[0] as f64 * pbc.len.x, w[1] as f64 * pbc.len.y, w[2] as f64 * pbc.len.z);
                self.pairs.on_box_wrap(idx, w, delta);
            }
        }
        for w in &mut self.walls {
            w.advance(dt);
        }
        if let Some(sector) = self.sector {
            self.wrap_sector(&sector, &sector_wraps);
        }
        self.time += dt;
        // Far movers may reach a wall they were apart from at the build: candidates until the
        // next build (`refresh_wall_candidates` keeps them too).
        for &i in &far {
            self.wall_candidates.mark(i as usize);
        }
        self.far = far;
        self.pairs.displacement_reference().0.len() != self.particles.len()
    }

    /// Whether the list must be rebuilt after a drift: it is not built, or the drift had far
    /// movers that `neighbor::PairList::covers_far_movers` cannot keep it for.
    fn needs_build(&mut self, unbuilt: bool) -> bool {
        unbuilt || !self.pairs.covers_far_movers(&self.particles, &self.pbc, &self.far)
    }

    /// Moves every particle that left the sector (`wraps`: slots in ascending order, with the
    /// face each crossed, from the drift) back through the opposite face, rotating its
    /// position, velocity, spin and the springs it owns (sequential: wraps are rare).
    fn wrap_sector(&mut self, sector: &Sector, wraps: &[(u32, i8)]) {
        let stride = self.wall_stride();
        for &(i, k) in wraps {
            let (i, k) = (i as usize, k as i32);
            let p = &mut self.particles;
            p.pos[i] = sector.rotate(p.pos[i], -k);
            p.vel[i] = sector.rotate(p.vel[i], -k);
            p.omega[i] = sector.rotate(p.omega[i], -k);
            if self.forces_preset {
                // Starting values, not a frame's vectors (gravity is along z).
                (p.force[i], p.torque[i]) = (p.mass[i] * self.gravity, DVec3::ZERO);
            } else {
                p.force[i] = sector.rotate(p.force[i], -k);
                p.torque[i] = sector.rotate(p.torque[i], -k);
            }
            for s in &mut self.wall_springs[i * stride..(i + 1) * stride] {
                *s = sector.rotate(*s, -k);
            }
            if let Some(spins) = self.wall_spin.get_mut(i * stride..(i + 1) * stride) {
                for s in spins {
                    s.rolling = sector.rotate(s.rolling, -k);
                    s.torsion = sector.rotate(s.torsion, -k);
                }
            }
            self.pairs.on_wrap(i, k, sector);
            self.wall_candidates.mark(i);
        }
    }

    /// Forces and torques with the springs advanced by v_t `spring_dt` before the Coulomb cut
    /// (`spring_dt` = dt within a step, 0 for an evaluation at an instant already integrated);
    /// with `kick` = Some(h), each free particle's velocity and spin then take the half kick
    /// v += F/m h, ω += τ/I h (the end of a step).
    ///
    /// The particles are split into consecutive ranges, one per worker (`neighbor::Ranges`),
    /// all evaluated in one parallel region (`shared::Region`). Phase 1: the pairs that cross
    /// from a range into a later one are evaluated, in chunks of their owners that the jobs
    /// claim as they come free, and their results kept. Phase 2, once every chunk is done, each
    /// range in parallel: every particle's sum starts from gravity
    /// and the cross pairs where it is j; then the owners of the range, in blocks of
    /// `OWNER_BLOCK`, evaluate their pairs in slot order (`pairs::PendingPairs::block`: the
    /// contact test of every pair first, then the touching ones through the batched law),
    /// each pair's force going to both particles at once, a cross pair's results taken at its
    /// place in its owner's row; then each particle of the block adds its walls, and takes the
    /// second half kick (its sum is complete: every pair where it is j has a smaller owner).
    /// Each particle's sum thus runs gravity, the pairs where it is j in ascending i, its own
    /// pairs in ascending j, its walls, whatever the split; the energy audit is summed per block,
    /// in slot order, then in block order: the result is the same for any thread count.
    pub fn evaluate_forces(&mut self, spring_dt: f64, kick: Option<f64>) {
        let drifted = self.evaluate(spring_dt, kick, false);
        debug_assert!(drifted.is_none());
    }

    /// `evaluate_forces`; with `fuse_next` (and a kick), each block then also takes the first
    /// half of the next step (`drift::Drift::block`) after its second half kick: returns what
    /// the blocks reported, in block order, for `finish_drift`. A block's positions are no
    /// longer read by then: its particles' pairs all have owners in it or in earlier blocks
    /// of the range (partners have higher slots), and the cross pairs were evaluated first.
    fn evaluate(&mut self, spring_dt: f64, kick: Option<f64>, fuse_next: bool) -> Option<Vec<DriftBlock>> {
        assert_eq!(
            self.pairs.ranges.bounds.last().copied(),
            Some(self.particles.len()),
            "the pair list must be built for these particles before a force evaluation"
        );
        self.refresh_wall_candidates();
        let near_started = Stamp::now();
        self.pairs.prepare_near(&self.particles, &self.pbc, self.sector.as_ref());
        self.timers.near += near_started.elapsed();
        let law = self.law;
        let dt = spring_dt;
        let geo = PairFrame::new(self.pbc, self.sector);
        let stride = self.wall_stride();
        let near_wall = self.wall_candidates.near();
        let walls = &self.walls;
        let gravity = self.gravity;
        let Particles { pos, vel, omega, force, torque, radius, mass, inv_mass, inv_inertia, kind, .. } =
            &mut self.particles;
        let (radius, mass, inv_mass, inv_inertia, kind) = (&*radius, &*mass, &*inv_mass, &*inv_inertia, &*kind);
        let any_prescribed = inv_mass.contains(&0.0);
        let limit2 = self.pairs.displacement_reference().1;
        let preset = std::mem::take(&mut self.forces_preset);
        let PairList { row, i: ii, j: jj, image, shift, spring, spin, flags, results, ranges, ref_pos, near, .. } =
            &mut self.pairs;
        let near = near.usable();
        let (row, ii, jj, image, shift, ranges) = (&*row, &*ii, &*jj, &*image, &*shift, &*ranges);
        let reference = if ref_pos.len() == pos.len() { &ref_pos[..] } else { &[][..] };
        let drift = match kick {
            Some(h) if fuse_next => {
                Some(Drift::new(self.dt, h, gravity, walls, (self.pbc, self.sector), reference, limit2))
            }
            _ => None,
        };
        let list = ListView { i: ii, row, j: jj, image, shift, near };
        let store_results = !fuse_next;
        let bounds = &ranges.bounds;
        let slot_bounds: Vec<usize> = bounds.iter().map(|&a| row[a] as usize).collect();
        // Phase 1 writes every cross pair's entry: the old contents need no clearing (a memset of
        // ~100 B per cross pair, sequential, before every evaluation).
        let cross = &mut self.cross;
        cross.resize(ranges.cross_count(), CrossResult::default());
        let chunks = if ranges.cross_count() > 0 { ranges.chunks.len() - 1 } else { 0 };
        let region = Region::new(
            Arrays { spring, spin, flags, results, cross, pos, vel, omega },
            Layout {
                chunk_slots: &ranges.chunk_slots,
                chunk_ords: &ranges.chunk_ords,
                bounds,
                slot_bounds: &slot_bounds,
            },
            chunks,
        );

        // One parallel region, one job per range (`shared::Region`): each job takes chunks of
        // the cross pairs until none is left (phase 1), waits until all are done, then
        // evaluates its range (phase 2). One region instead of one per phase saves a join and a
        // wake-up of the other worker per evaluation (each ≈ 15–40 µs on this project's VMs),
        // and the chunks go to whichever worker is free.
        let wall_bounds: Vec<usize> = bounds.iter().map(|&a| a * stride).collect();
        let parts: Vec<_> = split_rows(force, bounds)
            .into_iter()
            .zip(split_rows(torque, bounds))
            .zip(
                split_rows(&mut self.wall_springs, &wall_bounds)
                    .into_iter()
                    .zip(split_rows(&mut self.wall_out, &wall_bounds)),
            )
            .zip(split_rows(&mut self.wall_spin, &wall_bounds))
            .enumerate()
            .collect();
        self.spinner.stop_now();
        let region_started = Stamp::now();
        let ranges_out: Vec<RangeOut> = parts
            .into_par_iter()
            .map(|(r, (((force, torque), (wsprings, wouts)), wspins))| {
                region.start();
                let phase1 = Stamp::now();
                while let Some(mut chunk) = region.claim() {
                    let c = chunk.chunk();
                    let ChunkParts { springs, spins, flags, results, cross, pos, vel, omega } = chunk.parts();
                    let state = StateView::new(any_prescribed, (pos, vel, omega), 0, radius, inv_mass);
                    let blk = BlockPairs {
                        springs,
                        spins,
                        flags,
                        results,
                        store_results,
                        force: &mut [],
                        torque: &mut [],
                        cross,
                        first_pair: ranges.chunk_slots[c],
                        first: 0,
                    };
                    cross_chunk(&law, &geo, &state, dt, &list, ranges, c, blk);
                }
                let phase1 = phase1.elapsed();
                let RangeParts { pos, vel, omega, springs, spins, flags, results, cross } =
                    region.wait_all_done().range(r);
                let started = Stamp::now();
                let (s, e) = (bounds[r], bounds[r + 1]);
                if !preset {
                    start_sums(force, torque, &mass[s..e], gravity);
                }
                for &(b, c) in &ranges.cross_in[ranges.in_bounds[r]..ranges.in_bounds[r + 1]] {
                    let x = &cross[c as usize];
                    if x.touching {
                        let l = b as usize - s;
                        add_partner_side(&geo, x.image, x.force, x.torque_j, &mut force[l], &mut torque[l]);
                    }
                }
                let mut blk = BlockPairs {
                    springs,
                    spins,
                    flags,
                    results,
                    store_results,
                    force,
                    torque,
                    cross: &mut [],
                    first_pair: slot_bounds[r],
                    first: s,
                };
                let mut audits = Vec::with_capacity((e - s).div_ceil(OWNER_BLOCK));
                let mut drifts = Vec::with_capacity(if drift.is_some() { (e - s).div_ceil(OWNER_BLOCK) } else { 0 });
                for b0 in (s..e).step_by(OWNER_BLOCK) {
                    let b1 = (b0 + OWNER_BLOCK).min(e);
                    let mut audit = BlockAudit::default();
                    let state = StateView::new(any_prescribed, (&*pos, &*vel, &*omega), s, radius, inv_mass);
                    // The block's slots relative to the range.
                    let (l0, l1) = (b0 - s, b1 - s);
                    if !walls.is_empty() {
                        let (ws, wo) = (&wsprings[l0 * stride..l1 * stride], &wouts[l0 * stride..l1 * stride]);
                        prefetch_wall_state(&near_wall[b0..b1], ws, wo, stride);
                    }
                    PENDING.with_borrow_mut(|pending| {
                        pending.clear();
                        let owners = b0..b1;
                        match (geo.sector.is_some(), geo.separation) {
                            (false, Separation::Shifted) => pending.block::<SEP_SHIFTED>(
                                &law, &geo, &state, dt, owners, &list, ranges, cross, &mut blk, &mut audit,
                            ),
                            (false, _) => pending.block::<SEP_PLAIN>(
                                &law, &geo, &state, dt, owners, &list, ranges, cross, &mut blk, &mut audit,
                            ),
                            (true, Separation::Plain) => pending.block::<SEP_SECTOR>(
                                &law, &geo, &state, dt, owners, &list, ranges, cross, &mut blk, &mut audit,
                            ),
                            _ => pending.block::<SEP_GENERAL>(
                                &law, &geo, &state, dt, owners, &list, ranges, cross, &mut blk, &mut audit,
                            ),
                        }
                    });
                    // Walls, then the second half kick of the step (the block's sums are
                    // then complete), over the block's own sub-slices.
                    let (fs, ts) = (&mut blk.force[l0..l1], &mut blk.torque[l0..l1]);
                    if !walls.is_empty() {
                        let wsp = wsprings[l0 * stride..l1 * stride].chunks_exact_mut(stride);
                        let wot = wouts[l0 * stride..l1 * stride].chunks_exact_mut(stride);
                        let mut wsn = wspins.get_mut(l0 * stride..l1 * stride).map(|v| v.chunks_exact_mut(stride));
                        let per_particle = fs.iter_mut().zip(ts.iter_mut()).zip(wsp.zip(wot));
                        for (l, ((f, t), (ws, wo))) in per_particle.enumerate() {
                            let wspin = wsn.as_mut().and_then(Iterator::next).unwrap_or_default();
                            let a = b0 + l;
                            if !near_wall[a] {
                                continue;
                            }
                            let w_audit = wall_contacts(&law, walls, &state, a, (ws, wspin, wo), f, t, dt);
                            if inv_mass[a] != 0.0 {
                                audit.dissipated += w_audit[0];
                                audit.work += w_audit[1];
                            }
                        }
                    }
                    // The second half kick: in the drift's pass where the next step's first
                    // half is fused in, else a pass of its own.
                    if let (Some(h), None) = (kick, &drift) {
                        let (vs, ws) = (&mut vel[l0..l1], &mut omega[l0..l1]);
                        let inv = inv_mass[b0..b1].iter().zip(&inv_inertia[b0..b1]);
                        for (((v, w), (f, t)), (&im, &ii)) in
                            vs.iter_mut().zip(ws).zip(fs.iter().zip(ts.iter())).zip(inv)
                        {
                            if im != 0.0 {
                                *v += *f * (im * h);
                                *w += *t * (ii * h);
                            }
                        }
                    }
                    if let Some(d) = &drift {
                        let props = BlockProps {
                            force: &blk.force[l0..l1],
                            torque: &blk.torque[l0..l1],
                            mass: &mass[b0..b1],
                            inv_mass: &inv_mass[b0..b1],
                            inv_inertia: &inv_inertia[b0..b1],
                            kind: &kind[b0..b1],
                            finish_kick: kick,
                        };
                        let (xs, vs, ws) = (&mut pos[l0..l1], &mut vel[l0..l1], &mut omega[l0..l1]);
                        drifts.push(d.block(b0, xs, vs, ws, props));
                        // The block's sums are read no more in this evaluation: the next one's
                        // starting values, while they are in cache.
                        start_sums(&mut blk.force[l0..l1], &mut blk.torque[l0..l1], &mass[b0..b1], gravity);
                    }
                    audits.push([audit.dissipated + audit.dropped, audit.work]);
                }
                let seconds = started.elapsed();
                region.finish();
                RangeOut { audits, drifts, seconds, phase1 }
            })
            .collect();
        let timers = &mut self.timers;
        timers.region += region_started.elapsed();
        timers.cross_pairs += ranges_out.iter().map(|r| r.phase1).sum::<f64>();
        timers.ranges += ranges_out.iter().map(|r| r.seconds).sum::<f64>();
        timers.slowest_range += ranges_out.iter().map(|r| r.seconds).fold(0.0, f64::max);
        timers.evaluations += 1;

        if spring_dt > 0.0 {
            let (d, w) = ranges_out.iter().flat_map(|r| &r.audits).fold((0.0, 0.0), |(d, w), e| (d + e[0], w + e[1]));
            self.audit.dissipated += d;
            self.audit.work_walls += w;
        }
        self.forces_valid = true;
        self.outputs_stale = false;
        let fused = drift.is_some();
        self.forces_preset = fused;
        // Every listed pair's flags now say whether it holds springs (`neighbor::NearList`).
        self.pairs.near.flags_current = true;
        // Each range's time, for the next build's split (`neighbor::Ranges::split`).
        for (t, r) in self.pairs.ranges.seconds.iter_mut().zip(&ranges_out) {
            *t += r.seconds;
        }
        fused.then(|| ranges_out.into_iter().flat_map(|r| r.drifts).collect())
    }

    /// Recomputes which particles may touch a wall when the flags are stale (a new pair-list
    /// build, a plane moved along its normal, other walls or particles).
    fn refresh_wall_candidates(&mut self) {
        let (n, build, skin) = (self.particles.len(), self.pairs.builds, self.pairs.skin);
        if self.wall_candidates.is_current(&self.walls, n, build, skin) {
            return;
        }
        let stride = self.wall_stride();
        let (springs, spins, outs) = (&self.wall_springs, &self.wall_spin, &self.wall_out);
        let (reference, limit2) = self.pairs.displacement_reference();
        let reference = if reference.len() == n { reference } else { &[][..] };
        let pos = &self.particles.pos;
        let kept = |p: usize| {
            let r = p * stride..(p + 1) * stride;
            // A far mover (the list was kept for it: `neighbor::far`) may be anywhere.
            reference.get(p).is_some_and(|x0| (pos[p] - *x0).length_squared() > limit2)
                || springs[r.clone()].iter().any(|s| *s != DVec3::ZERO)
                || outs[r.clone()].iter().any(|o| *o != WallOut::default())
                || spins.get(r).is_some_and(|s| s.iter().any(|s| *s != SpinSprings::default()))
        };
        // From the positions at the build: every particle stays within skin/2 of them until the
        // next build (the current positions may be up to skin/2 off, on the wrong side).
        let p = &self.particles;
        let at = if reference.len() == n { reference } else { &p.pos[..] };
        self.wall_candidates.refresh(&self.walls, at, &p.radius, kept, build, skin);
    }

    /// Kinetic plus elastic energy now [J] (the audit's energy; rolling and torsion excluded).
    pub fn mechanical_energy(&self) -> f64 {
        self.particles.kinetic_translational()
            + self.particles.kinetic_rotational()
            + self.elastic_normal()
            + self.elastic_tangential()
    }

    /// Starts the energy audit from the current state (forces must be known).
    pub fn start_audit(&mut self) {
        self.audit = EnergyAudit { initial_energy: self.mechanical_energy(), started: true, ..Default::default() };
    }

    /// The audit's residual: (kinetic + elastic now − at the start) + dissipated − work of
    /// gravity and of the walls [J]; zero up to the time-integration error.
    pub fn audit_residual(&self) -> f64 {
        let a = &self.audit;
        self.mechanical_energy() - a.initial_energy + a.dissipated - a.work_gravity - a.work_walls
    }

    /// Pair slot `k` as of the last force evaluation (geometry recomputed; see `PairList::view`).
    pub fn pair_view(&self, k: usize) -> PairOut {
        self.pairs.view(k, &self.particles, &self.pbc, self.sector.as_ref())
    }

    /// The contact of particle slot `i` with wall `w` as of the last force evaluation.
    pub fn wall_view(&self, i: usize, w: usize) -> WallContact {
        let o = self.wall_out[i * self.wall_stride() + w];
        let geometry =
            if o.touching { self.walls[w].geometry(self.particles.pos[i], self.particles.radius[i]) } else { None };
        match geometry {
            None => WallContact::default(),
            Some(g) => {
                let f_normal = o.force.dot(g.n) * g.n;
                WallContact {
                    touching: true,
                    sliding: o.sliding,
                    overlap: g.overlap,
                    n: g.n,
                    f_normal,
                    f_tangential: o.force - f_normal,
                }
            }
        }
    }

    /// Wall contacts touching in the last evaluation, as (particle slot, wall, contact).
    pub fn wall_contacts(&self) -> impl Iterator<Item = (usize, usize, WallContact)> + '_ {
        let stride = self.wall_stride();
        self.wall_out
            .iter()
            .enumerate()
            .filter(|(_, o)| o.touching)
            .map(move |(k, _)| (k / stride, k % stride, self.wall_view(k / stride, k % stride)))
    }

    /// Number of touching contacts (pairs and walls).
    pub fn contact_count(&self) -> usize {
        if self.outputs_stale {
            return self.geometric_pair_overlaps().count() + self.geometric_wall_overlaps().count();
        }
        self.pairs.touching_count() + self.wall_out.iter().filter(|o| o.touching).count()
    }

    /// Elastic energy stored in the normal springs, ½ k_n δ² [J].
    pub fn elastic_normal(&self) -> f64 {
        let kn = self.law.normal.kn;
        if self.outputs_stale {
            // The same contacts and overlaps, in the same order, as the evaluation would give.
            let pp: f64 = self.geometric_pair_overlaps().map(|d| 0.5 * kn * d.powi(2)).sum();
            let pw: f64 = self.geometric_wall_overlaps().map(|d| 0.5 * kn * d * d).sum();
            return pp + pw;
        }
        let pp: f64 = (0..self.pairs.len())
            .filter(|&k| self.pairs.touching(k))
            .map(|k| 0.5 * kn * self.pair_view(k).overlap.powi(2))
            .sum();
        let pw: f64 = self.wall_contacts().map(|(_, _, o)| 0.5 * kn * o.overlap * o.overlap).sum();
        pp + pw
    }

    /// Overlaps [m] of the touching listed pairs in slot order, from the positions (as the pair
    /// loop tests contact and `PairList::view` measures the overlap).
    fn geometric_pair_overlaps(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.pairs.len())
            .filter_map(|k| self.pairs.overlap_now(k, &self.particles, &self.pbc, self.sector.as_ref()))
    }

    /// Overlaps [m] of the touching wall contacts, particle by particle and wall by wall (the
    /// order of `wall_contacts`), from the positions.
    fn geometric_wall_overlaps(&self) -> impl Iterator<Item = f64> + '_ {
        let p = &self.particles;
        (0..p.len()).flat_map(move |i| {
            self.walls.iter().filter_map(move |w| w.geometry(p.pos[i], p.radius[i]).map(|g| g.overlap))
        })
    }

    /// Elastic energy stored in the tangential springs, ½ k_t |ξ|² [J].
    pub fn elastic_tangential(&self) -> f64 {
        let kt = self.law.tangential.kt;
        let pp: f64 = self.pairs.spring.iter().map(|s| 0.5 * kt * s.length_squared()).sum();
        let pw: f64 = self.wall_springs.iter().map(|s| 0.5 * kt * s.length_squared()).sum();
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
            .filter(|&k| self.pairs.touching(k))
            .map(|k| {
                self.pair_view(k).overlap / p.radius[self.pairs.i[k] as usize].min(p.radius[self.pairs.j[k] as usize])
            })
            .fold(0.0, f64::max);
        let pw = self.wall_contacts().map(|(i, _, o)| o.overlap / p.radius[i]).fold(0.0, f64::max);
        pp.max(pw)
    }
}

/// What one range's job of a force evaluation returns: its blocks' audits ([dissipated and
/// dropped, work of walls] [J]) and drifts, the time of its phase 2 and of the chunks of
/// phase 1 it took [s] (`clock`).
struct RangeOut {
    audits: Vec<[f64; 2]>,
    drifts: Vec<DriftBlock>,
    seconds: f64,
    phase1: f64,
}

/// The starting values of force and torque sums: gravity, m g [N], and zero.
#[inline]
fn start_sums(force: &mut [DVec3], torque: &mut [DVec3], mass: &[f64], gravity: DVec3) {
    for ((f, t), &m) in force.iter_mut().zip(torque.iter_mut()).zip(mass) {
        *f = m * gravity;
        *t = DVec3::ZERO;
    }
}

/// Splits `v` into the consecutive pieces `bounds[b]..bounds[b + 1]` (all empty when `v` is,
/// for arrays that a law does not use).
fn split_rows<'a, T>(mut v: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let len = if v.is_empty() { 0 } else { w[1] - w[0] };
        let (head, tail) = std::mem::take(&mut v).split_at_mut(len);
        out.push(head);
        v = tail;
    }
    out
}

/// Prefetches the wall springs and outputs (`ws`, `wo`: `near.len()` times the wall stride) of
/// a block's particles that may touch a wall (`near`), before the block's pairs, so that the
/// walls' pass after them finds them in cache. Those particles are a few at one end of each
/// column of cells in the spatial order, too sparse for the hardware prefetchers, and their
/// wall state missed the caches: on the shared bed `wall_touching` waited on the spring's load
/// for half of its time (2.5 % of a step), in the paper cell `wall_contacts` on the outputs of
/// the walls a particle does not touch (3.4 %). Lockstep, both ways: 1.003–1.028 on the bed,
/// 1.014–1.023 on the paper cell, about 1–2 % (results/perf/walls-and-prefetch.md).
#[inline(never)]
fn prefetch_wall_state(near: &[bool], ws: &[DVec3], wo: &[WallOut], stride: usize) {
    for (l, _) in near.iter().enumerate().filter(|(_, n)| **n) {
        let walls = l * stride..(l + 1) * stride;
        prefetch::prefetch(&ws[walls.clone()]);
        prefetch::prefetch(&wo[walls]);
    }
}

/// Contacts of particle `a` with every wall: adds their forces and torques to `f`, `t`, updates
/// the wall springs `ws` (and spin springs `wspin`, empty without spin resistance) and outputs
/// `wo` (one per wall); returns the energy audit [J]: dissipated, work done by the walls.
/// A particle apart from a wall costs its geometry test and, only when the contact just opened,
/// the reset of what it kept (most particles touch no wall).
#[allow(clippy::too_many_arguments)]
#[inline]
fn wall_contacts(
    law: &Law,
    walls: &[Wall],
    p: &StateView<'_>,
    a: usize,
    (ws, wspin, wo): (&mut [DVec3], &mut [SpinSprings], &mut [WallOut]),
    f: &mut DVec3,
    t: &mut DVec3,
    dt: f64,
) -> [f64; 2] {
    let mut audit = [0.0; 2];
    let (x, radius) = (p.pos(a), p.radius(a));
    for (w, wall) in walls.iter().enumerate() {
        match wall.geometry(x, radius) {
            None => {
                let kept_spin = wspin.get(w).is_some_and(|s| *s != SpinSprings::default());
                if wo[w].touching || ws[w] != DVec3::ZERO || kept_spin {
                    audit[0] += wall_opened(law, &mut ws[w], wspin.get_mut(w), &mut wo[w]);
                }
            }
            Some(g) => {
                let e = wall_touching(law, wall, p, a, &g, (&mut ws[w], wspin.get_mut(w), &mut wo[w]), f, t, dt);
                audit[0] += e[0];
                audit[1] += e[1];
            }
        }
    }
    audit
}

/// A wall contact that is open: drops its springs (returns the energy they held [J]) and
/// clears its output.
#[inline(never)]
fn wall_opened(law: &Law, ws: &mut DVec3, wspin: Option<&mut SpinSprings>, wo: &mut WallOut) -> f64 {
    let dropped = if *ws != DVec3::ZERO { energy::dropped_spring(law, *ws) } else { 0.0 };
    *ws = DVec3::ZERO;
    if let Some(s) = wspin {
        *s = SpinSprings::default();
    }
    *wo = WallOut::default();
    dropped
}

/// A touching wall contact with geometry `g`: the law, the spring update, the output and the
/// force and torque added to `f`, `t`; returns [dissipated, work done by the wall] [J].
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn wall_touching(
    law: &Law,
    wall: &Wall,
    p: &StateView<'_>,
    a: usize,
    g: &Geometry,
    (ws, wspin, wo): (&mut DVec3, Option<&mut SpinSprings>, &mut WallOut),
    f: &mut DVec3,
    t: &mut DVec3,
    dt: f64,
) -> [f64; 2] {
    let cp = p.pos(a) - g.lever_i * g.n;
    let v_wall = wall.velocity_at(cp);
    let v_ij = contact_velocity(g, p.vel(a), v_wall, p.omega(a), DVec3::ZERO);
    let (r, dissipated) = law.evaluate_with_energy(g, v_ij, *ws, dt);
    let work = (r.f_normal + r.f_tangential).dot(v_wall) * dt;
    *ws = r.spring;
    if let Some(s) = wspin {
        let fn_mag = r.f_normal.dot(g.n);
        let w_rel = p.omega(a) - wall.spin_at(cp);
        *t += law.spin_torque(g, p.radius(a), w_rel, fn_mag, s, dt);
    }
    *wo = WallOut { touching: true, sliding: r.sliding, force: r.f_normal + r.f_tangential };
    *f += r.f_normal + r.f_tangential;
    *t += r.torque_i;
    [dissipated, work]
}
