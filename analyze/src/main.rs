//! `analyze`: reads shearcell logs and writes tables.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use shearcell_analyze::export::{Format, Selection, What, export};

use shearcell_proto::LONG_VERSION;

/// shearcell analysis: reads MCAP logs written by `sim` and writes tables (CSV, Parquet).
///
/// Examples:
///   analyze info run.mcap
///   analyze export run.mcap --what contacts --snapshots last --out contacts.parquet
#[derive(Debug, Parser)]
#[command(name = "analyze", version = LONG_VERSION, long_version = LONG_VERSION, verbatim_doc_comment)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum WhatArg {
    /// Particle states: id, position, velocity, angular velocity.
    Particles,
    /// Contacts: pair, normal, contact point, branch vector, forces, spring, overlap, sliding.
    Contacts,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum FormatArg {
    Csv,
    Parquet,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print what a log holds: scene, channels and message counts, time range, how it ended.
    Info {
        /// Log file (MCAP).
        log: PathBuf,
    },
    /// Write particle states or contacts of chosen snapshots to CSV or Parquet (one row per
    /// particle or contact and snapshot; vector columns split into _x, _y, _z with units).
    Export {
        /// Log file (MCAP).
        log: PathBuf,
        /// What to export.
        #[arg(long, value_enum, default_value = "particles")]
        what: WhatArg,
        /// Snapshots: first, last, all, or a time range T0:T1 in seconds (inclusive).
        #[arg(long, default_value = "last", value_parser = clap::value_parser!(Selection))]
        snapshots: Selection,
        /// Output file; the format follows its extension (.csv, .parquet) unless --format.
        #[arg(long)]
        out: PathBuf,
        /// Output format (overrides the extension).
        #[arg(long, value_enum)]
        format: Option<FormatArg>,
    },
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn real_main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Info { log } => {
            let i = shearcell_analyze::info::info(&log)?;
            if let Some(s) = &i.scene {
                println!(
                    "scene: {} (from {}), sim {} git {}",
                    s.name, s.scene_source, s.software_version, s.git_revision
                );
                println!(
                    "particles: {}, dt = {:e} s, end time {} s",
                    s.particles.as_ref().map_or(0, |p| p.id.len()),
                    s.dt_s,
                    s.end_time_s
                );
            }
            for (topic, n) in &i.counts {
                println!("{topic:<12} {n} messages");
            }
            if let (Some(a), Some(b)) = (i.first_time_s, i.last_time_s) {
                println!("time: {a} .. {b} s");
            }
            match (&i.stop, i.summary.complete, i.summary.truncated_at) {
                (Some(s), true, _) => println!(
                    "ended: {:?} {}",
                    shearcell_proto::v1::StopReason::try_from(s.reason).unwrap_or_default(),
                    s.detail
                ),
                (_, _, Some(at)) => {
                    println!("ended: file cut off at byte {at} (every complete chunk before it was read)")
                }
                _ => println!("ended: no stop event"),
            }
        }
        Command::Export { log, what, snapshots, out, format } => {
            let format = match format {
                Some(FormatArg::Csv) => Format::Csv,
                Some(FormatArg::Parquet) => Format::Parquet,
                None => Format::from_path(&out)?,
            };
            let what = match what {
                WhatArg::Particles => What::Particles,
                WhatArg::Contacts => What::Contacts,
            };
            let s = export(&log, &out, what, snapshots, format)?;
            eprintln!("analyze: wrote {} rows from {} snapshots to {}", s.rows, s.snapshots, out.display());
        }
    }
    Ok(())
}
