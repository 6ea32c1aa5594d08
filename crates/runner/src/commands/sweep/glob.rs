//! File-name patterns of `sweep-summary`: `*` (any run of characters) and `?` (one character)
//! in any path component, so that a quoted pattern works where no shell expands it (a
//! container's command, a batch script's `srun`).

use std::path::{Component, Path, PathBuf};

use anyhow::{Result, anyhow, bail};

/// Whether `text` matches `pattern` (`*` and `?`; every other character literally).
#[must_use]
pub fn matches(pattern: &str, text: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let t: Vec<char> = text.chars().collect();
    // Greedy matching with backtracking to the last `*`.
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while j < t.len() {
        if i < p.len() && (p[i] == '?' || p[i] == t[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

fn is_pattern(s: &str) -> bool {
    s.contains('*') || s.contains('?')
}

/// The files a command-line argument names: itself when it has no `*` or `?` (and `-`),
/// otherwise every matching path, sorted (hidden files only when the pattern's component
/// starts with `.`).
///
/// # Errors
/// A pattern that matches no file, or a folder that cannot be read.
pub fn expand(arg: &Path) -> Result<Vec<PathBuf>> {
    let Some(text) = arg.to_str() else {
        return Ok(vec![arg.to_path_buf()]);
    };
    if !is_pattern(text) {
        return Ok(vec![arg.to_path_buf()]);
    }
    let mut found = vec![PathBuf::new()];
    for comp in arg.components() {
        let part = match comp {
            Component::Normal(p) => p.to_string_lossy().into_owned(),
            other => {
                for f in &mut found {
                    f.push(other.as_os_str());
                }
                continue;
            }
        };
        if !is_pattern(&part) {
            for f in &mut found {
                f.push(&part);
            }
            continue;
        }
        let mut next = Vec::new();
        for dir in &found {
            let list = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir.as_path()
            };
            let Ok(entries) = std::fs::read_dir(list) else {
                continue;
            };
            let mut names: Vec<String> = entries
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| (part.starts_with('.') || !n.starts_with('.')) && matches(&part, n))
                .collect();
            names.sort();
            next.extend(names.into_iter().map(|n| dir.join(n)));
        }
        found = next;
    }
    found.retain(|p| p.is_file());
    if found.is_empty() {
        bail!("{text}: the pattern matches no file");
    }
    found.sort();
    Ok(found)
}

/// Every argument expanded, in order (each pattern's matches sorted).
///
/// # Errors
/// As [`expand`].
pub fn expand_all(args: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for a in args {
        out.extend(expand(a).map_err(|e| anyhow!("{e}"))?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards_match_like_a_shell() {
        assert!(matches("shard-*.jsonl", "shard-12.jsonl"));
        assert!(matches("shard-*.jsonl", "shard-.jsonl"));
        assert!(!matches("shard-*.jsonl", "shard-1.json"));
        assert!(matches("a?c", "abc") && !matches("a?c", "ac"));
        assert!(matches("*a*b", "xxaxxb") && !matches("*a*b", "xxaxxbx"));
        assert!(matches("*", "") && !matches("?", ""));
    }

    #[test]
    fn expand_lists_matching_files_sorted_in_any_component() {
        let dir = tempfile::tempdir().expect("tmp");
        for d in ["run1", "run2"] {
            std::fs::create_dir(dir.path().join(d)).expect("dir");
            for f in ["s-2.jsonl", "s-1.jsonl", "other.txt"] {
                std::fs::write(dir.path().join(d).join(f), "").expect("file");
            }
        }
        let pat = dir.path().join("run*").join("s-*.jsonl");
        let got = expand(&pat).expect("matches");
        let want: Vec<PathBuf> = [
            "run1/s-1.jsonl",
            "run1/s-2.jsonl",
            "run2/s-1.jsonl",
            "run2/s-2.jsonl",
        ]
        .iter()
        .map(|p| dir.path().join(p))
        .collect();
        assert_eq!(got, want);
        assert!(expand(&dir.path().join("none-*")).is_err());
        assert_eq!(
            expand(Path::new("-")).expect("stdin"),
            vec![PathBuf::from("-")]
        );
    }
}
