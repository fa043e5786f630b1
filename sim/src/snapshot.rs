//! Conversions between the engine state and the log messages.

use glam::DVec3;
use shearcell_proto::v1;

use crate::checks::DerivedNumbers;
use crate::config::SceneSpec;
use crate::contact::SpinSprings;
use crate::engine::Simulation;
use crate::rng::Rng;
use crate::state::Kind;
use crate::walls::{Motion, Shape, Wall, WallSprings};

fn vec3(v: DVec3) -> v1::Vec3 {
    v1::Vec3 { x: v.x, y: v.y, z: v.z }
}

fn pack(out: &mut Vec<f64>, v: DVec3) {
    out.extend_from_slice(&[v.x, v.y, v.z]);
}

fn packed(vs: &[DVec3]) -> Vec<f64> {
    let mut out = Vec::with_capacity(3 * vs.len());
    for v in vs {
        pack(&mut out, *v);
    }
    out
}

fn unpack(field: &str, xs: &[f64], n: usize) -> Result<Vec<DVec3>, String> {
    if xs.len() != 3 * n {
        return Err(format!("checkpoint field `{field}` has {} values, expected {}", xs.len(), 3 * n));
    }
    Ok(xs.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect())
}

/// The state digest of a checkpoint ([`crate::state::state_digest`]): equal to the digest of
/// the simulation it was taken of, whatever the storage order.
pub fn checkpoint_digest(ck: &v1::Checkpoint) -> Result<u64, String> {
    let n = ck.id.len();
    let pos = unpack("position_m", &ck.position_m, n)?;
    let vel = unpack("velocity_m_per_s", &ck.velocity_m_per_s, n)?;
    let omega = unpack("angular_velocity_rad_per_s", &ck.angular_velocity_rad_per_s, n)?;
    Ok(crate::state::state_digest(&ck.id, &pos, &vel, &omega))
}

fn wall_message(w: &Wall) -> v1::Wall {
    let mut m = v1::Wall { name: w.name.clone(), ..Default::default() };
    match w.shape {
        Shape::Plane { point0, normal } => {
            m.shape = v1::wall::Shape::Plane as i32;
            m.point_m = Some(vec3(point0));
            m.normal = Some(vec3(normal));
        }
        Shape::CylinderOutside { radius } => {
            m.shape = v1::wall::Shape::CylinderOutside as i32;
            m.radius_m = radius;
        }
        Shape::CylinderInside { radius } => {
            m.shape = v1::wall::Shape::CylinderInside as i32;
            m.radius_m = radius;
        }
    }
    match w.motion {
        Motion::Translate { velocity } => m.velocity_m_per_s = Some(vec3(velocity)),
        Motion::RotateZ { omega, r_min } => {
            m.omega_rad_per_s = omega;
            m.rotation_r_min_m = r_min;
        }
    }
    m
}

/// The git revision baked in at build time.
pub fn git_revision() -> &'static str {
    shearcell_proto::GIT_REVISION
}

/// The `Scene` message of a run.
pub fn scene_message(spec: &SceneSpec, sim: &Simulation, derived: &DerivedNumbers, skin: f64) -> v1::Scene {
    let p = &sim.particles;
    let c = &spec.contact;
    v1::Scene {
        format_version: shearcell_proto::FORMAT_VERSION,
        software_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: git_revision().into(),
        scene_toml: spec.toml.clone(),
        scene_source: spec.source.clone(),
        name: spec.name.clone(),
        dt_s: sim.dt,
        end_time_s: spec.end_time,
        gravity_m_per_s2: Some(vec3(sim.gravity)),
        density_kg_per_m3: spec.density,
        contact: Some(v1::ContactLaw {
            kn_n_per_m: c.kn,
            kt_n_per_m: c.kt,
            gamma_n_kg_per_s: c.gamma_n,
            gamma_t_kg_per_s: c.gamma_t,
            mu: sim.law.tangential.mu,
            no_attraction: c.no_attraction,
        }),
        domain: Some(v1::Domain {
            min_m: Some(vec3(spec.domain_min)),
            max_m: Some(vec3(spec.domain_max)),
            periodic_x: spec.periodic[0],
            periodic_y: spec.periodic[1],
        }),
        walls: sim.walls.iter().map(wall_message).collect(),
        output: Some(v1::OutputSchedule {
            states_every_s: spec.output.states_every,
            contacts_every_s: spec.output.contacts_every,
            checkpoint_every_s: spec.output.checkpoint_every,
            diagnostics_every_s: spec.output.diagnostics_every,
        }),
        derived: Some(v1::Derived {
            contact_duration_min_s: derived.contact_duration_min.unwrap_or(0.0),
            restitution_min_pair: derived.restitution_min_pair.unwrap_or(0.0),
            steps_per_contact: derived.contact_duration_min.map_or(0.0, |tc| tc / sim.dt),
            mass_min_kg: derived.mass_min,
            mass_max_kg: derived.mass_max,
            radius_min_m: derived.radius_min,
            radius_max_m: derived.radius_max,
            size_width: derived.size_width,
        }),
        particles: Some(v1::StaticParticles {
            id: p.id.clone(),
            radius_m: p.radius.clone(),
            mass_kg: p.mass.clone(),
            glued_to_wall: p.kind.iter().map(|k| if let Kind::Glued(w) = k { w + 1 } else { 0 }).collect(),
        }),
        skin_m: skin,
        parent_log: String::new(),
        parent_checkpoint_time_s: 0.0,
        split_bottom: spec.split_bottom.as_ref().map(|sb| v1::SplitBottom {
            r_inner_m: sb.r_inner,
            r_split_m: sb.r_split,
            r_outer_m: sb.r_outer,
            sector_deg: sb.sector_deg,
            rotation_hz: sb.rotation_hz,
            free_particles: sb.particles as u32,
            glued_particles: p.kind.iter().filter(|k| matches!(k, Kind::Glued(_))).count() as u32,
            settle_ke_ratio: sb.settle_ke_ratio,
            settle_max_s: sb.settle_max,
            shear_s: sb.shear_time,
            mu_shear: spec.contact.mu,
        }),
    }
}

/// Particle states in ascending id order (whatever the engine's storage order).
pub fn particle_states(sim: &Simulation) -> v1::ParticleStates {
    let p = &sim.particles;
    let mut by_id: Vec<u32> = (0..p.len() as u32).collect();
    by_id.sort_unstable_by_key(|&k| p.id[k as usize]);
    let gathered = |v: &[DVec3]| -> Vec<f64> {
        let mut out = Vec::with_capacity(3 * v.len());
        for &k in &by_id {
            pack(&mut out, v[k as usize]);
        }
        out
    };
    v1::ParticleStates {
        time_s: sim.time,
        step: sim.step,
        id: by_id.iter().map(|&k| p.id[k as usize]).collect(),
        position_m: gathered(&p.pos),
        velocity_m_per_s: gathered(&p.vel),
        angular_velocity_rad_per_s: gathered(&p.omega),
    }
}

/// All touching contacts of the last force evaluation.
pub fn contacts(sim: &Simulation) -> v1::Contacts {
    let p = &sim.particles;
    let mut c = v1::Contacts { time_s: sim.time, step: sim.step, ..Default::default() };
    // Without friction there are no springs: the field stays empty.
    let friction = sim.law.has_friction();
    let mut push = |i: usize,
                    partner: u32,
                    kind: v1::PartnerKind,
                    n: DVec3,
                    overlap: f64,
                    branch: DVec3,
                    fnv: DVec3,
                    ftv: DVec3,
                    spring: DVec3,
                    sliding: bool| {
        c.particle_i.push(p.id[i]);
        c.partner.push(partner);
        c.partner_kind.push(kind as i32);
        pack(&mut c.normal, n);
        pack(&mut c.contact_point_m, p.pos[i] - (p.radius[i] - 0.5 * overlap) * n);
        pack(&mut c.branch_m, branch);
        pack(&mut c.force_normal_n, fnv);
        pack(&mut c.force_tangential_n, ftv);
        if friction {
            pack(&mut c.spring_m, spring);
        }
        c.overlap_m.push(overlap);
        c.sliding.push(sliding);
    };
    let pairs = &sim.pairs;
    for k in 0..pairs.len() {
        let o = &sim.pair_view(k);
        if !o.touching {
            continue;
        }
        let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
        let x_j = match sim.sector {
            Some(sec) if o.image != 0 => sec.rotate(p.pos[j], o.image as i32),
            _ => p.pos[j],
        };
        let branch = sim.pbc.min_image(p.pos[i] - x_j);
        push(
            i,
            p.id[j],
            v1::PartnerKind::Particle,
            o.n,
            o.overlap,
            branch,
            o.f_normal,
            o.f_tangential,
            pairs.spring.get(k).copied().unwrap_or_default(),
            o.sliding,
        );
    }
    let stride = sim.wall_stride();
    for (i, w, o) in sim.wall_contacts() {
        let branch = (p.radius[i] - 0.5 * o.overlap) * o.n;
        let spring = sim.wall_springs[i * stride + w];
        push(i, w as u32, v1::PartnerKind::Wall, o.n, o.overlap, branch, o.f_normal, o.f_tangential, spring, o.sliding);
    }
    c
}

fn spring_message(particle_i: u32, partner: u32, partner_kind: u32, s: &WallSprings) -> v1::Spring {
    let (t, r, o) = (s.tangential, s.spin.rolling, s.spin.torsion);
    v1::Spring {
        particle_i,
        partner,
        partner_kind,
        x_m: t.x,
        y_m: t.y,
        z_m: t.z,
        rolling_x_m: r.x,
        rolling_y_m: r.y,
        rolling_z_m: r.z,
        torsion_x_m: o.x,
        torsion_y_m: o.y,
        torsion_z_m: o.z,
    }
}

/// The full state of `sim` (forces included) for a bit-identical resume.
pub fn checkpoint(sim: &Simulation) -> v1::Checkpoint {
    let p = &sim.particles;
    let mut springs = Vec::new();
    for k in 0..sim.pairs.len() {
        let spin = sim.pairs.spin.get(k).copied().unwrap_or_default();
        let s = WallSprings { tangential: sim.pairs.spring.get(k).copied().unwrap_or_default(), spin };
        if s != WallSprings::default() {
            springs.push(spring_message(p.id[sim.pairs.i[k] as usize], p.id[sim.pairs.j[k] as usize], 0, &s));
        }
    }
    let stride = sim.wall_stride();
    for i in 0..p.len() {
        for w in 0..sim.walls.len() {
            let k = i * stride + w;
            let s = WallSprings {
                tangential: sim.wall_springs[k],
                spin: sim.wall_spin.get(k).copied().unwrap_or_default(),
            };
            if s != WallSprings::default() {
                springs.push(spring_message(p.id[i], w as u32, 1, &s));
            }
        }
    }
    let mut wall_displacement_m = Vec::new();
    for w in &sim.walls {
        pack(&mut wall_displacement_m, w.displacement);
    }
    v1::Checkpoint {
        time_s: sim.time,
        step: sim.step,
        id: p.id.clone(),
        position_m: packed(&p.pos),
        velocity_m_per_s: packed(&p.vel),
        angular_velocity_rad_per_s: packed(&p.omega),
        force_n: packed(&p.force),
        torque_n_m: packed(&p.torque),
        springs,
        rng_state: sim.rng.state().to_vec(),
        wall_displacement_m,
        mu: sim.law.tangential.mu,
        wall_omega_rad_per_s: sim
            .walls
            .iter()
            .map(|w| match w.motion {
                Motion::RotateZ { omega, .. } => omega,
                Motion::Translate { .. } => 0.0,
            })
            .collect(),
        phase: sim.phase.clone(),
        phase_start_step: sim.phase_start_step,
        phase_elapsed_before_s: sim.phase_elapsed_before_s,
        audit_initial_energy_j: sim.audit.initial_energy,
        audit_work_gravity_j: sim.audit.work_gravity,
        audit_work_walls_j: sim.audit.work_walls,
        audit_dissipated_j: sim.audit.dissipated,
    }
}

/// Restores `sim` (built from the same scene) to the state of `ck`. The particle ids must match
/// the scene's in order.
pub fn restore(sim: &mut Simulation, ck: &v1::Checkpoint) -> Result<(), String> {
    let n = sim.particles.len();
    if ck.id != sim.particles.id {
        // The engine sorts its particles spatially from time to time: put the scene's particles
        // into the checkpoint's storage order (the order its sums were taken in).
        let slot_of: std::collections::HashMap<u32, u32> =
            sim.particles.id.iter().enumerate().map(|(k, &id)| (id, k as u32)).collect();
        let mismatch =
            || format!("checkpoint has {} particles whose ids do not match the scene's {} particles", ck.id.len(), n);
        if ck.id.len() != n {
            return Err(mismatch());
        }
        let mut seen = vec![false; n];
        let mut order = Vec::with_capacity(n);
        for id in &ck.id {
            let k = *slot_of.get(id).ok_or_else(mismatch)?;
            if std::mem::replace(&mut seen[k as usize], true) {
                return Err(format!("checkpoint lists particle id {id} twice"));
            }
            order.push(k);
        }
        sim.apply_order(&order);
    }
    let p = &mut sim.particles;
    p.pos = unpack("position_m", &ck.position_m, n)?;
    p.vel = unpack("velocity_m_per_s", &ck.velocity_m_per_s, n)?;
    p.omega = unpack("angular_velocity_rad_per_s", &ck.angular_velocity_rad_per_s, n)?;
    p.force = unpack("force_n", &ck.force_n, n)?;
    p.torque = unpack("torque_n_m", &ck.torque_n_m, n)?;
    let disp = unpack("wall_displacement_m", &ck.wall_displacement_m, sim.walls.len())?;
    for (w, d) in sim.walls.iter_mut().zip(disp) {
        w.displacement = d;
    }
    let rng: [u64; 4] =
        ck.rng_state.as_slice().try_into().map_err(|_| "checkpoint rng_state must hold 4 words".to_string())?;
    sim.rng = Rng::from_state(rng);
    sim.time = ck.time_s;
    sim.step = ck.step;
    sim.set_friction(ck.mu);
    // Ids -> slots.
    let slot: std::collections::HashMap<u32, u32> =
        sim.particles.id.iter().enumerate().map(|(k, &id)| (id, k as u32)).collect();
    let stride = sim.wall_stride();
    sim.wall_springs.iter_mut().for_each(|s| *s = DVec3::ZERO);
    sim.wall_spin.iter_mut().for_each(|s| *s = SpinSprings::default());
    let mut pair_springs = Vec::new();
    for s in &ck.springs {
        let i = *slot
            .get(&s.particle_i)
            .ok_or_else(|| format!("checkpoint spring names unknown particle {}", s.particle_i))?;
        let v = WallSprings {
            tangential: DVec3::new(s.x_m, s.y_m, s.z_m),
            spin: SpinSprings {
                rolling: DVec3::new(s.rolling_x_m, s.rolling_y_m, s.rolling_z_m),
                torsion: DVec3::new(s.torsion_x_m, s.torsion_y_m, s.torsion_z_m),
            },
        };
        if s.partner_kind == 1 {
            if s.partner as usize >= sim.walls.len() {
                return Err(format!("checkpoint spring names unknown wall {}", s.partner));
            }
            let k = i as usize * stride + s.partner as usize;
            sim.wall_springs[k] = v.tangential;
            if let Some(spin) = sim.wall_spin.get_mut(k) {
                *spin = v.spin;
            }
        } else {
            let j = *slot
                .get(&s.partner)
                .ok_or_else(|| format!("checkpoint spring names unknown particle {}", s.partner))?;
            pair_springs.push((i.min(j), i.max(j), v.tangential, v.spin));
        }
    }
    pair_springs.sort_by_key(|s| (s.0, s.1));
    if ck.wall_omega_rad_per_s.len() != sim.walls.len() {
        return Err(format!(
            "checkpoint has {} wall rotation rates for {} walls",
            ck.wall_omega_rad_per_s.len(),
            sim.walls.len()
        ));
    }
    for (w, &om) in sim.walls.iter_mut().zip(&ck.wall_omega_rad_per_s) {
        if let Motion::RotateZ { omega, .. } = &mut w.motion {
            *omega = om;
        }
    }
    sim.phase = ck.phase.clone();
    sim.phase_start_step = ck.phase_start_step;
    sim.phase_elapsed_before_s = ck.phase_elapsed_before_s;
    sim.audit = crate::engine::EnergyAudit {
        initial_energy: ck.audit_initial_energy_j,
        work_gravity: ck.audit_work_gravity_j,
        work_walls: ck.audit_work_walls_j,
        dissipated: ck.audit_dissipated_j,
        started: true,
    };
    sim.rebuild_pairs();
    sim.pairs.set_springs(&pair_springs);
    // The pair outputs of the last evaluation are not state; recomputing them would advance the
    // springs, so mark the stored forces valid and let the next step evaluate afresh.
    sim.set_forces_valid();
    Ok(())
}
