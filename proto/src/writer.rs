//! MCAP writer for shearcell logs.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use prost::Message;

use crate::{DESCRIPTOR_SET, SCENE_METADATA_NAME, Topic, time_to_ns, v1};

/// Target uncompressed chunk size [bytes]. A chunk is also closed by every [`LogWriter::flush`],
/// which is the crash-safe point of a log.
const CHUNK_SIZE_BYTES: u64 = 4 << 20;

#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("cannot create log file {path}: {source}")]
    Create { path: PathBuf, source: std::io::Error },
    #[error("cannot write log file {path}: {source}")]
    Mcap { path: PathBuf, source: mcap::McapError },
}

/// Writes a log: one channel per [`Topic`], zstd chunks, protobuf schemas.
pub struct LogWriter {
    path: PathBuf,
    inner: Option<mcap::Writer<BufWriter<File>>>,
    channels: BTreeMap<Topic, u16>,
    sequence: u32,
}

impl std::fmt::Debug for LogWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogWriter").field("path", &self.path).finish_non_exhaustive()
    }
}

impl LogWriter {
    /// Creates (truncates) `path` and writes the header, schemas and channels.
    pub fn create(path: &Path) -> Result<Self, WriteError> {
        let file = File::create(path).map_err(|source| WriteError::Create { path: path.to_owned(), source })?;
        let mcap_err = |source| WriteError::Mcap { path: path.to_owned(), source };
        let mut inner = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE_BYTES))
            .profile("")
            .library(format!("shearcell {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_err)?;
        let mut channels = BTreeMap::new();
        for topic in Topic::ALL {
            let schema = inner.add_schema(topic.schema_name(), "protobuf", DESCRIPTOR_SET).map_err(mcap_err)?;
            let channel = inner.add_channel(schema, topic.name(), "protobuf", &BTreeMap::new()).map_err(mcap_err)?;
            channels.insert(topic, channel);
        }
        Ok(Self { path: path.to_owned(), inner: Some(inner), channels, sequence: 0 })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn err(&self, source: mcap::McapError) -> WriteError {
        WriteError::Mcap { path: self.path.clone(), source }
    }

    fn writer(&mut self) -> &mut mcap::Writer<BufWriter<File>> {
        self.inner.as_mut().expect("log writer used after finish")
    }

    /// Writes one encoded message on `topic` at simulation time `time_s` [s].
    pub fn write_raw(&mut self, topic: Topic, time_s: f64, data: &[u8]) -> Result<(), WriteError> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[&topic],
            sequence: self.sequence,
            log_time: time_to_ns(time_s),
            publish_time: time_to_ns(time_s),
        };
        self.sequence = self.sequence.wrapping_add(1);
        let res = self.writer().write_to_known_channel(&header, data);
        res.map_err(|e| self.err(e))
    }

    /// Writes the scene on `/scene` and as the MCAP metadata record `shearcell.scene`.
    pub fn write_scene(&mut self, scene: &v1::Scene) -> Result<(), WriteError> {
        let mut metadata = BTreeMap::new();
        metadata.insert("toml".to_owned(), scene.scene_toml.clone());
        metadata.insert("source".to_owned(), scene.scene_source.clone());
        metadata.insert("software_version".to_owned(), scene.software_version.clone());
        metadata.insert("git_revision".to_owned(), scene.git_revision.clone());
        metadata.insert("format_version".to_owned(), scene.format_version.to_string());
        let record = mcap::records::Metadata { name: SCENE_METADATA_NAME.to_owned(), metadata };
        let res = self.writer().write_metadata(&record);
        res.map_err(|e| self.err(e))?;
        self.write_raw(Topic::Scene, 0.0, &scene.encode_to_vec())
    }

    pub fn write_event(&mut self, event: &v1::Event) -> Result<(), WriteError> {
        self.write_raw(Topic::Events, event.time_s, &event.encode_to_vec())
    }

    pub fn write_particles(&mut self, states: &v1::ParticleStates) -> Result<(), WriteError> {
        self.write_raw(Topic::Particles, states.time_s, &states.encode_to_vec())
    }

    pub fn write_contacts(&mut self, contacts: &v1::Contacts) -> Result<(), WriteError> {
        self.write_raw(Topic::Contacts, contacts.time_s, &contacts.encode_to_vec())
    }

    pub fn write_checkpoint(&mut self, checkpoint: &v1::Checkpoint) -> Result<(), WriteError> {
        self.write_raw(Topic::Checkpoint, checkpoint.time_s, &checkpoint.encode_to_vec())
    }

    /// Closes the current chunk and flushes it to the file: everything written so far survives
    /// a crash from here on.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        let res = self.writer().flush();
        res.map_err(|e| self.err(e))
    }

    /// Writes the summary and footer and closes the file.
    pub fn finish(mut self) -> Result<(), WriteError> {
        let mut inner = self.inner.take().expect("log writer finished twice");
        inner.finish().map_err(|e| self.err(e))?;
        let buf = inner.into_inner();
        buf.into_inner()
            .map_err(|e| self.err(mcap::McapError::Io(e.into_error())))?
            .sync_all()
            .map_err(|e| self.err(mcap::McapError::Io(e)))?;
        Ok(())
    }
}
