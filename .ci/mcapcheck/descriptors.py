"""The official .proto files, read by a small regex tokenizer and parser for the subset Foxglove
uses (syntax, package, import, option, message, enum, nested message/enum, fields with an optional
`repeated`/`optional` label; anything else, oneof, map, extensions, services, is an error, so that
a schema outside that subset is never compared half-way), and the comparison of an embedded
FileDescriptorSet with them (its structure, then field by field).
"""
import os
import re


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
