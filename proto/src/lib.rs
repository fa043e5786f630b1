//! The shearcell log format.
//!
//! A log is an MCAP file with zstd-compressed chunks and one channel per [`Topic`]; every
//! channel's schema is the protobuf message named by [`Topic::schema_name`], encoded as the
//! binary `FileDescriptorSet` of `proto/shearcell/v1/*.proto` ([`DESCRIPTOR_SET`]), so generic
//! MCAP tools decode the messages. `log_time` is the simulation time in nanoseconds.
//!
//! [`LogWriter`] writes logs; [`LogReader`] streams them back, returning every complete message
//! of a file that was cut off mid-write and a clear error (file and byte offset) for a corrupt
//! one.

pub mod reader;
pub mod writer;

pub use reader::{LogMessage, LogReader, ReadError, ReadSummary};
pub use writer::{LogWriter, WriteError};

/// Generated prost types of `proto/shearcell/v1/*.proto`.
#[allow(missing_debug_implementations, clippy::all)]
pub mod v1 {
    include!(concat!(env!("OUT_DIR"), "/shearcell.v1.rs"));
}

/// Binary `FileDescriptorSet` (with imports) of the log's `.proto` files.
pub const DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shearcell_descriptor.bin"));

/// Git revision of the build (`unknown` outside a checkout), `-dirty` with local changes.
pub const GIT_REVISION: &str = env!("SHEARCELL_GIT_REV");

/// `VERSION (git REV)`, what `sim --version` and `analyze --version` print.
pub const LONG_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (git ", env!("SHEARCELL_GIT_REV"), ")");

/// Version of the log format written into `Scene.format_version`.
pub const FORMAT_VERSION: u32 = 1;

/// Name of the MCAP metadata record that repeats the scene.
pub const SCENE_METADATA_NAME: &str = "shearcell.scene";

/// The channels of a log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    Scene,
    Events,
    Particles,
    Contacts,
    Checkpoint,
}

impl Topic {
    pub const ALL: [Topic; 5] = [Topic::Scene, Topic::Events, Topic::Particles, Topic::Contacts, Topic::Checkpoint];

    /// MCAP topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Scene => "/scene",
            Topic::Events => "/events",
            Topic::Particles => "/particles",
            Topic::Contacts => "/contacts",
            Topic::Checkpoint => "/checkpoint",
        }
    }

    /// Fully qualified protobuf message name (MCAP schema name).
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::Scene => "shearcell.v1.Scene",
            Topic::Events => "shearcell.v1.Event",
            Topic::Particles => "shearcell.v1.ParticleStates",
            Topic::Contacts => "shearcell.v1.Contacts",
            Topic::Checkpoint => "shearcell.v1.Checkpoint",
        }
    }

    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// Simulation time [s] to MCAP `log_time` [ns], rounded to the nearest nanosecond.
pub fn time_to_ns(time_s: f64) -> u64 {
    if time_s <= 0.0 { 0 } else { (time_s * 1e9).round() as u64 }
}
