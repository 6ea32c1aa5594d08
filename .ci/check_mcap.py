#!/usr/bin/env python3
"""Independent check of an MCAP file written by `flexarm run` (PyPI `mcap` reader).

Usage: python3 .ci/check_mcap.py FILE [--expect-topic T ...] [--min-messages N]
       [--expect-metadata NAME ...] [--expect-attachment NAME ...]
       [--foxglove-schemas DIR] [--expect-encoding json|protobuf]

Checks: CRCs valid (chunks, data section, summary, attachments), a summary with statistics,
every channel has a schema, `jsonschema`/`json` or `protobuf`/`protobuf` encodings, every JSON
message is JSON without NaN/null, every protobuf message decodes with its embedded descriptor
(PyPI mcap-protobuf-support) to finite numbers, log times non-decreasing in file order,
per-topic counts match the statistics, the expected topics / metadata / attachments are
present, at least N messages. With --foxglove-schemas DIR (the official JSON schemas of
@foxglove/schemas, `<Name>.json`): every `foxglove.<Name>` message validates against
DIR/<Name>.json (PyPI jsonschema), the FrameTransforms of each topic form a tree rooted at
`world` (one parent per frame, no cycle) and every SceneUpdate entity's frame is in a tree.
Exits 1 with one line per problem, 0 when all is well.
"""
import argparse
import json
import math
import sys

try:
    from mcap.reader import make_reader
except ImportError:  # pragma: no cover
    sys.exit("check_mcap: the PyPI package `mcap` is not installed (pip install mcap)")


def fail(problems):
    for p in problems:
        print(f"check_mcap: {p}", file=sys.stderr)
    sys.exit(1)


def no_nan(value):
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(no_nan(v) for v in value.values())
    if isinstance(value, list):
        return all(no_nan(v) for v in value)
    return value is not None


def reject_constant(name):
    raise ValueError(f"non-finite number {name}")


def counts_by_schema(summary, counts):
    out = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        if schema is not None:
            out[schema.name] = out.get(schema.name, 0) + counts.get(ch.topic, 0)
    return out


def decode_protobuf(decoders, schema, data):
    """The numeric fields of a protobuf message decoded with its embedded FileDescriptorSet
    (PyPI mcap-protobuf-support, as Foxglove's readers do), or an error string."""
    try:
        from mcap_protobuf.decoder import DecoderFactory
    except ImportError:  # pragma: no cover
        sys.exit("check_mcap: protobuf channels need PyPI `mcap-protobuf-support`")
    dec = decoders.get(schema.id)
    if dec is None:
        dec = DecoderFactory().decoder_for("protobuf", schema)
        if dec is None:
            return f"no protobuf decoder for schema {schema.name!r}"
        decoders[schema.id] = dec
    try:
        msg = dec(data)
    except Exception as e:  # noqa: BLE001 - any decoding error is a bad message
        return f"does not decode as {schema.name}: {e}"
    fields = msg.DESCRIPTOR.fields
    return [float(getattr(msg, f.name)) for f in fields]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--expect-topic", action="append", default=[], metavar="T")
    ap.add_argument("--expect-metadata", action="append", default=[], metavar="NAME")
    ap.add_argument("--expect-attachment", action="append", default=[], metavar="NAME")
    ap.add_argument("--min-messages", type=int, default=1, metavar="N")
    ap.add_argument("--foxglove-schemas", metavar="DIR")
    ap.add_argument("--expect-encoding", choices=["json", "protobuf"])
    args = ap.parse_args()

    validators = {}
    if args.foxglove_schemas:
        try:
            import jsonschema
        except ImportError:  # pragma: no cover
            sys.exit("check_mcap: --foxglove-schemas needs PyPI `jsonschema` (pip install jsonschema)")
        import os

        for name in os.listdir(args.foxglove_schemas):
            if name.endswith(".json"):
                with open(os.path.join(args.foxglove_schemas, name)) as sf:
                    schema_doc = json.load(sf)
                cls = jsonschema.validators.validator_for(schema_doc)
                cls.check_schema(schema_doc)
                validators["foxglove." + name[: -len(".json")]] = cls(schema_doc)
    decoders = {}
    parents = {}  # frame -> parent, over every FrameTransforms message
    entity_frames = set()
    schema_failures = {}

    problems = []
    try:
        f = open(args.file, "rb")
    except OSError as e:
        fail([f"{args.file}: {e}"])
    with f:
        try:
            reader = make_reader(f, validate_crcs=True)
            header = reader.get_header()
            summary = reader.get_summary()
        except Exception as e:  # noqa: BLE001 - any reader error is a bad file
            fail([f"{args.file}: cannot read the header/summary: {e}"])
        if summary is None or summary.statistics is None:
            fail([f"{args.file}: no summary section with statistics (file not finished?)"])
        if header.profile != "":
            problems.append(f"profile is {header.profile!r}, expected empty")
        stats = summary.statistics

        topics = {}
        for cid, ch in summary.channels.items():
            topics[ch.topic] = cid
            schema = summary.schemas.get(ch.schema_id)
            if schema is None:
                problems.append(f"channel {ch.topic!r} has no schema")
                continue
            pair = (schema.encoding, ch.message_encoding)
            if pair not in (("jsonschema", "json"), ("protobuf", "protobuf")):
                problems.append(
                    f"channel {ch.topic!r}: encodings {schema.encoding!r}/{ch.message_encoding!r},"
                    " expected 'jsonschema'/'json' or 'protobuf'/'protobuf'"
                )
            if schema.name.startswith("foxglove.") and pair != ("jsonschema", "json"):
                problems.append(f"channel {ch.topic!r}: Foxglove schema {schema.name!r} not JSON")
            if pair == ("jsonschema", "json"):
                try:
                    json.loads(schema.data)
                except ValueError as e:
                    problems.append(f"schema {schema.name!r} is not JSON: {e}")
            if schema.name.startswith("foxglove.") and validators and schema.name not in validators:
                problems.append(f"no official schema for {schema.name!r} in {args.foxglove_schemas}")
            if args.expect_encoding and ch.topic.startswith("/loop/"):
                if ch.message_encoding != args.expect_encoding:
                    problems.append(
                        f"channel {ch.topic!r}: encoding {ch.message_encoding!r},"
                        f" expected {args.expect_encoding!r}"
                    )
        for t in args.expect_topic:
            if t not in topics:
                problems.append(f"expected topic {t!r} missing (have: {sorted(topics)})")

        counts = {}
        last = None
        n = 0
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                n += 1
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if last is not None and message.log_time < last:
                    problems.append(
                        f"log time decreases in file order on {channel.topic!r}:"
                        f" {message.log_time} < {last} (message #{n})"
                    )
                    break
                last = message.log_time
                if channel.message_encoding == "protobuf":
                    decoded = decode_protobuf(decoders, schema, message.data)
                    if isinstance(decoded, str):
                        problems.append(f"message #{n} on {channel.topic!r}: {decoded}")
                        break
                    if not all(math.isfinite(v) for v in decoded):
                        problems.append(f"message #{n} on {channel.topic!r} holds NaN/inf")
                        break
                    continue
                try:
                    value = json.loads(message.data, parse_constant=reject_constant)
                except ValueError as e:
                    problems.append(f"message #{n} on {channel.topic!r} is not valid JSON: {e}")
                    break
                if not no_nan(value):
                    problems.append(f"message #{n} on {channel.topic!r} holds null/NaN")
                    break
                v = validators.get(schema.name)
                if v is not None:
                    errors = list(v.iter_errors(value))
                    if errors:
                        schema_failures[schema.name] = schema_failures.get(schema.name, 0) + 1
                        if schema_failures[schema.name] <= 3:
                            problems.append(
                                f"message #{n} on {channel.topic!r} fails the official"
                                f" {schema.name} schema: {errors[0].message}"
                                f" at {list(errors[0].absolute_path)}"
                            )
                if schema.name == "foxglove.FrameTransforms":
                    for tf in value.get("transforms", []):
                        child, parent = tf.get("child_frame_id"), tf.get("parent_frame_id")
                        if parents.setdefault(child, parent) != parent:
                            problems.append(
                                f"frame {child!r} has two parents: {parents[child]!r} and {parent!r}"
                            )
                elif schema.name == "foxglove.SceneUpdate":
                    entity_frames.update(e.get("frame_id") for e in value.get("entities", []))
        except Exception as e:  # noqa: BLE001 - CRC or decoding error
            problems.append(f"reading messages failed: {e}")

        if n != stats.message_count:
            problems.append(f"read {n} messages, statistics say {stats.message_count}")
        if validators:
            validated = {k: v for k, v in counts_by_schema(summary, counts).items() if k in validators}
            for name, count in sorted(validated.items()):
                print(
                    f"check_mcap: {count} {name} messages checked against the official schema,"
                    f" {schema_failures.get(name, 0)} failures"
                )
            for frame in sorted(parents):
                seen = [frame]
                while parents.get(seen[-1]) is not None and parents.get(seen[-1]) != "world":
                    seen.append(parents[seen[-1]])
                    if seen[-1] in seen[:-1] or len(seen) > len(parents) + 1:
                        problems.append(f"frame tree has a cycle through {frame!r}")
                        break
                    if seen[-1] not in parents:
                        problems.append(f"frame {frame!r} does not lead to 'world' (stops at {seen[-1]!r})")
                        break
            for frame in sorted(f for f in entity_frames if f not in parents and f != "world"):
                problems.append(f"SceneUpdate entity frame {frame!r} is not in any FrameTransforms tree")
        for cid, expected in stats.channel_message_counts.items():
            topic = summary.channels[cid].topic if cid in summary.channels else f"#{cid}"
            if counts.get(topic, 0) != expected:
                problems.append(
                    f"topic {topic!r}: read {counts.get(topic, 0)} messages, statistics say {expected}"
                )
        for t in args.expect_topic:
            if t in topics and counts.get(t, 0) == 0:
                problems.append(f"expected topic {t!r} has no messages")
        if n < args.min_messages:
            problems.append(f"{n} messages, expected at least {args.min_messages}")

        try:
            metadata = [m.name for m in reader.iter_metadata()]
            attachments = [a.name for a in reader.iter_attachments()]
        except Exception as e:  # noqa: BLE001 - CRC or decoding error
            fail(problems + [f"reading metadata/attachments failed: {e}"])
        if len(metadata) != stats.metadata_count:
            problems.append(f"{len(metadata)} metadata records, statistics say {stats.metadata_count}")
        if len(attachments) != stats.attachment_count:
            problems.append(
                f"{len(attachments)} attachments, statistics say {stats.attachment_count}"
            )
        for m in args.expect_metadata:
            if m not in metadata:
                problems.append(f"expected metadata {m!r} missing (have: {metadata})")
        for a in args.expect_attachment:
            if a not in attachments:
                problems.append(f"expected attachment {a!r} missing (have: {attachments})")

    if problems:
        fail(problems)
    print(
        f"check_mcap: {args.file}: ok, {n} messages on {len(topics)} channels,"
        f" {len(metadata)} metadata, {len(attachments)} attachments"
    )


if __name__ == "__main__":
    main()
