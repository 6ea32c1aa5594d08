"""The self-test: broken variants of a good file must be caught."""
import argparse
import json
import os
import struct
import tempfile

from mcap.opcode import Opcode
from mcap.reader import make_reader

from mcapcheck.check import check
from mcapcheck.crc import attachment_data_offset, chunk_layout, crc_problems, top_records
from mcapcheck.decode import decode_protobuf, json_to_proto, proto_to_json


def shortened(src, keep_per_topic):
    """The records of `src` with only the first `keep_per_topic` messages of each topic."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        kept, messages = {}, []
        for sc, ch, m in reader.iter_messages(log_time_order=False):
            if kept.get(ch.id, 0) < keep_per_topic:
                kept[ch.id] = kept.get(ch.id, 0) + 1
                messages.append((sc, ch, m))
        return {
            "profile": reader.get_header().profile,
            "schemas": summary.schemas,
            "channels": summary.channels,
            "messages": messages,
            "metadata": list(reader.iter_metadata()),
            "attachments": list(reader.iter_attachments()),
        }


def rewrite(records, dst, schema_data=None, mutate=None, as_json=None):
    """Write `records` (from `shortened`) to `dst`, schema data replaced by `schema_data(schema)`
    when it returns bytes, and message data by `mutate(schema, channel, message)` when it
    returns bytes. With `as_json` = (topic, JSON schema bytes), that protobuf channel is written
    as JSON: its schema (same name) as `jsonschema`, its messages in their JSON shape."""
    from mcap.writer import Writer

    json_topic, json_schema = as_json or (None, None)
    decoders = {}
    with open(dst, "wb") as out:
        w = Writer(out)
        w.start(profile=records["profile"], library="check_mcap self-test")
        sids, cids = {}, {}
        for sid, sc in sorted(records["schemas"].items()):
            data = schema_data(sc) if schema_data else None
            data = data if data is not None else sc.data
            sids[sid] = w.register_schema(sc.name, sc.encoding, data)
        for cid, ch in sorted(records["channels"].items()):
            if ch.topic == json_topic:
                name = records["schemas"][ch.schema_id].name
                sid = w.register_schema(name, "jsonschema", json_schema)
                cids[cid] = w.register_channel(ch.topic, "json", sid, ch.metadata)
                continue
            cids[cid] = w.register_channel(
                ch.topic, ch.message_encoding, sids[ch.schema_id], ch.metadata
            )
        for sc, ch, m in records["messages"]:
            data = mutate(sc, ch, m) if mutate else None
            data = data if data is not None else m.data
            if ch.topic == json_topic:
                data = json.dumps(proto_to_json(decode_protobuf(decoders, sc, data))).encode()
            w.add_message(cids[ch.id], m.log_time, data, m.publish_time, m.sequence)
        for md in records["metadata"]:
            w.add_metadata(md.name, md.metadata)
        for a in records["attachments"]:
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        w.finish()


def fds_edit(edit):
    """A schema_data function applying `edit(fds)` to the FrameTransforms descriptor."""
    from google.protobuf import descriptor_pb2

    def schema_data(sc):
        if sc.name != "foxglove.FrameTransforms" or sc.encoding != "protobuf":
            return None
        fds = descriptor_pb2.FileDescriptorSet.FromString(sc.data)
        edit(fds)
        return fds.SerializeToString()

    return schema_data


def find_field(fds, message, field):
    for fl in fds.file:
        for m in fl.message_type:
            if f"{fl.package}.{m.name}" == message:
                for fld in m.field:
                    if fld.name == field:
                        return fld
    raise KeyError(f"{message}.{field}")


def tf_edit(topic, edit, raw=None):
    """A mutate function applying `edit(value)` to the JSON shape of every message on `topic`
    (re-encoded in the message's own encoding), or `raw(data)` to its bytes."""
    decoders = {}

    def mutate(sc, ch, m):
        if ch.topic != topic:
            return None
        if raw is not None:
            return raw(m.data)
        if ch.message_encoding == "json":
            value = json.loads(m.data)
            edit(value)
            return json.dumps(value).encode()
        msg = decode_protobuf(decoders, sc, m.data)
        value = proto_to_json(msg)
        edit(value)
        return json_to_proto(value, type(msg)()).SerializeToString()

    return mutate


def flip_offsets(data):
    """{part: offset of a byte to flip} in an MCAP file's bytes: the middle of the first chunk's
    (possibly compressed) records, the middle of the first attachment's data and the first byte
    of the summary's Statistics record (its message count)."""
    at = {}
    for opcode, off, body in top_records(memoryview(data)):
        if opcode == Opcode.CHUNK and "chunk" not in at:
            _, _, _, start, length = chunk_layout(body)
            if length:
                at["chunk"] = off + 9 + start + length // 2
        elif opcode == Opcode.ATTACHMENT and "attachment" not in at:
            start = attachment_data_offset(body)
            (length,) = struct.unpack_from("<Q", body, start - 8)
            if length:
                at["attachment"] = off + 9 + start + length // 2
        elif opcode == Opcode.STATISTICS:
            at["summary"] = off + 9
    return at


def self_test(args):
    from google.protobuf import descriptor_pb2

    fdp = descriptor_pb2.FieldDescriptorProto
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # .ci
    schema_dir = args.foxglove_schemas or os.path.join(here, "foxglove-schemas")
    with open(args.file, "rb") as f:
        summary = make_reader(f).get_summary()
    tf_topics = sorted(
        ch.topic for ch in summary.channels.values()
        if summary.schemas[ch.schema_id].name == "foxglove.FrameTransforms"
    )
    if not tf_topics:
        return [f"{args.file}: no foxglove.FrameTransforms channel to break"]
    topic = tf_topics[0]
    topics = {ch.topic for ch in summary.channels.values()}
    pb = summary.schemas[summary.channels[
        next(c for c, ch in summary.channels.items() if ch.topic == topic)
    ].schema_id].encoding == "protobuf"

    def set_attr(message, field, **kw):
        def edit(fds):
            fld = find_field(fds, message, field)
            for k, v in kw.items():
                setattr(fld, k, v)
        return edit

    def each_tf(fn):
        return lambda value: [fn(tf) for tf in value["transforms"]]

    def drop_field(message, field):
        def edit(fds):
            fld = find_field(fds, message, field)
            for fl in fds.file:
                for m in fl.message_type:
                    if fld in m.field:
                        m.field.remove(fld)
                        return
        return edit

    def drop_file(name):
        def edit(fds):
            keep = [fl for fl in fds.file if fl.name != name]
            del fds.file[:]
            fds.file.extend(keep)
        return edit

    def reverse(fds):
        files = list(fds.file)[::-1]
        del fds.file[:]
        fds.file.extend(files)

    cases = []  # (name, expected problem substring, schema_data, mutate)
    if pb:
        cases += [
            ("descriptor field number differs", "field 'rotation': number 6, official 5",
             fds_edit(set_attr("foxglove.FrameTransform", "rotation", number=6)), None),
            ("descriptor field type differs", "field 'x': type float, official double",
             fds_edit(set_attr("foxglove.Vector3", "x", type=fdp.TYPE_FLOAT)), None),
            ("descriptor label differs",
             "field 'transforms': label 'singular', official 'repeated'",
             fds_edit(set_attr("foxglove.FrameTransforms", "transforms",
                               label=fdp.LABEL_OPTIONAL)), None),
            ("descriptor field missing", "field 'w': missing (official: double = 4)",
             fds_edit(drop_field("foxglove.Quaternion", "w")), None),
            ("descriptor field renamed", "field 'sec' (int64 = 1) is not in the official schema",
             fds_edit(set_attr("google.protobuf.Timestamp", "seconds", name="sec")), None),
            ("descriptor message type differs",
             "field 'translation': type message foxglove.Quaternion,"
             " official message foxglove.Vector3",
             fds_edit(set_attr("foxglove.FrameTransform", "translation",
                               type_name=".foxglove.Quaternion")), None),
            ("descriptor dependency missing",
             "imports foxglove/Vector3.proto, which the FileDescriptorSet lacks",
             fds_edit(drop_file("foxglove/Vector3.proto")), None),
            ("descriptor dependencies not first", "comes before its dependency",
             fds_edit(reverse), None),
            ("unknown field in a message",
             "fields the foxglove.FrameTransforms descriptor does not define",
             None, tf_edit(topic, None, raw=lambda d: d + b"\x78\x01")),  # field 15, varint 1
        ]
    cases += [
        ("rotation missing", "'rotation' is a required property",
         None, tf_edit(topic, each_tf(lambda tf: tf.pop("rotation")))),
        ("NaN in a translation", "NaN",
         None, tf_edit(topic, each_tf(lambda tf: tf["translation"].update(x=float("nan"))))),
        ("frame off the tree", "does not lead to 'world' (stops at 'base')",
         None, tf_edit(topic, each_tf(lambda tf: tf.update(parent_frame_id="base")
                                      if tf["parent_frame_id"] == "world" else None))),
        ("nanos out of range", "is greater than the maximum of 999999999",
         None, tf_edit(topic, each_tf(lambda tf: tf["timestamp"].update(nsec=1_000_000_000)))),
        ("timestamp not the log time", "its message's log time is",
         None, tf_edit(topic, each_tf(lambda tf: tf["timestamp"].update(
             sec=tf["timestamp"]["sec"] + 1)))),
        ("rotation not a unit quaternion", "is not a unit quaternion",
         None, tf_edit(topic, each_tf(lambda tf: tf["rotation"].update(w=0.5)))),
    ]
    records = shortened(args.file, 40)

    def rewritten(schema_data=None, mutate=None, as_json=None, **options):
        """The problems `check` (with these `options`) finds in the shortened copy rewritten
        with these changes."""
        def problems(path):
            rewrite(records, path, schema_data, mutate, as_json)
            found, _, _ = check(argparse.Namespace(**{**vars(base), "file": path, **options}))
            os.remove(path)
            return found
        return problems

    cases = [(name, (expected,), rewritten(schema_data, mutate))
             for name, expected, schema_data, mutate in cases]
    # The encoding setting governs the poses and the identification samples too, not only the
    # loop signals.
    own, other = ("protobuf", "json") if pb else ("json", "protobuf")
    cases.append((
        f"--expect-encoding {other} on a {own} log",
        tuple(f"channel {t!r}: encoding {own!r}, expected {other!r}"
              for t in (topic, "/identification") if t in topics),
        rewritten(expect_encoding=other),
    ))
    if pb:
        with open(os.path.join(schema_dir, "FrameTransforms.json"), "rb") as sf:
            tf_schema = sf.read()
        cases.append((
            "a pose channel written as JSON in a protobuf log",
            (f"channel {topic!r}: encoding 'json', expected 'protobuf'",),
            rewritten(as_json=(topic, tf_schema)),
        ))
    # The CRCs, in flexarm's own bytes.
    with open(args.file, "rb") as f:
        original = f.read()
    try:
        flips = flip_offsets(original)
    except (ValueError, struct.error) as e:
        return [f"self-test: {args.file}: {e}"]

    def flipped(part):
        """The CRC problems in flexarm's own bytes (not a rewritten copy) with one byte flipped,
        from the part of `check` that reads the CRCs (in memory: the whole check of a full-size
        file takes seconds, and a flipped chunk stops the PyPI reader anyway)."""
        def problems(_):
            data = bytearray(original)
            data[flips[part]] ^= 0x01
            return crc_problems(bytes(data))[0]
        return problems

    failures = [f"self-test: {args.file} has no {part} to flip a byte in"
                for part in ("chunk", "attachment", "summary") if part not in flips]
    crc_cases = [
        ("a byte flipped in a chunk's records", ("CRC: chunk at byte", "CRC: data section"),
         "chunk"),
        ("a byte flipped in the attachment's data",
         ("CRC: attachment at byte", "CRC: data section"), "attachment"),
        ("a byte flipped in the summary (the statistics' message count)", ("CRC: summary",),
         "summary"),
    ]
    cases += [(name, expected, flipped(part)) for name, expected, part in crc_cases
              if part in flips]
    with tempfile.TemporaryDirectory(prefix="check_mcap-") as tmp:
        good = os.path.join(tmp, "good.mcap")
        rewrite(records, good)
        base = argparse.Namespace(
            file=good, expect_topic=[], expect_metadata=[], expect_attachment=[], min_messages=1,
            foxglove_schemas=schema_dir, expect_encoding=own,
        )
        found, _, _ = check(base)
        if found:
            failures.append(f"self-test: the shortened good copy fails: {found}")
        else:
            poses = "protobuf" if pb else "JSON"
            print(f"check_mcap: self-test: shortened copy of {args.file} ({poses} poses) passes")
        found, crcs = crc_problems(original)
        if found:
            failures.append(f"self-test: {args.file} itself fails the CRC check: {found}")
        else:
            print(f"check_mcap: self-test: {args.file} itself (before a byte is flipped): {crcs}")
        for i, (name, expected, problems) in enumerate(cases):
            found = problems(os.path.join(tmp, f"bad{i}.mcap"))
            hits = [next((p for p in found if e in p), None) for e in expected]
            if all(hits):
                shown = " | ".join(hits)
                print(f"check_mcap: self-test: {name}: caught ({len(found)} problems): {shown}")
            else:
                missing = [e for e, h in zip(expected, hits) if h is None]
                failures.append(
                    f"self-test: {name}: expected problems with {missing!r}, got {found}"
                )
    return failures
