//! `analyze export`: particle states or contacts of chosen snapshots to CSV or Parquet.

use std::fs::File;
use std::path::Path;

use anyhow::{Context, bail};
use polars::prelude::*;
use shearcell_proto::{LogReader, Topic, v1};

use crate::load::{contacts_frame, particles_frame};

/// Which snapshots to export.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Selection {
    First,
    Last,
    All,
    /// Simulation-time window [s], inclusive.
    Range(f64, f64),
}

impl std::str::FromStr for Selection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "first" => Ok(Self::First),
            "last" => Ok(Self::Last),
            "all" => Ok(Self::All),
            _ => {
                let bad = || format!("`{s}`: expected first, last, all, or a time range T0:T1 in seconds");
                let (a, b) = s.split_once(':').ok_or_else(bad)?;
                let (a, b): (f64, f64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
                if !(a.is_finite() && b.is_finite() && a <= b) {
                    return Err(format!("`{s}`: the range needs finite T0 <= T1"));
                }
                Ok(Self::Range(a, b))
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum What {
    Particles,
    Contacts,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Csv,
    Parquet,
}

impl Format {
    /// From the output file's extension.
    pub fn from_path(path: &Path) -> anyhow::Result<Self> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => Ok(Self::Csv),
            Some("parquet") => Ok(Self::Parquet),
            _ => bail!("{}: cannot tell the format; use a .csv or .parquet extension or --format", path.display()),
        }
    }
}

enum Batched {
    Csv(Box<polars::io::csv::write::BatchedWriter<File>>),
    Parquet(Box<polars::io::parquet::write::BatchedWriter<File>>),
}

/// A CSV or Parquet file written one frame at a time, created at the first frame with its
/// schema (so nothing is created when there is nothing to write).
pub struct BatchedFile {
    path: std::path::PathBuf,
    format: Format,
    writer: Option<Batched>,
}

impl std::fmt::Debug for BatchedFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BatchedFile").field("path", &self.path).field("open", &self.writer.is_some()).finish()
    }
}

impl BatchedFile {
    pub fn new(path: &Path, format: Format) -> Self {
        Self { path: path.to_owned(), format, writer: None }
    }

    pub fn write(&mut self, df: &DataFrame) -> anyhow::Result<()> {
        if self.writer.is_none() {
            let file = File::create(&self.path).with_context(|| format!("cannot create {}", self.path.display()))?;
            let schema = df.schema();
            self.writer = Some(match self.format {
                Format::Csv => Batched::Csv(Box::new(CsvWriter::new(file).batched(schema)?)),
                Format::Parquet => Batched::Parquet(Box::new(ParquetWriter::new(file).batched(schema)?)),
            });
        }
        match self.writer.as_mut().expect("created above") {
            Batched::Csv(w) => w.write_batch(df)?,
            Batched::Parquet(w) => w.write_batch(df)?,
        }
        Ok(())
    }

    /// Closes the file; false when no frame was written (and no file created).
    pub fn finish(self) -> anyhow::Result<bool> {
        match self.writer {
            None => Ok(false),
            Some(Batched::Csv(mut w)) => {
                w.finish()?;
                Ok(true)
            }
            Some(Batched::Parquet(w)) => {
                w.finish()?;
                Ok(true)
            }
        }
    }
}

/// What an export wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExportSummary {
    pub snapshots: usize,
    pub rows: usize,
}

fn frame(reader: &LogReader, what: What, m: &shearcell_proto::LogMessage) -> anyhow::Result<(f64, DataFrame)> {
    Ok(match what {
        What::Particles => {
            let s: v1::ParticleStates = reader.decode(m)?;
            (s.time_s, particles_frame(&s)?)
        }
        What::Contacts => {
            let c: v1::Contacts = reader.decode(m)?;
            (c.time_s, contacts_frame(&c)?)
        }
    })
}

/// Streams the selected snapshots of `log` into `out`, one batch per snapshot.
pub fn export(
    log: &Path,
    out: &Path,
    what: What,
    selection: Selection,
    format: Format,
) -> anyhow::Result<ExportSummary> {
    let topic = match what {
        What::Particles => Topic::Particles,
        What::Contacts => Topic::Contacts,
    };
    let mut reader = LogReader::open(log)?.with_topics(&[topic]);
    let mut file = BatchedFile::new(out, format);
    let mut summary = ExportSummary { snapshots: 0, rows: 0 };
    let mut last: Option<DataFrame> = None;
    while let Some(m) = reader.next_message()? {
        let (time, df) = frame(&reader, what, &m)?;
        let take = match selection {
            Selection::First | Selection::All => true,
            // Inclusive to the log's 1 ns time resolution, so 0.3 matches 3 × 0.1.
            Selection::Range(a, b) => time >= a - 1e-9 && time <= b + 1e-9,
            Selection::Last => {
                last = Some(df);
                continue;
            }
        };
        if take {
            summary.snapshots += 1;
            summary.rows += df.height();
            file.write(&df)?;
        }
        if selection == Selection::First {
            break;
        }
    }
    if let Some(df) = last {
        summary.snapshots = 1;
        summary.rows = df.height();
        file.write(&df)?;
    }
    if !file.finish()? {
        bail!("{}: no {} snapshot matches the selection", log.display(), topic.name());
    }
    Ok(summary)
}
