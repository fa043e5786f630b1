//! Helpers to build small simulations directly from the engine's parts.
#![allow(dead_code)]

use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::boundary::PeriodicBox;
use shearcell_sim::config::ContactParams;
use shearcell_sim::contact::Law;
use shearcell_sim::rng::Rng;
use shearcell_sim::state::{Kind, Particles};
use shearcell_sim::walls::{Motion, Shape, Wall};
use std::collections::BTreeSet;

pub const RHO: f64 = 2000.0;
pub const A0: f64 = 1.1e-3;

pub fn params(kn: f64, gamma_n: f64, mu: f64, no_attraction: bool) -> ContactParams {
    ContactParams {
        kn,
        kt: 2.0 / 7.0 * kn,
        gamma_n,
        gamma_t: 0.25 * gamma_n,
        mu,
        no_attraction,
        rolling: None,
        torsion: None,
    }
}

pub fn open_box() -> PeriodicBox {
    PeriodicBox::new(DVec3::splat(-1.0), DVec3::splat(1.0), [false; 3])
}

pub fn floor(velocity: DVec3) -> Wall {
    Wall {
        name: "floor".into(),
        shape: Shape::Plane { point0: DVec3::ZERO, normal: DVec3::Z },
        motion: Motion::Translate { velocity },
        displacement: DVec3::ZERO,
    }
}

pub fn sim_of(
    particles: Particles,
    p: &ContactParams,
    dt: f64,
    gravity: DVec3,
    walls: Vec<Wall>,
    pbc: PeriodicBox,
) -> Simulation {
    let skin = 0.1 * particles.radius_max();
    Simulation::new(particles, Law::from_params(p), dt, gravity, walls, pbc, skin)
}

pub fn one(pos: DVec3, vel: DVec3, omega: DVec3, a: f64) -> Particles {
    let mut p = Particles::default();
    p.push(0, pos, vel, omega, a, RHO, Kind::Free);
    p
}

pub fn mass(a: f64) -> f64 {
    shearcell_sim::state::sphere_mass(a, RHO)
}

/// Linear interpolation of the time where `f` crosses zero between two samples.
pub fn crossing(t0: f64, f0: f64, t1: f64, f1: f64) -> f64 {
    t0 + (t1 - t0) * f0 / (f0 - f1)
}

/// Exact solution of the damped linear contact (dashpot allowed to pull or clipped), for a
/// head-on impact at approach speed `v0` with reduced mass `m_r`.
#[derive(Debug, Clone, Copy)]
pub struct Exact {
    pub duration: f64,
    pub restitution: f64,
    pub max_overlap: f64,
}

pub fn exact(kn: f64, gamma_n: f64, m_r: f64, v0: f64, clipped: bool) -> Exact {
    let eta = gamma_n / (2.0 * m_r);
    let w0 = (kn / m_r).sqrt();
    let w = (w0 * w0 - eta * eta).sqrt();
    // delta(t) = v0/w e^{-eta t} sin(w t); max where tan(w t) = w/eta.
    let t_max = (w / eta).atan() / w;
    let max_overlap = v0 / w * (-eta * t_max).exp() * (w * t_max).sin();
    if !clipped {
        let duration = std::f64::consts::PI / w;
        return Exact { duration, restitution: (-eta * duration).exp(), max_overlap };
    }
    // Clipped: the force k delta + gamma d(delta)/dt reaches zero first, where
    // tan(w t) = -2 eta w / (w0^2 - 2 eta^2), w t in (pi/2, pi); the particle leaves with the
    // overlap rate at that instant.
    let mut wt = (-2.0 * eta * w / (w0 * w0 - 2.0 * eta * eta)).atan();
    if wt < 0.0 {
        wt += std::f64::consts::PI;
    }
    let t = wt / w;
    let rate = v0 * (-eta * t).exp() * ((w * t).cos() - eta / w * (w * t).sin());
    Exact { duration: t, restitution: -rate / v0, max_overlap }
}

/// The stop event of a log and whether the log was closed properly.
pub fn stop_event(log: &std::path::Path) -> (Option<shearcell_proto::v1::RunStopped>, bool) {
    use shearcell_proto::{LogReader, Topic, v1};
    let mut r = LogReader::open(log).unwrap();
    let mut stop = None;
    while let Some(m) = r.next_message().unwrap() {
        if m.topic == Topic::Events
            && let Some(v1::event::Kind::RunStopped(s)) = r.decode::<v1::Event>(&m).unwrap().kind
        {
            stop = Some(s);
        }
    }
    (stop, r.summary().complete)
}

/// A 60° half-size cell with 300 free particles, short preparation and shearing.
pub const TINY_SPLIT_BOTTOM: &str = r#"
version = 1
name = "tiny"
[time]
dt_over_tc = 0.02
[output]
states_every = 0.01
contacts_every = 0.02
checkpoint_every = 0.05
diagnostics_every = 0.005
[material]
density = 2000.0
[contact]
kn = 100.0
gamma_n = 0.002
mu = 0.5
[split_bottom]
r_inner = 0.00735
r_split = 0.0425
r_outer = 0.055
sector_deg = 60.0
rotation_hz = 0.25
particles = 300
settle_ke_ratio = 1e-2
settle_max = 0.15
shear_time = 0.04
"#;

/// The tiny split-bottom cell with `particles` free particles, packed fast (gravity ×200, random
/// velocities of 0.3 m/s, seed 11) and sheared at 40 times its rotation with μ = 0.5: a dense,
/// sheared cell with glued particles, cylinders and sector wraps within a few hundred steps.
pub fn fast_sheared_split_bottom(particles: usize) -> Simulation {
    use shearcell_sim::rng::Rng;
    use shearcell_sim::scene::{self, split_bottom};
    let text = TINY_SPLIT_BOTTOM.replace("particles = 300", &format!("particles = {particles}"));
    let spec = shearcell_sim::config::parse_scene(&text, "tiny.toml", std::path::Path::new(".")).unwrap();
    let sb = spec.split_bottom.clone().unwrap();
    let mut sim = scene::build(&spec).unwrap().sim;
    sim.gravity *= 200.0;
    let mut rng = Rng::seed_from(11);
    for i in 0..sim.particles.len() {
        if sim.particles.kind[i] == Kind::Free {
            sim.particles.vel[i] = 0.3 * DVec3::new(rng.normal(), rng.normal(), rng.normal());
        }
    }
    sim.set_friction(0.5);
    split_bottom::set_rotation(&mut sim.walls, 40.0 * sb.omega());
    sim.sync_glued();
    sim
}

pub const SPACING: f64 = 2.4 * A0;
pub const SIDE: usize = 7;

/// A loose, frictional gas on a lattice (random velocities of `gas_speed` [m/s] per axis) in a
/// fully periodic box, with an empty corridor along x at (y, z) = (0, 0) of the lattice, and
/// fast particles: two flying at each other along the corridor (each is a far mover long before
/// it comes near the other, from beyond the other's cells at the build), and with `through`
/// one through the gas across the periodic faces. With `prescribed`, the corridor's first and
/// the one through the gas move at their constant velocities (partners of infinite mass: far
/// movers that are not free).
pub fn gas_with_fast_movers(seed: u64, gas_speed: f64, through: bool, prescribed: bool) -> (Particles, PeriodicBox) {
    let l = SPACING * SIDE as f64;
    let mut rng = Rng::seed_from(seed);
    let mut p = Particles::default();
    let mut id = 0;
    for k in 0..SIDE * SIDE * SIDE {
        let c = [k % SIDE, (k / SIDE) % SIDE, k / (SIDE * SIDE)];
        if c[1] == 0 && c[2] == 0 {
            continue; // the corridor
        }
        let x = DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64) * SPACING + DVec3::splat(0.5 * SPACING);
        let v = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * gas_speed;
        p.push(id, x, v, DVec3::ZERO, A0 * (0.8 + 0.4 * rng.uniform()), RHO, Kind::Free);
        id += 1;
    }
    let fast_kind = if prescribed { Kind::Prescribed } else { Kind::Free };
    let corridor = |x: f64| DVec3::new(x, 0.5 * SPACING, 0.5 * SPACING);
    p.push(id, corridor(0.5 * SPACING), DVec3::X * 1.5, DVec3::ZERO, A0, RHO, fast_kind);
    p.push(id + 1, corridor(4.5 * SPACING), -DVec3::X * 1.5, DVec3::ZERO, 0.9 * A0, RHO, Kind::Free);
    if through {
        let x = DVec3::new(3.0, 2.5, 4.0) * SPACING;
        p.push(id + 2, x, DVec3::new(0.6, -1.1, 0.9), DVec3::ZERO, A0, RHO, fast_kind);
    }
    (p, PeriodicBox::new(DVec3::ZERO, DVec3::splat(l), [true; 3]))
}

/// Touching pairs (slots, i < j, at least one free) by brute force over all pairs, at the
/// minimum image.
pub fn touching_brute_force(sim: &Simulation) -> BTreeSet<(u32, u32)> {
    let p = &sim.particles;
    let mut out = BTreeSet::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            if p.kind[i] != Kind::Free && p.kind[j] != Kind::Free {
                continue;
            }
            let r = sim.pbc.min_image(p.pos[i] - p.pos[j]);
            let sum = p.radius[i] + p.radius[j];
            if r.length_squared() < sum * sum {
                out.insert((i as u32, j as u32));
            }
        }
    }
    out
}

pub fn touching_listed(sim: &Simulation) -> BTreeSet<(u32, u32)> {
    (0..sim.pairs.len()).filter(|&k| sim.pairs.touching(k)).map(|k| (sim.pairs.i[k], sim.pairs.j[k])).collect()
}
