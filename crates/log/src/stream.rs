//! The streaming log: producers in their own threads ([`SourceWriter`], one per source: the
//! identification, each (controller, case) run) send encoded messages through bounded
//! channels; [`merge`] (one thread) takes them in log-time order across all sources and hands
//! them to a [`LogSink`].
//!
//! **Order.** Each source produces non-decreasing log times (checked). The merge holds the
//! next message of every source that has not ended and always writes the earliest (ties: the
//! lower source index, then production order), so the sink sees non-decreasing times and the
//! output does not depend on thread timing. Channel ids are handed out in the order the
//! merge first meets them, which is deterministic too.
//!
//! **Memory.** A producer encodes its messages straight into one byte buffer per batch (no
//! allocation per message) and sends a batch every [`BATCH_MESSAGES`] messages (or when it is
//! flushed or dropped); the merge hands the emptied batches back for reuse. A source's
//! channel holds at most [`QUEUE_BATCHES`] batches: a producer that is ahead of the others
//! waits. Memory is therefore bounded by
//! `sources × (QUEUE_BATCHES + 2) × BATCH_MESSAGES × message size`, whatever the duration.
//! Because the merge needs the next message of **every** source, all sources must make
//! progress at the same time: each one runs in its own thread (a pool that runs sources one
//! after another would deadlock, and the scenario pipeline therefore runs every
//! (controller, case) in its own thread when it streams a log).
//!
//! **Failure.** A producer error travels in the stream and ends the merge with it. A sink
//! error ends the merge; the channels are then dropped, so producers' sends fail and they
//! stop sending (they keep simulating: the run's results are still wanted).

use std::collections::BinaryHeap;
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};

use super::sink::{ChannelSpec, LogSink, SinkChannel};
use super::writer::{McapLogError, Result};

/// Messages per batch sent by a [`SourceWriter`].
pub const BATCH_MESSAGES: usize = 256;

/// Batches a source's channel holds before its producer waits.
pub const QUEUE_BATCHES: usize = 4;

/// A channel of one source (index in the order the source registered it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SourceChannel(u32);

#[derive(Debug)]
enum Packet {
    Channel(Box<ChannelSpec>),
    /// A message whose bytes are `bytes[start..end]` of its batch.
    Message {
        channel: u32,
        time_ns: u64,
        start: usize,
        end: usize,
    },
    Failed(Box<McapLogError>),
    /// A packet already consumed by the merge.
    Taken,
}

/// What a producer sends at once: the packets and the bytes of their messages.
#[derive(Debug, Default)]
struct Batch {
    packets: Vec<Packet>,
    bytes: Vec<u8>,
}

impl Batch {
    fn clear(&mut self) {
        self.packets.clear();
        self.bytes.clear();
    }
}

/// The producing end of one source of a log stream (see the [module documentation](self)).
/// Dropping it ends the source (after sending what is buffered).
#[derive(Debug)]
pub struct SourceWriter {
    tx: Option<SyncSender<Batch>>,
    /// Emptied batches handed back by the merge.
    recycled: Receiver<Batch>,
    buf: Batch,
    messages: usize,
    channels: Vec<String>,
    last_ns: u64,
    failed: bool,
}

/// The receiving end of one source, consumed by [`merge`].
#[derive(Debug)]
pub struct SourceReader {
    rx: Receiver<Batch>,
    recycle: Sender<Batch>,
}

/// A new source: its writer (give it to the producer thread) and its reader (give it to
/// [`merge`]).
#[must_use]
pub fn source() -> (SourceWriter, SourceReader) {
    let (tx, rx) = sync_channel(QUEUE_BATCHES);
    let (recycle, recycled) = channel();
    (
        SourceWriter {
            tx: Some(tx),
            recycled,
            buf: Batch::default(),
            messages: 0,
            channels: Vec::new(),
            last_ns: 0,
            failed: false,
        },
        SourceReader { rx, recycle },
    )
}

impl SourceWriter {
    /// Registers a channel of this source.
    pub fn channel(&mut self, spec: ChannelSpec) -> SourceChannel {
        let id = SourceChannel(u32::try_from(self.channels.len()).unwrap_or(u32::MAX));
        self.channels.push(spec.topic.clone());
        self.buf.packets.push(Packet::Channel(Box::new(spec)));
        id
    }

    /// Queues one encoded message; sends a batch every [`BATCH_MESSAGES`] messages. A time
    /// earlier than the previous message's ends the stream with
    /// [`McapLogError::OutOfOrder`].
    pub fn message(&mut self, channel: SourceChannel, time_ns: u64, data: Vec<u8>) {
        self.message_with(channel, time_ns, |out| out.extend_from_slice(&data));
    }

    /// [`message`](Self::message) whose bytes `encode` appends to the batch's buffer (the hot
    /// path: no allocation per message). `encode` must only append.
    pub fn message_with(
        &mut self,
        channel: SourceChannel,
        time_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) {
        if self.tx.is_none() {
            return;
        }
        if time_ns < self.last_ns {
            let topic = self.channels.get(channel.0 as usize).cloned();
            self.fail(McapLogError::OutOfOrder {
                topic: topic.unwrap_or_default(),
                time_ns,
                flushed_ns: self.last_ns,
            });
            return;
        }
        self.last_ns = time_ns;
        let start = self.buf.bytes.len();
        encode(&mut self.buf.bytes);
        let end = self.buf.bytes.len().max(start);
        self.buf.packets.push(Packet::Message {
            channel: channel.0,
            time_ns,
            start,
            end,
        });
        self.messages += 1;
        if self.messages >= BATCH_MESSAGES {
            self.flush();
        }
    }

    /// Ends the stream with `err` (the merge returns it).
    pub fn fail(&mut self, err: McapLogError) {
        self.buf.packets.push(Packet::Failed(Box::new(err)));
        self.failed = true;
        self.flush();
        self.tx = None;
    }

    /// Sends what is buffered (blocks while the source's queue is full). When the merge has
    /// ended (a sink error), the messages are dropped and later ones are ignored.
    pub fn flush(&mut self) {
        if self.buf.packets.is_empty() {
            return;
        }
        let next = self.recycled.try_recv().unwrap_or_default();
        let batch = std::mem::replace(&mut self.buf, next);
        self.messages = 0;
        if let Some(tx) = &self.tx
            && tx.send(batch).is_err()
        {
            self.tx = None;
        }
    }

    /// Whether the stream still takes messages (false after a failure or when the merge ended).
    #[must_use]
    pub fn is_open(&self) -> bool {
        self.tx.is_some() && !self.failed
    }
}

impl Drop for SourceWriter {
    fn drop(&mut self) {
        self.flush();
    }
}

struct Input {
    rx: Option<Receiver<Batch>>,
    recycle: Sender<Batch>,
    batch: Batch,
    /// Index of the next packet of `batch`.
    next: usize,
    /// Local channel index → stream channel.
    channels: Vec<SinkChannel>,
}

/// What [`merge`] passed on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MergeStats {
    /// Messages written to the sink.
    pub messages: u64,
    /// Channels registered.
    pub channels: u32,
}

/// Merges the sources into `sink` in log-time order until every source has ended.
///
/// # Errors
/// The first producer error ([`SourceWriter::fail`], or a time going backwards within a
/// source), or the first sink error. The readers are dropped on return either way.
pub fn merge(sources: Vec<SourceReader>, sink: &mut dyn LogSink) -> Result<MergeStats> {
    let mut inputs: Vec<Input> = sources
        .into_iter()
        .map(|s| Input {
            rx: Some(s.rx),
            recycle: s.recycle,
            batch: Batch::default(),
            next: 0,
            channels: Vec::new(),
        })
        .collect();
    let mut stats = MergeStats::default();
    // Min-heap of (time of the source's next message, source index).
    let mut heap = BinaryHeap::new();
    for (i, input) in inputs.iter_mut().enumerate() {
        if let Some(t) = head(input, sink, &mut stats)? {
            heap.push(std::cmp::Reverse((t, i)));
        }
    }
    let mut last_ns = 0u64;
    while let Some(std::cmp::Reverse((t, i))) = heap.pop() {
        let input = &mut inputs[i];
        let Some(&Packet::Message {
            channel,
            time_ns,
            start,
            end,
        }) = input.batch.packets.get(input.next)
        else {
            unreachable_head()?;
            continue;
        };
        input.next += 1;
        debug_assert_eq!(t, time_ns);
        if time_ns < last_ns {
            return Err(McapLogError::OutOfOrder {
                topic: format!("(source {i})"),
                time_ns,
                flushed_ns: last_ns,
            });
        }
        last_ns = time_ns;
        let ch = input
            .channels
            .get(channel as usize)
            .copied()
            .ok_or_else(|| McapLogError::Invalid {
                name: "channel",
                reason: format!("source {i} used channel #{channel} before registering it"),
            })?;
        let data = input
            .batch
            .bytes
            .get(start..end)
            .ok_or_else(|| McapLogError::Invalid {
                name: "merge",
                reason: format!("source {i} sent a message outside its batch (internal error)"),
            })?;
        sink.message(ch, time_ns, data)?;
        stats.messages += 1;
        if let Some(t) = head(input, sink, &mut stats)? {
            heap.push(std::cmp::Reverse((t, i)));
        }
    }
    Ok(stats)
}

fn unreachable_head() -> Result<()> {
    Err(McapLogError::Invalid {
        name: "merge",
        reason: "a source's head message vanished (internal error)".into(),
    })
}

/// Makes `input`'s next packet a message (registering channels on the way, blocking for the
/// next batch when needed) and returns its time; `None` when the source has ended.
fn head(input: &mut Input, sink: &mut dyn LogSink, stats: &mut MergeStats) -> Result<Option<u64>> {
    loop {
        match input.batch.packets.get_mut(input.next) {
            Some(Packet::Message { time_ns, .. }) => return Ok(Some(*time_ns)),
            Some(packet @ Packet::Channel(_)) => {
                if let Packet::Channel(spec) = std::mem::replace(packet, Packet::Taken) {
                    let id = SinkChannel(stats.channels);
                    sink.add_channel(id, &spec)?;
                    stats.channels += 1;
                    input.channels.push(id);
                }
                input.next += 1;
            }
            Some(packet @ Packet::Failed(_)) => {
                if let Packet::Failed(err) = std::mem::replace(packet, Packet::Taken) {
                    return Err(*err);
                }
                input.next += 1;
            }
            Some(Packet::Taken) => input.next += 1,
            None => {
                let Some(rx) = &input.rx else {
                    return Ok(None);
                };
                match rx.recv() {
                    Ok(batch) => {
                        let mut done = std::mem::replace(&mut input.batch, batch);
                        input.next = 0;
                        if done.packets.capacity() > 0 {
                            done.clear();
                            // The producer may have ended: then the batch is just dropped.
                            let _ = input.recycle.send(done);
                        }
                    }
                    Err(_) => {
                        input.rx = None;
                        return Ok(None);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sink::MemorySink;

    fn spec(topic: &str) -> ChannelSpec {
        ChannelSpec::json(topic, "s", "{}")
    }

    #[test]
    fn merges_threads_in_time_order_with_deterministic_ties() {
        let mut sink = MemorySink::default();
        let (mut a, ra) = source();
        let (mut b, rb) = source();
        std::thread::scope(|s| {
            s.spawn(move || {
                let ch = a.channel(spec("/a"));
                for k in 0..2000u64 {
                    a.message(ch, k * 10, vec![b'a']);
                }
            });
            s.spawn(move || {
                let ch = b.channel(spec("/b"));
                for k in 0..1000u64 {
                    b.message(ch, k * 20, vec![b'b']);
                }
            });
            let stats = merge(vec![ra, rb], &mut sink).expect("merge");
            assert_eq!(stats.messages, 3000);
            assert_eq!(stats.channels, 2);
        });
        let times: Vec<u64> = sink.messages.iter().map(|m| m.1).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]));
        // Ties: source 0 (a) before source 1 (b).
        assert_eq!(sink.messages[0].2, b"a");
        assert_eq!(sink.messages[1].2, b"b");
        assert_eq!(sink.channels[0].topic, "/a");
    }

    #[test]
    fn a_source_going_back_in_time_fails_the_merge() {
        let mut sink = MemorySink::default();
        let (mut a, ra) = source();
        let ch = a.channel(spec("/a"));
        a.message(ch, 10, vec![1]);
        a.message(ch, 5, vec![2]);
        drop(a);
        let err = merge(vec![ra], &mut sink).expect_err("out of order");
        assert!(
            matches!(err, McapLogError::OutOfOrder { time_ns: 5, .. }),
            "{err}"
        );
    }

    #[test]
    fn a_failing_sink_releases_blocked_producers() {
        struct Failing;
        impl LogSink for Failing {
            fn add_channel(&mut self, _: SinkChannel, _: &ChannelSpec) -> Result<()> {
                Ok(())
            }
            fn message(&mut self, _: SinkChannel, _: u64, _: &[u8]) -> Result<()> {
                Err(McapLogError::Invalid {
                    name: "sink",
                    reason: "full".into(),
                })
            }
        }
        let (mut a, ra) = source();
        std::thread::scope(|s| {
            let producer = s.spawn(move || {
                let ch = a.channel(spec("/a"));
                // Far more than the queue holds: would block forever if the merge's end
                // did not release the producer.
                for k in 0..100_000u64 {
                    a.message(ch, k, vec![0; 8]);
                }
                a.is_open()
            });
            assert!(merge(vec![ra], &mut Failing).is_err());
            assert!(!producer.join().expect("join"));
        });
    }
}
