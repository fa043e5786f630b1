//! `analyze info`: what a log holds.

use std::collections::BTreeMap;
use std::path::Path;

use shearcell_proto::{LogReader, Topic, v1};

#[derive(Debug, Clone, Default)]
pub struct LogInfo {
    pub scene: Option<v1::Scene>,
    pub counts: BTreeMap<&'static str, u64>,
    pub first_time_s: Option<f64>,
    pub last_time_s: Option<f64>,
    pub summary: shearcell_proto::ReadSummary,
    pub stop: Option<v1::RunStopped>,
    /// The first and last diagnostics events (energy audit, contacts).
    pub first_diagnostics: Option<v1::Diagnostics>,
    pub last_diagnostics: Option<v1::Diagnostics>,
}

pub fn info(log: &Path) -> anyhow::Result<LogInfo> {
    let mut reader = LogReader::open(log)?;
    let mut out = LogInfo::default();
    while let Some(m) = reader.next_message()? {
        *out.counts.entry(m.topic.name()).or_default() += 1;
        let t = m.log_time_ns as f64 * 1e-9;
        out.first_time_s.get_or_insert(t);
        out.last_time_s = Some(out.last_time_s.map_or(t, |x: f64| x.max(t)));
        match m.topic {
            Topic::Scene => out.scene = Some(reader.decode(&m)?),
            Topic::Events => {
                let e: v1::Event = reader.decode(&m)?;
                match e.kind {
                    Some(v1::event::Kind::RunStopped(s)) => out.stop = Some(s),
                    Some(v1::event::Kind::Diagnostics(d)) => {
                        if out.first_diagnostics.is_none() {
                            out.first_diagnostics = Some(d);
                        }
                        out.last_diagnostics = Some(d);
                    }
                    _ => {}
                }
            }
            _ => {}
        }
    }
    out.summary = reader.summary().clone();
    Ok(out)
}
