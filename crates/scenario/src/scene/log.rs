//! The `[log]` section's choices of encoding and compression: plain settings of the scene
//! format (and of the `--log-encoding` / `--log-compression` flags). The MCAP log reads
//! them; they know nothing of it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How flat numeric records are encoded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum SignalEncoding {
    /// One JSON object per record (`{"t":0.005,"r":1.0,…}`), schema `jsonschema`.
    Json,
    /// One protobuf message of `double` fields per record, schema a `FileDescriptorSet`
    /// (the default; the poses are then protobuf `foxglove.FrameTransforms`).
    #[default]
    Protobuf,
}

impl SignalEncoding {
    /// `json` or `protobuf`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Json => "json",
            Self::Protobuf => "protobuf",
        }
    }
}

impl std::str::FromStr for SignalEncoding {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "json" => Ok(Self::Json),
            "protobuf" => Ok(Self::Protobuf),
            other => Err(format!(
                "unknown log encoding `{other}` (expected json or protobuf)"
            )),
        }
    }
}

/// How the log's chunks are compressed (scene `[log] compression`, `--log-compression`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum LogCompression {
    /// zstd (level 1): files 2.5–3.6× (protobuf) or 4.4–6.3× (JSON) smaller; compressing
    /// costs about as much CPU as the linear simulation itself.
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

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "zstd" => Ok(Self::Zstd),
            "none" => Ok(Self::None),
            other => Err(format!(
                "unknown log compression `{other}` (expected zstd or none)"
            )),
        }
    }
}
