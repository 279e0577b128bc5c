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
Top views of the example worlds (docs/worlds.md): docs/figures/world_<name>.jpg.

Each world rendered by the simulator's own renderer from a downward camera high above its
extent (x to the right, y up, 1 px about 1 cm), without lens distortion, vignetting or motion
blur; every robot's start as a red arrow with its name, the first tape's start as a green dot.
JPEG: the floors' noise makes PNGs ten times larger.

    ./run.sh python bench/world_figures.py [config/worlds/office.yaml ...] [--output docs/figures]
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_node.config import PARAMETERS  # noqa: E402
from sim_node.render import FloorRenderer  # noqa: E402
from sim_node.world import load_world  # noqa: E402
from sim_node.world_render import tape_extent  # noqa: E402

WIDTH = 900  # px
HEIGHT_ABOVE = 20.0  # [m] the top view's camera


def extent(world) -> tuple[float, float, float, float]:
    xs, ys = [r.x for r in world.robots], [r.y for r in world.robots]
    for tape in world.tapes:
        if tape.path is not None:
            x0, y0, x1, y1 = tape_extent(tape)
            xs += [x0, x1]
            ys += [y0, y1]
        else:
            xs += [min(xs) - 2.0, max(xs) + 2.0]
            ys += [min(ys) - 1.0, max(ys) + 3.0]
    m = 0.4
    return min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m


def top_view(file: Path) -> np.ndarray:
    world = load_world(file)
    x0, y0, x1, y1 = extent(world)
    scale = WIDTH / (x1 - x0)  # px per metre
    height = int(round((y1 - y0) * scale)) // 8 * 8
    f = scale * HEIGHT_ABOVE
    cfg = PARAMETERS.build({"world_file": str(file), "image_width": WIDTH,
                            "image_height": height, "fx": f, "fy": f,
                            "cx": (WIDTH - 1) / 2.0, "cy": (height - 1) / 2.0,
                            "camera_height": HEIGHT_ABOVE, "encoding": "bgr8"})
    effects = replace(world.camera_effects, distortion=(), vignetting=0.0, motion_blur=0.0)
    intr = replace(cfg.intrinsics, distortion=())
    renderer = FloorRenderer(intr, cfg.mount, cfg.line, cfg.appearance, "bgr8", cfg.path,
                             cfg.extrinsics, replace(world, camera_effects=effects))
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    img = np.ascontiguousarray(renderer.render(cx, cy, math.pi / 2))  # heading +y: y up

    def pixel(x: float, y: float) -> tuple[int, int]:
        return (int(round(intr.cx + (x - cx) * scale)), int(round(intr.cy - (y - cy) * scale)))

    for r in world.robots:
        tip = (r.x + 0.35 * math.cos(r.yaw), r.y + 0.35 * math.sin(r.yaw))
        cv2.arrowedLine(img, pixel(r.x, r.y), pixel(*tip), (0, 0, 230), 3, cv2.LINE_AA,
                        tipLength=0.35)
        cv2.putText(img, r.name, pixel(r.x + 0.05, r.y - 0.2), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                    (0, 0, 230), 2, cv2.LINE_AA)
    first = world.main_tape
    if first.path is not None:
        sx, sy = first.path.points(np.array([0.0]))
        cv2.circle(img, pixel(float(sx[0]), float(sy[0])), 6, (0, 170, 0), -1, cv2.LINE_AA)
    # a 1 m scale bar
    cv2.line(img, (20, img.shape[0] - 20), (20 + int(scale), img.shape[0] - 20), (255, 255, 255),
             5)
    cv2.putText(img, f"{world.name}: 1 m", (20, img.shape[0] - 32), cv2.FONT_HERSHEY_SIMPLEX,
                0.7, (255, 255, 255), 2, cv2.LINE_AA)
    return img


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    root = Path(__file__).resolve().parents[1]
    parser.add_argument("worlds", nargs="*", type=Path,
                        default=sorted((root / "config" / "worlds").glob("*.yaml")))
    parser.add_argument("--output", type=Path, default=root / "docs" / "figures")
    opts = parser.parse_args()
    for file in opts.worlds:
        out = opts.output / f"world_{file.stem}.jpg"
        cv2.imwrite(str(out), top_view(file), [cv2.IMWRITE_JPEG_QUALITY, 85])
        print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
