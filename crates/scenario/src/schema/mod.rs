//! The JSON Schema of scene files and the scene reference (`docs/scenes.md`), both generated
//! from the code: the scene structs of [`crate::scene`] give the sections, fields, types,
//! descriptions (their doc comments) and serde defaults (through `schemars`); the reference
//! table [`fields::all`] adds what the plan checks (ranges, defaults it fills in, units not
//! in a field's name, an example).
//!
//! ```text
//! scene structs ─ schemars (draft 7) ─┐
//!                                     ├─ json_schema()  `flexarm schema`  (editors: taplo)
//! fields::all()  (ranges, defaults) ──┘      └─ markdown()  `flexarm schema --markdown`
//!                                                           = docs/scenes.md (tested fresh)
//! ```
//!
//! A new scene field appears in both by itself (name, type, description); the test
//! `tests/scene_schema.rs` fails until it has a row in the table, and until the shipped
//! `docs/scenes.md` and `docs/scene.schema.json` are regenerated (`flexarm schema --markdown >
//! docs/scenes.md`, `flexarm schema > docs/scene.schema.json`; the test compares in memory).

pub mod fields;
mod markdown;

use schemars::generate::SchemaSettings;
use schemars::json_schema;
use serde_json::{Value, json};

use crate::scene::Scene;

pub use markdown::markdown;

/// The unit a field name carries (the workspace names fields with their unit: `dt_s`,
/// `freq_rad_s`, `torque_limit_nm`, …), or `None`.
#[must_use]
pub fn unit_of(name: &str) -> Option<&'static str> {
    const SUFFIXES: [(&str, &str); 9] = [
        ("_nms_per_rad", "N·m·s/rad"),
        ("_nm_per_rad", "N·m/rad"),
        ("_kg_m2", "kg·m²"),
        ("_rad_s", "rad/s"),
        ("_nm", "N·m"),
        ("_kg", "kg"),
        ("_pct", "%"),
        ("_s", "s"),
        ("_m", "m"),
    ];
    SUFFIXES
        .iter()
        .find(|(suffix, _)| name.ends_with(suffix))
        .map(|(_, unit)| *unit)
}

/// The JSON Schema (draft 7) of scene files, with the plan's ranges, defaults, units
/// (`x-unit`) and examples of [`fields::all`]. TOML editors with schema support (taplo /
/// Even Better TOML) use it through `.taplo.toml` or a `#:schema` comment.
#[must_use]
pub fn json_schema() -> Value {
    let generator = SchemaSettings::draft07().into_generator();
    let schema = generator.into_root_schema_for::<Scene>();
    let mut root = schema.to_value();
    if let Some(obj) = root.as_object_mut() {
        obj.insert("title".into(), json!("flexarm scene file (scenes/*.toml)"));
        obj.insert(
            "description".into(),
            json!(
                "A flexarm scene: the simulated flexible arm, its motor, delays and sensor, the \
                 identification experiment, the controllers, the test cases and the \
                 expectations. Reference: docs/scenes.md."
            ),
        );
    }
    for field in fields::all() {
        annotate(&mut root, field);
    }
    root
}

/// The JSON Schema as pretty-printed text (what `flexarm schema` prints and
/// `docs/scene.schema.json` holds), ending in a newline.
#[must_use]
pub fn json_schema_text() -> String {
    let mut text = serde_json::to_string_pretty(&json_schema()).unwrap_or_default();
    text.push('\n');
    text
}

/// One field of the format found in the schema.
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf {
    /// Its path (`controller[].a`, see [`fields`]).
    pub path: String,
    /// JSON pointer of its property schema.
    pub pointer: String,
    /// Whether the section requires it.
    pub required: bool,
}

/// A table of the format (the root, a section or an array of tables) and its fields.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Its path (`""` for the root, `sim`, `controller[]`, `arm.segment[]`).
    pub path: String,
    /// JSON pointer of its (resolved) object schema.
    pub pointer: String,
    /// The leaf fields, in the schema's order.
    pub leaves: Vec<Leaf>,
}

/// Every table of the format, root first, depth-first in the schema's order.
#[must_use]
pub fn tables(root: &Value) -> Vec<Table> {
    let mut out = Vec::new();
    collect(root, String::new(), String::new(), &mut out);
    out
}

/// Every leaf path of the format.
#[must_use]
pub fn leaf_paths(root: &Value) -> Vec<String> {
    tables(root)
        .into_iter()
        .flat_map(|t| t.leaves.into_iter().map(|l| l.path))
        .collect()
}

/// The declaration order of a struct's fields, as serde's derive hands it to the
/// deserializer (so that the reference lists fields as the structs declare them, while the
/// JSON maps sort their keys).
fn field_order<'de, T: serde::Deserialize<'de>>() -> &'static [&'static str] {
    use serde::de::{Error as _, Visitor, value::Error};

    struct Introspect<'a>(&'a mut Option<&'static [&'static str]>);

    impl<'de> serde::Deserializer<'de> for Introspect<'_> {
        type Error = Error;

        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Error> {
            Err(Error::custom("field order only"))
        }

        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Error> {
            *self.0 = Some(fields);
            Err(Error::custom("field order only"))
        }

        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
            byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map enum
            identifier ignored_any
        }
    }

    let mut fields = None;
    let _ = T::deserialize(Introspect(&mut fields));
    fields.unwrap_or(&[])
}

/// The field order of each scene struct, by its schema definition name (a struct missing
/// here lists its fields alphabetically).
fn declared_order(definition: &str) -> &'static [&'static str] {
    use crate::scene as s;
    match definition {
        "Scene" => field_order::<s::Scene>(),
        "Sim" => field_order::<s::Sim>(),
        "Arm" => field_order::<s::Arm>(),
        "SegmentSpec" => field_order::<s::SegmentSpec>(),
        "BeamSpec" => field_order::<s::BeamSpec>(),
        "LogSection" => field_order::<s::LogSection>(),
        "Motor" => field_order::<s::Motor>(),
        "Delay" => field_order::<s::Delay>(),
        "Sensor" => field_order::<s::Sensor>(),
        "Identification" => field_order::<s::Identification>(),
        "Controller" => field_order::<s::Controller>(),
        "ModeSpec" => field_order::<s::ModeSpec>(),
        "Case" => field_order::<s::Case>(),
        "Expect" => field_order::<s::Expect>(),
        _ => &[],
    }
}

/// The property names of the object at `pointer`, in declaration order.
fn ordered_keys(node: &Value, pointer: &str) -> Vec<String> {
    let Some(props) = node.get("properties").and_then(Value::as_object) else {
        return Vec::new();
    };
    let definition = if pointer.is_empty() {
        "Scene"
    } else {
        pointer.rsplit('/').next().unwrap_or("")
    };
    let order = declared_order(definition);
    let mut keys: Vec<String> = props.keys().cloned().collect();
    keys.sort_by_key(|k| {
        (
            order.iter().position(|o| o == k).unwrap_or(usize::MAX),
            k.clone(),
        )
    });
    keys
}

fn collect(root: &Value, path: String, pointer: String, out: &mut Vec<Table>) {
    let object = resolve(root, &pointer);
    let Some(node) = root.pointer(&object) else {
        return;
    };
    let required: Vec<&str> = node
        .get("required")
        .and_then(Value::as_array)
        .map(|r| r.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    let mut table = Table {
        path: path.clone(),
        pointer: object.clone(),
        leaves: Vec::new(),
    };
    let mut nested = Vec::new();
    {
        for name in &ordered_keys(node, &object) {
            let prop = format!("{object}/properties/{}", escape_pointer(name));
            let sub = if path.is_empty() {
                name.clone()
            } else {
                format!("{path}.{name}")
            };
            match kind_of(root, &prop) {
                Kind::Table(p) => nested.push((sub, p)),
                Kind::ArrayOfTables(p) => nested.push((format!("{sub}[]"), p)),
                Kind::Leaf => table.leaves.push(Leaf {
                    path: sub,
                    pointer: prop,
                    required: required.contains(&name.as_str()),
                }),
            }
        }
    }
    out.push(table);
    for (sub, p) in nested {
        collect(root, sub, p, out);
    }
}

enum Kind {
    Table(String),
    ArrayOfTables(String),
    Leaf,
}

fn is_object(node: &Value) -> bool {
    node.get("properties").is_some()
}

fn kind_of(root: &Value, pointer: &str) -> Kind {
    let resolved = resolve(root, pointer);
    let Some(node) = root.pointer(&resolved) else {
        return Kind::Leaf;
    };
    if is_object(node) {
        return Kind::Table(resolved);
    }
    if node.get("items").is_some() {
        let items = resolve(root, &format!("{resolved}/items"));
        if root.pointer(&items).is_some_and(is_object) {
            return Kind::ArrayOfTables(items);
        }
    }
    Kind::Leaf
}

/// Follows `$ref`, a single `allOf`, and an `anyOf` of one schema and `null` (an `Option`).
fn resolve(root: &Value, pointer: &str) -> String {
    let mut p = pointer.to_owned();
    for _ in 0..16 {
        let Some(node) = root.pointer(&p) else {
            return p;
        };
        if let Some(r) = node.get("$ref").and_then(Value::as_str) {
            p = r.trim_start_matches('#').to_owned();
            continue;
        }
        if let Some([_]) = node
            .get("allOf")
            .and_then(Value::as_array)
            .map(Vec::as_slice)
        {
            p = format!("{p}/allOf/0");
            continue;
        }
        if let Some(any) = node.get("anyOf").and_then(Value::as_array) {
            let non_null: Vec<usize> = any
                .iter()
                .enumerate()
                .filter(|(_, s)| s.get("type") != Some(&json!("null")))
                .map(|(i, _)| i)
                .collect();
            if let [i] = non_null[..]
                && any.len() == 2
            {
                p = format!("{p}/anyOf/{i}");
                continue;
            }
        }
        return p;
    }
    p
}

fn escape_pointer(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

/// The JSON pointer of the property schema of `path`.
#[must_use]
pub fn pointer_of(root: &Value, path: &str) -> Option<String> {
    tables(root)
        .into_iter()
        .flat_map(|t| t.leaves)
        .find(|l| l.path == path)
        .map(|l| l.pointer)
}

/// An example written as TOML, as JSON.
#[must_use]
pub fn example_json(example: &str) -> Option<Value> {
    let doc: toml::Table = toml::from_str(&format!("x = {example}")).ok()?;
    serde_json::to_value(doc.get("x")?).ok()
}

fn annotate(root: &mut Value, field: &fields::FieldRef) {
    let Some(pointer) = pointer_of(root, field.path) else {
        return;
    };
    let name = field.path.rsplit('.').next().unwrap_or(field.path);
    let unit = field.unit.or_else(|| unit_of(name));
    let example = example_json(field.example);
    let Some(node) = root.pointer_mut(&pointer).and_then(Value::as_object_mut) else {
        return;
    };
    let target = if field.range == fields::Range::PositiveItems {
        node.get_mut("items").and_then(Value::as_object_mut)
    } else {
        Some(&mut *node)
    };
    if let Some(target) = target {
        let keywords = if field.range == fields::Range::PositiveItems {
            fields::Range::Positive.keywords()
        } else {
            field.range.keywords()
        };
        for (k, v) in keywords {
            target.insert(k.into(), json!(v));
        }
    }
    if let fields::FieldDefault::Number(d) = field.default {
        node.entry("default").or_insert(json!(d));
    }
    if let Some(u) = unit {
        node.insert("x-unit".into(), json!(u));
    }
    if let Some(e) = example {
        node.insert("examples".into(), json!([e]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_the_name_longest_suffix_first() {
        assert_eq!(unit_of("dt_s"), Some("s"));
        assert_eq!(unit_of("freq_rad_s"), Some("rad/s"));
        assert_eq!(unit_of("joint_stiffness_nm_per_rad"), Some("N·m/rad"));
        assert_eq!(unit_of("joint_damping_nms_per_rad"), Some("N·m·s/rad"));
        assert_eq!(unit_of("inertia_kg_m2"), Some("kg·m²"));
        assert_eq!(unit_of("torque_limit_nm"), Some("N·m"));
        assert_eq!(unit_of("gain"), None);
        assert_eq!(unit_of("max_samples"), None);
    }

    #[test]
    fn the_schema_carries_the_plan_ranges_and_defaults() {
        let root = json_schema();
        let at = |path: &str| {
            let p = pointer_of(&root, path).unwrap_or_else(|| panic!("{path} in the schema"));
            root.pointer(&p).cloned().unwrap_or(Value::Null)
        };
        assert_eq!(at("sim.dt_s")["exclusiveMinimum"], json!(0.0));
        assert_eq!(at("sim.substeps")["default"], json!(4));
        assert_eq!(at("motor.damping")["exclusiveMaximum"], json!(1.0));
        assert_eq!(at("controller[].a")["default"], json!(1.0));
        assert_eq!(at("arm.segment[].mass_kg")["x-unit"], json!("kg"));
        assert_eq!(
            at("identification.band_rad_s")["items"]["exclusiveMinimum"],
            json!(0.0)
        );
        assert!(at("sim.dt_s")["description"].is_string());
    }
}
