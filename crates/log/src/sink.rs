//! Where log messages go: the [`LogSink`] trait, implemented by the MCAP writer
//! ([`McapLog`]) and by anything else that wants the same messages (e.g. a live viewer
//! server), and [`Tee`] to feed several sinks at once.
//!
//! ```text
//! producers (identification, every run, in their own threads)
//!   └─ SourceWriter ─ bounded channel ─┐
//!                                      ├─ stream::merge: k-way merge by log time ─▶ &mut dyn LogSink
//!   └─ SourceWriter ─ bounded channel ─┘      (one thread)                           ├ McapLog
//!                                                                                    └ Tee(McapLog, live server, …)
//! ```
//!
//! A sink sees, in this order: [`LogSink::add_channel`] for a channel before any message on
//! it, [`LogSink::message`] in **non-decreasing log time** across all channels (ties in a
//! deterministic order: by source, then in the order produced), and after the messages, when
//! the scene run is complete, [`LogSink::metadata`] and [`LogSink::attachment`] records. The
//! message bytes are already encoded ([`ChannelSpec::message_encoding`]); a sink copies what it
//! keeps. A sink that blocks (e.g. to pace a live stream) slows the producers down through the
//! bounded channels; an error from a sink ends the stream (the producers keep simulating and
//! the error is returned by the merge).

use std::collections::BTreeMap;
use std::sync::Arc;

use super::writer::{ChannelId, McapLog, McapLogError, Result};

/// A channel's id in a stream: dense, handed out from 0 in registration order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SinkChannel(pub u32);

/// What a channel carries (the contents of an MCAP channel + schema record).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSpec {
    /// Topic, e.g. `/loop/proposed/step`.
    pub topic: String,
    /// Schema name, e.g. `foxglove.FrameTransforms` or `flexarm.LoopSignals.Proposed`.
    pub schema_name: String,
    /// Schema encoding: `jsonschema` or `protobuf`.
    pub schema_encoding: &'static str,
    /// Message encoding: `json` or `protobuf`.
    pub message_encoding: &'static str,
    /// The schema: JSON schema text, or a binary `google.protobuf.FileDescriptorSet`.
    pub schema: Arc<[u8]>,
}

impl ChannelSpec {
    /// A `jsonschema`/`json` channel.
    #[must_use]
    pub fn json(topic: &str, schema_name: &str, json_schema: &str) -> Self {
        Self {
            topic: topic.into(),
            schema_name: schema_name.into(),
            schema_encoding: super::writer::SCHEMA_ENCODING,
            message_encoding: super::writer::MESSAGE_ENCODING,
            schema: Arc::from(json_schema.as_bytes()),
        }
    }

    /// A `protobuf`/`protobuf` channel whose schema is the binary `FileDescriptorSet`
    /// `descriptor_set`.
    #[must_use]
    pub fn protobuf(topic: &str, schema_name: &str, descriptor_set: &[u8]) -> Self {
        Self {
            topic: topic.into(),
            schema_name: schema_name.into(),
            schema_encoding: "protobuf",
            message_encoding: "protobuf",
            schema: Arc::from(descriptor_set),
        }
    }
}

/// A consumer of the log stream (see the [module documentation](self) for the call order).
pub trait LogSink: Send {
    /// Registers `channel` (called once per channel, before its first message).
    ///
    /// # Errors
    /// Whatever the sink cannot do; the stream then ends with this error.
    fn add_channel(&mut self, channel: SinkChannel, spec: &ChannelSpec) -> Result<()>;

    /// One message on `channel` at `log_time_ns` (publish time = log time).
    ///
    /// # Errors
    /// Whatever the sink cannot do; the stream then ends with this error.
    fn message(&mut self, channel: SinkChannel, log_time_ns: u64, data: &[u8]) -> Result<()>;

    /// A metadata record (after the messages). Default: ignored.
    ///
    /// # Errors
    /// Whatever the sink cannot do.
    fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> Result<()> {
        let _ = (name, map);
        Ok(())
    }

    /// An attachment (after the messages). Default: ignored.
    ///
    /// # Errors
    /// Whatever the sink cannot do.
    fn attachment(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
        let _ = (name, media_type, data);
        Ok(())
    }
}

/// Feeds every call to each of its sinks in turn (the first error stops the call).
pub struct Tee<'a>(pub Vec<&'a mut dyn LogSink>);

impl std::fmt::Debug for Tee<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Tee").field(&self.0.len()).finish()
    }
}

impl LogSink for Tee<'_> {
    fn add_channel(&mut self, channel: SinkChannel, spec: &ChannelSpec) -> Result<()> {
        self.0
            .iter_mut()
            .try_for_each(|s| s.add_channel(channel, spec))
    }

    fn message(&mut self, channel: SinkChannel, log_time_ns: u64, data: &[u8]) -> Result<()> {
        self.0
            .iter_mut()
            .try_for_each(|s| s.message(channel, log_time_ns, data))
    }

    fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> Result<()> {
        self.0.iter_mut().try_for_each(|s| s.metadata(name, map))
    }

    fn attachment(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
        self.0
            .iter_mut()
            .try_for_each(|s| s.attachment(name, media_type, data))
    }
}

/// A sink that keeps everything in memory (tests, small tools).
#[derive(Debug, Default, Clone)]
pub struct MemorySink {
    /// The channels, indexed by [`SinkChannel`].
    pub channels: Vec<ChannelSpec>,
    /// `(channel, log_time_ns, data)` in arrival order.
    pub messages: Vec<(SinkChannel, u64, Vec<u8>)>,
    /// Metadata records.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Attachments `(name, media_type, data)`.
    pub attachments: Vec<(String, String, Vec<u8>)>,
}

impl LogSink for MemorySink {
    fn add_channel(&mut self, channel: SinkChannel, spec: &ChannelSpec) -> Result<()> {
        if channel.0 as usize != self.channels.len() {
            return Err(McapLogError::Invalid {
                name: "channel",
                reason: format!(
                    "channel #{} registered after {} channels (ids must be dense)",
                    channel.0,
                    self.channels.len()
                ),
            });
        }
        self.channels.push(spec.clone());
        Ok(())
    }

    fn message(&mut self, channel: SinkChannel, log_time_ns: u64, data: &[u8]) -> Result<()> {
        self.messages.push((channel, log_time_ns, data.to_vec()));
        Ok(())
    }

    fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> Result<()> {
        self.metadata.push((name.into(), map.clone()));
        Ok(())
    }

    fn attachment(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
        self.attachments
            .push((name.into(), media_type.into(), data.to_vec()));
        Ok(())
    }
}

impl LogSink for McapLog {
    fn add_channel(&mut self, channel: SinkChannel, spec: &ChannelSpec) -> Result<()> {
        let id = self.channel_spec(spec)?;
        self.map_sink_channel(channel, id)
    }

    fn message(&mut self, channel: SinkChannel, log_time_ns: u64, data: &[u8]) -> Result<()> {
        let id: ChannelId = self.sink_channel(channel)?;
        self.write_now(id, log_time_ns, data)
    }

    fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> Result<()> {
        McapLog::metadata(self, name, map.clone())
    }

    fn attachment(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
        self.attach(name, media_type, data)
    }
}
