//! The JSON Schema of the scene fields whose serde form schemars cannot derive (named in the
//! scene structs' `#[schemars(schema_with = …)]`): here, beside the structs, so the scene
//! format does not import the schema generator that reads it.

use schemars::{Schema, SchemaGenerator, json_schema};

/// The schema of `sim.backend`: the plant crate's backend names.
#[must_use]
pub fn backend_schema(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "type": "string",
        "enum": ["rapier", "linear"],
        "default": "rapier",
    })
}

/// The schema of `controller[].prefilter`: `"auto"`, `"none"` or a time constant τ > 0 (s).
#[must_use]
pub fn prefilter_schema(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "anyOf": [
            { "type": "string", "enum": ["auto", "none"] },
            { "type": "number", "exclusiveMinimum": 0.0 },
        ],
        "default": "auto",
    })
}

/// The schema of `identification.modes`: a number of flexible modes (≥ 0) or `"auto"`.
#[must_use]
pub fn fit_modes_schema(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "anyOf": [
            { "type": "string", "enum": ["auto"] },
            { "type": "integer", "minimum": 0 },
        ],
        "default": "auto",
    })
}

/// The schema of `controller[].discretisation`: `"zoh"` or `"tustin"`.
#[must_use]
pub fn discretisation_schema(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "type": "string",
        "enum": ["zoh", "tustin"],
        "default": "zoh",
    })
}
