//! Output sinks: where a run's messages go. [`McapSink`] writes the log file; [`MemorySink`]
//! keeps the messages for tests.

use std::path::Path;

use shearcell_proto::{LogWriter, WriteError, v1};

pub type SinkResult = Result<(), WriteError>;

/// Receives a run's messages in order: `begin` once, then any mix of the others, then `finish`.
pub trait Sink {
    fn begin(&mut self, scene: &v1::Scene) -> SinkResult;
    fn event(&mut self, event: &v1::Event) -> SinkResult;
    fn particles(&mut self, states: &v1::ParticleStates) -> SinkResult;
    fn contacts(&mut self, contacts: &v1::Contacts) -> SinkResult;
    fn checkpoint(&mut self, checkpoint: &v1::Checkpoint) -> SinkResult;
    /// Makes everything so far durable (closes the MCAP chunk).
    fn flush(&mut self) -> SinkResult;
    fn finish(&mut self) -> SinkResult;
}

/// Writes an MCAP log.
#[derive(Debug)]
pub struct McapSink {
    writer: Option<LogWriter>,
}

impl McapSink {
    pub fn create(path: &Path) -> Result<Self, WriteError> {
        Ok(Self { writer: Some(LogWriter::create(path)?) })
    }

    fn w(&mut self) -> &mut LogWriter {
        self.writer.as_mut().expect("sink used after finish")
    }
}

impl Sink for McapSink {
    fn begin(&mut self, scene: &v1::Scene) -> SinkResult {
        self.w().write_scene(scene)?;
        self.w().flush()
    }
    fn event(&mut self, event: &v1::Event) -> SinkResult {
        self.w().write_event(event)
    }
    fn particles(&mut self, states: &v1::ParticleStates) -> SinkResult {
        self.w().write_particles(states)
    }
    fn contacts(&mut self, contacts: &v1::Contacts) -> SinkResult {
        self.w().write_contacts(contacts)
    }
    fn checkpoint(&mut self, checkpoint: &v1::Checkpoint) -> SinkResult {
        self.w().write_checkpoint(checkpoint)
    }
    fn flush(&mut self) -> SinkResult {
        self.w().flush()
    }
    fn finish(&mut self) -> SinkResult {
        match self.writer.take() {
            Some(w) => w.finish(),
            None => Ok(()),
        }
    }
}

/// Keeps every message in memory.
#[derive(Debug, Default)]
pub struct MemorySink {
    pub scene: Option<v1::Scene>,
    pub events: Vec<v1::Event>,
    pub particles: Vec<v1::ParticleStates>,
    pub contacts: Vec<v1::Contacts>,
    pub checkpoints: Vec<v1::Checkpoint>,
    pub finished: bool,
}

impl Sink for MemorySink {
    fn begin(&mut self, scene: &v1::Scene) -> SinkResult {
        self.scene = Some(scene.clone());
        Ok(())
    }
    fn event(&mut self, event: &v1::Event) -> SinkResult {
        self.events.push(event.clone());
        Ok(())
    }
    fn particles(&mut self, states: &v1::ParticleStates) -> SinkResult {
        self.particles.push(states.clone());
        Ok(())
    }
    fn contacts(&mut self, contacts: &v1::Contacts) -> SinkResult {
        self.contacts.push(contacts.clone());
        Ok(())
    }
    fn checkpoint(&mut self, checkpoint: &v1::Checkpoint) -> SinkResult {
        self.checkpoints.push(checkpoint.clone());
        Ok(())
    }
    fn flush(&mut self) -> SinkResult {
        Ok(())
    }
    fn finish(&mut self) -> SinkResult {
        self.finished = true;
        Ok(())
    }
}
