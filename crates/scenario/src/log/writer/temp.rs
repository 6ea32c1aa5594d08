//! Where a log is written before it is finished, where an interrupted one goes, and the
//! clean-up of what a killed process left.

use std::path::{Path, PathBuf};

/// The temporary path a log is written to before `finish()`: `<final>.<pid>.tmp`, so two
/// processes writing the same log never share a temporary file.
#[must_use]
pub fn temp_path_for(final_path: &Path) -> PathBuf {
    let mut name = final_path.as_os_str().to_owned();
    name.push(format!(".{}.tmp", std::process::id()));
    PathBuf::from(name)
}

/// Where an interrupted run's partial log goes: `<stem>.interrupted.mcap` beside `final_path`,
/// so a complete log at `final_path` is never replaced by a partial one.
#[must_use]
pub fn interrupted_path(final_path: &Path) -> PathBuf {
    let stem = final_path
        .file_stem()
        .map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
    final_path.with_file_name(format!("{stem}.interrupted.mcap"))
}

/// Removes the temporary files that a killed process left for `final_path` (and for its
/// interrupted twin): `<final>.<pid>.tmp` whose process no longer runs (Linux: no
/// `/proc/<pid>`; elsewhere: older than a day), and the legacy `<final>.tmp`. Returns how
/// many were removed; errors are ignored (a file another process removed first is fine).
pub fn clean_stale_temps(final_path: &Path) -> usize {
    let Some(dir) = final_path.parent() else {
        return 0;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let names: Vec<String> = [final_path.to_path_buf(), interrupted_path(final_path)]
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let proc_fs = Path::new("/proc/self").exists();
    let mut removed = 0;
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = names.iter().find_map(|n| file.strip_prefix(n.as_str())) else {
            continue;
        };
        let stale = if rest == ".tmp" {
            true
        } else if let Some(pid) = rest
            .strip_prefix('.')
            .and_then(|r| r.strip_suffix(".tmp"))
            .and_then(|p| p.parse::<u32>().ok())
        {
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
        } else {
            false
        };
        if stale && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}
