//! The program's standard input, written without ever blocking past a deadline, and its
//! process group, ended as a whole.
//!
//! A program that stops reading its input fills the pipe (64 KiB on Linux); a plain
//! `write(2)` then blocks until it reads again, that is forever, and no signal handler can
//! help (the handler only raises the stop flag). So on unix the pipe is non-blocking and a
//! write that finds it full waits on it with `poll(2)`, in slices of at most
//! [`STOP_POLL_S`], until the deadline or the stop flag.
//!
//! The program runs in its own process group (its pid is the group's id): what it starts —
//! a shell's children, helpers, a daemon that keeps the group — gets SIGTERM with it at the
//! end, then SIGKILL after the grace. (A program that moves to a session of its own with
//! `setsid` leaves the group; nothing short of a cgroup follows it.)

use std::io::{ErrorKind, Write};
use std::process::{Child, ChildStdin, Command};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The longest a wait on the program lasts before the stop flag is looked at again (s).
pub const STOP_POLL_S: f64 = 0.05;

/// Whether the stop flag (if any) is raised.
pub(super) fn stopped(stop: Option<&AtomicBool>) -> bool {
    stop.is_some_and(|s| s.load(Ordering::Relaxed))
}

/// The time of the next wait: what is left until `deadline`, at most [`STOP_POLL_S`].
pub(super) fn slice(deadline: Instant) -> Duration {
    deadline
        .saturating_duration_since(Instant::now())
        .min(Duration::from_secs_f64(STOP_POLL_S))
}

/// Why a write did not go through.
#[derive(Debug)]
pub(super) enum WriteError {
    /// The pipe stayed full until the deadline: the program does not read its input.
    Timeout,
    /// The stop flag was raised while waiting.
    Stopped,
    /// Writing failed (the program has exited: a broken pipe).
    Failed(std::io::Error),
}

/// The program's standard input (see the module docs).
pub(super) struct Input {
    pipe: ChildStdin,
}

impl Input {
    /// Makes the pipe non-blocking (unix).
    ///
    /// # Errors
    /// The pipe's mode cannot be set.
    pub(super) fn new(pipe: ChildStdin) -> std::io::Result<Self> {
        #[cfg(unix)]
        rustix::io::ioctl_fionbio(&pipe, true)?;
        Ok(Self { pipe })
    }

    /// Writes all of `bytes` by `deadline`, giving up when `stop` is raised.
    pub(super) fn write_all(
        &mut self,
        mut bytes: &[u8],
        deadline: Instant,
        stop: Option<&AtomicBool>,
    ) -> Result<(), WriteError> {
        while !bytes.is_empty() {
            match self.pipe.write(bytes) {
                Ok(0) => {
                    return Err(WriteError::Failed(ErrorKind::WriteZero.into()));
                }
                Ok(n) => bytes = &bytes[n..],
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    self.wait_writable(deadline, stop)?;
                }
                Err(e) => return Err(WriteError::Failed(e)),
            }
        }
        Ok(())
    }

    /// Waits until the pipe has room, the deadline passes or `stop` is raised.
    #[cfg(unix)]
    fn wait_writable(
        &self,
        deadline: Instant,
        stop: Option<&AtomicBool>,
    ) -> Result<(), WriteError> {
        use rustix::event::{PollFd, PollFlags, Timespec, poll};
        loop {
            if stopped(stop) {
                return Err(WriteError::Stopped);
            }
            let wait = slice(deadline);
            if wait.is_zero() {
                return Err(WriteError::Timeout);
            }
            let wait = Timespec::try_from(wait)
                .map_err(|_| WriteError::Failed(ErrorKind::InvalidInput.into()))?;
            let mut fds = [PollFd::new(&self.pipe, PollFlags::OUT)];
            match poll(&mut fds, Some(&wait)) {
                // Writable, or the reader is gone (the next write says so).
                Ok(n) if n > 0 => return Ok(()),
                Ok(_) | Err(rustix::io::Errno::INTR) => {}
                Err(e) => return Err(WriteError::Failed(e.into())),
            }
        }
    }

    /// A blocking pipe never reports that it is full.
    #[cfg(not(unix))]
    fn wait_writable(&self, _: Instant, _: Option<&AtomicBool>) -> Result<(), WriteError> {
        std::thread::sleep(Duration::from_millis(1));
        Ok(())
    }
}

/// Starts `command`'s program in a process group of its own (unix).
pub(super) fn own_group(command: &mut Command) -> &mut Command {
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        command.process_group(0)
    }
    #[cfg(not(unix))]
    command
}

/// Waits until `child` has exited (it is reaped) or `until` passes; whether it exited.
fn exited_by(child: &mut Child, until: Instant) -> bool {
    loop {
        match child.try_wait() {
            Ok(Some(_)) => return true,
            Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(2)),
            Ok(None) | Err(_) => return false,
        }
    }
}

/// Ends the program started by [`own_group`] and everything left in its group: `grace` for
/// the program to exit by itself (it was told to), SIGTERM to the group, `grace` more, then
/// SIGKILL to the group; the program is always reaped.
pub(super) fn end_group(child: &mut Child, grace: Duration) {
    let program_exited = exited_by(child, Instant::now() + grace);
    #[cfg(unix)]
    {
        use rustix::process::{Pid, Signal, kill_process_group, test_kill_process_group};
        // The group's id is the program's pid, reserved while any member lives (so it
        // cannot be another group's, even once the program is reaped). No member left:
        // ESRCH, and nothing more to do.
        let group = Pid::from_child(child);
        if kill_process_group(group, Signal::TERM).is_ok() {
            let until = Instant::now() + grace;
            let mut program_exited = program_exited;
            while Instant::now() < until {
                program_exited = program_exited || matches!(child.try_wait(), Ok(Some(_)));
                if program_exited && test_kill_process_group(group).is_err() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            let _ = kill_process_group(group, Signal::KILL);
        }
    }
    #[cfg(not(unix))]
    let _ = program_exited;
    let _ = child.kill();
    let _ = child.wait();
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::process::Stdio;

    fn silent_reader() -> (Child, Input) {
        let mut child = own_group(Command::new("sh").args(["-c", "sleep 30"]))
            .stdin(Stdio::piped())
            .spawn()
            .expect("sh");
        let input = Input::new(child.stdin.take().expect("stdin")).expect("non-blocking");
        (child, input)
    }

    /// A program that never reads: writing more than the pipe holds ends at the deadline
    /// (a blocking write would wait forever), and at once when the stop flag is raised.
    #[test]
    fn a_full_pipe_times_out_or_stops_instead_of_blocking() {
        let (mut child, mut input) = silent_reader();
        let big = vec![b'0'; 1 << 20];
        let start = Instant::now();
        let r = input.write_all(&big, start + Duration::from_millis(200), None);
        assert!(matches!(r, Err(WriteError::Timeout)), "{r:?}");
        let took = start.elapsed();
        assert!(took >= Duration::from_millis(190) && took < Duration::from_secs(5));
        let stop = AtomicBool::new(true);
        let start = Instant::now();
        let r = input.write_all(&big, start + Duration::from_secs(30), Some(&stop));
        assert!(matches!(r, Err(WriteError::Stopped)), "{r:?}");
        assert!(start.elapsed() < Duration::from_secs(5));
        end_group(&mut child, Duration::from_millis(100));
    }

    /// A grandchild that ignores the end of its parent's input is ended with the group.
    #[test]
    fn the_whole_group_ends() {
        let dir = tempfile::tempdir().expect("temp dir");
        let pid_file = dir.path().join("grandchild.pid");
        let script = format!("sleep 300 & echo $! > {}; wait", pid_file.display());
        let mut child = own_group(Command::new("sh").args(["-c", &script]))
            .stdin(Stdio::null())
            .spawn()
            .expect("sh");
        let until = Instant::now() + Duration::from_secs(5);
        let pid = loop {
            if let Some(p) = std::fs::read_to_string(&pid_file)
                .ok()
                .and_then(|s| s.trim().parse::<i32>().ok())
            {
                break p;
            }
            assert!(Instant::now() < until, "the grandchild's pid never came");
            std::thread::sleep(Duration::from_millis(10));
        };
        end_group(&mut child, Duration::from_millis(200));
        assert!(gone_or_zombie(pid), "the grandchild {pid} still runs");
    }

    /// A killed process is gone, or a zombie when its new parent does not reap it.
    fn gone_or_zombie(pid: i32) -> bool {
        let until = Instant::now() + Duration::from_secs(2);
        loop {
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"));
            let done = match stat {
                Err(_) => true,
                Ok(s) => s
                    .rsplit_once(')')
                    .is_some_and(|(_, rest)| rest.trim_start().starts_with(['Z', 'X'])),
            };
            if done || Instant::now() > until {
                return done;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}
