//! External controllers (software in the loop): a program that flexarm starts and talks to
//! over its standard input and output, one line per sample (protocol version
//! [`PROTOCOL_VERSION`], documented in `docs/external-controllers.md`).
//!
//! ```text
//! flexarm → program   flexarm 1 dt_s=<dt> controller=<name> inputs=t_s,r,y outputs=u
//! program → flexarm   flexarm-controller 1                       (within the start timeout)
//! flexarm → program   <t_s> <r> <y>                              (one line per sample)
//! program → flexarm   <u>                                        (within the sample timeout)
//! flexarm → program   reset     program → flexarm   ok           (before a further run)
//! flexarm → program   end       (stdin closed; the program exits; its process group gets
//!                                SIGTERM after 0.5 s, SIGKILL 0.5 s later)
//! ```
//!
//! A scene file never starts a program by itself: the scenario's `RunOptions`'s
//! `allow_external` (the runner's `--allow-external`) must be set. Every failure — the
//! program cannot start, does not answer within the timeout, exits, answers with a line
//! that is not one finite number — stops the run with the scenario's `Error::External` naming the
//! controller, the sample and the last lines the program wrote to its standard error. The
//! program runs in its own process group, ended as a whole (see [`pipe`]), and is always
//! waited for, so nothing it started is left behind.
//!
//! No wait is unbounded: a write to a program that stops reading its input ends at the
//! sample timeout like a missing answer, and every wait gives up within
//! [`STOP_POLL_S`](pipe::STOP_POLL_S) of the stop flag (SIGINT) being raised. A controller
//! stopped that way reports no failure: the sample in flight gets u = 0, the closed loop
//! sees the flag and ends the run as interrupted, and the program is ended.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use flexarm_control::realtime::RealTimeController;

mod command;
mod error;
mod lines;
mod start;
use lines::{Line, Lines};
pub mod pipe;
use pipe::{Input, WriteError};

pub use command::shown_command;
pub use error::Error;

/// The protocol version flexarm speaks.
pub const PROTOCOL_VERSION: u32 = 1;

/// Time the program has to answer the hello line (s).
pub const START_TIMEOUT_S: f64 = 2.5;

/// Time a program has to exit after `end` before it is killed (s).
pub const EXIT_GRACE_S: f64 = 0.5;

/// Longest line accepted from the program (bytes).
pub const MAX_LINE_BYTES: usize = 4096;

/// Lines of the program's standard error kept for error messages.
const STDERR_TAIL_LINES: usize = 8;

/// A line the program wrote, shown with its control characters escaped (a program's
/// standard error reaches the user's terminal through flexarm's messages).
fn shown_line(line: &str) -> String {
    line.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// What to start and how long to wait.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalSpec {
    /// Program and arguments (`command[0]` is looked up on `PATH`).
    pub command: Vec<String>,
    /// Time the program has to answer one sample (s), in
    /// (0, the scenario plan's `MAX_SAMPLE_TIMEOUT_S`].
    pub timeout_s: f64,
    /// Working directory of the program (the scene file's folder).
    pub dir: PathBuf,
}

/// A running external controller (see the module docs), stopped early by the stop flag it
/// borrows.
pub struct ExternalController<'a> {
    name: String,
    spec: ExternalSpec,
    dt_s: f64,
    child: Option<Child>,
    stdin: Option<Input>,
    lines: Option<Lines>,
    stderr_tail: Arc<Mutex<VecDeque<String>>>,
    sample: u64,
    failure: Option<String>,
    /// The stop flag rose while waiting on the program: it has been ended.
    interrupted: bool,
    stop: Option<&'a AtomicBool>,
    line: String,
}

impl std::fmt::Debug for ExternalController<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExternalController")
            .field("name", &self.name)
            .field("command", &self.spec.command)
            .field("sample", &self.sample)
            .finish_non_exhaustive()
    }
}

impl<'a> ExternalController<'a> {
    /// Starts the program (in a process group of its own) and exchanges the hello lines;
    /// every wait on the program from here on gives up when `stop` is raised.
    ///
    /// # Errors
    /// A message naming the controller: the program cannot start, or does not answer the
    /// hello with `flexarm-controller 1` within [`START_TIMEOUT_S`] (or `stop` rose).
    fn open(
        name: &str,
        spec: &ExternalSpec,
        dt_s: f64,
        stop: Option<&'a AtomicBool>,
    ) -> Result<Self, String> {
        let Some((program, args)) = spec.command.split_first() else {
            return Err(format!("external controller `{name}`: empty command"));
        };
        let mut child = pipe::own_group(&mut Command::new(program))
            .args(args)
            .current_dir(&spec.dir)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                format!(
                    "external controller `{name}`: cannot start {:?} in {}: {e}",
                    spec.command,
                    spec.dir.display()
                )
            })?;
        let stdin = match child.stdin.take().map(Input::new).transpose() {
            Ok(stdin) => stdin,
            Err(e) => {
                pipe::end_group(&mut child, Duration::ZERO);
                return Err(format!(
                    "external controller `{name}`: cannot set up its input pipe: {e}"
                ));
            }
        };
        let lines = child.stdout.take().map(Lines::new);
        let stderr_tail = Arc::new(Mutex::new(VecDeque::new()));
        if let Some(err) = child.stderr.take() {
            let tail = Arc::clone(&stderr_tail);
            std::thread::spawn(move || {
                let reader = BufReader::new(err.take(1 << 24));
                for line in reader.lines() {
                    let Ok(line) = line else { break };
                    if let Ok(mut t) = tail.lock() {
                        if t.len() == STDERR_TAIL_LINES {
                            t.pop_front();
                        }
                        let mut line = line;
                        line.truncate(300);
                        t.push_back(line);
                    }
                }
            });
        }
        let mut me = Self {
            name: name.to_owned(),
            spec: spec.clone(),
            dt_s,
            child: Some(child),
            stdin,
            lines,
            stderr_tail,
            sample: 0,
            failure: None,
            interrupted: false,
            stop,
            line: String::with_capacity(96),
        };
        let hello = format!(
            "flexarm {PROTOCOL_VERSION} dt_s={dt_s:e} controller={} inputs=t_s,r,y outputs=u\n",
            name.replace(char::is_whitespace, "_")
        );
        let start = Duration::from_secs_f64(START_TIMEOUT_S);
        let answer = me.send(&hello, start).and_then(|()| me.receive(start));
        match answer {
            Ok(a) if a.trim() == format!("flexarm-controller {PROTOCOL_VERSION}") => Ok(me),
            Ok(a) => Err(me.describe(
                "at the hello",
                &format!(
                    "answered {:?}; expected \"flexarm-controller {PROTOCOL_VERSION}\"",
                    short(&a)
                ),
            )),
            Err(e) => Err(me.describe("at the hello", &e)),
        }
    }

    /// Writes `text` to the program within `timeout` (see [`pipe`]).
    fn send(&mut self, text: &str, timeout: Duration) -> Result<(), String> {
        let Some(stdin) = self.stdin.as_mut() else {
            return Err("its input is closed".into());
        };
        match stdin.write_all(text.as_bytes(), Instant::now() + timeout, self.stop) {
            Ok(()) => Ok(()),
            Err(WriteError::Timeout) => Err(format!(
                "does not read its input: a line could not be written within {} s (the pipe \
                 is full)",
                timeout.as_secs_f64()
            )),
            Err(WriteError::Stopped) => Err(INTERRUPTED.into()),
            Err(WriteError::Failed(e)) => {
                Err(format!("cannot write to it ({e}); it has probably exited"))
            }
        }
    }

    fn receive(&mut self, timeout: Duration) -> Result<String, String> {
        let Some(lines) = self.lines.as_mut() else {
            return Err("its output is closed".into());
        };
        match lines.next(timeout, self.stop) {
            Line::Text(t) => Ok(t),
            Line::TooLong => Err(format!("wrote a line longer than {MAX_LINE_BYTES} bytes")),
            Line::Closed => Err(format!("exited ({})", self.exit_status())),
            Line::Failed(e) => Err(format!("cannot read its output: {e}")),
            Line::Timeout => Err(format!("did not answer within {} s", timeout.as_secs_f64())),
            Line::Stopped => Err(INTERRUPTED.into()),
        }
    }

    /// The exit status, waiting briefly for the process to finish closing.
    fn exit_status(&mut self) -> String {
        let Some(child) = self.child.as_mut() else {
            return "already stopped".into();
        };
        let until = Instant::now() + Duration::from_millis(500);
        loop {
            match child.try_wait() {
                Ok(Some(s)) => return s.to_string(),
                Ok(None) if Instant::now() < until => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Ok(None) => return "output closed, still running".into(),
                Err(e) => return format!("status unknown: {e}"),
            }
        }
    }

    fn describe(&mut self, when: &str, what: &str) -> String {
        let tail: Vec<String> = self
            .stderr_tail
            .lock()
            .map(|t| t.iter().cloned().collect())
            .unwrap_or_default();
        let mut msg = format!(
            "external controller `{}` ({}) {when}: {what}",
            self.name,
            shown_command(&self.spec.command)
        );
        if !tail.is_empty() {
            msg.push_str("; its last standard-error lines: ");
            let shown: Vec<String> = tail.iter().map(|l| shown_line(l)).collect();
            msg.push_str(&shown.join(" | "));
        }
        self.stop();
        msg
    }

    fn fail(&mut self, what: &str) -> f64 {
        let when = format!(
            "at sample {} (t = {} s)",
            self.sample,
            self.sample as f64 * self.dt_s
        );
        self.failure = Some(self.describe(&when, what));
        f64::NAN
    }

    /// Whether `error` (of [`Self::send`] or [`Self::receive`]) is the stop flag's; then
    /// the program is ended and the controller marked interrupted.
    fn interrupted_by(&mut self, error: &str) -> bool {
        if error == INTERRUPTED {
            self.interrupted = true;
            self.stop();
        }
        self.interrupted
    }

    /// Ends the program: `end` (if the pipe takes it at once), stdin closed, its process
    /// group ended after [`EXIT_GRACE_S`] ([`pipe::end_group`]), always waited for.
    fn stop(&mut self) {
        if let Some(mut stdin) = self.stdin.take() {
            let _ = stdin.write_all(b"end\n", Instant::now(), None);
        }
        // Nobody reads the output from here on: closed, a program still writing gets a
        // broken pipe instead of blocking on a full one through the grace time.
        self.lines = None;
        let Some(mut child) = self.child.take() else {
            return;
        };
        pipe::end_group(&mut child, Duration::from_secs_f64(EXIT_GRACE_S));
    }

    /// The process id (while running).
    #[must_use]
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }
}

impl Drop for ExternalController<'_> {
    fn drop(&mut self) {
        self.stop();
    }
}

/// What [`ExternalController::send`] and [`ExternalController::receive`] answer when the
/// stop flag ended the wait.
const INTERRUPTED: &str = "interrupted";

/// How often (in samples) the pipe is polled for lines nobody asked for (see
/// `ExternalController::step`).
const UNREQUESTED_POLL_SAMPLES: u64 = 64;

fn short(s: &str) -> String {
    let t = s.trim_end();
    if t.chars().count() > 80 {
        format!("{}…", t.chars().take(80).collect::<String>())
    } else {
        t.to_owned()
    }
}

impl RealTimeController for ExternalController<'_> {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        if self.failure.is_some() {
            return f64::NAN;
        }
        if self.interrupted {
            return 0.0;
        }
        use std::fmt::Write as _;
        // The protocol is one answer line per request: anything already written before
        // this request is a second line of an earlier answer. What was read with the last
        // answer is checked every sample (free); the pipe itself every
        // `UNREQUESTED_POLL_SAMPLES` samples (a syscall). A program that writes two lines
        // per answer is caught within that many samples (a stray line read as the next
        // answer shifts every answer by one until then).
        let look = self.sample.is_multiple_of(UNREQUESTED_POLL_SAMPLES);
        if let Some(extra) = self.lines.as_mut().and_then(|l| l.unrequested(look)) {
            return self.fail(&format!(
                "wrote {:?} before it was asked for this sample: more than one line for an \
                 earlier one (the protocol is one line per sample)",
                short(&extra)
            ));
        }
        let t = self.sample as f64 * self.dt_s;
        self.line.clear();
        let _ = writeln!(self.line, "{t:e} {r:e} {y:e}");
        let line = std::mem::take(&mut self.line);
        let timeout = Duration::from_secs_f64(self.spec.timeout_s);
        let sent = self.send(&line, timeout);
        self.line = line;
        if let Err(e) = sent {
            if self.interrupted_by(&e) {
                return 0.0;
            }
            return self.fail(&e);
        }
        let u = match self.receive(timeout) {
            Ok(a) => match a.trim().parse::<f64>() {
                Ok(u) if u.is_finite() => u,
                Ok(u) => return self.fail(&format!("answered u = {u}; u must be finite")),
                Err(_) => {
                    return self.fail(&format!(
                        "answered {:?}; expected one number (the torque u)",
                        short(&a)
                    ));
                }
            },
            Err(e) if self.interrupted_by(&e) => return 0.0,
            Err(e) => return self.fail(&e),
        };
        self.sample += 1;
        u
    }

    fn reset(&mut self) {
        if self.failure.is_some() || self.interrupted || self.sample == 0 {
            return;
        }
        let timeout = Duration::from_secs_f64(self.spec.timeout_s);
        let answer = self
            .send("reset\n", timeout)
            .and_then(|()| self.receive(timeout));
        match answer {
            Ok(a) if a.trim() == "ok" => self.sample = 0,
            Ok(a) => {
                self.fail(&format!(
                    "answered {:?} to reset; expected \"ok\"",
                    short(&a)
                ));
            }
            Err(e) => {
                if !self.interrupted_by(&e) {
                    self.fail(&format!("at reset: {e}"));
                }
            }
        }
    }

    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    fn signal_names(&self) -> &'static [&'static str] {
        &[]
    }

    fn signals(&self, _out: &mut [f64]) {}

    fn failure(&self) -> Option<String> {
        self.failure.clone()
    }
}

/// The folder a scene's external commands run in: the scene file's folder (`.` for a bare
/// file name).
#[must_use]
pub fn scene_dir(scene_path: &Path) -> PathBuf {
    match scene_path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}
