"""Decoding protobuf messages and turning them into their JSON shape."""
import base64
import sys

TIME_TYPES = ("google.protobuf.Timestamp", "google.protobuf.Duration")


def protobuf_decoder(decoders, schema):
    """A decoder for `schema` (PyPI mcap-protobuf-support, as Foxglove's readers do), cached per
    schema id, or an error string."""
    try:
        from mcap_protobuf.decoder import DecoderFactory
    except ImportError:  # pragma: no cover
        sys.exit("check_mcap: protobuf channels need PyPI `mcap-protobuf-support`")
    dec = decoders.get(schema.id)
    if dec is None:
        try:
            dec = DecoderFactory().decoder_for("protobuf", schema)
        except Exception as e:  # noqa: BLE001 - a bad descriptor is a bad schema
            dec = f"the FileDescriptorSet of {schema.name!r} does not load: {e}"
        if dec is None:
            dec = f"no protobuf decoder for schema {schema.name!r}"
        decoders[schema.id] = dec
    return dec


def decode_protobuf(decoders, schema, data):
    """The message decoded with its embedded FileDescriptorSet, or an error string."""
    dec = protobuf_decoder(decoders, schema)
    if isinstance(dec, str):
        return dec
    try:
        return dec(data)
    except Exception as e:  # noqa: BLE001 - any decoding error is a bad message
        return f"does not decode as {schema.name}: {e}"


def is_repeated(fd):
    rep = getattr(fd, "is_repeated", None)
    return rep if rep is not None else fd.label == fd.LABEL_REPEATED


def json_value(fd, v):
    if fd.type == fd.TYPE_MESSAGE:
        if fd.message_type.full_name in TIME_TYPES:
            return {"sec": v.seconds, "nsec": v.nanos}
        return proto_to_json(v)
    if fd.type == fd.TYPE_BYTES:
        return base64.b64encode(v).decode("ascii")
    if fd.type in (fd.TYPE_DOUBLE, fd.TYPE_FLOAT):
        return float(v)
    return v  # int (enums as numbers, as in the Foxglove JSON schemas), bool, str


def proto_to_json(msg):
    """The JSON shape of a decoded protobuf message, driven by its descriptor: every scalar field
    (proto3: absent = its default), repeated fields as lists, a sub-message only when present."""
    out = {}
    for fd in msg.DESCRIPTOR.fields:
        v = getattr(msg, fd.name)
        if is_repeated(fd):
            out[fd.name] = [json_value(fd, x) for x in v]
        elif fd.type == fd.TYPE_MESSAGE and not msg.HasField(fd.name):
            continue
        else:
            out[fd.name] = json_value(fd, v)
    return out


def json_to_proto(value, msg):
    """The inverse of proto_to_json, into `msg` (for the self-test's broken variants)."""
    for key, v in value.items():
        fd = msg.DESCRIPTOR.fields_by_name[key]
        if fd.type == fd.TYPE_MESSAGE:
            subs = [getattr(msg, key).add() for _ in v] if is_repeated(fd) else [getattr(msg, key)]
            for sub, item in zip(subs, v if is_repeated(fd) else [v]):
                sub.SetInParent()
                if fd.message_type.full_name in TIME_TYPES:
                    sub.seconds, sub.nanos = item["sec"], item["nsec"]
                else:
                    json_to_proto(item, sub)
        elif fd.type == fd.TYPE_BYTES:
            setattr(msg, key, base64.b64decode(v))
        elif is_repeated(fd):
            getattr(msg, key).extend(v)
        else:
            setattr(msg, key, v)
    return msg


def unknown_field_count(msg):
    """Fields the data holds that the descriptor does not define (a number or wire type that
    differs between writer and descriptor), in the message and its sub-messages."""
    try:
        from google.protobuf import unknown_fields

        n = len(unknown_fields.UnknownFieldSet(msg))
    except ImportError:  # pragma: no cover - protobuf < 4.22
        n = len(msg.UnknownFields())
    for fd in msg.DESCRIPTOR.fields:
        if fd.type != fd.TYPE_MESSAGE:
            continue
        if is_repeated(fd):
            n += sum(unknown_field_count(x) for x in getattr(msg, fd.name))
        elif msg.HasField(fd.name):
            n += unknown_field_count(getattr(msg, fd.name))
    return n
