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
//! The descriptors are `prost-types` messages and the message is written with `prost`'s
//! field encoders, every field written, zeros included (proto3 readers accept explicit
//! defaults, and a quaternion read with a missing `w` would be the zero quaternion). The same
//! poses give the same bytes. `.ci/check_mcap.py` decodes these messages with the embedded
//! descriptor and checks the descriptor against the official `.proto` files.

use prost::Message as _;
use prost::encoding::{self, WireType, encode_key, encode_varint, encoded_len_varint, key_len};
use prost_types::FileDescriptorSet;
use prost_types::field_descriptor_proto::{Label, Type};

use super::FramePose;
use crate::encode::{field, file_descriptor};

/// The binary `FileDescriptorSet` of `foxglove.FrameTransforms` (dependencies first).
#[must_use]
pub fn frame_transforms_descriptor() -> Vec<u8> {
    use Label::{Optional, Repeated};
    use Type::{Double, Int32, Int64, Message, String};
    let f = |name, number, label, ty, type_name| field(name, number, label, ty, type_name, false);
    let file = [
        file_descriptor(
            "google/protobuf/timestamp.proto",
            "google.protobuf",
            &[],
            "Timestamp",
            vec![
                f("seconds", 1, Optional, Int64, None),
                f("nanos", 2, Optional, Int32, None),
            ],
        ),
        file_descriptor(
            "foxglove/Vector3.proto",
            "foxglove",
            &[],
            "Vector3",
            vec![
                f("x", 1, Optional, Double, None),
                f("y", 2, Optional, Double, None),
                f("z", 3, Optional, Double, None),
            ],
        ),
        file_descriptor(
            "foxglove/Quaternion.proto",
            "foxglove",
            &[],
            "Quaternion",
            vec![
                f("x", 1, Optional, Double, None),
                f("y", 2, Optional, Double, None),
                f("z", 3, Optional, Double, None),
                f("w", 4, Optional, Double, None),
            ],
        ),
        file_descriptor(
            "foxglove/FrameTransform.proto",
            "foxglove",
            &[
                "foxglove/Quaternion.proto",
                "foxglove/Vector3.proto",
                "google/protobuf/timestamp.proto",
            ],
            "FrameTransform",
            vec![
                f(
                    "timestamp",
                    1,
                    Optional,
                    Message,
                    Some(".google.protobuf.Timestamp"),
                ),
                f("parent_frame_id", 2, Optional, String, None),
                f("child_frame_id", 3, Optional, String, None),
                f(
                    "translation",
                    4,
                    Optional,
                    Message,
                    Some(".foxglove.Vector3"),
                ),
                f(
                    "rotation",
                    5,
                    Optional,
                    Message,
                    Some(".foxglove.Quaternion"),
                ),
            ],
        ),
        file_descriptor(
            "foxglove/FrameTransforms.proto",
            "foxglove",
            &["foxglove/FrameTransform.proto"],
            "FrameTransforms",
            vec![f(
                "transforms",
                1,
                Repeated,
                Message,
                Some(".foxglove.FrameTransform"),
            )],
        ),
    ];
    FileDescriptorSet { file: file.into() }.encode_to_vec()
}

/// Encoded length of a length-delimited field `tag` whose contents are `len` bytes.
fn delimited_len(tag: u32, len: usize) -> usize {
    key_len(tag) + encoded_len_varint(len as u64) + len
}

/// The key and length of a length-delimited field `tag` (its `len` bytes follow).
fn delimited(out: &mut Vec<u8>, tag: u32, len: usize) {
    encode_key(tag, WireType::LengthDelimited, out);
    encode_varint(len as u64, out);
}

/// `x = 1, y = 2, …` as `double` fields, every one written (zeros included).
fn doubles(out: &mut Vec<u8>, values: &[f64]) {
    for (tag, v) in (1u32..).zip(values) {
        encoding::double::encode(tag, v, out);
    }
}

/// A `foxglove.FrameTransforms` message in protobuf, one transform per pose, all stamped
/// `time_ns`, appended to `out` (the pose stream's hot path: no allocation).
pub fn frame_transforms_protobuf_into(out: &mut Vec<u8>, time_ns: u64, poses: &[FramePose<'_>]) {
    // A u64 of nanoseconds has at most 1.8e10 seconds: always an i64.
    let seconds = i64::try_from(time_ns / 1_000_000_000).unwrap_or(i64::MAX);
    let nanos = i32::try_from(time_ns % 1_000_000_000).unwrap_or(0);
    let stamp_len =
        encoding::int64::encoded_len(1, &seconds) + encoding::int32::encoded_len(2, &nanos);
    let vector_len = 3 * encoding::double::encoded_len(1, &0.0);
    let quaternion_len = 4 * encoding::double::encoded_len(1, &0.0);
    for (parent, child, t, q) in poses {
        let body = delimited_len(1, stamp_len)
            + delimited_len(2, parent.len())
            + delimited_len(3, child.len())
            + delimited_len(4, vector_len)
            + delimited_len(5, quaternion_len);
        delimited(out, 1, body);
        delimited(out, 1, stamp_len);
        encoding::int64::encode(1, &seconds, out);
        encoding::int32::encode(2, &nanos, out);
        delimited(out, 2, parent.len());
        out.extend_from_slice(parent.as_bytes());
        delimited(out, 3, child.len());
        out.extend_from_slice(child.as_bytes());
        delimited(out, 4, vector_len);
        doubles(out, t);
        delimited(out, 5, quaternion_len);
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
