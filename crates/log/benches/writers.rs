//! The MCAP writers of issue 27 side by side, on the same messages: the log's own
//! [`McapLog`] (the `mcap` crate's `Writer` in a thread of its own, fed in batches), the
//! `mcap` crate's `Writer` called inline (what `McapLog` wraps), and the Foxglove SDK's
//! `McapWriter` (a `Context` with one `RawChannel` per topic; its sink calls the same
//! `mcap::Writer` inline under a mutex). Each writes [`MESSAGES`] stored messages (6 loop
//! topics of 92-byte protobuf records and 6 pose topics of 320-byte records, in time order,
//! the mix of `scenes/paper.toml`'s log) to a file in a temporary folder, chunks of 1 MiB,
//! every index and CRC. Whole-process figures against the old writer are in
//! `benches/README.md` (`benches/peers/log_overhead.py`).
//!
//! ```text
//! cargo bench -p flexarm-log --bench writers --features sdk-bench
//! ```

use std::fs::File;
use std::hint::black_box;
use std::io::BufWriter;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use flexarm_log::{CHUNK_BYTES, ChannelSpec, McapLog};

/// Messages per measured write.
const MESSAGES: usize = 100_000;
/// Runs (topics of each kind) in the mix.
const RUNS: usize = 6;

/// The messages: (topic index, log time in ns, bytes). Every fourth sample of a run carries a
/// pose too (200 Hz signals, 50 Hz poses, as the scene's defaults).
fn messages() -> Vec<(usize, u64, Vec<u8>)> {
    let mut out = Vec::with_capacity(MESSAGES);
    let mut k = 0u64;
    while out.len() < MESSAGES {
        for run in 0..RUNS {
            let t = k * 5_000_000;
            let loop_msg: Vec<u8> = (0..92).map(|i| (i as u64 ^ k) as u8).collect();
            out.push((run, t, loop_msg));
            if k.is_multiple_of(4) {
                let tf: Vec<u8> = (0..320).map(|i| (i as u64 + k) as u8).collect();
                out.push((RUNS + run, t, tf));
            }
        }
        k += 1;
    }
    out.truncate(MESSAGES);
    out
}

fn topic(i: usize) -> String {
    if i < RUNS {
        format!("/loop/c{i}/case")
    } else {
        format!("/arm/c{}/case/tf", i - RUNS)
    }
}

fn options() -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .profile("")
        .library("bench")
        .chunk_size(Some(CHUNK_BYTES))
        .compression(None)
}

fn mcap_log(path: &Path, msgs: &[(usize, u64, Vec<u8>)]) -> u64 {
    let mut log = McapLog::create(path).expect("create");
    let ids: Vec<_> = (0..2 * RUNS)
        .map(|i| {
            log.channel_spec(&ChannelSpec::protobuf(&topic(i), "s", b"descriptor"))
                .expect("channel")
        })
        .collect();
    for (c, t, data) in msgs {
        log.write_now(ids[*c], *t, data).expect("message");
    }
    log.finish().expect("finish").size_bytes
}

fn mcap_inline(path: &Path, msgs: &[(usize, u64, Vec<u8>)]) -> u64 {
    let file = BufWriter::with_capacity(1 << 16, File::create(path).expect("create"));
    let mut w = mcap::Writer::with_options(file, options()).expect("writer");
    let schema = w
        .add_schema("s", "protobuf", b"descriptor")
        .expect("schema");
    let ids: Vec<u16> = (0..2 * RUNS)
        .map(|i| {
            w.add_channel(schema, &topic(i), "protobuf", &Default::default())
                .expect("channel")
        })
        .collect();
    let mut seq = vec![0u32; ids.len()];
    for (c, t, data) in msgs {
        let header = mcap::records::MessageHeader {
            channel_id: ids[*c],
            sequence: seq[*c],
            log_time: *t,
            publish_time: *t,
        };
        seq[*c] += 1;
        w.write_to_known_channel(&header, data).expect("message");
    }
    w.finish().expect("finish");
    drop(w);
    std::fs::metadata(path).expect("stat").len()
}

fn foxglove_sdk(path: &Path, msgs: &[(usize, u64, Vec<u8>)]) -> u64 {
    let ctx = foxglove::Context::new();
    let file = BufWriter::with_capacity(1 << 16, File::create(path).expect("create"));
    let handle = foxglove::McapWriter::with_options(options())
        .context(&ctx)
        .create(file)
        .expect("writer");
    let channels: Vec<_> = (0..2 * RUNS)
        .map(|i| {
            foxglove::ChannelBuilder::new(topic(i))
                .message_encoding("protobuf")
                .schema(foxglove::Schema::new("s", "protobuf", &b"descriptor"[..]))
                .context(&ctx)
                .build_raw()
                .expect("channel")
        })
        .collect();
    for (c, t, data) in msgs {
        channels[*c].log_with_meta(data, foxglove::PartialMetadata::with_log_time(*t));
    }
    drop(handle.close().expect("close"));
    std::fs::metadata(path).expect("stat").len()
}

fn writers(c: &mut Criterion) {
    let msgs = messages();
    let dir = tempfile::tempdir().expect("tempdir");
    let mut group = c.benchmark_group("mcap_writers");
    group.sample_size(10);
    group.throughput(Throughput::Elements(MESSAGES as u64));
    group.bench_function("mcap_log_thread", |b| {
        b.iter(|| black_box(mcap_log(&dir.path().join("log.mcap"), &msgs)));
    });
    group.bench_function("mcap_writer_inline", |b| {
        b.iter(|| black_box(mcap_inline(&dir.path().join("inline.mcap"), &msgs)));
    });
    group.bench_function("foxglove_mcap_writer", |b| {
        b.iter(|| black_box(foxglove_sdk(&dir.path().join("sdk.mcap"), &msgs)));
    });
    group.finish();
}

criterion_group!(benches, writers);
criterion_main!(benches);
