//! The log's own options: how messages are encoded, how chunks are compressed, and how often
//! a run logs. Plain values: the scene format has its own serde types, which the scenario
//! crate converts into these.

/// How the flat numeric records (loop signals, identification samples) and the poses are
/// encoded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Encoding {
    /// One JSON object per record (`{"t":0.005,"r":1.0,…}`), schema `jsonschema`; poses as
    /// JSON `foxglove.FrameTransforms`.
    Json,
    /// One protobuf message of `double` fields per record, schema a `FileDescriptorSet`
    /// (the default; the poses are then protobuf `foxglove.FrameTransforms`).
    #[default]
    Protobuf,
}

impl Encoding {
    /// `json` or `protobuf` (the value of the `scene` metadata's `log.encoding`).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Json => "json",
            Self::Protobuf => "protobuf",
        }
    }
}

/// How the log's chunks are compressed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Compression {
    /// zstd at [`ZSTD_LEVEL`](crate::ZSTD_LEVEL).
    Zstd,
    /// Chunks stored uncompressed (the default): the fastest write, the largest file.
    #[default]
    None,
}

/// How one run is logged ([`RunLogger::new`](crate::RunLogger::new)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunLogOptions {
    /// Samples between two logged loop-signal records (at least 1).
    pub signal_stride: usize,
    /// Samples between two logged poses (at least 1).
    pub pose_stride: usize,
    /// Encoding of the loop signals and the poses.
    pub encoding: Encoding,
}
