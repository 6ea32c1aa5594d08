//! `flexarm run --live` in a flexarm built without the cargo feature `live`: the same flags,
//! and a clear error saying how to get the server.

use std::sync::atomic::AtomicBool;

use anyhow::{Result, bail};

use flexarm_log::{ChannelSpec, LogSink, McapLogError, SinkChannel};

use crate::live_options::LiveOptions;

/// No server in this build (the type has no values).
#[derive(Debug)]
pub enum LiveServer {}

/// No live sink in this build (the type has no values).
#[derive(Debug)]
pub enum LiveSink {}

impl LiveServer {
    /// Always an error: this build has no live server.
    ///
    /// # Errors
    /// Always.
    pub fn start(options: LiveOptions, _stop: &'static AtomicBool) -> Result<Self> {
        bail!(
            "--live {}: this flexarm was built without the live server; rebuild it with \
             `cargo build --release -p flexarm --features live`",
            options.addr
        )
    }

    /// Unreachable (no values).
    #[must_use]
    pub fn scene_sink(&self) -> LiveSink {
        match *self {}
    }

    /// Unreachable (no values).
    pub fn close(self) {
        match self {}
    }
}

impl LiveSink {
    /// Unreachable (no values).
    #[must_use]
    pub fn next_channel(&self) -> SinkChannel {
        match *self {}
    }

    /// Unreachable (no values).
    #[must_use]
    pub fn last_time_ns(&self) -> u64 {
        match *self {}
    }
}

impl LogSink for LiveSink {
    fn add_channel(&mut self, _: SinkChannel, _: &ChannelSpec) -> Result<(), McapLogError> {
        match *self {}
    }

    fn message(&mut self, _: SinkChannel, _: u64, _: &[u8]) -> Result<(), McapLogError> {
        match *self {}
    }
}
