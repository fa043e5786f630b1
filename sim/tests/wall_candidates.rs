//! The wall candidates (`walls::WallCandidates`): a force evaluation tests only the particles
//! flagged as possibly touching a wall. These tests pin that skipping the others changes
//! nothing: after every step (whose forces were evaluated at the positions and wall states the
//! step ends with), every particle that was not a candidate is apart from every wall and keeps
//! no wall state, while walls approach, particles bounce, wrap and are re-listed.

mod common;

use common::*;
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::boundary::PeriodicBox;
use shearcell_sim::contact::SpinSprings;
use shearcell_sim::rng::Rng;
use shearcell_sim::state::{Kind, Particles};
use shearcell_sim::walls::{Motion, Shape, Wall, WallOut};

/// Asserts the candidates' invariant for the last evaluation; returns (candidates, particles
/// touching a wall).
fn check_skipped_touch_no_wall(sim: &Simulation, step: usize) -> (usize, usize) {
    let near = sim.wall_candidates.near();
    let p = &sim.particles;
    assert_eq!(near.len(), p.len(), "step {step}: one flag per particle");
    let stride = sim.wall_stride();
    let mut touching = 0;
    for (i, &near) in near.iter().enumerate() {
        let slots = i * stride..(i + 1) * stride;
        let touches = sim.walls.iter().any(|w| w.geometry(p.pos[i], p.radius[i]).is_some());
        touching += touches as usize;
        if near {
            continue;
        }
        assert!(!touches, "step {step}: particle {i} touches a wall but was skipped");
        assert!(
            sim.wall_springs[slots.clone()].iter().all(|s| *s == DVec3::ZERO)
                && sim.wall_out[slots.clone()].iter().all(|o| *o == WallOut::default())
                && sim.wall_spin.get(slots).is_none_or(|s| s.iter().all(|s| *s == SpinSprings::default())),
            "step {step}: particle {i} keeps wall state but was skipped"
        );
    }
    (sim.wall_candidates.count(), touching)
}

/// A slow frictional gas in a box periodic in x and y, on a static floor, under a lid that
/// descends at 0.2 m/s: the lid moves past the skin between pair-list builds (which the slow
/// particles rarely need), so the candidates must follow the lid itself.
#[test]
fn skipped_particles_touch_no_wall_under_a_descending_lid() {
    let a = A0;
    let n_side = 6;
    let spacing = 2.6 * a;
    let l = spacing * n_side as f64;
    let layers = 4;
    let mut rng = Rng::seed_from(5);
    let mut parts = Particles::default();
    for k in 0..n_side * n_side * layers {
        let c =
            DVec3::new((k % n_side) as f64 + 0.5, ((k / n_side) % n_side) as f64 + 0.5, (k / (n_side * n_side)) as f64);
        let v = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.01;
        let r = a * (0.8 + 0.4 * rng.uniform());
        parts.push(k as u32, c * spacing + DVec3::new(0.0, 0.0, 1.2 * a), v, DVec3::ZERO, r, RHO, Kind::Free);
    }
    let top = parts.pos.iter().map(|x| x.z).fold(0.0, f64::max) + 1.2 * a;
    let lid = Wall {
        name: "lid".into(),
        shape: Shape::Plane { point0: DVec3::new(0.0, 0.0, top + 0.2e-3), normal: -DVec3::Z },
        motion: Motion::Translate { velocity: DVec3::new(0.0, 0.0, -0.2) },
        displacement: DVec3::ZERO,
    };
    let pbc = PeriodicBox::new(DVec3::ZERO, DVec3::new(l, l, 1.0), [true, true, false]);
    let mut sim = sim_of(
        parts,
        &params(100.0, 0.002, 0.5, false),
        1e-5,
        DVec3::new(0.0, 0.0, -9.81),
        vec![floor(DVec3::ZERO), lid],
        pbc,
    );
    let (mut lid_contacts, mut fewest_candidates) = (0, usize::MAX);
    // The lid's largest travel [m] between two pair-list builds.
    let (mut last_build, mut at_build, mut travel) = (sim.pairs.builds, 0.0, 0.0f64);
    for step in 0..600 {
        sim.step();
        let (candidates, _) = check_skipped_touch_no_wall(&sim, step);
        fewest_candidates = fewest_candidates.min(candidates);
        let lid = &sim.walls[1];
        let p = &sim.particles;
        lid_contacts =
            lid_contacts.max((0..p.len()).filter(|&i| lid.geometry(p.pos[i], p.radius[i]).is_some()).count());
        let depth = -lid.displacement.z;
        if sim.pairs.builds != last_build {
            (last_build, at_build) = (sim.pairs.builds, depth);
        }
        travel = travel.max(depth - at_build);
    }
    assert!(lid_contacts > 10, "the lid reached the particles: {lid_contacts} touching it at most");
    assert!(
        fewest_candidates < sim.particles.len() / 2,
        "most particles were skipped at some step: {fewest_candidates} candidates"
    );
    assert!(
        travel > 2.0 * sim.pairs.skin,
        "the lid moved {travel:e} m between two builds, skin {:e} m",
        sim.pairs.skin
    );
}

/// The sheared split-bottom cell: a plane bottom rotating outside the split radius with glued
/// particles on it, inner and outer cylinders, sector faces that particles wrap across.
#[test]
fn skipped_particles_touch_no_wall_in_the_sheared_split_bottom_cell() {
    let mut sim = fast_sheared_split_bottom(1200);
    let (mut most_touching, mut fewest_candidates) = (0, usize::MAX);
    for step in 0..400 {
        sim.step();
        let (candidates, touching) = check_skipped_touch_no_wall(&sim, step);
        most_touching = most_touching.max(touching);
        fewest_candidates = fewest_candidates.min(candidates);
    }
    let cylinders = sim.walls.iter().filter(|w| !matches!(w.shape, Shape::Plane { .. })).count();
    assert_eq!(cylinders, 2, "inner and outer cylinders");
    assert!(most_touching > 100, "{most_touching} particles touched a wall at most");
    assert!(fewest_candidates < sim.particles.len(), "some particles were skipped: {fewest_candidates} candidates");
}

/// A refresh of the candidates between two pair-list builds (the lid moved skin/4) sees a
/// particle that has moved away from the lid by almost skin/2 since the build; it then comes
/// back, past its position at the build by almost skin/2 again (no rebuild: it never moved
/// skin/2 from there), while the lid moves on by almost skin/4 (no refresh): the particle
/// has moved almost a whole skin towards the lid since the refresh, and it touches it. A
/// refresh that measured the gap at the particles' current positions with a margin of one skin
/// had skipped it.
#[test]
fn refresh_between_builds_keeps_a_particle_that_moved_back_towards_the_lid() {
    let a = A0;
    let x0 = DVec3::new(0.05, 0.05, 0.05);
    let sim_skin = 0.1 * a;
    let gap0 = 0.9 * sim_skin;
    let lid = Wall {
        name: "lid".into(),
        shape: Shape::Plane { point0: x0 + DVec3::Z * (a + gap0), normal: -DVec3::Z },
        motion: Motion::Translate { velocity: DVec3::ZERO },
        displacement: DVec3::ZERO,
    };
    let pbc = PeriodicBox::new(DVec3::ZERO, DVec3::splat(0.1), [false; 3]);
    let dt = 1e-5;
    let mut sim = sim_of(
        one(x0, DVec3::ZERO, DVec3::ZERO, a),
        &params(100.0, 0.002, 0.5, false),
        dt,
        DVec3::ZERO,
        vec![lid],
        pbc,
    );
    assert_eq!(sim.pairs.skin, sim_skin);
    // Each phase: steps, particle velocity, lid velocity [m/s] (one step moves 0.01 skin at
    // speed `u`).
    let u = 0.01 * sim_skin / dt;
    let phases = [(49, -u, 0.0), (26, 0.0, -u), (98, u, -0.24 * u)];
    let mut step = 0;
    for (steps, v_particle, v_lid) in phases {
        sim.walls[0].motion = Motion::Translate { velocity: DVec3::Z * v_lid };
        for _ in 0..steps {
            sim.particles.vel[0] = DVec3::Z * v_particle;
            sim.step();
            check_skipped_touch_no_wall(&sim, step);
            step += 1;
        }
    }
    assert_eq!(sim.pairs.builds, 1, "no rebuild after the first");
    let touching = sim.walls[0].geometry(sim.particles.pos[0], a).is_some();
    assert!(touching, "the particle reached the lid");
}
