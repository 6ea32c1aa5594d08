//! `--output FILE` and `--resume`: the shard's lines written atomically, and the points a
//! preempted run already finished kept.
//!
//! ```text
//! running:      each finished line appended (and flushed) to FILE.partial, in finishing order
//! finished:     kept ∪ new lines, by index ─ a temporary beside FILE (unpredictable name,
//!               O_EXCL) ─ fsync ─ rename to FILE ─ remove
//!               FILE.partial        (FILE is never seen half written)
//! interrupted:  FILE.partial stays; `--resume` continues from it
//! --resume:     the complete lines of FILE and FILE.partial of the same study (`"study"`)
//!               are kept and their points not run again; a torn last line is dropped; a line
//!               of another study or outside the shard is an error
//! ```

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result, anyhow, bail};
use serde_json::Value;

/// 64-bit FNV-1a of `text`: the study fingerprint of every line (stable across machines and
/// builds; not a security measure).
#[must_use]
pub fn fnv1a64(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// `FILE.partial`.
#[must_use]
pub fn partial_path(file: &Path) -> PathBuf {
    let mut s = file.as_os_str().to_os_string();
    s.push(".partial");
    PathBuf::from(s)
}

/// Writes `text` to `path` whole or not at all ([`crate::files::write_atomic`]: an
/// unpredictable temporary in the same folder, synced, renamed; never through a planted link).
///
/// # Errors
/// The folder is not writable, the rename fails, or `path` is a special file, named.
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    crate::files::write_atomic(path, text.as_bytes())
}

/// `--output FILE` must be a regular file or absent (FILE.partial is written beside it, and
/// FILE replaced by rename): a device, FIFO or directory is refused before any work.
///
/// # Errors
/// FILE exists and is not a regular file (a symlink is replaced, not followed).
pub fn check_output_path(file: &Path) -> Result<()> {
    match std::fs::symlink_metadata(file) {
        Ok(m) if !(m.is_file() || m.file_type().is_symlink()) => bail!(
            "--output {}: not a regular file; the lines are written whole to a regular file \
             (FILE.partial beside it meanwhile): give a file path, or omit --output to print \
             them to standard output",
            file.display()
        ),
        _ => Ok(()),
    }
}

/// The complete lines of a file of sweep lines, by index: lines that end with a newline and
/// parse as a JSON object with an `index` (a torn last line, from a killed process, is
/// dropped). A missing file is empty.
///
/// # Errors
/// The file cannot be read, or a complete line is not a sweep line (named by line number).
pub fn read_lines(path: &Path) -> Result<BTreeMap<usize, (Value, String)>> {
    let mut out = BTreeMap::new();
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(anyhow!("cannot read {}: {e}", path.display())),
    };
    let complete = match text.rfind('\n') {
        Some(end) => &text[..end],
        None => "",
    };
    for (no, line) in complete.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at = || format!("{}:{}", path.display(), no + 1);
        let v: Value =
            serde_json::from_str(line).with_context(|| format!("{}: not a JSON line", at()))?;
        let index = v
            .get("index")
            .and_then(Value::as_u64)
            .ok_or_else(|| anyhow!("{}: no `index` (not a `flexarm sweep` line)", at()))?;
        out.insert(index as usize, (v, line.to_string()));
    }
    Ok(out)
}

/// The output file of one sweep process.
#[derive(Debug)]
pub struct Output {
    file: PathBuf,
    partial: PathBuf,
    kept: BTreeMap<usize, String>,
    sink: Mutex<BufWriter<File>>,
}

impl Output {
    /// Opens `FILE.partial` for this run. With `resume`, the lines of `FILE` and
    /// `FILE.partial` whose `study` is `study` are kept (and written back to the partial file
    /// first); `belongs(index)` says whether a point is one of this process's.
    ///
    /// # Errors
    /// A file that cannot be read or written, a line of another study, or a kept point that
    /// is not one of this process's.
    pub fn open(
        file: &Path,
        resume: bool,
        study: &str,
        belongs: impl Fn(usize) -> bool,
    ) -> Result<Self> {
        let partial = partial_path(file);
        let mut kept = BTreeMap::new();
        if resume {
            for source in [file, partial.as_path()] {
                for (index, (v, line)) in read_lines(source)? {
                    let theirs = v.get("study").and_then(Value::as_str).unwrap_or("none");
                    if theirs != study {
                        bail!(
                            "--resume: {} holds point {index} of study {theirs}, not of this \
                             study {study} (other scene or flags); remove it or use another --output",
                            source.display()
                        );
                    }
                    if !belongs(index) {
                        bail!(
                            "--resume: {} holds point {index}, which is not in this shard",
                            source.display()
                        );
                    }
                    kept.insert(index, line);
                }
            }
        }
        // The kept lines go into a fresh partial file (dropping a torn line) before any new
        // point is appended; the old partial is replaced atomically.
        let mut text = String::new();
        for line in kept.values() {
            text.push_str(line);
            text.push('\n');
        }
        // The partial file written is the one appended to (no second open by name).
        let f = crate::files::persist(&partial, text.as_bytes())?;
        Ok(Self {
            file: file.to_path_buf(),
            partial,
            kept,
            sink: Mutex::new(BufWriter::new(f)),
        })
    }

    /// Whether point `index` is already done (kept by `--resume`).
    #[must_use]
    pub fn has(&self, index: usize) -> bool {
        self.kept.contains_key(&index)
    }

    /// Number of kept points.
    #[must_use]
    pub fn kept(&self) -> usize {
        self.kept.len()
    }

    /// The partial file's path.
    #[must_use]
    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// Appends one finished line to the partial file (flushed, so a killed process keeps it).
    ///
    /// # Errors
    /// The write failed.
    pub fn append(&self, line: &str) -> Result<()> {
        let mut sink = self
            .sink
            .lock()
            .map_err(|_| anyhow!("the output file's lock is poisoned"))?;
        writeln!(sink, "{line}")
            .and_then(|()| sink.flush())
            .with_context(|| format!("cannot write {}", self.partial.display()))
    }

    /// Writes the kept and the new lines (`(index, line)`), by index, to `FILE` atomically
    /// and removes the partial file. Returns the number of lines written.
    ///
    /// # Errors
    /// The write failed (the partial file is kept then).
    pub fn finish(self, new: Vec<(usize, String)>) -> Result<usize> {
        let mut all = self.kept;
        all.extend(new);
        let mut text = String::new();
        for line in all.values() {
            text.push_str(line);
            text.push('\n');
        }
        write_atomic(&self.file, &text)?;
        drop(self.sink);
        let _ = std::fs::remove_file(&self.partial);
        Ok(all.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_is_the_reference_hash() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(fnv1a64(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64("a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn a_torn_last_line_is_dropped_and_resume_keeps_the_study() {
        let dir = tempfile::tempdir().expect("tmp");
        let file = dir.path().join("s.jsonl");
        std::fs::write(
            partial_path(&file),
            "{\"index\":2,\"study\":\"x\"}\n{\"index\":0,\"study\":\"x\"}\n{\"index\":4,\"st",
        )
        .expect("write");
        let out = Output::open(&file, true, "x", |i| i % 2 == 0).expect("open");
        assert!(out.has(0) && out.has(2) && !out.has(4));
        out.append("{\"index\":4,\"study\":\"x\"}").expect("append");
        let again = read_lines(&partial_path(&file)).expect("read");
        assert_eq!(again.keys().copied().collect::<Vec<_>>(), vec![0, 2, 4]);
        assert_eq!(
            out.finish(vec![(6, "{\"index\":6,\"study\":\"x\"}".into())])
                .expect("finish"),
            3
        );
        let text = std::fs::read_to_string(&file).expect("file");
        assert_eq!(
            text,
            "{\"index\":0,\"study\":\"x\"}\n{\"index\":2,\"study\":\"x\"}\n{\"index\":6,\"study\":\"x\"}\n"
        );
        assert!(!partial_path(&file).exists());

        std::fs::write(partial_path(&file), "{\"index\":1,\"study\":\"y\"}\n").expect("write");
        let e = Output::open(&file, true, "x", |_| true).expect_err("other study");
        assert!(e.to_string().contains("study y"), "{e}");
    }
}
