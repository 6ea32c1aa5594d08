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

The code is in the package .ci/mcapcheck/ next to this entry point: check.py (the check of one
file), crc.py (the record walk and the CRCs), descriptors.py (the .proto parser and the descriptor
comparison), decode.py (protobuf decoding, the JSON shape), foxglove.py (the official JSON schemas,
FrameTransforms checks, the frame tree), selftest.py (--self-test).
"""
import argparse
import os
import sys

try:
    from mcap.opcode import Opcode  # noqa: F401 - the package's modules need PyPI mcap
    from mcap.reader import make_reader  # noqa: F401
except ImportError:  # pragma: no cover
    sys.exit("check_mcap: the PyPI package `mcap` is not installed (pip install mcap)")

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

# The check's main pieces, importable from here too (`from check_mcap import check, ...`).
from mcapcheck.check import Problems, check  # noqa: E402
from mcapcheck.crc import crc_problems, top_records  # noqa: E402
from mcapcheck.decode import decode_protobuf, proto_to_json  # noqa: E402
from mcapcheck.descriptors import descriptor_problems  # noqa: E402
from mcapcheck.foxglove import load_validators  # noqa: E402
from mcapcheck.selftest import self_test  # noqa: E402

__all__ = [
    "Problems", "check", "crc_problems", "decode_protobuf", "descriptor_problems",
    "load_validators", "main", "proto_to_json", "self_test", "top_records",
]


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
