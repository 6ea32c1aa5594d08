#!/usr/bin/env python3
"""Checks that a Foxglove layout (docs/foxglove-layout.json) is in the shape Foxglove's "Import
layout" takes (configById, layout tree whose leaves are configured panels) and that every topic
it names exists in an MCAP log written by `flexarm run` (with the field it plots).

Usage: python3 .ci/check_layout.py LAYOUT.json FILE.mcap
"""
import json
import sys

from mcap.reader import make_reader


def leaves(node):
    if isinstance(node, str):
        yield node
    else:
        yield from leaves(node["first"])
        yield from leaves(node["second"])


def main():
    layout_path, mcap_path = sys.argv[1], sys.argv[2]
    with open(layout_path) as f:
        layout = json.load(f)
    problems = []
    for key in ("configById", "layout", "globalVariables", "userNodes"):
        if key not in layout:
            problems.append(f"layout has no {key!r}")
    panels = set(leaves(layout["layout"]))
    for p in panels:
        if p not in layout["configById"]:
            problems.append(f"panel {p!r} in the tree has no config")
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {ch.topic: ch for ch in summary.channels.values()}
        first = {}
        for _, channel, message in reader.iter_messages():
            if channel.topic not in first and channel.message_encoding == "json":
                first[channel.topic] = json.loads(message.data)
    kinds = {p.split("!")[0] for p in panels}
    for need in ("Plot", "3D", "Table"):
        if need not in kinds:
            problems.append(f"no {need} panel")
    for pid, cfg in layout["configById"].items():
        for path in cfg.get("paths", []):
            topic, _, field = path["value"].partition(".")
            if topic not in topics:
                problems.append(f"{pid}: topic {topic!r} is not in the log")
            elif topic in first and field not in first[topic]:
                problems.append(f"{pid}: {topic!r} has no field {field!r}")
        for topic in cfg.get("topics", {}):
            if topic not in topics:
                problems.append(f"{pid}: topic {topic!r} is not in the log")
        if "topicPath" in cfg:
            topic = cfg["topicPath"].split(".")[0]
            if topic not in topics:
                problems.append(f"{pid}: topic {topic!r} is not in the log")
    if problems:
        for p in problems:
            print(f"check_layout: {p}", file=sys.stderr)
        sys.exit(1)
    print(f"check_layout: {layout_path}: ok, {len(panels)} panels, topics found in {mcap_path}")


if __name__ == "__main__":
    main()
