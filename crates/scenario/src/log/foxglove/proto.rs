//! `foxglove.FrameTransforms` in protobuf: the message as Foxglove's official `.proto` files
//! define it (foxglove-sdk `schemas/proto/foxglove/`), with the schema as a binary
//! `FileDescriptorSet` that holds the message and everything it imports:
//!
//! ```text
//! google/protobuf/timestamp.proto  Timestamp      { int64 seconds = 1; int32 nanos = 2; }
//! foxglove/Vector3.proto           Vector3        { double x = 1; double y = 2; double z = 3; }
//! foxglove/Quaternion.proto        Quaternion     { double x = 1; … double w = 4; }
//! foxglove/FrameTransform.proto    FrameTransform { Timestamp timestamp = 1; string parent_frame_id = 2;
//!                                                   string child_frame_id = 3; Vector3 translation = 4;
//!                                                   Quaternion rotation = 5; }
//! foxglove/FrameTransforms.proto   FrameTransforms { repeated FrameTransform transforms = 1; }
//! ```
//!
//! Every field is written, zeros included (proto3 readers accept explicit defaults, and a
//! quaternion read with a missing `w` would be the zero quaternion). The same poses give the
//! same bytes. `.ci/check_mcap.py` decodes these messages with the embedded descriptor and
//! checks the descriptor against the official `.proto` files.

use super::FramePose;
use crate::log::encode::{DescriptorField, file_descriptor, len_delimited, varint, varint_field};

/// `FieldDescriptorProto.Type` and `.Label` values used here.
mod ty {
    pub(crate) use crate::log::encode::{LABEL_OPTIONAL as OPTIONAL, TYPE_DOUBLE as DOUBLE};
    pub const INT64: u64 = 3;
    pub const INT32: u64 = 5;
    pub const STRING: u64 = 9;
    pub const MESSAGE: u64 = 11;
    pub const REPEATED: u64 = 3;
}

fn file(
    name: &str,
    package: &str,
    deps: &[&str],
    message: &str,
    fields: &[DescriptorField<'_>],
) -> Vec<u8> {
    file_descriptor(name, package, deps, message, fields, false)
}

/// The binary `FileDescriptorSet` of `foxglove.FrameTransforms` (dependencies first).
#[must_use]
pub fn frame_transforms_descriptor() -> Vec<u8> {
    use ty::{DOUBLE, INT32, INT64, MESSAGE, OPTIONAL, REPEATED, STRING};
    let files = [
        file(
            "google/protobuf/timestamp.proto",
            "google.protobuf",
            &[],
            "Timestamp",
            &[
                ("seconds", 1, OPTIONAL, INT64, None),
                ("nanos", 2, OPTIONAL, INT32, None),
            ],
        ),
        file(
            "foxglove/Vector3.proto",
            "foxglove",
            &[],
            "Vector3",
            &[
                ("x", 1, OPTIONAL, DOUBLE, None),
                ("y", 2, OPTIONAL, DOUBLE, None),
                ("z", 3, OPTIONAL, DOUBLE, None),
            ],
        ),
        file(
            "foxglove/Quaternion.proto",
            "foxglove",
            &[],
            "Quaternion",
            &[
                ("x", 1, OPTIONAL, DOUBLE, None),
                ("y", 2, OPTIONAL, DOUBLE, None),
                ("z", 3, OPTIONAL, DOUBLE, None),
                ("w", 4, OPTIONAL, DOUBLE, None),
            ],
        ),
        file(
            "foxglove/FrameTransform.proto",
            "foxglove",
            &[
                "foxglove/Quaternion.proto",
                "foxglove/Vector3.proto",
                "google/protobuf/timestamp.proto",
            ],
            "FrameTransform",
            &[
                (
                    "timestamp",
                    1,
                    OPTIONAL,
                    MESSAGE,
                    Some(".google.protobuf.Timestamp"),
                ),
                ("parent_frame_id", 2, OPTIONAL, STRING, None),
                ("child_frame_id", 3, OPTIONAL, STRING, None),
                (
                    "translation",
                    4,
                    OPTIONAL,
                    MESSAGE,
                    Some(".foxglove.Vector3"),
                ),
                (
                    "rotation",
                    5,
                    OPTIONAL,
                    MESSAGE,
                    Some(".foxglove.Quaternion"),
                ),
            ],
        ),
        file(
            "foxglove/FrameTransforms.proto",
            "foxglove",
            &["foxglove/FrameTransform.proto"],
            "FrameTransforms",
            &[(
                "transforms",
                1,
                REPEATED,
                MESSAGE,
                Some(".foxglove.FrameTransform"),
            )],
        ),
    ];
    let mut set = Vec::new();
    for f in &files {
        len_delimited(&mut set, 1, f);
    }
    set
}

fn varint_len(mut v: u64) -> usize {
    let mut n = 1;
    while v >= 0x80 {
        v >>= 7;
        n += 1;
    }
    n
}

/// Length of a length-delimited field (tag, length, body) with a body of `len` bytes
/// (field numbers below 16: one tag byte).
fn field_len(len: usize) -> usize {
    1 + varint_len(len as u64) + len
}

fn doubles(out: &mut Vec<u8>, values: &[f64]) {
    for (i, v) in values.iter().enumerate() {
        out.push((((i as u8) + 1) << 3) | 1);
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// A `foxglove.FrameTransforms` message in protobuf, one transform per pose, all stamped
/// `time_ns`, appended to `out` (the pose stream's hot path: no allocation).
pub fn frame_transforms_protobuf_into(out: &mut Vec<u8>, time_ns: u64, poses: &[FramePose<'_>]) {
    let seconds = time_ns / 1_000_000_000;
    let nanos = time_ns % 1_000_000_000;
    let stamp_len = 1 + varint_len(seconds) + 1 + varint_len(nanos);
    for (parent, child, t, q) in poses {
        let body = field_len(stamp_len)
            + field_len(parent.len())
            + field_len(child.len())
            + field_len(27)
            + field_len(36);
        varint(out, (1 << 3) | 2);
        varint(out, body as u64);
        varint(out, (1 << 3) | 2);
        varint(out, stamp_len as u64);
        varint_field(out, 1, seconds);
        varint_field(out, 2, nanos);
        len_delimited(out, 2, parent.as_bytes());
        len_delimited(out, 3, child.as_bytes());
        varint(out, (4 << 3) | 2);
        varint(out, 27);
        doubles(out, t);
        varint(out, (5 << 3) | 2);
        varint(out, 36);
        doubles(out, q);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal protobuf wire reader: `(field, wire type, value)` where the value is the
    /// varint, the 8 bytes as a `u64`, or the byte range of a length-delimited field.
    fn fields(b: &[u8]) -> Vec<(u64, u8, u64, std::ops::Range<usize>)> {
        fn read_varint(b: &[u8], i: &mut usize) -> u64 {
            let (mut v, mut shift) = (0u64, 0);
            loop {
                let byte = b[*i];
                *i += 1;
                v |= u64::from(byte & 0x7f) << shift;
                if byte < 0x80 {
                    return v;
                }
                shift += 7;
            }
        }
        let mut out = Vec::new();
        let mut i = 0;
        while i < b.len() {
            let key = read_varint(b, &mut i);
            let (field, wire) = (key >> 3, (key & 7) as u8);
            match wire {
                0 => {
                    let v = read_varint(b, &mut i);
                    out.push((field, 0, v, 0..0));
                }
                1 => {
                    let mut a = [0u8; 8];
                    a.copy_from_slice(&b[i..i + 8]);
                    out.push((field, 1, u64::from_le_bytes(a), 0..0));
                    i += 8;
                }
                2 => {
                    let n = read_varint(b, &mut i) as usize;
                    out.push((field, 2, n as u64, i..i + n));
                    i += n;
                }
                w => panic!("unexpected wire type {w}"),
            }
        }
        assert_eq!(i, b.len(), "the message ends on a field boundary");
        out
    }

    #[test]
    fn transforms_decode_to_the_poses_with_every_field_written() {
        let poses = [
            ("world", "a/hub", [0.0, 1.0, -0.5], [0.0, 0.0, 0.38, 0.92]),
            (
                "a/hub",
                "a/segment1",
                [0.25, 0.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ),
        ];
        let mut b = Vec::new();
        frame_transforms_protobuf_into(&mut b, 12_345_678_901, &poses);
        let top = fields(&b);
        assert_eq!(top.len(), 2);
        for ((field, wire, _, range), (parent, child, t, q)) in top.iter().zip(&poses) {
            assert_eq!((*field, *wire), (1, 2));
            let tf = fields(&b[range.clone()]);
            let numbers: Vec<u64> = tf.iter().map(|f| f.0).collect();
            assert_eq!(numbers, [1, 2, 3, 4, 5]);
            let stamp = fields(&b[range.start..][tf[0].3.clone()]);
            assert_eq!((stamp[0].0, stamp[0].2), (1, 12));
            assert_eq!((stamp[1].0, stamp[1].2), (2, 345_678_901));
            let text = |r: &std::ops::Range<usize>| &b[range.start..][r.clone()];
            assert_eq!(text(&tf[1].3), parent.as_bytes());
            assert_eq!(text(&tf[2].3), child.as_bytes());
            let vals = |r: &std::ops::Range<usize>| -> Vec<f64> {
                fields(&b[range.start..][r.clone()])
                    .iter()
                    .map(|f| f64::from_bits(f.2))
                    .collect()
            };
            assert_eq!(vals(&tf[3].3), t.to_vec());
            assert_eq!(vals(&tf[4].3), q.to_vec());
        }
        let mut empty = Vec::new();
        frame_transforms_protobuf_into(&mut empty, 0, &[]);
        assert!(empty.is_empty());
    }

    #[test]
    fn the_descriptor_holds_the_five_files_dependencies_first() {
        let set = frame_transforms_descriptor();
        let files: Vec<String> = fields(&set)
            .iter()
            .map(|(n, _, _, r)| {
                assert_eq!(*n, 1);
                let name = &fields(&set[r.clone()])[0];
                String::from_utf8(set[r.clone()][name.3.clone()].to_vec()).expect("utf-8")
            })
            .collect();
        assert_eq!(
            files,
            [
                "google/protobuf/timestamp.proto",
                "foxglove/Vector3.proto",
                "foxglove/Quaternion.proto",
                "foxglove/FrameTransform.proto",
                "foxglove/FrameTransforms.proto",
            ]
        );
    }
}
