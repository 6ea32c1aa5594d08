//! The MCAP file format, written directly: the records of the open chunk are serialised into
//! one buffer on the caller's thread (no per-field writes), and each full chunk is compressed
//! (zstd, one call per chunk with a reused context) and written by a **compression thread**,
//! so the merge that feeds the log and the compression overlap on two cores. Memory is
//! bounded: at most [`QUEUED_CHUNKS`] chunks wait for the compression thread.
//!
//! ```text
//! caller (McapLog)                              compression thread
//!   schema/channel/message records ─▶ chunk buffer ─(full: bounded channel)─▶ zstd ─▶ Chunk +
//!                                                                            MessageIndex records
//!   metadata / attachment / finish: join the thread, then write directly (later chunks,
//!                                   data end, summary, summary offsets, footer)
//! ```
//!
//! Layout (MCAP v0, as the specification at mcap.dev describes it): magic, Header, Chunks (each
//! followed by its MessageIndex records; schemas and channels inside the chunks, before their
//! first message), Metadata, Attachments, DataEnd (data-section CRC), then the summary
//! (Schemas, Channels, Statistics, ChunkIndexes, AttachmentIndexes, MetadataIndexes), the
//! SummaryOffsets, Footer (summary CRC) and magic. Every CRC is CRC-32 (IEEE). The output is a
//! function of the calls only (chunk boundaries by size, single-threaded zstd), so a seeded
//! scene gives the same bytes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use super::LogCompression;

/// Target uncompressed size of a chunk (bytes): a chunk is closed once it exceeds this.
pub(crate) const CHUNK_BYTES: usize = 1 << 20;
/// Chunks that may wait for the compression thread before the caller blocks.
pub(crate) const QUEUED_CHUNKS: usize = 2;
/// zstd level of the chunks.
pub(crate) const ZSTD_LEVEL: i32 = 1;

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Little-endian record-field serialisation into a byte buffer.
trait Put {
    fn u8(&mut self, v: u8);
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    fn str(&mut self, s: &str);
    fn map(&mut self, m: &BTreeMap<String, String>);
}

impl Put for Vec<u8> {
    fn u8(&mut self, v: u8) {
        self.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u32(len32(s.len()));
        self.extend_from_slice(s.as_bytes());
    }
    fn map(&mut self, m: &BTreeMap<String, String>) {
        let len: usize = m.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
        self.u32(len32(len));
        for (k, v) in m {
            self.str(k);
            self.str(v);
        }
    }
}

/// A length MCAP stores as `u32`. Every string, map and schema that reaches a record went
/// through [`fits_u32`] when it was added, and the counts are bounded by the chunk size and
/// the u16 ids, so the saturation is never reached.
fn len32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// Refuses a string, map or schema whose length MCAP cannot store (a `u32` prefix).
fn fits_u32(what: &str, n: usize) -> io::Result<()> {
    if u32::try_from(n).is_ok() {
        Ok(())
    } else {
        Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{what} is {n} bytes; an MCAP record holds at most 4294967295"),
        ))
    }
}

/// One record: opcode, `u64` length, `body`.
fn record(out: &mut Vec<u8>, opcode: u8, body: &[u8]) {
    out.u8(opcode);
    out.u64(body.len() as u64);
    out.extend_from_slice(body);
}

/// The file with its position and the running CRC of everything written.
struct Output {
    w: BufWriter<File>,
    pos: u64,
    crc: crc32fast::Hasher,
}

impl Output {
    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.w.write_all(bytes)?;
        self.crc.update(bytes);
        self.pos += bytes.len() as u64;
        Ok(())
    }
}

struct ChunkIndex {
    start_ns: u64,
    end_ns: u64,
    offset: u64,
    length: u64,
    index_offsets: Vec<(u16, u64)>,
    index_length: u64,
    compression: &'static str,
    compressed: u64,
    uncompressed: u64,
}

/// A closed chunk on its way to the compression thread.
struct ChunkJob {
    records: Vec<u8>,
    start_ns: u64,
    end_ns: u64,
    /// Per channel (ascending id): `(log_time, offset in records)` of its messages.
    indexes: Vec<(u16, Vec<(u64, u64)>)>,
}

/// What the compression thread owns and hands back when joined.
struct Sink {
    out: Output,
    chunks: Vec<ChunkIndex>,
    /// `None`: chunks are stored uncompressed.
    zstd: Option<zstd::bulk::Compressor<'static>>,
    scratch: Vec<u8>,
}

impl Sink {
    fn write_chunk(&mut self, job: &ChunkJob) -> io::Result<()> {
        self.scratch.clear();
        let (compression, stored): (&'static str, &[u8]) = match self.zstd.as_mut() {
            Some(zstd) => {
                let bound = zstd::zstd_safe::compress_bound(job.records.len());
                self.scratch.reserve(bound);
                zstd.compress_to_buffer(&job.records, &mut self.scratch)?;
                ("zstd", &self.scratch)
            }
            None => ("", &job.records),
        };
        let stored_len = stored.len();
        let crc = crc32fast::hash(&job.records);
        let mut head = Vec::with_capacity(64);
        head.u8(op::CHUNK);
        let body_len = 8 + 8 + 8 + 4 + (4 + compression.len()) + 8 + stored_len;
        head.u64(body_len as u64);
        head.u64(job.start_ns);
        head.u64(job.end_ns);
        head.u64(job.records.len() as u64);
        head.u32(crc);
        head.str(compression);
        head.u64(stored_len as u64);
        let offset = self.out.pos;
        self.out.write(&head)?;
        if self.zstd.is_some() {
            self.out.write(&self.scratch)?;
        } else {
            self.out.write(&job.records)?;
        }
        let length = self.out.pos - offset;
        let mut index = Vec::new();
        let mut index_offsets = Vec::with_capacity(job.indexes.len());
        for (channel, entries) in &job.indexes {
            index_offsets.push((*channel, self.out.pos + index.len() as u64));
            let mut body = Vec::with_capacity(6 + 16 * entries.len());
            body.u16(*channel);
            body.u32(len32(16 * entries.len()));
            for (t, o) in entries {
                body.u64(*t);
                body.u64(*o);
            }
            record(&mut index, op::MESSAGE_INDEX, &body);
        }
        self.out.write(&index)?;
        self.chunks.push(ChunkIndex {
            start_ns: job.start_ns,
            end_ns: job.end_ns,
            offset,
            length,
            index_offsets,
            index_length: index.len() as u64,
            compression,
            compressed: stored_len as u64,
            uncompressed: job.records.len() as u64,
        });
        Ok(())
    }
}

/// The compression thread: writes every chunk it receives until the channel closes, handing
/// the emptied buffers back through `recycle` (no fresh pages per chunk); returns the sink and
/// the result. It stops at the first error, so the caller's next send fails and joins it for
/// that error at once instead of at the end of the run.
fn compress_loop(
    mut sink: Sink,
    rx: Receiver<ChunkJob>,
    recycle: Sender<Vec<u8>>,
) -> (Sink, io::Result<()>) {
    for job in rx {
        let result = sink.write_chunk(&job);
        let mut records = job.records;
        records.clear();
        let _ = recycle.send(records);
        if result.is_err() {
            return (sink, result);
        }
    }
    (sink, Ok(()))
}

struct SchemaRec {
    id: u16,
    name: String,
    encoding: String,
    data: Vec<u8>,
}

struct ChannelRec {
    id: u16,
    schema_id: u16,
    topic: String,
    message_encoding: String,
}

/// The compression thread's queue and handle.
type Worker = (SyncSender<ChunkJob>, JoinHandle<(Sink, io::Result<()>)>);

/// An MCAP file being written (see the [module documentation](self)).
pub(crate) struct McapFile {
    /// The compression thread and its queue while messages are written.
    worker: Option<Worker>,
    /// The sink once the thread has been joined (metadata, attachments, summary).
    joined: Option<Sink>,
    /// Chunk buffers handed back by the compression thread.
    recycled: Receiver<Vec<u8>>,
    chunk: Vec<u8>,
    chunk_times: Option<(u64, u64)>,
    /// Per channel id: `(log_time, offset)` of its messages in the open chunk.
    chunk_index: Vec<Vec<(u64, u64)>>,
    schemas: Vec<SchemaRec>,
    channels: Vec<ChannelRec>,
    /// Messages per channel id.
    channel_counts: Vec<u64>,
    times: Option<(u64, u64)>,
    metadata_index: Vec<(u64, u64, String)>,
    attachment_index: Vec<(u64, u64, u64, u64, u64, String, String)>,
}

fn worker_gone() -> io::Error {
    io::Error::other("the MCAP compression thread stopped")
}

impl McapFile {
    /// Writes the magic and the header to `file` and starts the compression thread.
    pub(crate) fn new(
        file: File,
        profile: &str,
        library: &str,
        compression: LogCompression,
    ) -> io::Result<Self> {
        let mut out = Output {
            w: BufWriter::with_capacity(1 << 16, file),
            pos: 0,
            crc: crc32fast::Hasher::new(),
        };
        let mut head = MAGIC.to_vec();
        let mut body = Vec::new();
        body.str(profile);
        body.str(library);
        record(&mut head, op::HEADER, &body);
        out.write(&head)?;
        let sink = Sink {
            out,
            chunks: Vec::new(),
            zstd: match compression {
                LogCompression::Zstd => Some(zstd::bulk::Compressor::new(ZSTD_LEVEL)?),
                LogCompression::None => None,
            },
            scratch: Vec::new(),
        };
        let (tx, rx) = sync_channel(QUEUED_CHUNKS);
        let (recycle, recycled) = channel();
        let handle = std::thread::Builder::new()
            .name("mcap-zstd".into())
            .spawn(move || compress_loop(sink, rx, recycle))?;
        Ok(Self {
            worker: Some((tx, handle)),
            joined: None,
            recycled,
            chunk: Vec::with_capacity(CHUNK_BYTES + (CHUNK_BYTES >> 3)),
            chunk_times: None,
            chunk_index: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            channel_counts: Vec::new(),
            times: None,
            metadata_index: Vec::new(),
            attachment_index: Vec::new(),
        })
    }

    /// Adds a schema (ids from 1); its record goes into the open chunk.
    pub(crate) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> io::Result<u16> {
        let id = u16::try_from(self.schemas.len() + 1)
            .map_err(|_| io::Error::other("more than 65535 schemas"))?;
        fits_u32("a schema name", name.len())?;
        fits_u32("a schema encoding", encoding.len())?;
        fits_u32("a schema", data.len())?;
        let rec = SchemaRec {
            id,
            name: name.into(),
            encoding: encoding.into(),
            data: data.to_vec(),
        };
        let body = schema_body(&rec);
        record(&mut self.chunk, op::SCHEMA, &body);
        self.schemas.push(rec);
        Ok(id)
    }

    /// Adds a channel (ids from 0) without metadata; its record goes into the open chunk.
    pub(crate) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
    ) -> io::Result<u16> {
        let id = u16::try_from(self.channels.len())
            .map_err(|_| io::Error::other("more than 65536 channels"))?;
        fits_u32("a topic", topic.len())?;
        fits_u32("a message encoding", message_encoding.len())?;
        let rec = ChannelRec {
            id,
            schema_id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
        };
        record(&mut self.chunk, op::CHANNEL, &channel_body(&rec));
        self.channels.push(rec);
        self.chunk_index.push(Vec::new());
        self.channel_counts.push(0);
        Ok(id)
    }

    /// One message on `channel` (publish time = log time).
    pub(crate) fn message(
        &mut self,
        channel: u16,
        sequence: u32,
        time_ns: u64,
        data: &[u8],
    ) -> io::Result<()> {
        let Some(index) = self.chunk_index.get_mut(channel as usize) else {
            return Err(io::Error::other(format!("unknown channel {channel}")));
        };
        if self.chunk.len() > CHUNK_BYTES {
            self.close_chunk()?;
            return self.message(channel, sequence, time_ns, data);
        }
        index.push((time_ns, self.chunk.len() as u64));
        let c = &mut self.chunk;
        c.u8(op::MESSAGE);
        c.u64(22 + data.len() as u64);
        c.u16(channel);
        c.u32(sequence);
        c.u64(time_ns);
        c.u64(time_ns);
        c.extend_from_slice(data);
        self.chunk_times = Some(self.chunk_times.map_or((time_ns, time_ns), |(a, b)| {
            (a.min(time_ns), b.max(time_ns))
        }));
        self.times = Some(self.times.map_or((time_ns, time_ns), |(a, b)| {
            (a.min(time_ns), b.max(time_ns))
        }));
        if let Some(n) = self.channel_counts.get_mut(channel as usize) {
            *n += 1;
        }
        Ok(())
    }

    /// Sends the open chunk (if it holds anything) to the compression thread.
    fn close_chunk(&mut self) -> io::Result<()> {
        if self.chunk.is_empty() {
            return Ok(());
        }
        let next = self
            .recycled
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(CHUNK_BYTES + (CHUNK_BYTES >> 3)));
        let records = std::mem::replace(&mut self.chunk, next);
        let (start_ns, end_ns) = self.chunk_times.take().unwrap_or((0, 0));
        let indexes = self
            .chunk_index
            .iter_mut()
            .enumerate()
            .filter(|(_, v)| !v.is_empty())
            .map(|(i, v)| {
                // The next chunk's index starts at this one's size (no regrowth per chunk).
                let next = Vec::with_capacity(v.len());
                (
                    u16::try_from(i).unwrap_or(u16::MAX),
                    std::mem::replace(v, next),
                )
            })
            .collect();
        let job = ChunkJob {
            records,
            start_ns,
            end_ns,
            indexes,
        };
        match (&self.worker, self.joined.as_mut()) {
            (Some((tx, _)), _) => {
                if tx.send(job).is_ok() {
                    return Ok(());
                }
                // The thread ended on an error: join it for that error.
                let Some((_, handle)) = self.worker.take() else {
                    return Err(worker_gone());
                };
                let (sink, result) = handle.join().map_err(|_| worker_gone())?;
                self.joined = Some(sink);
                result.and(Err(worker_gone()))
            }
            // After metadata or attachments: written on this thread.
            (None, Some(sink)) => sink.write_chunk(&job),
            (None, None) => Err(worker_gone()),
        }
    }

    /// Closes the open chunk and joins the compression thread (the first time); returns the
    /// sink, which writes any later chunk on this thread.
    fn sink(&mut self) -> io::Result<&mut Sink> {
        let closed = self.close_chunk();
        if let Some((tx, handle)) = self.worker.take() {
            drop(tx);
            let (sink, result) = handle.join().map_err(|_| worker_gone())?;
            self.joined = Some(sink);
            result?;
        }
        closed?;
        self.joined.as_mut().ok_or_else(worker_gone)
    }

    /// A metadata record (after the chunks).
    pub(crate) fn metadata(
        &mut self,
        name: &str,
        map: &BTreeMap<String, String>,
    ) -> io::Result<()> {
        fits_u32("a metadata name", name.len())?;
        let entries: usize = map.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
        fits_u32("a metadata map", entries)?;
        let mut body = Vec::new();
        body.str(name);
        body.map(map);
        let mut rec = Vec::with_capacity(body.len() + 9);
        record(&mut rec, op::METADATA, &body);
        let sink = self.sink()?;
        let offset = sink.out.pos;
        sink.out.write(&rec)?;
        self.metadata_index
            .push((offset, rec.len() as u64, name.to_string()));
        Ok(())
    }

    /// An attachment record (after the chunks).
    pub(crate) fn attach(
        &mut self,
        log_time: u64,
        create_time: u64,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> io::Result<()> {
        fits_u32("an attachment name", name.len())?;
        fits_u32("an attachment media type", media_type.len())?;
        let mut body = Vec::with_capacity(data.len() + 64);
        body.u64(log_time);
        body.u64(create_time);
        body.str(name);
        body.str(media_type);
        body.u64(data.len() as u64);
        body.extend_from_slice(data);
        let crc = crc32fast::hash(&body);
        body.u32(crc);
        let mut rec = Vec::with_capacity(body.len() + 9);
        record(&mut rec, op::ATTACHMENT, &body);
        let sink = self.sink()?;
        let offset = sink.out.pos;
        sink.out.write(&rec)?;
        self.attachment_index.push((
            offset,
            rec.len() as u64,
            log_time,
            create_time,
            data.len() as u64,
            name.to_string(),
            media_type.to_string(),
        ));
        Ok(())
    }

    /// Writes the data end, the summary, the summary offsets and the footer; returns the file
    /// (flushed, not synced).
    pub(crate) fn finish(mut self) -> io::Result<File> {
        self.sink()?;
        let Some(mut sink) = self.joined.take() else {
            return Err(worker_gone());
        };
        let data_crc = sink.out.crc.clone().finalize();
        let mut end = Vec::new();
        record(&mut end, op::DATA_END, &data_crc.to_le_bytes());
        sink.out.write(&end)?;
        // The summary, built in memory; its CRC runs from here through the footer's fields.
        let summary_start = sink.out.pos;
        let mut s = Vec::new();
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut group = |s: &mut Vec<u8>, opcode: u8, f: &mut dyn FnMut(&mut Vec<u8>)| {
            let start = s.len();
            f(s);
            if s.len() > start {
                groups.push((
                    opcode,
                    summary_start + start as u64,
                    (s.len() - start) as u64,
                ));
            }
        };
        group(&mut s, op::SCHEMA, &mut |s| {
            for rec in &self.schemas {
                record(s, op::SCHEMA, &schema_body(rec));
            }
        });
        group(&mut s, op::CHANNEL, &mut |s| {
            for rec in &self.channels {
                record(s, op::CHANNEL, &channel_body(rec));
            }
        });
        let (start_ns, end_ns) = self.times.unwrap_or((0, 0));
        group(&mut s, op::STATISTICS, &mut |s| {
            let mut b = Vec::new();
            b.u64(self.channel_counts.iter().sum());
            b.u16(u16::try_from(self.schemas.len()).unwrap_or(u16::MAX));
            b.u32(len32(self.channels.len()));
            b.u32(len32(self.attachment_index.len()));
            b.u32(len32(self.metadata_index.len()));
            b.u32(len32(sink.chunks.len()));
            b.u64(start_ns);
            b.u64(end_ns);
            let counted: Vec<(u16, u64)> = (0u16..)
                .zip(&self.channel_counts)
                .filter(|(_, n)| **n > 0)
                .map(|(ch, n)| (ch, *n))
                .collect();
            b.u32(len32(10 * counted.len()));
            for (ch, n) in counted {
                b.u16(ch);
                b.u64(n);
            }
            record(s, op::STATISTICS, &b);
        });
        group(&mut s, op::CHUNK_INDEX, &mut |s| {
            for c in &sink.chunks {
                let mut b = Vec::new();
                b.u64(c.start_ns);
                b.u64(c.end_ns);
                b.u64(c.offset);
                b.u64(c.length);
                b.u32(len32(10 * c.index_offsets.len()));
                for (ch, off) in &c.index_offsets {
                    b.u16(*ch);
                    b.u64(*off);
                }
                b.u64(c.index_length);
                b.str(c.compression);
                b.u64(c.compressed);
                b.u64(c.uncompressed);
                record(s, op::CHUNK_INDEX, &b);
            }
        });
        group(&mut s, op::ATTACHMENT_INDEX, &mut |s| {
            for (offset, length, log_time, create_time, size, name, media) in &self.attachment_index
            {
                let mut b = Vec::new();
                b.u64(*offset);
                b.u64(*length);
                b.u64(*log_time);
                b.u64(*create_time);
                b.u64(*size);
                b.str(name);
                b.str(media);
                record(s, op::ATTACHMENT_INDEX, &b);
            }
        });
        group(&mut s, op::METADATA_INDEX, &mut |s| {
            for (offset, length, name) in &self.metadata_index {
                let mut b = Vec::new();
                b.u64(*offset);
                b.u64(*length);
                b.str(name);
                record(s, op::METADATA_INDEX, &b);
            }
        });
        let offsets_start = summary_start + s.len() as u64;
        for (opcode, start, length) in &groups {
            let mut b = Vec::new();
            b.u8(*opcode);
            b.u64(*start);
            b.u64(*length);
            record(&mut s, op::SUMMARY_OFFSET, &b);
        }
        s.u8(op::FOOTER);
        s.u64(8 + 8 + 4);
        s.u64(summary_start);
        s.u64(offsets_start);
        let crc = crc32fast::hash(&s);
        s.u32(crc);
        s.extend_from_slice(MAGIC);
        sink.out.write(&s)?;
        sink.out.w.into_inner().map_err(|e| e.into_error())
    }
}

impl Drop for McapFile {
    /// Stops the compression thread (the caller removes the unfinished file).
    fn drop(&mut self) {
        if let Some((tx, handle)) = self.worker.take() {
            drop(tx);
            let _ = handle.join();
        }
    }
}

fn schema_body(rec: &SchemaRec) -> Vec<u8> {
    let mut b = Vec::with_capacity(rec.data.len() + rec.name.len() + 32);
    b.u16(rec.id);
    b.str(&rec.name);
    b.str(&rec.encoding);
    b.u32(len32(rec.data.len()));
    b.extend_from_slice(&rec.data);
    b
}

fn channel_body(rec: &ChannelRec) -> Vec<u8> {
    let mut b = Vec::with_capacity(rec.topic.len() + 32);
    b.u16(rec.id);
    b.u16(rec.schema_id);
    b.str(&rec.topic);
    b.str(&rec.message_encoding);
    b.map(&BTreeMap::new());
    b
}

#[cfg(test)]
mod tests {
    use super::fits_u32;

    #[test]
    fn a_length_mcap_cannot_store_is_refused_not_saturated() {
        assert!(fits_u32("a topic", 0).is_ok());
        assert!(fits_u32("a topic", u32::MAX as usize).is_ok());
        #[cfg(target_pointer_width = "64")]
        {
            let e = fits_u32("a topic", u32::MAX as usize + 1).expect_err("too long");
            assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
            assert_eq!(
                e.to_string(),
                "a topic is 4294967296 bytes; an MCAP record holds at most 4294967295"
            );
        }
    }
}
