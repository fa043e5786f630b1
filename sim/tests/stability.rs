//! Stiff and extreme cases: each runs stably or is refused with a clear message; a forced
//! unstable dt is caught by the blow-up detection with a readable log.

mod common;

use std::path::Path;
use std::process::Command;

use common::*;
use glam::DVec3;
use shearcell_proto::v1;
use shearcell_sim::Simulation;
use shearcell_sim::boundary::PeriodicBox;
use shearcell_sim::config::{ContactParams, parse_scene};
use shearcell_sim::contact::normal::{contact_duration, reduced_mass};
use shearcell_sim::rng::Rng;
use shearcell_sim::run::blow_up;
use shearcell_sim::scene;
use shearcell_sim::state::{Kind, Particles};

/// A dense frictional gas in a periodic cube with radii in [a_min, a_min * ratio].
fn gas(p: &ContactParams, ratio: f64, dt_over_tc: f64, seed: u64) -> Simulation {
    let mut rng = Rng::seed_from(seed);
    let n_side = 6;
    let a_max = 1.2e-3;
    let spacing = 2.05 * a_max;
    let l = spacing * n_side as f64;
    let mut parts = Particles::default();
    for k in 0..n_side * n_side * n_side {
        let c = DVec3::new((k % n_side) as f64, ((k / n_side) % n_side) as f64, (k / (n_side * n_side)) as f64);
        let a = if k % 2 == 0 { a_max } else { a_max / ratio };
        parts.push(
            k as u32,
            (c + 0.5) * spacing,
            DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.2,
            DVec3::ZERO,
            a,
            RHO,
            Kind::Free,
        );
    }
    let m = parts.mass.iter().copied().fold(f64::INFINITY, f64::min);
    let tc = contact_duration(p.kn, p.gamma_n, reduced_mass(m, m)).unwrap();
    let pbc = PeriodicBox::new(DVec3::ZERO, DVec3::splat(l), [true, true, true]);
    sim_of(parts, p, dt_over_tc * tc, DVec3::ZERO, vec![], pbc)
}

fn energy(s: &Simulation) -> f64 {
    s.particles.kinetic_translational() + s.particles.kinetic_rotational() + s.elastic_normal() + s.elastic_tangential()
}

fn run_stably(sim: &mut Simulation, steps: usize) {
    for k in 0..steps {
        sim.step();
        if k % 50 == 0 {
            assert_eq!(blow_up(sim, 0.5), None, "step {k}");
        }
    }
}

/// k_n raised 10⁴-fold with dt following t_c/50: stable, and without damping the energy is
/// conserved to 1e-3 (the bound of the soft case: the scheme error depends on t_c/dt only).
#[test]
fn stiff_springs_with_scaled_dt_conserve_energy() {
    let p = params(1e6, 0.0, 0.0, true);
    let mut sim = gas(&p, 1.0, 0.02, 1);
    sim.ensure_forces();
    let e0 = energy(&sim);
    let mut worst: f64 = 0.0;
    let mut contacts = 0;
    for k in 0..6000 {
        sim.step();
        if k % 10 == 0 {
            worst = worst.max((energy(&sim) / e0 - 1.0).abs());
            contacts += sim.contact_count();
        }
    }
    assert!(
        contacts > sim.particles.len(),
        "too few collisions ({contacts} contact samples) for the test to mean anything"
    );
    assert!(worst < 1e-3, "relative energy drift {worst:e}");
}

#[test]
fn frictionless_and_very_frictional_run_stably() {
    for mu in [0.0, 10.0] {
        let mut sim = gas(&params(100.0, 0.002, mu, true), 1.0, 0.02, 2);
        run_stably(&mut sim, 3000);
        if mu == 0.0 {
            assert!(sim.pairs.spring.is_empty(), "no springs kept without friction");
        }
    }
}

#[test]
fn undamped_and_strongly_damped_run_stably() {
    // γ_n = 0, and γ_n at 90 % of critical damping for the lightest pair (e_n ≈ 1e-6).
    let m = shearcell_sim::state::sphere_mass(1.2e-3, RHO);
    let critical = 2.0 * (100.0 * reduced_mass(m, m)).sqrt();
    for gamma in [0.0, 0.9 * critical] {
        let mut sim = gas(&params(100.0, gamma, 0.5, true), 1.0, 0.02, 3);
        run_stably(&mut sim, 3000);
    }
}

/// Radii 1:10 with the paper's law (the lightest pair is then nearly critically damped,
/// e_n ≈ 0.004): dt follows t_c/50 of that pair and the poured bed runs stably.
#[test]
fn size_ratio_one_to_ten_runs_stably() {
    let text = scene::embedded("box-demo")
        .unwrap()
        .replace("radius_min = 0.7333333333333333e-3", "radius_min = 0.14666666666666666e-3");
    let spec = parse_scene(&text, "ratio10.toml", Path::new(".")).unwrap();
    let built = scene::build(&spec).map_err(|e| e.to_string()).expect("1:10 bed builds");
    assert!(built.derived.radius_max / built.derived.radius_min > 9.0);
    let mut sim = built.sim;
    run_stably(&mut sim, 4000);
}

#[test]
fn overdamped_pair_is_refused_for_dt_over_tc_with_a_clear_message() {
    let text = scene::embedded("box-demo").unwrap().replace("gamma_n = 0.002", "gamma_n = 1.0");
    let spec = parse_scene(&text, "overdamped.toml", Path::new(".")).unwrap();
    let e = scene::build(&spec).unwrap_err().to_string();
    assert!(e.contains("overdamped.toml") && e.contains("overdamped") && e.contains("time.dt"), "{e}");
}

/// A dt six times the limit, forced with `allow_unstable_dt`: the blow-up detection stops the
/// run (exit code 3) with a stop event naming the reason, and the log is complete.
#[test]
fn forced_unstable_dt_is_caught_and_leaves_a_readable_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("unstable.mcap");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/scenes/unstable-override.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(["--scene", scene.to_str().unwrap(), "--out", log.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    let (stop, complete) = common::stop_event(&log);
    assert!(complete);
    let stop = stop.unwrap();
    assert_eq!(stop.reason, v1::StopReason::BlowUp as i32);
    assert!(stop.detail.contains("overlap") && stop.detail.contains("last good checkpoint"), "{}", stop.detail);
}

/// The preparation's speed cap (`split_bottom.settle_max_speed`, set by the `paper` preset whose
/// tall poured lattice otherwise hit the bottom hard enough for overlaps beyond half a radius):
/// a particle falling onto the floor never exceeds the cap, and the kinetic energy the cap
/// removes is booked as dissipated, so the energy audit stays closed.
#[test]
fn speed_cap_limits_the_fall_and_keeps_the_energy_audit_closed() {
    let a = 1.1e-3;
    let p = params(100.0, 0.002, 0.0, true);
    let mut sim = sim_of(
        one(DVec3::new(0.0, 0.0, 0.05), DVec3::ZERO, DVec3::ZERO, a),
        &p,
        8e-6,
        DVec3::new(0.0, 0.0, -9.81),
        vec![floor(DVec3::ZERO)],
        open_box(),
    );
    sim.speed_cap = Some(0.3);
    sim.start_audit();
    let mut fastest: f64 = 0.0;
    // 0.8 s: 0.18 s of capped fall, then bounces with e_n ≈ 0.78 that die out.
    for k in 0..100_000 {
        sim.step();
        fastest = fastest.max(sim.particles.vel[0].length());
        if k == 20_000 {
            // Still falling: only gravity and the cap have acted, and both are booked exactly.
            assert!(sim.particles.pos[0].z > 2.0 * a);
            let flows = sim.audit.work_gravity.abs() + sim.audit.dissipated;
            assert!(sim.audit_residual().abs() < 1e-9 * flows, "residual {} of {flows}", sim.audit_residual());
        }
    }
    // Free fall from 5 cm would reach 0.99 m/s; capped it lands at 0.3 m/s and rests.
    assert!(fastest <= 0.3 * (1.0 + 1e-12), "fastest {fastest}");
    assert!(fastest > 0.299, "the cap was reached: {fastest}");
    assert!(sim.particles.pos[0].z < a, "landed: z = {}", sim.particles.pos[0].z);
    let flows = sim.audit.work_gravity.abs() + sim.audit.dissipated;
    assert!(sim.audit.dissipated > 0.8 * sim.audit.work_gravity, "the cap removed most of the fall energy");
    // The bounces add the integrator's own audit error (first order in dt, `energy_audit.rs`).
    assert!(sim.audit_residual().abs() < 1e-4 * flows, "residual {} of {flows}", sim.audit_residual());
}
