//! Synthetic split-bottom logs with known answers.
#![allow(dead_code)]

use std::path::Path;

use shearcell_proto::{LogWriter, v1};

pub const R_INNER: f64 = 0.01;
pub const R_OUTER: f64 = 0.05;
pub const SECTOR_DEG: f64 = 60.0;
pub const ROTATION_HZ: f64 = 0.1;
pub const DENSITY: f64 = 2000.0;

pub fn omega_drive() -> f64 {
    2.0 * std::f64::consts::PI * ROTATION_HZ
}

/// A particle: position [m], velocity [m/s], radius [m].
#[derive(Debug, Clone, Copy)]
pub struct P {
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub radius: f64,
}

/// Cartesian point at radius r, angle phi [rad], height z.
pub fn at(r: f64, phi: f64, z: f64) -> [f64; 3] {
    [r * phi.cos(), r * phi.sin(), z]
}

/// Particles on a lattice: radii `rs`, heights `zs`, `per_ring` angles spread over the sector,
/// velocity from `vel(r, phi, z)` (Cartesian).
pub fn lattice(
    rs: &[f64],
    zs: &[f64],
    per_ring: usize,
    radius: f64,
    vel: impl Fn(f64, f64, f64) -> [f64; 3],
) -> Vec<P> {
    let sector = SECTOR_DEG.to_radians();
    let mut out = Vec::new();
    for &r in rs {
        for &z in zs {
            for k in 0..per_ring {
                let phi = (k as f64 + 0.5) / per_ring as f64 * sector;
                out.push(P { pos: at(r, phi, z), vel: vel(r, phi, z), radius });
            }
        }
    }
    out
}

/// Azimuthal velocity v_φ at angle phi as a Cartesian vector.
pub fn azimuthal(v_phi: f64, phi: f64) -> [f64; 3] {
    [-v_phi * phi.sin(), v_phi * phi.cos(), 0.0]
}

pub fn scene(particles: &[P], mu: f64) -> v1::Scene {
    let n = particles.len();
    v1::Scene {
        name: "synthetic".into(),
        dt_s: 1e-5,
        density_kg_per_m3: DENSITY,
        contact: Some(v1::ContactLaw { kn_n_per_m: 100.0, mu, ..Default::default() }),
        particles: Some(v1::StaticParticles {
            id: (0..n as u32).collect(),
            radius_m: particles.iter().map(|p| p.radius).collect(),
            mass_kg: particles.iter().map(|p| DENSITY * 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3)).collect(),
            glued_to_wall: vec![0; n],
        }),
        split_bottom: Some(v1::SplitBottom {
            r_inner_m: R_INNER,
            r_split_m: 0.5 * (R_INNER + R_OUTER),
            r_outer_m: R_OUTER,
            sector_deg: SECTOR_DEG,
            rotation_hz: ROTATION_HZ,
            mu_shear: mu,
            ..Default::default()
        }),
        ..Default::default()
    }
}

pub fn states(particles: &[P], t: f64, step: u64) -> v1::ParticleStates {
    v1::ParticleStates {
        time_s: t,
        step,
        id: (0..particles.len() as u32).collect(),
        position_m: particles.iter().flat_map(|p| p.pos).collect(),
        velocity_m_per_s: particles.iter().flat_map(|p| p.vel).collect(),
        angular_velocity_rad_per_s: vec![0.0; 3 * particles.len()],
    }
}

/// A contact between particle i and a partner, as the simulator writes it.
#[derive(Debug, Clone, Copy)]
pub struct C {
    pub i: u32,
    /// Partner particle id, or None for a wall.
    pub j: Option<u32>,
    /// Unit normal from partner to i.
    pub normal: [f64; 3],
    pub overlap: f64,
    pub f_normal: [f64; 3],
    pub f_tangential: [f64; 3],
}

pub fn contacts(particles: &[P], list: &[C], t: f64, step: u64) -> v1::Contacts {
    let mut c = v1::Contacts { time_s: t, step, ..Default::default() };
    for x in list {
        let pi = particles[x.i as usize];
        let lever = pi.radius - 0.5 * x.overlap;
        let cp: Vec<f64> = (0..3).map(|k| pi.pos[k] - lever * x.normal[k]).collect();
        let branch: Vec<f64> = match x.j {
            Some(j) => (0..3).map(|k| pi.pos[k] - particles[j as usize].pos[k]).collect(),
            None => (0..3).map(|k| pi.pos[k] - cp[k]).collect(),
        };
        c.particle_i.push(x.i);
        c.partner.push(x.j.unwrap_or(0));
        c.partner_kind.push(if x.j.is_some() { v1::PartnerKind::Particle } else { v1::PartnerKind::Wall } as i32);
        c.normal.extend(x.normal);
        c.contact_point_m.extend(cp);
        c.branch_m.extend(branch);
        c.force_normal_n.extend(x.f_normal);
        c.force_tangential_n.extend(x.f_tangential);
        c.overlap_m.push(x.overlap);
        c.sliding.push(false);
    }
    c
}

/// Writes a log: scene, a RotationStarted event at t = 0, then `snapshots` identical
/// snapshots every 0.1 s (and flat diagnostics, so the steady window is all of them).
pub fn write_log(path: &Path, particles: &[P], list: &[C], snapshots: usize, mu: f64) {
    let lists = vec![list.to_vec(); snapshots];
    write_log_varying(path, particles, &lists, mu);
}

/// As `write_log`, with the contact list of every snapshot given.
pub fn write_log_varying(path: &Path, particles: &[P], lists: &[Vec<C>], mu: f64) {
    let mut w = LogWriter::create(path).unwrap();
    w.write_scene(&scene(particles, mu)).unwrap();
    w.write_event(&v1::Event {
        time_s: 0.0,
        step: 0,
        kind: Some(v1::event::Kind::RotationStarted(v1::RotationStarted { omega_rad_per_s: omega_drive() })),
    })
    .unwrap();
    for (s, list) in (1..).zip(lists) {
        let t = 0.1 * s as f64;
        w.write_event(&v1::Event {
            time_s: t,
            step: s * 100,
            kind: Some(v1::event::Kind::Diagnostics(v1::Diagnostics {
                kinetic_translational_j: 1.0,
                contacts: list.len() as u64,
                ..Default::default()
            })),
        })
        .unwrap();
        w.write_particles(&states(particles, t, s * 100)).unwrap();
        w.write_contacts(&contacts(particles, list, t, s * 100)).unwrap();
        w.flush().unwrap();
    }
    w.finish().unwrap();
}

/// Heights or radii at the centres of `n` sub-cells of each of `bins` bins of width `w` from `x0`
/// (symmetric inside every bin, so bin means sit at the bin centre).
pub fn centred(x0: f64, w: f64, bins: usize, n: usize) -> Vec<f64> {
    (0..bins * n).map(|k| x0 + (k as f64 + 0.5) * w / n as f64).collect()
}

/// Deterministic uniform numbers in (0, 1) (xorshift64*).
#[derive(Debug)]
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub fn exponential(&mut self, mean: f64) -> f64 {
        -mean * self.uniform().ln()
    }

    pub fn gaussian(&mut self, mean: f64, sd: f64) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        mean + sd * (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }

    /// A uniformly distributed unit vector.
    pub fn direction(&mut self) -> [f64; 3] {
        let z = 2.0 * self.uniform() - 1.0;
        let phi = 2.0 * std::f64::consts::PI * self.uniform();
        let s = (1.0 - z * z).sqrt();
        [s * phi.cos(), s * phi.sin(), z]
    }
}
