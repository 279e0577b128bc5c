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
The picture of the look for a wider tape (docs/line_detector.md).

Three benchmark frames of low cameras read without their camera height (paper.yaml's 1 m for
every camera, the tape 3.7-4.5x as wide as expected): left without the look (a grout line or a
seam beside the tape reported), right with it (the tape).

    .venv/bin/python bench/wider_tape_figure.py [--output docs/figures/wider_tape.jpg]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.bench_detector_floors import generate, load_yaml_section  # noqa: E402
from bench.detector_floors_figure import tile  # noqa: E402
from sim_node.floors import FINAL_SEED  # noqa: E402
from visionpf_ros.core.vision import line_detection as ld  # noqa: E402

FRAMES = ((FINAL_SEED, 66), (11, 284), (7, 229))   # (seed, frame index)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--output", type=Path,
                        default=ROOT / "docs" / "figures" / "wider_tape.jpg")
    parser.add_argument("--cache", default="", help="folder for the generated frames")
    opts = parser.parse_args()
    cv2.setNumThreads(1)
    yaml_values = load_yaml_section(ROOT / "config" / "paper.yaml")
    height = float(yaml_values["camera_height"])
    rows = []
    for seed, index in FRAMES:
        frame = next(f for f in generate(seed, index + 1, 1, opts.cache) if f.index == index)
        pair = []
        for label, trigger in (("without the look", 0.0), ("with it", ld.detector._WIDER_TRIGGER)):
            saved, ld.detector._WIDER_TRIGGER = ld.detector._WIDER_TRIGGER, trigger
            try:
                canvas = tile(frame, yaml_values, camera_height=height)
            finally:
                ld.detector._WIDER_TRIGGER = saved
            cv2.putText(canvas, label, (4, 36), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255),
                        1, cv2.LINE_AA)
            pair.append(canvas)
        rows.append(np.hstack(pair))
    opts.output.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(opts.output), np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 88])
    print(f"{opts.output}: {len(rows)} frames, camera_height {height} m for all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
