//! The near list (`neighbor::NearList`): each step tests only the Verlet pairs that can touch
//! before the near list's next build. These tests pin that it never misses a contact (the
//! touching pairs after every step are those of a brute-force search) and that the trajectory
//! and the energy audit are the same bits as with every listed pair tested.

mod common;

use common::*;
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::neighbor::FAR_BUDGET;
use shearcell_sim::state::Kind;

/// The far-mover tests' gas (`common::gas_with_fast_movers`): two particles flying at each other
/// along an empty corridor and one through the gas, so that the travel per step is set by a
/// few fast particles while most pairs barely move; `near` switches the near list on (kept on
/// whatever it saves) or off.
fn gas(seed: u64, gas_speed: f64, near: bool) -> Simulation {
    let (parts, pbc) = gas_with_fast_movers(seed, gas_speed, true, false);
    let mut sim = sim_of(parts, &params(1000.0, 0.002, 0.5, false), 1e-5, DVec3::ZERO, vec![], pbc);
    sim.pairs.far_budget = FAR_BUDGET;
    sim.pairs.near.enabled = near;
    sim.pairs.near.force_on = near;
    sim
}

#[test]
fn near_list_misses_no_contact_and_leaves_the_trajectory_bit_identical() {
    for (seed, gas_speed) in [(1, 0.02), (3, 2e-3)] {
        let (mut near, mut all) = (gas(seed, gas_speed, true), gas(seed, gas_speed, false));
        for step in 0..400 {
            near.step();
            all.step();
            let (a, b) = (&near.particles, &all.particles);
            assert!(
                a.pos == b.pos && a.vel == b.vel && a.omega == b.omega,
                "seed {seed}, step {step}: the state differs with and without the near list"
            );
            assert_eq!(touching_listed(&near), touching_brute_force(&near), "seed {seed}, step {step}");
            assert_eq!(near.pairs.flags, all.pairs.flags, "seed {seed}, step {step}: the pairs' flags");
        }
        assert_eq!(near.audit, all.audit, "seed {seed}: the energy audits");
        let n = &near.pairs.near;
        assert!(n.builds >= 10, "seed {seed}: {} near builds", n.builds);
        assert!(n.filtered > n.kept / 10, "seed {seed}: pairs left out {} (kept {})", n.filtered, n.kept);
        assert_eq!(all.pairs.near.builds, 0);
    }
}

/// Regression for the near build's "touched" rule: a contact that holds a spring and whose
/// particles fly apart by more than the widest margin in one drift is still tested once, so
/// that its spring is dropped (with its energy in the audit), as without the near list.
#[test]
fn contact_torn_apart_in_one_step_still_drops_its_spring() {
    let run = |near: bool| {
        let a = A0;
        let mut parts = shearcell_sim::state::Particles::default();
        let l = 40.0 * a;
        let c = DVec3::splat(0.5 * l);
        // Two spheres pressed together, sliding past each other (a tangential spring), and a
        // few far away.
        parts.push(0, c, DVec3::new(0.0, 0.01, 0.0), DVec3::ZERO, a, RHO, Kind::Free);
        parts.push(1, c + DVec3::new(1.98 * a, 0.0, 0.0), DVec3::new(0.0, -0.01, 0.0), DVec3::ZERO, a, RHO, Kind::Free);
        for k in 0..6 {
            parts.push(
                2 + k,
                DVec3::new(3.0 * a * (k + 1) as f64, 3.0 * a, 3.0 * a),
                DVec3::ZERO,
                DVec3::ZERO,
                a,
                RHO,
                Kind::Free,
            );
        }
        let pbc = shearcell_sim::boundary::PeriodicBox::new(DVec3::ZERO, DVec3::splat(l), [true; 3]);
        let mut sim = sim_of(parts, &params(1000.0, 0.002, 0.5, false), 1e-6, DVec3::ZERO, vec![], pbc);
        sim.pairs.near.enabled = near;
        sim.pairs.near.force_on = near;
        for _ in 0..30 {
            sim.step();
        }
        let slot = |sim: &Simulation| {
            let (s0, s1) = (
                sim.particles.id.iter().position(|&i| i == 0).unwrap(),
                sim.particles.id.iter().position(|&i| i == 1).unwrap(),
            );
            (0..sim.pairs.len()).find(|&k| {
                let (i, j) = (sim.pairs.i[k] as usize, sim.pairs.j[k] as usize);
                (i, j) == (s0.min(s1), s0.max(s1))
            })
        };
        let k = slot(&sim).expect("the pair is listed");
        assert!(sim.pairs.spring[k] != DVec3::ZERO, "a tangential spring was built");
        // Particle 1 flies off: a skin and a half in one step.
        let s1 = sim.particles.id.iter().position(|&i| i == 1).unwrap();
        sim.particles.vel[s1] = DVec3::new(1.5 * sim.pairs.skin / sim.dt, 0.0, 0.0);
        for _ in 0..3 {
            sim.step();
        }
        if let Some(k) = slot(&sim) {
            assert_eq!(sim.pairs.spring[k], DVec3::ZERO, "the spring of the opened contact");
        }
        (sim.particles.pos.clone(), sim.particles.vel.clone(), sim.audit)
    };
    let (with, without) = (run(true), run(false));
    assert_eq!(with, without, "the same state and energy audit with and without the near list");
}
