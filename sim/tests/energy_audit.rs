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
    bed(steps_per_tc, false)
}

/// The bed of `sheared_bed`; with `layer_driven` its bottom layer is prescribed, moving at
/// 0.05 m/s, over a floor at rest: the bed is then sheared through pair contacts only.
fn bed(steps_per_tc: f64, layer_driven: bool) -> Simulation {
    let mut rng = Rng::seed_from(5);
    let mut p = Particles::default();
    let n = 8;
    let spacing = 3.0e-3;
    for k in 0..n * n * 5 {
        let c = DVec3::new((k % n) as f64 + 0.5, ((k / n) % n) as f64 + 0.5, (k / (n * n)) as f64 + 0.5);
        let a = rng.uniform_in(0.7333e-3, 1.4667e-3);
        let v = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.05;
        if layer_driven && k < n * n {
            p.push(k as u32, c * spacing, DVec3::new(0.05, 0.0, 0.0), DVec3::ZERO, a, RHO, Kind::Prescribed);
        } else {
            p.push(k as u32, c * spacing, v, DVec3::ZERO, a, RHO, Kind::Free);
        }
    }
    let m = p.mass.iter().copied().fold(f64::INFINITY, f64::min);
    let pr = params(100.0, 0.002, 0.5, true);
    let dt = contact_duration(pr.kn, pr.gamma_n, reduced_mass(m, m)).unwrap() / steps_per_tc;
    let pbc =
        PeriodicBox::new(DVec3::ZERO, DVec3::new(n as f64 * spacing, n as f64 * spacing, 1.0), [true, true, false]);
    let floor_v = if layer_driven { DVec3::ZERO } else { DVec3::new(0.05, 0.0, 0.0) };
    sim_of(p, &pr, dt, DVec3::new(0.0, 0.0, -9.81), vec![floor(floor_v)], pbc)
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

/// The work of prescribed contact partners (a moving layer of particles instead of a wall) is
/// counted with the work of the walls: it is what drives the bed, and the residual stays the
/// integration error. Zeroing that work in the pair loop fails this.
#[test]
fn residual_is_small_when_a_prescribed_layer_drives_the_bed() {
    // The audit starts once the bed has settled on the layer, so that the layer's work is the
    // main flow rather than the fall of the poured particles.
    let mut sim = bed(50.0, true);
    while sim.time < 0.06 {
        sim.step();
    }
    let (res, diss, wg, ww) = audit(sim, 0.16);
    assert!(diss > 0.0 && ww > 0.0, "flows present: D {diss:e}, Wg {wg:e}, W {ww:e}");
    let scale = diss + wg + ww.abs();
    eprintln!("prescribed layer: residual {res:.3e} J of flows {scale:.3e} J ({:.2e}), work {ww:.3e} J", res / scale);
    assert!(res < 2e-2 * scale, "residual {res:e} vs flows {scale:e}");
    // Measured: the residual is 0.13 of the layer's work (it would be about 1 without it).
    assert!(res < 0.25 * ww, "residual {res:e} against the layer's work {ww:e}");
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
