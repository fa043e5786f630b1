//! Scenario invariants: energy with damping off, momentum of free particles, exact free fall,
//! bit-identical results for any thread count, bit-identical resume from a checkpoint.

mod common;

use common::*;
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::boundary::PeriodicBox;
use shearcell_sim::contact::normal::{contact_duration, reduced_mass};
use shearcell_sim::rng::Rng;
use shearcell_sim::snapshot;
use shearcell_sim::state::{Kind, Particles};

/// A dense gas of paper particles in a fully periodic cube, random velocities.
fn gas(n_side: usize, v: f64, seed: u64) -> (Particles, PeriodicBox) {
    let mut rng = Rng::seed_from(seed);
    let spacing = 3.2e-3;
    let l = spacing * n_side as f64;
    let mut p = Particles::default();
    for k in 0..n_side * n_side * n_side {
        let c = DVec3::new((k % n_side) as f64, ((k / n_side) % n_side) as f64, (k / (n_side * n_side)) as f64);
        let a = rng.uniform_in(0.7333e-3, 1.4667e-3);
        let vel = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * v;
        p.push(k as u32, (c + 0.5) * spacing, vel, DVec3::ZERO, a, RHO, Kind::Free);
    }
    let mut pbc = PeriodicBox::new(DVec3::ZERO, DVec3::splat(l), [true, true, false]);
    // z periodic too: a cube with all faces periodic keeps the gas together.
    pbc.periodic = [true, true, true];
    (p, pbc)
}

fn dt_for(p: &Particles, kn: f64, fraction: f64) -> f64 {
    let m = p.mass.iter().copied().fold(f64::INFINITY, f64::min);
    fraction * contact_duration(kn, 0.0, reduced_mass(m, m)).unwrap()
}

fn total_energy(s: &Simulation) -> f64 {
    s.particles.kinetic_translational() + s.particles.kinetic_rotational() + s.elastic_normal() + s.elastic_tangential()
}

/// With γ_n = γ_t = 0 and μ = 0 the only forces are conservative springs: velocity Verlet keeps
/// the total energy within a bounded O(dt²) oscillation. Bound: 1e-3 relative at t_c/dt = 50
/// over about 20 collisions per particle.
#[test]
fn energy_is_conserved_without_damping() {
    let (p, pbc) = gas(6, 0.3, 11);
    let pr = params(100.0, 0.0, 0.0, true);
    let dt = dt_for(&p, pr.kn, 0.02);
    let mut sim = sim_of(p, &pr, dt, DVec3::ZERO, vec![], pbc);
    sim.ensure_forces();
    let e0 = total_energy(&sim);
    let mut worst: f64 = 0.0;
    let mut collisions = 0usize;
    for k in 0..6000 {
        sim.step();
        if k % 10 == 0 {
            worst = worst.max((total_energy(&sim) / e0 - 1.0).abs());
            collisions += sim.contact_count();
        }
    }
    // contacts sampled every 10 steps, each lasting ~50 steps: collisions ≈ 10·Σ/50.
    let per_particle = collisions as f64 * 10.0 / 50.0 / sim.particles.len() as f64;
    assert!(per_particle > 5.0, "only {per_particle:.1} collisions per particle");
    assert!(worst < 1e-3, "relative energy drift {worst:e}");
}

/// Pair forces are equal and opposite, so the momentum of free particles in a periodic box is
/// conserved to round-off, with damping and friction on.
#[test]
fn momentum_is_conserved_for_free_particles() {
    let (p, pbc) = gas(6, 0.3, 13);
    let pr = params(100.0, 0.002, 0.5, true);
    let dt = dt_for(&p, pr.kn, 0.02);
    let mut sim = sim_of(p, &pr, dt, DVec3::ZERO, vec![], pbc);
    let p0 = sim.particles.momentum();
    let scale: f64 = (0..sim.particles.len()).map(|i| sim.particles.mass[i] * sim.particles.vel[i].length()).sum();
    for _ in 0..3000 {
        sim.step();
    }
    let dp = (sim.particles.momentum() - p0).length();
    assert!(dp < 1e-13 * scale, "momentum change {dp:e} of scale {scale:e}");
}

/// Velocity Verlet integrates a constant force exactly: free fall matches z0 + v0 t − g t²/2
/// to round-off.
#[test]
fn free_fall_is_exact_to_round_off() {
    let pr = params(100.0, 0.002, 0.5, true);
    let g = 9.81;
    let (z0, v0) = (0.5, 0.3);
    let dt = 1e-5;
    let mut sim = sim_of(
        one(DVec3::new(0.0, 0.0, z0), DVec3::new(0.0, 0.0, v0), DVec3::ZERO, A0),
        &pr,
        dt,
        DVec3::new(0.0, 0.0, -g),
        vec![],
        open_box(),
    );
    for _ in 0..20_000 {
        sim.step();
    }
    let t = sim.time;
    let z = z0 + v0 * t - 0.5 * g * t * t;
    let v = v0 - g * t;
    assert!((sim.particles.pos[0].z - z).abs() < 1e-12, "z {} vs {z}", sim.particles.pos[0].z);
    assert!((sim.particles.vel[0].z - v).abs() < 1e-12, "v {} vs {v}", sim.particles.vel[0].z);
}

/// A settling, sheared bed: gravity, a moving floor, friction, periodic x and y.
fn sheared_bed() -> Simulation {
    let mut rng = Rng::seed_from(5);
    let mut p = Particles::default();
    let n = 8;
    let spacing = 3.0e-3;
    for k in 0..n * n * 6 {
        let c = DVec3::new((k % n) as f64 + 0.5, ((k / n) % n) as f64 + 0.5, (k / (n * n)) as f64 + 0.5);
        let a = rng.uniform_in(0.7333e-3, 1.4667e-3);
        p.push(
            k as u32 + 100,
            c * spacing,
            DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.05,
            DVec3::ZERO,
            a,
            RHO,
            Kind::Free,
        );
    }
    let pbc =
        PeriodicBox::new(DVec3::ZERO, DVec3::new(n as f64 * spacing, n as f64 * spacing, 1.0), [true, true, false]);
    let pr = params(100.0, 0.002, 0.5, true);
    let dt = dt_for(&p, pr.kn, 0.02);
    sim_of(p, &pr, dt, DVec3::new(0.0, 0.0, -9.81), vec![floor(DVec3::new(0.05, 0.0, 0.0))], pbc)
}

fn state_bits(s: &Simulation) -> Vec<u64> {
    let p = &s.particles;
    let mut out = Vec::new();
    for i in 0..p.len() {
        for v in [p.pos[i], p.vel[i], p.omega[i], p.force[i], p.torque[i]] {
            out.extend(v.to_array().map(f64::to_bits));
        }
    }
    out
}

#[test]
fn results_are_bit_identical_for_any_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim = sheared_bed();
            for _ in 0..400 {
                sim.step();
            }
            assert!(sim.contact_count() > 0);
            state_bits(&sim)
        })
    };
    let one_thread = run(1);
    assert_eq!(one_thread, run(2));
    assert_eq!(one_thread, run(3));
    assert_eq!(one_thread, run(1), "repeated runs differ");
}

#[test]
fn resume_from_checkpoint_is_bit_identical() {
    let mut straight = sheared_bed();
    for _ in 0..600 {
        straight.step();
    }
    let mut first = sheared_bed();
    for _ in 0..250 {
        first.step();
    }
    let ck = snapshot::checkpoint(&first);
    assert!(!ck.springs.is_empty(), "the checkpoint must carry springs for this test to mean anything");
    let mut resumed = sheared_bed();
    snapshot::restore(&mut resumed, &ck).unwrap();
    for _ in 250..600 {
        resumed.step();
    }
    assert_eq!(resumed.step, straight.step);
    assert_eq!(resumed.time.to_bits(), straight.time.to_bits());
    assert_eq!(state_bits(&resumed), state_bits(&straight));
}

/// Regression: the first force evaluation of a run happens at an instant that is already
/// integrated, so it must not advance fresh springs by v_t dt (LAMMPS's setup call does not
/// either); a sticking fresh contact therefore starts with a zero spring.
#[test]
fn initial_force_evaluation_does_not_advance_springs() {
    let a = A0;
    let pr = params(100.0, 0.002, 1e3, true);
    let pos = DVec3::new(0.0, 0.0, 0.99 * a);
    let mut sim = sim_of(
        one(pos, DVec3::new(0.01, 0.0, 0.0), DVec3::ZERO, a),
        &pr,
        1e-6,
        DVec3::ZERO,
        vec![floor(DVec3::ZERO)],
        open_box(),
    );
    sim.ensure_forces();
    assert!(sim.wall_view(0, 0).touching && !sim.wall_view(0, 0).sliding);
    assert_eq!(sim.wall_springs[0], DVec3::ZERO);
    // The tangential force is then the dashpot alone.
    assert!((sim.wall_view(0, 0).f_tangential.x + pr.gamma_t * 0.01).abs() < 1e-18);
    sim.step();
    assert!(sim.wall_springs[0].x > 0.0, "the first step advances the spring");
}

/// The pair loop reads each pair's separation as r_i − r_j plus the periodic shift stored at
/// the last build, kept up to date when particles wrap across the box (no minimum-image test
/// per pair and step). Pins that it always equals the minimum image, through wraps and
/// rebuilds, with friction on (so wrapped particles carry springs).
#[test]
fn pair_shifts_follow_particles_through_periodic_wraps() {
    use shearcell_sim::neighbor::{NO_SHIFT, shift_vectors};
    let (p, pbc) = gas(5, 0.5, 3);
    let pr = params(100.0, 0.002, 0.5, true);
    let dt = dt_for(&p, pr.kn, 0.02);
    let mut sim = sim_of(p, &pr, dt, DVec3::ZERO, vec![], pbc);
    sim.ensure_forces();
    let shifts = shift_vectors(pbc.len);
    let start = sim.particles.pos.clone();
    let (mut wraps, mut shifted_pairs, mut checked) = (0usize, 0usize, 0usize);
    for _ in 0..1500 {
        let before = sim.particles.pos.clone();
        sim.step();
        let p = &sim.particles;
        wraps += before.iter().zip(&p.pos).filter(|(a, b)| (**a - **b).abs().max_element() > 0.5 * pbc.len.x).count();
        for k in 0..sim.pairs.len() {
            let (i, j) = (sim.pairs.i[k] as usize, sim.pairs.j[k] as usize);
            let d = p.pos[i] - p.pos[j];
            let shifted = d + shifts[sim.pairs.shift[k] as usize];
            assert_eq!(shifted, pbc.min_image(d), "pair {k} ({i}, {j}) at step {}", sim.step);
            shifted_pairs += (sim.pairs.shift[k] != NO_SHIFT) as usize;
            checked += 1;
        }
    }
    assert!(wraps > 50, "only {wraps} wraps across the box");
    assert!(shifted_pairs > checked / 100, "{shifted_pairs} of {checked} pair checks across a face");
    assert!(sim.pairs.builds > 5, "{} builds", sim.pairs.builds);
    assert_ne!(start, sim.particles.pos);
}

/// `steps(n)` fuses each step's first half kick and drift into the previous step's force
/// evaluation; it must give the same bits as `n` calls of `step`, for any thread count and
/// however a run is cut into stretches, across the particle sort at step 1000 and through
/// pair-list rebuilds and periodic wraps (state, time, walls and the energy audit).
#[test]
fn fused_steps_equal_single_steps() {
    let bits = |s: &Simulation| {
        let mut b = state_bits(s);
        b.extend(
            [s.time, s.audit.work_gravity, s.audit.work_walls, s.audit.dissipated, s.walls[0].displacement.x]
                .map(f64::to_bits),
        );
        b.push(s.step);
        // The last evaluation's per-pair forces (kept for outputs; the fused steps store them
        // only in the last step of a stretch).
        for k in (0..s.pairs.len()).filter(|&k| s.pairs.touching(k)) {
            b.extend(s.pairs.results[k].to_array().map(f64::to_bits));
        }
        b.push(s.pairs.touching_count() as u64);
        b
    };
    let mut single = sheared_bed();
    for _ in 0..1100 {
        single.step();
    }
    assert!(single.pairs.builds > 3, "rebuilds: {}", single.pairs.builds);
    let want = bits(&single);
    for (threads, stretches) in [(1, vec![1100]), (3, vec![7, 500, 1, 592]), (2, vec![999, 101])] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let got = pool.install(|| {
            let mut sim = sheared_bed();
            for n in &stretches {
                sim.steps(*n);
            }
            bits(&sim)
        });
        assert!(got == want, "{threads} threads, stretches {stretches:?}: differs from single steps");
    }
}
