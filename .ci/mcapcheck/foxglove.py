"""Foxglove messages: the official JSON schemas (PyPI jsonschema), the checks of every
FrameTransforms message and the frame tree they form."""
import json
import math
import os
import sys


def load_validators(schema_dir):
    try:
        import jsonschema
    except ImportError:  # pragma: no cover
        sys.exit("check_mcap: --foxglove-schemas needs PyPI `jsonschema` (pip install jsonschema)")
    validators = {}
    for name in os.listdir(schema_dir):
        if name.endswith(".json"):
            with open(os.path.join(schema_dir, name)) as sf:
                schema_doc = json.load(sf)
            cls = jsonschema.validators.validator_for(schema_doc)
            cls.check_schema(schema_doc)
            validators["foxglove." + name[: -len(".json")]] = cls(schema_doc)
    return validators


def frame_transform_checks(problems, topic, value, log_time, parents):
    for tf in value.get("transforms", []):
        if not isinstance(tf, dict):
            continue
        child, parent = tf.get("child_frame_id"), tf.get("parent_frame_id")
        if parents.setdefault(child, parent) != parent:
            problems.add(
                f"frame {child!r} has two parents: {parents[child]!r} and {parent!r}",
                (topic, "frame parent"),
            )
        ts = tf.get("timestamp")
        if isinstance(ts, dict) and all(isinstance(ts.get(k), int) for k in ("sec", "nsec")):
            t_ns = ts["sec"] * 1_000_000_000 + ts["nsec"]
            if t_ns != log_time:
                problems.add(
                    f"on {topic!r}: transform to {child!r} has timestamp {ts['sec']} s"
                    f" + {ts['nsec']} ns = {t_ns} ns, its message's log time is {log_time} ns",
                    (topic, "timestamp"),
                )
        q = tf.get("rotation")
        if isinstance(q, dict) and all(isinstance(q.get(k), (int, float)) for k in "xyzw"):
            norm = math.sqrt(sum(float(q[k]) ** 2 for k in "xyzw"))
            if not abs(norm - 1.0) <= 1e-6:
                problems.add(
                    f"on {topic!r} at {log_time} ns: rotation of {child!r} is not a unit quaternion"
                    f" (|q| = {norm:.9g})",
                    (topic, "rotation"),
                )


def frame_tree_checks(problems, parents, entity_frames):
    """The frames of all FrameTransforms (`parents`: frame -> parent) form trees rooted at
    `world` (no cycle) and every SceneUpdate entity frame is in one."""
    for frame in sorted(parents, key=str):
        seen = [frame]
        while parents.get(seen[-1]) is not None and parents.get(seen[-1]) != "world":
            seen.append(parents[seen[-1]])
            if seen[-1] in seen[:-1] or len(seen) > len(parents) + 1:
                problems.add(f"frame tree has a cycle through {frame!r}")
                break
            if seen[-1] not in parents:
                problems.add(f"frame {frame!r} does not lead to 'world' (stops at {seen[-1]!r})")
                break
    for frame in sorted(str(f) for f in entity_frames if f not in parents and f != "world"):
        problems.add(f"SceneUpdate entity frame {frame!r} is not in any FrameTransforms tree")
