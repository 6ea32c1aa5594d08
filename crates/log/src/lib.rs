//! The MCAP log of a flexarm scene run: what goes into it, and how it is streamed. The
//! writer is [`writer`], the streaming machinery [`sink`] (the [`LogSink`] trait) and
//! [`stream`] (the producers' bounded channels and the log-time merge), the producers
//! [`producer`], the encodings [`encode`], the Foxglove schemas and messages [`foxglove`].
//! This crate knows nothing of scenes or of the pipeline: the scenario crate's adapter turns
//! the pipeline's observer events and its results into calls of this crate.
//!
//! ```text
//! /identification                     flexarm.IdentificationSample {t, torque_nm, rate_rad_s}, every sample
//! /loop/<controller>/<case>           flexarm.LoopSignals.<Kind> {t, r, r_filtered, y, u, d, e, c_<internal>…}
//!                                     at [log] signal_rate_hz (default 200 Hz)
//! /arm/<controller>/<case>/tf         foxglove.FrameTransforms: the chain world → <run>/hub → <run>/segment1 → …
//!                                     → <run>/tip, each relative to its parent, at [log] pose_rate_hz (50 Hz)
//! /arm/<controller>/<case>/links      foxglove.SceneUpdate (t = 0): the hub and links, each on its own frame
//! /expectations                       JSON, one message at the end: every expectation and its result
//! metadata  scene, nominal_model, identified_model, identification (the table of
//!           `identify --json`), design/<name>, metrics/<controller>/<case>,
//!           expectations
//! attachment  the scene file (application/toml)
//! ```
//! Every run starts at `t = 0` on its own topics, so the runs overlay on one time axis.
//!
//! ## Streaming
//! Each producer (a [`RunLogger`] per closed-loop run, [`log_identification`]) encodes its
//! messages in its own thread and sends them through a bounded channel ([`source`]); one
//! [`merge`] writes them in log-time order into a [`LogSink`] (a [`McapLog`], or a [`Tee`] of
//! it and other sinks), so memory does not grow with the duration and the writing overlaps
//! the simulation.
//!
//! The [`Encoding`] applies to the identification samples, the loop signals and the poses:
//! protobuf (the default) or JSON. The SceneUpdate, the expectations, the metadata and the
//! attachment are JSON / TOML in both. The chunks are stored as they are
//! ([`Compression::None`], the default) or zstd-compressed ([`Compression::Zstd`]).
//!
//! ## Writing
//! The file is written by the `mcap` crate's `Writer` ([`writer`]): chunks of 1 MiB written
//! straight to the file, stored or zstd level 1, with message indexes, statistics, chunk,
//! metadata and attachment indexes and every CRC, in a writer thread of its own fed by the
//! merge in batches: encoding happens in the run threads, and memory does not grow with the
//! duration (a chunk is written as it fills). There is no `fsync`: the rename alone keeps a
//! crash from leaving a partial file at the final path, and a seeded scene re-creates a log
//! bit for bit.
//!
//! **Encoding.** Protobuf (one `double` per field, written with `prost`'s field encoders;
//! the schema an embedded `FileDescriptorSet` built from `prost-types` messages, which
//! Foxglove decodes natively; the poses as the official `foxglove.FrameTransforms` message,
//! [`foxglove::frame_transforms_descriptor`]) against JSON: about half the bytes before
//! compression and the same numbers bit for bit (ryu prints the shortest string that parses
//! back to the same `f64`). What a protobuf log costs its users: `jq` and `json.loads` no
//! longer read the messages; Python needs `mcap-protobuf-support`
//! (`mcap_protobuf.decoder.DecoderFactory`, as `.ci/check_mcap.py` uses), which decodes with
//! the embedded descriptor. JSON is there for them.
//! **Compression.** Stored by default because the write is then cheap; zstd makes the files
//! 2.5–3.6× (protobuf) or 4.4–6.3× (JSON) smaller, for logs that are kept or sent, at about
//! the CPU of the linear simulation itself.
//!
//! The measured wall times, file sizes and peak RSS (against `--no-log`, 60 s and 600 s), the
//! comparison of the writers that were candidates, and how to reproduce them
//! (`benches/peers/log_overhead.py`) are in `benches/README.md`.

pub mod encode;
pub mod flat;
pub mod foxglove;
mod options;
pub mod producer;
pub mod sink;
pub mod stream;
pub mod writer;

pub use encode::FlatEncoder;
pub use flat::{FlatRecordError, FlatSchema};
pub use foxglove::{
    FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA, FramePose, LinkShape, SCENE_UPDATE,
    arm_scene_update, frame_transforms, frame_transforms_descriptor, frame_transforms_json,
    frame_transforms_json_into, frame_transforms_protobuf_into, scene_update_schema, timestamp,
};
pub use options::{Compression, Encoding, RunLogOptions};
pub use producer::{
    RUN_SPACING_M, RunInfo, RunLogger, chain_transforms, log_identification, run_frames,
};
pub use sink::{ChannelSpec, LogSink, MemorySink, SinkChannel, Tee};
pub use stream::{MergeStats, SourceReader, SourceWriter, merge, source};
pub use writer::{
    CHUNK_BYTES, ChannelId, FinishedLog, MESSAGE_ENCODING, McapLog, McapLogError, SCHEMA_ENCODING,
    ZSTD_LEVEL, clean_stale_temps, interrupted_path,
};

/// JSON schema of the `/expectations` message (one at the end of the log).
pub const EXPECTATIONS_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"flexarm.Expectations","type":"object","properties":{"interrupted":{"type":"boolean"},"expectations":{"type":"array","items":{"type":"object","description":"one checked expectation: name, ok, value, limit","properties":{"name":{"type":"string"},"ok":{"type":"boolean"}},"required":["name","ok"]}}},"required":["interrupted","expectations"]}"#;
