//! Closed-form checks of the linear contact law: normal, oblique and spinning impacts.

mod common;

use common::*;
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::contact::normal::{contact_duration, reduced_mass, restitution};
use shearcell_sim::state::{Kind, Particles};

/// Measured head-on impact: duration from interpolated crossings of the force zero (clipped)
/// or of the overlap zero (unclipped), restitution and maximum overlap.
#[derive(Debug)]
struct Measured {
    duration: f64,
    restitution: f64,
    max_overlap: f64,
}

/// Runs a head-on impact, calling `gap(sim)` for the signed overlap and `vrel(sim)` for the
/// approach speed, until the partners separate.
fn measure(sim: &mut Simulation, gap: impl Fn(&Simulation) -> f64, vrel: impl Fn(&Simulation) -> f64) -> Measured {
    let v0 = vrel(sim);
    let (mut t_start, mut t_end) = (None, None);
    let mut max_overlap: f64 = 0.0;
    let mut prev = (sim.time, gap(sim));
    for _ in 0..2_000_000 {
        sim.step();
        let g = gap(sim);
        max_overlap = max_overlap.max(g);
        if t_start.is_none() && prev.1 <= 0.0 && g > 0.0 {
            t_start = Some(crossing(prev.0, prev.1, sim.time, g));
        }
        if t_start.is_some() && prev.1 > 0.0 && g <= 0.0 {
            t_end = Some(crossing(prev.0, prev.1, sim.time, g));
            break;
        }
        prev = (sim.time, g);
    }
    let (t_start, t_end) = (t_start.expect("no contact"), t_end.expect("no separation"));
    Measured { duration: t_end - t_start, restitution: -vrel(sim) / v0, max_overlap }
}

fn two_spheres(a: f64, v0: f64, p: &shearcell_sim::config::ContactParams, dt: f64) -> Simulation {
    two_spheres_phase(a, v0, p, dt, 0.0)
}

/// Two spheres that first touch `10 + phase` steps after the start.
fn two_spheres_phase(a: f64, v0: f64, p: &shearcell_sim::config::ContactParams, dt: f64, phase: f64) -> Simulation {
    let mut parts = Particles::default();
    let gap0 = 0.5 * v0 * dt * (10.0 + phase);
    parts.push(0, DVec3::new(-a - gap0, 0.0, 0.0), DVec3::new(0.5 * v0, 0.0, 0.0), DVec3::ZERO, a, RHO, Kind::Free);
    parts.push(1, DVec3::new(a + gap0, 0.0, 0.0), DVec3::new(-0.5 * v0, 0.0, 0.0), DVec3::ZERO, a, RHO, Kind::Free);
    sim_of(parts, p, dt, DVec3::ZERO, vec![], open_box())
}

fn pair_gap(s: &Simulation) -> f64 {
    let p = &s.particles;
    p.radius[0] + p.radius[1] - (p.pos[1] - p.pos[0]).length()
}

fn pair_vrel(s: &Simulation) -> f64 {
    s.particles.vel[0].x - s.particles.vel[1].x
}

#[test]
fn sphere_pair_head_on_matches_closed_form_unclipped() {
    let a = A0;
    let p = params(100.0, 0.002, 0.0, false);
    let mr = reduced_mass(mass(a), mass(a));
    let tc = contact_duration(p.kn, p.gamma_n, mr).unwrap();
    let v0 = 0.05;
    let mut sim = two_spheres(a, v0, &p, tc / 1000.0);
    let m = measure(&mut sim, pair_gap, pair_vrel);
    let ex = exact(p.kn, p.gamma_n, mr, v0, false);
    assert!((m.duration / tc - 1.0).abs() < 1e-4, "duration {} vs {tc}", m.duration);
    let e = restitution(p.kn, p.gamma_n, mr).unwrap();
    assert!((ex.restitution - e).abs() < 1e-14);
    // The dashpot sees half-step velocities (as in LAMMPS nve/sphere), a first-order error of
    // about η dt in the dissipation, η = γ_n/(2 m_r); see restitution_error_is_first_order_in_damping.
    let eta_dt = p.gamma_n / (2.0 * mr) * tc / 1000.0;
    assert!((m.restitution / e - 1.0).abs() < 2.0 * eta_dt, "restitution {} vs {e}", m.restitution);
    assert!((m.max_overlap / ex.max_overlap - 1.0).abs() < 1e-4, "max overlap {} vs {}", m.max_overlap, ex.max_overlap);
}

#[test]
fn sphere_on_wall_clipped_matches_its_exact_solution() {
    // Design note §3: a mean particle on a wall has e = 0.9102 (closed form, dashpot pulls)
    // but 0.9118 with the no-attraction clip.
    let a = A0;
    let p = params(100.0, 0.002, 0.0, true);
    let m_r = mass(a);
    let ex_free = exact(p.kn, p.gamma_n, m_r, 1.0, false);
    let ex_clip = exact(p.kn, p.gamma_n, m_r, 1.0, true);
    assert!((ex_free.restitution - 0.9102).abs() < 5e-5, "{}", ex_free.restitution);
    assert!((ex_clip.restitution - 0.9118).abs() < 5e-5, "{}", ex_clip.restitution);
    let tc = contact_duration(p.kn, p.gamma_n, m_r).unwrap();
    let v0 = 0.05;
    let dt = tc / 2000.0;
    let mut sim = sim_of(
        one(DVec3::new(0.0, 0.0, a + 5.0 * v0 * dt), DVec3::new(0.0, 0.0, -v0), DVec3::ZERO, a),
        &p,
        dt,
        DVec3::ZERO,
        vec![floor(DVec3::ZERO)],
        open_box(),
    );
    // Signed gap of the force: k delta + gamma d(delta)/dt while overlapping, overlap otherwise.
    let force_gap = |s: &Simulation| {
        let d = s.particles.radius[0] - s.particles.pos[0].z;
        if d > 0.0 { p.kn * d - p.gamma_n * s.particles.vel[0].z } else { d }
    };
    let m = measure(&mut sim, force_gap, |s| -s.particles.vel[0].z);
    let ex = exact(p.kn, p.gamma_n, m_r, v0, true);
    assert!((m.duration / ex.duration - 1.0).abs() < 1e-3, "duration {} vs {}", m.duration, ex.duration);
    assert!((m.restitution / ex.restitution - 1.0).abs() < 1e-4, "restitution {} vs {}", m.restitution, ex.restitution);
}

#[test]
fn contact_duration_error_shrinks_at_second_order() {
    let a = A0;
    let p = params(100.0, 0.0, 0.0, false);
    let mr = reduced_mass(mass(a), mass(a));
    let tc = contact_duration(p.kn, p.gamma_n, mr).unwrap();
    let ex = exact(p.kn, 1e-300, mr, 0.05, false);
    let errs: Vec<f64> = [20.0, 40.0, 80.0]
        .iter()
        .map(|steps| {
            let mut sim = two_spheres(a, 0.05, &p, tc / steps);
            let m = measure(&mut sim, pair_gap, pair_vrel);
            (m.max_overlap / ex.max_overlap - 1.0).abs()
        })
        .collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order > 1.8 && order < 2.3, "observed order {order:.3}, errors {errs:?}");
    }
}

/// Oblique impact on a wall in the sliding regime: the tangential impulse is exactly μ times
/// the normal impulse, and the spin change follows from the same impulse with lever ≈ a.
#[test]
fn oblique_wall_impact_sliding_follows_coulomb_impulse() {
    let a = A0;
    let mu = 0.1;
    let p = params(100.0, 0.002, mu, true);
    let m = mass(a);
    let dt = contact_duration(p.kn, p.gamma_n, m).unwrap() / 500.0;
    let (vx0, vz0) = (0.05, -0.01);
    let mut sim = sim_of(
        one(DVec3::new(0.0, 0.0, a + 1e-6), DVec3::new(vx0, 0.0, vz0), DVec3::ZERO, a),
        &p,
        dt,
        DVec3::ZERO,
        vec![floor(DVec3::ZERO)],
        open_box(),
    );
    let mut all_sliding = true;
    while sim.particles.pos[0].z < a + 2e-6 || sim.time < 1e-4 {
        sim.step();
        let o = sim.wall_view(0, 0);
        if o.touching && !o.sliding {
            all_sliding = false;
        }
    }
    assert!(all_sliding, "the contact must slide throughout in this regime");
    let v = sim.particles.vel[0];
    let w = sim.particles.omega[0];
    let dvn = v.z - vz0;
    let dvt = v.x - vx0;
    assert!((dvt + mu * dvn).abs() < 1e-12 * vx0, "Δv_t {dvt} vs -μ Δv_n {}", -mu * dvn);
    // Friction along −x at the contact point below the centre spins the sphere forward (+y).
    let inertia = 0.4 * m * a * a;
    let expect_wy = a * mu * m * dvn / inertia;
    assert!((w.y / expect_wy - 1.0).abs() < 2e-3, "ω_y {} vs {expect_wy}", w.y);
}

/// Sticking impact with no damping: with k_t = 2/7 k_n the tangential oscillation of the
/// contact point has the same period as the normal one, so the tangential velocity of the
/// contact point is reversed, and the angular momentum about the contact point is conserved.
#[test]
fn oblique_wall_impact_sticking_reverses_contact_velocity() {
    let a = A0;
    let p = params(100.0, 0.0, 100.0, true);
    let m = mass(a);
    let dt = contact_duration(p.kn, 0.0, m).unwrap() / 1000.0;
    // Slow enough that δ_max/a ≈ 0.7 %: the rigid-body result holds to O(δ/a).
    let (vx0, vz0, wy0) = (0.0002, -0.001, 0.1);
    let mut sim = sim_of(
        one(DVec3::new(0.0, 0.0, a + 1e-7), DVec3::new(vx0, 0.0, vz0), DVec3::new(0.0, wy0, 0.0), a),
        &p,
        dt,
        DVec3::ZERO,
        vec![floor(DVec3::ZERO)],
        open_box(),
    );
    let u0 = vx0 - a * wy0; // contact-point velocity along x: v + ω × (−a z)
    let inertia = 0.4 * m * a * a;
    let l0 = m * vx0 * a + inertia * wy0; // angular momentum about the contact point (y)
    let mut touched = false;
    loop {
        sim.step();
        let o = sim.wall_view(0, 0);
        assert!(!o.sliding, "must stick");
        touched |= o.touching;
        if touched && !o.touching {
            break;
        }
    }
    let v = sim.particles.vel[0];
    let w = sim.particles.omega[0];
    let u1 = v.x - a * w.y;
    assert!((u1 / u0 + 1.0).abs() < 2e-3, "contact velocity {u1} vs {}", -u0);
    let l1 = m * v.x * a + inertia * w.y;
    assert!((l1 / l0 - 1.0).abs() < 2e-3, "angular momentum {l1} vs {l0}");
    assert!((v.z / -vz0 - 1.0).abs() < 1e-4, "undamped normal rebound {}", v.z);
}

/// Pins the documented accuracy of the damping term. The dashpot force jumps to γ_n v0 when a
/// contact starts, so one impact's restitution carries an error of order η dt (η = γ_n/2m_r)
/// whose sign depends on where in a step the contact starts; averaged over entry phases it is
/// far smaller. Measured over 8 phases at t_c/dt = 50, 100, 200.
#[test]
fn restitution_error_is_bounded_by_eta_dt_and_averages_out() {
    let a = A0;
    let p = params(100.0, 0.002, 0.0, false);
    let mr = reduced_mass(mass(a), mass(a));
    let tc = contact_duration(p.kn, p.gamma_n, mr).unwrap();
    let e = restitution(p.kn, p.gamma_n, mr).unwrap();
    let eta = p.gamma_n / (2.0 * mr);
    for steps in [50.0, 100.0, 200.0] {
        let dt = tc / steps;
        let errs: Vec<f64> = (0..8)
            .map(|k| {
                let mut sim = two_spheres_phase(a, 0.05, &p, dt, k as f64 / 8.0);
                measure(&mut sim, pair_gap, pair_vrel).restitution / e - 1.0
            })
            .collect();
        let worst = errs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        eprintln!("t_c/dt = {steps}: eta dt = {:.3e}, worst {worst:.3e}, phase mean {mean:.3e}", eta * dt);
        assert!(worst < 2.0 * eta * dt, "worst {worst} vs eta dt {}", eta * dt);
        assert!(mean.abs() < 0.25 * eta * dt, "phase mean {mean} vs eta dt {}", eta * dt);
    }
}
