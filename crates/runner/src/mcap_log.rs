//! MCAP logging (zstd chunks, JSON-schema channels, Foxglove well-known schemas).
