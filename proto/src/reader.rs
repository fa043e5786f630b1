//! Streaming, tolerant reader for shearcell logs.
//!
//! The reader walks the MCAP records itself so that it can (a) stream a log of any size with
//! memory bounded by one chunk, (b) return every complete message of a file that was cut off
//! mid-write (no data-end record, no summary, no footer), and (c) name the file and the byte
//! offset of whatever is corrupt. Chunk CRCs are always checked.

use std::collections::{HashMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use mcap::records::{Record, op};

use crate::Topic;

/// Length of an MCAP record header: opcode (1 byte) + body length (8 bytes, little endian).
const RECORD_HEADER_LEN: u64 = 9;
/// Largest record body the reader accepts [bytes]; larger lengths are treated as corruption.
const MAX_RECORD_LEN: u64 = 1 << 34;

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot open log {path}: {source}")]
    Open { path: PathBuf, source: std::io::Error },
    #[error("cannot read log {path} at byte {offset}: {source}")]
    Io { path: PathBuf, offset: u64, source: std::io::Error },
    #[error("corrupt log {path} at byte {offset}: {detail}")]
    Corrupt { path: PathBuf, offset: u64, detail: String },
    #[error("log {path}: cannot decode {topic} message in the record at byte {offset}: {source}")]
    Decode { path: PathBuf, offset: u64, topic: &'static str, source: prost::DecodeError },
}

/// One message of a log.
#[derive(Debug, Clone)]
pub struct LogMessage {
    pub topic: Topic,
    /// Simulation time [ns].
    pub log_time_ns: u64,
    /// Encoded protobuf message.
    pub data: Vec<u8>,
    /// Byte offset of the top-level record (chunk or message) that held it.
    pub record_offset: u64,
    /// Length of that record, header included [bytes].
    pub record_len: u64,
}

/// What the reader found, known once it has returned `None`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadSummary {
    pub messages: u64,
    pub chunks: u64,
    /// True when the data section ended with its data-end record (a properly closed log).
    pub complete: bool,
    /// Byte offset of the first incomplete record when the file was cut off.
    pub truncated_at: Option<u64>,
}

pub struct LogReader {
    path: PathBuf,
    input: BufReader<File>,
    offset: u64,
    file_len: u64,
    channels: HashMap<u16, Option<Topic>>,
    pending: VecDeque<LogMessage>,
    topics: Option<Vec<Topic>>,
    summary: ReadSummary,
    done: bool,
}

impl std::fmt::Debug for LogReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogReader").field("path", &self.path).field("offset", &self.offset).finish_non_exhaustive()
    }
}

impl LogReader {
    /// Opens `path` and checks the MCAP magic.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let file = File::open(path).map_err(|source| ReadError::Open { path: path.to_owned(), source })?;
        let file_len = file.metadata().map_err(|source| ReadError::Open { path: path.to_owned(), source })?.len();
        let mut reader = Self {
            path: path.to_owned(),
            input: BufReader::with_capacity(1 << 20, file),
            offset: 0,
            file_len,
            channels: HashMap::new(),
            pending: VecDeque::new(),
            topics: None,
            summary: ReadSummary::default(),
            done: false,
        };
        if file_len == 0 {
            return Err(reader.corrupt(0, "empty file, not an MCAP log".into()));
        }
        let mut magic = [0u8; 8];
        let n = reader.read_up_to(&mut magic)?;
        if n < magic.len() || magic != mcap::MAGIC {
            return Err(reader.corrupt(0, "not an MCAP log (bad magic bytes)".into()));
        }
        Ok(reader)
    }

    /// Only return messages of these topics (others are still decompressed, but not copied).
    pub fn with_topics(mut self, topics: &[Topic]) -> Self {
        self.topics = Some(topics.to_vec());
        self
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What was read so far; final once [`Self::next_message`] returned `Ok(None)`.
    pub fn summary(&self) -> &ReadSummary {
        &self.summary
    }

    fn corrupt(&self, offset: u64, detail: String) -> ReadError {
        ReadError::Corrupt { path: self.path.clone(), offset, detail }
    }

    fn read_up_to(&mut self, buf: &mut [u8]) -> Result<usize, ReadError> {
        let mut filled = 0;
        while filled < buf.len() {
            match self.input.read(&mut buf[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(source) => {
                    return Err(ReadError::Io { path: self.path.clone(), offset: self.offset, source });
                }
            }
        }
        self.offset += filled as u64;
        Ok(filled)
    }

    /// Decodes a message of the expected type, with the file and offset in any error.
    pub fn decode<M: prost::Message + Default>(&self, message: &LogMessage) -> Result<M, ReadError> {
        M::decode(message.data.as_slice()).map_err(|source| ReadError::Decode {
            path: self.path.clone(),
            offset: message.record_offset,
            topic: message.topic.name(),
            source,
        })
    }

    /// Next complete message in file order, `Ok(None)` at the end of the data (or at the point
    /// where a cut-off file ends), an error for corruption.
    pub fn next_message(&mut self) -> Result<Option<LogMessage>, ReadError> {
        loop {
            if let Some(m) = self.pending.pop_front() {
                self.summary.messages += 1;
                return Ok(Some(m));
            }
            if self.done {
                return Ok(None);
            }
            self.read_record()?;
        }
    }

    fn read_record(&mut self) -> Result<(), ReadError> {
        let record_offset = self.offset;
        let remaining = self.file_len.saturating_sub(record_offset);
        if remaining < RECORD_HEADER_LEN {
            self.done = true;
            self.summary.truncated_at = Some(record_offset);
            return Ok(());
        }
        let mut header = [0u8; RECORD_HEADER_LEN as usize];
        self.read_up_to(&mut header)?;
        let opcode = header[0];
        let len = u64::from_le_bytes(header[1..9].try_into().expect("8 bytes"));
        if !(op::HEADER..=op::DATA_END).contains(&opcode) && opcode < 0x80 {
            return Err(self.corrupt(record_offset, format!("unknown record opcode {opcode:#04x}")));
        }
        if len > remaining - RECORD_HEADER_LEN {
            // The file ends inside this record: it was cut off while being written. (A chunk
            // still open at a crash carries the writer's placeholder length u64::MAX.)
            self.done = true;
            self.summary.truncated_at = Some(record_offset);
            return Ok(());
        }
        if len > MAX_RECORD_LEN {
            return Err(self.corrupt(record_offset, format!("record length {len} bytes is implausible")));
        }
        let mut body = vec![0u8; len as usize];
        let n = self.read_up_to(&mut body)?;
        if n < body.len() {
            self.done = true;
            self.summary.truncated_at = Some(record_offset);
            return Ok(());
        }
        match opcode {
            op::CHUNK => self.read_chunk(record_offset, RECORD_HEADER_LEN + len, &body),
            op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                let record = mcap::read::parse_record(opcode, &body)
                    .map_err(|e| self.corrupt(record_offset, format!("bad record: {e}")))?;
                self.handle_record(record_offset, RECORD_HEADER_LEN + len, record)
            }
            op::DATA_END => {
                self.done = true;
                self.summary.complete = true;
                Ok(())
            }
            op::FOOTER => {
                self.done = true;
                Ok(())
            }
            _ => Ok(()),
        }
    }

    fn read_chunk(&mut self, record_offset: u64, record_len: u64, body: &[u8]) -> Result<(), ReadError> {
        let record = mcap::read::parse_record(op::CHUNK, body)
            .map_err(|e| self.corrupt(record_offset, format!("bad chunk record: {e}")))?;
        let Record::Chunk { header, data } = record else {
            return Err(self.corrupt(record_offset, "chunk opcode without a chunk".into()));
        };
        if header.uncompressed_size > MAX_RECORD_LEN {
            return Err(
                self.corrupt(record_offset, format!("chunk claims {} uncompressed bytes", header.uncompressed_size))
            );
        }
        let plain: Vec<u8> = match header.compression.as_str() {
            "" => data.into_owned(),
            "zstd" => zstd::bulk::decompress(&data, header.uncompressed_size as usize)
                .map_err(|e| self.corrupt(record_offset, format!("zstd chunk does not decompress: {e}")))?,
            other => {
                return Err(self.corrupt(record_offset, format!("unsupported chunk compression `{other}`")));
            }
        };
        if plain.len() as u64 != header.uncompressed_size {
            return Err(self.corrupt(
                record_offset,
                format!("chunk decompressed to {} bytes, header says {}", plain.len(), header.uncompressed_size),
            ));
        }
        if header.uncompressed_crc != 0 {
            let crc = crc32fast::hash(&plain);
            if crc != header.uncompressed_crc {
                return Err(self.corrupt(
                    record_offset,
                    format!("chunk CRC mismatch (stored {:08x}, computed {crc:08x})", header.uncompressed_crc),
                ));
            }
        }
        self.summary.chunks += 1;
        for record in mcap::read::LinearReader::sans_magic(&plain) {
            let record = record.map_err(|e| self.corrupt(record_offset, format!("bad record inside chunk: {e}")))?;
            self.handle_record(record_offset, record_len, record)?;
        }
        Ok(())
    }

    fn handle_record(&mut self, record_offset: u64, record_len: u64, record: Record<'_>) -> Result<(), ReadError> {
        match record {
            Record::Channel(channel) => {
                self.channels.insert(channel.id, Topic::from_name(&channel.topic));
            }
            Record::Message { header, data } => {
                let Some(topic) = self.channels.get(&header.channel_id) else {
                    return Err(self.corrupt(
                        record_offset,
                        format!("message on channel {} that was never declared", header.channel_id),
                    ));
                };
                // Channels of other tools are skipped.
                let Some(topic) = *topic else { return Ok(()) };
                if self.topics.as_ref().is_some_and(|t| !t.contains(&topic)) {
                    return Ok(());
                }
                self.pending.push_back(LogMessage {
                    topic,
                    log_time_ns: header.log_time,
                    data: data.into_owned(),
                    record_offset,
                    record_len,
                });
            }
            _ => {}
        }
        Ok(())
    }
}
