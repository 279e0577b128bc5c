#!/usr/bin/env python3
# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Do two runs' bags carry the same messages? Field by field, floats bit for bit.

    ./run.sh python bench/compare_bags.py RUN_A RUN_B [--skip /diagnostics]

RUN_A and RUN_B are ``experiment --output`` directories (their ``bags/<case>``) or bag
directories. Each topic's messages, in their order, are decoded with rclpy and compared
field by field (a float by its bits, so NaN equals NaN); the serialized bytes are not
compared, because rmw leaves its alignment padding uninitialised. Skipped: ``/diagnostics``
(a wall-clock timer) and ``/clock`` messages at time 0 (the start-up's polls). Exit status
1 when a topic differs.
"""
from __future__ import annotations

import argparse
import array
import struct
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def canonical(value: Any) -> Any:
    """Return ``value`` as nested tuples and bytes: equal exactly when bit for bit equal."""
    if isinstance(value, float):
        return struct.pack("<d", value)
    if isinstance(value, (bytes, bytearray, memoryview)):
        return bytes(value)
    if isinstance(value, array.array):
        return value.typecode, value.tobytes()
    if hasattr(value, "tobytes"):  # numpy
        return str(value.dtype), value.tobytes()
    if isinstance(value, (list, tuple)):
        return tuple(canonical(v) for v in value)
    if hasattr(value, "get_fields_and_field_types"):
        return tuple((name, canonical(getattr(value, name)))
                     for name in value.get_fields_and_field_types())
    return value


def topic_messages(bag: Path, skip: set[str]) -> dict[str, list]:
    """Return each topic's messages of ``bag``, canonical, in the bag's order."""
    import importlib

    from rclpy.serialization import deserialize_message

    from visionpf_ros.recording.bag_reader import read_bag_raw

    types: dict[str, Any] = {}
    out: dict[str, list] = {}
    for m in read_bag_raw(bag):
        if m.topic in skip:
            continue
        if m.type_name not in types:
            package, _msg, name = m.type_name.split("/")  # e.g. sensor_msgs/msg/Image
            types[m.type_name] = getattr(importlib.import_module(f"{package}.msg"), name)
        msg = deserialize_message(m.data, types[m.type_name])
        if m.topic == "/clock" and msg.clock.sec == 0 and msg.clock.nanosec == 0:
            continue
        out.setdefault(m.topic, []).append(canonical(msg))
    return out


def bags_of(run: Path) -> dict[str, Path]:
    """Return {case: bag dir} of an experiment output, or {name: run} for one bag."""
    if (run / "bags").is_dir():
        return {p.name: p for p in sorted((run / "bags").iterdir()) if p.is_dir()}
    return {run.name: run}


def main() -> int:
    """Compare the bags of two runs; print each topic's verdict."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_a", type=Path)
    parser.add_argument("run_b", type=Path)
    parser.add_argument("--skip", nargs="*", default=["/diagnostics"])
    opts = parser.parse_args()
    a, b = bags_of(opts.run_a), bags_of(opts.run_b)
    failed = False
    for case in sorted(set(a) | set(b)):
        if case not in a or case not in b:
            print(f"{case}: only in one run")
            failed = True
            continue
        ma, mb = topic_messages(a[case], set(opts.skip)), topic_messages(b[case], set(opts.skip))
        for topic in sorted(set(ma) | set(mb)):
            la, lb = ma.get(topic, []), mb.get(topic, [])
            first = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), None)
            if first is None and len(la) == len(lb):
                print(f"{case} {topic}: {len(la)} messages, the same")
                continue
            failed = True
            where = f"first difference at message {first}" if first is not None else "counts"
            print(f"{case} {topic}: DIFFERENT ({len(la)} / {len(lb)} messages; {where})")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
