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
Check that a speed change keeps the tape finder's and the detector's outputs bit for bit.

    .venv/bin/python bench/check_tape_identical.py --write REF.pickle [--tree DIR]
    .venv/bin/python bench/check_tape_identical.py --compare REF.pickle

Records, on the first ``--frames`` frames of the straight, realistic and downward dev sets
(``--cache``: the floors bench's folder of generated frames): ``find_tape``'s curve, track and
reason, cold and tracked (the next frame of a stream after a small camera motion, as the
floors bench makes it), with the prior unknown and told; every 7th frame's ``all_candidates``;
and the ``LineDetector``'s measurement (config/paper.yaml's line_detector section, the
frame's camera height), cold and on the moved frame; ``--paper``: find_tape calls captured
in a closed-loop run, replayed. ``--tree DIR`` imports the package from
another source tree (e.g. ``git archive REV | tar -x -C DIR``): its records are the reference.
``--compare`` prints how many records differ per set and kind (0 everywhere: identical).
"""
from __future__ import annotations

import argparse
import dataclasses
import pickle
import sys
from pathlib import Path

import numpy as np

SETS = {"straight": "", "realistic": "realistic", "downward": "downward"}


def canonical(value):
    """Return a value as nested tuples of exact parts (floats as hex, arrays as bytes)."""
    if isinstance(value, np.ndarray):
        return ("nd", value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, (float, np.floating)):
        return ("f", float(value).hex())
    if isinstance(value, (bool, int, str, type(None), np.integer, np.bool_)):
        return value.item() if isinstance(value, np.generic) else value
    if dataclasses.is_dataclass(value):
        return (type(value).__name__,) + tuple(
            (f.name, canonical(getattr(value, f.name))) for f in dataclasses.fields(value))
    if isinstance(value, (tuple, list)):
        return tuple(canonical(v) for v in value)
    if isinstance(value, dict):
        return tuple(sorted((k, canonical(v)) for k, v in value.items()))
    raise TypeError(f"cannot record a {type(value).__name__}")


def records(frames_per_set: int, cache: str, paper: str = "") -> dict[str, list]:
    """Return the records of every set in a fixed order (the module docstring names them)."""
    import bench_detector_floors as bfl
    from bench.detector_worker import load_yaml_section
    from bench_tape import floor_view
    from sim_node.floors import DEV_SEED
    from visionpf_ros.core import line_detection as ld
    from visionpf_ros.core.vision.tape import find_tape, TapePrior
    from visionpf_ros.core.vision.tape.finder import all_candidates

    yaml_values = load_yaml_section(Path(bfl.ROOT) / "config" / "paper.yaml")
    out: dict[str, list] = {}
    for name, scenes in SETS.items():
        n = frames_per_set if name != "downward" else max(frames_per_set, 300)
        frames = bfl.generate(DEV_SEED, n, 1, cache, scenes=scenes)[:frames_per_set]
        rows = []
        for frame in frames:
            view = floor_view(frame)
            moved, _ = bfl.moved_frame(frame)
            view2 = floor_view(frame, moved)
            told = TapePrior(width_m=frame.tape_width_m,
                             polarity=frame.info.get("luma_polarity", "dark"))
            for prior in (TapePrior(), told):
                curve, track, why = find_tape(view, prior, None)
                rows.append(("cold", frame.index, canonical((curve, track, why))))
                if track is not None:
                    rows.append(("tracked", frame.index,
                                 canonical(find_tape(view2, prior, track))))
            if frame.index % 7 == 0:
                rows.append(("candidates", frame.index, canonical(all_candidates(view))))
            config = bfl._config_from_yaml(ld, yaml_values, camera_height=frame.camera_height)
            det = ld.LineDetector(config)
            intr = bfl.intrinsics(frame)
            for image in (frame.image, moved):
                m = det.process_image(np.ascontiguousarray(image).tobytes(), frame.width,
                                      frame.height, frame.step, frame.encoding, intr)
                rows.append(("detector", frame.index, canonical(m)))
        out[name] = rows
    if paper:      # find_tape's calls captured in a closed-loop run: (view parts, arguments)
        with open(paper, "rb") as f:
            calls = pickle.load(f)
        from visionpf_ros.core.vision.tape import FloorView
        out["paper"] = [("paper", i, canonical(find_tape(FloorView(*c[:4]), *c[4:8])))
                        for i, c in enumerate(calls)]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--write", default="")
    ap.add_argument("--compare", default="")
    ap.add_argument("--tree", default="", help="import the package from this source tree")
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--cache", default="/tmp/pq_cache")
    ap.add_argument("--paper", default="",
                    help="a pickle of find_tape calls (view image, valid, metres per px, "
                         "origin, prior, track, tuning, forward hint) to replay too")
    a = ap.parse_args()
    root = Path(a.tree).resolve() if a.tree else Path(__file__).resolve().parent.parent
    sys.path[:0] = [str(root), str(root / "bench")]
    import cv2
    cv2.setNumThreads(1)
    got = records(a.frames, a.cache, a.paper)
    if a.write:
        with open(a.write, "wb") as f:
            pickle.dump(got, f, protocol=pickle.HIGHEST_PROTOCOL)
        print(f"wrote {sum(map(len, got.values()))} records to {a.write}")
    if a.compare:
        with open(a.compare, "rb") as f:
            ref = pickle.load(f)
        bad = 0
        for name, rows in got.items():
            theirs = ref.get(name, [])
            kinds = sorted({r[0] for r in rows} | {r[0] for r in theirs})
            counts = []
            for kind in kinds:
                mine = [r for r in rows if r[0] == kind]
                other = [r for r in theirs if r[0] == kind]
                differ = sum(x != y for x, y in zip(mine, other)) + abs(len(mine) - len(other))
                bad += differ
                counts.append(f"{kind} {differ}/{len(mine)}")
                for x, y in zip(mine, other):
                    if x != y:
                        print(f"  {name} {kind} frame {x[1]} differs")
                        break
            print(f"{name}: " + ", ".join(counts))
        print("identical" if bad == 0 else f"{bad} records differ")
        return int(bad != 0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
