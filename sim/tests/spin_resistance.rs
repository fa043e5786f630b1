//! Optional rolling and torsion resistance: rigid-body decelerations on a floor, off by
//! default, and bit-identical resume with their springs.

mod common;

use common::*;
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::config::{ResistanceParams, parse_scene};
use shearcell_sim::snapshot;

const G: f64 = 9.81;

fn resting_sphere(
    vel: DVec3,
    omega: DVec3,
    rolling: Option<ResistanceParams>,
    torsion: Option<ResistanceParams>,
) -> Simulation {
    let a = A0;
    let mut p = params(100.0, 0.002, 1.0, true);
    p.rolling = rolling;
    p.torsion = torsion;
    // Resting on the floor at its static overlap m g / k_n.
    let z = a - mass(a) * G / p.kn;
    sim_of(
        one(DVec3::new(0.0, 0.0, z), vel, omega, a),
        &p,
        5e-6,
        DVec3::new(0.0, 0.0, -G),
        vec![floor(DVec3::ZERO)],
        open_box(),
    )
}

/// Slope of `f` over steps [from, to) by least squares.
fn slope(sim: &mut Simulation, steps: usize, f: impl Fn(&Simulation) -> f64) -> f64 {
    let (mut st, mut sy, mut stt, mut sty) = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..steps {
        sim.step();
        let (t, y) = (sim.time, f(sim));
        st += t;
        sy += y;
        stt += t * t;
        sty += t * y;
    }
    let n = steps as f64;
    (n * sty - st * sy) / (n * stt - st * st)
}

/// A sphere rolling without slipping, with a sliding rolling spring (|f_r| = μ_r f_n), feels
/// the torque a μ_r m g; with the no-slip constraint (m + I/a²) dv/dt = −μ_r m g, so it
/// decelerates at (5/7) μ_r g.
#[test]
fn rolling_resistance_decelerates_a_rolling_sphere_at_five_sevenths_mu_r_g() {
    let mu_r = 0.01;
    let v0 = 0.05;
    let r = ResistanceParams { k: 100.0, gamma: 0.0, mu: mu_r };
    let mut sim = resting_sphere(DVec3::new(v0, 0.0, 0.0), DVec3::new(0.0, v0 / A0, 0.0), Some(r), None);
    for _ in 0..20_000 {
        sim.step(); // let the contact settle (0.1 s)
    }
    let decel = -slope(&mut sim, 40_000, |s| s.particles.vel[0].x);
    let expected = 5.0 / 7.0 * mu_r * G;
    assert!(sim.particles.vel[0].x > 0.0, "still rolling");
    assert!((decel / expected - 1.0).abs() < 0.02, "deceleration {decel} vs {expected}");
}

/// A sphere spinning about the floor normal with a sliding torsion spring feels the torque
/// a μ_o m g: dω_z/dt = −a μ_o m g / I = −(5/2) μ_o g / a.
#[test]
fn torsion_resistance_spins_down_at_five_halves_mu_o_g_over_a() {
    let mu_o = 0.01;
    let o = ResistanceParams { k: 100.0, gamma: 0.0, mu: mu_o };
    let mut sim = resting_sphere(DVec3::ZERO, DVec3::new(0.0, 0.0, 50.0), None, Some(o));
    for _ in 0..2_000 {
        sim.step();
    }
    let rate = -slope(&mut sim, 10_000, |s| s.particles.omega[0].z);
    let expected = 2.5 * mu_o * G / A0;
    assert!(sim.particles.omega[0].z > 0.0, "still spinning");
    assert!((rate / expected - 1.0).abs() < 0.02, "spin-down rate {rate} vs {expected}");
}

#[test]
fn rolling_and_torsion_are_off_by_default() {
    let spec = parse_scene(shearcell_sim::scene::embedded("box-demo").unwrap(), "box-demo", std::path::Path::new("."))
        .unwrap();
    assert!(spec.contact.rolling.is_none() && spec.contact.torsion.is_none());
    let built = shearcell_sim::scene::build(&spec).unwrap();
    assert!(!built.sim.law.has_spin_resistance());
    assert!(built.sim.pairs.spin.is_empty());
}

#[test]
fn scene_file_turns_them_on_and_checks_ranges() {
    let text = shearcell_sim::scene::embedded("box-demo").unwrap().replace(
        "mu = 0.5",
        "mu = 0.5\nrolling = { k = 20.0, mu = 0.1 }\ntorsion = { k = 20.0, gamma = 1e-4, mu = 0.05 }",
    );
    let spec = parse_scene(&text, "s.toml", std::path::Path::new(".")).unwrap();
    assert_eq!(spec.contact.rolling, Some(ResistanceParams { k: 20.0, gamma: 0.0, mu: 0.1 }));
    assert_eq!(spec.contact.torsion, Some(ResistanceParams { k: 20.0, gamma: 1e-4, mu: 0.05 }));
    let bad = text.replace("rolling = { k = 20.0", "rolling = { k = -20.0");
    let e = parse_scene(&bad, "s.toml", std::path::Path::new(".")).unwrap_err().to_string();
    assert!(e.contains("contact.rolling.k") && e.contains("> 0"), "{e}");
}

/// Two spheres on a sheared floor with all resistances on, resumed from a checkpoint.
#[test]
fn resume_with_rolling_and_torsion_springs_is_bit_identical() {
    let make = || {
        let r = ResistanceParams { k: 30.0, gamma: 1e-4, mu: 0.1 };
        let mut p = params(100.0, 0.002, 0.5, true);
        p.rolling = Some(r);
        p.torsion = Some(r);
        let mut parts = shearcell_sim::state::Particles::default();
        for k in 0..12u32 {
            let pos = DVec3::new(0.0025 * (k % 4) as f64, 0.0025 * (k / 4) as f64, 0.0012 + 0.0001 * (k % 3) as f64);
            parts.push(
                k,
                pos,
                DVec3::ZERO,
                DVec3::new(0.0, 0.0, k as f64),
                1.2e-3 + 1e-5 * k as f64,
                RHO,
                shearcell_sim::state::Kind::Free,
            );
        }
        sim_of(parts, &p, 5e-6, DVec3::new(0.0, 0.0, -G), vec![floor(DVec3::new(0.02, 0.0, 0.0))], open_box())
    };
    let mut straight = make();
    for _ in 0..3000 {
        straight.step();
    }
    let mut first = make();
    for _ in 0..1200 {
        first.step();
    }
    let ck = snapshot::checkpoint(&first);
    assert!(
        ck.springs.iter().any(|s| s.rolling_x_m != 0.0 || s.torsion_z_m != 0.0),
        "spin springs must be in the checkpoint"
    );
    let mut resumed = make();
    snapshot::restore(&mut resumed, &ck).unwrap();
    for _ in 1200..3000 {
        resumed.step();
    }
    for i in 0..straight.particles.len() {
        assert_eq!(
            straight.particles.pos[i].to_array().map(f64::to_bits),
            resumed.particles.pos[i].to_array().map(f64::to_bits)
        );
        assert_eq!(
            straight.particles.omega[i].to_array().map(f64::to_bits),
            resumed.particles.omega[i].to_array().map(f64::to_bits)
        );
    }
}

/// Without friction the pair forces are central, so the only torques are the pairs' rolling and
/// torsion torques, equal and opposite on the two particles: the total spin Σ I ω of a gas in a
/// periodic box then keeps its value to round-off through many collisions. A wrong sign of one
/// component of the torque on j (in the pair loop) fails this.
#[test]
fn pair_rolling_and_torsion_torques_conserve_the_total_spin() {
    use shearcell_sim::boundary::PeriodicBox;
    use shearcell_sim::rng::Rng;
    use shearcell_sim::state::{Kind, Particles, sphere_inertia};
    let mut rng = Rng::seed_from(21);
    let (n, spacing) = (5, 3.0e-3);
    let mut p = Particles::default();
    for k in 0..n * n * n {
        let c = DVec3::new((k % n) as f64, ((k / n) % n) as f64, (k / (n * n)) as f64);
        let a = rng.uniform_in(1.2e-3, 1.45e-3);
        let v = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.2;
        let w = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 300.0;
        p.push(k as u32, (c + 0.5) * spacing, v, w, a, RHO, Kind::Free);
    }
    let spin = |s: &Simulation| -> (DVec3, f64) {
        let q = &s.particles;
        (0..q.len()).fold((DVec3::ZERO, 0.0), |(l, m), i| {
            let iw = q.omega[i] * sphere_inertia(q.mass[i], q.radius[i]);
            (l + iw, m + iw.length())
        })
    };
    let mut pr = params(100.0, 0.002, 0.0, true);
    pr.rolling = Some(ResistanceParams { k: 30.0, gamma: 1e-4, mu: 0.1 });
    pr.torsion = Some(ResistanceParams { k: 30.0, gamma: 1e-4, mu: 0.1 });
    let pbc = PeriodicBox::new(DVec3::ZERO, DVec3::splat(n as f64 * spacing), [true, true, true]);
    let mut sim = sim_of(p, &pr, 2e-6, DVec3::ZERO, vec![], pbc);
    let (l0, scale) = spin(&sim);
    let mut touching = 0;
    for k in 0..3000 {
        sim.step();
        if k % 100 == 0 {
            touching += sim.contact_count();
        }
    }
    let (l1, scale1) = spin(&sim);
    assert!(touching > 100, "contacts sampled: {touching}");
    assert!(scale1 < 0.98 * scale, "the resistance took spin out: {scale:e} -> {scale1:e}");
    assert!((l1 - l0).length() < 1e-12 * scale, "total spin {l0} -> {l1} (scale {scale:e})");
}
