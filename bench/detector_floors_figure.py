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
The picture of the detector on floors it has never seen (README, docs/line_detector.md).

Frames of the benchmark's final seed (``sim_node/floors.py``), one per floor and nuisance kind,
each read by the shipped detector (config/paper.yaml with the frame's CameraInfo and camera
height); the detected line in red with its direction of travel, the true centre line in thin
green, the verdict (hit / miss / no line / false line) in the corner.

    .venv/bin/python bench/detector_floors_figure.py [--output docs/figures/detector_floors.png]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.bench_detector_floors import (HIT_DEG, HIT_PX, _config_from_yaml, errors,  # noqa: E402
                                         features_to_line, generate, intrinsics,
                                         load_yaml_section)
from sim_node.floors import FINAL_SEED, Frame  # noqa: E402
from visionpf_ros.core import line_detection as ld  # noqa: E402

# what the picture shows, in order: the first frame of the seed in each group
WANTED = ("floor:wood", "floor:tiles", "floor:carpet", "floor:concrete", "floor:terrazzo",
          "floor:vinyl", "tape:light", "tape:colour", "end", "distractor", "shadow", "no tape")
TILE = (320, 240)


def _distorted(frame: Frame, points: np.ndarray) -> np.ndarray:
    """Undistorted pixel coordinates -> the frame's (distorted) pixels, for drawing."""
    intr = intrinsics(frame)
    if not intr.has_distortion:
        return points
    n = np.column_stack(((points[:, 0] - intr.cx) / intr.fx, (points[:, 1] - intr.cy) / intr.fy))
    return intr.normalized_to_pixels(n)


def tile(frame: Frame, yaml_values: dict, camera_height: float | None = None) -> np.ndarray:
    """Draw the shipped detector's reading of one frame (at its camera height), as one tile."""
    height = frame.camera_height if camera_height is None else camera_height
    config = _config_from_yaml(ld, yaml_values, camera_height=height)
    detector = ld.LineDetector(config)
    intr = intrinsics(frame)
    result = detector.process_image(frame.image.tobytes(), frame.width, frame.height,
                                    frame.step, frame.encoding, intr)
    order = "bgr" if frame.encoding == "bgr8" else "rgb"
    canvas = ld.draw_detection(frame.image, result, None, order)
    thick = max(1, frame.width // 320)
    if frame.has_tape:
        t = np.linspace(0.0, 1.0, 50)[:, None]
        (x0, y0), (x1, y1) = frame.truth_px
        truth = _distorted(frame, np.array([x0, y0]) + t * (np.array([x1, y1]) - [x0, y0]))
        cv2.polylines(canvas, [np.round(truth).astype(np.int32)], False, (0, 200, 0), thick,
                      cv2.LINE_AA)
    if result.found and frame.has_tape:
        ang, off = errors(features_to_line(result.rho, result.theta, frame), frame)
        verdict = "hit" if ang <= HIT_DEG and off <= HIT_PX else f"miss ({ang:.1f} deg)"
    elif result.found:
        verdict = "false line"
    else:
        verdict = "no line" + (" (right)" if not frame.has_tape else " (miss)")
    canvas = cv2.resize(canvas, TILE, interpolation=cv2.INTER_AREA)
    cv2.rectangle(canvas, (0, TILE[1] - 38), (TILE[0], TILE[1]), (0, 0, 0), -1)
    label = ", ".join(g for g in frame.groups if not g.startswith(("enc:", "size:")))
    cv2.putText(canvas, f"{frame.width}x{frame.height} {frame.encoding}: {verdict}",
                (4, TILE[1] - 22), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1,
                cv2.LINE_AA)
    cv2.putText(canvas, label[:52], (4, TILE[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.38,
                (200, 200, 200), 1, cv2.LINE_AA)
    return canvas


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "figures" /
                        "detector_floors.png")
    parser.add_argument("--frames", type=int, default=120, help="frames of the seed searched")
    parser.add_argument("--cache", default="", help="folder for the generated frames")
    opts = parser.parse_args()
    cv2.setNumThreads(1)
    frames = generate(FINAL_SEED, opts.frames, 1, opts.cache)
    yaml_values = load_yaml_section(ROOT / "config" / "paper.yaml")
    chosen: list[Frame] = []
    for group in WANTED:
        pick = next((f for f in frames if (group in f.groups if group != "no tape"
                                           else not f.has_tape) and f not in chosen), None)
        if pick is not None:
            chosen.append(pick)
    tiles = [tile(f, yaml_values) for f in chosen]
    while len(tiles) % 4:
        tiles.append(np.zeros((TILE[1], TILE[0], 3), np.uint8))
    rows = [np.hstack(tiles[i:i + 4]) for i in range(0, len(tiles), 4)]
    opts.output.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(opts.output), np.vstack(rows))
    print(f"{opts.output}: {len(chosen)} frames of seed {FINAL_SEED}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
