//! The buffered path of [`McapLog`]: messages given as values ([`McapLog::log`]) or flat
//! records ([`McapLog::log_flat`]), checked finite, held until [`McapLog::flush_until`] (or
//! [`McapLog::finish`]) writes them sorted by log time. For callers that produce messages out
//! of time order; the streamed run goes through [`McapLog::write_now`] instead.
//!
//! JSON has no NaN or infinity (`serde_json` silently writes them as `null`), so every
//! message is checked: a non-finite number, or any `null` (which is how a NaN arrives after
//! conversion to a [`serde_json::Value`]), is refused with [`McapLogError::NonFinite`] naming
//! the field. Leave absent optional fields out of messages
//! (`#[serde(skip_serializing_if = ...)]`).

use serde::Serialize;
use serde_json::Value;

use super::super::flat::{FlatRecordError, FlatSchema};
use super::{ChannelId, McapLog, McapLogError, Result};

/// A message waiting in the time-order buffer.
#[derive(Debug)]
pub(super) struct Pending {
    pub(super) time_ns: u64,
    pub(super) channel: usize,
    pub(super) data: Vec<u8>,
}

impl McapLog {
    /// Bytes of JSON waiting in the time-order buffer.
    #[must_use]
    pub fn buffered_bytes(&self) -> usize {
        self.pending_bytes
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
            self.write_message(p.channel, p.time_ns, &p.data)?;
        }
        Ok(())
    }
}

/// The first field of `value` that is `null` or a non-finite number, as a path.
pub(super) fn first_non_finite(value: &Value, path: &mut String) -> Option<String> {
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
