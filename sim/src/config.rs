//! Scene files: versioned TOML in SI units, read in two stages.
//!
//! Stage 1 deserialises into raw structs with `deny_unknown_fields` (a typo is an error, never a
//! silent default). Stage 2 checks every value against its allowed range and resolves defaults,
//! producing a [`SceneSpec`]. Every error names the file, the field and the allowed range.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::Deserialize;

/// Scene-file format version understood by this build.
pub const SCENE_VERSION: u32 = 1;

/// Default k_t / k_n. The paper does not give k_t; 2/7 is the ratio for which normal and
/// tangential oscillations of a sphere have equal periods (and the LAMMPS peer input uses it).
pub const DEFAULT_KT_OVER_KN: f64 = 2.0 / 7.0;
/// Default γ_t / γ_n = 1/4 (paper §2.1).
pub const DEFAULT_GAMMA_T_OVER_GAMMA_N: f64 = 0.25;
/// Default dt / t_c(smallest pair) = 1/50 (design note §3).
pub const DEFAULT_DT_OVER_TC: f64 = 1.0 / 50.0;
/// Default Verlet skin as a fraction of the largest radius.
pub const DEFAULT_SKIN_OVER_RADIUS_MAX: f64 = 0.2;

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: {message}")]
    Syntax { file: String, message: String },
    #[error("{file}: field `{field}` = {value}: {allowed}")]
    Range { file: String, field: String, value: String, allowed: String },
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
    #[error("{file}, line {line}: {message}")]
    Csv { file: String, line: u64, message: String },
}

// ---------------------------------------------------------------------------------------------
// Stage 1: raw structs, exactly the file's shape.

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    pub version: u32,
    pub name: Option<String>,
    pub time: RawTime,
    #[serde(default)]
    pub output: RawOutput,
    pub material: RawMaterial,
    pub contact: RawContact,
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
    pub domain: Option<RawDomain>,
    #[serde(default)]
    pub neighbor: RawNeighbor,
    #[serde(default)]
    pub walls: Vec<RawWall>,
    pub particles: Option<RawParticles>,
    /// The split-bottom ring shear cell (paper §2.2); replaces `domain`, `walls`, `particles`.
    pub split_bottom: Option<RawSplitBottom>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSplitBottom {
    pub r_inner: Option<f64>,
    pub r_split: Option<f64>,
    pub r_outer: Option<f64>,
    pub sector_deg: Option<f64>,
    pub rotation_hz: Option<f64>,
    pub particles: u64,
    pub glued_fraction: Option<f64>,
    pub radius_min: Option<f64>,
    pub radius_max: Option<f64>,
    pub seed: Option<u64>,
    pub settle_ke_ratio: Option<f64>,
    pub settle_max: Option<f64>,
    pub settle_max_speed: Option<f64>,
    pub shear_time: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTime {
    /// Absolute time step [s].
    pub dt: Option<f64>,
    /// Time step as a fraction of the smallest contact duration.
    pub dt_over_tc: Option<f64>,
    /// End of the run [s] (for split-bottom scenes the protocol sets it).
    pub end: Option<f64>,
    /// Run even though dt exceeds the stability limit.
    #[serde(default)]
    pub allow_unstable_dt: bool,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    pub states_every: Option<f64>,
    pub contacts_every: Option<f64>,
    pub checkpoint_every: Option<f64>,
    pub diagnostics_every: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMaterial {
    pub density: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawContact {
    pub kn: f64,
    pub kt: Option<f64>,
    pub gamma_n: f64,
    pub gamma_t: Option<f64>,
    pub mu: f64,
    pub no_attraction: Option<bool>,
    /// Rolling resistance (off when absent).
    pub rolling: Option<RawResistance>,
    /// Torsion resistance (off when absent).
    pub torsion: Option<RawResistance>,
}

/// A spring-dashpot-slider on the relative rotation (rolling or torsion).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawResistance {
    /// Stiffness [N/m].
    pub k: f64,
    /// Viscosity [kg/s] (default 0).
    pub gamma: Option<f64>,
    /// Coulomb-like limit: |f| <= mu f_n.
    pub mu: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDomain {
    pub min: [f64; 3],
    pub max: [f64; 3],
    #[serde(default)]
    pub periodic: Vec<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNeighbor {
    pub skin: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWall {
    pub name: Option<String>,
    pub point: [f64; 3],
    pub normal: [f64; 3],
    pub velocity: Option<[f64; 3]>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParticles {
    /// CSV file, relative to the scene file.
    pub file: Option<String>,
    pub generate: Option<RawGenerate>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGenerate {
    pub count: u64,
    pub radius_min: f64,
    pub radius_max: f64,
    pub seed: u64,
    pub region_min: [f64; 3],
    pub region_max: [f64; 3],
    /// Standard deviation of each initial velocity component [m/s] (default 0).
    pub velocity_spread: Option<f64>,
}

// ---------------------------------------------------------------------------------------------
// Stage 2: the checked scene.

/// The contact law's parameters (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Normal stiffness k_n [N/m].
    pub kn: f64,
    /// Tangential stiffness k_t [N/m].
    pub kt: f64,
    /// Normal viscosity γ_n [kg/s].
    pub gamma_n: f64,
    /// Tangential viscosity γ_t [kg/s].
    pub gamma_t: f64,
    /// Coulomb coefficient μ_p [1].
    pub mu: f64,
    /// Clip the normal force at zero (no attractive dashpot force).
    pub no_attraction: bool,
    /// Rolling resistance (Luding 2008 eqs. 9–11), off by default as in the paper.
    pub rolling: Option<ResistanceParams>,
    /// Torsion resistance (Luding 2008 eqs. 12–14), off by default as in the paper.
    pub torsion: Option<ResistanceParams>,
}

/// Constants of a rolling or torsion spring-dashpot-slider (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResistanceParams {
    /// Stiffness [N/m].
    pub k: f64,
    /// Viscosity [kg/s].
    pub gamma: f64,
    /// Limit coefficient [1]: |f| <= mu f_n.
    pub mu: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStep {
    Absolute(f64),
    FractionOfContactDuration(f64),
}

#[derive(Debug, Clone, PartialEq)]
pub struct WallSpec {
    pub name: String,
    /// A point on the plane [m].
    pub point: DVec3,
    /// Unit normal pointing into the granular domain.
    pub normal: DVec3,
    /// Rigid velocity [m/s].
    pub velocity: DVec3,
}

#[derive(Debug, Clone, PartialEq)]
pub struct GenerateSpec {
    pub count: usize,
    pub radius_min: f64,
    pub radius_max: f64,
    pub seed: u64,
    pub region_min: DVec3,
    pub region_max: DVec3,
    pub velocity_spread: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ParticleSource {
    File(PathBuf),
    Generate(GenerateSpec),
    /// Inserted by the cell's own builder (split-bottom scenes).
    Cell,
}

/// Paper values (§2.1–2.2), the defaults of `[split_bottom]`.
pub mod paper {
    /// Inner cylinder radius R_i [m].
    pub const R_INNER: f64 = 0.0147;
    /// Split radius R_s [m].
    pub const R_SPLIT: f64 = 0.085;
    /// Outer cylinder radius R_o [m].
    pub const R_OUTER: f64 = 0.11;
    /// Sector opening angle [deg].
    pub const SECTOR_DEG: f64 = 90.0;
    /// Rotation rate f_o of the outer part [1/s].
    pub const ROTATION_HZ: f64 = 0.01;
    /// Glued particles as a fraction of all particles ("about 3 %").
    pub const GLUED_FRACTION: f64 = 0.03;
    /// Radii uniform in [a_min, a_max] with a_min/a_max = 1/2 and mean a0 = 1.1 mm [m].
    pub const RADIUS_MIN: f64 = 1.1e-3 * 2.0 / 3.0;
    pub const RADIUS_MAX: f64 = 1.1e-3 * 4.0 / 3.0;
}

/// Default end of the preparation: kinetic energy below this fraction of the elastic energy
/// stored in the contacts (the packing is then static to within its elastic vibrations).
pub const DEFAULT_SETTLE_KE_RATIO: f64 = 1e-3;
/// Default upper bound of the preparation [s].
pub const DEFAULT_SETTLE_MAX_S: f64 = 2.0;

/// The split-bottom cell (SI; angles in degrees as written).
#[derive(Debug, Clone, PartialEq)]
pub struct SplitBottomSpec {
    pub r_inner: f64,
    pub r_split: f64,
    pub r_outer: f64,
    pub sector_deg: f64,
    pub rotation_hz: f64,
    /// Free particles inserted.
    pub particles: usize,
    pub glued_fraction: f64,
    pub radius_min: f64,
    pub radius_max: f64,
    pub seed: u64,
    pub settle_ke_ratio: f64,
    pub settle_max: f64,
    /// Speed cap [m/s] of the free particles while the packing settles (`None`: no cap).
    pub settle_max_speed: Option<f64>,
    pub shear_time: f64,
}

impl SplitBottomSpec {
    /// Ω = 2π f_o [rad/s].
    pub fn omega(&self) -> f64 {
        std::f64::consts::TAU * self.rotation_hz
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputSpec {
    /// Intervals [s] of simulation time; 0 = off.
    pub states_every: f64,
    pub contacts_every: f64,
    pub checkpoint_every: f64,
    pub diagnostics_every: f64,
}

/// A checked scene, before its particles are loaded.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSpec {
    pub name: String,
    /// Where the scene came from (a path, or `preset:NAME`).
    pub source: String,
    /// The scene file verbatim.
    pub toml: String,
    pub time_step: TimeStep,
    pub end_time: f64,
    pub allow_unstable_dt: bool,
    pub output: OutputSpec,
    /// Particle density ρ [kg/m³].
    pub density: f64,
    pub contact: ContactParams,
    /// Gravity [m/s²].
    pub gravity: DVec3,
    pub domain_min: DVec3,
    pub domain_max: DVec3,
    pub periodic: [bool; 3],
    /// Verlet skin [m]; `None` = default fraction of the largest radius.
    pub skin: Option<f64>,
    pub walls: Vec<WallSpec>,
    pub particles: ParticleSource,
    pub split_bottom: Option<SplitBottomSpec>,
}

struct Checker<'a> {
    file: &'a str,
}

impl Checker<'_> {
    fn range(&self, field: &str, value: impl std::fmt::Display, allowed: &str) -> ConfigError {
        ConfigError::Range {
            file: self.file.to_owned(),
            field: field.to_owned(),
            value: value.to_string(),
            allowed: allowed.to_owned(),
        }
    }
    fn invalid(&self, message: String) -> ConfigError {
        ConfigError::Invalid { file: self.file.to_owned(), message }
    }
    fn positive(&self, field: &str, v: f64, unit: &str) -> Result<f64, ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.range(field, v, &format!("must be finite and > 0 [{unit}]")))
        }
    }
    fn non_negative(&self, field: &str, v: f64, unit: &str) -> Result<f64, ConfigError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.range(field, v, &format!("must be finite and >= 0 [{unit}]")))
        }
    }
    fn finite_vec(&self, field: &str, v: [f64; 3]) -> Result<DVec3, ConfigError> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(DVec3::from_array(v))
        } else {
            Err(self.range(field, format!("{v:?}"), "all components must be finite"))
        }
    }
}

/// Reads and checks a scene file. Relative particle-file paths are resolved against the scene
/// file's folder.
pub fn load_scene_file(path: &Path) -> Result<SceneSpec, ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { file: file.clone(), source })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_scene(&text, &file, &base)
}

/// Parses and checks scene text; `file` names it in errors, `base` resolves relative paths.
pub fn parse_scene(text: &str, file: &str, base: &Path) -> Result<SceneSpec, ConfigError> {
    if text.trim().is_empty() {
        return Err(ConfigError::Invalid { file: file.to_owned(), message: "empty scene file".into() });
    }
    let raw: RawScene = toml::from_str(text)
        .map_err(|e| ConfigError::Syntax { file: file.to_owned(), message: e.to_string().trim_end().to_owned() })?;
    check_scene(raw, text, file, base)
}

fn check_scene(raw: RawScene, text: &str, file: &str, base: &Path) -> Result<SceneSpec, ConfigError> {
    let c = Checker { file };
    if raw.version != SCENE_VERSION {
        return Err(c.range("version", raw.version, &format!("this build reads scene version {SCENE_VERSION}")));
    }
    let time_step = match (raw.time.dt, raw.time.dt_over_tc) {
        (Some(_), Some(_)) => {
            return Err(c.invalid("give either `time.dt` or `time.dt_over_tc`, not both".into()));
        }
        (Some(dt), None) => TimeStep::Absolute(c.positive("time.dt", dt, "s")?),
        (None, Some(f)) => {
            if !(f.is_finite() && f > 0.0 && f <= 1.0) {
                return Err(c.range("time.dt_over_tc", f, "must be in (0, 1]"));
            }
            TimeStep::FractionOfContactDuration(f)
        }
        (None, None) => TimeStep::FractionOfContactDuration(DEFAULT_DT_OVER_TC),
    };
    let split_bottom = raw.split_bottom.as_ref().map(|sb| check_split_bottom(&c, sb)).transpose()?;
    let end_time = match (&split_bottom, raw.time.end) {
        (Some(_), Some(_)) => {
            return Err(c.invalid(
                "`time.end` is set by the split-bottom protocol (settle_max + shear_time); remove it".into(),
            ));
        }
        (Some(sb), None) => sb.settle_max + sb.shear_time,
        (None, Some(end)) => c.non_negative("time.end", end, "s")?,
        (None, None) => return Err(c.invalid("missing field `time.end` (end of the run [s])".into())),
    };
    let opt = |field: &str, v: Option<f64>| -> Result<f64, ConfigError> {
        v.map_or(Ok(0.0), |v| c.non_negative(field, v, "s"))
    };
    let output = OutputSpec {
        states_every: opt("output.states_every", raw.output.states_every)?,
        contacts_every: opt("output.contacts_every", raw.output.contacts_every)?,
        checkpoint_every: opt("output.checkpoint_every", raw.output.checkpoint_every)?,
        diagnostics_every: opt("output.diagnostics_every", raw.output.diagnostics_every)?,
    };
    let density = c.positive("material.density", raw.material.density, "kg/m^3")?;
    let kn = c.positive("contact.kn", raw.contact.kn, "N/m")?;
    let kt = match raw.contact.kt {
        Some(kt) => c.non_negative("contact.kt", kt, "N/m")?,
        None => DEFAULT_KT_OVER_KN * kn,
    };
    let gamma_n = c.non_negative("contact.gamma_n", raw.contact.gamma_n, "kg/s")?;
    let gamma_t = match raw.contact.gamma_t {
        Some(g) => c.non_negative("contact.gamma_t", g, "kg/s")?,
        None => DEFAULT_GAMMA_T_OVER_GAMMA_N * gamma_n,
    };
    let mu = c.non_negative("contact.mu", raw.contact.mu, "1")?;
    if mu > 0.0 && kt == 0.0 {
        return Err(c.range("contact.kt", kt, "must be > 0 when contact.mu > 0 [N/m]"));
    }
    let resistance = |name: &str, r: &Option<RawResistance>| -> Result<Option<ResistanceParams>, ConfigError> {
        let Some(r) = r else { return Ok(None) };
        Ok(Some(ResistanceParams {
            k: c.positive(&format!("contact.{name}.k"), r.k, "N/m")?,
            gamma: r.gamma.map_or(Ok(0.0), |g| c.non_negative(&format!("contact.{name}.gamma"), g, "kg/s"))?,
            mu: c.positive(&format!("contact.{name}.mu"), r.mu, "1")?,
        }))
    };
    let contact = ContactParams {
        kn,
        kt,
        gamma_n,
        gamma_t,
        mu,
        no_attraction: raw.contact.no_attraction.unwrap_or(true),
        rolling: resistance("rolling", &raw.contact.rolling)?,
        torsion: resistance("torsion", &raw.contact.torsion)?,
    };
    let gravity = c.finite_vec("gravity", raw.gravity.unwrap_or([0.0, 0.0, -9.81]))?;
    if split_bottom.is_some() && (raw.domain.is_some() || raw.particles.is_some() || !raw.walls.is_empty()) {
        return Err(c.invalid("a `[split_bottom]` scene builds its own domain, walls and particles; remove `domain`, `walls` and `particles`".into()));
    }
    let domain = match (&raw.domain, &split_bottom) {
        (Some(d), _) => d.clone(),
        (None, Some(sb)) => RawDomain {
            min: [-sb.r_outer, -sb.r_outer, 0.0],
            max: [sb.r_outer, sb.r_outer, sb.r_outer],
            periodic: vec![],
        },
        (None, None) => return Err(c.invalid("missing table `domain` (or a `[split_bottom]` cell)".into())),
    };
    let domain_min = c.finite_vec("domain.min", domain.min)?;
    let domain_max = c.finite_vec("domain.max", domain.max)?;
    if !(domain_max.cmpgt(domain_min).all()) {
        return Err(c.range("domain.max", format!("{:?}", domain.max), "must exceed domain.min in every component"));
    }
    let mut periodic = [false; 3];
    for axis in &domain.periodic {
        match axis.as_str() {
            "x" => periodic[0] = true,
            "y" => periodic[1] = true,
            other => {
                return Err(c.range("domain.periodic", format!("\"{other}\""), "allowed entries: \"x\", \"y\""));
            }
        }
    }
    let skin = raw.neighbor.skin.map(|s| c.positive("neighbor.skin", s, "m")).transpose()?;
    let mut walls = Vec::new();
    for (k, w) in raw.walls.iter().enumerate() {
        let point = c.finite_vec(&format!("walls[{k}].point"), w.point)?;
        let normal = c.finite_vec(&format!("walls[{k}].normal"), w.normal)?;
        if normal.length() < 1e-12 {
            return Err(c.range(&format!("walls[{k}].normal"), format!("{:?}", w.normal), "must be a non-zero vector"));
        }
        let velocity = c.finite_vec(&format!("walls[{k}].velocity"), w.velocity.unwrap_or([0.0; 3]))?;
        walls.push(WallSpec {
            name: w.name.clone().unwrap_or_else(|| format!("wall{k}")),
            point,
            normal: normal.normalize(),
            velocity,
        });
    }
    let no_particles = RawParticles { file: None, generate: None };
    let raw_particles = raw.particles.as_ref().unwrap_or(&no_particles);
    let particles = match (&raw_particles.file, &raw_particles.generate) {
        (None, None) if split_bottom.is_some() => ParticleSource::Cell,
        (Some(_), Some(_)) | (None, None) => {
            return Err(
                c.invalid("`particles` needs exactly one of `file` (a CSV path) or `generate` (a table)".into())
            );
        }
        (Some(f), None) => ParticleSource::File(base.join(f)),
        (None, Some(g)) => {
            if g.count == 0 {
                return Err(c.range("particles.generate.count", g.count, "must be >= 1"));
            }
            let radius_min = c.positive("particles.generate.radius_min", g.radius_min, "m")?;
            let radius_max = c.positive("particles.generate.radius_max", g.radius_max, "m")?;
            if radius_max < radius_min {
                return Err(c.range("particles.generate.radius_max", radius_max, "must be >= radius_min [m]"));
            }
            let region_min = c.finite_vec("particles.generate.region_min", g.region_min)?;
            let region_max = c.finite_vec("particles.generate.region_max", g.region_max)?;
            if !(region_max.cmpgt(region_min).all()) {
                return Err(c.range(
                    "particles.generate.region_max",
                    format!("{:?}", g.region_max),
                    "must exceed region_min in every component",
                ));
            }
            let velocity_spread = g
                .velocity_spread
                .map_or(Ok(0.0), |v| c.non_negative("particles.generate.velocity_spread", v, "m/s"))?;
            ParticleSource::Generate(GenerateSpec {
                count: g.count as usize,
                radius_min,
                radius_max,
                seed: g.seed,
                region_min,
                region_max,
                velocity_spread,
            })
        }
    };
    Ok(SceneSpec {
        name: raw.name.unwrap_or_else(|| "unnamed".into()),
        source: file.to_owned(),
        toml: text.to_owned(),
        time_step,
        end_time,
        allow_unstable_dt: raw.time.allow_unstable_dt,
        output,
        density,
        contact,
        gravity,
        domain_min,
        domain_max,
        periodic,
        skin,
        walls,
        particles,
        split_bottom,
    })
}

fn check_split_bottom(c: &Checker<'_>, sb: &RawSplitBottom) -> Result<SplitBottomSpec, ConfigError> {
    let or = |v: Option<f64>, d: f64| v.unwrap_or(d);
    let r_inner = c.positive("split_bottom.r_inner", or(sb.r_inner, paper::R_INNER), "m")?;
    let r_split = c.positive("split_bottom.r_split", or(sb.r_split, paper::R_SPLIT), "m")?;
    let r_outer = c.positive("split_bottom.r_outer", or(sb.r_outer, paper::R_OUTER), "m")?;
    if !(r_inner < r_split && r_split < r_outer) {
        return Err(c.range(
            "split_bottom.r_split",
            r_split,
            &format!("must lie strictly between r_inner = {r_inner} m and r_outer = {r_outer} m"),
        ));
    }
    let sector_deg = or(sb.sector_deg, paper::SECTOR_DEG);
    if !(sector_deg > 0.0 && sector_deg <= 360.0) {
        return Err(c.range("split_bottom.sector_deg", sector_deg, "must be in (0, 360] degrees"));
    }
    let rotation_hz = c.non_negative("split_bottom.rotation_hz", or(sb.rotation_hz, paper::ROTATION_HZ), "1/s")?;
    if sb.particles == 0 {
        return Err(c.range("split_bottom.particles", sb.particles, "must be >= 1 (free particles to insert)"));
    }
    let glued_fraction = or(sb.glued_fraction, paper::GLUED_FRACTION);
    if !(0.0..0.5).contains(&glued_fraction) {
        return Err(c.range("split_bottom.glued_fraction", glued_fraction, "must be in [0, 0.5)"));
    }
    let radius_min = c.positive("split_bottom.radius_min", or(sb.radius_min, paper::RADIUS_MIN), "m")?;
    let radius_max = c.positive("split_bottom.radius_max", or(sb.radius_max, paper::RADIUS_MAX), "m")?;
    if radius_max < radius_min {
        return Err(c.range("split_bottom.radius_max", radius_max, "must be >= radius_min [m]"));
    }
    if r_outer - r_inner < 8.0 * radius_max {
        return Err(c.range(
            "split_bottom.r_outer",
            r_outer,
            "the gap r_outer - r_inner must hold at least 4 particle diameters",
        ));
    }
    let settle_ke_ratio = or(sb.settle_ke_ratio, DEFAULT_SETTLE_KE_RATIO);
    if !(settle_ke_ratio > 0.0 && settle_ke_ratio < 1.0) {
        return Err(c.range("split_bottom.settle_ke_ratio", settle_ke_ratio, "must be in (0, 1)"));
    }
    Ok(SplitBottomSpec {
        r_inner,
        r_split,
        r_outer,
        sector_deg,
        rotation_hz,
        particles: sb.particles as usize,
        glued_fraction,
        radius_min,
        radius_max,
        seed: sb.seed.unwrap_or(1),
        settle_ke_ratio,
        settle_max: c.positive("split_bottom.settle_max", or(sb.settle_max, DEFAULT_SETTLE_MAX_S), "s")?,
        settle_max_speed: sb
            .settle_max_speed
            .map(|v| c.positive("split_bottom.settle_max_speed", v, "m/s"))
            .transpose()?,
        shear_time: c.non_negative("split_bottom.shear_time", sb.shear_time, "s")?,
    })
}
