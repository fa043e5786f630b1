//! Angular-periodic sector: particle count, angular momentum about z, forces across a face.

mod common;

use common::*;
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::boundary::{PeriodicBox, Sector};
use shearcell_sim::rng::Rng;
use shearcell_sim::snapshot;
use shearcell_sim::state::{Kind, Particles};

const THETA: f64 = std::f64::consts::FRAC_PI_2;

fn open() -> PeriodicBox {
    PeriodicBox::new(DVec3::splat(-1.0), DVec3::splat(1.0), [false; 3])
}

/// A frictional gas in a 90° sector between r = 20 mm and 40 mm, no walls, no gravity, with
/// swirling velocities so that particles cross the faces.
fn sector_gas(seed: u64) -> Simulation {
    let mut rng = Rng::seed_from(seed);
    let mut p = Particles::default();
    let mut k = 0;
    for ir in 0..6 {
        for iphi in 0..14 {
            for iz in 0..4 {
                let r = 0.021 + 0.0032 * ir as f64;
                let phi = (iphi as f64 + 0.5) / 14.0 * THETA;
                let pos = DVec3::new(r * phi.cos(), r * phi.sin(), 0.0032 * iz as f64);
                let swirl = DVec3::new(-phi.sin(), phi.cos(), 0.0) * 0.2;
                let vel = swirl + DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.05;
                let a = rng.uniform_in(0.9e-3, 1.4e-3);
                p.push(k, pos, vel, DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 10.0, a, RHO, Kind::Free);
                k += 1;
            }
        }
    }
    let pr = params(100.0, 0.002, 0.5, true);
    let mut sim = sim_of(p, &pr, 8e-6, DVec3::ZERO, vec![], open());
    sim.sector = Some(Sector::new(THETA));
    sim
}

fn in_sector(x: DVec3) -> bool {
    let phi = x.y.atan2(x.x);
    (0.0..THETA).contains(&phi)
}

#[test]
fn count_and_angular_momentum_are_conserved_across_faces() {
    let mut sim = sector_gas(3);
    let n = sim.particles.len();
    sim.ensure_forces();
    let l0 = sim.angular_momentum_z();
    let scale: f64 =
        (0..n).map(|i| sim.particles.mass[i] * sim.particles.pos[i].length() * sim.particles.vel[i].length()).sum();
    let mut wraps = 0;
    let mut prev: Vec<DVec3> = sim.particles.pos.clone();
    for _ in 0..4000 {
        sim.step();
        for (a, b) in prev.iter().zip(&sim.particles.pos) {
            if (*a - *b).length() > 1e-3 {
                wraps += 1;
            }
        }
        prev.clone_from(&sim.particles.pos);
    }
    assert_eq!(sim.particles.len(), n);
    assert!(sim.particles.pos.iter().all(|x| in_sector(*x)), "every particle inside the sector");
    assert!(wraps > 20, "only {wraps} face crossings");
    assert!(sim.pairs.image.iter().any(|&s| s != 0), "some pairs interact across a face");
    let dl = (sim.angular_momentum_z() - l0).abs();
    assert!(dl < 1e-12 * scale, "L_z changed by {dl:e} (scale {scale:e}) over {wraps} crossings");
}

/// Two touching, moving, spinning spheres: once straddling the face φ = 0, once rotated into
/// the middle of the sector. After some steps (springs grown), the force on each matches the
/// rotated counterpart to round-off.
#[test]
fn pair_straddling_a_face_feels_the_same_force_as_inside() {
    let make = |rot: f64| {
        let (c, s) = (rot.cos(), rot.sin());
        let turn = |v: DVec3| DVec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z);
        let r0 = 0.03;
        // Centres at φ = ±0.02 rad (either side of the face φ = 0 before the rotation).
        let pa = DVec3::new(r0 * 0.02f64.cos(), r0 * 0.02f64.sin(), 0.0);
        let pb = DVec3::new(r0 * 0.02f64.cos(), -r0 * 0.02f64.sin(), 0.0) + DVec3::new(0.0, 0.0, 2e-4);
        let mut p = Particles::default();
        p.push(
            0,
            turn(pa),
            turn(DVec3::new(0.01, -0.03, 0.002)),
            turn(DVec3::new(0.0, 5.0, 20.0)),
            0.65e-3,
            RHO,
            Kind::Free,
        );
        p.push(
            1,
            turn(pb),
            turn(DVec3::new(-0.02, 0.03, 0.0)),
            turn(DVec3::new(3.0, 0.0, -10.0)),
            0.6e-3,
            RHO,
            Kind::Free,
        );
        let pr = params(100.0, 0.002, 0.5, true);
        let mut sim = sim_of(p, &pr, 4e-6, DVec3::ZERO, vec![], open());
        sim.sector = Some(Sector::new(THETA));
        sim
    };
    let mut face = make(0.0);
    let mut inside = make(THETA / 2.0);
    for _ in 0..15 {
        face.step();
        inside.step();
    }
    assert!(
        (0..face.pairs.len()).any(|k| face.pairs.touching(k) && face.pairs.image[k] != 0),
        "the face pair must interact through an image"
    );
    assert!(inside.pairs.image.iter().all(|&s| s == 0));
    let sec = Sector::new(THETA / 2.0);
    // Particle 1 sits behind φ = 0 in `face`, so it was wrapped to φ ≈ Θ; compare each particle
    // in its own frame: rotate `face`'s vectors by +Θ/2 (−Θ/2 for the wrapped particle).
    let wrapped = face.particles.pos[1].y > 0.02;
    assert!(wrapped, "particle 1 was wrapped across the face");
    for i in 0..2 {
        let k = if i == 1 { -1 } else { 1 };
        let f = sec.rotate(face.particles.force[i], k);
        let t = sec.rotate(face.particles.torque[i], k);
        let (fi, ti) = (inside.particles.force[i], inside.particles.torque[i]);
        assert!(fi.length() > 0.0);
        assert!((f - fi).length() <= 1e-12 * fi.length(), "particle {i}: force {f} vs {fi}");
        assert!((t - ti).length() <= 1e-12 * ti.length().max(1e-30), "particle {i}: torque {t} vs {ti}");
    }
}

#[test]
fn resume_in_a_sector_is_bit_identical() {
    let mut straight = sector_gas(4);
    for _ in 0..1500 {
        straight.step();
    }
    let mut first = sector_gas(4);
    for _ in 0..700 {
        first.step();
    }
    let ck = snapshot::checkpoint(&first);
    let mut resumed = sector_gas(4);
    snapshot::restore(&mut resumed, &ck).unwrap();
    for _ in 700..1500 {
        resumed.step();
    }
    for i in 0..straight.particles.len() {
        assert_eq!(
            straight.particles.pos[i].to_array().map(f64::to_bits),
            resumed.particles.pos[i].to_array().map(f64::to_bits),
            "particle {i}"
        );
    }
}

/// Forces by particle id, and the tangential spring of every touching pair keyed by ordered ids
/// (in the frame of the particle with the smaller id: other owners' springs turned over).
/// (id, force, torque) per particle and (ordered ids, spring) per touching pair.
type ById = (Vec<(u32, DVec3, DVec3)>, Vec<((u32, u32), DVec3)>);

fn by_id(sim: &Simulation) -> ById {
    let p = &sim.particles;
    let sec = sim.sector.unwrap();
    let mut f: Vec<_> = (0..p.len()).map(|i| (p.id[i], p.force[i], p.torque[i])).collect();
    f.sort_by_key(|e| e.0);
    let mut s: Vec<_> = (0..sim.pairs.len())
        .filter(|&k| sim.pairs.touching(k))
        .map(|k| {
            let (a, b) = (p.id[sim.pairs.i[k] as usize], p.id[sim.pairs.j[k] as usize]);
            let xi = sim.pairs.spring[k];
            if a < b { ((a, b), xi) } else { ((b, a), -sec.rotate(xi, -(sim.pairs.image[k] as i32))) }
        })
        .collect();
    s.sort_by_key(|e| e.0);
    (f, s)
}

/// Regression for the spatial sort: reordering the particles mid-run (here reversed, so that
/// every pair changes owner, across sector faces too) carries every spring into its new owner's
/// frame, so the next step gives the same forces and springs per particle id up to rounding.
#[test]
fn reordering_carries_springs_across_owner_swaps_and_faces() {
    let mut plain = sector_gas(5);
    for _ in 0..300 {
        plain.step();
    }
    let mut sorted = plain.clone();
    let n = sorted.particles.len() as u32;
    sorted.apply_order(&(0..n).rev().collect::<Vec<u32>>());
    let owner = |s: &Simulation| -> std::collections::HashMap<(u32, u32), bool> {
        let p = &s.particles;
        (0..s.pairs.len())
            .filter(|&k| s.pairs.spring[k] != DVec3::ZERO)
            .map(|k| {
                let (a, b) = (p.id[s.pairs.i[k] as usize], p.id[s.pairs.j[k] as usize]);
                ((a.min(b), a.max(b)), a < b)
            })
            .collect()
    };
    let (o0, o1) = (owner(&plain), owner(&sorted));
    let swapped = o0.iter().filter(|(k, v)| o1.get(k) == Some(&!**v)).count();
    assert!(swapped > 10, "only {swapped} springs changed owner");
    assert!((0..plain.pairs.len()).any(|k| plain.pairs.image[k] != 0 && plain.pairs.spring[k] != DVec3::ZERO));
    plain.step();
    sorted.step();
    let ((fa, sa), (fb, sb)) = (by_id(&plain), by_id(&sorted));
    let scale = fa.iter().map(|e| e.1.length()).fold(0.0, f64::max);
    let tscale = fa.iter().map(|e| e.2.length()).fold(0.0, f64::max);
    for (a, b) in fa.iter().zip(&fb) {
        assert_eq!(a.0, b.0);
        assert!((a.1 - b.1).length() <= 1e-9 * scale, "particle {}: force {} vs {}", a.0, a.1, b.1);
        assert!((a.2 - b.2).length() <= 1e-9 * tscale, "particle {}: torque {} vs {}", a.0, a.2, b.2);
    }
    assert_eq!(sa.len(), sb.len());
    let xscale = sa.iter().map(|e| e.1.length()).fold(0.0, f64::max);
    for (a, b) in sa.iter().zip(&sb) {
        assert_eq!(a.0, b.0);
        assert!((a.1 - b.1).length() <= 1e-9 * xscale, "pair {:?}: spring {} vs {}", a.0, a.1, b.1);
    }
}
