//! The MCAP file writer: stored or zstd chunks, channels of any encoding, the temp-file +
//! rename finish.
//!
//! ```text
//! McapLog::create_with(path, compression)   writes to a new temporary file beside `path`
//!                                           (`.<name>.<pid>.<random>.tmp`, O_EXCL)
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
//! The records are written by the `mcap` crate's [`mcap::Writer`] (MCAP v0: chunks of
//! [`CHUNK_BYTES`] with their message indexes, stored or zstd level [`ZSTD_LEVEL`], then the
//! summary with statistics, chunk, metadata and attachment indexes, and every CRC), through a
//! 64 KiB `BufWriter`, in a thread of its own (the `thread` module: the caller only batches
//! the messages). Chunks are written straight to the file (a chunk's header is patched when
//! it closes), so memory does not grow with the log. The output is a function of the calls
//! only (chunk boundaries by size, ids in registration order, single-threaded zstd), so a
//! seeded scene gives the same bytes. Temporary and interrupted paths, and the clean-up of stale
//! temporary files, are in the `temp` module.
//!
//! ## Schemas
//! Flat numeric records (loop signals) use a [`FlatSchema`](super::FlatSchema); the
//! Foxglove well-known schemas and messages are in [`super::foxglove`].

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use tempfile::TempPath;

use serde_json::Value;

use super::sink::{ChannelSpec, SinkChannel};
use crate::options::Compression;

mod buffered;
mod error;
mod temp;
mod thread;

use buffered::Pending;
use error::fits_u32;
pub use error::{McapLogError, Result};
pub use temp::{clean_stale_temps, interrupted_path};
use thread::WriterThread;

/// The `library` field of the files' MCAP header.
/// (The name of the crate that wrote the logs first: kept, so the files stay byte-identical.)
const LIBRARY: &str = concat!("flexarm-scenario ", env!("CARGO_PKG_VERSION"));

/// Target uncompressed size of a chunk (bytes): a chunk is closed once it exceeds this.
pub const CHUNK_BYTES: u64 = 1 << 20;
/// zstd level of the chunks ([`Compression::Zstd`]): faster than the default level 3 and
/// no larger on these logs (`benches/README.md`).
pub const ZSTD_LEVEL: u32 = 1;
/// zstd worker threads of the `mcap` writer: none (it compresses in the writer thread), so
/// the compressed bytes do not depend on the machine's core count.
const ZSTD_THREADS: u32 = 0;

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
    /// The temporary file (removed when dropped); `None` once renamed.
    temp: Option<TempPath>,
    writer: Option<WriterThread>,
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
    /// its chunks compressed as [`Compression::default`] (uncompressed).
    /// Writes to a new temporary file with an unpredictable name in `final_path`'s folder
    /// (which must exist), created so that a planted file or symlink is never opened.
    ///
    /// # Errors
    /// [`McapLogError::Io`] if the temporary file cannot be created, [`McapLogError::Mcap`] if
    /// the header cannot be written (the temporary file is then removed).
    pub fn create(final_path: impl AsRef<Path>) -> Result<Self> {
        Self::create_with(final_path, Compression::default())
    }

    /// [`create`](Self::create) with the chunks compressed as `compression` says.
    ///
    /// # Errors
    /// As [`create`](Self::create).
    pub fn create_with(final_path: impl AsRef<Path>, compression: Compression) -> Result<Self> {
        let final_path = final_path.as_ref().to_path_buf();
        let (file, temp) = temp::create_temp(&final_path)?;
        Self::start(final_path, temp, file, compression)
    }

    /// Writes the header to `file` (opened at `temp`), which the log will rename to
    /// `final_path`.
    fn start(
        final_path: PathBuf,
        temp: TempPath,
        file: File,
        compression: Compression,
    ) -> Result<Self> {
        let options = mcap::WriteOptions::new()
            .profile("")
            .library(LIBRARY)
            .chunk_size(Some(CHUNK_BYTES))
            .compression(match compression {
                Compression::Zstd => Some(mcap::Compression::Zstd),
                Compression::None => None,
            })
            .compression_level(ZSTD_LEVEL)
            .compression_threads(ZSTD_THREADS);
        let started = mcap::Writer::with_options(BufWriter::with_capacity(1 << 16, file), options)
            .and_then(|w| WriterThread::start(w).map_err(mcap::McapError::Io));
        let tmp_path = temp.to_path_buf();
        match started {
            Ok(writer) => Ok(Self {
                final_path,
                tmp_path,
                temp: Some(temp),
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
                drop(temp);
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

    fn writer(&mut self) -> Result<&mut WriterThread> {
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(McapLogError::Invalid {
                name: "self",
                reason: "the log has already been finished or abandoned".into(),
            }),
        }
    }

    fn mcap_err(&self, what: String) -> impl FnOnce(mcap::McapError) -> McapLogError + use<> {
        let path = self.tmp_path.clone();

        move |source| McapLogError::Mcap {
            path,
            what,
            cause: source,
        }
    }

    /// Refuses a string, map or schema whose length an MCAP record cannot store (a `u32`
    /// prefix) before it reaches the writer.
    fn fits(&self, what: &str, n: usize, doing: &str) -> Result<()> {
        fits_u32(what, n).map_err(|e| McapLogError::Mcap {
            path: self.tmp_path.clone(),
            what: doing.into(),
            cause: mcap::McapError::Io(e),
        })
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
                let what = format!("cannot add schema `{schema_name}`");
                self.fits("a schema name", schema_name.len(), &what)?;
                self.fits("a schema", spec.schema.len(), &what)?;
                let err = self.mcap_err(what);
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
        let what = format!("cannot add channel `{topic}`");
        self.fits("a topic", topic.len(), &what)?;
        let err = self.mcap_err(what);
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
        let header = mcap::records::MessageHeader {
            channel_id: info.mcap_id,
            sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        if let Err(source) = writer.message(header, data) {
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
        let what = format!("cannot write metadata `{name}`");
        self.fits("a metadata name", name.len(), &what)?;
        let entries: usize = map.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
        self.fits("a metadata map", entries, &what)?;
        let err = self.mcap_err(what);
        let record = mcap::records::Metadata {
            name: name.into(),
            metadata: map,
        };
        self.writer()?.metadata(record).map_err(err)
    }

    /// Writes an attachment (e.g. the scene file, `media_type = "application/toml"`).
    ///
    /// # Errors
    /// [`McapLogError::Mcap`] if the record cannot be written.
    pub fn attach(&mut self, name: &str, media_type: &str, bytes: &[u8]) -> Result<()> {
        let what = format!("cannot write attachment `{name}`");
        self.fits("an attachment name", name.len(), &what)?;
        self.fits("an attachment media type", media_type.len(), &what)?;
        let err = self.mcap_err(what);
        let attachment = mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.into(),
            media_type: media_type.into(),
            data: Cow::Owned(bytes.to_vec()),
        };
        self.writer()?.attach(attachment).map_err(err)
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
        // The writer's `Drop` would finish silently and swallow an error: finish here, then
        // take the stream back and flush it (its errors are the summary's too).
        let mut writer = writer
            .finish()
            .map_err(self.mcap_err("cannot write the messages".into()))?;
        writer.finish().map_err(err)?;
        let flushed = writer.into_inner().into_inner();
        let file = flushed.map_err(|e| McapLogError::Mcap {
            path: self.tmp_path.clone(),
            what: "cannot write the summary".into(),
            cause: mcap::McapError::Io(e.into_error()),
        })?;
        // Renamed while still open (and locked), so another process's clean-up never sees
        // an unlocked finished file; a final path that is not a regular file is refused.
        let Some(temp) = self.temp.take() else {
            return Err(McapLogError::Invalid {
                name: "self",
                reason: "the log's temporary file is gone".into(),
            });
        };
        temp::persist(temp, &self.final_path)?;
        drop(file);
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
        // Stops the writer thread and closes the file without a summary.
        drop(self.writer.take());
        // Dropping the temporary path removes the file (never a symlink's target).
        drop(self.temp.take());
    }
}

#[cfg(test)]
mod tests;
