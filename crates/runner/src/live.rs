//! `flexarm run --live [ADDR]` (cargo feature `live`): a Foxglove WebSocket server (the
//! `foxglove` SDK, protocol `foxglove.websocket.v1`) that streams the runs while they are
//! computed.
//!
//! ```text
//! run_scene ─ producers ─ merge ─▶ Tee ─┬ McapLog     (the file, as without --live)
//!                                       └ LiveSink    (one foxglove RawChannel per log channel,
//!                                                      paced by --realtime / --speed X)
//!                                              └─ LiveServer (one per command, bound to ADDR)
//! ```
//!
//! The server advertises every channel of the MCAP log (same topic, schema, encoding,
//! message bytes and log times; `/expectations` at the end); the metadata records and the
//! attachment have no counterpart in the live protocol and stay in the file. A scene's
//! channels are removed (unadvertised) when its run ends, so the next scene advertises its
//! own.
//!
//! **Pacing.** Without `--realtime`/`--speed` the messages are sent as fast as the simulation
//! runs; a client that cannot keep up loses the oldest messages of its queue
//! ([`MESSAGE_BACKLOG`] per client). With `--speed X` (`--realtime` = 1) the sink waits until
//! wall-clock time `X ×` (elapsed) reaches each message's log time; the producers then wait
//! for it through the log's bounded channels, so the simulation itself runs at that pace.
//!
//! **Clients.** `--live-wait-client` holds the first message of each scene until a client has
//! subscribed to a channel (for a run shorter than the time it takes to connect);
//! `--live-linger S` keeps the server open S seconds after the last scene. Ctrl-C ends both
//! waits and the pacing.
//!
//! **Shutdown.** At the end of the run (and after Ctrl-C) the server stops and its
//! connections get [`SHUTDOWN_GRACE_S`] to close; one that does not — a TCP connection that
//! never completes the WebSocket handshake, which the SDK waits on without a timeout — is
//! abandoned, so no client can keep `flexarm` from exiting. Messages go to stderr through
//! `errln!`: a full or closed stderr is ignored as in the default build, never a panic.
//!
//! **Protocol.** The SDK 0.30 negotiates the WebSocket subprotocol `foxglove.sdk.v1` (or
//! `foxglove.sdk.v1.1`), not the older `foxglove.websocket.v1`; the Foxglove app speaks it.
//!
//! **Build cost (why `live` is not a default feature).** On the shared 2-core machine (other
//! agents building), `cargo build --release -p flexarm` from an empty target folder took
//! 343 s of CPU (user 326 + sys 17); adding `--features live` on top of it took another
//! 299 s (user 286 + sys 13): 45 new crates (tokio, tungstenite, foxglove, …) and, because
//! their features unify with the workspace's (syn, serde, nalgebra), a rebuild of most of
//! the tree. Either way far above the 60 s a default feature may add.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result, bail};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use flexarm_log::{ChannelSpec, LogSink, McapLogError, SinkChannel};

use crate::live_options::LiveOptions;

/// Messages queued per client before the oldest are dropped.
pub const MESSAGE_BACKLOG: usize = 65_536;

/// How often the waits look at the stop flag.
const POLL: Duration = Duration::from_millis(50);

/// Time the server's connections get to close when it stops (s); past it they are abandoned.
pub const SHUTDOWN_GRACE_S: f64 = 1.0;

/// Counts the subscriptions (clients × channels) and wakes the waiters.
#[derive(Default)]
struct Subscriptions {
    count: AtomicUsize,
    lock: Mutex<()>,
    changed: Condvar,
}

impl ServerListener for Subscriptions {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.count.fetch_add(1, Ordering::SeqCst);
        let _guard = self.lock.lock();
        self.changed.notify_all();
    }

    fn on_unsubscribe(&self, _client: Client, _channel: ChannelView) {
        let _ = self
            .count
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| n.checked_sub(1));
    }
}

/// The WebSocket server of one `flexarm run --live` command.
pub struct LiveServer {
    ctx: Arc<Context>,
    handle: Option<foxglove::WebSocketServerHandle>,
    subs: Arc<Subscriptions>,
    options: LiveOptions,
    stop: &'static AtomicBool,
    /// The address actually bound (the port filled in when 0 was asked for).
    pub local_addr: SocketAddr,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("local_addr", &self.local_addr)
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Starts the server on `options.addr`.
    ///
    /// # Errors
    /// An invalid `--speed`/`--live-linger`, or the address cannot be bound.
    pub fn start(options: LiveOptions, stop: &'static AtomicBool) -> Result<Self> {
        if let Some(x) = options.speed
            && !(x.is_finite() && x > 0.0)
        {
            bail!("--speed {x}: must be a finite number > 0 (simulated seconds per second)");
        }
        if !(options.linger_s.is_finite() && options.linger_s >= 0.0) {
            bail!(
                "--live-linger {}: must be a finite number of seconds >= 0",
                options.linger_s
            );
        }
        let ctx = Context::new();
        let subs = Arc::new(Subscriptions::default());
        let handle = WebSocketServer::new()
            .name("flexarm")
            .bind(options.addr.ip().to_string(), options.addr.port())
            .context(&ctx)
            .listener(subs.clone())
            .message_backlog_size(MESSAGE_BACKLOG)
            .start_blocking()
            .with_context(|| format!("--live {}: cannot start the server", options.addr))?;
        let local_addr = SocketAddr::new(options.addr.ip(), handle.port());
        crate::errln!("live: Foxglove WebSocket server on ws://{local_addr}");
        Ok(Self {
            ctx,
            handle: Some(handle),
            subs,
            options,
            stop,
            local_addr,
        })
    }

    /// A sink for one scene's stream.
    #[must_use]
    pub fn scene_sink(&self) -> LiveSink {
        LiveSink {
            ctx: self.ctx.clone(),
            channels: Vec::new(),
            subs: self.subs.clone(),
            options: self.options,
            stop: self.stop,
            start: None,
            last_ns: 0,
            waited: false,
        }
    }

    /// Keeps the server open for `--live-linger` seconds (or until Ctrl-C), then stops it,
    /// waiting at most [`SHUTDOWN_GRACE_S`] for its connections to close.
    pub fn close(mut self) {
        if self.options.linger_s > 0.0 {
            crate::errln!(
                "live: keeping ws://{} open for {} s",
                self.local_addr,
                self.options.linger_s
            );
            sleep_until(
                Instant::now() + Duration::from_secs_f64(self.options.linger_s),
                self.stop,
            );
        }
        if let Some(h) = self.handle.take() {
            stop_within(h, Duration::from_secs_f64(SHUTDOWN_GRACE_S));
        }
    }
}

/// Stops the server and waits at most `grace` for its tasks. The SDK's wait has no
/// deadline and a connection stuck in its handshake never ends, so the wait runs on a
/// thread of its own that is left behind past `grace` (the process is about to exit).
fn stop_within(handle: foxglove::WebSocketServerHandle, grace: Duration) {
    let shutdown = handle.stop();
    let (done, finished) = std::sync::mpsc::channel();
    let waiter = std::thread::Builder::new()
        .name("live-shutdown".into())
        .spawn(move || {
            shutdown.wait_blocking();
            let _ = done.send(());
        });
    if waiter.is_ok() && finished.recv_timeout(grace).is_err() {
        crate::errln!(
            "live: a connection did not close within {} s; abandoned",
            grace.as_secs_f64()
        );
    }
}

/// Sleeps until `deadline` or until `stop` is raised.
fn sleep_until(deadline: Instant, stop: &AtomicBool) {
    loop {
        let now = Instant::now();
        if now >= deadline || stop.load(Ordering::Relaxed) {
            return;
        }
        std::thread::sleep((deadline - now).min(POLL));
    }
}

/// The [`LogSink`] of one scene on a [`LiveServer`] (teed with the MCAP log).
pub struct LiveSink {
    ctx: Arc<Context>,
    channels: Vec<Arc<RawChannel>>,
    subs: Arc<Subscriptions>,
    options: LiveOptions,
    stop: &'static AtomicBool,
    /// Wall-clock time of log time 0 (set at the first message).
    start: Option<Instant>,
    last_ns: u64,
    waited: bool,
}

impl std::fmt::Debug for LiveSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveSink")
            .field("channels", &self.channels.len())
            .field("last_ns", &self.last_ns)
            .finish_non_exhaustive()
    }
}

impl LiveSink {
    /// The id the next channel gets (for [`flexarm_scenario::logging::write_records`]).
    #[must_use]
    pub fn next_channel(&self) -> SinkChannel {
        SinkChannel(u32::try_from(self.channels.len()).unwrap_or(u32::MAX))
    }

    /// The last log time sent.
    #[must_use]
    pub fn last_time_ns(&self) -> u64 {
        self.last_ns
    }

    fn wait_for_client(&mut self) {
        self.waited = true;
        if !self.options.wait_client || self.subs.count.load(Ordering::SeqCst) > 0 {
            return;
        }
        crate::errln!("live: waiting for a client to subscribe (--live-wait-client)");
        let mut guard = self.subs.lock.lock().unwrap_or_else(|e| e.into_inner());
        while self.subs.count.load(Ordering::SeqCst) == 0 && !self.stop.load(Ordering::Relaxed) {
            guard = match self.subs.changed.wait_timeout(guard, POLL) {
                Ok((g, _)) => g,
                Err(e) => e.into_inner().0,
            };
        }
    }

    fn pace(&mut self, log_time_ns: u64) {
        let Some(speed) = self.options.speed else {
            return;
        };
        let start = *self.start.get_or_insert_with(Instant::now);
        let wall_s = log_time_ns as f64 * 1e-9 / speed;
        if let Some(deadline) = start.checked_add(Duration::from_secs_f64(wall_s)) {
            sleep_until(deadline, self.stop);
        }
    }
}

impl Drop for LiveSink {
    fn drop(&mut self) {
        for ch in self.channels.drain(..) {
            ch.close();
        }
    }
}

fn live_error(reason: String) -> McapLogError {
    McapLogError::Invalid {
        name: "live",
        reason,
    }
}

impl LogSink for LiveSink {
    fn add_channel(
        &mut self,
        channel: SinkChannel,
        spec: &ChannelSpec,
    ) -> Result<(), McapLogError> {
        if channel != self.next_channel() {
            return Err(live_error(format!(
                "channel #{} registered after {} channels (ids must be dense)",
                channel.0,
                self.channels.len()
            )));
        }
        let schema = Schema::new(
            spec.schema_name.clone(),
            spec.schema_encoding,
            spec.schema.to_vec(),
        );
        let ch = ChannelBuilder::new(spec.topic.clone())
            .context(&self.ctx)
            .message_encoding(spec.message_encoding)
            .schema(schema)
            .build_raw()
            .map_err(|e| live_error(format!("cannot advertise {}: {e}", spec.topic)))?;
        self.channels.push(ch);
        Ok(())
    }

    fn message(
        &mut self,
        channel: SinkChannel,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), McapLogError> {
        if !self.waited {
            self.wait_for_client();
        }
        self.pace(log_time_ns);
        let ch = self
            .channels
            .get(channel.0 as usize)
            .ok_or_else(|| live_error(format!("message on unregistered channel #{}", channel.0)))?;
        ch.log_with_meta(
            data,
            PartialMetadata {
                log_time: Some(log_time_ns),
            },
        );
        self.last_ns = self.last_ns.max(log_time_ns);
        Ok(())
    }
}
