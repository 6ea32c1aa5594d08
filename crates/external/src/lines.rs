//! The program's standard output, one line at a time, each within a timeout.
//!
//! On unix the calling thread waits on the pipe itself with `poll(2)` and reads what is
//! there: one wake-up per answer. A reader thread feeding a channel (the portable way,
//! used elsewhere) costs a second wake-up per sample, and the two thread switches were
//! most of the per-sample cost of the pipe (73 µs against the in-process PI's 26 ns; see
//! `benches/external.rs` of the runner).

use super::MAX_LINE_BYTES;

/// What the program wrote next.
pub(super) enum Line {
    /// One line, its `\n` included (or the unterminated rest before the output closed).
    Text(String),
    /// More than [`MAX_LINE_BYTES`] bytes without a line end.
    TooLong,
    /// The program closed its output (it exited).
    Closed,
    /// Reading failed.
    Failed(String),
    /// Nothing complete within the timeout.
    Timeout,
    /// The stop flag was raised while waiting (it is looked at every
    /// [`STOP_POLL_S`](super::pipe::STOP_POLL_S)).
    Stopped,
}

/// Where a finished line ends in `pending` (one past its `\n`), or the verdict that the
/// pending bytes can never make a line.
fn split_line(pending: &[u8]) -> Option<Result<usize, Line>> {
    match pending.iter().position(|&b| b == b'\n') {
        Some(i) if i > MAX_LINE_BYTES => Some(Err(Line::TooLong)),
        Some(i) => Some(Ok(i + 1)),
        None if pending.len() > MAX_LINE_BYTES => Some(Err(Line::TooLong)),
        None => None,
    }
}

/// The next line or verdict out of `pending`, if there is one yet: a finished line (taken
/// out of `pending`), a line too long, or — once the output is `closed` — the unterminated
/// rest (taken, so it is given once) and then [`Line::Closed`]. `None`: read more.
fn take_line(pending: &mut Vec<u8>, closed: bool) -> Option<Line> {
    match split_line(pending) {
        Some(Ok(end)) => {
            let text = String::from_utf8_lossy(&pending[..end]).into_owned();
            pending.drain(..end);
            Some(Line::Text(text))
        }
        Some(Err(verdict)) => Some(verdict),
        None if !closed => None,
        None if pending.is_empty() => Some(Line::Closed),
        None => Some(Line::Text(
            String::from_utf8_lossy(&std::mem::take(pending)).into_owned(),
        )),
    }
}

#[cfg(unix)]
pub(super) use poll_reader::Lines;

#[cfg(unix)]
mod poll_reader {
    use std::io::{ErrorKind, Read};
    use std::process::ChildStdout;
    use std::sync::atomic::AtomicBool;
    use std::time::{Duration, Instant};

    use rustix::event::{PollFd, PollFlags, Timespec, poll};

    use super::super::pipe::{slice, stopped};
    use super::{Line, take_line};

    /// The program's output, read by the calling thread (see the module docs).
    pub(crate) struct Lines {
        out: ChildStdout,
        pending: Vec<u8>,
        closed: bool,
    }

    impl Lines {
        pub(crate) fn new(out: ChildStdout) -> Self {
            Self {
                out,
                pending: Vec::with_capacity(256),
                closed: false,
            }
        }

        /// The next line, waiting at most `timeout` for it and giving up when `stop` is
        /// raised.
        pub(crate) fn next(&mut self, timeout: Duration, stop: Option<&AtomicBool>) -> Line {
            let deadline = Instant::now() + timeout;
            let mut chunk = [0u8; 1024];
            loop {
                if let Some(line) = take_line(&mut self.pending, self.closed) {
                    return line;
                }
                if stopped(stop) {
                    return Line::Stopped;
                }
                let left = slice(deadline);
                if left.is_zero() {
                    return Line::Timeout;
                }
                let Ok(wait) = Timespec::try_from(left) else {
                    return Line::Failed(format!("timeout {left:?} out of range"));
                };
                let mut fds = [PollFd::new(&self.out, PollFlags::IN)];
                match poll(&mut fds, Some(&wait)) {
                    Ok(0) => continue,
                    Ok(_) => {}
                    Err(rustix::io::Errno::INTR) => continue,
                    Err(e) => return Line::Failed(e.to_string()),
                }
                // Readable or hung up: this read does not block.
                match self.out.read(&mut chunk) {
                    Ok(0) => self.closed = true,
                    Ok(n) => self.pending.extend_from_slice(&chunk[..n]),
                    Err(e) if e.kind() == ErrorKind::Interrupted => {}
                    Err(e) => return Line::Failed(e.to_string()),
                }
            }
        }

        /// What the program wrote that nobody asked for yet: the bytes already read past
        /// the last line taken, or, when there are none and `look`, what a read that does
        /// not wait finds (`None`: nothing). `look` costs one `poll(2)` with a zero timeout
        /// (about 4 µs on a 19 µs pipe round trip), so the caller asks for it now and then.
        pub(crate) fn unrequested(&mut self, look: bool) -> Option<String> {
            if look && self.pending.is_empty() && !self.closed {
                let mut fds = [PollFd::new(&self.out, PollFlags::IN)];
                if matches!(poll(&mut fds, Some(&Timespec::default())), Ok(n) if n > 0) {
                    let mut chunk = [0u8; 1024];
                    match self.out.read(&mut chunk) {
                        Ok(0) => self.closed = true,
                        Ok(n) => self.pending.extend_from_slice(&chunk[..n]),
                        Err(_) => {}
                    }
                }
            }
            (!self.pending.is_empty()).then(|| String::from_utf8_lossy(&self.pending).into_owned())
        }
    }
}

#[cfg(not(unix))]
pub(super) use thread_reader::Lines;

#[cfg(not(unix))]
mod thread_reader {
    use std::io::Read;
    use std::process::ChildStdout;
    use std::sync::atomic::AtomicBool;
    use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
    use std::time::{Duration, Instant};

    use super::super::pipe::{slice, stopped};
    use super::{Line, take_line};

    /// The program's output, read by a thread into a channel (see the module docs).
    pub(crate) struct Lines {
        lines: Receiver<Line>,
        /// A line [`Lines::unrequested`] received that is not text (the end, an error):
        /// given by the next [`Lines::next`].
        held: Option<Line>,
    }

    impl Lines {
        pub(crate) fn new(mut out: ChildStdout) -> Self {
            let (tx, lines) = channel();
            std::thread::spawn(move || {
                let mut pending = Vec::new();
                let mut closed = false;
                let mut chunk = [0u8; 1024];
                loop {
                    let msg = match take_line(&mut pending, closed) {
                        Some(line) => line,
                        None => match out.read(&mut chunk) {
                            Ok(0) => {
                                closed = true;
                                continue;
                            }
                            Ok(n) => {
                                pending.extend_from_slice(&chunk[..n]);
                                continue;
                            }
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => Line::Failed(e.to_string()),
                        },
                    };
                    let stop = !matches!(msg, Line::Text(_));
                    if tx.send(msg).is_err() || stop {
                        break;
                    }
                }
            });
            Self { lines, held: None }
        }

        pub(crate) fn next(&mut self, timeout: Duration, stop: Option<&AtomicBool>) -> Line {
            if let Some(line) = self.held.take() {
                return line;
            }
            let deadline = Instant::now() + timeout;
            loop {
                if stopped(stop) {
                    return Line::Stopped;
                }
                let wait = slice(deadline);
                if wait.is_zero() {
                    return Line::Timeout;
                }
                match self.lines.recv_timeout(wait) {
                    Ok(line) => return line,
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return Line::Closed,
                }
            }
        }

        /// A line the program wrote that nobody asked for yet, if one has arrived (`look`
        /// does not matter: the reader thread has read it already).
        pub(crate) fn unrequested(&mut self, _look: bool) -> Option<String> {
            if self.held.is_some() {
                return None;
            }
            match self.lines.try_recv() {
                Ok(Line::Text(t)) => Some(t),
                Ok(other) => {
                    self.held = Some(other);
                    None
                }
                Err(_) => None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_line_ends_after_its_newline() {
        assert!(matches!(split_line(b"0.5\nrest"), Some(Ok(4))));
        assert!(split_line(b"0.5").is_none());
    }

    #[test]
    fn a_line_longer_than_the_limit_is_refused_with_or_without_its_end() {
        let mut long = vec![b'1'; MAX_LINE_BYTES + 1];
        assert!(matches!(split_line(&long), Some(Err(Line::TooLong))));
        long.push(b'\n');
        assert!(matches!(split_line(&long), Some(Err(Line::TooLong))));
        let mut ok = vec![b'1'; MAX_LINE_BYTES];
        ok.push(b'\n');
        assert!(matches!(split_line(&ok), Some(Ok(n)) if n == MAX_LINE_BYTES + 1));
    }

    /// After the output closes, the unterminated rest is given once, then `Closed` (again
    /// and again); a finished line is taken out of the pending bytes.
    #[test]
    fn the_rest_after_the_end_is_given_once_then_closed() {
        let mut pending = b"1\n2".to_vec();
        assert!(matches!(take_line(&mut pending, false), Some(Line::Text(s)) if s == "1\n"));
        assert!(take_line(&mut pending, false).is_none());
        assert_eq!(pending, b"2");
        assert!(matches!(take_line(&mut pending, true), Some(Line::Text(s)) if s == "2"));
        assert!(pending.is_empty());
        assert!(matches!(take_line(&mut pending, true), Some(Line::Closed)));
        assert!(matches!(take_line(&mut pending, true), Some(Line::Closed)));
    }

    /// A line written in two pieces is one line; the unterminated rest before the program
    /// exits is a last line; then the output is closed; a silent program times out.
    #[cfg(unix)]
    #[test]
    fn the_reader_joins_pieces_and_reports_the_end_and_silence() {
        use std::process::{Command, Stdio};
        let spawn = |script: &str| {
            let mut child = Command::new("sh")
                .args(["-c", script])
                .stdout(Stdio::piped())
                .spawn()
                .expect("sh");
            let out = child.stdout.take().expect("stdout");
            (child, Lines::new(out))
        };
        let (mut child, mut lines) = spawn("printf 1; sleep 0.05; printf '2\\n3'");
        let t = Duration::from_secs(2);
        assert!(matches!(lines.next(t, None), Line::Text(s) if s == "12\n"));
        assert!(matches!(lines.next(t, None), Line::Text(s) if s == "3"));
        assert!(matches!(lines.next(t, None), Line::Closed));
        child.wait().expect("wait");
        let (mut child, mut lines) = spawn("sleep 1");
        let start = std::time::Instant::now();
        assert!(matches!(
            lines.next(Duration::from_millis(100), None),
            Line::Timeout
        ));
        assert!(start.elapsed() < Duration::from_millis(900));
        child.kill().expect("kill");
        child.wait().expect("wait");
    }

    /// A wait as long as the longest sample timeout ends soon after the stop flag rises
    /// (it is looked at between slices of the wait), not at the timeout.
    #[cfg(unix)]
    #[test]
    fn a_raised_stop_flag_ends_the_wait_for_a_line() {
        use std::process::{Command, Stdio};
        use std::sync::atomic::{AtomicBool, Ordering};
        let mut child = Command::new("sh")
            .args(["-c", "sleep 10"])
            .stdout(Stdio::piped())
            .spawn()
            .expect("sh");
        let mut lines = Lines::new(child.stdout.take().expect("stdout"));
        let stop = AtomicBool::new(false);
        let start = std::time::Instant::now();
        let line = std::thread::scope(|s| {
            s.spawn(|| {
                std::thread::sleep(Duration::from_millis(150));
                stop.store(true, Ordering::Relaxed);
            });
            lines.next(Duration::from_secs(8), Some(&stop))
        });
        assert!(matches!(line, Line::Stopped));
        let took = start.elapsed();
        assert!(
            took >= Duration::from_millis(150) && took < Duration::from_secs(4),
            "{took:?}"
        );
        child.kill().expect("kill");
        child.wait().expect("wait");
    }
}
