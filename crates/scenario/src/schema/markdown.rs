//! `docs/scenes.md`: the scene reference, generated from [`super::json_schema`] (sections,
//! fields, types, descriptions, serde defaults) and [`super::fields::all`] (ranges, plan
//! defaults, units, examples), followed by the tutorial (`tutorial.md` beside this file).

use std::fmt::Write as _;

use serde_json::Value;

use super::fields::{self, FieldDefault, FieldRef};
use super::{Table, json_schema, tables, unit_of};

const TUTORIAL: &str = include_str!("tutorial.md");

/// The whole reference document (Markdown), ending in a newline.
#[must_use]
pub fn markdown() -> String {
    let root = json_schema();
    let mut s = String::new();
    s.push_str(
        "# Scene files: reference\n\n\
         <!-- Generated from the scene structs (crates/scenario/src/scene) and the plan's \
         reference table (crates/scenario/src/schema/fields.rs) by `flexarm schema --markdown`; \
         do not edit. A test fails when this file is stale; regenerate it with \
         `cargo run -p flexarm -- schema --markdown > docs/scenes.md`. -->\n\n",
    );
    s.push_str(
        "A scene is one TOML file: the arm, its drive, delays and sensor, the identification \
         experiment, the controllers, the test cases and the expectations. `flexarm check \
         SCENE` validates one without running it (every error names `file:line:col`, the field \
         and what is allowed); `flexarm run SCENE` runs it. `scenes/paper.toml` is a complete \
         example; the [tutorial](#tutorial-your-own-arm-from-physical-parameters) builds one \
         from scratch.\n\n\
         **Editor support.** `flexarm schema` prints the JSON Schema of scene files (also \
         shipped as `docs/scene.schema.json`); the repository's `.taplo.toml` assigns it to \
         `scenes/*.toml`, so taplo and Even Better TOML (VS Code) complete and check scenes. \
         For a scene elsewhere, put `#:schema /path/to/scene.schema.json` on its first line.\n\n\
         **Columns.** *Unit*: from the field's name (`_s` seconds, `_rad_s` rad/s, `_nm` N·m, \
         …) unless stated. *Default*: the value used when the field is absent (*required*: it \
         must be given). *Range*: what the field alone must satisfy; *Notes*: conditions on \
         other fields and when the field applies.\n\n",
    );
    let all = tables(&root);
    s.push_str("## Sections\n\n");
    for t in &all {
        let _ = writeln!(
            s,
            "- [{}](#{})",
            heading(&t.path),
            anchor(&heading(&t.path))
        );
    }
    s.push('\n');
    for t in &all {
        section(&mut s, &root, t);
    }
    s.push_str(TUTORIAL);
    if !s.ends_with('\n') {
        s.push('\n');
    }
    s
}

/// `[sim]`, `[[controller]]`, `[[controller.flexible_modes]]`, or "Top level".
fn heading(path: &str) -> String {
    if path.is_empty() {
        return "Top level".into();
    }
    let dotted = path.replace("[]", "");
    if path.ends_with("[]") {
        format!("`[[{dotted}]]`")
    } else {
        format!("`[{dotted}]`")
    }
}

/// The GitHub anchor of a heading: lower case, punctuation dropped, spaces to `-`.
fn anchor(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

fn one_line(text: &str) -> String {
    text.split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace('|', "\\|")
}

fn section(s: &mut String, root: &Value, t: &Table) {
    let _ = writeln!(s, "## {}\n", heading(&t.path));
    if let Some(d) = root
        .pointer(&t.pointer)
        .and_then(|n| n.get("description"))
        .and_then(Value::as_str)
        && !t.path.is_empty()
    {
        let _ = writeln!(s, "{}\n", one_line(d));
    }
    if t.path.ends_with("[]") {
        let _ = writeln!(
            s,
            "An array of tables: write one `{}` block per entry.\n",
            heading(&t.path).trim_matches('`')
        );
    }
    if t.leaves.is_empty() {
        return;
    }
    s.push_str("| field | type | unit | default | range | notes | example | description |\n");
    s.push_str("|---|---|---|---|---|---|---|---|\n");
    for leaf in &t.leaves {
        let node = root.pointer(&leaf.pointer).cloned().unwrap_or(Value::Null);
        let name = leaf.path.rsplit('.').next().unwrap_or(&leaf.path);
        let entry = fields::find(&leaf.path);
        let unit = entry
            .and_then(|e| e.unit)
            .or_else(|| unit_of(name))
            .unwrap_or("");
        let _ = writeln!(
            s,
            "| `{name}` | {} | {} | {} | {} | {} | {} | {} |",
            type_text(root, &node),
            one_line(unit),
            default_text(&node, entry, leaf.required),
            entry.and_then(|e| e.range.text()).unwrap_or_default(),
            one_line(entry.map_or("", |e| e.note)),
            entry.map_or_else(String::new, |e| format!("`{}`", e.example)),
            one_line(description(root, &node).as_deref().unwrap_or("")),
        );
    }
    s.push('\n');
}

fn description(root: &Value, node: &Value) -> Option<String> {
    if let Some(d) = node.get("description").and_then(Value::as_str) {
        return Some(d.to_owned());
    }
    let r = node.get("$ref").and_then(Value::as_str)?;
    root.pointer(r.trim_start_matches('#'))?
        .get("description")
        .and_then(Value::as_str)
        .map(str::to_owned)
}

fn default_text(node: &Value, entry: Option<&FieldRef>, required: bool) -> String {
    match entry.map(|e| e.default) {
        Some(FieldDefault::Text(t)) => return t.to_owned(),
        Some(FieldDefault::Number(x)) => return format!("`{x}`"),
        _ => {}
    }
    match node.get("default") {
        Some(Value::Null) | None if required => "*required*".into(),
        Some(Value::Null) | None => "none".into(),
        Some(Value::Array(a)) if a.is_empty() => "none".into(),
        Some(v) => format!("`{v}`"),
    }
}

/// `number`, `integer`, `"a" \| "b"`, `[number, number]`, …
fn type_text(root: &Value, node: &Value) -> String {
    let node = deref(root, node);
    if let Some(values) = enum_values(root, node) {
        return values.join(" \\| ");
    }
    if let Some(any) = node.get("anyOf").and_then(Value::as_array) {
        let parts: Vec<String> = any
            .iter()
            .filter(|s| s.get("type") != Some(&Value::String("null".into())))
            .map(|s| type_text(root, s))
            .collect();
        return parts.join(" \\| ");
    }
    let types: Vec<&str> = match node.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts
            .iter()
            .filter_map(Value::as_str)
            .filter(|t| *t != "null")
            .collect(),
        _ => Vec::new(),
    };
    match types.as_slice() {
        ["array"] => {
            let item = node
                .get("items")
                .map_or_else(|| "value".into(), |i| type_text(root, i));
            match (
                node.get("minItems").and_then(Value::as_u64),
                node.get("maxItems").and_then(Value::as_u64),
            ) {
                (Some(2), Some(2)) => format!("[{item}, {item}]"),
                _ => format!("array of {item}"),
            }
        }
        [one] => (*one).to_owned(),
        _ => "value".into(),
    }
}

fn deref<'a>(root: &'a Value, node: &'a Value) -> &'a Value {
    let mut n = node;
    for _ in 0..8 {
        if let Some(r) = n.get("$ref").and_then(Value::as_str)
            && let Some(target) = root.pointer(r.trim_start_matches('#'))
        {
            n = target;
            continue;
        }
        if let Some([one]) = n.get("allOf").and_then(Value::as_array).map(Vec::as_slice) {
            n = one;
            continue;
        }
        break;
    }
    n
}

/// The quoted values of a string enum (`enum`, or `oneOf` of `const`s / one-value enums).
fn enum_values(root: &Value, node: &Value) -> Option<Vec<String>> {
    let quote = |v: &Value| match v {
        Value::String(s) => format!("`\"{s}\"`"),
        other => format!("`{other}`"),
    };
    if let Some(values) = node.get("enum").and_then(Value::as_array) {
        return Some(values.iter().map(quote).collect());
    }
    let one_of = node.get("oneOf").and_then(Value::as_array)?;
    let mut out = Vec::new();
    for v in one_of {
        let v = deref(root, v);
        if let Some(c) = v.get("const") {
            out.push(quote(c));
        } else if let Some(e) = v.get("enum").and_then(Value::as_array) {
            out.extend(e.iter().map(quote));
        } else {
            return None;
        }
    }
    Some(out)
}
