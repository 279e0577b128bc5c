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
Time this tree's tape finder side by side with another tree's, in one process.

    .venv/bin/python bench/bench_tape_against.py --before DIR [--frames 150] [--repeat 3]
        [--paper CALLS.pickle]

``DIR`` is a source tree (``git archive REV | tar -x -C DIR``); its tape finder package is
imported under another name, so both run in this process. On each frame of the straight,
realistic and downward dev sets (``--cache``, the floors bench's frames; the undistorted image
as a downward camera's floor view, as bench_tape.py makes it), ``find_tape`` of each tree is
called in turn, cold and then tracked on the next frame of a stream (the floors bench's small
camera motion); each call is timed ``--repeat`` times, the least CPU time of the thread kept,
so the machine's load hits both alike. ``--paper``: find_tape calls captured in a closed-loop
run (bench/check_tape_identical.py's format), timed the same way. Prints CPU ms mean / p50 /
p99 per image size, before and after.
"""
from __future__ import annotations

import argparse
import importlib.util
import pickle
import shutil
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import bench_detector_floors as bfl  # noqa: E402
from bench_tape import floor_view  # noqa: E402
from sim_node.floors import DEV_SEED  # noqa: E402
from visionpf_ros.core.vision import tape as after  # noqa: E402

SETS = {"straight": "", "realistic": "realistic", "downward": "downward"}


def load_before(tree: Path, folder: Path):
    """Import another tree's tape package as ``tape_before`` (a copy of its folder)."""
    target = folder / "tape_before"
    shutil.copytree(tree / "visionpf_ros" / "core" / "vision" / "tape", target)
    spec = importlib.util.spec_from_file_location("tape_before", target / "__init__.py",
                                                  submodule_search_locations=[str(target)])
    module = importlib.util.module_from_spec(spec)
    sys.modules["tape_before"] = module
    spec.loader.exec_module(module)
    return module


def least(call, repeat: int) -> float:
    """Return the least CPU time [ms] of ``repeat`` calls."""
    best = float("inf")
    for _ in range(repeat):
        c0 = time.thread_time()
        call()
        best = min(best, (time.thread_time() - c0) * 1e3)
    return best


def summary(times: list[float]) -> str:
    if not times:
        return "-"
    t = np.array(times)
    return f"{t.mean():.2f} / {np.percentile(t, 50):.2f} / {np.percentile(t, 99):.2f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--before", required=True, help="a source tree to compare with")
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cache", default="/tmp/pq_cache")
    ap.add_argument("--paper", default="")
    ap.add_argument("--sets", default=",".join(SETS))
    a = ap.parse_args()
    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory(prefix="bench_tape_against_") as tmp:
        before = load_before(Path(a.before).resolve(), Path(tmp))
        finders = {"before": before.find_tape, "after": after.find_tape}
        # (kind, size) -> name -> times
        times: dict[tuple[str, str], dict[str, list[float]]] = {}

        def record(kind: str, size: str, name: str, ms: float) -> None:
            times.setdefault((kind, size), {}).setdefault(name, []).append(ms)

        for name in a.sets.split(","):
            n = a.frames if name != "downward" else max(a.frames, 300)
            frames = bfl.generate(DEV_SEED, n, 1, a.cache, scenes=SETS[name])[:a.frames]
            for frame in frames:
                view = floor_view(frame)
                view2 = floor_view(frame, bfl.moved_frame(frame)[0])
                size = f"{frame.width}x{frame.height}"
                prior = after.TapePrior()
                for label, find in finders.items():
                    _, track, _ = find(view, prior, None)
                    record("cold", size, label, least(lambda: find(view, prior, None), a.repeat))
                    if track is not None:
                        record("tracking", size, label,
                               least(lambda: find(view2, prior, track), a.repeat))
        if a.paper:
            with open(a.paper, "rb") as f:
                calls = pickle.load(f)
            for c in calls:
                view = after.FloorView(*c[:4])
                kind = "paper, tracking" if c[5] is not None else "paper, cold"
                size = f"{view.image.shape[1]}x{view.image.shape[0]}"
                for label, find in finders.items():
                    record(kind, size, label, least(lambda: find(view, *c[4:8]), a.repeat))
    print(f"CPU ms mean / p50 / p99, least of {a.repeat} per call, before = {a.before}")
    print("| frames | size | n | before | after |")
    print("|---|---|---|---|---|")
    for (kind, size), by in sorted(times.items()):
        print(f"| {kind} | {size} | {len(by.get('after', []))} | {summary(by.get('before', []))}"
              f" | {summary(by.get('after', []))} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
