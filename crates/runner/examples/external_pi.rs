//! A PI controller as an external program (protocol version 1, see
//! `docs/external-controllers.md`), standard library only: the Rust twin of
//! `examples/controllers/pi.py`, with the same discretisation as `kind = "pid"`.
//!
//! ```text
//! cargo build --release -p flexarm --example external_pi
//! # in a scene:  command = ["/path/to/target/release/examples/external_pi", "0.1", "0.05"]
//! ```
//! Arguments: `kp ki` (default 0.1 0.05).

use std::io::{BufRead, Write};

fn main() -> std::process::ExitCode {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let kp = args.first().copied().unwrap_or(0.1);
    let ki = args.get(1).copied().unwrap_or(0.05);
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let mut out = std::io::stdout().lock();
    let mut line = String::new();
    if input.read_line(&mut line).is_err() {
        return std::process::ExitCode::from(1);
    }
    let mut words = line.split_whitespace();
    if words.next() != Some("flexarm") || words.next() != Some("1") {
        eprintln!("external_pi: unsupported hello {line:?}");
        return std::process::ExitCode::from(1);
    }
    let Some(dt) = words
        .find_map(|w| w.strip_prefix("dt_s="))
        .and_then(|v| v.parse::<f64>().ok())
    else {
        eprintln!("external_pi: no dt_s in the hello");
        return std::process::ExitCode::from(1);
    };
    let ki_dt = ki * dt;
    let mut integral = 0.0;
    if writeln!(out, "flexarm-controller 1")
        .and_then(|()| out.flush())
        .is_err()
    {
        return std::process::ExitCode::from(1);
    }
    loop {
        line.clear();
        match input.read_line(&mut line) {
            Ok(0) | Err(_) => return std::process::ExitCode::SUCCESS,
            Ok(_) => {}
        }
        let reply = match line.trim() {
            "end" => return std::process::ExitCode::SUCCESS,
            "reset" => {
                integral = 0.0;
                "ok".to_owned()
            }
            sample => {
                let v: Vec<f64> = sample
                    .split_whitespace()
                    .filter_map(|w| w.parse().ok())
                    .collect();
                let [_t, r, y] = v[..] else {
                    eprintln!("external_pi: malformed sample {sample:?}");
                    return std::process::ExitCode::from(1);
                };
                let u = kp * r - kp * y + integral;
                integral += ki_dt * (r - y);
                format!("{u:e}")
            }
        };
        if writeln!(out, "{reply}").and_then(|()| out.flush()).is_err() {
            return std::process::ExitCode::from(1);
        }
    }
}
