//! Where a log is written before it is finished, where an interrupted one goes, the final
//! rename, and the clean-up of what a killed process left.
//!
//! ```text
//! create_temp(final)   .<final name>.<pid>.<random>.tmp in final's folder, created with
//!                      O_CREAT|O_EXCL (tempfile): a planted file or symlink at any name is
//!                      never opened, let alone followed; locked (flock) while it is written
//! persist(tmp, final)  refuses a final path that exists and is not a regular file (a
//!                      symlink, a device, a FIFO, a folder), then renames (rename(2) replaces
//!                      a link itself, never its target)
//! interrupted_path     x.mcap → x.mcap.interrupted: no complete log (always `*.mcap`) has
//!                      that name, so a partial log never replaces one
//! clean_stale_temps    removes temporaries nobody holds the lock of, and the legacy
//!                      <final>.<pid>.tmp of dead processes and <final>.tmp
//! ```

use std::fs::File;
use std::path::{Path, PathBuf};

use tempfile::TempPath;

use super::error::McapLogError;

/// Extension of a log's temporary files (also of the legacy names).
const TMP_SUFFIX: &str = ".tmp";
/// Suffix of an interrupted run's partial log, after the final file name.
const INTERRUPTED_SUFFIX: &str = ".interrupted";

/// The folder `final_path` is in (`.` for a bare file name).
fn folder(final_path: &Path) -> &Path {
    match final_path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

fn file_name(final_path: &Path) -> String {
    final_path
        .file_name()
        .map_or_else(|| "log".into(), |n| n.to_string_lossy().into_owned())
}

/// The prefix of every temporary file of `final_path`: `.<final name>.`.
fn temp_prefix(final_path: &Path) -> String {
    format!(".{}.", file_name(final_path))
}

/// Creates the temporary file a log is written to before it is finished: a new file with an
/// unpredictable name, `.<final name>.<pid>.<random>.tmp` in `final_path`'s folder (so the
/// rename stays on one file system), opened with `O_CREAT | O_EXCL` (never an existing file
/// or a symlink) and locked for as long as it is open (so [`clean_stale_temps`] of another
/// process leaves it alone). The returned [`TempPath`] removes the file when dropped.
///
/// # Errors
/// [`McapLogError::Io`] naming the folder if the file cannot be created.
pub(super) fn create_temp(final_path: &Path) -> Result<(File, TempPath), McapLogError> {
    let dir = folder(final_path);
    let prefix = format!("{}{}.", temp_prefix(final_path), std::process::id());
    let mut builder = tempfile::Builder::new();
    // As `File::create` (0666 less the umask), not tempfile's private 0600: a finished log is
    // as readable as any other output.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let (file, path) = builder
        .prefix(&prefix)
        .suffix(TMP_SUFFIX)
        .rand_bytes(12)
        .tempfile_in(dir)
        .map_err(|cause| McapLogError::Io {
            path: dir.join(format!("{prefix}…{TMP_SUFFIX}")),
            what: "cannot create the temporary file",
            cause,
        })?
        .into_parts();
    // A lock that cannot be taken (a file system without flock) only weakens the clean-up.
    let _ = file.try_lock();
    Ok((file, path))
}

/// Renames the finished temporary file to `final_path`, refusing a final path that exists
/// and is not a regular file (a symlink, device, FIFO or folder is never replaced).
///
/// # Errors
/// [`McapLogError::Io`] naming the final path; the temporary file is then removed.
pub(super) fn persist(tmp: TempPath, final_path: &Path) -> Result<(), McapLogError> {
    if let Ok(meta) = std::fs::symlink_metadata(final_path)
        && !meta.file_type().is_file()
    {
        return Err(McapLogError::Io {
            path: final_path.to_path_buf(),
            what: "refusing to replace something that is not a regular file",
            cause: std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "the path exists and is a symlink, a folder or a special file",
            ),
        });
    }
    tmp.persist(final_path).map_err(|e| McapLogError::Io {
        path: final_path.to_path_buf(),
        what: "cannot rename the temporary file to the final path",
        cause: e.error,
    })
}

/// Where an interrupted run's partial log goes: `<final name>.interrupted` beside
/// `final_path` (`x.mcap` → `x.mcap.interrupted`). Complete logs are named `*.mcap`, so no
/// complete log (e.g. the one of a scene `x.interrupted.toml`) can ever have this name, and
/// a partial log never replaces a complete one.
#[must_use]
pub fn interrupted_path(final_path: &Path) -> PathBuf {
    final_path.with_file_name(format!("{}{INTERRUPTED_SUFFIX}", file_name(final_path)))
}

/// Whether the temporary file at `path` is abandoned: nobody holds its lock. A symlink or
/// anything else that is not a regular file is never opened (it is abandoned: no writer
/// creates one).
fn abandoned(path: &Path) -> bool {
    match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.file_type().is_file() => File::open(path)
            .ok()
            .is_some_and(|f| f.try_lock_shared().is_ok()),
        Ok(_) => true,
        Err(_) => false,
    }
}

/// Whether a legacy `<final>.<pid>.tmp` (`rest` = `.<pid>.tmp`) or `<final>.tmp` is stale.
fn legacy_stale(rest: &str, entry: &std::fs::DirEntry, proc_fs: bool) -> bool {
    if rest == TMP_SUFFIX {
        return true;
    }
    let Some(pid) = rest
        .strip_prefix('.')
        .and_then(|r| r.strip_suffix(TMP_SUFFIX))
        .and_then(|p| p.parse::<u32>().ok())
    else {
        return false;
    };
    if pid == std::process::id() {
        false
    } else if proc_fs {
        !Path::new(&format!("/proc/{pid}")).exists()
    } else {
        entry
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age.as_secs() > 86_400)
    }
}

/// Removes the temporary files that a killed process left for `final_path` (and for its
/// interrupted twin): `.<final>.<pid>.<random>.tmp` whose lock nobody holds, and the legacy
/// names of earlier versions (also for the old interrupted name `<stem>.interrupted.mcap`),
/// `<final>.<pid>.tmp` whose process no longer runs (Linux: no `/proc/<pid>`; elsewhere:
/// older than a day) and `<final>.tmp`. Returns how many were
/// removed; errors are ignored (a file another process removed first is fine). Removing a
/// name never follows a symlink.
pub fn clean_stale_temps(final_path: &Path) -> usize {
    let dir = folder(final_path);
    let finals = [final_path.to_path_buf(), interrupted_path(final_path)];
    let prefixes: Vec<String> = finals.iter().map(|p| temp_prefix(p)).collect();
    // Earlier versions named the interrupted log `<stem>.interrupted.mcap`. Longest first:
    // a name is matched against the longest final name it starts with.
    let stem = final_path
        .file_stem()
        .map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
    let mut legacy: Vec<String> = finals.iter().map(|p| file_name(p)).collect();
    legacy.push(format!("{stem}.interrupted.mcap"));
    legacy.sort_by_key(|n| std::cmp::Reverse(n.len()));
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let proc_fs = Path::new("/proc/self").exists();
    let mut removed = 0;
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let stale = if prefixes
            .iter()
            .any(|p| file.starts_with(p.as_str()) && file.ends_with(TMP_SUFFIX))
        {
            abandoned(&entry.path())
        } else if let Some(rest) = legacy.iter().find_map(|n| file.strip_prefix(n.as_str())) {
            legacy_stale(rest, &entry, proc_fs)
        } else {
            false
        };
        if stale && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}
