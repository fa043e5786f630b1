//! Building a [`Simulation`] from a checked scene: particles from a file or generated, walls,
//! periodic box, derived time step and its checks.

pub mod generate;
pub mod particle_file;
pub mod split_bottom;

use glam::DVec3;

use crate::boundary::PeriodicBox;
use crate::checks::{DerivedNumbers, derive};
use crate::config::{ConfigError, DEFAULT_SKIN_OVER_RADIUS_MAX, ParticleSource, SceneSpec, TimeStep};
use crate::contact::Law;
use crate::engine::Simulation;
use crate::neighbor::PairList;
use crate::rng::Rng;
use crate::state::{Kind, Particles};
use crate::walls::Wall;

/// Embedded scenes: `(name, what it changes against the paper and its cost, TOML)`.
pub const EMBEDDED: [(&str, &str, &str); 4] = [
    (
        "demo",
        "split-bottom cell at half size, 60° sector, ~2900 particles, f_o = 0.25 1/s, 1 s of shearing; about 1 min on 2 cores (47 s measured 2026-12-20 on an AMD EPYC Zen 5, 123 s on an Intel Xeon)",
        include_str!("../../scenes/demo.toml"),
    ),
    (
        "paper",
        "the paper's cell: 90° sector, ~37000 particles, f_o = 0.01 1/s, 50 s of shearing; about 5.3 h per 50-s branch on 2 cores (380 s of wall per simulated second) after a 14-min preparation (measured 2026-12-20 on an AMD EPYC Zen 5)",
        include_str!("../../scenes/paper.toml"),
    ),
    (
        "sweep",
        "reduced cell of the friction sweep: half size, 60°, ~2900 particles, f_o = 0.0625 1/s, 8 s of shearing (half a turn); 11-14 min per 8-s branch on 2 cores (330-420 s per 4-s branch measured 2026-12-14 on an Intel Xeon), 49-s preparation",
        include_str!("../../scenes/sweep.toml"),
    ),
    (
        "box-demo",
        "2000 paper particles poured into a periodic box and sheared by a moving floor (0.5 s); about 25 s",
        include_str!("../../scenes/box-demo.toml"),
    ),
];

/// The default scene of `sim --out run.mcap`.
pub const DEFAULT_SCENE: &str = "demo";

/// The embedded scene `name`.
pub fn embedded(name: &str) -> Option<&'static str> {
    EMBEDDED.iter().find(|(n, _, _)| *n == name).map(|(_, _, t)| *t)
}

/// A built simulation with the numbers derived on the way.
#[derive(Debug)]
pub struct Built {
    pub sim: Simulation,
    pub derived: DerivedNumbers,
    pub skin: f64,
}

/// Loads the particles of `spec` and builds the simulation. Refuses a dt above the stability
/// limit unless `time.allow_unstable_dt` is set.
pub fn build(spec: &SceneSpec) -> Result<Built, ConfigError> {
    let file = spec.source.as_str();
    let invalid = |message: String| ConfigError::Invalid { file: file.to_owned(), message };
    let pbc = PeriodicBox::new(spec.domain_min, spec.domain_max, spec.periodic);
    let (particles, rng, walls, sector) = match &spec.split_bottom {
        Some(sb) => {
            let (particles, rng) = split_bottom::populate(sb, spec.density, file)?;
            (particles, rng, split_bottom::walls(sb, 0.0), split_bottom::sector(sb))
        }
        None => {
            let (particles, rng) = box_particles(spec, &pbc)?;
            (particles, rng, spec.walls.iter().map(Wall::from_spec).collect(), None)
        }
    };
    let free: Vec<usize> = (0..particles.len()).filter(|&i| particles.kind[i] == Kind::Free).collect();
    let radii: Vec<f64> = free.iter().map(|&i| particles.radius[i]).collect();
    let masses: Vec<f64> = free.iter().map(|&i| particles.mass[i]).collect();
    if radii.is_empty() {
        return Err(invalid("the scene has no free particles".into()));
    }
    let derived = derive(&radii, &masses, &spec.contact);
    let dt = match spec.time_step {
        TimeStep::Absolute(dt) => dt,
        TimeStep::FractionOfContactDuration(f) => match derived.contact_duration_min {
            Some(tc) => f * tc,
            None => return Err(invalid("`time.dt_over_tc` needs a contact duration, but the lightest pair is overdamped; give `time.dt` in seconds".into())),
        },
    };
    if dt > derived.dt_limit && !spec.allow_unstable_dt {
        return Err(ConfigError::Range {
            file: file.to_owned(),
            field: "time.dt".into(),
            value: format!("{dt:e} s"),
            allowed: format!(
                "must not exceed the stability limit {:e} s of the lightest pair (min of 2 sqrt(m_r/k) and 2 m_r/gamma); set `time.allow_unstable_dt = true` to override",
                derived.dt_limit
            ),
        });
    }
    let skin = spec.skin.unwrap_or(DEFAULT_SKIN_OVER_RADIUS_MAX * particles.radius_max());
    PairList::check_box(&pbc, particles.radius_max(), skin).map_err(|e| invalid(e.to_string()))?;
    if let (Some(sec), Some(sb)) = (&sector, &spec.split_bottom) {
        // A particle must never see a partner both directly and through a face.
        let reach = 2.0 * particles.radius_max() + skin;
        let chord = 2.0 * sb.r_inner * (0.5 * sec.theta).sin();
        if chord <= 2.0 * reach {
            return Err(ConfigError::Range {
                file: file.to_owned(),
                field: "split_bottom.sector_deg".into(),
                value: sb.sector_deg.to_string(),
                allowed: format!(
                    "the sector's chord at r_inner ({chord:.4e} m) must exceed twice the interaction range ({reach:.4e} m); widen the sector"
                ),
            });
        }
    }
    let mut sim = Simulation::new(particles, Law::from_params(&spec.contact), dt, spec.gravity, walls, pbc, skin);
    sim.sector = sector;
    sim.rng = rng;
    if spec.split_bottom.is_some() {
        sim.phase = "prepare".into();
    }
    check_initial_state(&mut sim, file)?;
    Ok(Built { sim, derived, skin })
}

/// Largest initial overlap accepted, as a fraction of the smaller radius (the blow-up limit).
pub const MAX_INITIAL_OVERLAP: f64 = 0.5;

/// Refuses particles whose centre lies behind a wall, and pairs that overlap by more than
/// `MAX_INITIAL_OVERLAP` of the smaller radius (small overlaps, as in a settled packing, are fine).
fn check_initial_state(sim: &mut Simulation, file: &str) -> Result<(), ConfigError> {
    let invalid = |message: String| ConfigError::Invalid { file: file.to_owned(), message };
    let p = &sim.particles;
    for (w, wall) in sim.walls.iter().enumerate() {
        if let crate::walls::Shape::Plane { point0, normal } = wall.shape {
            for i in 0..p.len() {
                if p.kind[i] == Kind::Free && (p.pos[i] - point0).dot(normal) <= 0.0 {
                    return Err(invalid(format!(
                        "particle {} at {:?} m lies behind wall {w} ({}): its centre must be on the side the normal points to",
                        p.id[i],
                        p.pos[i].to_array(),
                        wall.name
                    )));
                }
            }
        }
    }
    sim.rebuild_pairs();
    let p = &sim.particles;
    for k in 0..sim.pairs.len() {
        let (i, j) = (sim.pairs.i[k] as usize, sim.pairs.j[k] as usize);
        if sim.pairs.image[k] != 0 {
            continue;
        }
        let d = sim.pbc.min_image(p.pos[i] - p.pos[j]).length();
        let overlap = p.radius[i] + p.radius[j] - d;
        let ratio = overlap / p.radius[i].min(p.radius[j]);
        if ratio > MAX_INITIAL_OVERLAP {
            return Err(invalid(format!(
                "particles {} and {} overlap by {overlap:.3e} m ({ratio:.2} of the smaller radius; at most {MAX_INITIAL_OVERLAP} is accepted)",
                p.id[i], p.id[j]
            )));
        }
    }
    Ok(())
}

/// Particles of a box scene (file or lattice generation), checked against the periodic box.
fn box_particles(spec: &SceneSpec, pbc: &PeriodicBox) -> Result<(Particles, Rng), ConfigError> {
    let file = spec.source.as_str();
    let mut rng = Rng::seed_from(match &spec.particles {
        ParticleSource::Generate(g) => g.seed,
        _ => 0,
    });
    let rows = match &spec.particles {
        ParticleSource::File(path) => particle_file::read_particle_file(path)?,
        ParticleSource::Generate(g) => generate::generate(g, file, &mut rng)?,
        ParticleSource::Cell => {
            return Err(ConfigError::Invalid {
                file: file.to_owned(),
                message: "no particles: give `particles.file` or `particles.generate`".into(),
            });
        }
    };
    let mut particles = Particles::default();
    for (k, r) in rows.iter().enumerate() {
        for axis in 0..3 {
            if pbc.periodic[axis] && (r.pos[axis] < spec.domain_min[axis] || r.pos[axis] >= spec.domain_max[axis]) {
                return Err(ConfigError::Invalid {
                    file: file.to_owned(),
                    message: format!(
                        "particle {} (row {}) lies outside the periodic box along {} ({} not in [{}, {}))",
                        r.id.unwrap_or(k as u32),
                        k + 1,
                        ['x', 'y', 'z'][axis],
                        r.pos[axis],
                        spec.domain_min[axis],
                        spec.domain_max[axis]
                    ),
                });
            }
        }
        let kind = if r.fixed { Kind::Prescribed } else { Kind::Free };
        particles.push(r.id.unwrap_or(k as u32), r.pos, r.vel, r.omega, r.radius, spec.density, kind);
    }
    Ok((particles, rng))
}

/// Position-independent sanity numbers for `sim check`.
pub fn describe(spec: &SceneSpec, b: &Built) -> Vec<(String, String)> {
    let d = &b.derived;
    let mut out = vec![
        ("scene".into(), format!("{} ({})", spec.name, spec.source)),
        ("particles".into(), format!("{} ({} free)", b.sim.particles.len(), d.particles)),
        ("radius range [m]".into(), format!("{:.6e} .. {:.6e}", d.radius_min, d.radius_max)),
        ("mass range [kg]".into(), format!("{:.6e} .. {:.6e}", d.mass_min, d.mass_max)),
        ("size width 1-<a>^2/<a^2>".into(), format!("{:.5}", d.size_width)),
    ];
    match (d.contact_duration_min, d.restitution_min_pair) {
        (Some(tc), Some(e)) => {
            out.push(("contact duration t_c (lightest pair) [s]".into(), format!("{tc:.6e}")));
            out.push(("restitution e_n (lightest pair)".into(), format!("{e:.5}")));
            out.push(("t_c/dt".into(), format!("{:.2}", tc / b.sim.dt)));
        }
        _ => out.push(("contact duration".into(), "overdamped (no oscillation)".into())),
    }
    out.push(("dt [s]".into(), format!("{:.6e}", b.sim.dt)));
    out.push(("dt stability limit [s]".into(), format!("{:.6e}", d.dt_limit)));
    out.push(("steps to end".into(), format!("{}", (spec.end_time / b.sim.dt).round() as u64)));
    out.push(("Verlet skin [m]".into(), format!("{:.6e}", b.skin)));
    out.push(("walls".into(), format!("{}", b.sim.walls.len())));
    out.push(("periodic".into(), format!("x: {}, y: {}", spec.periodic[0], spec.periodic[1])));
    out.push((
        "contact law".into(),
        format!(
            "k_n {} N/m, k_t {} N/m, gamma_n {} kg/s, gamma_t {} kg/s, mu {}, no attraction {}",
            spec.contact.kn,
            spec.contact.kt,
            spec.contact.gamma_n,
            spec.contact.gamma_t,
            spec.contact.mu,
            spec.contact.no_attraction
        ),
    ));
    let g: DVec3 = spec.gravity;
    out.push(("gravity [m/s^2]".into(), format!("({}, {}, {})", g.x, g.y, g.z)));
    if let Some(sb) = &spec.split_bottom {
        let glued = b.sim.particles.kind.iter().filter(|k| matches!(k, Kind::Glued(_))).count();
        let h = split_bottom::fill_height(sb);
        out.push((
            "split-bottom cell [m]".into(),
            format!("R_i {}, R_s {}, R_o {}, sector {}°", sb.r_inner, sb.r_split, sb.r_outer, sb.sector_deg),
        ));
        out.push(("estimated fill height H [m]".into(), format!("{h:.4} (H/R_s = {:.2})", h / sb.r_split)));
        out.push((
            "glued particles".into(),
            format!("{glued} ({:.1} % of all)", 100.0 * glued as f64 / b.sim.particles.len() as f64),
        ));
        out.push((
            "rotation".into(),
            format!(
                "f_o = {} 1/s, Omega = {:.4} rad/s, rim speed at R_s {:.4} m/s",
                sb.rotation_hz,
                sb.omega(),
                sb.omega() * sb.r_split
            ),
        ));
        out.push((
            "protocol".into(),
            format!(
                "settle (mu = 0) until KE < {:e} x elastic (at most {} s), then mu = {} and {} s of shearing ({} steps)",
                sb.settle_ke_ratio,
                sb.settle_max,
                spec.contact.mu,
                sb.shear_time,
                (sb.shear_time / b.sim.dt).round() as u64
            ),
        ));
    }
    out
}
