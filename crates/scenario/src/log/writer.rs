//! The MCAP file writer: stored or zstd chunks, channels of any encoding, the temp-file +
//! rename finish.
//!
//! ```text
//! McapLog::create_with(path, compression)   writes to temp_path_for(path) (`<path>.<pid>.tmp`)
//!   .channel_spec(spec) / .channel(..)      once per topic (deduplicated by topic)
//!   .write_now(ch, time_ns, bytes)          the streamed path: encoded messages, in time order
//!   .log(..) / .log_flat(..) / .flush_until  the buffered path (module `buffered`): values
//!                                           checked finite, sorted by log time when flushed
//!   .metadata(name, map) / .attach(..)      written at once (not time-ordered records)
//!   .finish()                               flush, summary, rename to `path`
//! dropped without finish() or an error      the .tmp file is removed; nothing at `path`
//! ```
//!
//! ## Time order
//! Foxglove and indexed readers expect log times that never decrease in file order. The
//! streamed path ([`McapLog::write_now`], through the [`LogSink`](super::LogSink) interface)
//! takes messages already merged in log-time order ([`super::stream`]) and writes them at
//! once. The buffered path sorts what it holds (ties keep the order they were logged in)
//! when [`McapLog::flush_until`] or [`McapLog::finish`] is called. Once a time has been
//! written, a message with an earlier log time is refused ([`McapLogError::OutOfOrder`]).
//!
//! ## Files
//! The records are serialised by the `file` module; whole chunks are compressed (or
//! stored, [`LogCompression::None`]) in a thread of their own. Temporary and interrupted
//! paths, and the clean-up of stale temporary files, are in the `temp` module.
//!
//! ## Schemas
//! Flat numeric records (loop signals) use a [`FlatSchema`](super::FlatSchema); the
//! Foxglove well-known schemas and messages are in [`super::foxglove`].

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use serde_json::Value;

use super::sink::{ChannelSpec, SinkChannel};
use crate::scene::LogCompression;

mod buffered;
mod error;
mod file;
mod temp;

use buffered::Pending;
pub use error::{McapLogError, Result};
use file::McapFile;
pub use temp::{clean_stale_temps, interrupted_path, temp_path_for};

/// The `library` field of the files' MCAP header.
const LIBRARY: &str = concat!("flexarm-scenario ", env!("CARGO_PKG_VERSION"));

/// Schema encoding of every channel written here.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel written here.
pub const MESSAGE_ENCODING: &str = "json";

/// A channel of one [`McapLog`], returned by [`McapLog::channel`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId(usize);

#[derive(Debug)]
struct ChannelInfo {
    topic: String,
    schema_name: String,
    mcap_id: u16,
    sequence: u32,
}

/// What [`McapLog::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FinishedLog {
    /// The final path of the file.
    pub path: PathBuf,
    /// Size of the file in bytes.
    pub size_bytes: u64,
    /// Number of messages written.
    pub message_count: u64,
    /// Number of channels.
    pub channel_count: usize,
}

/// An MCAP file being written: see the [module documentation](self) for the flow.
pub struct McapLog {
    final_path: PathBuf,
    tmp_path: PathBuf,
    writer: Option<McapFile>,
    channels: Vec<ChannelInfo>,
    by_topic: BTreeMap<String, usize>,
    schemas: BTreeMap<String, (u16, &'static str, Vec<u8>)>,
    sink_channels: Vec<usize>,
    pending: Vec<Pending>,
    pending_bytes: usize,
    flushed_ns: Option<u64>,
    message_count: u64,
}

impl std::fmt::Debug for McapLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLog")
            .field("final_path", &self.final_path)
            .field("tmp_path", &self.tmp_path)
            .field("channels", &self.channels)
            .field("pending", &self.pending.len())
            .field("flushed_ns", &self.flushed_ns)
            .finish_non_exhaustive()
    }
}

impl McapLog {
    /// Starts a log that will appear at `final_path` when [`finish`](Self::finish) succeeds,
    /// its chunks compressed as [`LogCompression::default`] (uncompressed).
    /// Writes to [`temp_path_for`]`(final_path)`; the parent folder must exist.
    ///
    /// # Errors
    /// [`McapLogError::Io`] if the temporary file cannot be created, [`McapLogError::Mcap`] if
    /// the header cannot be written (the temporary file is then removed).
    pub fn create(final_path: impl AsRef<Path>) -> Result<Self> {
        Self::create_with(final_path, LogCompression::default())
    }

    /// [`create`](Self::create) with the chunks compressed as `compression` says.
    ///
    /// # Errors
    /// As [`create`](Self::create).
    pub fn create_with(final_path: impl AsRef<Path>, compression: LogCompression) -> Result<Self> {
        let final_path = final_path.as_ref().to_path_buf();
        let tmp_path = temp_path_for(&final_path);
        let file = File::create(&tmp_path).map_err(|source| McapLogError::Io {
            path: tmp_path.clone(),
            what: "cannot create the temporary file",
            cause: source,
        })?;
        // zstd at level 1 (file::ZSTD_LEVEL): on the loop signals it is faster than the
        // default level 3 and the files are no larger (the `log` module's performance section).
        match McapFile::new(file, "", LIBRARY, compression) {
            Ok(writer) => Ok(Self {
                final_path,
                tmp_path,
                writer: Some(writer),
                channels: Vec::new(),
                by_topic: BTreeMap::new(),
                schemas: BTreeMap::new(),
                sink_channels: Vec::new(),
                pending: Vec::new(),
                pending_bytes: 0,
                flushed_ns: None,
                message_count: 0,
            }),
            Err(source) => {
                let _ = std::fs::remove_file(&tmp_path);
                Err(McapLogError::Mcap {
                    path: tmp_path,
                    what: "cannot write the MCAP header".into(),
                    cause: source,
                })
            }
        }
    }

    /// The path the file will have after a successful [`finish`](Self::finish).
    #[must_use]
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// Changes the path [`finish`](Self::finish) renames the file to (e.g. to the
    /// [`interrupted_path`] when a run is interrupted while its log is being written).
    pub fn set_final_path(&mut self, final_path: impl AsRef<Path>) {
        self.final_path = final_path.as_ref().to_path_buf();
    }

    /// The temporary path being written.
    #[must_use]
    pub fn temp_path(&self) -> &Path {
        &self.tmp_path
    }

    fn writer(&mut self) -> Result<&mut McapFile> {
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(McapLogError::Invalid {
                name: "self",
                reason: "the log has already been finished or abandoned".into(),
            }),
        }
    }

    fn mcap_err(&self, what: String) -> impl FnOnce(std::io::Error) -> McapLogError + use<> {
        let path = self.tmp_path.clone();

        move |source| McapLogError::Mcap {
            path,
            what,
            cause: source,
        }
    }

    /// Registers (once) the channel `topic` with the JSON schema `json_schema` named
    /// `schema_name`; a second call with the same topic and schema name returns the same id.
    ///
    /// # Errors
    /// [`McapLogError::Json`] if `json_schema` is not JSON, [`McapLogError::Conflict`] if the
    /// topic exists with another schema or the schema name with other contents,
    /// [`McapLogError::Mcap`] if the records cannot be written.
    pub fn channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
    ) -> Result<ChannelId> {
        serde_json::from_str::<Value>(json_schema).map_err(|source| McapLogError::Json {
            what: format!("JSON schema `{schema_name}` is not valid JSON"),
            cause: source,
        })?;
        self.channel_spec(&ChannelSpec::json(topic, schema_name, json_schema))
    }

    /// Registers (once) a channel of any encoding (e.g. `protobuf` with a binary
    /// `FileDescriptorSet` schema); a second call with the same topic and schema name
    /// returns the same id.
    ///
    /// # Errors
    /// [`McapLogError::Conflict`] if the topic exists with another schema or the schema name
    /// with other contents, [`McapLogError::Mcap`] if the records cannot be written.
    pub fn channel_spec(&mut self, spec: &ChannelSpec) -> Result<ChannelId> {
        let (topic, schema_name) = (spec.topic.as_str(), spec.schema_name.as_str());
        if let Some(&index) = self.by_topic.get(topic) {
            let existing = &self.channels[index];
            if existing.schema_name != schema_name {
                return Err(McapLogError::Conflict {
                    what: "topic",
                    name: topic.into(),
                    reason: format!(
                        "already registered with schema `{}`, now `{schema_name}`",
                        existing.schema_name
                    ),
                });
            }
            return Ok(ChannelId(index));
        }
        let schema_id = match self.schemas.get(schema_name) {
            Some((id, enc, data)) if *enc == spec.schema_encoding && **data == *spec.schema => *id,
            Some(_) => {
                return Err(McapLogError::Conflict {
                    what: "schema",
                    name: schema_name.into(),
                    reason: "already registered with a different schema".into(),
                });
            }
            None => {
                let err = self.mcap_err(format!("cannot add schema `{schema_name}`"));
                let id = self
                    .writer()?
                    .add_schema(schema_name, spec.schema_encoding, &spec.schema)
                    .map_err(err)?;
                self.schemas.insert(
                    schema_name.into(),
                    (id, spec.schema_encoding, spec.schema.to_vec()),
                );
                id
            }
        };
        let err = self.mcap_err(format!("cannot add channel `{topic}`"));
        let mcap_id = self
            .writer()?
            .add_channel(schema_id, topic, spec.message_encoding)
            .map_err(err)?;
        let index = self.channels.len();
        self.channels.push(ChannelInfo {
            topic: topic.into(),
            schema_name: schema_name.into(),
            mcap_id,
            sequence: 0,
        });
        self.by_topic.insert(topic.into(), index);
        Ok(ChannelId(index))
    }

    /// The [`SinkChannel`] a channel added next through the [`LogSink`](super::LogSink)
    /// interface gets (the number of stream channels so far).
    #[must_use]
    pub fn next_sink_channel(&self) -> SinkChannel {
        SinkChannel(u32::try_from(self.sink_channels.len()).unwrap_or(u32::MAX))
    }

    /// The latest log time written or flushed so far (0 before any message).
    #[must_use]
    pub fn last_time_ns(&self) -> u64 {
        self.flushed_ns.unwrap_or(0)
    }

    pub(crate) fn map_sink_channel(&mut self, channel: SinkChannel, id: ChannelId) -> Result<()> {
        if channel.0 as usize != self.sink_channels.len() {
            return Err(McapLogError::Invalid {
                name: "channel",
                reason: format!(
                    "stream channel #{} registered after {} channels (ids must be dense)",
                    channel.0,
                    self.sink_channels.len()
                ),
            });
        }
        self.sink_channels.push(id.0);
        Ok(())
    }

    pub(crate) fn sink_channel(&self, channel: SinkChannel) -> Result<ChannelId> {
        self.sink_channels
            .get(channel.0 as usize)
            .map(|&i| ChannelId(i))
            .ok_or_else(|| McapLogError::Invalid {
                name: "channel",
                reason: format!("stream channel #{} was not registered", channel.0),
            })
    }

    /// Writes one already-encoded message at once (the streaming path: the caller delivers
    /// messages in non-decreasing log time). Buffered messages up to `time_ns` are written
    /// first, so mixing with [`log`](Self::log) keeps the time order.
    ///
    /// # Errors
    /// [`McapLogError::OutOfOrder`] for a time before one already written,
    /// [`McapLogError::Invalid`] for a foreign channel, [`McapLogError::Mcap`] on write
    /// failure.
    pub fn write_now(&mut self, channel: ChannelId, time_ns: u64, data: &[u8]) -> Result<()> {
        self.check_time(channel, time_ns)?;
        if !self.pending.is_empty() {
            self.flush_until(time_ns)?;
        }
        self.flushed_ns = Some(time_ns);
        self.write_message(channel.0, time_ns, data)
    }

    /// Writes one message on the channel at `index` with its next sequence number.
    fn write_message(&mut self, index: usize, time_ns: u64, data: &[u8]) -> Result<()> {
        let info = &mut self.channels[index];
        let sequence = info.sequence;
        info.sequence = info.sequence.wrapping_add(1);
        let Some(writer) = self.writer.as_mut() else {
            return Err(McapLogError::Invalid {
                name: "self",
                reason: "the log has already been finished or abandoned".into(),
            });
        };
        if let Err(source) = writer.message(info.mcap_id, sequence, time_ns, data) {
            return Err(McapLogError::Mcap {
                path: self.tmp_path.clone(),
                what: format!("cannot write a message on `{}`", info.topic),
                cause: source,
            });
        }
        self.message_count += 1;
        Ok(())
    }

    fn channel_info(&self, channel: ChannelId) -> Result<&ChannelInfo> {
        self.channels
            .get(channel.0)
            .ok_or_else(|| McapLogError::Invalid {
                name: "channel",
                reason: format!("channel #{} was not registered in this log", channel.0),
            })
    }

    fn check_time(&self, channel: ChannelId, time_ns: u64) -> Result<()> {
        let info = self.channel_info(channel)?;
        match self.flushed_ns {
            Some(flushed_ns) if time_ns < flushed_ns => Err(McapLogError::OutOfOrder {
                topic: info.topic.clone(),
                time_ns,
                flushed_ns,
            }),
            _ => Ok(()),
        }
    }

    /// Writes a metadata record `name` → `map` (not time-ordered; written at once).
    ///
    /// # Errors
    /// [`McapLogError::Mcap`] if the record cannot be written.
    pub fn metadata(&mut self, name: &str, map: BTreeMap<String, String>) -> Result<()> {
        let err = self.mcap_err(format!("cannot write metadata `{name}`"));
        self.writer()?.metadata(name, &map).map_err(err)
    }

    /// Writes an attachment (e.g. the scene file, `media_type = "application/toml"`).
    ///
    /// # Errors
    /// [`McapLogError::Mcap`] if the record cannot be written.
    pub fn attach(&mut self, name: &str, media_type: &str, bytes: &[u8]) -> Result<()> {
        let err = self.mcap_err(format!("cannot write attachment `{name}`"));
        self.writer()?
            .attach(0, 0, name, media_type, bytes)
            .map_err(err)
    }

    /// Flushes the buffer in time order, writes the summary and renames the file to the
    /// final path. On any error the temporary file is removed and nothing is left at the
    /// final path.
    ///
    /// # Errors
    /// [`McapLogError::Mcap`] or [`McapLogError::Io`] naming the step that failed.
    pub fn finish(mut self) -> Result<FinishedLog> {
        self.flush_until(u64::MAX)?;
        let err = self.mcap_err("cannot write the summary".into());
        let Some(writer) = self.writer.take() else {
            return Err(McapLogError::Invalid {
                name: "self",
                reason: "the log has already been finished".into(),
            });
        };
        let io = |what: &'static str, path: &Path| {
            let path = path.to_path_buf();
            move |source| McapLogError::Io {
                path,
                what,
                cause: source,
            }
        };
        // No fsync before the rename: the rename alone keeps a crash of flexarm from leaving
        // a partial file at the final path, and a log lost to a power cut is re-created bit
        // for bit by running the scene again; syncing cost 6 ms (60 s scene) to 25 ms (600 s)
        // of a 60–360 ms run.
        let file = writer.finish().map_err(err)?;
        drop(file);
        std::fs::rename(&self.tmp_path, &self.final_path).map_err(io(
            "cannot rename the temporary file to the final path",
            &self.final_path,
        ))?;
        let size_bytes = std::fs::metadata(&self.final_path)
            .map_err(io("cannot stat the finished file", &self.final_path))?
            .len();
        Ok(FinishedLog {
            path: self.final_path.clone(),
            size_bytes,
            message_count: self.message_count,
            channel_count: self.channels.len(),
        })
    }
}

impl Drop for McapLog {
    /// A log dropped without a successful [`McapLog::finish`] removes its temporary file.
    fn drop(&mut self) {
        // Dropping the writer stops its compression thread and closes the file without a
        // summary.
        drop(self.writer.take());
        if self.tmp_path.exists() {
            let _ = std::fs::remove_file(&self.tmp_path);
        }
    }
}

#[cfg(test)]
mod tests;
