//! Flat records of numbers (the loop signals): a JSON schema whose every field is a required
//! `number`, and records checked finite against it.

use serde_json::{Map, Value, json};

use super::writer::{McapLogError, Result};

/// Why a [`FlatSchema`] record could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FlatRecordError {
    /// Wrong number of values.
    Length {
        /// Number of fields in the schema.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// The named field is NaN or infinite.
    NonFinite(String),
}

/// A JSON schema for a flat record of numbers, e.g. the loop signals
/// `{t, r, r_filtered, y, u, d, e, …}`; every field is a required `number`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FlatSchema {
    /// Schema name (e.g. `flexarm.LoopSignals`).
    pub name: String,
    /// Field names, in order.
    pub fields: Vec<String>,
    /// Optional per-field descriptions (unit, meaning), same length as `fields` or empty.
    pub descriptions: Vec<String>,
}

impl FlatSchema {
    /// A schema `name` with the given numeric fields.
    ///
    /// # Errors
    /// [`McapLogError::Invalid`] for an empty or duplicated field name.
    pub fn new(name: &str, fields: &[&str]) -> Result<Self> {
        let mut seen = std::collections::BTreeSet::new();
        for f in fields {
            if f.is_empty() || !seen.insert(*f) {
                return Err(McapLogError::Invalid {
                    name: "fields",
                    reason: format!("field name `{f}` is empty or repeated in schema `{name}`"),
                });
            }
        }
        Ok(Self {
            name: name.into(),
            fields: fields.iter().map(|f| (*f).to_string()).collect(),
            descriptions: Vec::new(),
        })
    }

    /// Adds descriptions (unit and meaning) of the fields, in the same order.
    ///
    /// # Errors
    /// [`McapLogError::Invalid`] if the number of descriptions differs from the fields.
    pub fn with_descriptions(mut self, descriptions: &[&str]) -> Result<Self> {
        if descriptions.len() != self.fields.len() {
            return Err(McapLogError::Invalid {
                name: "descriptions",
                reason: format!(
                    "{} descriptions for {} fields",
                    descriptions.len(),
                    self.fields.len()
                ),
            });
        }
        self.descriptions = descriptions.iter().map(|d| (*d).to_string()).collect();
        Ok(self)
    }

    /// The JSON schema text (draft 2020-12 object with required number properties).
    #[must_use]
    pub fn json_schema(&self) -> String {
        let mut properties = Map::new();
        for (i, f) in self.fields.iter().enumerate() {
            let mut p = Map::new();
            p.insert("type".into(), json!("number"));
            if let Some(d) = self.descriptions.get(i) {
                p.insert("description".into(), json!(d));
            }
            properties.insert(f.clone(), Value::Object(p));
        }
        json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": self.name,
            "type": "object",
            "properties": properties,
            "required": self.fields,
            "additionalProperties": false,
        })
        .to_string()
    }

    /// The record `{fields[i]: values[i]}`.
    ///
    /// # Errors
    /// [`FlatRecordError`] for a length mismatch or a non-finite value.
    pub fn record(&self, values: &[f64]) -> Result<Value, FlatRecordError> {
        if values.len() != self.fields.len() {
            return Err(FlatRecordError::Length {
                expected: self.fields.len(),
                got: values.len(),
            });
        }
        let mut map = Map::new();
        for (f, &v) in self.fields.iter().zip(values) {
            let n = serde_json::Number::from_f64(v)
                .ok_or_else(|| FlatRecordError::NonFinite(f.clone()))?;
            map.insert(f.clone(), Value::Number(n));
        }
        Ok(Value::Object(map))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_schema_builds_a_required_number_record() {
        let s = FlatSchema::new("flexarm.Loop", &["t", "y"]).expect("schema");
        let schema: Value = serde_json::from_str(&s.json_schema()).expect("json");
        let rec = s.record(&[0.5, 1.0]).expect("record");
        crate::foxglove::tests::conforms(&schema, &rec, "").expect("conforms");
        assert!(crate::foxglove::tests::conforms(&schema, &json!({"t": 0.5}), "").is_err());
        assert_eq!(
            s.record(&[f64::NAN, 1.0]),
            Err(FlatRecordError::NonFinite("t".into()))
        );
        assert_eq!(
            s.record(&[1.0]),
            Err(FlatRecordError::Length {
                expected: 2,
                got: 1
            })
        );
        assert!(FlatSchema::new("x", &["a", "a"]).is_err());
    }
}
