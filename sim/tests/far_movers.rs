//! The far-mover check (`neighbor::far`): the Verlet list is kept past its skin/2 trigger while
//! every pair within touching distance of the particles that moved farther is listed. These
//! tests pin that it never misses a contact (the touching pairs after every step are those of
//! a brute-force search over all pairs) and that the trajectory is the same bits as with a list
//! rebuilt at every skin/2.

mod common;

use common::*;
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::neighbor::FAR_BUDGET;

fn sim(seed: u64, far_budget: f64, gas_speed: f64, through: bool, prescribed: bool) -> Simulation {
    let (parts, pbc) = gas_with_fast_movers(seed, gas_speed, through, prescribed);
    let mut sim = sim_of(parts, &params(1000.0, 0.002, 0.5, false), 1e-5, DVec3::ZERO, vec![], pbc);
    sim.pairs.far_budget = far_budget;
    sim
}

#[test]
fn list_kept_for_far_movers_misses_no_contact() {
    // A warm gas with the default budget and with a large one, and with far movers that are
    // not free (prescribed); a cold gas where only the corridor's two move, with a budget that
    // keeps the list while they travel across cells.
    let cases = [
        (1, FAR_BUDGET, 0.02, true, false),
        (2, 8.0, 0.02, true, false),
        (5, 8.0, 0.02, true, true),
        (3, 8.0, 1e-4, false, false),
    ];
    for (seed, budget, gas_speed, through, prescribed) in cases {
        let mut sim = sim(seed, budget, gas_speed, through, prescribed);
        let n = sim.particles.len() as u32 + !through as u32;
        let mut fast_pair_touched = false;
        for step in 0..400 {
            sim.step();
            let expected = touching_brute_force(&sim);
            assert_eq!(touching_listed(&sim), expected, "seed {seed}, step {step}: the list's touching pairs");
            // The corridor's two (ids n − 3, n − 2, with n counting the one through the gas;
            // slots change with the spatial sorts).
            let ids = &sim.particles.id;
            fast_pair_touched |= expected.iter().any(|&(i, j)| {
                let (a, b) = (ids[i as usize], ids[j as usize]);
                a.min(b) == n - 3 && a.max(b) == n - 2
            });
        }
        let far = sim.pairs.far_stats;
        assert!(fast_pair_touched, "seed {seed}: the two fast particles met in the corridor");
        assert!(far.kept_steps > 50, "seed {seed}: the list was kept past skin/2 on {} steps", far.kept_steps);
        assert!(far.uncovered > 0, "seed {seed}: some far mover came near a partner the list lacked");
    }
}

#[test]
fn list_kept_for_far_movers_gives_the_same_bits_as_rebuilding_at_skin_over_two() {
    let (mut kept, mut rebuilt) = (sim(4, FAR_BUDGET, 0.02, true, false), sim(4, 0.0, 0.02, true, false));
    for step in 0..400 {
        kept.step();
        rebuilt.step();
        let (a, b) = (&kept.particles, &rebuilt.particles);
        assert!(
            a.pos == b.pos && a.vel == b.vel && a.omega == b.omega,
            "step {step}: the state differs between the kept and the rebuilt list"
        );
    }
    assert_eq!(kept.audit, rebuilt.audit, "the energy audits");
    assert_eq!(rebuilt.pairs.far_stats.kept_steps, 0);
    assert!(
        kept.pairs.builds * 2 <= rebuilt.pairs.builds,
        "builds: {} with the far-mover check, {} without",
        kept.pairs.builds,
        rebuilt.pairs.builds
    );
}
