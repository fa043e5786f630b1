//! Log → polars frames, one snapshot at a time (memory bounded by one snapshot).

use polars::prelude::*;
use shearcell_proto::v1;

fn split3(name: &str, packed: &[f64]) -> [Column; 3] {
    let mut cols: [Vec<f64>; 3] = Default::default();
    for c in packed.chunks_exact(3) {
        for k in 0..3 {
            cols[k].push(c[k]);
        }
    }
    let [x, y, z] = cols;
    [
        Column::new(format!("{name}_x").into(), x),
        Column::new(format!("{name}_y").into(), y),
        Column::new(format!("{name}_z").into(), z),
    ]
}

fn check_len(what: &str, packed: &[f64], n: usize) -> PolarsResult<()> {
    if packed.len() != 3 * n {
        polars_bail!(ComputeError: "{what}: {} values for {n} rows (expected {})", packed.len(), 3 * n);
    }
    Ok(())
}

/// One particle snapshot as a frame: `time_s, step, id, pos_*_m, vel_*_m_per_s, omega_*_rad_per_s`.
pub fn particles_frame(s: &v1::ParticleStates) -> PolarsResult<DataFrame> {
    let n = s.id.len();
    check_len("position_m", &s.position_m, n)?;
    check_len("velocity_m_per_s", &s.velocity_m_per_s, n)?;
    check_len("angular_velocity_rad_per_s", &s.angular_velocity_rad_per_s, n)?;
    let mut cols = vec![
        Column::new("time_s".into(), vec![s.time_s; n]),
        Column::new("step".into(), vec![s.step; n]),
        Column::new("id".into(), s.id.clone()),
    ];
    for (name, packed) in
        [("pos", &s.position_m), ("vel", &s.velocity_m_per_s), ("omega", &s.angular_velocity_rad_per_s)]
    {
        cols.extend(split3(name, packed));
    }
    rename_units(DataFrame::new(n, cols)?, &[("pos", "m"), ("vel", "m_per_s"), ("omega", "rad_per_s")])
}

/// One contact snapshot as a frame: pair, normal, contact point, branch, forces, spring,
/// overlap, sliding.
pub fn contacts_frame(c: &v1::Contacts) -> PolarsResult<DataFrame> {
    let n = c.particle_i.len();
    let kind: Vec<&str> =
        c.partner_kind.iter().map(|&k| if k == v1::PartnerKind::Wall as i32 { "wall" } else { "particle" }).collect();
    let mut cols = vec![
        Column::new("time_s".into(), vec![c.time_s; n]),
        Column::new("step".into(), vec![c.step; n]),
        Column::new("particle_i".into(), c.particle_i.clone()),
        Column::new("partner".into(), c.partner.clone()),
        Column::new("partner_kind".into(), kind),
    ];
    let vectors: [(&str, &Vec<f64>); 6] = [
        ("normal", &c.normal),
        ("contact_point", &c.contact_point_m),
        ("branch", &c.branch_m),
        ("f_normal", &c.force_normal_n),
        ("f_tangential", &c.force_tangential_n),
        ("spring", &c.spring_m),
    ];
    // A log written without friction carries no springs; they are zero.
    let zeros = vec![0.0; 3 * n];
    for (name, packed) in &vectors {
        let packed: &Vec<f64> = if *name == "spring" && packed.is_empty() { &zeros } else { packed };
        check_len(name, packed, n)?;
        cols.extend(split3(name, packed));
    }
    cols.push(Column::new("overlap_m".into(), c.overlap_m.clone()));
    cols.push(Column::new("sliding".into(), c.sliding.clone()));
    rename_units(
        DataFrame::new(n, cols)?,
        &[("contact_point", "m"), ("branch", "m"), ("f_normal", "N"), ("f_tangential", "N"), ("spring", "m")],
    )
}

/// Appends the unit to the split vector columns: `pos_x` → `pos_x_m`.
fn rename_units(mut df: DataFrame, units: &[(&str, &str)]) -> PolarsResult<DataFrame> {
    for (name, unit) in units {
        for axis in ["x", "y", "z"] {
            let old = format!("{name}_{axis}");
            df.rename(&old, format!("{old}_{unit}").into())?;
        }
    }
    Ok(df)
}
