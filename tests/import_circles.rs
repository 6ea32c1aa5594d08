//! No import circle spans more than one module folder in any crate: inside every crate's
//! `src/`, the `crate::` and `super::` paths of each file (outside comments and string
//! literals, but with the paths that attributes name in strings, e.g. `schema_with =
//! "crate::…"`) give an import graph between the crate's top-level modules (a file
//! `src/x.rs` or a folder `src/x/`). Modules that import each other (a strongly connected
//! part of the graph) must not include two folders: files may import each other, and so
//! may a folder and files beside it, but two folders never import each other, directly or
//! through files. Test modules (`#[cfg(test)] mod …`) do not count: they are compiled into
//! the test harness only, not into the crate's structure.
//!
//! ```text
//! cargo test -p flexarm-regression --test tests import_circles::
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// An import of one top-level module by another: where it is written.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Import {
    from: String,
    to: String,
    file: String,
    line: usize,
}

/// The source without comments and with every string and character literal emptied, so
/// that paths named in docs or messages do not count; line breaks are kept.
fn code_only(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut i = 0;
    while i < c.len() {
        let at = |k: usize| c.get(k).copied().unwrap_or('\0');
        if c[i] == '/' && at(i + 1) == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && at(i + 1) == '*' {
            let mut depth = 0usize;
            while i < c.len() {
                if c[i] == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if c[i] == '\n' {
                        out.push('\n');
                    }
                    i += 1;
                }
            }
        } else if (c[i] == 'r' || (c[i] == 'b' && at(i + 1) == 'r'))
            && (i == 0 || !ident(c[i - 1]))
            && {
                let mut k = i + if c[i] == 'b' { 2 } else { 1 };
                while at(k) == '#' {
                    k += 1;
                }
                at(k) == '"'
            }
        {
            // A raw string: r"…", r#"…"#, br"…".
            i += if c[i] == 'b' { 2 } else { 1 };
            let mut hashes = 0;
            while c[i] == '#' {
                hashes += 1;
                i += 1;
            }
            i += 1;
            while i < c.len() {
                if c[i] == '"' && (1..=hashes).all(|h| at(i + h) == '#') {
                    i += 1 + hashes;
                    break;
                }
                if c[i] == '\n' {
                    out.push('\n');
                }
                i += 1;
            }
            out.push_str("\"\"");
        } else if c[i] == '"' {
            let start = i + 1;
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    i += 1;
                }
                if at(i) == '\n' {
                    out.push('\n');
                }
                i += 1;
            }
            let text: String = c[start..i.min(c.len())].iter().collect();
            i += 1;
            // A string that is a path (`schema_with = "crate::x::f"`) is code.
            let path = (text.starts_with("crate::") || text.starts_with("super::"))
                && text.chars().all(|ch| ident(ch) || ch == ':');
            if path {
                out.push_str(&text);
            } else {
                out.push_str("\"\"");
            }
        } else if c[i] == '\'' && (at(i + 1) == '\\' || (at(i + 2) == '\'' && at(i + 1) != '\'')) {
            // A character literal ('x', '\n', '\'', '\u{1b}'); a lifetime ('a) stays.
            i += if at(i + 1) == '\\' { 3 } else { 2 };
            while i < c.len() && c[i] != '\'' {
                i += 1;
            }
            i += 1;
            out.push_str("' '");
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// The identifier at `i` (empty if none) and the index after it.
fn word(c: &[char], mut i: usize) -> (String, usize) {
    let start = i;
    while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
        i += 1;
    }
    (c[start..i].iter().collect(), i)
}

fn skip_space(c: &[char], mut i: usize) -> usize {
    while i < c.len() && c[i].is_whitespace() {
        i += 1;
    }
    i
}

/// Whether `::` follows at `i` (spaces allowed); the index after it.
fn colons(c: &[char], i: usize) -> Option<usize> {
    let i = skip_space(c, i);
    (c.get(i) == Some(&':') && c.get(i + 1) == Some(&':')).then(|| skip_space(c, i + 2))
}

/// The first segments after a path prefix at `i`: one name, or each entry of a `{…}` group
/// (nested groups belong to their entry).
fn first_segments(c: &[char], i: usize) -> Vec<String> {
    if c.get(i) != Some(&'{') {
        let (w, _) = word(c, i);
        return if w.is_empty() { Vec::new() } else { vec![w] };
    }
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut k = i;
    let mut expect_entry = true;
    while k < c.len() {
        match c[k] {
            '{' => {
                depth += 1;
                k += 1;
                if depth == 1 {
                    expect_entry = true;
                }
            }
            '}' => {
                depth -= 1;
                k += 1;
                if depth == 0 {
                    break;
                }
            }
            ',' if depth == 1 => {
                expect_entry = true;
                k += 1;
            }
            ch if depth == 1 && expect_entry && (ch.is_alphanumeric() || ch == '_') => {
                let (w, next) = word(c, k);
                out.push(w);
                expect_entry = false;
                k = next;
            }
            _ => k += 1,
        }
    }
    out
}

/// The `mod` declarations under a `#[cfg(…test…)]` attribute: the index of their `mod`
/// keyword and their name.
fn test_mods(c: &[char]) -> Vec<(usize, String)> {
    let s: String = c.iter().collect();
    let mut out = Vec::new();
    // Char indices of each byte offset's char (the code may hold non-ASCII identifiers).
    let index: BTreeMap<usize, usize> = s
        .char_indices()
        .enumerate()
        .map(|(k, (b, _))| (b, k))
        .collect();
    for (b, _) in s.match_indices("#[cfg(") {
        let Some(&start) = index.get(&b) else {
            continue;
        };
        let Some(len) = c[start..].iter().position(|&ch| ch == ']') else {
            continue;
        };
        let attr: String = c[start..start + len].iter().collect();
        let test = attr.split(|ch: char| !is_ident(ch)).any(|w| w == "test")
            && !attr.contains("not(test)");
        if !test {
            continue;
        }
        // Past further attributes and a visibility, to `mod name`.
        let mut k = start + len + 1;
        loop {
            k = skip_space(c, k);
            if c.get(k) == Some(&'#') {
                k += c[k..]
                    .iter()
                    .position(|&ch| ch == ']')
                    .map_or(c.len(), |p| p + 1);
                continue;
            }
            let (w, next) = word(c, k);
            if w == "pub" {
                k = skip_space(c, next);
                if c.get(k) == Some(&'(') {
                    k += c[k..]
                        .iter()
                        .position(|&ch| ch == ')')
                        .map_or(c.len(), |p| p + 1);
                }
                continue;
            }
            if w == "mod" {
                let (name, _) = word(c, skip_space(c, next));
                out.push((k, name));
            }
            break;
        }
    }
    out
}

/// The module path of a file under `src/` (`a/b.rs` and `a/b/mod.rs` → `[a, b]`; the
/// crate root `lib.rs` or `main.rs` → `[]`).
fn module_path(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    if let Some(last) = parts.pop() {
        let stem = last.trim_end_matches(".rs").to_owned();
        let root = parts.is_empty() && (stem == "lib" || stem == "main");
        if !(root || stem == "mod") {
            parts.push(stem);
        }
    }
    parts
}

/// Every reference of one top-level module to another in `files` (path under `src/`,
/// text): `crate::x`, `super::…` resolved from the file's (and inline module's) place, and
/// names the crate root re-exports (`pub use x::Name`) resolved to their module.
fn imports(files: &[(PathBuf, String)]) -> Vec<Import> {
    let top: BTreeSet<String> = files
        .iter()
        .filter_map(|(p, _)| module_path(p).first().cloned())
        .collect();
    // Names the crate root re-exports, by the module they come from.
    let mut reexports: BTreeMap<String, String> = BTreeMap::new();
    for (p, text) in files {
        if module_path(p).is_empty() {
            let code: Vec<char> = code_only(text).chars().collect();
            let s: String = code.iter().collect();
            for (at, _) in s.match_indices("pub use ") {
                let (m, next) = word(&code, at + 8);
                if let (true, Some(k)) = (top.contains(&m), colons(&code, next)) {
                    for name in first_segments(&code, k) {
                        reexports.insert(name, m.clone());
                    }
                }
            }
        }
    }
    // Module paths declared `#[cfg(test)] mod name;` (their files are test code).
    let mut test_paths: Vec<Vec<String>> = Vec::new();
    for (p, text) in files {
        let code: Vec<char> = code_only(text).chars().collect();
        for (_, name) in test_mods(&code) {
            let mut m = module_path(p);
            m.push(name);
            test_paths.push(m);
        }
    }
    let mut out = Vec::new();
    for (p, text) in files {
        let file_mod = module_path(p);
        if test_paths.iter().any(|t| file_mod.starts_with(t)) {
            continue;
        }
        let code: Vec<char> = code_only(text).chars().collect();
        let tests: Vec<usize> = test_mods(&code).into_iter().map(|(k, _)| k).collect();
        // Inline modules (`mod tests { … }`): their names, the brace depth they close at and
        // whether they are test code.
        let mut inline: Vec<(String, usize, bool)> = Vec::new();
        let mut depth = 0usize;
        let mut line = 1;
        let mut i = 0;
        while i < code.len() {
            let ch = code[i];
            let starts_word =
                (ch.is_alphanumeric() || ch == '_') && (i == 0 || !is_ident(code[i - 1]));
            if ch == '\n' {
                line += 1;
            } else if ch == '{' {
                depth += 1;
            } else if ch == '}' {
                depth = depth.saturating_sub(1);
                if inline.last().is_some_and(|(_, d, _)| *d == depth) {
                    inline.pop();
                }
            }
            if !starts_word {
                i += 1;
                continue;
            }
            let (w, next) = word(&code, i);
            let here: Vec<String> = file_mod
                .iter()
                .cloned()
                .chain(inline.iter().map(|(n, _, _)| n.clone()))
                .collect();
            let mut targets: Vec<String> = Vec::new();
            if w == "mod" {
                let (name, after) = word(&code, skip_space(&code, next));
                let k = skip_space(&code, after);
                if !name.is_empty() && code.get(k) == Some(&'{') {
                    inline.push((name, depth, tests.contains(&i)));
                }
            } else if w == "crate" {
                if let Some(k) = colons(&code, next) {
                    targets = first_segments(&code, k);
                }
            } else if w == "super" {
                let mut up = 1;
                let mut k = next;
                let mut rest = None;
                while let Some(after) = colons(&code, k) {
                    let (seg, n2) = word(&code, after);
                    if seg == "super" {
                        up += 1;
                        k = n2;
                    } else {
                        rest = Some(after);
                        break;
                    }
                }
                if let Some(after) = rest {
                    let base = &here[..here.len().saturating_sub(up)];
                    targets = match base.first() {
                        Some(m) => vec![m.clone()],
                        None => first_segments(&code, after),
                    };
                }
                i = k;
            }
            if inline.iter().any(|(_, _, test)| *test) {
                targets.clear();
            }
            for t in targets {
                let to = if top.contains(&t) {
                    Some(t)
                } else {
                    reexports.get(&t).cloned()
                };
                if let (Some(to), Some(from)) = (to, file_mod.first())
                    && to != *from
                {
                    out.push(Import {
                        from: from.clone(),
                        to,
                        file: p.display().to_string(),
                        line,
                    });
                }
            }
            i = i.max(next);
        }
    }
    out.sort();
    out.dedup();
    out
}

fn is_ident(ch: char) -> bool {
    ch.is_alphanumeric() || ch == '_'
}

/// Each set of more than one module that import each other (strongly connected), sorted.
fn circles(imports: &[Import]) -> Vec<BTreeSet<String>> {
    let mut edges: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for i in imports {
        edges.entry(&i.from).or_default().insert(&i.to);
        edges.entry(&i.to).or_default();
    }
    let reach = |from: &str| {
        let mut seen = BTreeSet::new();
        let mut todo = vec![from];
        while let Some(n) = todo.pop() {
            for &m in edges.get(n).into_iter().flatten() {
                if seen.insert(m) {
                    todo.push(m);
                }
            }
        }
        seen
    };
    let reachable: BTreeMap<&str, BTreeSet<&str>> = edges.keys().map(|&n| (n, reach(n))).collect();
    let mut out: Vec<BTreeSet<String>> = Vec::new();
    for (&n, r) in &reachable {
        let part: BTreeSet<String> = r
            .iter()
            .filter(|&&m| m != n && reachable[m].contains(n))
            .chain(std::iter::once(&n))
            .map(|s| (*s).to_owned())
            .collect();
        if part.len() > 1 && !out.contains(&part) {
            out.push(part);
        }
    }
    out.sort();
    out
}

/// Every `.rs` file under `dir`, as (path relative to `dir`, text).
fn sources(dir: &Path) -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.filter_map(Result::ok) {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&p).unwrap_or_default();
                let rel = p.strip_prefix(dir).unwrap_or(&p).to_path_buf();
                out.push((rel, text));
            }
        }
    }
    out.sort();
    out
}

/// The top-level modules that are folders (`src/x/…`).
fn folders(files: &[(PathBuf, String)]) -> BTreeSet<String> {
    files
        .iter()
        .filter(|(p, _)| p.components().count() > 1)
        .filter_map(|(p, _)| module_path(p).first().cloned())
        .collect()
}

/// The circles that span more than one module folder, each as the folders it spans and
/// the imports between its modules.
fn folder_circles(files: &[(PathBuf, String)]) -> Vec<(BTreeSet<String>, Vec<Import>)> {
    let imports = imports(files);
    let folders = folders(files);
    circles(&imports)
        .into_iter()
        .filter_map(|circle| {
            let spans: BTreeSet<String> = circle.intersection(&folders).cloned().collect();
            (spans.len() > 1).then(|| {
                let inside = imports
                    .iter()
                    .filter(|i| circle.contains(&i.from) && circle.contains(&i.to))
                    .cloned()
                    .collect();
                (spans, inside)
            })
        })
        .collect()
}

fn files(list: &[(&str, &str)]) -> Vec<(PathBuf, String)> {
    list.iter()
        .map(|(p, t)| (PathBuf::from(p), (*t).to_owned()))
        .collect()
}

#[test]
fn no_import_circle_spans_more_than_one_module_folder_in_any_crate() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&crates)
        .expect("crates/")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.join("src").is_dir())
        .collect();
    names.sort();
    assert!(names.iter().any(|p| p.ends_with("scenario")), "{names:?}");
    let mut found = Vec::new();
    for dir in &names {
        let krate = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let src = sources(&dir.join("src"));
        assert!(!src.is_empty(), "{}", dir.display());
        for (spans, inside) in folder_circles(&src) {
            let lines: Vec<String> = inside
                .iter()
                .map(|i| format!("    {} → {} ({}:{})", i.from, i.to, i.file, i.line))
                .collect();
            found.push(format!(
                "crates/{krate}: a circle spans the folders {spans:?}:\n{}",
                lines.join("\n")
            ));
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}

#[test]
fn the_checker_finds_a_circle_through_crate_super_and_a_root_reexport() {
    let src = files(&[
        (
            "lib.rs",
            "pub mod a;\npub mod b;\npub mod c;\npub use c::Thing;\n",
        ),
        ("a.rs", "use crate::b::X;\n"),
        ("b/mod.rs", "mod inner;\n"),
        ("b/inner.rs", "use super::super::{c::Y, Thing as _};\n"),
        ("c.rs", "fn f() -> crate::a::Z { todo!() }\n"),
    ]);
    let found = circles(&imports(&src));
    let want: BTreeSet<String> = ["a", "b", "c"].iter().map(|s| (*s).to_owned()).collect();
    assert_eq!(found, vec![want]);
    // Through the root's re-export alone (`crate::Thing` is `c`'s).
    let src = files(&[
        (
            "lib.rs",
            "pub mod a;\npub mod c;\npub use c::{Other, Thing};\n",
        ),
        ("a.rs", "use crate::Thing;\n"),
        ("c.rs", "use crate::a::Z;\n"),
    ]);
    assert_eq!(circles(&imports(&src)).len(), 1);
}

#[test]
fn the_checker_ignores_comments_strings_inline_tests_and_imports_inside_a_folder() {
    let src = files(&[
        ("lib.rs", "pub mod a;\npub mod b;\n"),
        (
            "a.rs",
            "//! See [`crate::b`].\nuse crate::b::X;\nfn f() { let _ = \"see crate::b\"; }\n\
             #[cfg(test)]\nmod tests {\n    use super::*;\n    fn g() { let _c = '}'; }\n}\n",
        ),
        (
            "b/mod.rs",
            "/* uses crate::a */\nmod c;\nconst R: &str = r#\"super::a \"quoted\" crate::a\"#;\n",
        ),
        ("b/c.rs", "use super::R;\n/// [`crate::a::f`]\nfn h() {}\n"),
    ]);
    let imports = imports(&src);
    assert_eq!(
        imports
            .iter()
            .map(|i| (i.from.as_str(), i.to.as_str(), i.line))
            .collect::<Vec<_>>(),
        vec![("a", "b", 2)]
    );
    assert!(circles(&imports).is_empty());
}

#[test]
fn only_a_circle_through_two_folders_counts_and_test_modules_do_not() {
    // Files beside one folder may import each other and it.
    let src = files(&[
        ("lib.rs", "mod a;\nmod f;\nmod g;\n"),
        ("a/mod.rs", "use crate::f::X;\n"),
        ("f.rs", "use crate::g::Y;\n"),
        ("g.rs", "use crate::a::Z;\n"),
    ]);
    assert_eq!(circles(&imports(&src)).len(), 1);
    assert!(folder_circles(&src).is_empty());
    // Two folders through a file: a folder circle; a schemars attribute's path counts.
    let src = files(&[
        ("lib.rs", "mod a;\nmod b;\nmod f;\n"),
        (
            "a/mod.rs",
            "#[schemars(schema_with = \"crate::f::s\")]\nstruct S;\n",
        ),
        ("f.rs", "use crate::b::Y;\n"),
        ("b/x.rs", "use crate::a::Z;\n"),
    ]);
    let found = folder_circles(&src);
    assert_eq!(found.len(), 1);
    let want: BTreeSet<String> = ["a", "b"].iter().map(|s| (*s).to_owned()).collect();
    assert_eq!(found[0].0, want);
    assert_eq!(found[0].1.len(), 3);
    // The same import from test modules (inline or a file) does not count.
    let src = files(&[
        ("lib.rs", "mod a;\nmod b;\n"),
        ("a/mod.rs", "use crate::b::Y;\n"),
        (
            "b/mod.rs",
            "#[cfg(test)]\nmod tests;\n#[cfg(all(test, feature = \"serde\"))]\n#[allow(unused)]\n\
             mod more {\n    use crate::a::Z;\n}\nfn f() {}\n",
        ),
        ("b/tests.rs", "use crate::a::Z;\n"),
    ]);
    assert!(folder_circles(&src).is_empty(), "{:?}", imports(&src));
    let src = files(&[
        ("lib.rs", "mod a;\nmod b;\n"),
        ("a/mod.rs", "use crate::b::Y;\n"),
        (
            "b/mod.rs",
            "#[cfg(not(test))]\nmod real {\n    use crate::a::Z;\n}\n",
        ),
    ]);
    assert_eq!(folder_circles(&src).len(), 1);
}
