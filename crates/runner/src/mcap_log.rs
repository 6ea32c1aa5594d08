//! MCAP logging: zstd chunks, JSON-schema'd channels, Foxglove well-known schemas.
//!
//! ```text
//! McapLog::create("out/paper.mcap")        writes to out/paper.mcap.tmp
//!   .channel(topic, schema_name, schema)   once per topic (deduplicated by topic)
//!   .log(ch, time_ns, &msg) / .log_flat()  buffered, every number checked finite
//!   .flush_until(t_ns)                     optional: write what is ≤ t_ns, in time order
//!   .metadata(name, map) / .attach(..)     written at once (not time-ordered records)
//!   .finish()                              flush in time order, summary, fsync, rename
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
//! ## Foxglove
//! [`FRAME_TRANSFORMS_SCHEMA`] and [`scene_update_schema`] follow the official JSON schemas of
//! the foxglove-sdk repository (`schemas/jsonschema/FrameTransforms.json`, `SceneUpdate.json`)
//! and must be registered under the names [`FRAME_TRANSFORMS`] and [`SCENE_UPDATE`];
//! [`frame_transforms`] and [`arm_scene_update`] build matching messages. Flat numeric records
//! (loop signals) use a [`FlatSchema`].

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::LazyLock;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};
use serde::Serialize;
use serde_json::{Map, Value, json};

/// Schema name of Foxglove's `FrameTransforms` message.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// Schema name of Foxglove's `SceneUpdate` message.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
/// Schema encoding of every channel written here.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel written here.
pub const MESSAGE_ENCODING: &str = "json";

/// Everything that can go wrong while writing an MCAP log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum McapLogError {
    /// A file-system operation failed.
    #[error("MCAP log {}: {what}: {source}", path.display())]
    Io {
        /// The file concerned (the temporary or the final path).
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("MCAP log {}: {what}: {source}", path.display())]
    Mcap {
        /// The temporary file being written.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// The underlying error.
        source: mcap::McapError,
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
    /// A JSON schema is not valid JSON, or a message cannot be serialised.
    #[error("{what}: {source}")]
    Json {
        /// What was being converted.
        what: String,
        /// The underlying error.
        source: serde_json::Error,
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
    writer: Option<Writer<BufWriter<File>>>,
    channels: Vec<ChannelInfo>,
    by_topic: BTreeMap<String, usize>,
    schemas: BTreeMap<String, (u16, String)>,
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

/// The temporary path a log is written to before `finish()`: `<final>.tmp`.
#[must_use]
pub fn temp_path_for(final_path: &Path) -> PathBuf {
    let mut name = final_path.as_os_str().to_owned();
    name.push(".tmp");
    PathBuf::from(name)
}

impl McapLog {
    /// Starts a log that will appear at `final_path` when [`finish`](Self::finish) succeeds.
    /// Writes to `<final_path>.tmp` (replacing a stale one); the parent folder must exist.
    ///
    /// # Errors
    /// [`McapLogError::Io`] if the temporary file cannot be created, [`McapLogError::Mcap`] if
    /// the header cannot be written (the temporary file is then removed).
    pub fn create(final_path: impl AsRef<Path>) -> Result<Self> {
        let final_path = final_path.as_ref().to_path_buf();
        let tmp_path = temp_path_for(&final_path);
        let file = File::create(&tmp_path).map_err(|source| McapLogError::Io {
            path: tmp_path.clone(),
            what: "cannot create the temporary file",
            source,
        })?;
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .profile("");
        match Writer::with_options(BufWriter::new(file), options) {
            Ok(writer) => Ok(Self {
                final_path,
                tmp_path,
                writer: Some(writer),
                channels: Vec::new(),
                by_topic: BTreeMap::new(),
                schemas: BTreeMap::new(),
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
                    source,
                })
            }
        }
    }

    /// The path the file will have after a successful [`finish`](Self::finish).
    #[must_use]
    pub fn final_path(&self) -> &Path {
        &self.final_path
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

    fn writer(&mut self) -> Result<&mut Writer<BufWriter<File>>> {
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

        move |source| McapLogError::Mcap { path, what, source }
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
        serde_json::from_str::<Value>(json_schema).map_err(|source| McapLogError::Json {
            what: format!("JSON schema `{schema_name}` is not valid JSON"),
            source,
        })?;
        let schema_id = match self.schemas.get(schema_name) {
            Some((id, data)) if data == json_schema => *id,
            Some(_) => {
                return Err(McapLogError::Conflict {
                    what: "schema",
                    name: schema_name.into(),
                    reason: "already registered with a different JSON schema".into(),
                });
            }
            None => {
                let err = self.mcap_err(format!("cannot add schema `{schema_name}`"));
                let id = self
                    .writer()?
                    .add_schema(schema_name, SCHEMA_ENCODING, json_schema.as_bytes())
                    .map_err(err)?;
                self.schemas
                    .insert(schema_name.into(), (id, json_schema.into()));
                id
            }
        };
        let err = self.mcap_err(format!("cannot add channel `{topic}`"));
        let mcap_id = self
            .writer()?
            .add_channel(schema_id, topic, MESSAGE_ENCODING, &BTreeMap::new())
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
            source,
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
            source,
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
            source,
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
            let header = MessageHeader {
                channel_id: info.mcap_id,
                sequence: info.sequence,
                log_time: p.time_ns,
                publish_time: p.time_ns,
            };
            info.sequence = info.sequence.wrapping_add(1);
            let Some(writer) = self.writer.as_mut() else {
                return Err(McapLogError::Invalid {
                    name: "self",
                    reason: "the log has already been finished or abandoned".into(),
                });
            };
            if let Err(source) = writer.write_to_known_channel(&header, &p.data) {
                return Err(McapLogError::Mcap {
                    path: self.tmp_path.clone(),
                    what: format!("cannot write a message on `{}`", info.topic),
                    source,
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
        self.writer()?
            .write_metadata(&Metadata {
                name: name.into(),
                metadata: map,
            })
            .map_err(err)
    }

    /// Writes an attachment (e.g. the scene file, `media_type = "application/toml"`).
    ///
    /// # Errors
    /// [`McapLogError::Mcap`] if the record cannot be written.
    pub fn attach(&mut self, name: &str, media_type: &str, bytes: &[u8]) -> Result<()> {
        let err = self.mcap_err(format!("cannot write attachment `{name}`"));
        self.writer()?
            .attach(&Attachment {
                log_time: 0,
                create_time: 0,
                name: name.into(),
                media_type: media_type.into(),
                data: std::borrow::Cow::Borrowed(bytes),
            })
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
        self.writer()?.finish().map_err(err)?;
        let Some(writer) = self.writer.take() else {
            return Err(McapLogError::Invalid {
                name: "self",
                reason: "the log has already been finished".into(),
            });
        };
        let io = |what: &'static str, path: &Path| {
            let path = path.to_path_buf();
            move |source| McapLogError::Io { path, what, source }
        };
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| io("cannot flush the file", &self.tmp_path)(e.into_error()))?;
        file.sync_all()
            .map_err(io("cannot sync the file", &self.tmp_path))?;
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
        if let Some(writer) = self.writer.take() {
            // `into_inner` releases the file without writing a summary.
            drop(writer.into_inner());
        }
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

/// Why a [`FlatSchema`] record could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FlatRecordError {
    /// Wrong number of values.
    Length {
        /// Number of fields in the schema.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// The named field is NaN or infinite.
    NonFinite(String),
}

/// A JSON schema for a flat record of numbers, e.g. the loop signals
/// `{t, r, r_filtered, y, u, d, e, …}`; every field is a required `number`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FlatSchema {
    /// Schema name (e.g. `flexarm.LoopSignals`).
    pub name: String,
    /// Field names, in order.
    pub fields: Vec<String>,
    /// Optional per-field descriptions (unit, meaning), same length as `fields` or empty.
    pub descriptions: Vec<String>,
}

impl FlatSchema {
    /// A schema `name` with the given numeric fields.
    ///
    /// # Errors
    /// [`McapLogError::Invalid`] for an empty or duplicated field name.
    pub fn new(name: &str, fields: &[&str]) -> Result<Self> {
        let mut seen = std::collections::BTreeSet::new();
        for f in fields {
            if f.is_empty() || !seen.insert(*f) {
                return Err(McapLogError::Invalid {
                    name: "fields",
                    reason: format!("field name `{f}` is empty or repeated in schema `{name}`"),
                });
            }
        }
        Ok(Self {
            name: name.into(),
            fields: fields.iter().map(|f| (*f).to_string()).collect(),
            descriptions: Vec::new(),
        })
    }

    /// Adds descriptions (unit and meaning) of the fields, in the same order.
    ///
    /// # Errors
    /// [`McapLogError::Invalid`] if the number of descriptions differs from the fields.
    pub fn with_descriptions(mut self, descriptions: &[&str]) -> Result<Self> {
        if descriptions.len() != self.fields.len() {
            return Err(McapLogError::Invalid {
                name: "descriptions",
                reason: format!(
                    "{} descriptions for {} fields",
                    descriptions.len(),
                    self.fields.len()
                ),
            });
        }
        self.descriptions = descriptions.iter().map(|d| (*d).to_string()).collect();
        Ok(self)
    }

    /// The JSON schema text (draft 2020-12 object with required number properties).
    #[must_use]
    pub fn json_schema(&self) -> String {
        let mut properties = Map::new();
        for (i, f) in self.fields.iter().enumerate() {
            let mut p = Map::new();
            p.insert("type".into(), json!("number"));
            if let Some(d) = self.descriptions.get(i) {
                p.insert("description".into(), json!(d));
            }
            properties.insert(f.clone(), Value::Object(p));
        }
        json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": self.name,
            "type": "object",
            "properties": properties,
            "required": self.fields,
            "additionalProperties": false,
        })
        .to_string()
    }

    /// The record `{fields[i]: values[i]}`.
    ///
    /// # Errors
    /// [`FlatRecordError`] for a length mismatch or a non-finite value.
    pub fn record(&self, values: &[f64]) -> Result<Value, FlatRecordError> {
        if values.len() != self.fields.len() {
            return Err(FlatRecordError::Length {
                expected: self.fields.len(),
                got: values.len(),
            });
        }
        let mut map = Map::new();
        for (f, &v) in self.fields.iter().zip(values) {
            let n = serde_json::Number::from_f64(v)
                .ok_or_else(|| FlatRecordError::NonFinite(f.clone()))?;
            map.insert(f.clone(), Value::Number(n));
        }
        Ok(Value::Object(map))
    }
}

/// `{sec, nsec}` of a nanosecond time (Foxglove `time`).
#[must_use]
pub fn timestamp(time_ns: u64) -> Value {
    json!({ "sec": time_ns / 1_000_000_000, "nsec": time_ns % 1_000_000_000 })
}

/// One child frame's pose in its parent: `(parent, child, [x, y, z] m, [qx, qy, qz, qw])`.
pub type FramePose<'a> = (&'a str, &'a str, [f64; 3], [f64; 4]);

/// A `foxglove.FrameTransforms` message with one transform per entry, all stamped `time_ns`.
#[must_use]
pub fn frame_transforms(time_ns: u64, poses: &[FramePose<'_>]) -> Value {
    let transforms: Vec<Value> = poses
        .iter()
        .map(|(parent, child, t, q)| {
            json!({
                "timestamp": timestamp(time_ns),
                "parent_frame_id": parent,
                "child_frame_id": child,
                "translation": { "x": t[0], "y": t[1], "z": t[2] },
                "rotation": { "x": q[0], "y": q[1], "z": q[2], "w": q[3] },
            })
        })
        .collect();
    json!({ "transforms": transforms })
}

/// One link drawn by [`arm_scene_update`]: `(frame_id, length_m, radius_m)`.
pub type LinkShape<'a> = (&'a str, f64, f64);

/// A `foxglove.SceneUpdate` drawing each link in its own frame (frame-locked, so it moves with
/// the frame's [`frame_transforms`]): the hub (first entry) as a cylinder about the frame's
/// z axis, every other link as a box of `length_m × 2 radius_m × 2 radius_m` extending along
/// the frame's +x axis from the joint at the frame origin.
#[must_use]
pub fn arm_scene_update(time_ns: u64, links: &[LinkShape<'_>]) -> Value {
    let entities: Vec<Value> = links
        .iter()
        .enumerate()
        .map(|(i, (frame_id, length_m, radius_m))| {
            let identity = json!({ "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 });
            let (cubes, cylinders) = if i == 0 {
                let cylinder = json!({
                    "pose": { "position": { "x": 0.0, "y": 0.0, "z": 0.0 }, "orientation": identity },
                    "size": { "x": 2.0 * radius_m, "y": 2.0 * radius_m, "z": *length_m },
                    "bottom_scale": 1.0,
                    "top_scale": 1.0,
                    "color": { "r": 0.3, "g": 0.3, "b": 0.35, "a": 1.0 },
                });
                (vec![], vec![cylinder])
            } else {
                let shade = if i % 2 == 0 { 0.55 } else { 0.8 };
                let cube = json!({
                    "pose": { "position": { "x": length_m / 2.0, "y": 0.0, "z": 0.0 }, "orientation": identity },
                    "size": { "x": *length_m, "y": 2.0 * radius_m, "z": 2.0 * radius_m },
                    "color": { "r": 0.95, "g": shade, "b": 0.1, "a": 1.0 },
                });
                (vec![cube], vec![])
            };
            json!({
                "timestamp": timestamp(time_ns),
                "frame_id": frame_id,
                "id": format!("link/{frame_id}"),
                "lifetime": { "sec": 0, "nsec": 0 },
                "frame_locked": true,
                "metadata": [],
                "arrows": [],
                "cubes": cubes,
                "spheres": [],
                "cylinders": cylinders,
                "lines": [],
                "triangles": [],
                "texts": [],
                "models": [],
            })
        })
        .collect();
    json!({ "deletions": [], "entities": entities })
}

// ---- Foxglove JSON schemas (field names and types as in foxglove-sdk schemas/jsonschema) ----

fn time_schema(description: &str) -> Value {
    json!({
        "type": "object", "title": "time", "description": description,
        "properties": {
            "sec": { "type": "integer", "minimum": 0 },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 },
        },
    })
}

fn duration_schema(description: &str) -> Value {
    json!({
        "type": "object", "title": "duration", "description": description,
        "properties": {
            "sec": { "type": "integer" },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 },
        },
    })
}

fn object(title: &str, description: &str, properties: Value, required: &[&str]) -> Value {
    json!({
        "title": title, "description": description, "type": "object",
        "properties": properties, "required": required,
    })
}

fn vector3(description: &str) -> Value {
    let n = json!({ "type": "number" });
    object(
        "foxglove.Vector3",
        description,
        json!({ "x": n, "y": n, "z": n }),
        &["x", "y", "z"],
    )
}

fn point3() -> Value {
    let n = json!({ "type": "number" });
    object(
        "foxglove.Point3",
        "A point representing a position in 3D space",
        json!({ "x": n, "y": n, "z": n }),
        &["x", "y", "z"],
    )
}

fn quaternion(description: &str) -> Value {
    let n = json!({ "type": "number" });
    object(
        "foxglove.Quaternion",
        description,
        json!({ "x": n, "y": n, "z": n, "w": n }),
        &["x", "y", "z", "w"],
    )
}

fn color(description: &str) -> Value {
    let n = json!({ "type": "number" });
    object(
        "foxglove.Color",
        description,
        json!({ "r": n, "g": n, "b": n, "a": n }),
        &["r", "g", "b", "a"],
    )
}

fn pose(description: &str) -> Value {
    object(
        "foxglove.Pose",
        description,
        json!({
            "position": vector3("Point denoting position in 3D space"),
            "orientation": quaternion("Quaternion denoting orientation in 3D space"),
        }),
        &["position", "orientation"],
    )
}

fn array(items: Value, description: &str) -> Value {
    json!({ "type": "array", "items": items, "description": description })
}

fn index_array() -> Value {
    array(
        json!({ "type": "integer", "minimum": 0 }),
        "Indices into the `points` and `colors` attribute arrays",
    )
}

fn scene_entity_schema() -> Value {
    let n = json!({ "type": "number" });
    let b = json!({ "type": "boolean" });
    let s = json!({ "type": "string" });
    let arrow = object(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        json!({
            "pose": pose("Position of the arrow's tail and orientation of the arrow"),
            "shaft_length": n, "shaft_diameter": n, "head_length": n, "head_diameter": n,
            "color": color("Color of the arrow"),
        }),
        &[
            "pose",
            "shaft_length",
            "shaft_diameter",
            "head_length",
            "head_diameter",
            "color",
        ],
    );
    let cube = object(
        "foxglove.CubePrimitive",
        "A primitive representing a cube or rectangular prism",
        json!({
            "pose": pose("Position of the center of the cube and orientation of the cube"),
            "size": vector3("Size of the cube along each axis"),
            "color": color("Color of the cube"),
        }),
        &["pose", "size", "color"],
    );
    let sphere = object(
        "foxglove.SpherePrimitive",
        "A primitive representing a sphere or ellipsoid",
        json!({
            "pose": pose("Position of the center of the sphere and orientation of the sphere"),
            "size": vector3("Size (diameter) of the sphere along each axis"),
            "color": color("Color of the sphere"),
        }),
        &["pose", "size", "color"],
    );
    let cylinder = object(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        json!({
            "pose": pose("Position of the center of the cylinder and orientation of the cylinder. The flat face(s) are perpendicular to the z-axis."),
            "size": vector3("Size of the cylinder's bounding box"),
            "bottom_scale": n, "top_scale": n,
            "color": color("Color of the cylinder"),
        }),
        &["pose", "size", "bottom_scale", "top_scale", "color"],
    );
    let line_type = json!({
        "title": "foxglove.LineType", "description": "Drawing primitive to use for lines",
        "oneOf": [
            { "title": "LINE_STRIP", "const": 0 },
            { "title": "LINE_LOOP", "const": 1 },
            { "title": "LINE_LIST", "const": 2 },
        ],
    });
    let line = object(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        json!({
            "type": line_type,
            "pose": pose("Origin of lines relative to reference frame"),
            "thickness": n, "scale_invariant": b,
            "points": array(point3(), "Points along the line"),
            "color": color("Solid color to use for the whole line. Ignored if `colors` is non-empty."),
            "colors": array(color("A color in RGBA format"), "Per-point colors"),
            "indices": index_array(),
        }),
        &[
            "type",
            "pose",
            "thickness",
            "scale_invariant",
            "points",
            "color",
            "colors",
            "indices",
        ],
    );
    let triangles = object(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        json!({
            "pose": pose("Origin of triangles relative to reference frame"),
            "points": array(point3(), "Vertices to use for triangles"),
            "color": color("Solid color to use for the whole shape. Ignored if `colors` is non-empty."),
            "colors": array(color("A color in RGBA format"), "Per-vertex colors"),
            "indices": index_array(),
        }),
        &["pose", "points", "color", "colors", "indices"],
    );
    let text = object(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        json!({
            "pose": pose("Position of the center of the text box and orientation of the text"),
            "billboard": b, "font_size": n, "scale_invariant": b,
            "color": color("Color of the text"),
            "text": s,
        }),
        &[
            "pose",
            "billboard",
            "font_size",
            "scale_invariant",
            "color",
            "text",
        ],
    );
    let model = object(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        json!({
            "pose": pose("Origin of model relative to reference frame"),
            "scale": vector3("Scale factor to apply to the model along each axis"),
            "color": color("Solid color to use for the whole model if `override_color` is true."),
            "override_color": b, "url": s, "media_type": s,
            "data": { "type": "string", "contentEncoding": "base64" },
        }),
        &[
            "pose",
            "scale",
            "color",
            "override_color",
            "url",
            "media_type",
            "data",
        ],
    );
    let key_value = object(
        "foxglove.KeyValuePair",
        "A key with its associated value",
        json!({ "key": s, "value": s }),
        &["key", "value"],
    );
    object(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene. An entity may be composed of multiple primitives which all share the same frame of reference.",
        json!({
            "timestamp": time_schema("Timestamp of the entity"),
            "frame_id": s, "id": s,
            "lifetime": duration_schema("Length of time (relative to `timestamp`) after which the entity should be automatically removed. Zero value indicates the entity should remain visible until it is replaced or deleted."),
            "frame_locked": b,
            "metadata": array(key_value, "Additional user-provided metadata associated with the entity"),
            "arrows": array(arrow, "Arrow primitives"),
            "cubes": array(cube, "Cube primitives"),
            "spheres": array(sphere, "Sphere primitives"),
            "cylinders": array(cylinder, "Cylinder primitives"),
            "lines": array(line, "Line primitives"),
            "triangles": array(triangles, "Triangle list primitives"),
            "texts": array(text, "Text primitives"),
            "models": array(model, "Model primitives"),
        }),
        &[
            "timestamp",
            "frame_id",
            "id",
            "lifetime",
            "frame_locked",
            "metadata",
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
            "texts",
            "models",
        ],
    )
}

static SCENE_UPDATE_SCHEMA: LazyLock<String> = LazyLock::new(|| {
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        json!({
            "timestamp": time_schema("Timestamp of the deletion. Only matching entities earlier than this timestamp will be deleted."),
            "type": {
                "title": "foxglove.SceneEntityDeletionType",
                "description": "Type of deletion action to perform",
                "oneOf": [
                    { "title": "MATCHING_ID", "const": 0 },
                    { "title": "ALL", "const": 1 },
                ],
            },
            "id": { "type": "string" },
        }),
        &["timestamp", "type", "id"],
    );
    let mut schema = object(
        SCENE_UPDATE,
        "An update to the entities displayed in a 3D scene",
        json!({
            "deletions": array(deletion, "Scene entities to delete"),
            "entities": array(scene_entity_schema(), "Scene entities to add or replace"),
        }),
        &["deletions", "entities"],
    );
    if let Value::Object(map) = &mut schema {
        map.insert(
            "$comment".into(),
            json!("Follows foxglove-sdk schemas/jsonschema/SceneUpdate.json"),
        );
    }
    schema.to_string()
});

/// The JSON schema of `foxglove.SceneUpdate` (register it under [`SCENE_UPDATE`]).
#[must_use]
pub fn scene_update_schema() -> &'static str {
    SCENE_UPDATE_SCHEMA.as_str()
}

/// The JSON schema of `foxglove.FrameTransforms` (register it under [`FRAME_TRANSFORMS`]),
/// as in foxglove-sdk `schemas/jsonschema/FrameTransforms.json` (descriptions shortened).
pub const FRAME_TRANSFORMS_SCHEMA: &str = r#"{
  "title": "foxglove.FrameTransforms",
  "description": "An array of FrameTransform messages",
  "type": "object",
  "properties": {
    "transforms": {
      "type": "array",
      "description": "Array of transforms",
      "items": {
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space. Foxglove applies the translation first and then the rotation.",
        "type": "object",
        "properties": {
          "timestamp": {
            "type": "object",
            "title": "time",
            "properties": {
              "sec": { "type": "integer", "minimum": 0 },
              "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
            },
            "description": "Timestamp of transform"
          },
          "parent_frame_id": { "type": "string", "description": "Name of the parent frame" },
          "child_frame_id": { "type": "string", "description": "Name of the child frame" },
          "translation": {
            "title": "foxglove.Vector3",
            "description": "Translation component of the transform, representing the position of the child frame's origin in the parent frame.",
            "type": "object",
            "properties": {
              "x": { "type": "number" },
              "y": { "type": "number" },
              "z": { "type": "number" }
            },
            "required": ["x", "y", "z"]
          },
          "rotation": {
            "title": "foxglove.Quaternion",
            "description": "Rotation component of the transform, representing the orientation of the child frame in the parent frame",
            "type": "object",
            "properties": {
              "x": { "type": "number" },
              "y": { "type": "number" },
              "z": { "type": "number" },
              "w": { "type": "number" }
            },
            "required": ["x", "y", "z", "w"]
          }
        },
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]
      }
    }
  },
  "required": ["transforms"]
}"#;

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal JSON-schema checker (type, properties, required, items, oneOf const,
    /// additionalProperties false): enough to check our messages against our schemas.
    fn conforms(schema: &Value, value: &Value, path: &str) -> Result<(), String> {
        if let Some(one_of) = schema.get("oneOf").and_then(Value::as_array) {
            return if one_of.iter().any(|c| c.get("const") == Some(value)) {
                Ok(())
            } else {
                Err(format!("{path}: {value} matches no oneOf const"))
            };
        }
        let ty = schema.get("type").and_then(Value::as_str).unwrap_or("any");
        let ok = match ty {
            "object" => value.is_object(),
            "array" => value.is_array(),
            "number" => value.is_number(),
            "integer" => value.is_u64() || value.is_i64(),
            "string" => value.is_string(),
            "boolean" => value.is_boolean(),
            _ => true,
        };
        if !ok {
            return Err(format!("{path}: expected {ty}, got {value}"));
        }
        if let Some(req) = schema.get("required").and_then(Value::as_array) {
            for r in req {
                let key = r.as_str().unwrap_or_default();
                if value.get(key).is_none() {
                    return Err(format!("{path}: missing required `{key}`"));
                }
            }
        }
        if let (Some(props), Some(obj)) = (
            schema.get("properties").and_then(Value::as_object),
            value.as_object(),
        ) {
            for (k, v) in obj {
                match props.get(k) {
                    Some(p) => conforms(p, v, &format!("{path}.{k}"))?,
                    None if schema.get("additionalProperties") == Some(&json!(false)) => {
                        return Err(format!("{path}: unexpected `{k}`"));
                    }
                    None => return Err(format!("{path}: `{k}` is not in the official schema")),
                }
            }
        }
        if let (Some(items), Some(arr)) = (schema.get("items"), value.as_array()) {
            for (i, v) in arr.iter().enumerate() {
                conforms(items, v, &format!("{path}[{i}]"))?;
            }
        }
        Ok(())
    }

    #[test]
    fn frame_transforms_conform_to_their_schema() {
        let schema: Value = serde_json::from_str(FRAME_TRANSFORMS_SCHEMA).expect("json");
        let msg = frame_transforms(
            1_500_000_001,
            &[("world", "hub", [0.0, 0.0, 0.0], [0.0, 0.0, 0.38, 0.92])],
        );
        conforms(&schema, &msg, "").expect("conforms");
        assert_eq!(
            msg["transforms"][0]["timestamp"],
            json!({"sec": 1, "nsec": 500_000_001})
        );
        let bad = json!({"transforms": [{"parent_frame_id": "world"}]});
        assert!(conforms(&schema, &bad, "").is_err());
    }

    #[test]
    fn scene_update_conforms_to_its_schema() {
        let schema: Value = serde_json::from_str(scene_update_schema()).expect("json");
        assert_eq!(schema["title"], SCENE_UPDATE);
        let msg = arm_scene_update(
            0,
            &[
                ("hub", 0.05, 0.08),
                ("link1", 0.5, 0.01),
                ("link2", 0.5, 0.01),
            ],
        );
        conforms(&schema, &msg, "").expect("conforms");
        let entities = msg["entities"].as_array().expect("entities");
        assert_eq!(entities.len(), 3);
        assert_eq!(entities[0]["cylinders"].as_array().map(Vec::len), Some(1));
        assert_eq!(entities[1]["cubes"][0]["size"]["x"], json!(0.5));
        assert_eq!(
            entities[1]["cubes"][0]["pose"]["position"]["x"],
            json!(0.25)
        );
        let mut bad = msg.clone();
        bad["entities"][0]["frame_locked"] = json!("yes");
        assert!(conforms(&schema, &bad, "").is_err());
    }

    #[test]
    fn flat_schema_builds_a_required_number_record() {
        let s = FlatSchema::new("flexarm.Loop", &["t", "y"]).expect("schema");
        let schema: Value = serde_json::from_str(&s.json_schema()).expect("json");
        let rec = s.record(&[0.5, 1.0]).expect("record");
        conforms(&schema, &rec, "").expect("conforms");
        assert!(conforms(&schema, &json!({"t": 0.5}), "").is_err());
        assert_eq!(
            s.record(&[f64::NAN, 1.0]),
            Err(FlatRecordError::NonFinite("t".into()))
        );
        assert_eq!(
            s.record(&[1.0]),
            Err(FlatRecordError::Length {
                expected: 2,
                got: 1
            })
        );
        assert!(FlatSchema::new("x", &["a", "a"]).is_err());
    }

    #[test]
    fn non_finite_paths_name_the_field() {
        let v = serde_json::to_value(json!({"a": {"b": [1.0, f64::NAN]}})).expect("value");
        assert_eq!(
            first_non_finite(&v, &mut String::new()).as_deref(),
            Some("a.b[1]")
        );
        assert_eq!(first_non_finite(&json!({"a": 1}), &mut String::new()), None);
    }

    #[test]
    fn temp_path_appends_tmp() {
        assert_eq!(
            temp_path_for(Path::new("out/a.mcap")),
            PathBuf::from("out/a.mcap.tmp")
        );
    }
}
