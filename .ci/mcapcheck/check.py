"""The check of one MCAP file (`check`): framing and CRCs, summary and statistics, channels and
their encodings, every message decoded and checked, the official schemas."""
import json
import math
import os
import re

from mcap.reader import make_reader

from mcapcheck.crc import crc_problems
from mcapcheck.decode import decode_protobuf, proto_to_json, unknown_field_count
from mcapcheck.descriptors import descriptor_problems, structure_problems
from mcapcheck.foxglove import frame_transform_checks, frame_tree_checks, load_validators

MAX_PER_KIND = 3  # problems of one kind reported per topic; the rest are counted
# The channels the tool's encoding setting (`[log] encoding`, `--log-encoding`) governs: the loop
# signals, the identification samples and the poses. The others (`/arm/*/links` SceneUpdate,
# `/expectations`) are JSON in both.
ENCODED_AS_SET = re.compile(r"/loop/.+|/identification|/arm/.+/tf")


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



class Problems:
    """Problem lines, at most MAX_PER_KIND per (topic, kind); the rest are counted."""

    def __init__(self):
        self.lines = []
        self.extra = {}

    def add(self, line, key=None):
        if key is None:
            self.lines.append(line)
            return
        n = self.extra.get(key, 0) + 1
        self.extra[key] = n
        if n <= MAX_PER_KIND:
            self.lines.append(line)

    def all(self):
        more = [
            f"... and {n - MAX_PER_KIND} more {kind} problems on {topic!r}"
            for (topic, kind), n in sorted(self.extra.items())
            if n > MAX_PER_KIND
        ]
        return self.lines + more



def check(args):
    """(problems, info lines, ok line) for the file and options in `args`."""
    validators = load_validators(args.foxglove_schemas) if args.foxglove_schemas else {}
    proto_dir = os.path.join(args.foxglove_schemas, "proto") if args.foxglove_schemas else None
    decoders = {}
    parents = {}  # frame -> parent, over every FrameTransforms message
    entity_frames = set()
    validated, schema_failures = {}, {}
    info = []
    problems = Problems()
    try:
        f = open(args.file, "rb")
    except OSError as e:
        return [f"{args.file}: {e}"], info, None
    with f:
        found, crcs = crc_problems(f.read())
        f.seek(0)
        for p in found:
            problems.add(p)
        info.append(crcs)
        try:
            reader = make_reader(f, validate_crcs=True)
            header = reader.get_header()
            summary = reader.get_summary()
        except Exception as e:  # noqa: BLE001 - any reader error is a bad file
            line = f"{args.file}: cannot read the header/summary: {e}"
            return problems.all() + [line], info, None
        if summary is None or summary.statistics is None:
            line = f"{args.file}: no summary with statistics (file not finished?)"
            return problems.all() + [line], info, None
        if header.profile != "":
            problems.add(f"profile is {header.profile!r}, expected empty")
        stats = summary.statistics

        topics = {}
        pb_foxglove = {}  # schema id -> topics of protobuf Foxglove channels
        for cid, ch in summary.channels.items():
            topics[ch.topic] = cid
            schema = summary.schemas.get(ch.schema_id)
            if schema is None:
                problems.add(f"channel {ch.topic!r} has no schema")
                continue
            pair = (schema.encoding, ch.message_encoding)
            if pair not in (("jsonschema", "json"), ("protobuf", "protobuf")):
                problems.add(
                    f"channel {ch.topic!r}: encodings {schema.encoding!r}/{ch.message_encoding!r},"
                    " expected 'jsonschema'/'json' or 'protobuf'/'protobuf'"
                )
            if pair == ("jsonschema", "json"):
                try:
                    json.loads(schema.data)
                except ValueError as e:
                    problems.add(f"schema {schema.name!r} is not JSON: {e}")
            if pair == ("protobuf", "protobuf") and schema.name.startswith("foxglove."):
                pb_foxglove.setdefault(schema.id, []).append(ch.topic)
            if schema.name.startswith("foxglove.") and validators and schema.name not in validators:
                problems.add(f"no official schema for {schema.name!r} in {args.foxglove_schemas}")
            if args.expect_encoding:
                governed = ENCODED_AS_SET.fullmatch(ch.topic) is not None
                want = args.expect_encoding if governed else "json"
                if ch.message_encoding != want:
                    why = "" if governed else " (JSON in both encodings)"
                    problems.add(
                        f"channel {ch.topic!r}: encoding {ch.message_encoding!r},"
                        f" expected {want!r}{why}"
                    )
        for sid, sc in summary.schemas.items():
            if sc.encoding != "protobuf":
                continue
            from google.protobuf import descriptor_pb2

            try:
                fds = descriptor_pb2.FileDescriptorSet.FromString(sc.data)
            except Exception as e:  # noqa: BLE001 - any parse error is a bad schema
                problems.add(f"schema {sc.name!r}: data is not a FileDescriptorSet: {e}")
                continue
            if sid in pb_foxglove and proto_dir:
                chans = pb_foxglove[sid]
                more = f" (+{len(chans) - 1} more)" if len(chans) > 1 else ""
                where = f"channel {chans[0]!r}{more}, schema {sc.name}"
                found, n_msgs, n_fields = descriptor_problems(where, sc.name, fds, proto_dir)
                for p in found:
                    problems.add(p)
                if not found:
                    info.append(
                        f"the protobuf {sc.name} descriptor of {len(chans)} channels matches the"
                        f" official .proto files ({n_msgs} messages, {n_fields} fields)"
                    )
            else:
                # Other protobuf schemas (and Foxglove ones without --foxglove-schemas): the
                # structure of the set is still checked.
                for p in structure_problems(f"schema {sc.name!r}", fds):
                    problems.add(p)
        for t in args.expect_topic:
            if t not in topics:
                problems.add(f"expected topic {t!r} missing (have: {sorted(topics)})")

        counts = {}
        last = None
        n = 0
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                n += 1
                topic = channel.topic
                counts[topic] = counts.get(topic, 0) + 1
                if last is not None and message.log_time < last:
                    problems.add(
                        f"log time decreases in file order on {topic!r}:"
                        f" {message.log_time} < {last} (message #{n})",
                        (topic, "log time"),
                    )
                last = message.log_time
                if channel.message_encoding == "protobuf":
                    msg = decode_protobuf(decoders, schema, message.data)
                    if isinstance(msg, str):
                        problems.add(f"message #{n} on {topic!r}: {msg}", (topic, "decode"))
                        continue
                    unknown = unknown_field_count(msg)
                    if unknown:
                        problems.add(
                            f"message #{n} on {topic!r}: {unknown} fields the {schema.name}"
                            " descriptor does not define (field number or wire type differs)",
                            (topic, "unknown field"),
                        )
                    value = proto_to_json(msg)
                else:
                    try:
                        value = json.loads(message.data, parse_constant=reject_constant)
                    except ValueError as e:
                        problems.add(
                            f"message #{n} on {topic!r} is not valid JSON: {e}", (topic, "JSON")
                        )
                        continue
                if not no_nan(value):
                    problems.add(f"message #{n} on {topic!r} holds null/NaN/inf", (topic, "NaN"))
                    continue
                v = validators.get(schema.name)
                if v is not None:
                    key = (schema.name, channel.message_encoding)
                    validated[key] = validated.get(key, 0) + 1
                    errors = list(v.iter_errors(value))
                    if errors:
                        schema_failures[key] = schema_failures.get(key, 0) + 1
                        problems.add(
                            f"message #{n} on {topic!r} fails the official"
                            f" {schema.name} schema: {errors[0].message}"
                            f" at {list(errors[0].absolute_path)}",
                            (topic, "official schema"),
                        )
                if not isinstance(value, dict):
                    continue
                if schema.name == "foxglove.FrameTransforms":
                    frame_transform_checks(problems, topic, value, message.log_time, parents)
                elif schema.name == "foxglove.SceneUpdate":
                    entity_frames.update(
                        e.get("frame_id") for e in value.get("entities", []) if isinstance(e, dict)
                    )
        except Exception as e:  # noqa: BLE001 - CRC or decoding error
            problems.add(f"reading messages failed: {e}")

        if n != stats.message_count:
            problems.add(f"read {n} messages, statistics say {stats.message_count}")
        if validators:
            for (name, enc), count in sorted(validated.items()):
                info.append(
                    f"{count} {name} messages ({enc}) checked against the official schema,"
                    f" {schema_failures.get((name, enc), 0)} failures"
                )
            frame_tree_checks(problems, parents, entity_frames)
        for cid, expected in stats.channel_message_counts.items():
            topic = summary.channels[cid].topic if cid in summary.channels else f"#{cid}"
            if counts.get(topic, 0) != expected:
                problems.add(
                    f"topic {topic!r}: read {counts.get(topic, 0)} messages,"
                    f" statistics say {expected}"
                )
        for t in args.expect_topic:
            if t in topics and counts.get(t, 0) == 0:
                problems.add(f"expected topic {t!r} has no messages")
        if n < args.min_messages:
            problems.add(f"{n} messages, expected at least {args.min_messages}")

        try:
            metadata = [m.name for m in reader.iter_metadata()]
            attachments = [a.name for a in reader.iter_attachments()]
        except Exception as e:  # noqa: BLE001 - CRC or decoding error
            return problems.all() + [f"reading metadata/attachments failed: {e}"], info, None
        if len(metadata) != stats.metadata_count:
            problems.add(f"{len(metadata)} metadata records, statistics say {stats.metadata_count}")
        if len(attachments) != stats.attachment_count:
            problems.add(f"{len(attachments)} attachments, statistics say {stats.attachment_count}")
        for m in args.expect_metadata:
            if m not in metadata:
                problems.add(f"expected metadata {m!r} missing (have: {metadata})")
        for a in args.expect_attachment:
            if a not in attachments:
                problems.add(f"expected attachment {a!r} missing (have: {attachments})")

    ok = (
        f"{args.file}: ok, {n} messages on {len(topics)} channels,"
        f" {len(metadata)} metadata, {len(attachments)} attachments"
    )
    return problems.all(), info, ok
