#!/usr/bin/env python3
"""Independent check of an MCAP file written by `flexarm run` (PyPI `mcap` reader).

Usage: python3 .ci/check_mcap.py FILE [--expect-topic T ...] [--min-messages N]
       [--expect-metadata NAME ...] [--expect-attachment NAME ...]

Checks: CRCs valid (chunks, data section, summary, attachments), a summary with statistics,
every channel has a schema, `jsonschema`/`json` encodings, every message is JSON without NaN,
log times non-decreasing in file order, per-topic counts match the statistics, the expected
topics / metadata / attachments are present, at least N messages. Exits 1 with one line per
problem, 0 when all is well.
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--expect-topic", action="append", default=[], metavar="T")
    ap.add_argument("--expect-metadata", action="append", default=[], metavar="NAME")
    ap.add_argument("--expect-attachment", action="append", default=[], metavar="NAME")
    ap.add_argument("--min-messages", type=int, default=1, metavar="N")
    args = ap.parse_args()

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
            if schema.encoding != "jsonschema" or ch.message_encoding != "json":
                problems.append(
                    f"channel {ch.topic!r}: encodings {schema.encoding!r}/{ch.message_encoding!r},"
                    " expected 'jsonschema'/'json'"
                )
            try:
                json.loads(schema.data)
            except ValueError as e:
                problems.append(f"schema {schema.name!r} is not JSON: {e}")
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
                try:
                    value = json.loads(message.data, parse_constant=reject_constant)
                except ValueError as e:
                    problems.append(f"message #{n} on {channel.topic!r} is not valid JSON: {e}")
                    break
                if not no_nan(value):
                    problems.append(f"message #{n} on {channel.topic!r} holds null/NaN")
                    break
        except Exception as e:  # noqa: BLE001 - CRC or decoding error
            problems.append(f"reading messages failed: {e}")

        if n != stats.message_count:
            problems.append(f"read {n} messages, statistics say {stats.message_count}")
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
