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
Test images of known pose for the line detector, from the simulator's renderer.

``sim_node.render.FloorRenderer`` draws one tape; scenes with two tapes are composited from two
renders (darkest pixel wins for dark tape), occluders are floor-coloured discs drawn on top.
True features come from ``visionpf_ros.core.geometry.camera.line_features``.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Sequence

import cv2
import numpy as np

from sim_node.render import FloorAppearance, FloorRenderer
from visionpf_ros.core.geometry.camera import (CameraIntrinsics, CameraMount, GroundLine,
                                               line_features)

PAPER_INTRINSICS = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
PAPER_MOUNT = CameraMount(height=1.0)
PAPER_LINE = GroundLine.from_slope_intercept(1.0, 0.0)
PX_PER_UNIT = PAPER_INTRINSICS.fx  # image-plane units -> pixels

# Test conditions: (name, appearance overrides). "moderate" is the target's "moderate noise".
CONDITIONS: dict[str, dict] = {
    "clean": dict(noise_sigma=0.0, floor_contrast=0.0),
    "default": dict(),
    "moderate": dict(noise_sigma=10.0, blur_sigma=1.0, floor_contrast=25.0,
                     brightness_gradient=0.5),
    "blur": dict(noise_sigma=5.0, blur_sigma=2.5, floor_contrast=25.0),
    "lighting": dict(noise_sigma=5.0, floor_contrast=25.0, brightness_gradient=1.5),
    "tiles": dict(noise_sigma=8.0, floor_contrast=30.0, tile_size=0.3),
    "strong": dict(noise_sigma=50.0, blur_sigma=1.0, floor_contrast=25.0, brightness_gradient=0.5),
}


def true_features(x: float, y: float, yaw: float,
                  line: GroundLine = PAPER_LINE) -> tuple[float, float]:
    return line_features(x, y, yaw, line, PAPER_MOUNT)


@lru_cache(maxsize=32)
def _renderer(line: GroundLine, encoding: str, intrinsics: CameraIntrinsics,
              items: tuple) -> FloorRenderer:
    return FloorRenderer(intrinsics, PAPER_MOUNT, line, FloorAppearance(**dict(items)), encoding)


def renderer(condition: str = "default", line: GroundLine = PAPER_LINE, encoding: str = "mono8",
             intrinsics: CameraIntrinsics = PAPER_INTRINSICS, **overrides) -> FloorRenderer:
    """Return a cached FloorRenderer of the paper camera for a named condition (plus overrides)."""
    items = dict(CONDITIONS[condition])
    items.update(overrides)
    return _renderer(line, encoding, intrinsics, tuple(sorted(items.items())))


def clear_renderers() -> None:
    """Drop the cached renderers: the next frames' noise starts from each renderer's seed."""
    _renderer.cache_clear()


def render(x: float, y: float, yaw: float, condition: str = "default", *,
           lines: Sequence[GroundLine] = (PAPER_LINE,),
           occluders: Sequence[tuple[int, int, int]] = (),
           encoding: str = "mono8", intrinsics: CameraIntrinsics = PAPER_INTRINSICS,
           **overrides) -> np.ndarray:
    """
    Frame of the paper camera at pose (x, y, yaw).

    Several lines are composited (darkest wins; lighter wins when the tape is lighter than the
    floor); occluders are (u, v, radius) [px] discs of the floor level.
    """
    frames = [renderer(condition, line, encoding, intrinsics, **overrides).render(x, y, yaw)
              for line in lines]
    appearance = FloorAppearance(**{**CONDITIONS[condition], **overrides})
    combine = np.minimum if appearance.tape_intensity <= appearance.floor_intensity else np.maximum
    img = frames[0] if len(frames) == 1 else combine.reduce(frames)
    if occluders:
        img = img.copy()
        level = appearance.floor_intensity
        for u, v, r in occluders:
            cv2.circle(img, (int(u), int(v)), int(r), (level,) * (1 if img.ndim == 2 else 3), -1)
    return img


def pose_with_features(rng: np.random.Generator, max_rho: float = 1.0,
                       line: GroundLine = PAPER_LINE) -> tuple[float, float, float]:
    """
    Draw a random pose from which ``line`` is seen with |rho| <= max_rho.

    With h = 1: rho = offset [m].
    """
    s = rng.uniform(-3.0, 3.0)
    offset = rng.uniform(-max_rho, max_rho)
    yaw = rng.uniform(-math.pi, math.pi)
    # Step from a point of the line against its left normal: the line lies `offset` to the left.
    n = line.left_normal
    px = line.x0 + s * math.cos(line.heading) - offset * n[0]
    py = line.y0 + s * math.sin(line.heading) - offset * n[1]
    return px, py, yaw


def pose_for_features(rho: float, theta: float, along: float = 0.0,
                      line: GroundLine = PAPER_LINE) -> tuple[float, float, float]:
    """Return the pose whose camera sees ``line`` with the given (rho, theta) (h = 1 m)."""
    yaw = line.heading - theta
    n = line.left_normal
    px = line.x0 + along * math.cos(line.heading) - rho * PAPER_MOUNT.height * n[0]
    py = line.y0 + along * math.sin(line.heading) - rho * PAPER_MOUNT.height * n[1]
    return px, py, yaw


def circle_tangent(kappa: float, start: float) -> tuple[float, float]:
    """Return (rho, theta) of the circle through (start, 0) heading 0 at its point nearest 0."""
    centre = np.array([start, 1.0 / kappa])
    to_origin = -centre / np.hypot(*centre)
    nearest = centre + to_origin / abs(kappa)
    # direction of travel: counter-clockwise for kappa > 0
    theta = math.atan2(to_origin[0], -to_origin[1]) if kappa > 0 else \
        math.atan2(-to_origin[0], to_origin[1])
    normal = np.array([-math.sin(theta), math.cos(theta)])
    return float(nearest @ normal), theta


def angle_error(a: float, b: float) -> float:
    """Return |a - b| wrapped to [0, pi]."""
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)
