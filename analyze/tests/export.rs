//! `analyze export` on a hand-written log: selections, columns with units, CSV and Parquet.

use std::fs::File;

use polars::prelude::*;
use shearcell_analyze::export::{Format, Selection, What, export};
use shearcell_proto::{LogWriter, v1};

fn write_log(path: &std::path::Path) {
    let mut w = LogWriter::create(path).unwrap();
    w.write_scene(&v1::Scene { name: "t".into(), ..Default::default() }).unwrap();
    for s in 0..5u64 {
        let t = s as f64 * 0.1;
        w.write_particles(&v1::ParticleStates {
            time_s: t,
            step: s * 10,
            id: vec![1, 2],
            position_m: vec![t, 0.0, 1.0, 2.0, 3.0, 4.0],
            velocity_m_per_s: vec![0.0; 6],
            angular_velocity_rad_per_s: vec![0.0; 6],
        })
        .unwrap();
        w.write_contacts(&v1::Contacts {
            time_s: t,
            step: s * 10,
            particle_i: vec![1],
            partner: vec![0],
            partner_kind: vec![v1::PartnerKind::Wall as i32],
            normal: vec![0.0, 0.0, 1.0],
            contact_point_m: vec![0.0; 3],
            branch_m: vec![0.0, 0.0, 1e-3],
            force_normal_n: vec![0.0, 0.0, s as f64],
            force_tangential_n: vec![0.0; 3],
            spring_m: vec![0.0; 3],
            overlap_m: vec![1e-6],
            sliding: vec![false],
        })
        .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn selection_parses_keywords_and_ranges() {
    assert_eq!("last".parse::<Selection>().unwrap(), Selection::Last);
    assert_eq!("0.1:0.3".parse::<Selection>().unwrap(), Selection::Range(0.1, 0.3));
    assert!("0.3:0.1".parse::<Selection>().is_err());
    assert!("sometimes".parse::<Selection>().unwrap_err().contains("expected first, last, all"));
}

#[test]
fn export_particles_range_to_csv() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("a.mcap");
    write_log(&log);
    let out = dir.path().join("p.csv");
    let s = export(&log, &out, What::Particles, Selection::Range(0.1, 0.3), Format::Csv).unwrap();
    assert_eq!((s.snapshots, s.rows), (3, 6));
    let df = CsvReadOptions::default().try_into_reader_with_file_path(Some(out)).unwrap().finish().unwrap();
    assert_eq!(df.height(), 6);
    let x = df.column("pos_x_m").unwrap().f64().unwrap();
    assert_eq!(x.get(0), Some(0.1));
    assert_eq!(x.get(1), Some(2.0));
}

#[test]
fn export_last_contacts_to_parquet() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("a.mcap");
    write_log(&log);
    let out = dir.path().join("c.parquet");
    let s = export(&log, &out, What::Contacts, Selection::Last, Format::Parquet).unwrap();
    assert_eq!((s.snapshots, s.rows), (1, 1));
    let df = ParquetReader::new(File::open(&out).unwrap()).finish().unwrap();
    assert_eq!(df.column("f_normal_z_N").unwrap().f64().unwrap().get(0), Some(4.0));
    assert_eq!(df.column("partner_kind").unwrap().str().unwrap().get(0), Some("wall"));
    assert_eq!(df.column("step").unwrap().u64().unwrap().get(0), Some(40));
}

#[test]
fn export_with_no_matching_snapshot_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("a.mcap");
    write_log(&log);
    let out = dir.path().join("none.csv");
    let e = export(&log, &out, What::Particles, Selection::Range(5.0, 6.0), Format::Csv).unwrap_err().to_string();
    assert!(e.contains("no /particles snapshot matches"), "{e}");
}
