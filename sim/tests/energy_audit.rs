//! The energy audit: work of gravity and walls against the change of kinetic and elastic energy
//! plus dissipation; its residual is the integration error and shrinks with dt.

mod common;

use common::*;
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::boundary::PeriodicBox;
use shearcell_sim::contact::normal::{contact_duration, reduced_mass};
use shearcell_sim::rng::Rng;
use shearcell_sim::state::{Kind, Particles};

/// A bed poured on a floor moving at 0.05 m/s: gravity, damping, friction, a driven wall.
fn sheared_bed(steps_per_tc: f64) -> Simulation {
    let mut rng = Rng::seed_from(5);
    let mut p = Particles::default();
    let n = 8;
    let spacing = 3.0e-3;
    for k in 0..n * n * 5 {
        let c = DVec3::new((k % n) as f64 + 0.5, ((k / n) % n) as f64 + 0.5, (k / (n * n)) as f64 + 0.5);
        let a = rng.uniform_in(0.7333e-3, 1.4667e-3);
        p.push(
            k as u32,
            c * spacing,
            DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.05,
            DVec3::ZERO,
            a,
            RHO,
            Kind::Free,
        );
    }
    let m = p.mass.iter().copied().fold(f64::INFINITY, f64::min);
    let pr = params(100.0, 0.002, 0.5, true);
    let dt = contact_duration(pr.kn, pr.gamma_n, reduced_mass(m, m)).unwrap() / steps_per_tc;
    let pbc =
        PeriodicBox::new(DVec3::ZERO, DVec3::new(n as f64 * spacing, n as f64 * spacing, 1.0), [true, true, false]);
    sim_of(p, &pr, dt, DVec3::new(0.0, 0.0, -9.81), vec![floor(DVec3::new(0.05, 0.0, 0.0))], pbc)
}

/// Runs for `t_end` seconds and returns (|residual|, dissipated, work of gravity, of walls).
fn audit(mut sim: Simulation, t_end: f64) -> (f64, f64, f64, f64) {
    sim.ensure_forces();
    sim.start_audit();
    while sim.time < t_end {
        sim.step();
    }
    let a = sim.audit;
    (sim.audit_residual().abs(), a.dissipated, a.work_gravity, a.work_walls)
}

#[test]
fn residual_is_small_against_the_energy_flows_of_a_sheared_bed() {
    let (res, diss, wg, ww) = audit(sheared_bed(50.0), 0.08);
    assert!(diss > 0.0 && wg > 0.0 && ww > 0.0, "all flows present: D {diss:e}, Wg {wg:e}, Ww {ww:e}");
    let scale = diss + wg + ww.abs();
    eprintln!("t_c/dt = 50: residual {res:.3e} J of flows {scale:.3e} J ({:.2e})", res / scale);
    // First order in dt (the dashpots see half-step velocities; see residual_shrinks_with_dt):
    // measured 1.4e-2 of the flows at t_c/dt = 50.
    assert!(res < 2e-2 * scale, "residual {res:e} vs flows {scale:e}");
}

#[test]
fn residual_shrinks_with_dt() {
    let runs: Vec<(f64, f64)> = [25.0, 50.0, 100.0]
        .iter()
        .map(|&k| {
            let (res, diss, wg, ww) = audit(sheared_bed(k), 0.05);
            (res, diss + wg + ww.abs())
        })
        .collect();
    eprintln!("residual / flows at t_c/dt = 25, 50, 100: {:?}", runs.iter().map(|(r, s)| r / s).collect::<Vec<_>>());
    for w in runs.windows(2) {
        let order = (w[0].0 / w[1].0).log2();
        assert!(order > 0.9, "residual must shrink at (at least) first order: {runs:?} (order {order:.2})");
    }
}

#[test]
fn undamped_frictionless_gas_has_no_dissipation() {
    let mut rng = Rng::seed_from(9);
    let mut p = Particles::default();
    let n = 5;
    let spacing = 3.2e-3;
    for k in 0..n * n * n {
        let c = DVec3::new((k % n) as f64, ((k / n) % n) as f64, (k / (n * n)) as f64);
        p.push(
            k as u32,
            (c + 0.5) * spacing,
            DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.3,
            DVec3::ZERO,
            1.2e-3,
            RHO,
            Kind::Free,
        );
    }
    let pbc = PeriodicBox::new(DVec3::ZERO, DVec3::splat(n as f64 * spacing), [true, true, true]);
    let pr = params(100.0, 0.0, 0.0, false);
    let sim = sim_of(p, &pr, 4e-6, DVec3::ZERO, vec![], pbc);
    let (res, diss, wg, ww) = audit(sim, 0.02);
    // Without dashpots, friction or driven walls nothing is dissipated (up to round-off of
    // k δ − f_n) and no work is done.
    assert!(diss.abs() < 1e-18 && wg == 0.0 && ww == 0.0, "D {diss:e}, Wg {wg:e}, Ww {ww:e}");
    assert!(res < 1e-3 * 0.5 * 125.0 * shearcell_sim::state::sphere_mass(1.2e-3, RHO) * 0.27, "residual {res:e}");
}
