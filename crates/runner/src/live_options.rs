//! What `flexarm run --live` asks for, in every build: the live server (`live.rs`, feature
//! `live`) and the build without it (`live_off.rs`) take the same options.

use std::net::SocketAddr;

/// The default `--live` address: loopback only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// What `--live`, `--realtime`, `--speed`, `--live-wait-client` and `--live-linger` ask for.
#[derive(Debug, Clone, Copy)]
pub struct LiveOptions {
    /// Where the server listens (port 0: any free port, printed on stderr).
    pub addr: SocketAddr,
    /// Simulated seconds per wall-clock second; `None`: as fast as it runs.
    pub speed: Option<f64>,
    /// Hold each scene's first message until a client has subscribed.
    pub wait_client: bool,
    /// Seconds the server stays open after the last scene.
    pub linger_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--live` without an address listens on loopback only, in either build.
    #[test]
    fn the_default_address_is_loopback() {
        let addr: SocketAddr = DEFAULT_ADDR.parse().expect("a socket address");
        assert!(addr.ip().is_loopback(), "{addr}");
    }
}
