//! Overlap-free insertion of generated particles on a jittered cubic lattice.

use glam::DVec3;

use crate::config::{ConfigError, GenerateSpec};
use crate::rng::Rng;
use crate::scene::particle_file::ParticleRow;

/// Places `spec.count` spheres with radii uniform in [radius_min, radius_max] on the sites of a
/// cubic lattice of spacing 2 radius_max (filled x fastest, then y, then z, from region_min),
/// each jittered inside its slack so no two overlap; velocities are Gaussian with standard
/// deviation `velocity_spread` per component. Reproducible for a given seed.
pub fn generate(spec: &GenerateSpec, file: &str, rng: &mut Rng) -> Result<Vec<ParticleRow>, ConfigError> {
    let spacing = 2.0 * spec.radius_max * 1.0001;
    let extent = spec.region_max - spec.region_min;
    let dims = [
        (extent.x / spacing).floor() as usize,
        (extent.y / spacing).floor() as usize,
        (extent.z / spacing).floor() as usize,
    ];
    // Saturating: tiny radii in a large region give more sites than usize holds.
    let sites = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
    if sites < spec.count {
        return Err(ConfigError::Range {
            file: file.to_owned(),
            field: "particles.generate.count".into(),
            value: spec.count.to_string(),
            allowed: format!(
                "the region holds at most {sites} particles of radius_max {} m on a lattice; enlarge region_min..region_max",
                spec.radius_max
            ),
        });
    }
    let mut rows = Vec::with_capacity(spec.count);
    for k in 0..spec.count {
        let (ix, iy, iz) = (k % dims[0], (k / dims[0]) % dims[1], k / dims[0].saturating_mul(dims[1]));
        let radius = rng.uniform_in(spec.radius_min, spec.radius_max);
        let slack = 0.5 * spacing - radius;
        let centre = spec.region_min + DVec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5) * spacing;
        let jitter =
            DVec3::new(rng.uniform_in(-slack, slack), rng.uniform_in(-slack, slack), rng.uniform_in(-slack, slack));
        let vel = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * spec.velocity_spread;
        rows.push(ParticleRow {
            id: Some(k as u32),
            pos: centre + jitter,
            radius,
            vel,
            omega: DVec3::ZERO,
            fixed: false,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (found by the scene fuzzer): the site count overflowed for tiny radii.
    #[test]
    fn lattice_site_count_does_not_overflow_for_tiny_radii() {
        let spec = GenerateSpec {
            count: 3,
            radius_min: 1e-30,
            radius_max: 1e-30,
            seed: 1,
            region_min: DVec3::ZERO,
            region_max: DVec3::splat(1.0),
            velocity_spread: 0.0,
        };
        let rows = generate(&spec, "t.toml", &mut Rng::seed_from(1)).unwrap();
        assert_eq!(rows.len(), 3);
    }
}
