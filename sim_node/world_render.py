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

What is baked (these layers and the uniform floor's periodic texture) is also kept on disk
(:func:`stored`), so that a new process (an experiment, a sweep's worker) starting a world seen
before reads it instead of computing it again.
"""
from __future__ import annotations

import hashlib
import math
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional

import cv2
import numpy as np

from .floors import bake_floor
from .world import Lighting, Tape, World

MAX_BAKE_TEXELS = 4096  # per side; a larger world gets coarser texels
MARGIN = 1.0            # [m] around what the camera can see from the tapes and the starts
CACHE_ENV = "VISIONPF_CACHE_DIR"  # the bake cache's folder; set empty: no cache on disk
CACHE_LIMIT = 1 << 30   # [bytes] on disk; the least recently used bakes go beyond it
# a bake depends on these files' code (and numpy's, OpenCV's): any change makes new keys
BAKING_SOURCES = ("render.py", "world_render.py", "floors.py", "world.py",
                  "../visionpf_ros/core/geometry/path.py")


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
        else:  # an infinite line: 5 m either side of the robots' feet on it
            for r in world.robots:
                c, s_ = math.cos(tape.line.heading), math.sin(tape.line.heading)
                along = c * (r.x - tape.line.x0) + s_ * (r.y - tape.line.y0)
                for d in (-5.0, 5.0):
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
    """Read an image floor's pixels as RGB float32 grey levels, row 0 at the top (largest y)."""
    img = cv2.imread(file, cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"floor.file: cannot read the image {file}")
    return img[..., ::-1].astype(np.float32)


def baked_floor(world: World, grid: Grid) -> np.ndarray:
    """Bake the world's floor on ``grid``: H x W x 3 float32 RGB (procedural kinds, images)."""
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


def cache_folder() -> Optional[Path]:
    """Folder of the bakes on disk: ``$VISIONPF_CACHE_DIR``, else ~/.cache/visionpf_ros/bakes."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return Path(value) if value.strip() else None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "visionpf_ros" / "bakes"


_code_digest: Optional[str] = None


def _code_version() -> str:
    """Digest of the baking code and of numpy's and OpenCV's versions."""
    global _code_digest
    if _code_digest is None:
        h = hashlib.sha256(f"numpy {np.__version__} cv2 {cv2.__version__}".encode())
        here = Path(__file__).resolve().parent
        for name in BAKING_SOURCES:
            try:
                h.update((here / name).read_bytes())
            except OSError:
                h.update(name.encode())
        _code_digest = h.hexdigest()
    return _code_digest


def stored(key: str, make: Callable[[], Any]) -> Any:
    """
    Return ``make()`` (an array or a tuple of arrays and None), from the disk cache if there.

    ``key`` must name everything the result depends on besides the baking code (``repr`` of
    the parameters: Python floats print exactly). The arrays come back bit for bit; an
    unreadable entry is made again, and a cache that cannot be written is skipped.
    """
    folder = cache_folder()
    if folder is None:
        return make()
    name = hashlib.sha256(f"{_code_version()}\n{key}".encode()).hexdigest()[:40]
    file = folder / f"{name}.npz"
    try:
        with np.load(file, allow_pickle=False) as entry:
            count = int(entry["count"])
            value = tuple(entry[f"a{i}"] if f"a{i}" in entry else None for i in range(count))
            single = bool(entry["single"])
        os.utime(file)  # recently used
        return value[0] if single else value
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        pass
    value = make()
    arrays = (value,) if isinstance(value, np.ndarray) else tuple(value)
    temporary = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, suffix=".tmp", delete=False) as out:
            temporary = out.name
            np.savez(out, count=len(arrays), single=isinstance(value, np.ndarray),
                     **{f"a{i}": a for i, a in enumerate(arrays) if a is not None})
        os.replace(temporary, file)  # whole or not at all, for concurrent processes
        temporary = None
        _prune(folder)
    except OSError:
        pass
    finally:
        if temporary is not None:
            try:
                os.unlink(temporary)
            except OSError:
                pass
    return value


def _prune(folder: Path) -> None:
    """Delete the least recently used bakes beyond ``CACHE_LIMIT`` bytes."""
    entries = []
    for file in folder.glob("*.npz"):
        try:
            st = file.stat()
        except OSError:
            continue
        entries.append((st.st_mtime, st.st_size, file))
    total = sum(size for _, size, _ in entries)
    for _, size, file in sorted(entries):
        if total <= CACHE_LIMIT:
            break
        try:
            file.unlink()
        except OSError:
            pass
        total -= size


def path_key(path) -> str:
    """Text naming a path's geometry exactly (its segments), for :func:`stored` keys."""
    return repr((path.segments, path.closed, path.sharp_corners))


def floor_key(floor) -> str:
    """Text naming a world floor exactly (an image floor's file by its size and time too)."""
    if floor.type == "image" and floor.image:
        try:
            st = os.stat(floor.image)
            return repr((floor, st.st_size, st.st_mtime_ns))
        except OSError:
            pass
    return repr(floor)
