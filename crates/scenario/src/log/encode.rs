//! Encodings of the flat numeric records (loop signals, identification samples): protobuf
//! (`protobuf`, the default: a binary `FileDescriptorSet` with one message of `double`
//! fields, which Foxglove decodes natively) or JSON (`jsonschema`/`json`).
//! See the performance section of [`crate::log`] for the comparison.

use super::flat::FlatSchema;
use super::sink::ChannelSpec;
use crate::scene::SignalEncoding;

/// A [`FlatSchema`] with its encoding: builds the channel and encodes records fast (no
/// intermediate JSON value). Values must be finite (the caller guarantees it: kept samples
/// are finite by the closed loop's divergence convention).
#[derive(Debug, Clone)]
pub struct FlatEncoder {
    schema: FlatSchema,
    encoding: SignalEncoding,
    /// JSON: `{"t":`, `,"r":`, … ; protobuf: the tag bytes of each field.
    prefixes: Vec<Vec<u8>>,
}

impl FlatEncoder {
    /// An encoder for `schema` in `encoding`.
    #[must_use]
    pub fn new(schema: FlatSchema, encoding: SignalEncoding) -> Self {
        let prefixes = schema
            .fields
            .iter()
            .enumerate()
            .map(|(i, f)| match encoding {
                SignalEncoding::Json => {
                    let sep = if i == 0 { "{" } else { "," };
                    let key = serde_json::to_string(f).unwrap_or_else(|_| format!("\"{f}\""));
                    format!("{sep}{key}:").into_bytes()
                }
                SignalEncoding::Protobuf => {
                    let mut tag = Vec::new();
                    varint(&mut tag, ((i as u64 + 1) << 3) | 1);
                    tag
                }
            })
            .collect();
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
            SignalEncoding::Json => {
                ChannelSpec::json(topic, &self.schema.name, &self.schema.json_schema())
            }
            SignalEncoding::Protobuf => {
                ChannelSpec::protobuf(topic, &self.schema.name, &file_descriptor_set(&self.schema))
            }
        }
    }

    /// One record (`values` in the schema's field order; extra values are ignored, missing
    /// ones left out).
    #[must_use]
    pub fn encode(&self, values: &[f64]) -> Vec<u8> {
        let mut out = Vec::with_capacity(match self.encoding {
            SignalEncoding::Json => 24 * values.len() + 2,
            SignalEncoding::Protobuf => 10 * values.len(),
        });
        self.encode_into(values, &mut out);
        out
    }

    /// [`encode`](Self::encode) appending to `out` (the streaming hot path: no allocation).
    pub fn encode_into(&self, values: &[f64], out: &mut Vec<u8>) {
        for (prefix, v) in self.prefixes.iter().zip(values) {
            out.extend_from_slice(prefix);
            match self.encoding {
                SignalEncoding::Json => {
                    // serde_json's float format (ryu), as the JSON value path writes it.
                    let _ = serde_json::to_writer(&mut *out, v);
                }
                SignalEncoding::Protobuf => out.extend_from_slice(&v.to_le_bytes()),
            }
        }
        if self.encoding == SignalEncoding::Json {
            out.push(b'}');
        }
    }
}

pub(crate) fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

pub(crate) fn len_delimited(out: &mut Vec<u8>, field: u64, bytes: &[u8]) {
    varint(out, (field << 3) | 2);
    varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

pub(crate) fn varint_field(out: &mut Vec<u8>, field: u64, v: u64) {
    varint(out, field << 3);
    varint(out, v);
}

/// The binary `google.protobuf.FileDescriptorSet` of one proto3 message named after the
/// schema (`a.b.C`: package `a.b`, message `C`) whose fields are `double`s numbered from 1.
#[must_use]
pub fn file_descriptor_set(schema: &FlatSchema) -> Vec<u8> {
    let (package, message) = schema
        .name
        .rsplit_once('.')
        .unwrap_or(("", schema.name.as_str()));
    let fields: Vec<DescriptorField<'_>> = (1..)
        .zip(&schema.fields)
        .map(|(number, f)| (f.as_str(), number, LABEL_OPTIONAL, TYPE_DOUBLE, None))
        .collect();
    let file_name = format!("{}.proto", schema.name.replace('.', "/"));
    // json_name kept as written (the JSON log's keys).
    let file = file_descriptor(&file_name, package, &[], message, &fields, true);
    let mut set = Vec::new();
    len_delimited(&mut set, 1, &file);
    set
}

/// `FieldDescriptorProto.Label` `LABEL_OPTIONAL`.
pub(crate) const LABEL_OPTIONAL: u64 = 1;
/// `FieldDescriptorProto.Type` `TYPE_DOUBLE`.
pub(crate) const TYPE_DOUBLE: u64 = 1;

/// One field of a message descriptor: name, number, label, type, type name (message fields).
pub(crate) type DescriptorField<'a> = (&'a str, u64, u64, u64, Option<&'a str>);

/// A proto3 `FileDescriptorProto` named `name` (package omitted when empty) that imports
/// `deps` and holds the one message `message` with `fields`; `json_names` also writes each
/// field's `json_name` as its name.
pub(crate) fn file_descriptor(
    name: &str,
    package: &str,
    deps: &[&str],
    message: &str,
    fields: &[DescriptorField<'_>],
    json_names: bool,
) -> Vec<u8> {
    let mut descriptor = Vec::new(); // DescriptorProto
    len_delimited(&mut descriptor, 1, message.as_bytes());
    for (fname, number, label, ty, type_name) in fields {
        let mut field = Vec::new(); // FieldDescriptorProto
        len_delimited(&mut field, 1, fname.as_bytes());
        varint_field(&mut field, 3, *number);
        varint_field(&mut field, 4, *label);
        varint_field(&mut field, 5, *ty);
        if let Some(t) = type_name {
            len_delimited(&mut field, 6, t.as_bytes());
        }
        if json_names {
            len_delimited(&mut field, 10, fname.as_bytes());
        }
        len_delimited(&mut descriptor, 2, &field);
    }
    let mut out = Vec::new(); // FileDescriptorProto
    len_delimited(&mut out, 1, name.as_bytes());
    if !package.is_empty() {
        len_delimited(&mut out, 2, package.as_bytes());
    }
    for d in deps {
        len_delimited(&mut out, 3, d.as_bytes());
    }
    len_delimited(&mut out, 4, &descriptor);
    len_delimited(&mut out, 12, b"proto3");
    out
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
        let enc = FlatEncoder::new(s.clone(), SignalEncoding::Json);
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
        let enc = FlatEncoder::new(schema(), SignalEncoding::Protobuf);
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
        varint(&mut v, 300);
        assert_eq!(v, [0xac, 0x02]);
    }
}
