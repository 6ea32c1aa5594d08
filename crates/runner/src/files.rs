//! Every file the runner writes or reads besides the MCAP log: written whole or not at all,
//! through temporaries that cannot be hijacked, and read with a size cap.
//!
//! ```text
//! write_atomic(path, bytes)   regular file or absent: a temporary in path's folder with an
//!                             unpredictable name, created O_EXCL (tempfile: never follows a
//!                             planted link), written, fsynced, renamed over path (a symlink
//!                             at path is replaced, not followed); on failure it is removed
//!                             and path is untouched
//!                             character device (/dev/null, /dev/full, a terminal): written
//!                             directly, its write error reported (never renamed over)
//!                             directory, FIFO, socket, block device: refused
//! persist(path, bytes)        as write_atomic, and the written file stays open for appending
//!                             (the sweep's FILE.partial: no second open by name)
//! Staged::new(dir)            a temporary folder in dir (unpredictable name, mode 0700);
//!   .write(name, bytes) …     every file of one output written there;
//!   .commit()                 then renamed into dir one by one; dropped before commit():
//!                             the folder and what it holds are removed, dir is untouched
//! probe_dir(dir)              a temporary file created and removed: the folder is writable
//! read_capped(path, cap, …)   at most `cap` bytes of a regular file (or stdin as `-`);
//!                             larger, endless or non-regular inputs are refused by name
//! ```

use std::fs::{File, Permissions};
use std::io::{Read, Write};
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};

/// Mode of a new output file: the mode `File::create` gives under the usual umask 022
/// (temporaries are created 0600 by default; an existing file keeps its own mode).
const NEW_FILE_MODE: u32 = 0o644;

/// What is at a path an output is about to be written to.
enum Target {
    /// Nothing, a regular file or a symlink: replaced by rename (with this file's mode).
    Replace(u32),
    /// A character device: written directly.
    Device,
}

/// The folder a file at `path` lives in (`.` for a bare file name).
fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// What a file type is called in messages.
fn kind_of(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_char_device() {
        "a character device"
    } else {
        "not a regular file"
    }
}

fn target(path: &Path) -> Result<Target> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(Target::Replace(NEW_FILE_MODE));
        }
        Err(e) => return Err(anyhow!("cannot write {}: {e}", path.display())),
    };
    let t = meta.file_type();
    if t.is_symlink() {
        // The link itself is replaced; what it points at is never opened.
        return Ok(Target::Replace(NEW_FILE_MODE));
    }
    if t.is_file() {
        return Ok(Target::Replace(meta.permissions().mode() & 0o7777));
    }
    if t.is_char_device() {
        return Ok(Target::Device);
    }
    bail!(
        "cannot write {}: it is {}, not a regular file (an output is written whole to a \
         regular file, never into or over a special one)",
        path.display(),
        kind_of(t)
    )
}

/// A fresh temporary file beside `path` (same folder: the rename stays on one file system).
fn temporary(path: &Path, mode: u32) -> Result<tempfile::NamedTempFile> {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .permissions(Permissions::from_mode(mode))
        .tempfile_in(parent_of(path))
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
}

/// Syncs a folder, so that a rename into it survives a crash (best effort: not every file
/// system supports it).
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Writes `bytes` to a character device (no temporary, no rename).
fn write_device(path: &Path, bytes: &[u8]) -> Result<File> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
    f.write_all(bytes)
        .and_then(|()| f.flush())
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
    Ok(f)
}

/// Writes `bytes` to `path` whole or not at all (see the module's table).
///
/// # Errors
/// The folder is not writable, the disk is full, the rename fails, or `path` is a
/// directory, FIFO, socket or block device; each names the file. `path` is then unchanged.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    persist(path, bytes).map(drop)
}

/// [`write_atomic`], returning the written file open for appending (positioned at its end).
///
/// # Errors
/// As [`write_atomic`].
pub fn persist(path: &Path, bytes: &[u8]) -> Result<File> {
    let mode = match target(path)? {
        Target::Device => return write_device(path, bytes),
        Target::Replace(mode) => mode,
    };
    let mut tmp = temporary(path, mode)?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.as_file().sync_all())
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
    let file = tmp
        .persist(path)
        .map_err(|e| anyhow!("cannot write {}: {}", path.display(), e.error))?;
    sync_dir(parent_of(path));
    Ok(file)
}

/// Checks that a file can be created in `dir`: a temporary file (unpredictable name,
/// `O_EXCL`) is created and removed.
///
/// # Errors
/// The folder is not writable.
pub fn probe_dir(dir: &Path) -> std::io::Result<()> {
    tempfile::Builder::new()
        .prefix(".flexarm-write-test.")
        .tempfile_in(dir)?
        .close()
}

/// The files of one output (a report, the man pages, an export), written into a temporary
/// folder inside the destination and renamed into it only when every one is written.
#[derive(Debug)]
pub struct Staged {
    dir: PathBuf,
    staging: tempfile::TempDir,
    names: Vec<String>,
}

impl Staged {
    /// A fresh staging folder inside `dir` (which must exist).
    ///
    /// # Errors
    /// `dir` is not writable.
    pub fn new(dir: &Path) -> Result<Self> {
        let staging = tempfile::Builder::new()
            .prefix(".flexarm-staging.")
            .tempdir_in(dir)
            .with_context(|| format!("cannot write into {}", dir.display()))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            staging,
            names: Vec::new(),
        })
    }

    /// Where `name` is written before the commit (for writers that take a path).
    #[must_use]
    pub fn path(&self, name: &str) -> PathBuf {
        self.staging.path().join(name)
    }

    /// Where `name` ends up after the commit.
    #[must_use]
    pub fn final_path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Records `name` as written at [`Staged::path`] by another writer.
    ///
    /// # Errors
    /// A name that is not a plain file name.
    pub fn add(&mut self, name: &str) -> Result<()> {
        if name.is_empty() || name.contains('/') || name == "." || name == ".." {
            bail!("cannot write {name:?}: not a plain file name");
        }
        if !self.names.iter().any(|n| n == name) {
            self.names.push(name.to_string());
        }
        Ok(())
    }

    /// Writes `name` into the staging folder (a new file there: no link can be planted in
    /// a folder only this process can write).
    ///
    /// # Errors
    /// A bad name or a failed write (the disk full), naming the final file.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<PathBuf> {
        use std::os::unix::fs::OpenOptionsExt as _;
        self.add(name)?;
        let staged = self.path(name);
        let shown = self.final_path(name);
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(NEW_FILE_MODE)
            .open(&staged)
            .map_err(|e| anyhow!("cannot write {}: {e}", shown.display()))?;
        f.write_all(bytes)
            .and_then(|()| f.sync_all())
            .map_err(|e| anyhow!("cannot write {}: {e}", shown.display()))?;
        Ok(shown)
    }

    /// Renames every staged file into the destination (each replacing a regular file or a
    /// symlink of that name; a directory or special file there is refused before any file
    /// is moved), and removes the staging folder.
    ///
    /// # Errors
    /// A destination name taken by a directory or special file, or a failed rename.
    pub fn commit(self) -> Result<Vec<PathBuf>> {
        let mut done = Vec::with_capacity(self.names.len());
        for name in &self.names {
            if let Target::Device = target(&self.final_path(name))? {
                bail!(
                    "cannot write {}: it is a character device, not a regular file",
                    self.final_path(name).display()
                );
            }
        }
        for name in &self.names {
            let to = self.final_path(name);
            std::fs::rename(self.path(name), &to)
                .map_err(|e| anyhow!("cannot write {}: {e}", to.display()))?;
            done.push(to);
        }
        sync_dir(&self.dir);
        self.staging.close().with_context(|| {
            format!("cannot remove the staging folder in {}", self.dir.display())
        })?;
        Ok(done)
    }
}

/// Reads at most `cap` bytes of `path` as UTF-8 text (`-`: standard input). `what` names the
/// input in messages (e.g. `sweep-summary`), `raise` says how to read more (a flag), if any.
///
/// # Errors
/// A file that cannot be opened, is not a regular file (a FIFO or device could never end),
/// holds more than `cap` bytes, or is not UTF-8; each names the file and the cap.
pub fn read_capped(path: &Path, cap: u64, what: &str, raise: Option<&str>) -> Result<String> {
    let name = path.display();
    let hint = raise.map_or_else(String::new, |r| format!(" (raise it with {r})"));
    let mut bytes = Vec::new();
    if path.as_os_str() == "-" {
        std::io::stdin()
            .lock()
            .take(cap + 1)
            .read_to_end(&mut bytes)
            .with_context(|| format!("{what}: cannot read stdin"))?;
    } else {
        // Opened without blocking (a FIFO with no writer would block the open), then
        // checked to be a regular file before anything is read.
        let file = {
            use std::os::unix::fs::OpenOptionsExt as _;
            std::fs::OpenOptions::new()
                .read(true)
                .custom_flags(0o4000) // O_NONBLOCK on Linux
                .open(path)
                .with_context(|| format!("{what}: cannot read {name}"))?
        };
        let meta = file
            .metadata()
            .with_context(|| format!("{what}: cannot read {name}"))?;
        if !meta.is_file() {
            bail!(
                "{what}: {name} is {}, not a regular file (inputs are read whole, at most \
                 {cap} bytes)",
                kind_of(meta.file_type())
            );
        }
        if meta.len() > cap {
            bail!(
                "{what}: {name} is {} bytes; the limit is {cap} bytes{hint}",
                meta.len()
            );
        }
        file.take(cap + 1)
            .read_to_end(&mut bytes)
            .with_context(|| format!("{what}: cannot read {name}"))?;
    }
    if bytes.len() as u64 > cap {
        bail!("{what}: {name} holds more than {cap} bytes; the limit is {cap} bytes{hint}");
    }
    String::from_utf8(bytes).map_err(|e| {
        anyhow!(
            "{what}: {name} is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    #[test]
    fn a_symlink_at_the_final_path_is_replaced_not_followed() {
        let dir = tempfile::tempdir().expect("tempdir");
        let victim = dir.path().join("victim");
        std::fs::write(&victim, b"keep").expect("victim");
        let out = dir.path().join("out.txt");
        symlink(&victim, &out).expect("link");
        write_atomic(&out, b"new").expect("write");
        assert_eq!(std::fs::read(&victim).expect("victim"), b"keep");
        assert!(std::fs::symlink_metadata(&out).expect("out").is_file());
        assert_eq!(std::fs::read(&out).expect("out"), b"new");
        let left: Vec<_> = std::fs::read_dir(dir.path()).expect("dir").collect();
        assert_eq!(left.len(), 2, "no temporary is left: {left:?}");
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().expect("tempdir");
        let sub = dir.path().join("gone");
        let e = write_atomic(&sub.join("x"), b"x").expect_err("no folder");
        assert!(e.to_string().contains("gone/x"), "{e}");
        let e = write_atomic(Path::new("/dev/full"), b"x").expect_err("device full");
        assert!(e.to_string().contains("/dev/full"), "{e}");
        assert!(
            std::fs::metadata("/dev/full")
                .expect("dev")
                .file_type()
                .is_char_device()
        );
        write_atomic(Path::new("/dev/null"), b"x").expect("a device is written directly");
        let e = write_atomic(dir.path(), b"x").expect_err("a directory");
        assert!(e.to_string().contains("a directory"), "{e}");
    }

    #[test]
    fn a_staged_output_appears_whole_or_not_at_all() {
        let dir = tempfile::tempdir().expect("tempdir");
        std::fs::write(dir.path().join("a.svg"), b"old").expect("old");
        {
            let mut s = Staged::new(dir.path()).expect("staged");
            s.write("a.svg", b"new").expect("a");
            s.write("b.svg", b"new").expect("b");
            // dropped without commit: nothing changes
        }
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("dir")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.svg")]);
        assert_eq!(std::fs::read(dir.path().join("a.svg")).expect("a"), b"old");
        let mut s = Staged::new(dir.path()).expect("staged");
        s.write("a.svg", b"new").expect("a");
        s.write("b.svg", b"new").expect("b");
        assert_eq!(s.commit().expect("commit").len(), 2);
        assert_eq!(std::fs::read(dir.path().join("a.svg")).expect("a"), b"new");
        assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 2);
        let mut s = Staged::new(dir.path()).expect("staged");
        assert!(s.write("../x", b"x").is_err());
    }

    #[test]
    fn inputs_are_capped_and_special_files_refused() {
        let dir = tempfile::tempdir().expect("tempdir");
        let f = dir.path().join("in.json");
        std::fs::write(&f, b"0123456789").expect("in");
        assert_eq!(read_capped(&f, 10, "t", None).expect("fits"), "0123456789");
        let e = read_capped(&f, 9, "t", Some("--max-input-bytes")).expect_err("too big");
        assert!(
            e.to_string().contains("limit is 9 bytes") && e.to_string().contains("--max-input"),
            "{e}"
        );
        let e = read_capped(Path::new("/dev/zero"), 9, "t", None).expect_err("endless");
        assert!(e.to_string().contains("character device"), "{e}");
    }
}
