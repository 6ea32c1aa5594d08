//! Foxglove well-known schemas and the messages flexarm writes with them.
//!
//! [`FRAME_TRANSFORMS_SCHEMA`] and [`SCENE_UPDATE_SCHEMA`] are the JSON schemas of
//! `foxglove.FrameTransforms` and `foxglove.SceneUpdate` as published in the foxglove-sdk
//! repository (`schemas/jsonschema/`), kept as files beside this module (`schemas/*.json`,
//! descriptions shortened); register them under [`FRAME_TRANSFORMS`] and [`SCENE_UPDATE`].
//! [`frame_transforms`] and [`arm_scene_update`] build messages that conform to them.
//! With the protobuf log encoding the poses are `foxglove.FrameTransforms` in protobuf
//! instead ([`frame_transforms_protobuf_into`], schema [`frame_transforms_descriptor`]).

use serde_json::{Value, json};

mod proto;
pub use proto::{frame_transforms_descriptor, frame_transforms_protobuf_into};

/// Schema name of Foxglove's `FrameTransforms` message.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// Schema name of Foxglove's `SceneUpdate` message.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

/// `{sec, nsec}` of a nanosecond time (Foxglove `time`).
#[must_use]
pub fn timestamp(time_ns: u64) -> Value {
    json!({ "sec": time_ns / 1_000_000_000, "nsec": time_ns % 1_000_000_000 })
}

/// One child frame's pose in its parent: `(parent, child, [x, y, z] m, [qx, qy, qz, qw])`.
pub type FramePose<'a> = (&'a str, &'a str, [f64; 3], [f64; 4]);

/// A `foxglove.FrameTransforms` message with one transform per entry, all stamped `time_ns`.
#[must_use]
pub fn frame_transforms(time_ns: u64, poses: &[FramePose<'_>]) -> Value {
    let transforms: Vec<Value> = poses
        .iter()
        .map(|(parent, child, t, q)| {
            json!({
                "timestamp": timestamp(time_ns),
                "parent_frame_id": parent,
                "child_frame_id": child,
                "translation": { "x": t[0], "y": t[1], "z": t[2] },
                "rotation": { "x": q[0], "y": q[1], "z": q[2], "w": q[3] },
            })
        })
        .collect();
    json!({ "transforms": transforms })
}

/// [`frame_transforms`] serialised straight to JSON bytes (the same bytes as
/// `serde_json::to_vec(&frame_transforms(..))`, without building a JSON value: the pose
/// stream's hot path). Non-finite numbers must be excluded by the caller.
#[must_use]
pub fn frame_transforms_json(time_ns: u64, poses: &[FramePose<'_>]) -> Vec<u8> {
    let mut out = Vec::with_capacity(64 + 330 * poses.len());
    frame_transforms_json_into(&mut out, time_ns, poses);
    out
}

/// [`frame_transforms_json`] appending to `out` (the streaming hot path: no allocation).
pub fn frame_transforms_json_into(out: &mut Vec<u8>, time_ns: u64, poses: &[FramePose<'_>]) {
    use std::io::Write;
    let num = |out: &mut Vec<u8>, v: f64| {
        let _ = serde_json::to_writer(&mut *out, &v);
    };
    let text = |out: &mut Vec<u8>, v: &str| {
        let _ = serde_json::to_writer(&mut *out, v);
    };
    out.extend_from_slice(b"{\"transforms\":[");
    for (i, (parent, child, t, q)) in poses.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        // Keys in sorted order, as a serde_json map writes them.
        out.extend_from_slice(b"{\"child_frame_id\":");
        text(out, child);
        out.extend_from_slice(b",\"parent_frame_id\":");
        text(out, parent);
        out.extend_from_slice(b",\"rotation\":{\"w\":");
        num(out, q[3]);
        out.extend_from_slice(b",\"x\":");
        num(out, q[0]);
        out.extend_from_slice(b",\"y\":");
        num(out, q[1]);
        out.extend_from_slice(b",\"z\":");
        num(out, q[2]);
        let _ = write!(
            out,
            "}},\"timestamp\":{{\"nsec\":{},\"sec\":{}}},\"translation\":{{\"x\":",
            time_ns % 1_000_000_000,
            time_ns / 1_000_000_000
        );
        num(out, t[0]);
        out.extend_from_slice(b",\"y\":");
        num(out, t[1]);
        out.extend_from_slice(b",\"z\":");
        num(out, t[2]);
        out.extend_from_slice(b"}}");
    }
    out.extend_from_slice(b"]}");
}

/// One link drawn by [`arm_scene_update`]: `(frame_id, length_m, radius_m)`.
pub type LinkShape<'a> = (&'a str, f64, f64);

/// A `foxglove.SceneUpdate` drawing each link in its own frame (frame-locked, so it moves with
/// the frame's [`frame_transforms`]): the hub (first entry) as a cylinder about the frame's
/// z axis, every other link as a box of `length_m × 2 radius_m × 2 radius_m` extending along
/// the frame's +x axis from the joint at the frame origin.
#[must_use]
pub fn arm_scene_update(time_ns: u64, links: &[LinkShape<'_>]) -> Value {
    let entities: Vec<Value> = links
        .iter()
        .enumerate()
        .map(|(i, (frame_id, length_m, radius_m))| {
            let identity = json!({ "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 });
            let (cubes, cylinders) = if i == 0 {
                let cylinder = json!({
                    "pose": { "position": { "x": 0.0, "y": 0.0, "z": 0.0 }, "orientation": identity },
                    "size": { "x": 2.0 * radius_m, "y": 2.0 * radius_m, "z": *length_m },
                    "bottom_scale": 1.0,
                    "top_scale": 1.0,
                    "color": { "r": 0.3, "g": 0.3, "b": 0.35, "a": 1.0 },
                });
                (vec![], vec![cylinder])
            } else {
                let shade = if i % 2 == 0 { 0.55 } else { 0.8 };
                let cube = json!({
                    "pose": { "position": { "x": length_m / 2.0, "y": 0.0, "z": 0.0 }, "orientation": identity },
                    "size": { "x": *length_m, "y": 2.0 * radius_m, "z": 2.0 * radius_m },
                    "color": { "r": 0.95, "g": shade, "b": 0.1, "a": 1.0 },
                });
                (vec![cube], vec![])
            };
            json!({
                "timestamp": timestamp(time_ns),
                "frame_id": frame_id,
                "id": format!("link/{frame_id}"),
                "lifetime": { "sec": 0, "nsec": 0 },
                "frame_locked": true,
                "metadata": [],
                "arrows": [],
                "cubes": cubes,
                "spheres": [],
                "cylinders": cylinders,
                "lines": [],
                "triangles": [],
                "texts": [],
                "models": [],
            })
        })
        .collect();
    json!({ "deletions": [], "entities": entities })
}

// ---- Foxglove JSON schemas (field names and types as in foxglove-sdk schemas/jsonschema) ----

/// The JSON schema of `foxglove.SceneUpdate` (register it under [`SCENE_UPDATE`]).
pub const SCENE_UPDATE_SCHEMA: &str = include_str!("schemas/SceneUpdate.json");

/// The JSON schema of `foxglove.FrameTransforms` (register it under [`FRAME_TRANSFORMS`]).
pub const FRAME_TRANSFORMS_SCHEMA: &str = include_str!("schemas/FrameTransforms.json");

/// [`SCENE_UPDATE_SCHEMA`], as a function for callers that take one.
#[must_use]
pub fn scene_update_schema() -> &'static str {
    SCENE_UPDATE_SCHEMA
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A minimal JSON-schema checker (type, properties, required, items, oneOf const,
    /// additionalProperties false): enough to check our messages against our schemas.
    pub(crate) fn conforms(schema: &Value, value: &Value, path: &str) -> Result<(), String> {
        if let Some(one_of) = schema.get("oneOf").and_then(Value::as_array) {
            return if one_of.iter().any(|c| c.get("const") == Some(value)) {
                Ok(())
            } else {
                Err(format!("{path}: {value} matches no oneOf const"))
            };
        }
        let ty = schema.get("type").and_then(Value::as_str).unwrap_or("any");
        let ok = match ty {
            "object" => value.is_object(),
            "array" => value.is_array(),
            "number" => value.is_number(),
            "integer" => value.is_u64() || value.is_i64(),
            "string" => value.is_string(),
            "boolean" => value.is_boolean(),
            _ => true,
        };
        if !ok {
            return Err(format!("{path}: expected {ty}, got {value}"));
        }
        if let Some(req) = schema.get("required").and_then(Value::as_array) {
            for r in req {
                let key = r.as_str().unwrap_or_default();
                if value.get(key).is_none() {
                    return Err(format!("{path}: missing required `{key}`"));
                }
            }
        }
        if let (Some(props), Some(obj)) = (
            schema.get("properties").and_then(Value::as_object),
            value.as_object(),
        ) {
            for (k, v) in obj {
                match props.get(k) {
                    Some(p) => conforms(p, v, &format!("{path}.{k}"))?,
                    None if schema.get("additionalProperties") == Some(&json!(false)) => {
                        return Err(format!("{path}: unexpected `{k}`"));
                    }
                    None => return Err(format!("{path}: `{k}` is not in the official schema")),
                }
            }
        }
        if let (Some(items), Some(arr)) = (schema.get("items"), value.as_array()) {
            for (i, v) in arr.iter().enumerate() {
                conforms(items, v, &format!("{path}[{i}]"))?;
            }
        }
        Ok(())
    }

    #[test]
    fn frame_transforms_conform_to_their_schema() {
        let schema: Value = serde_json::from_str(FRAME_TRANSFORMS_SCHEMA).expect("json");
        let msg = frame_transforms(
            1_500_000_001,
            &[("world", "hub", [0.0, 0.0, 0.0], [0.0, 0.0, 0.38, 0.92])],
        );
        conforms(&schema, &msg, "").expect("conforms");
        assert_eq!(
            msg["transforms"][0]["timestamp"],
            json!({"sec": 1, "nsec": 500_000_001})
        );
        let bad = json!({"transforms": [{"parent_frame_id": "world"}]});
        assert!(conforms(&schema, &bad, "").is_err());
    }

    #[test]
    fn the_direct_frame_transforms_writer_equals_the_value_path() {
        let poses = [
            ("world", "a/hub", [0.0, 1.0, -0.5], [0.0, 0.0, 0.38, 0.92]),
            (
                "a/hub",
                "a/segment\"1",
                [1e-17, 2.5e300, 3.0],
                [0.1, -0.2, 0.3, 0.9],
            ),
        ];
        let fast = frame_transforms_json(12_345_678_901, &poses);
        let slow = serde_json::to_vec(&frame_transforms(12_345_678_901, &poses)).expect("json");
        assert_eq!(
            String::from_utf8_lossy(&fast),
            String::from_utf8_lossy(&slow)
        );
        assert_eq!(frame_transforms_json(0, &[]), br#"{"transforms":[]}"#);
    }

    #[test]
    fn scene_update_conforms_to_its_schema() {
        let schema: Value = serde_json::from_str(scene_update_schema()).expect("json");
        assert_eq!(schema["title"], SCENE_UPDATE);
        let msg = arm_scene_update(
            0,
            &[
                ("hub", 0.05, 0.08),
                ("link1", 0.5, 0.01),
                ("link2", 0.5, 0.01),
            ],
        );
        conforms(&schema, &msg, "").expect("conforms");
        let entities = msg["entities"].as_array().expect("entities");
        assert_eq!(entities.len(), 3);
        assert_eq!(entities[0]["cylinders"].as_array().map(Vec::len), Some(1));
        assert_eq!(entities[1]["cubes"][0]["size"]["x"], json!(0.5));
        assert_eq!(
            entities[1]["cubes"][0]["pose"]["position"]["x"],
            json!(0.25)
        );
        let mut bad = msg.clone();
        bad["entities"][0]["frame_locked"] = json!("yes");
        assert!(conforms(&schema, &bad, "").is_err());
    }
}
