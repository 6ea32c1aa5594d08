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

/// The digest of a sweep line: FNV-1a 64 of the line's JSON text without its `digest` key
/// (keys in serde_json's sorted order, numbers in their shortest round-trip form), as 16 hex
/// digits. It covers the study, the index, the parameters and every result, so a swapped
/// index, an edited parameter, metric or stable flag, or a line of one shard pasted into
/// another is found by the readers (`--resume`, `sweep-summary`). It guards against
/// accidents and careless edits, not against a forger (who can recompute it).
#[must_use]
pub fn line_digest(line: &Value) -> String {
    let mut v = line.clone();
    if let Value::Object(m) = &mut v {
        m.remove("digest");
    }
    format!("{:016x}", fnv1a64(&v.to_string()))
}

/// The text of a sweep line with its `digest` ([`line_digest`]).
#[must_use]
pub fn seal(mut line: Value) -> String {
    let digest = line_digest(&line);
    if let Value::Object(m) = &mut line {
        m.insert("digest".into(), Value::String(digest));
    }
    line.to_string()
}

/// Checks the `digest` of a parsed sweep line; `at` names it (`file:line`).
///
/// # Errors
/// No digest, or one that does not match the line's content.
pub fn check_digest(line: &Value, at: &str) -> Result<()> {
    let Some(given) = line.get("digest").and_then(Value::as_str) else {
        bail!(
            "{at}: no `digest`: not a line written by `flexarm sweep` (or one edited by hand); \
             rerun its point"
        );
    };
    let want = line_digest(line);
    if given != want {
        bail!(
            "{at}: the digest {given} does not match the line's content ({want}): its index, \
             parameters or results were changed after it was written; rerun its point"
        );
    }
    Ok(())
}

/// Most bytes of one file of sweep lines read by `--resume` (a million points of a few
/// hundred bytes each fit).
pub const MAX_LINES_FILE_BYTES: u64 = 1 << 30;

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

/// The complete lines of a file of sweep lines, by index: lines that end with a newline,
/// parse as a JSON object with an `index` and carry their digest ([`check_digest`]) (a torn
/// last line, from a killed process, is dropped). A missing file is empty; at most
/// [`MAX_LINES_FILE_BYTES`] are read.
///
/// # Errors
/// The file cannot be read, is too large or not a regular file, a complete line is not a
/// sweep line, its digest does not match, or an index appears twice (named by line number).
pub fn read_lines(path: &Path) -> Result<BTreeMap<usize, (Value, String)>> {
    let mut out = BTreeMap::new();
    if std::fs::symlink_metadata(path).is_err_and(|e| e.kind() == std::io::ErrorKind::NotFound) {
        return Ok(out);
    }
    let text = crate::files::read_capped(path, MAX_LINES_FILE_BYTES, "--resume", None)?;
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
        check_digest(&v, &at())?;
        if out.insert(index as usize, (v, line.to_string())).is_some() {
            bail!("{}: point {index} appears twice", at());
        }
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
        let mut kept: BTreeMap<usize, String> = BTreeMap::new();
        // Where each kept line came from, to name both sides of a conflict.
        let mut from: BTreeMap<usize, PathBuf> = BTreeMap::new();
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
                    if let Some(earlier) = kept.get(&index)
                        && *earlier != line
                    {
                        bail!(
                            "--resume: {} and {} hold different lines for point {index}; \
                             remove the one that is wrong (or both, to run it again)",
                            from.get(&index)
                                .map_or_else(String::new, |p| p.display().to_string()),
                            source.display()
                        );
                    }
                    from.insert(index, source.to_path_buf());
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

    /// A sealed line of `study` at `index`.
    fn line(index: usize, study: &str) -> String {
        seal(serde_json::json!({"index": index, "study": study}))
    }

    #[test]
    fn a_torn_last_line_is_dropped_and_resume_keeps_the_study() {
        let dir = tempfile::tempdir().expect("tmp");
        let file = dir.path().join("s.jsonl");
        let four = line(4, "x");
        std::fs::write(
            partial_path(&file),
            format!("{}\n{}\n{}", line(2, "x"), line(0, "x"), &four[..10]),
        )
        .expect("write");
        let out = Output::open(&file, true, "x", |i| i % 2 == 0).expect("open");
        assert!(out.has(0) && out.has(2) && !out.has(4));
        out.append(&four).expect("append");
        let again = read_lines(&partial_path(&file)).expect("read");
        assert_eq!(again.keys().copied().collect::<Vec<_>>(), vec![0, 2, 4]);
        assert_eq!(out.finish(vec![(6, line(6, "x"))]).expect("finish"), 3);
        let text = std::fs::read_to_string(&file).expect("file");
        assert_eq!(
            text,
            format!("{}\n{}\n{}\n", line(0, "x"), line(2, "x"), line(6, "x"))
        );
        assert!(!partial_path(&file).exists());

        std::fs::write(partial_path(&file), format!("{}\n", line(1, "y"))).expect("write");
        let e = Output::open(&file, true, "x", |_| true).expect_err("other study");
        assert!(e.to_string().contains("study y"), "{e}");
    }

    #[test]
    fn an_edited_line_or_a_conflict_is_refused_by_line_number() {
        let dir = tempfile::tempdir().expect("tmp");
        let file = dir.path().join("s.jsonl");
        let zero = seal(serde_json::json!({"index": 0, "study": "x", "stable": true}));
        for edit in [
            zero.replace("\"index\":0", "\"index\":1"),
            zero.replace("\"stable\":true", "\"stable\":false"),
            r#"{"index":0,"study":"x"}"#.to_string(),
        ] {
            std::fs::write(&file, format!("{}\n{edit}\n", line(2, "x"))).expect("write");
            let e = read_lines(&file).expect_err("edited");
            assert!(e.to_string().contains("s.jsonl:2: "), "{e}");
            assert!(e.to_string().contains("digest"), "{e}");
        }
        // The same point in FILE and FILE.partial with different lines: neither is preferred.
        std::fs::write(&file, format!("{zero}\n")).expect("file");
        let other = seal(serde_json::json!({"index": 0, "study": "x", "stable": false}));
        std::fs::write(partial_path(&file), format!("{other}\n")).expect("partial");
        let e = Output::open(&file, true, "x", |_| true).expect_err("conflict");
        assert!(e.to_string().contains("different lines for point 0"), "{e}");
        // The same line in both is one point.
        std::fs::write(partial_path(&file), format!("{zero}\n")).expect("partial");
        let out = Output::open(&file, true, "x", |_| true).expect("same line");
        assert_eq!(out.kept(), 1);
    }
}
