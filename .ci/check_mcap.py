#!/usr/bin/env python3
"""Independent check of an MCAP file written by `flexarm run` (PyPI `mcap` reader).

Usage: python3 .ci/check_mcap.py FILE [--expect-topic T ...] [--min-messages N]
       [--expect-metadata NAME ...] [--expect-attachment NAME ...]
       [--foxglove-schemas DIR] [--expect-encoding json|protobuf]
       python3 .ci/check_mcap.py --self-test GOOD_FILE [--foxglove-schemas DIR]

Checks on every file: the framing of the top-level records and every CRC the file carries, computed
here with zlib (each chunk's over its uncompressed records, each attachment's, the data section's
in DataEnd, the summary's in the Footer; a zero CRC is "not computed" and only counted), a summary
with statistics, every channel has a schema, `jsonschema`/`json` or `protobuf`/`protobuf`
encodings, log times non-decreasing in file order, per-topic counts match the statistics, the
expected topics / metadata / attachments are present, at least N messages, `--expect-encoding` for
the channels the tool's encoding setting governs (`/loop/*`, `/identification`, `/arm/*/tf`) and
JSON for the others. Every JSON message is JSON without NaN/null. Every protobuf schema is a
FileDescriptorSet whose files are unique and list their dependencies first; every protobuf message
decodes with its embedded descriptor (as PyPI mcap-protobuf-support and Foxglove do), leaves no
unknown fields, and is turned into the JSON shape of the same message by a converter driven by the
descriptor (field names as declared, repeated fields as lists, a sub-message only when present,
enums as numbers, bytes as base64, `google.protobuf.Timestamp`/`Duration` `seconds`/`nanos` as
`{"sec", "nsec"}`), whose numbers must all be finite. In every `foxglove.FrameTransforms` message
(either encoding) each transform's timestamp equals the message's log time, its rotation is a unit
quaternion (within 1e-6) and no frame has two parents.

With --foxglove-schemas DIR, every `foxglove.<Name>` message, JSON or protobuf (then in its JSON
shape), is validated against the official JSON schema DIR/<Name>.json (@foxglove/schemas, PyPI
jsonschema); for a protobuf `foxglove.<Name>` channel, DIR/proto/foxglove/<Name>.proto and the
files it imports (the official .proto files, read by a small regex parser) must define the same
messages and enums as the embedded FileDescriptorSet: same fields (name, number, type, label,
message/enum type name), same enum values, same file and syntax, one problem line per mismatch.
The frames of all FrameTransforms form trees rooted at `world` (no cycle) and every SceneUpdate
entity's frame is in one.
Exits 1 with one line per problem (at most 3 of a kind per topic, then a count), 0 when all is
well.

--self-test GOOD_FILE writes a shortened copy of GOOD_FILE (JSON or protobuf poses, checked with
that `--expect-encoding`) and broken variants of it (protobuf poses: descriptor field number / type
/ label / name / message type changed, a field or a dependency missing, dependencies out of order,
an unknown field; both: rotation missing, NaN, a frame off the tree, nanos out of range, a wrong
timestamp, a non-unit quaternion; the copy checked with the other `--expect-encoding`; protobuf
poses: a pose channel written as JSON) into a temporary folder, and flips one byte of GOOD_FILE's
own bytes in a chunk's records, in the attachment's data and in the summary (the CRC variants,
checked in memory by the CRC part of the check); it exits 1 unless the copy and GOOD_FILE's CRCs
pass and every variant is caught with the expected problems.
"""
import argparse
import base64
import json
import math
import os
import re
import struct
import sys
import tempfile
import zlib

try:
    from mcap.opcode import Opcode
    from mcap.reader import make_reader
except ImportError:  # pragma: no cover
    sys.exit("check_mcap: the PyPI package `mcap` is not installed (pip install mcap)")

MAX_PER_KIND = 3  # problems of one kind reported per topic; the rest are counted
TIME_TYPES = ("google.protobuf.Timestamp", "google.protobuf.Duration")
MAGIC = b"\x89MCAP0\r\n"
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


# ---------------------------------------------------------------------------------------------
# The official .proto files: a small regex tokenizer and parser for the subset Foxglove uses
# (syntax, package, import, option, message, enum, nested message/enum, fields with an optional
# `repeated`/`optional` label). Anything else (oneof, map, extensions, services) is an error, so
# that a schema outside that subset is never compared half-way.

SCALARS = {
    "double", "float", "int32", "int64", "uint32", "uint64", "sint32", "sint64", "fixed32",
    "fixed64", "sfixed32", "sfixed64", "bool", "string", "bytes",
}
TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"|\.?[A-Za-z_][\w.]*|-?\d+|[{}<>;=,\[\]()]|\S')
COMMENT = re.compile(r'"(?:[^"\\\n]|\\.)*"|//[^\n]*|/\*.*?\*/', re.S)


class ProtoError(Exception):
    pass


def proto_tokens(path):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    # Comments become blanks of the same length (newlines kept) so positions stay right.
    text = COMMENT.sub(
        lambda m: m.group(0) if m.group(0).startswith('"') else re.sub(r"[^\n]", " ", m.group(0)),
        text,
    )
    out = []
    for m in TOKEN.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        out.append((m.group(0), f"{path}:{line}"))
    return out


class ProtoParser:
    """One .proto file: `syntax`, `package`, `imports` and `types` {full name: definition}, a
    definition being {"kind": "message", "file", "scope", "fields": {name: (number, label, type)}}
    (label "" / "repeated" / "optional", type a scalar name or a type name as written) or
    {"kind": "enum", "file", "values": {name: number}}."""

    def __init__(self, path, name):
        self.toks = proto_tokens(path)
        self.i = 0
        self.path = path
        self.name = name
        self.syntax = "proto2"  # protoc's default when a file has no syntax statement
        self.package = ""
        self.imports = []
        self.types = {}
        self.parse_file()

    def peek(self):
        return self.toks[self.i][0] if self.i < len(self.toks) else None

    def where(self):
        return self.toks[min(self.i, len(self.toks) - 1)][1] if self.toks else self.path

    def take(self, expected=None):
        if self.i >= len(self.toks):
            raise ProtoError(f"{self.path}: unexpected end of file")
        tok = self.toks[self.i][0]
        if expected is not None and tok != expected:
            raise ProtoError(f"{self.where()}: expected {expected!r}, found {tok!r}")
        self.i += 1
        return tok

    def ident(self):
        tok = self.take()
        if not re.fullmatch(r"\.?[A-Za-z_][\w.]*", tok):
            raise ProtoError(f"{self.toks[self.i - 1][1]}: expected a name, found {tok!r}")
        return tok

    def skip_statement(self):
        while self.take() != ";":
            pass

    def parse_file(self):
        while self.peek() is not None:
            tok = self.take()
            if tok == "syntax":
                self.take("=")
                self.syntax = self.take().strip('"')
                self.take(";")
            elif tok == "package":
                self.package = self.ident()
                self.take(";")
            elif tok == "import":
                path = self.take()
                if path in ("public", "weak"):
                    path = self.take()
                self.imports.append(path.strip('"'))
                self.take(";")
            elif tok == "option":
                self.skip_statement()
            elif tok in ("message", "enum"):
                self.parse_type(tok, self.package)
            elif tok == ";":
                continue
            else:
                raise ProtoError(f"{self.toks[self.i - 1][1]}: unsupported top-level {tok!r}")

    def parse_type(self, kind, scope):
        name = self.ident()
        full = f"{scope}.{name}" if scope else name
        self.take("{")
        if kind == "enum":
            values = {}
            while self.peek() != "}":
                tok = self.take()
                if tok in ("option", "reserved"):
                    self.skip_statement()
                    continue
                if tok == ";":
                    continue
                self.take("=")
                values[tok] = int(self.take())
                if self.peek() == "[":
                    while self.take() != "]":
                        pass
                self.take(";")
            self.take("}")
            self.types[full] = {"kind": "enum", "file": self.name, "values": values}
            return
        fields = {}
        self.types[full] = {"kind": "message", "file": self.name, "scope": full, "fields": fields}
        while self.peek() != "}":
            tok = self.take()
            if tok in ("message", "enum"):
                self.parse_type(tok, full)
            elif tok in ("option", "reserved"):
                self.skip_statement()
            elif tok == ";":
                continue
            elif tok in ("oneof", "map", "extensions", "extend", "group"):
                at = self.toks[self.i - 1][1]
                raise ProtoError(f"{at}: {tok!r} is not supported by this parser")
            else:
                label = ""
                if tok in ("repeated", "optional", "required"):
                    label, tok = tok, self.ident()
                ftype = tok
                fname = self.ident()
                self.take("=")
                number = int(self.take())
                if self.peek() == "[":
                    while self.take() != "]":
                        pass
                self.take(";")
                if fname in fields:
                    raise ProtoError(f"{self.where()}: field {fname!r} declared twice in {full}")
                fields[fname] = (number, label, ftype)
        self.take("}")


def resolve(types, scope, name):
    """The full name a type reference `name` inside `scope` (a package or message full name)
    means, with protobuf's rule: innermost scope first; a leading dot is absolute."""
    if name.startswith("."):
        return name[1:] if name[1:] in types else None
    parts = scope.split(".") if scope else []
    for k in range(len(parts), -1, -1):
        candidate = ".".join(parts[:k] + [name])
        if candidate in types:
            return candidate
    return None


def message_model(defs, fields_of):
    """{full name: definition} from raw definitions `defs`: an enum as it is, a message as
    {"kind": "message", "file", "fields": {name: (number, label, type)}}, its fields the
    (name, (number, label, type)) pairs `fields_of(full name, definition)` yields."""
    model = {}
    for full, d in defs.items():
        if d["kind"] == "enum":
            model[full] = d
        else:
            model[full] = {"kind": "message", "file": d["file"], "fields": dict(fields_of(full, d))}
    return model


def official_model(proto_dir, root_file):
    """{full name: definition} of the official messages and enums in `root_file` (relative to
    proto_dir) and everything it imports, with type names resolved to full names, plus
    {file: syntax}. Field type: a scalar name, or ("message"|"enum", full name)."""
    parsed, todo = {}, [root_file]
    while todo:
        name = todo.pop()
        if name in parsed:
            continue
        path = os.path.join(proto_dir, name)
        if not os.path.isfile(path):
            raise ProtoError(f"{path}: no such file")
        p = ProtoParser(path, name)
        parsed[name] = p
        todo.extend(p.imports)
    types = {}
    for p in parsed.values():
        types.update(p.types)

    def fields_of(full, d):
        for fname, (number, label, ftype) in d["fields"].items():
            if ftype in SCALARS:
                yield fname, (number, label, ftype)
                continue
            target = resolve(types, d["scope"], ftype)
            if target is None:
                raise ProtoError(f"{d['file']}: {full}.{fname}: unknown type {ftype!r}")
            yield fname, (number, label, (types[target]["kind"], target))

    return message_model(types, fields_of), {n: p.syntax for n, p in parsed.items()}


def embedded_model(fds):
    """The same model as `official_model`, from a FileDescriptorSet."""
    from google.protobuf import descriptor_pb2

    fdp = descriptor_pb2.FieldDescriptorProto
    raw, syntaxes = {}, {}

    def walk(file, syntax, scope, messages, enums):
        for e in enums:
            raw[f"{scope}.{e.name}".lstrip(".")] = {
                "kind": "enum", "file": file, "values": {v.name: v.number for v in e.value},
            }
        for m in messages:
            full = f"{scope}.{m.name}".lstrip(".")
            raw[full] = {"kind": "message", "file": file, "syntax": syntax, "proto": m}
            walk(file, syntax, full, m.nested_type, m.enum_type)

    for f in fds.file:
        syntax = f.syntax or "proto2"
        syntaxes[f.name] = syntax
        walk(f.name, syntax, f.package, f.message_type, f.enum_type)

    def fields_of(full, d):
        for fld in d["proto"].field:
            if fld.label == fdp.LABEL_REPEATED:
                label = "repeated"
            elif fld.label == fdp.LABEL_REQUIRED:
                label = "required"
            elif d["syntax"] == "proto3" and not fld.proto3_optional:
                label = ""
            else:
                label = "optional"
            kind = fdp.Type.Name(fld.type)[len("TYPE_"):].lower() if fld.type else None
            if fld.type_name or kind in ("message", "enum", "group", None):
                target = resolve(raw, full, fld.type_name) if fld.type_name else None
                found = raw[target]["kind"] if target else None
                t = (kind or found or "unset", target or fld.type_name or "(none)")
            else:
                t = kind
            yield fld.name, (fld.number, label, t)

    return message_model(raw, fields_of), syntaxes


def structure_problems(where, fds):
    """Problems of a FileDescriptorSet's structure: files named twice, a dependency missing or
    listed after the file that imports it."""
    problems = []
    names = [f.name for f in fds.file]
    for n in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"{where}: the FileDescriptorSet holds {names.count(n)} files named {n!r}")
    for i, f in enumerate(fds.file):
        for dep in f.dependency:
            if dep not in names:
                problems.append(
                    f"{where}: {f.name} imports {dep}, which the FileDescriptorSet lacks"
                )
            elif names.index(dep) > i:
                problems.append(f"{where}: {f.name} comes before its dependency {dep}")
    return problems


def show_type(t):
    return t if isinstance(t, str) else f"{t[0]} {t[1]}"


def descriptor_problems(where, root, fds, proto_dir):
    """Problems of an embedded FileDescriptorSet against the official .proto files: first its
    structure (unique files, dependencies present and first), then every message and enum
    reachable from `root` compared field by field. Returns (problems, messages, fields)."""
    problems = structure_problems(where, fds)
    short = root[len("foxglove."):]
    root_file = f"foxglove/{short}.proto"
    try:
        official, official_syntax = official_model(proto_dir, root_file)
    except ProtoError as e:
        return problems + [f"{where}: official schema: {e}"], 0, 0
    embedded, embedded_syntax = embedded_model(fds)
    if root not in official:
        return problems + [f"{where}: {root_file} does not define {root}"], 0, 0
    seen, todo, n_fields = [], [root], 0
    while todo:
        name = todo.pop(0)
        if name in seen:
            continue
        seen.append(name)
        want = official[name]
        if want["kind"] == "message":
            todo.extend(t[1] for (_, _, t) in want["fields"].values() if not isinstance(t, str))
        have = embedded.get(name)
        if have is None:
            problems.append(
                f"{where}: {want['kind']} {name} is not defined in the FileDescriptorSet"
            )
            continue
        if have["kind"] != want["kind"]:
            problems.append(f"{where}: {name} is a {have['kind']}, official: a {want['kind']}")
            continue
        if have["file"] != want["file"]:
            problems.append(
                f"{where}: {name} is defined in {have['file']}, official: {want['file']}"
            )
        got_syntax, want_syntax = embedded_syntax.get(have["file"]), official_syntax[want["file"]]
        if got_syntax != want_syntax:
            problems.append(
                f"{where}: {have['file']} (defining {name}) has syntax {got_syntax!r},"
                f" official: {want_syntax!r}"
            )
        if want["kind"] == "enum":
            for v, num in want["values"].items():
                if v not in have["values"]:
                    problems.append(f"{where}: enum {name}: value {v} = {num} missing")
                elif have["values"][v] != num:
                    problems.append(
                        f"{where}: enum {name}: value {v} = {have['values'][v]}, official {num}"
                    )
            for v, num in have["values"].items():
                if v not in want["values"]:
                    problems.append(
                        f"{where}: enum {name}: value {v} = {num} is not in the official schema"
                    )
            continue
        for fname, (number, label, t) in want["fields"].items():
            n_fields += 1
            got = have["fields"].get(fname)
            field = f"{where}: message {name}, field {fname!r}"
            if got is None:
                decl = f"{label + ' ' if label else ''}{show_type(t)} = {number}"
                problems.append(f"{field}: missing (official: {decl})")
                continue
            if got[0] != number:
                problems.append(f"{field}: number {got[0]}, official {number}")
            if got[1] != label:
                problems.append(
                    f"{field}: label {got[1] or 'singular'!r}, official {label or 'singular'!r}"
                )
            if got[2] != t:
                problems.append(f"{field}: type {show_type(got[2])}, official {show_type(t)}")
        for fname, (number, _, t) in have["fields"].items():
            if fname not in want["fields"]:
                problems.append(
                    f"{where}: message {name}, field {fname!r} ({show_type(t)} = {number})"
                    " is not in the official schema"
                )
    return problems, len(seen), n_fields


# ---------------------------------------------------------------------------------------------
# Decoding protobuf messages and turning them into their JSON shape.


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


# ---------------------------------------------------------------------------------------------
# CRCs, computed here with zlib from the file's bytes (the PyPI reader, seeking, checks only the
# chunks'; it skips the attachments' and never reads the summary's).


def top_records(data):
    """(opcode, offset, body) of each top-level record of an MCAP file's bytes, in file order,
    up to and including the footer. Raises ValueError when the framing is broken."""
    if data[:8] != MAGIC or data[-8:] != MAGIC:
        raise ValueError("the file does not start and end with the MCAP magic")
    off, end = len(MAGIC), len(data) - len(MAGIC)
    while off < end:
        if off + 9 > end:
            raise ValueError(f"a record header at byte {off} runs into the closing magic")
        opcode, length = struct.unpack_from("<BQ", data, off)
        if off + 9 + length > end:
            raise ValueError(f"record 0x{opcode:02x} at byte {off} runs past the end")
        yield opcode, off, data[off + 9 : off + 9 + length]
        if opcode == Opcode.FOOTER:
            if off + 9 + length != end:
                raise ValueError(f"{end - off - 9 - length} bytes after the footer")
            return
        off += 9 + length
    raise ValueError("no footer")


def chunk_layout(body):
    """(compression, uncompressed size, uncompressed CRC, offset of the records in the body,
    their length) of a Chunk record's body."""
    size, crc, n = struct.unpack_from("<QII", body, 16)
    compression = bytes(body[32 : 32 + n]).decode()
    (length,) = struct.unpack_from("<Q", body, 32 + n)
    return compression, size, crc, 40 + n, length


def attachment_data_offset(body):
    """The offset of an Attachment record's data in its body (after log and create time, name,
    media type and data length)."""
    off = 16
    for _ in range(2):
        (n,) = struct.unpack_from("<I", body, off)
        off += 4 + n
    return off + 8


def uncompressed(compression, data, size):
    if compression == "":
        return bytes(data)
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(bytes(data))
    raise ValueError(f"unknown compression {compression!r}")


def crc_problems(data):
    """(problems, what was checked) for every CRC an MCAP file's bytes carry (MCAP spec): each
    chunk's (crc32 of its uncompressed records), each attachment's (of its fields before the
    CRC), the data section's in DataEnd (of every byte before the DataEnd record) and the
    summary's in the Footer (of the bytes from the summary's start through the footer's
    summary_offset_start field). A zero CRC means "not computed" and is counted, not checked."""
    problems, checked, zero = [], {}, {}
    view = memoryview(data)

    def compare(kind, what, stored, computed):
        if stored == 0:
            zero[kind] = zero.get(kind, 0) + 1
            return
        got = computed()
        if got != stored:
            problems.append(f"CRC: {what}: computed {got:#010x}, the file says {stored:#010x}")
        else:
            checked[kind] = checked.get(kind, 0) + 1

    try:
        for opcode, off, body in top_records(view):
            if opcode == Opcode.CHUNK:
                compression, size, crc, start, length = chunk_layout(body)
                try:
                    records = uncompressed(compression, body[start : start + length], size)
                except Exception as e:  # noqa: BLE001 - any decompression error is a bad chunk
                    problems.append(f"CRC: chunk at byte {off}: its records do not decompress: {e}")
                    continue
                if len(records) != size:
                    problems.append(
                        f"CRC: chunk at byte {off}: {len(records)} uncompressed bytes,"
                        f" the chunk says {size}"
                    )
                compare("chunks", f"chunk at byte {off}", crc, lambda: zlib.crc32(records))
            elif opcode == Opcode.ATTACHMENT:
                (crc,) = struct.unpack_from("<I", body, len(body) - 4)
                compare("attachments", f"attachment at byte {off}", crc,
                        lambda: zlib.crc32(body[:-4]))
            elif opcode == Opcode.DATA_END:
                (crc,) = struct.unpack_from("<I", body)
                compare("data section", f"data section (bytes 0..{off})", crc,
                        lambda: zlib.crc32(view[:off]))
            elif opcode == Opcode.FOOTER:
                summary_start, _, crc = struct.unpack_from("<QQI", body)
                start = summary_start or off
                if not 0 < start <= off:
                    problems.append(f"CRC: the footer's summary start {summary_start} is outside"
                                    f" 1..{off}")
                    continue
                compare("summary", f"summary (bytes {start}..{off + 25}, through the footer)",
                        crc, lambda: zlib.crc32(view[start : off + 25]))
    except (ValueError, struct.error) as e:
        problems.append(f"CRC: cannot walk the records: {e}")
    done = ", ".join(f"{kind} {n}" for kind, n in checked.items()) or "none"
    unset = ", ".join(f"{kind} {n}" for kind, n in zero.items())
    return problems, f"CRCs checked: {done}" + (f"; zero (not computed): {unset}" if unset else "")


# ---------------------------------------------------------------------------------------------
# The check.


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
            for frame in sorted(parents, key=str):
                seen = [frame]
                while parents.get(seen[-1]) is not None and parents.get(seen[-1]) != "world":
                    seen.append(parents[seen[-1]])
                    if seen[-1] in seen[:-1] or len(seen) > len(parents) + 1:
                        problems.add(f"frame tree has a cycle through {frame!r}")
                        break
                    if seen[-1] not in parents:
                        problems.add(
                            f"frame {frame!r} does not lead to 'world' (stops at {seen[-1]!r})"
                        )
                        break
            for frame in sorted(str(f) for f in entity_frames if f not in parents and f != "world"):
                problems.add(
                    f"SceneUpdate entity frame {frame!r} is not in any FrameTransforms tree"
                )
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


# ---------------------------------------------------------------------------------------------
# The self-test: broken variants of a good file must be caught.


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
    here = os.path.dirname(os.path.abspath(__file__))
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--expect-topic", action="append", default=[], metavar="T")
    ap.add_argument("--expect-metadata", action="append", default=[], metavar="NAME")
    ap.add_argument("--expect-attachment", action="append", default=[], metavar="NAME")
    ap.add_argument("--min-messages", type=int, default=1, metavar="N")
    ap.add_argument("--foxglove-schemas", metavar="DIR")
    ap.add_argument("--expect-encoding", choices=["json", "protobuf"])
    ap.add_argument("--self-test", action="store_true",
                    help="break copies of FILE (a good file) and check that each is caught")
    args = ap.parse_args()
    if args.self_test:
        failures = self_test(args)
        for p in failures:
            print(f"check_mcap: {p}", file=sys.stderr)
        if failures:
            sys.exit(1)
        print("check_mcap: self-test passed")
        return
    problems, info, ok = check(args)
    for line in info:
        print(f"check_mcap: {line}")
    if problems:
        for p in problems:
            print(f"check_mcap: {p}", file=sys.stderr)
        sys.exit(1)
    print(f"check_mcap: {ok}")


if __name__ == "__main__":
    main()
