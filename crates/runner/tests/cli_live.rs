//! `flexarm run --live` (feature `live`) as a real binary on loopback: a client speaking the
//! Foxglove WebSocket protocol (subprotocol `foxglove.sdk.v1`, which the SDK 0.30 negotiates: the
//! Foxglove WebSocket protocol with inline schemas) receives the server info and the
//! advertised channels (the MCAP log's topics), subscribes to a loop channel and receives
//! every message of it, with the same log times and bytes (hence the same `y`) as the MCAP.
//! A TCP connection that never completes the WebSocket handshake does not keep the run from
//! exiting (nor SIGINT from ending it), and a full stderr is no panic.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use serde_json::{Value, json};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

mod common;

const TOPIC: &str = "/loop/proposed/step";

/// A 3 s two-controller set-point scene on the linear twin, with a small identification
/// experiment (so `/identification` is advertised too).
fn scene() -> String {
    common::paper_scene(
        "linear",
        3.0,
        3,
        Some(12),
        &format!(
            "{}[[case]]\nname = \"step\"\nkind = \"step\"\n",
            common::both_controllers("nominal")
        ),
    )
}

/// What the client saw.
#[derive(Default)]
struct Seen {
    server_name: Option<String>,
    /// Advertised channels: topic → (id, schema name, encoding).
    channels: BTreeMap<String, (u64, String, String)>,
    /// `(log time, payload)` of the subscribed channel's messages.
    messages: Vec<(u64, Vec<u8>)>,
}

fn read_until_closed(ws: &mut WebSocket<MaybeTlsStream<TcpStream>>) -> Seen {
    let mut seen = Seen::default();
    let mut subscribed = false;
    const SUB_ID: u32 = 7;
    loop {
        let msg = match ws.read() {
            Ok(m) => m,
            // The server stops after --live-linger: the connection ends.
            Err(
                tungstenite::Error::ConnectionClosed
                | tungstenite::Error::AlreadyClosed
                | tungstenite::Error::Protocol(_),
            ) => break,
            Err(tungstenite::Error::Io(e))
                if e.kind() != std::io::ErrorKind::WouldBlock
                    && e.kind() != std::io::ErrorKind::TimedOut =>
            {
                break;
            }
            Err(e) => panic!("websocket read: {e}"),
        };
        match msg {
            Message::Text(text) => {
                let v: Value = serde_json::from_str(text.as_str()).expect("JSON control message");
                match v["op"].as_str() {
                    Some("serverInfo") => {
                        seen.server_name = v["name"].as_str().map(str::to_owned);
                    }
                    Some("advertise") => {
                        for c in v["channels"].as_array().expect("channels[]") {
                            let topic = c["topic"].as_str().expect("topic").to_owned();
                            let id = c["id"].as_u64().expect("id");
                            let schema = c["schemaName"].as_str().unwrap_or("").to_owned();
                            let enc = c["encoding"].as_str().unwrap_or("").to_owned();
                            seen.channels.insert(topic, (id, schema, enc));
                        }
                        if !subscribed && let Some((id, _, _)) = seen.channels.get(TOPIC) {
                            let sub = json!({
                                "op": "subscribe",
                                "subscriptions": [{"id": SUB_ID, "channelId": id}],
                            });
                            ws.send(Message::Text(sub.to_string().into()))
                                .expect("subscribe");
                            subscribed = true;
                        }
                    }
                    _ => {}
                }
            }
            // messageData: opcode 1, u32 subscription id, u64 log time (little endian).
            Message::Binary(data) if data.len() >= 13 && data[0] == 1 => {
                let sub = u32::from_le_bytes(data[1..5].try_into().expect("4 bytes"));
                assert_eq!(sub, SUB_ID, "message on a subscription we did not make");
                let t = u64::from_le_bytes(data[5..13].try_into().expect("8 bytes"));
                seen.messages.push((t, data[13..].to_vec()));
            }
            Message::Close(_) => break,
            _ => {}
        }
    }
    seen
}

#[test]
fn a_foxglove_client_receives_the_loop_signals_of_the_mcap() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene_path = common::write(dir.path(), "live.toml", &scene());
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args([
            "run",
            scene_path.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
            // Port 0: any free port, printed on stderr.
            "--live",
            "127.0.0.1:0",
            "--live-wait-client",
            "--live-linger",
            "3",
            // Paced (3 s of simulation in 0.06 s of wall-clock time): the paced path streams
            // the same messages.
            "--speed",
            "50",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("flexarm starts");
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(addr) = line.strip_prefix("live: Foxglove WebSocket server on ws://") {
                let _ = tx.send(addr.to_owned());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let addr = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the server announces its address");
    assert!(addr.starts_with("127.0.0.1:"), "{addr}");

    let mut request = format!("ws://{addr}")
        .into_client_request()
        .expect("request");
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.sdk.v1".parse().expect("header"),
    );
    let (mut ws, response) = tungstenite::connect(request).expect("connect");
    assert_eq!(
        response
            .headers()
            .get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok()),
        Some("foxglove.sdk.v1")
    );
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(120)))
            .expect("timeout");
    }
    let seen = read_until_closed(&mut ws);
    let status = child.wait().expect("flexarm ends");
    let log = reader.join().expect("stderr reader");
    assert!(status.success(), "flexarm run --live: {status}\n{log}");

    assert_eq!(seen.server_name.as_deref(), Some("flexarm"));
    // The MCAP's channels are the advertised ones (same schema and encoding).
    let bytes = std::fs::read(out.join("live.mcap")).expect("the MCAP is still written");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("a finished file has a summary");
    for c in summary.channels.values() {
        let (_, schema, enc) = seen
            .channels
            .get(&c.topic)
            .unwrap_or_else(|| panic!("{} not advertised: {:?}", c.topic, seen.channels.keys()));
        assert_eq!(enc, &c.message_encoding, "{}", c.topic);
        let mcap_schema = c.schema.as_ref().map_or("", |s| s.name.as_str());
        assert_eq!(schema, mcap_schema, "{}", c.topic);
    }
    assert_eq!(seen.channels.len(), summary.channels.len());
    for t in ["/identification", "/arm/proposed/step/tf", "/expectations"] {
        assert!(seen.channels.contains_key(t), "{t} not advertised");
    }

    // Every message of the loop channel, with the MCAP's log times and bytes.
    let mut expected = Vec::new();
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        if m.channel.topic == TOPIC {
            expected.push((m.log_time, m.data.to_vec()));
        }
    }
    // 3 s at 1 kHz logged at 200 Hz.
    assert_eq!(expected.len(), 601);
    assert_eq!(seen.messages.len(), expected.len(), "messages received");
    let y = |data: &[u8]| {
        // Protobuf (the default encoding): t, r, r_filtered, y, …
        common::protobuf_doubles(data).expect("protobuf loop record")[3]
    };
    let mut moved = false;
    for ((t_live, live), (t_mcap, file)) in seen.messages.iter().zip(&expected) {
        assert_eq!(t_live, t_mcap, "log time");
        assert_eq!(y(live), y(file), "y at {t_live} ns");
        assert_eq!(live, file, "message at {t_live} ns");
        moved |= y(file).abs() > 0.1;
    }
    assert!(moved, "the step response moves the hub");
}

#[test]
fn a_bad_speed_exits_2_before_opening_a_port() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene_path = common::write(dir.path(), "live.toml", &scene());
    let out = dir.path().join("out");
    let o = common::flexarm(&[
        "run",
        scene_path.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
        "--live",
        "127.0.0.1:0",
        "--speed",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--speed 0: must be a finite number > 0"),
        "{err}"
    );
    assert!(!err.contains("ws://"), "no server was started: {err}");
}

/// Starts `run --live 127.0.0.1:0` on the test scene with `extra` flags; the child and its
/// announced address (read from stderr by a thread that then keeps draining it).
fn live_run(dir: &std::path::Path, extra: &[&str]) -> (std::process::Child, String) {
    let scene_path = common::write(dir, "live.toml", &scene());
    let out = dir.join("out");
    let mut args = vec![
        "run".to_owned(),
        scene_path.to_str().expect("utf-8").to_owned(),
        "--out".to_owned(),
        out.to_str().expect("utf-8").to_owned(),
        "--live".to_owned(),
        "127.0.0.1:0".to_owned(),
    ];
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("flexarm starts");
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(addr) = line.strip_prefix("live: Foxglove WebSocket server on ws://") {
                let _ = tx.send(addr.to_owned());
            }
        }
    });
    let addr = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the server announces its address");
    (child, addr)
}

/// Waits at most `limit` for `child` (killed and failed past it); its status and the time.
fn wait_within(
    child: &mut std::process::Child,
    limit: Duration,
) -> (std::process::ExitStatus, Duration) {
    let start = std::time::Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("try_wait") {
            return (s, start.elapsed());
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("flexarm run --live still running after {limit:?} (killed)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// An idle TCP connection that never sends its WebSocket handshake: the run still ends by
/// itself (exit 0) within the shutdown grace, where it used to wait for that connection
/// forever, deaf to SIGINT.
#[test]
fn an_idle_connection_does_not_keep_the_run_from_exiting() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (mut child, addr) = live_run(dir.path(), &["--speed", "10"]);
    let idle = TcpStream::connect(&addr).expect("connect");
    let (status, took) = wait_within(&mut child, Duration::from_secs(60));
    assert!(status.success(), "{status}");
    // 3 s of simulation at 10× is 0.3 s; the grace is 1 s.
    assert!(took < Duration::from_secs(20), "{took:?}");
    drop(idle);
}

/// The same idle connection and a long linger: SIGINT ends the command at once (exit 0:
/// the runs had finished), the connection abandoned after the grace.
#[test]
fn sigint_ends_a_live_run_held_by_an_idle_connection() {
    if !std::path::Path::new("/bin/kill").exists()
        && !std::path::Path::new("/usr/bin/kill").exists()
    {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let (mut child, addr) = live_run(dir.path(), &["--live-linger", "600"]);
    let idle = TcpStream::connect(&addr).expect("connect");
    std::thread::sleep(Duration::from_millis(1500));
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let (status, took) = wait_within(&mut child, Duration::from_secs(60));
    assert!(
        matches!(status.code(), Some(0 | 2)),
        "exit {status} after SIGINT"
    );
    assert!(took < Duration::from_secs(5), "{took:?} after SIGINT");
    drop(idle);
}

/// `2>/dev/full`: the live server's messages cannot be written; that is no panic (101),
/// the run's own exit code stands (0), as in the default build.
#[test]
fn a_full_stderr_is_no_panic() {
    let full = match std::fs::OpenOptions::new().write(true).open("/dev/full") {
        Ok(f) => f,
        Err(_) => return,
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let scene_path = common::write(dir.path(), "live.toml", &scene());
    let out = dir.path().join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args([
            "run",
            scene_path.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
            "--live",
            "127.0.0.1:0",
        ])
        .stdout(Stdio::null())
        .stderr(full)
        .status()
        .expect("flexarm runs");
    assert_eq!(status.code(), Some(0), "{status}");
}
