//! MCAP logging: zstd chunks, JSON-schema'd channels, Foxglove well-known schemas.
//!
//! ```text
//! McapLog::create("out/paper.mcap")        writes to out/paper.mcap.tmp
//!   .channel(topic, schema_name, schema)   once per topic (deduplicated by topic)
//!   .log(ch, time_ns, &msg) / .log_flat()  buffered, every number checked finite
//!   .flush_until(t_ns)                     optional: write what is ≤ t_ns, in time order
//!   .metadata(name, map) / .attach(..)     written at once (not time-ordered records)
//!   .finish()                              flush in time order, summary, rename
//! dropped without finish() or an error     the .tmp file is removed; nothing at the final path
//! ```
//!
//! ## Time order
//! Foxglove and indexed readers expect log times that never decrease in file order. Messages are
//! therefore **buffered** and written sorted by log time (ties keep the order they were logged
//! in) when [`McapLog::flush_until`] or [`McapLog::finish`] is called. A caller may log every
//! (controller, case) run from `t = 0` on its own topics and have them overlaid on one time axis
//! (the simplest use: everything is flushed at `finish()`, memory ≈ the JSON size of all
//! messages, see [`McapLog::buffered_bytes`]), or it may place runs one after another with a time
//! offset and call `flush_until(offset_of_next_run)` after each run to bound memory. Once a time
//! has been flushed, a message with an earlier log time is refused
//! ([`McapLogError::OutOfOrder`]).
//!
//! ## Finite numbers only
//! JSON has no NaN or infinity (`serde_json` silently writes them as `null`), so every message
//! is checked: a non-finite number, or any `null` (which is how a NaN arrives after conversion
//! to a [`serde_json::Value`]), is refused with [`McapLogError::NonFinite`] naming the field.
//! Leave absent optional fields out of messages (`#[serde(skip_serializing_if = ...)]`).
//!
//! ## Schemas
//! Flat numeric records (loop signals) use a [`FlatSchema`]; the Foxglove well-known schemas
//! and messages are in [`super::foxglove`].

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;

use super::flat::{FlatRecordError, FlatSchema};
use super::sink::{ChannelSpec, SinkChannel};

mod file;
use file::McapFile;

/// How the log's chunks are compressed (scene `[log] compression`, `--log-compression`).
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum LogCompression {
    /// zstd (level 1): files 2.5–3.6× smaller; compressing costs about as much CPU as the
    /// linear simulation itself.
    Zstd,
    /// Chunks stored uncompressed (the default): the fastest write, the largest file.
    #[default]
    None,
}

impl LogCompression {
    /// `zstd` or `none`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Zstd => "zstd",
            Self::None => "none",
        }
    }
}

impl std::str::FromStr for LogCompression {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s {
            "zstd" => Ok(Self::Zstd),
            "none" => Ok(Self::None),
            other => Err(format!(
                "unknown log compression `{other}` (expected zstd or none)"
            )),
        }
    }
}

/// The `library` field of the files' MCAP header.
const LIBRARY: &str = concat!("flexarm-scenario ", env!("CARGO_PKG_VERSION"));

fn mcap_io(e: std::io::Error) -> mcap::McapError {
    mcap::McapError::Io(e)
}

/// Schema encoding of every channel written here.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel written here.
pub const MESSAGE_ENCODING: &str = "json";

/// Everything that can go wrong while writing an MCAP log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum McapLogError {
    /// A file-system operation failed.
    #[error("MCAP log {}: {what}: {cause}", path.display())]
    Io {
        /// The file concerned (the temporary or the final path).
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The underlying error.
        cause: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("MCAP log {}: {what}: {cause}", path.display())]
    Mcap {
        /// The temporary file being written.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// The underlying error.
        cause: mcap::McapError,
    },
    /// A message holds a non-finite number (or a `null`, which is how NaN/inf arrive).
    #[error(
        "message on `{topic}` at t = {time_ns} ns: field `{field}` is not a finite number (NaN, inf and null cannot be logged)"
    )]
    NonFinite {
        /// Topic of the refused message.
        topic: String,
        /// Log time of the refused message.
        time_ns: u64,
        /// Path of the offending field (e.g. `transforms[0].translation.x`).
        field: String,
    },
    /// A message is earlier than a time that has already been written.
    #[error(
        "message on `{topic}` at t = {time_ns} ns is earlier than {flushed_ns} ns, which has already been written (log times must not decrease)"
    )]
    OutOfOrder {
        /// Topic of the refused message.
        topic: String,
        /// Its log time.
        time_ns: u64,
        /// The time up to which the log has been flushed.
        flushed_ns: u64,
    },
    /// A topic or schema name is registered twice with different contents.
    #[error("conflicting registration of {what} `{name}`: {reason}")]
    Conflict {
        /// `topic` or `schema`.
        what: &'static str,
        /// The topic or schema name.
        name: String,
        /// What differs.
        reason: String,
    },
    /// A consumer of the log stream (e.g. a live viewer connection) failed.
    #[error("log sink `{sink}`: {cause}")]
    Sink {
        /// Which sink.
        sink: String,
        /// The underlying error.
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A JSON schema is not valid JSON, or a message cannot be serialised.
    #[error("{what}: {cause}")]
    Json {
        /// What was being converted.
        what: String,
        /// The underlying error.
        cause: serde_json::Error,
    },
    /// A [`ChannelId`] that this log did not hand out, or a record of the wrong shape.
    #[error("invalid argument `{name}`: {reason}")]
    Invalid {
        /// The argument.
        name: &'static str,
        /// Why it is refused.
        reason: String,
    },
}

/// `Result` with [`McapLogError`].
pub type Result<T, E = McapLogError> = std::result::Result<T, E>;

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

#[derive(Debug)]
struct Pending {
    time_ns: u64,
    channel: usize,
    data: Vec<u8>,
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

/// The temporary path a log is written to before `finish()`: `<final>.<pid>.tmp`, so two
/// processes writing the same log never share a temporary file.
#[must_use]
pub fn temp_path_for(final_path: &Path) -> PathBuf {
    let mut name = final_path.as_os_str().to_owned();
    name.push(format!(".{}.tmp", std::process::id()));
    PathBuf::from(name)
}

/// Where an interrupted run's partial log goes: `<stem>.interrupted.mcap` beside `final_path`,
/// so a complete log at `final_path` is never replaced by a partial one.
#[must_use]
pub fn interrupted_path(final_path: &Path) -> PathBuf {
    let stem = final_path
        .file_stem()
        .map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
    final_path.with_file_name(format!("{stem}.interrupted.mcap"))
}

/// Removes the temporary files that a killed process left for `final_path` (and for its
/// interrupted twin): `<final>.<pid>.tmp` whose process no longer runs (Linux: no
/// `/proc/<pid>`; elsewhere: older than a day), and the legacy `<final>.tmp`. Returns how
/// many were removed; errors are ignored (a file another process removed first is fine).
pub fn clean_stale_temps(final_path: &Path) -> usize {
    let Some(dir) = final_path.parent() else {
        return 0;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let names: Vec<String> = [final_path.to_path_buf(), interrupted_path(final_path)]
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let proc_fs = Path::new("/proc/self").exists();
    let mut removed = 0;
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = names.iter().find_map(|n| file.strip_prefix(n.as_str())) else {
            continue;
        };
        let stale = if rest == ".tmp" {
            true
        } else if let Some(pid) = rest
            .strip_prefix('.')
            .and_then(|r| r.strip_suffix(".tmp"))
            .and_then(|p| p.parse::<u32>().ok())
        {
            if pid == std::process::id() {
                false
            } else if proc_fs {
                !Path::new(&format!("/proc/{pid}")).exists()
            } else {
                entry
                    .metadata()
                    .and_then(|m| m.modified())
                    .ok()
                    .and_then(|t| t.elapsed().ok())
                    .is_some_and(|age| age.as_secs() > 86_400)
            }
        } else {
            false
        };
        if stale && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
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
        let compression = match compression {
            LogCompression::Zstd => file::Compression::Zstd,
            LogCompression::None => file::Compression::None,
        };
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
                    cause: mcap_io(source),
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

    /// Bytes of JSON waiting in the time-order buffer.
    #[must_use]
    pub fn buffered_bytes(&self) -> usize {
        self.pending_bytes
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
            cause: mcap_io(source),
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
        let info = &mut self.channels[channel.0];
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
                cause: mcap_io(source),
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

    fn push(&mut self, channel: ChannelId, time_ns: u64, data: Vec<u8>) {
        self.pending_bytes += data.len();
        self.pending.push(Pending {
            time_ns,
            channel: channel.0,
            data,
        });
    }

    /// Buffers one message (any [`Serialize`] value, e.g. a [`serde_json::Value`]) at log time
    /// `time_ns` (publish time = log time).
    ///
    /// # Errors
    /// [`McapLogError::NonFinite`] for a NaN/inf/null anywhere in the message,
    /// [`McapLogError::OutOfOrder`] for a time before one already flushed,
    /// [`McapLogError::Json`] if the value cannot be serialised, [`McapLogError::Invalid`] for a
    /// foreign channel id.
    pub fn log<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelId,
        time_ns: u64,
        message: &T,
    ) -> Result<()> {
        self.check_time(channel, time_ns)?;
        let topic = || self.channels[channel.0].topic.clone();
        let value = serde_json::to_value(message).map_err(|source| McapLogError::Json {
            what: format!("cannot serialise a message on `{}`", topic()),
            cause: source,
        })?;
        if let Some(field) = first_non_finite(&value, &mut String::new()) {
            return Err(McapLogError::NonFinite {
                topic: topic(),
                time_ns,
                field,
            });
        }
        let data = serde_json::to_vec(&value).map_err(|source| McapLogError::Json {
            what: format!("cannot serialise a message on `{}`", topic()),
            cause: source,
        })?;
        self.push(channel, time_ns, data);
        Ok(())
    }

    /// Buffers one flat numeric record `{field0: values[0], …}` described by `schema`.
    ///
    /// # Errors
    /// [`McapLogError::Invalid`] if `values` does not match the schema's fields,
    /// [`McapLogError::NonFinite`] naming the first non-finite field, and the errors of
    /// [`log`](Self::log).
    pub fn log_flat(
        &mut self,
        channel: ChannelId,
        time_ns: u64,
        schema: &FlatSchema,
        values: &[f64],
    ) -> Result<()> {
        self.check_time(channel, time_ns)?;
        let value = schema.record(values).map_err(|err| match err {
            FlatRecordError::Length { expected, got } => McapLogError::Invalid {
                name: "values",
                reason: format!(
                    "schema `{}` has {expected} fields, got {got} values",
                    schema.name
                ),
            },
            FlatRecordError::NonFinite(field) => McapLogError::NonFinite {
                topic: self.channels[channel.0].topic.clone(),
                time_ns,
                field,
            },
        })?;
        let data = serde_json::to_vec(&value).map_err(|source| McapLogError::Json {
            what: format!("cannot serialise a `{}` record", schema.name),
            cause: source,
        })?;
        self.push(channel, time_ns, data);
        Ok(())
    }

    /// Writes every buffered message with log time `≤ time_ns`, in time order (ties in the
    /// order logged). Afterwards messages earlier than `time_ns` are refused.
    ///
    /// # Errors
    /// [`McapLogError::Mcap`] if a message cannot be written.
    pub fn flush_until(&mut self, time_ns: u64) -> Result<()> {
        self.pending.sort_by_key(|p| p.time_ns); // stable: ties keep their logging order
        let split = self.pending.partition_point(|p| p.time_ns <= time_ns);
        let ready: Vec<Pending> = self.pending.drain(..split).collect();
        self.flushed_ns = Some(self.flushed_ns.map_or(time_ns, |f| f.max(time_ns)));
        for p in ready {
            self.pending_bytes -= p.data.len();
            let info = &mut self.channels[p.channel];
            let sequence = info.sequence;
            info.sequence = info.sequence.wrapping_add(1);
            let Some(writer) = self.writer.as_mut() else {
                return Err(McapLogError::Invalid {
                    name: "self",
                    reason: "the log has already been finished or abandoned".into(),
                });
            };
            if let Err(source) = writer.message(info.mcap_id, sequence, p.time_ns, &p.data) {
                return Err(McapLogError::Mcap {
                    path: self.tmp_path.clone(),
                    what: format!("cannot write a message on `{}`", info.topic),
                    cause: mcap_io(source),
                });
            }
            self.message_count += 1;
        }
        Ok(())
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

    /// Flushes the buffer in time order, writes the summary, syncs the file and renames it to
    /// the final path. On any error the temporary file is removed and nothing is left at the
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

/// The first field of `value` that is `null` or a non-finite number, as a path.
fn first_non_finite(value: &Value, path: &mut String) -> Option<String> {
    match value {
        Value::Null => Some(if path.is_empty() {
            "(message)".into()
        } else {
            path.clone()
        }),
        Value::Number(n) => match n.as_f64() {
            Some(x) if x.is_finite() => None,
            _ => Some(path.clone()),
        },
        Value::Bool(_) | Value::String(_) => None,
        Value::Array(items) => items.iter().enumerate().find_map(|(i, item)| {
            let len = path.len();
            path.push_str(&format!("[{i}]"));
            let found = first_non_finite(item, path);
            path.truncate(len);
            found
        }),
        Value::Object(map) => map.iter().find_map(|(key, item)| {
            let len = path.len();
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(key);
            let found = first_non_finite(item, path);
            path.truncate(len);
            found
        }),
    }
}

#[cfg(test)]
mod tests;
