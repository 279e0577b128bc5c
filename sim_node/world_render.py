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
What a world adds to the renderer, precomputed once per world (no rclpy).

Everything in a world is static, so the floor (a procedural kind or an image) and the light
(gradient, shadows, specular spots) are baked into textures in world coordinates over the
world's extent (its tapes and robots plus the camera's view); a frame then samples them with
one ``cv2.remap`` each. The tapes stay exact per pixel (``FloorRenderer``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import cv2
import numpy as np

from .floors import bake_floor
from .world import Lighting, Tape, World

MAX_BAKE_TEXELS = 4096  # per side; a larger world gets coarser texels
LIGHT_TEXEL = 0.01      # [m] the light varies slowly (shadow edges >= 1 cm soft)
MARGIN = 1.0            # [m] around what the camera can see from the tapes and the starts


@dataclass(frozen=True)
class Grid:
    """A texture grid over the world: texel (i, j) covers (x0 + j texel, y0 + i texel)."""

    x0: float
    y0: float
    texel: float
    shape: tuple[int, int]  # rows, columns

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        h, w = self.shape
        return np.meshgrid(self.x0 + (np.arange(w) + 0.5) * self.texel,
                           self.y0 + (np.arange(h) + 0.5) * self.texel)


def world_extent(world: World, view_radius: float) -> tuple[float, float, float, float]:
    """(x_min, y_min, x_max, y_max) [m] of the floor a robot of ``world`` can see."""
    xs = [r.x for r in world.robots]
    ys = [r.y for r in world.robots]
    for tape in world.tapes:
        if tape.path is not None:
            s = np.linspace(0.0, tape.path.length, max(int(tape.path.length / 0.05), 2))
            px, py = tape.path.points(s)
            xs.extend((float(px.min()), float(px.max())))
            ys.extend((float(py.min()), float(py.max())))
        else:  # an infinite line: 10 m either side of the robots' feet on it
            for r in world.robots:
                c, s_ = math.cos(tape.line.heading), math.sin(tape.line.heading)
                along = c * (r.x - tape.line.x0) + s_ * (r.y - tape.line.y0)
                for d in (-10.0, 10.0):
                    xs.append(tape.line.x0 + c * (along + d))
                    ys.append(tape.line.y0 + s_ * (along + d))
    m = view_radius + MARGIN
    return min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m


def grid_over(extent: tuple[float, float, float, float], texel: float) -> Grid:
    x0, y0, x1, y1 = extent
    texel = max(texel, (x1 - x0) / MAX_BAKE_TEXELS, (y1 - y0) / MAX_BAKE_TEXELS)
    return Grid(x0, y0, texel, (int(math.ceil((y1 - y0) / texel)),
                                int(math.ceil((x1 - x0) / texel))))


def floor_image(file: str) -> np.ndarray:
    """An image floor's pixels as RGB float32 grey levels, row 0 at the top (largest y)."""
    img = cv2.imread(file, cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"floor.file: cannot read the image {file}")
    return img[..., ::-1].astype(np.float32)


def baked_floor(world: World, grid: Grid) -> np.ndarray:
    """The world's floor on ``grid``: H x W x 3 float32 RGB (procedural kinds and images)."""
    floor = world.floor
    if floor.type == "image":
        img = floor_image(floor.image)
        gx, gy = grid.coordinates()
        # image column j, row i (from the top) of world (x, y)
        col = ((gx - floor.origin[0]) / floor.metres_per_pixel - 0.5).astype(np.float32)
        row = ((img.shape[0] - (gy - floor.origin[1]) / floor.metres_per_pixel) - 0.5) \
            .astype(np.float32)
        return cv2.remap(img, col, row, cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_WRAP)
    return bake_floor(floor.type, floor.seed, floor.colour, grid.x0, grid.y0, grid.texel,
                      grid.shape)


def baked_light(lighting: Lighting, grid: Grid) -> tuple[np.ndarray, Optional[np.ndarray]]:
    """
    Gain (H x W float32, 1 = unlit change) and added specular light (or None) on ``grid``.

    Gain = (1 + gx x + gy y), clipped to [0.2, 2], times (1 - darkness) inside each shadow
    (a Gaussian penumbra of ``softness``); specular spots add Gaussian bumps of grey levels.
    """
    gx, gy = grid.coordinates()
    gain = np.clip(1.0 + lighting.gradient[0] * gx + lighting.gradient[1] * gy, 0.2, 2.0)
    gain = gain.astype(np.float32)
    for shadow in lighting.shadows:
        mask = np.zeros(grid.shape, np.float32)
        poly = np.array([[(x - grid.x0) / grid.texel, (y - grid.y0) / grid.texel]
                         for x, y in shadow.polygon]) * 16.0
        cv2.fillPoly(mask, [np.round(poly).astype(np.int32)], 1.0, cv2.LINE_AA, shift=4)
        if shadow.softness > 0.0:
            mask = cv2.GaussianBlur(mask, (0, 0), max(shadow.softness / grid.texel, 0.5))
        gain *= 1.0 - np.float32(shadow.darkness) * mask
    spec = None
    if lighting.spots:
        spec = np.zeros(grid.shape, np.float32)
        for spot in lighting.spots:
            r2 = (gx - spot.centre[0]) ** 2 + (gy - spot.centre[1]) ** 2
            spec += (spot.intensity * np.exp(-r2 / (2.0 * spot.radius ** 2))).astype(np.float32)
    return gain, spec


FAR = 1.0  # [m] distance stored away from the tape (no pixel there is covered)


def baked_tape_distance(tape: Tape, grid: Grid) -> np.ndarray:
    """
    Distance [m] of every texel centre of ``grid`` to the tape's centre line (float32).

    Exact (``Path.segment_distance``: square ends, gaps) in a band of the tape's half width
    plus four texels around it, ``FAR`` elsewhere. Across the tape's edges the distance is
    linear, so a frame's bilinear sample of it is exact there to the remap's 1/32 texel.
    """
    path, half = tape.path, 0.5 * tape.width
    out = np.full(grid.shape, FAR, np.float32)
    band = half + 4.0 * grid.texel
    intervals = path.gap_intervals(tape.gaps)
    h, w = grid.shape
    for i in range(len(path.segments)):
        bx, by, br = path.bounding_circle(i)
        r = br + band
        j0 = max(int((bx - r - grid.x0) / grid.texel), 0)
        j1 = min(int((bx + r - grid.x0) / grid.texel) + 2, w)
        i0 = max(int((by - r - grid.y0) / grid.texel), 0)
        i1 = min(int((by + r - grid.y0) / grid.texel) + 2, h)
        if j1 <= j0 or i1 <= i0:
            continue
        px, py = np.meshgrid(grid.x0 + (np.arange(j0, j1) + 0.5) * grid.texel,
                             grid.y0 + (np.arange(i0, i1) + 0.5) * grid.texel)
        d = path.segment_distance(i, px, py, half, intervals)
        np.minimum(out[i0:i1, j0:j1], np.minimum(d, FAR).astype(np.float32),
                   out=out[i0:i1, j0:j1])
    return out


def tape_extent(tape: Tape) -> tuple[float, float, float, float]:
    """(x_min, y_min, x_max, y_max) [m] of a path tape and a band of 5 cm around it."""
    s = np.linspace(0.0, tape.path.length, max(int(tape.path.length / 0.01), 2))
    px, py = tape.path.points(s)
    m = 0.5 * tape.width + 0.05
    return float(px.min()) - m, float(py.min()) - m, float(px.max()) + m, float(py.max()) + m
