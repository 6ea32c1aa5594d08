//! Where a field sits in the scene text: field paths (`controller[1].a`), issues naming a
//! field, and turning either into `file:line:col`.
//!
//! ```text
//! Issue { field: FieldPath, message } ─ locate(text, file) ─▶ SceneError::Invalid (line, col)
//! toml::de::Error (syntax/type)        ─ toml_error(..)    ─▶ SceneError::Invalid (line, col)
//! ```

use std::fmt;
use std::path::Path;

use super::SceneError;

/// One step of a field path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PathStep {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// A field path such as `controller[1].disturbance_freq_rad_s`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FieldPath(pub Vec<PathStep>);

impl FieldPath {
    /// A path of one key.
    #[must_use]
    pub fn key(k: &str) -> Self {
        Self(vec![PathStep::Key(k.into())])
    }

    /// This path followed by a key.
    #[must_use]
    pub fn then(mut self, k: &str) -> Self {
        self.0.push(PathStep::Key(k.into()));
        self
    }

    /// This path followed by an index.
    #[must_use]
    pub fn index(mut self, i: usize) -> Self {
        self.0.push(PathStep::Index(i));
        self
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                PathStep::Key(k) if i == 0 => write!(f, "{k}")?,
                PathStep::Key(k) => write!(f, ".{k}")?,
                PathStep::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// A validation problem: the field and what is allowed (located in the text by
/// [`crate::LoadedScene::load`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Issue {
    /// The offending field.
    pub field: FieldPath,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl Issue {
    /// An issue with `field`.
    #[must_use]
    pub fn new(field: FieldPath, message: impl Into<String>) -> Self {
        Self {
            field,
            message: message.into(),
        }
    }

    /// Turns the issue into a [`SceneError::Invalid`] pointing at the field's value in `text`
    /// (or the nearest enclosing table that exists).
    #[must_use]
    pub fn locate(self, text: &str, file: &Path) -> SceneError {
        let offset = toml::de::DeTable::parse(text)
            .ok()
            .map_or(0, |doc| offset_of(doc.get_ref(), &self.field.0));
        let (line, column) = line_col(text, offset);
        SceneError::Invalid {
            file: file.to_path_buf(),
            line,
            column,
            field: self.field.to_string(),
            message: self.message,
        }
    }
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}`: {}", self.field, self.message)
    }
}

/// Byte offset of the deepest existing part of `path` in the parsed document: the key of the
/// last table entry found (so a wrong value points at its key), else 0.
fn offset_of(table: &toml::de::DeTable<'_>, path: &[PathStep]) -> usize {
    let mut best = 0;
    let mut current: Option<&toml::de::DeValue<'_>> = None;
    let mut current_table = Some(table);
    for seg in path {
        match seg {
            PathStep::Key(k) => {
                let Some(t) = current_table else { break };
                let Some((key, value)) = t.get_key_value(k.as_str()) else {
                    break;
                };
                best = key.span().start;
                current = Some(value.get_ref());
            }
            PathStep::Index(i) => {
                let Some(toml::de::DeValue::Array(a)) = current else {
                    break;
                };
                let Some(item) = a.get(*i) else { break };
                best = item.span().start;
                current = Some(item.get_ref());
            }
        }
        current_table = match current {
            Some(toml::de::DeValue::Table(t)) => Some(t),
            _ => None,
        };
    }
    best
}

/// The path of the deepest key whose key or value span contains `offset`.
fn path_at(table: &toml::de::DeTable<'_>, offset: usize, path: &mut FieldPath) {
    for (key, value) in table {
        let in_key = key.span().contains(&offset);
        let in_value = value.span().contains(&offset);
        if in_key || in_value {
            path.0.push(PathStep::Key(key.get_ref().to_string()));
            if in_value {
                descend(value.get_ref(), offset, path);
            }
            return;
        }
    }
    // Tables (`[x]` headers) may have spans that do not cover their entries: look inside.
    for (key, value) in table {
        if matches!(
            value.get_ref(),
            toml::de::DeValue::Table(_) | toml::de::DeValue::Array(_)
        ) {
            let mut sub = FieldPath::key(key.get_ref());
            descend(value.get_ref(), offset, &mut sub);
            if sub.0.len() > 1 {
                path.0.extend(sub.0);
                return;
            }
        }
    }
}

fn descend(value: &toml::de::DeValue<'_>, offset: usize, path: &mut FieldPath) {
    match value {
        toml::de::DeValue::Table(t) => path_at(t, offset, path),
        toml::de::DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let inside = item.span().contains(&offset)
                    || matches!(item.get_ref(), toml::de::DeValue::Table(t) if table_contains(t, offset));
                if inside {
                    path.0.push(PathStep::Index(i));
                    descend(item.get_ref(), offset, path);
                    return;
                }
            }
        }
        _ => {}
    }
}

fn table_contains(t: &toml::de::DeTable<'_>, offset: usize) -> bool {
    t.iter().any(|(k, v)| {
        k.span().contains(&offset)
            || v.span().contains(&offset)
            || matches!(v.get_ref(), toml::de::DeValue::Table(s) if table_contains(s, offset))
    })
}

/// 1-based line and column (in characters) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before.get(line_start..).map_or(0, |s| s.chars().count()) + 1;
    (line, column)
}

/// A toml/serde error as one line with file:line:col and the field path.
pub(crate) fn toml_error(err: &toml::de::Error, text: &str, file: &Path) -> SceneError {
    let message = err
        .message()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let offset = err.span().map_or(0, |s| s.start);
    let mut field = FieldPath::default();
    // A missing top-level field is reported with the whole document's span.
    let whole_document = err
        .span()
        .is_some_and(|s| s.start == 0 && (s.end == 0 || s.end >= text.trim_end().len()));
    if err.span().is_some()
        && !whole_document
        && let Ok(doc) = toml::de::DeTable::parse(text)
    {
        path_at(doc.get_ref(), offset, &mut field);
    }
    // "missing field `x`" and "unknown field `x`" name the key themselves.
    if let Some(name) = quoted_after(&message, "missing field ") {
        if field.0.last() != Some(&PathStep::Key(name.clone())) {
            field.0.push(PathStep::Key(name));
        }
    } else if let Some(name) = quoted_after(&message, "unknown field ")
        && field.0.last() != Some(&PathStep::Key(name.clone()))
    {
        field.0.push(PathStep::Key(name));
    }
    let (line, column) = line_col(text, offset);
    SceneError::Invalid {
        file: file.to_path_buf(),
        line,
        column,
        field: if field.0.is_empty() {
            "(document)".into()
        } else {
            field.to_string()
        },
        message,
    }
}

fn quoted_after(message: &str, prefix: &str) -> Option<String> {
    let rest = &message[message.find(prefix)? + prefix.len()..];
    let rest = rest.strip_prefix('`')?;
    Some(rest[..rest.find('`')?].to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_from_one_in_characters() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(line_col(text, 0), (1, 1));
        assert_eq!(line_col(text, 6), (2, 1));
        assert_eq!(line_col(text, text.find('=').map_or(0, |i| i)), (1, 3));
        let second_eq = text.rfind('=').unwrap_or(0);
        assert_eq!(line_col(text, second_eq), (2, 4));
    }

    #[test]
    fn path_display() {
        let p = FieldPath::key("controller").index(1).then("a");
        assert_eq!(p.to_string(), "controller[1].a");
    }

    #[test]
    fn quoted_names() {
        assert_eq!(
            quoted_after("missing field `sim`", "missing field ").as_deref(),
            Some("sim")
        );
        assert_eq!(quoted_after("something else", "missing field "), None);
    }
}
