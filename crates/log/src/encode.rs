//! Encodings of the flat numeric records (loop signals, identification samples): protobuf
//! (`protobuf`, the default: a binary `FileDescriptorSet` with one message of `double`
//! fields, which Foxglove decodes natively) or JSON (`jsonschema`/`json`). The protobuf
//! records are written with `prost`'s field encoders and the descriptors are `prost-types`
//! messages. See the encoding section of [`crate`] for the comparison.

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use super::flat::FlatSchema;
use super::sink::ChannelSpec;
use crate::options::Encoding;

/// A [`FlatSchema`] with its encoding: builds the channel and encodes records fast (no
/// intermediate JSON value). Values must be finite (the caller guarantees it: kept samples
/// are finite by the closed loop's divergence convention).
#[derive(Debug, Clone)]
pub struct FlatEncoder {
    schema: FlatSchema,
    encoding: Encoding,
    /// JSON: `{"t":`, `,"r":`, … (protobuf needs none: field `i` is number `i + 1`).
    prefixes: Vec<Vec<u8>>,
}

impl FlatEncoder {
    /// An encoder for `schema` in `encoding`.
    #[must_use]
    pub fn new(schema: FlatSchema, encoding: Encoding) -> Self {
        let prefixes = match encoding {
            Encoding::Json => schema
                .fields
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    let sep = if i == 0 { "{" } else { "," };
                    let key = serde_json::to_string(f).unwrap_or_else(|_| format!("\"{f}\""));
                    format!("{sep}{key}:").into_bytes()
                })
                .collect(),
            Encoding::Protobuf => Vec::new(),
        };
        Self {
            schema,
            encoding,
            prefixes,
        }
    }

    /// The schema.
    #[must_use]
    pub fn schema(&self) -> &FlatSchema {
        &self.schema
    }

    /// The channel `topic` carrying these records.
    #[must_use]
    pub fn channel(&self, topic: &str) -> ChannelSpec {
        match self.encoding {
            Encoding::Json => {
                ChannelSpec::json(topic, &self.schema.name, &self.schema.json_schema())
            }
            Encoding::Protobuf => {
                ChannelSpec::protobuf(topic, &self.schema.name, &file_descriptor_set(&self.schema))
            }
        }
    }

    /// One record (`values` in the schema's field order; extra values are ignored, missing
    /// ones left out).
    #[must_use]
    pub fn encode(&self, values: &[f64]) -> Vec<u8> {
        let mut out = Vec::with_capacity(match self.encoding {
            Encoding::Json => 24 * values.len() + 2,
            Encoding::Protobuf => 10 * values.len(),
        });
        self.encode_into(values, &mut out);
        out
    }

    /// [`encode`](Self::encode) appending to `out` (the streaming hot path: no allocation).
    pub fn encode_into(&self, values: &[f64], out: &mut Vec<u8>) {
        let values = &values[..values.len().min(self.schema.fields.len())];
        match self.encoding {
            Encoding::Json => {
                for (prefix, v) in self.prefixes.iter().zip(values) {
                    out.extend_from_slice(prefix);
                    // serde_json's float format (ryu), as the JSON value path writes it.
                    let _ = serde_json::to_writer(&mut *out, v);
                }
                out.push(b'}');
            }
            Encoding::Protobuf => {
                // Every field written, zeros included (prost's field encoder writes what it
                // is given; proto3 readers accept explicit defaults).
                for (tag, v) in (1u32..).zip(values) {
                    prost::encoding::double::encode(tag, v, out);
                }
            }
        }
    }
}

/// The binary `google.protobuf.FileDescriptorSet` of one proto3 message named after the
/// schema (`a.b.C`: package `a.b`, message `C`) whose fields are `double`s numbered from 1.
#[must_use]
pub fn file_descriptor_set(schema: &FlatSchema) -> Vec<u8> {
    let (package, message) = schema
        .name
        .rsplit_once('.')
        .unwrap_or(("", schema.name.as_str()));
    let fields = (1..)
        .zip(&schema.fields)
        // json_name kept as written (the JSON log's keys).
        .map(|(number, f)| field(f, number, Label::Optional, Type::Double, None, true))
        .collect();
    let file_name = format!("{}.proto", schema.name.replace('.', "/"));
    let file = file_descriptor(&file_name, package, &[], message, fields);
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// A `FieldDescriptorProto`: name, number, label, type, the type name of a message field,
/// and (`json_name`) the name again as its `json_name`.
pub(crate) fn field(
    name: &str,
    number: i32,
    label: Label,
    ty: Type,
    type_name: Option<&str>,
    json_name: bool,
) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(number),
        label: Some(label.into()),
        r#type: Some(ty.into()),
        type_name: type_name.map(Into::into),
        json_name: json_name.then(|| name.into()),
        ..FieldDescriptorProto::default()
    }
}

/// A proto3 `FileDescriptorProto` named `name` (package omitted when empty) that imports
/// `deps` and holds the one message `message` with `fields`.
pub(crate) fn file_descriptor(
    name: &str,
    package: &str,
    deps: &[&str],
    message: &str,
    fields: Vec<FieldDescriptorProto>,
) -> FileDescriptorProto {
    FileDescriptorProto {
        name: Some(name.into()),
        package: (!package.is_empty()).then(|| package.into()),
        dependency: deps.iter().map(|d| (*d).into()).collect(),
        message_type: vec![DescriptorProto {
            name: Some(message.into()),
            field: fields,
            ..DescriptorProto::default()
        }],
        syntax: Some("proto3".into()),
        ..FileDescriptorProto::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema() -> FlatSchema {
        FlatSchema::new("flexarm.Loop", &["t", "y"]).expect("schema")
    }

    #[test]
    fn json_records_equal_the_value_path() {
        let s = schema();
        let enc = FlatEncoder::new(s.clone(), Encoding::Json);
        for values in [[0.005, 1.0], [-1.5e-12, 123_456.789], [0.0, -0.0]] {
            let fast = enc.encode(&values);
            let slow = serde_json::to_vec(&s.record(&values).expect("record")).expect("json");
            assert_eq!(
                String::from_utf8_lossy(&fast),
                String::from_utf8_lossy(&slow)
            );
        }
    }

    #[test]
    fn protobuf_records_are_tagged_doubles() {
        let enc = FlatEncoder::new(schema(), Encoding::Protobuf);
        let bytes = enc.encode(&[0.5, -2.0]);
        assert_eq!(bytes.len(), 18);
        assert_eq!(bytes[0], 0x09); // field 1, wire type 1 (64-bit)
        assert_eq!(&bytes[1..9], &0.5f64.to_le_bytes());
        assert_eq!(bytes[9], 0x11); // field 2, wire type 1
        assert_eq!(&bytes[10..18], &(-2.0f64).to_le_bytes());
        let ch = enc.channel("/loop");
        assert_eq!(
            (ch.schema_encoding, ch.message_encoding),
            ("protobuf", "protobuf")
        );
        // FileDescriptorSet { file: FileDescriptorProto { name: "flexarm/Loop.proto", … } }
        assert_eq!(ch.schema[0], 0x0a);
        let text = String::from_utf8_lossy(&ch.schema);
        assert!(text.contains("flexarm/Loop.proto") && text.contains("proto3"));
    }

    #[test]
    fn varints_are_little_endian_base_128() {
        let mut v = Vec::new();
        prost::encoding::encode_varint(300, &mut v);
        assert_eq!(v, [0xac, 0x02]);
    }
}
