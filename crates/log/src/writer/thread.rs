//! The thread that owns the `mcap` crate's [`mcap::Writer`]: the caller (the merge) only
//! copies each message into a batch, and the records, the chunk CRCs, the compression and
//! the file writes happen here, so they can overlap the merge and the simulation when a
//! core is free (the `mcap` writer does all of that inline in its caller; on a machine
//! without an idle core the thread does not make it faster, `benches/README.md`).
//!
//! ```text
//! caller (McapLog)                               writer thread
//!   schema / channel / metadata / attachment ─┐
//!   messages ─▶ batch (BATCH_MESSAGES) ───────┴─ bounded channel ─▶ mcap::Writer ─▶ BufWriter<File>
//!                            ◀── emptied batches handed back ──┘
//!   finish: join the thread, then the summary on the caller's thread
//! ```
//!
//! Memory is bounded: at most [`QUEUED_JOBS`] jobs wait for the thread, each batch at most
//! [`BATCH_MESSAGES`] messages. Ids are handed out here in registration order (schemas from
//! 1, channels from 0), so the file does not depend on thread timing. The thread stops at
//! its first error; the caller's next send then fails and joins it for that error, so a
//! failed write is reported within a few batches, not at the end of the run.

use std::io::{self, BufWriter};
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use mcap::McapError;
use mcap::records::{MessageHeader, Metadata};

/// The file being written.
pub(super) type Writer = mcap::Writer<BufWriter<std::fs::File>>;

/// Messages per batch sent to the writer thread.
pub(crate) const BATCH_MESSAGES: usize = 512;
/// Jobs that may wait for the writer thread before the caller blocks.
pub(crate) const QUEUED_JOBS: usize = 4;

/// Messages in one job: headers with the end of each one's bytes in `bytes`.
#[derive(Default)]
struct Batch {
    headers: Vec<(MessageHeader, usize)>,
    bytes: Vec<u8>,
}

enum Job {
    Schema {
        id: u16,
        name: String,
        encoding: String,
        data: Vec<u8>,
    },
    Channel {
        id: u16,
        schema_id: u16,
        topic: String,
        encoding: String,
    },
    Messages(Batch),
    Metadata(Metadata),
    Attachment(mcap::Attachment<'static>),
}

type Joined = (Writer, Result<(), McapError>);

fn gone() -> McapError {
    McapError::Io(io::Error::other("the MCAP writer thread stopped"))
}

/// The writer thread and the batch being filled.
pub(super) struct WriterThread {
    worker: Option<(SyncSender<Job>, JoinHandle<Joined>)>,
    /// The writer, once the thread has been joined.
    joined: Option<Writer>,
    recycled: Receiver<Batch>,
    batch: Batch,
    next_schema: u16,
    next_channel: u16,
}

impl WriterThread {
    /// Starts the thread that writes through `writer`.
    pub(super) fn start(writer: Writer) -> io::Result<Self> {
        let (tx, rx) = sync_channel(QUEUED_JOBS);
        let (recycle, recycled) = channel();
        let handle = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || write_loop(writer, rx, recycle))?;
        Ok(Self {
            worker: Some((tx, handle)),
            joined: None,
            recycled,
            batch: Batch::default(),
            next_schema: 1,
            next_channel: 0,
        })
    }

    /// Sends `job`; if the thread has stopped, joins it and returns its error.
    fn send(&mut self, job: Job) -> Result<(), McapError> {
        let Some((tx, _)) = &self.worker else {
            return Err(gone());
        };
        if tx.send(job).is_ok() {
            return Ok(());
        }
        self.join()?;
        Err(gone())
    }

    /// Sends the batch being filled (if it holds anything).
    fn send_batch(&mut self) -> Result<(), McapError> {
        if self.batch.headers.is_empty() {
            return Ok(());
        }
        let next = self.recycled.try_recv().unwrap_or_default();
        let batch = std::mem::replace(&mut self.batch, next);
        self.send(Job::Messages(batch))
    }

    /// Ends the thread (once) and keeps its writer; returns the thread's error.
    fn join(&mut self) -> Result<(), McapError> {
        let Some((tx, handle)) = self.worker.take() else {
            return Ok(());
        };
        drop(tx);
        let (writer, result) = handle.join().map_err(|_| gone())?;
        self.joined = Some(writer);
        result
    }

    /// Adds a schema (ids from 1).
    pub(super) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> Result<u16, McapError> {
        let id = self.next_schema;
        self.next_schema = id
            .checked_add(1)
            .ok_or_else(|| McapError::Io(io::Error::other("more than 65535 schemas")))?;
        self.send_batch()?;
        self.send(Job::Schema {
            id,
            name: name.into(),
            encoding: encoding.into(),
            data: data.to_vec(),
        })?;
        Ok(id)
    }

    /// Adds a channel (ids from 0) without metadata.
    pub(super) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        encoding: &str,
    ) -> Result<u16, McapError> {
        let id = self.next_channel;
        self.next_channel = id
            .checked_add(1)
            .ok_or_else(|| McapError::Io(io::Error::other("more than 65536 channels")))?;
        self.send_batch()?;
        self.send(Job::Channel {
            id,
            schema_id,
            topic: topic.into(),
            encoding: encoding.into(),
        })?;
        Ok(id)
    }

    /// One message (copied into the batch).
    pub(super) fn message(&mut self, header: MessageHeader, data: &[u8]) -> Result<(), McapError> {
        self.batch.bytes.extend_from_slice(data);
        self.batch.headers.push((header, self.batch.bytes.len()));
        if self.batch.headers.len() >= BATCH_MESSAGES {
            self.send_batch()?;
        }
        Ok(())
    }

    /// A metadata record.
    pub(super) fn metadata(&mut self, record: Metadata) -> Result<(), McapError> {
        self.send_batch()?;
        self.send(Job::Metadata(record))
    }

    /// An attachment.
    pub(super) fn attach(
        &mut self,
        attachment: mcap::Attachment<'static>,
    ) -> Result<(), McapError> {
        self.send_batch()?;
        self.send(Job::Attachment(attachment))
    }

    /// Writes what is left and joins the thread; returns the writer (for the summary).
    pub(super) fn finish(mut self) -> Result<Writer, McapError> {
        let sent = self.send_batch();
        self.join()?;
        sent?;
        self.joined.take().ok_or_else(gone)
    }
}

impl Drop for WriterThread {
    /// Stops the thread and closes the file without a summary (the caller removes it).
    fn drop(&mut self) {
        let _ = self.join();
        if let Some(writer) = self.joined.take() {
            // `into_inner` leaves the summary out (dropping the writer would write one).
            drop(writer.into_inner());
        }
    }
}

fn apply(writer: &mut Writer, job: &Job) -> Result<(), McapError> {
    match job {
        Job::Schema {
            id,
            name,
            encoding,
            data,
        } => writer
            .add_schema_with_id(*id, name, encoding, data)
            .map(drop),
        Job::Channel {
            id,
            schema_id,
            topic,
            encoding,
        } => writer
            .add_channel_with_id(*id, *schema_id, topic, encoding, &Default::default())
            .map(drop),
        Job::Messages(batch) => {
            let mut start = 0;
            for (header, end) in &batch.headers {
                writer.write_to_known_channel(header, &batch.bytes[start..*end])?;
                start = *end;
            }
            Ok(())
        }
        Job::Metadata(record) => writer.write_metadata(record),
        Job::Attachment(attachment) => writer.attach(attachment),
    }
}

/// The thread: applies every job until the channel closes or a job fails, handing emptied
/// batches back through `recycle`.
fn write_loop(mut writer: Writer, rx: Receiver<Job>, recycle: Sender<Batch>) -> Joined {
    for job in rx {
        let result = apply(&mut writer, &job);
        if let Job::Messages(mut batch) = job {
            batch.headers.clear();
            batch.bytes.clear();
            let _ = recycle.send(batch);
        }
        if result.is_err() {
            return (writer, result);
        }
    }
    (writer, Ok(()))
}
