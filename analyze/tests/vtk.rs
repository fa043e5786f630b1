//! `analyze vtk` on synthetic logs with known particles and contacts: the files, their counts,
//! array names and values read back, the partner's image across a sector face, the series, the
//! walls, and what a box scene leaves out.

mod common;

use std::path::Path;

use common::{C, P, at, omega_drive};
use shearcell_analyze::export::Selection;
use shearcell_analyze::vtk::{ReadBack, VtkOptions, read_back, write_run};
use shearcell_proto::{LogWriter, v1};

const A: f64 = 1e-3;
const SNAPSHOTS: usize = 4;
/// Angular velocity of the rigid rotation of the free particles [rad/s] (ω/Ω = 0.4).
fn omega_p() -> f64 {
    0.4 * omega_drive()
}

fn vec3(x: f64, y: f64, z: f64) -> Option<v1::Vec3> {
    Some(v1::Vec3 { x, y, z })
}

/// Particles on a lattice in the sector (rigid rotation at ω_p), plus particle `near0` close to
/// the face φ = 0 and `near60` close to the face φ = 60° at the same r and z, so that they touch
/// across the periodic face.
fn particles() -> (Vec<P>, u32, u32) {
    let rs = common::centred(common::R_INNER, 0.008, 5, 1);
    let zs = common::centred(0.0, 0.004, 3, 1);
    let w = omega_p();
    let mut p = common::lattice(&rs, &zs, 6, A, |r, phi, _| common::azimuthal(w * r, phi));
    let (r, z) = (0.034, 0.006);
    // Half a gap of 1.8 a on either side of the face: the image distance is 1.8 a < 2 a.
    let dphi = 0.9 * A / r;
    let sector = common::SECTOR_DEG.to_radians();
    p.push(P { pos: at(r, dphi, z), vel: common::azimuthal(w * r, dphi), radius: A });
    p.push(P { pos: at(r, sector - dphi, z), vel: common::azimuthal(w * r, sector - dphi), radius: A });
    let n = p.len() as u32;
    (p, n - 2, n - 1)
}

/// Contact i–j with the partner at `pj` (its image if across a face) and normal force `f`.
fn pair(ps: &[P], i: u32, j: u32, pj: [f64; 3], f: f64, sliding: bool, out: &mut v1::Contacts) {
    let pi = ps[i as usize].pos;
    let branch: Vec<f64> = (0..3).map(|k| pi[k] - pj[k]).collect();
    let d = branch.iter().map(|x| x * x).sum::<f64>().sqrt();
    let normal: Vec<f64> = branch.iter().map(|x| x / d).collect();
    let overlap = ps[i as usize].radius + ps[j as usize].radius - d;
    let lever = ps[i as usize].radius - 0.5 * overlap;
    out.particle_i.push(i);
    out.partner.push(j);
    out.partner_kind.push(v1::PartnerKind::Particle as i32);
    out.contact_point_m.extend((0..3).map(|k| pi[k] - lever * normal[k]));
    out.force_normal_n.extend(normal.iter().map(|x| f * x));
    out.force_tangential_n.extend([0.0, 0.0, 0.1 * f]);
    out.normal.extend(&normal);
    out.branch_m.extend(&branch);
    out.overlap_m.push(overlap);
    out.sliding.push(sliding);
}

fn contact_list(ps: &[P], near0: u32, near60: u32, t: f64, step: u64) -> v1::Contacts {
    // A pair made to touch, a wall contact of particle 0 on the bottom, and the pair across the
    // face: particle near60 seen from near0 is its image rotated by −60°.
    let mut c = common::contacts(
        ps,
        &[C {
            i: 0,
            j: None,
            normal: [0.0, 0.0, 1.0],
            overlap: 1e-5,
            f_normal: [0.0, 0.0, 3.0],
            f_tangential: [0.5, 0.0, 0.0],
        }],
        t,
        step,
    );
    // Particle 1 lies next to 0 (see `write`), so this pair touches.
    pair(ps, 0, 1, ps[1].pos, 1.0, true, &mut c);
    pair(ps, near0, near60, image(ps[near60 as usize].pos), 2.0, false, &mut c);
    c
}

/// A position seen across the face φ = 0: rotated by −60°.
fn image(q: [f64; 3]) -> [f64; 3] {
    let theta = -common::SECTOR_DEG.to_radians();
    [q[0] * theta.cos() - q[1] * theta.sin(), q[0] * theta.sin() + q[1] * theta.cos(), q[2]]
}

/// Writes a split-bottom log: glued particle 2 on the outer cylinder, walls as `sim` writes
/// them, `SNAPSHOTS` particle and contact snapshots every 0.1 s after the rotation starts, and
/// flat diagnostics (the steady window is all of them).
fn write(path: &Path) -> (Vec<P>, u32, u32) {
    let (mut ps, near0, near60) = particles();
    ps[1].pos = [ps[0].pos[0] + 1.9 * A, ps[0].pos[1], ps[0].pos[2]];
    let mut scene = common::scene(&ps, 0.5);
    scene.particles.as_mut().unwrap().glued_to_wall[2] = 2;
    scene.walls = vec![
        v1::Wall {
            name: "inner cylinder".into(),
            shape: v1::wall::Shape::CylinderOutside as i32,
            radius_m: common::R_INNER,
            velocity_m_per_s: vec3(0.0, 0.0, 0.0),
            ..Default::default()
        },
        v1::Wall {
            name: "outer cylinder".into(),
            shape: v1::wall::Shape::CylinderInside as i32,
            radius_m: common::R_OUTER,
            ..Default::default()
        },
        v1::Wall {
            name: "split bottom".into(),
            shape: v1::wall::Shape::Plane as i32,
            point_m: vec3(0.0, 0.0, 0.0),
            normal: vec3(0.0, 0.0, 1.0),
            rotation_r_min_m: 0.5 * (common::R_INNER + common::R_OUTER),
            ..Default::default()
        },
    ];
    let mut w = LogWriter::create(path).unwrap();
    w.write_scene(&scene).unwrap();
    w.write_event(&v1::Event {
        time_s: 0.0,
        step: 0,
        kind: Some(v1::event::Kind::RotationStarted(v1::RotationStarted { omega_rad_per_s: omega_drive() })),
    })
    .unwrap();
    for s in 1..=SNAPSHOTS as u64 {
        let t = 0.1 * s as f64;
        w.write_event(&v1::Event {
            time_s: t,
            step: s * 100,
            kind: Some(v1::event::Kind::Diagnostics(v1::Diagnostics {
                kinetic_translational_j: 1.0,
                contacts: 3,
                ..Default::default()
            })),
        })
        .unwrap();
        let mut states = common::states(&ps, t, s * 100);
        states.angular_velocity_rad_per_s[5] = 7.0;
        w.write_particles(&states).unwrap();
        w.write_contacts(&contact_list(&ps, near0, near60, t, s * 100)).unwrap();
        w.flush().unwrap();
    }
    w.finish().unwrap();
    (ps, near0, near60)
}

fn read(dir: &Path, name: &str) -> ReadBack {
    read_back(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
}

fn values<'a>(r: &'a ReadBack, section: &str, name: &str) -> &'a [f64] {
    &r.array(section, name).unwrap_or_else(|| panic!("no {section}/{name}")).values
}

fn quiet(snapshots: Selection) -> VtkOptions {
    VtkOptions { snapshots, progress: false }
}

#[test]
fn split_bottom_run_as_vtk_files() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    let (ps, near0, near60) = write(&log);
    let out = dir.path().join("vtk");
    let s = write_run(std::slice::from_ref(&log), &out, &quiet(Selection::All)).unwrap();
    assert_eq!((s.particle_files, s.contact_files), (SNAPSHOTS, SNAPSHOTS));
    assert!(s.omega_over_omega && s.shear_rate, "notes: {:?}", s.notes);
    assert!(s.notes.is_empty(), "{:?}", s.notes);

    // The series: one entry per snapshot with the simulated time.
    let pvd = read(&out, "particles.pvd");
    assert_eq!(pvd.file_type, "Collection");
    assert_eq!(pvd.datasets.len(), SNAPSHOTS);
    for (k, d) in pvd.datasets.iter().enumerate() {
        assert_eq!(d["file"], format!("particles_{k:06}.vtu"));
        assert!((d["timestep"].parse::<f64>().unwrap() - 0.1 * (k + 1) as f64).abs() < 1e-12);
    }
    assert_eq!(read(&out, "contacts.pvd").datasets[3]["file"], "contacts_000003.vtu");

    // Particles: points, names, values.
    let p = read(&out, "particles_000003.vtu");
    let n = ps.len();
    assert_eq!(p.file_type, "UnstructuredGrid");
    assert_eq!((p.count("NumberOfPoints"), p.count("NumberOfCells")), (Some(n), Some(n)));
    assert_eq!(
        p.names("PointData"),
        ["radius_m", "id", "kind", "velocity_m_per_s", "omega_rad_per_s", "omega_over_Omega", "shear_rate_per_s"]
    );
    let pts = values(&p, "Points", "Points");
    assert_eq!(pts.len(), 3 * n);
    assert_eq!(&pts[3..6], &ps[1].pos);
    assert_eq!(values(&p, "PointData", "id"), (0..n).map(|k| k as f64).collect::<Vec<_>>());
    assert!(values(&p, "PointData", "radius_m").iter().all(|&a| a == A));
    let kind = values(&p, "PointData", "kind");
    assert_eq!((kind[2], kind.iter().sum::<f64>()), (1.0, 1.0), "only particle 2 is glued");
    assert_eq!(values(&p, "PointData", "omega_rad_per_s")[5], 7.0);
    assert_eq!(&values(&p, "PointData", "velocity_m_per_s")[9..12], &ps[3].vel);
    assert_eq!(p.array("PointData", "velocity_m_per_s").unwrap().components, 3);
    // ω/Ω of the rigid rotation.
    for (k, w) in values(&p, "PointData", "omega_over_Omega").iter().enumerate() {
        if k != 1 {
            assert!((w - 0.4).abs() < 1e-12, "particle {k}: {w}");
        }
    }
    assert_eq!(values(&p, "FieldData", "TimeValue"), [0.1 * SNAPSHOTS as f64]);
    // Shear rate: the bin's γ̇ of the fields analysis (the rigid rotation shears nothing).
    let res = shearcell_analyze::analysis::analyze_run(std::slice::from_ref(&log), &Default::default()).unwrap();
    for (k, g) in values(&p, "PointData", "shear_rate_per_s").iter().enumerate() {
        let q = ps[k].pos;
        let want = res.grid.index(q[0].hypot(q[1]), q[2]).map_or(f64::NAN, |b| res.fields[b].gamma_dot_per_s);
        assert!(g == &want || (g.is_nan() && want.is_nan()), "particle {k}: {g} vs {want}");
    }

    // Contacts: lines, forces, f*, sliding; the image across the face.
    let c = read(&out, "contacts_000003.vtu");
    assert_eq!((c.count("NumberOfPoints"), c.count("NumberOfCells")), (Some(6), Some(3)));
    assert_eq!(c.names("CellData"), ["f_n_N", "f_t_N", "f_star", "sliding", "wall", "particle_i", "partner"]);
    assert_eq!(values(&c, "Cells", "types"), [3.0; 3]);
    let f_n = values(&c, "CellData", "f_n_N");
    assert!((f_n[0] - 3.0).abs() < 1e-12 && (f_n[1] - 1.0).abs() < 1e-12 && (f_n[2] - 2.0).abs() < 1e-12);
    assert!((values(&c, "CellData", "f_t_N")[0] - 0.5).abs() < 1e-12);
    let f_star = values(&c, "CellData", "f_star");
    assert!((f_star[0] - 1.5).abs() < 1e-12 && (f_star[1] - 0.5).abs() < 1e-12 && (f_star[2] - 1.0).abs() < 1e-12);
    assert_eq!(values(&c, "CellData", "sliding"), [0.0, 1.0, 0.0]);
    assert_eq!(values(&c, "CellData", "wall"), [1.0, 0.0, 0.0]);
    assert_eq!(values(&c, "CellData", "particle_i"), [0.0, 0.0, near0 as f64]);
    assert_eq!(values(&c, "CellData", "partner")[1..], [1.0, near60 as f64]);
    let lp = values(&c, "Points", "Points");
    let end = |k: usize| [lp[3 * k], lp[3 * k + 1], lp[3 * k + 2]];
    let dist =
        |a: [f64; 3], b: [f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let close = |a: [f64; 3], b: [f64; 3]| dist(a, b) < 1e-15;
    // The wall contact: from the centre of 0 down to its contact point on the bottom.
    assert!(close(end(0), ps[0].pos));
    assert!((dist(end(0), end(1)) - (A - 0.5e-5)).abs() < 1e-15);
    // The pair: centre to centre.
    assert!(close(end(2), ps[0].pos) && close(end(3), ps[1].pos));
    // Across the face: from near0 to the image of near60 (about 1.8 a away), not across the
    // sector to near60 itself.
    assert!(close(end(4), ps[near0 as usize].pos));
    assert!(close(end(5), image(ps[near60 as usize].pos)));
    assert!((dist(end(4), end(5)) - 1.8 * A).abs() < 1e-3 * A, "{}", dist(end(4), end(5)));
    assert!(dist(end(5), ps[near60 as usize].pos) > 0.02);

    // Walls: cylinders over the sector and the split bottom, rotating parts marked.
    let w = read(&out, "walls.vtp");
    assert_eq!(w.file_type, "PolyData");
    assert_eq!(w.count("NumberOfPolys"), Some(48));
    assert_eq!(s.wall_facets, 48);
    assert_eq!(w.names("CellData"), ["rotating", "wall"]);
    let rotating = values(&w, "CellData", "rotating");
    let wall = values(&w, "CellData", "wall");
    let rot = |k: f64| rotating.iter().zip(wall).filter(|(_, w)| **w == k).map(|(r, _)| *r).sum::<f64>();
    assert_eq!((rot(0.0), rot(1.0), rot(2.0)), (0.0, 12.0, 12.0), "inner static, outer rotating, bottom split");
    // The cylinders reach the top of the bed in the first snapshot.
    let top = ps.iter().map(|p| p.pos[2] + p.radius).fold(0.0, f64::max);
    let z_max = values(&w, "Points", "Points").chunks(3).map(|p| p[2]).fold(0.0, f64::max);
    assert!((z_max - top).abs() < 1e-15);
}

#[test]
fn selections_pick_snapshots_of_each_channel() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    write(&log);
    for (sel, want, first_time) in
        [(Selection::First, 1, 0.1), (Selection::Last, 1, 0.4), (Selection::Range(0.2, 0.3), 2, 0.2)]
    {
        let out = dir.path().join(format!("{sel:?}"));
        let s = write_run(std::slice::from_ref(&log), &out, &quiet(sel)).unwrap();
        assert_eq!((s.particle_files, s.contact_files), (want, want), "{sel:?}");
        let pvd = read(&out, "contacts.pvd");
        assert_eq!(pvd.datasets.len(), want);
        assert!((pvd.datasets[0]["timestep"].parse::<f64>().unwrap() - first_time).abs() < 1e-12);
        assert!(out.join("contacts_000000.vtu").exists() && !out.join(format!("contacts_{want:06}.vtu")).exists());
    }
    let none = write_run(std::slice::from_ref(&log), &dir.path().join("none"), &quiet(Selection::Range(5.0, 6.0)));
    assert!(none.unwrap_err().to_string().contains("no particle or contact snapshot matches"));
}

/// A box scene from a particle file with one fixed particle: kind 2, a rectangle for the floor,
/// and no ω/Ω or shear rate (said in the notes).
#[test]
fn box_scene_with_a_fixed_particle() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("p.csv"), "id,x,y,z,radius,fixed\n4,0.1,0.1,0.1,0.01,0\n9,0.2,0.1,0.1,0.01,1\n")
        .unwrap();
    let scene = v1::Scene {
        name: "box".into(),
        scene_toml: "version = 1\n[particles]\nfile = \"p.csv\"\n".into(),
        scene_source: dir.path().join("box.toml").display().to_string(),
        domain: Some(v1::Domain { min_m: vec3(0.0, 0.0, 0.0), max_m: vec3(0.3, 0.2, 0.4), ..Default::default() }),
        walls: vec![v1::Wall {
            name: "floor".into(),
            shape: v1::wall::Shape::Plane as i32,
            point_m: vec3(0.0, 0.0, 0.0),
            normal: vec3(0.0, 0.0, 1.0),
            velocity_m_per_s: vec3(0.0, 0.0, 0.0),
            ..Default::default()
        }],
        particles: Some(v1::StaticParticles {
            id: vec![4, 9],
            radius_m: vec![0.01, 0.01],
            mass_kg: vec![1.0, 1.0],
            glued_to_wall: vec![0, 0],
        }),
        ..Default::default()
    };
    let log = dir.path().join("box.mcap");
    let mut w = LogWriter::create(&log).unwrap();
    w.write_scene(&scene).unwrap();
    w.write_particles(&v1::ParticleStates {
        time_s: 0.0,
        step: 0,
        id: vec![4, 9],
        position_m: vec![0.1, 0.1, 0.1, 0.2, 0.1, 0.1],
        velocity_m_per_s: vec![0.0; 6],
        angular_velocity_rad_per_s: vec![0.0; 6],
    })
    .unwrap();
    w.write_contacts(&v1::Contacts::default()).unwrap();
    w.finish().unwrap();
    let out = dir.path().join("vtk");
    let s = write_run(std::slice::from_ref(&log), &out, &quiet(Selection::All)).unwrap();
    assert!(!s.omega_over_omega && !s.shear_rate);
    let notes = s.notes.join("\n");
    assert!(notes.contains("omega_over_Omega left out: the scene has no split bottom"), "{notes}");
    assert!(notes.contains("shear_rate_per_s left out"), "{notes}");
    let p = read(&out, "particles_000000.vtu");
    assert_eq!(p.names("PointData"), ["radius_m", "id", "kind", "velocity_m_per_s", "omega_rad_per_s"]);
    assert_eq!(values(&p, "PointData", "kind"), [0.0, 2.0]);
    // An empty contact snapshot is a valid file with no cells.
    let c = read(&out, "contacts_000000.vtu");
    assert_eq!((c.count("NumberOfPoints"), c.count("NumberOfCells")), (Some(0), Some(0)));
    assert!(values(&c, "CellData", "f_star").is_empty());
    // The floor: one rectangle over the domain's x-y extent at z = 0.
    let walls = read(&out, "walls.vtp");
    assert_eq!(walls.count("NumberOfPolys"), Some(1));
    let pts = values(&walls, "Points", "Points");
    let xs: Vec<f64> = pts.chunks(3).map(|p| p[0]).collect();
    assert!(pts.chunks(3).all(|p| p[2] == 0.0));
    assert!((xs.iter().copied().fold(f64::MIN, f64::max) - 0.3).abs() < 1e-12);
    assert!(xs.iter().copied().fold(f64::MAX, f64::min).abs() < 1e-12);
}
