//! End to end: the demo cell prepared and sheared at two friction coefficients by the `sim`
//! binary, then the sweep table, the PDFs and the figures from its logs.

use std::path::{Path, PathBuf};
use std::process::Command;

use shearcell_analyze::analysis::Options;
use shearcell_analyze::figure_data::FigureData;
use shearcell_analyze::figures::{RunFigures, draw_all, draw_views};
use shearcell_analyze::{pdf, sweep, tables};

fn sim(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_sim")).args(args).arg("--quiet").output().unwrap();
    assert!(o.status.success(), "sim {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

/// A PNG of the expected size with drawn content: more than 3 % of its pixels not white, and
/// more than 20 distinct colours.
fn check_png(path: &Path, size: (u32, u32)) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    assert_eq!(img.dimensions(), size, "{}", path.display());
    let drawn = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    let frac = drawn as f64 / (size.0 * size.1) as f64;
    assert!(frac > 0.03 && colours.len() > 20, "{}: {frac:.3} drawn, {} colours", path.display(), colours.len());
}

#[test]
fn demo_logs_to_sweep_table_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    sim(&["--preset", "demo", "--prepare-only", "--out", &p("prepared.mcap")]);
    for mu in ["0", "0.5"] {
        let out = p(&format!("mu-{mu}.mcap"));
        let set_mu = format!("contact.mu={mu}");
        sim(&[
            "--from",
            &p("prepared.mcap"),
            "--set",
            &set_mu,
            "--set",
            "split_bottom.shear_time=0.3",
            "--set",
            "output.contacts_every=0.02",
            "--set",
            "output.states_every=0.02",
            "--out",
            &out,
        ]);
    }
    let logs = vec![dir.path().join("mu-0.5.mcap"), dir.path().join("mu-0.mcap")];
    // The band needs a few tenths of a second to form: average over the last 0.2 s.
    let t_shear = shearcell_analyze::analysis::index_run(&logs[..1]).unwrap().shear_start_s;
    let opts = Options { from_time_s: Some(t_shear + 0.1), ..Options::default() };
    let results = sweep::sweep(&logs, &opts).unwrap();
    assert_eq!(results.iter().map(|r| r.index.mu).collect::<Vec<_>>(), [0.0, 0.5]);
    let mut runs = Vec::new();
    for res in results {
        assert!(res.window.snapshots >= 8, "{} snapshots", res.window.snapshots);
        let pdfs = pdf::compute(&res, &opts, &[30.0]).unwrap();
        let mut row = sweep::sweep_row(&res);
        row.extend(pdf::summary(&pdfs, 0));
        runs.push(RunFigures { res, pdfs, row });
    }
    let rows: Vec<_> = runs.iter().map(|r| r.row.clone()).collect();
    let get = |k: usize, name: &str| rows[k].iter().find(|(n, _)| n == name).unwrap().1;
    for k in 0..2 {
        // A band was found and the band averages are physical numbers.
        assert!(get(k, "band_bins") >= 3.0, "row {k}: {} band bins", get(k, "band_bins"));
        let mu_macro = get(k, "mu_macro");
        assert!(mu_macro > 0.02 && mu_macro < 1.0, "row {k}: mu_macro {mu_macro}");
        assert!(get(k, "s_d_strong") > get(k, "s_d_weak"), "row {k}: the strong network carries more of s_D");
        let phi = get(k, "packing_fraction");
        assert!(phi > 0.5 && phi < 0.74, "row {k}: packing fraction {phi}");
        assert!(get(k, "coordination") > 2.0 && get(k, "f_v") > 0.3);
        assert!(get(k, "r_c_surface_m") > 0.02 && get(k, "r_c_surface_m") < 0.055);
        assert!(get(k, "mu_macro_se").is_finite() && get(k, "normal_all_count") > 1000.0);
    }
    // Friction raises the macroscopic friction.
    assert!(get(1, "mu_macro") > get(0, "mu_macro"), "{} vs {}", get(1, "mu_macro"), get(0, "mu_macro"));
    let mut df = tables::frame_of(&rows).unwrap();
    let [csv, parquet] = tables::write_both(&mut df, dir.path(), "sweep").unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 3, "header and two rows");
    assert!(text.starts_with("mu_p,dt_s,tc_over_dt,snapshots,") && std::fs::metadata(&parquet).unwrap().len() > 1000);
    let data: Vec<FigureData> = runs.iter().map(|r| FigureData::from_run(r).unwrap()).collect();
    let mut files = draw_all(&data, &dir.path().join("figures")).unwrap();
    files.extend(draw_views(&runs, &dir.path().join("figures")).unwrap());
    assert_eq!(files.len(), 2 * (9 + 2 * 2));
    for f in &files {
        let name = f.file_name().unwrap().to_str().unwrap();
        if name.ends_with(".png") {
            let size = if name.starts_with("fig7") || name.starts_with("fig8") {
                (1500, 960)
            } else if name.starts_with("band-map") {
                (900, 520)
            } else if name.starts_with("band-views") {
                (1400, 640)
            } else if name.starts_with("fig4") || name.starts_with("fig5") || name.starts_with("fig6") {
                (1100, 560)
            } else {
                (900, 640)
            };
            check_png(f, size);
        } else {
            let svg = std::fs::read_to_string(f).unwrap();
            assert!(svg.starts_with("<svg") && svg.contains("<text") && svg.len() > 5000, "{name}");
        }
    }
    analyze_run_mcap_pdf_as_typed(dir.path(), &dir.path().join("mu-0.5.mcap"));
    tables_match_the_committed_reference(dir.path(), t_shear + 0.1);
    figures_from_the_tables_are_the_figures_from_the_logs(dir.path(), t_shear + 0.1);
}

/// `analyze figures --tables` on each branch's analysis folder (fields, band and PDF tables and
/// its sweep row, as results/paper-cell/mu-*/ holds them) draws every figure that `analyze
/// figures` draws from the logs, the same to the byte (PNG and SVG), and leaves out the particle
/// views, which need a snapshot.
fn figures_from_the_tables_are_the_figures_from_the_logs(dir: &Path, from_time: f64) {
    let exe = Path::new(env!("CARGO_BIN_EXE_sim")).with_file_name(format!("analyze{}", std::env::consts::EXE_SUFFIX));
    let from = format!("{from_time}");
    let run = |args: &[&str]| {
        let o = Command::new(&exe).args(args).current_dir(dir).output().unwrap();
        assert!(o.status.success(), "analyze {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    for mu in ["0", "0.5"] {
        let (log, out) = (format!("mu-{mu}.mcap"), format!("tables-mu-{mu}"));
        run(&["fields", &log, "--pdf", "--from-time", &from, "--out", &out]);
        run(&["sweep", &log, "--from-time", &from, "--out", &format!("{out}/sweep")]);
    }
    run(&["figures", "mu-0.5.mcap", "mu-0.mcap", "--from-time", &from, "--out", "fig-logs"]);
    run(&["figures", "--tables", "tables-mu-0.5", "tables-mu-0", "--out", "fig-tables"]);
    let names = |sub: &str| {
        let mut v: Vec<String> = std::fs::read_dir(dir.join(sub))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let (from_logs, from_tables) = (names("fig-logs"), names("fig-tables"));
    let expected: Vec<String> = from_logs.iter().filter(|n| !n.starts_with("band-views")).cloned().collect();
    assert_eq!(from_tables, expected, "the figures from the tables are those from the logs but the views");
    assert_eq!(from_tables.len(), 2 * (9 + 2));
    for name in &from_tables {
        let read = |sub: &str| std::fs::read(dir.join(sub).join(name)).unwrap();
        assert!(read("fig-logs") == read("fig-tables"), "{name}: differs between logs and tables");
    }
    // A folder without its tables is named with the file it lacks.
    let o =
        Command::new(&exe).args(["figures", "--tables", "fig-logs", "--out", "x"]).current_dir(dir).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("fig-logs/fields.csv"), "{err}");
}

/// Where the reference tables of the demo branches live: written 2026-12-21 by the analysis whose
/// sums are polars aggregations (`analyze/src/aggregate.rs`). Against the tables before them
/// (hand-written sums, 992ca25), only the band fits' R_c, W and their block errors moved, by at
/// most 6.1e-9 relative, 15 numbers: the sums change at the last bit (summation order), and the
/// fits, stopped by their 1e-15 tolerance on the residual, fix their parameters to about its
/// square root. Every other number agreed to 1e-10. (Before that, libm's erf, nalgebra's eigen
/// decomposition and the levenberg-marquardt fit had moved the same numbers by up to 1.6e-8
/// against aa04fdf: results/analysis-numerics.md.)
fn reference_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/reference/demo")
}

/// Numbers of two CSV tables agree: the same header and rows, text cells equal, numbers equal to
/// 1e-10 relative, or to 1e-12 of the largest magnitude in their column, or for a standard error
/// in that of its quantity's column (rounding noise, such as the standard error of a mean that is
/// 1 by normalisation). Wall-clock columns (`*wall_s`) are not physics and are left out.
fn assert_same_numbers(name: &str, got: &str, want: &str) {
    let rows = |t: &str| t.lines().map(|l| l.split(',').map(str::to_owned).collect::<Vec<_>>()).collect::<Vec<_>>();
    let (g, w) = (rows(got), rows(want));
    assert_eq!(g.first(), w.first(), "{name}: header");
    assert_eq!(g.len(), w.len(), "{name}: rows");
    let ncol = w[0].len();
    let num = |x: &str| x.parse::<f64>().ok();
    let col_max: Vec<f64> = (0..ncol)
        .map(|c| w[1..].iter().filter_map(|r| num(&r[c])).filter(|x| x.is_finite()).fold(0.0f64, |m, x| m.max(x.abs())))
        .collect();
    // A standard error (`X_se`, `X_se_m`) is judged against the scale of its quantity X.
    let scale: Vec<f64> = (0..ncol)
        .map(|c| {
            let name = &w[0][c];
            let base = name.replacen("_se", "", 1);
            let b = if name.contains("_se") { w[0].iter().position(|h| *h == base) } else { None };
            b.map_or(col_max[c], |b| col_max[c].max(col_max[b]))
        })
        .collect();
    let mut off = Vec::new();
    for (k, (gr, wr)) in g.iter().zip(&w).enumerate().skip(1) {
        for c in (0..ncol).filter(|&c| !w[0][c].ends_with("wall_s")) {
            match (num(&gr[c]), num(&wr[c])) {
                (Some(a), Some(b)) if a.is_nan() && b.is_nan() => {}
                (Some(a), Some(b)) => {
                    let d = (a - b).abs();
                    if !(d <= 1e-10 * a.abs().max(b.abs()) || d <= 1e-12 * scale[c]) {
                        off.push(format!(
                            "row {k}, {}: {a} against {b} ({:.2e} relative)",
                            w[0][c],
                            d / a.abs().max(b.abs())
                        ));
                    }
                }
                _ => assert_eq!(gr[c], wr[c], "{name}: row {k}, column {}", w[0][c]),
            }
        }
    }
    assert!(off.is_empty(), "{name}: {} numbers differ from the reference:\n{}", off.len(), off.join("\n"));
}

/// The analysis of the demo branches (the sweep table, and the fields, band and PDF tables of
/// μ_p = 0.5) equals the committed reference to 1e-10: a change to the numerics shows here.
/// SHEARCELL_WRITE_REFERENCE=1 writes the reference instead.
fn tables_match_the_committed_reference(dir: &Path, from_time: f64) {
    let exe = Path::new(env!("CARGO_BIN_EXE_sim")).with_file_name(format!("analyze{}", std::env::consts::EXE_SUFFIX));
    let from = format!("{from_time}");
    let run = |args: &[&str]| {
        let o = Command::new(&exe).args(args).current_dir(dir).output().unwrap();
        assert!(o.status.success(), "analyze {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["sweep", "mu-0.5.mcap", "mu-0.mcap", "--from-time", &from, "--out", "ref-sweep"]);
    run(&["fields", "mu-0.5.mcap", "--pdf", "--from-time", &from, "--out", "ref-fields"]);
    // The same analysis twice gives the same bits (regression: polars' group sums once depended
    // on how a lazy projection had chunked its rows, which changed from process to process).
    run(&["fields", "mu-0.5.mcap", "--pdf", "--from-time", &from, "--out", "ref-fields-again"]);
    for f in ["fields.csv", "band.csv", "pdf.csv", "pdf-summary.csv"] {
        let read = |sub: &str| std::fs::read_to_string(dir.join(sub).join(f)).unwrap();
        assert!(read("ref-fields") == read("ref-fields-again"), "{f}: two runs of the same analysis differ");
    }
    let tables = [
        ("ref-sweep", "sweep.csv"),
        ("ref-fields", "fields.csv"),
        ("ref-fields", "band.csv"),
        ("ref-fields", "pdf.csv"),
        ("ref-fields", "pdf-summary.csv"),
    ];
    let reference = reference_dir();
    if std::env::var_os("SHEARCELL_WRITE_REFERENCE").is_some() {
        std::fs::create_dir_all(&reference).unwrap();
        for (sub, f) in tables {
            std::fs::copy(dir.join(sub).join(f), reference.join(f)).unwrap();
        }
        return;
    }
    let mut failed = Vec::new();
    for (sub, f) in tables {
        let got = std::fs::read_to_string(dir.join(sub).join(f)).unwrap();
        let want = std::fs::read_to_string(reference.join(f))
            .unwrap_or_else(|e| panic!("{}: {e}", reference.join(f).display()));
        if let Err(e) = std::panic::catch_unwind(|| assert_same_numbers(f, &got, &want)) {
            failed.push(e.downcast_ref::<String>().cloned().unwrap_or_default());
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// The product card's command, exactly as typed: `analyze run.mcap --pdf` in the folder of a
/// demo log. It writes the tables to `run.analysis/` and prints the run's result, which must be
/// the library's summary of the same analysis with the default options.
fn analyze_run_mcap_pdf_as_typed(dir: &Path, demo_log: &Path) {
    std::fs::copy(demo_log, dir.join("run.mcap")).unwrap();
    let exe = Path::new(env!("CARGO_BIN_EXE_sim")).with_file_name(format!("analyze{}", std::env::consts::EXE_SUFFIX));
    assert!(exe.exists(), "{} missing: the workspace's tests build it (`cargo test --workspace`)", exe.display());
    let o = Command::new(&exe).args(["run.mcap", "--pdf"]).current_dir(dir).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "analyze run.mcap --pdf: {stdout}{}", String::from_utf8_lossy(&o.stderr));
    for f in ["fields.csv", "fields.parquet", "band.csv", "pdf.csv", "pdf-summary.csv", "fields.txt"] {
        assert!(dir.join("run.analysis").join(f).exists(), "run.analysis/{f} missing");
    }
    for expect in [
        "window:",
        "R_c = ",
        "W = ",
        "mu_macro",
        "F_v",
        "F_dev",
        "coordination",
        "tail slope",
        "mean compressive",
        "difference",
    ] {
        assert!(stdout.contains(expect), "`{expect}` missing in:\n{stdout}");
    }
    let logs = vec![dir.join("run.mcap")];
    let opts = Options::default();
    let res = shearcell_analyze::analysis::analyze_run(&logs, &opts).unwrap();
    let pdfs = pdf::compute(&res, &opts, &[30.0, 20.0, 45.0]).unwrap();
    let expected = shearcell_analyze::summary::run_summary(&res, Some(&pdfs));
    assert!(stdout.starts_with(&expected), "printed:\n{stdout}\nexpected:\n{expected}");
    // And the numbers are physical: a band inside the cell, and mu_macro in (0, 1).
    let line = stdout.lines().find(|l| l.trim_start().starts_with("mu_macro")).unwrap();
    let mu: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!(mu > 0.02 && mu < 1.0, "{line}");
}
