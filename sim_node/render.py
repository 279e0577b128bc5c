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
Rendering of the floor seen by the robot's pin-hole camera (no rclpy).

The paper's downward camera below; any other rigid mount (``visionpf_ros.core.geometry.mount``) is
rendered the same way from per-pixel floor points in base_link (the rays meet the floor
through the mount's rotation; above the horizon a constant sky colour).

Geometry (the pixel rays are written here from K and the plumb_bob model, independently of
``visionpf_ros.core.geometry.camera``'s pixel functions, so that comparing the two is a check):

* Pixel (u, v) -> normalised optical coordinates (x_n, y_n) with K^-1 (and the inverse
  plumb_bob distortion). The ray (x_n, y_n, 1) in the REP-103 optical frame (x right in the
  image, y down, z along the optical axis = down at the floor) meets the floor at depth h.
* Optical frame -> image plane {Im} (forward, left): ``camera.optical_to_image_plane``, and
  the floor point in the mounting frame is h p_im (p_im = gamma X with gamma = 1 / h), i.e.
  ``X_m = -h y_n, Y_m = -h x_n``: image row 0 is the far-forward edge, column 0 the left.
* Mounting frame -> body: rotate by beta, translate to (d cos phi, d sin phi). Body ->
  world: rotate by yaw, translate to (x, y).

The per-pixel floor points in the mounting frame are computed once; a frame costs two
affine maps of them (floor texture coordinates and signed distance to the tape centre
line), one ``cv2.remap`` of a periodic texture and a few vectorised blends.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, Hashable

import cv2
import numpy as np

from visionpf_ros.core.geometry.camera import (CameraIntrinsics, CameraMount, GroundLine,
                                               optical_to_image_plane)
from visionpf_ros.core.geometry.path import Path
from visionpf_ros.core.geometry.mount import CameraExtrinsics, GroundProjection
from visionpf_ros.core.validation import require_finite, require_non_negative, require_positive

from .world import World
from .world_render import (FAR, Grid, baked_floor, baked_light, baked_tape_distance, floor_key,
                           grid_over, path_key, stored, tape_extent, world_extent)

ENCODINGS = ("mono8", "bgr8", "rgb8")
TAPE_TEXEL = 0.002  # [m] finest texel of a world's tape distance fields
WEAR_TEXEL = 0.004  # [m] texel of the tapes' wear pattern (patches of about 1 cm)
FAR_FLOOR = 40.0  # [m] tilted views: farther floor is drawn at this distance along its ray
TILTED_MIN_TEXEL = 0.004  # [m] tilted views: coarsest texel, keeps texture coordinates small


@dataclass(frozen=True)
class FloorAppearance:
    """What the floor and the tape look like; intensities on 8 bits."""

    tape_width: float = 0.05  # [m]
    tape_intensity: float = 40.0  # grey level of the tape (mono8)
    tape_color_rgb: tuple[float, float, float] = ()  # colour encodings; () = grey tape_intensity
    floor_intensity: float = 170.0  # mean grey level of the floor
    floor_color_rgb: tuple[float, float, float] = ()  # colour tint of the floor; () = grey
    floor_contrast: float = 25.0  # standard deviation of the floor texture [grey levels]
    texture_scale: float = 0.05  # [m] typical size of the texture's blotches
    tile_size: float = 0.0  # [m] floor tiles with darker joints; 0 = no tiles
    noise_sigma: float = 3.0  # sensor noise standard deviation [grey levels]
    blur_sigma: float = 0.0  # Gaussian optical blur [px]; 0 = sharp
    brightness_gradient: float = 0.0  # relative gain change from left to right edge
    seed: int = 0
    sky_color_rgb: tuple[float, float, float] = (200.0, 200.0, 200.0)  # above the horizon

    def __post_init__(self) -> None:
        require_positive(tape_width=self.tape_width, texture_scale=self.texture_scale)
        require_non_negative(floor_contrast=self.floor_contrast, tile_size=self.tile_size,
                             noise_sigma=self.noise_sigma, blur_sigma=self.blur_sigma)
        for name in ("tape_intensity", "floor_intensity"):
            value = getattr(self, name)
            require_finite(**{name: value})
            if not 0.0 <= value <= 255.0:
                raise ValueError(f"{name} must be in [0, 255], got {value}")
        for name in ("tape_color_rgb", "floor_color_rgb", "sky_color_rgb"):
            value = tuple(getattr(self, name))
            if value and (len(value) != 3 or not all(0.0 <= c <= 255.0 for c in value)):
                raise ValueError(f"{name} must be empty or 3 values in [0, 255], got {value}")
        require_finite(brightness_gradient=self.brightness_gradient)
        if abs(self.brightness_gradient) >= 2.0:
            raise ValueError("brightness_gradient must be in (-2, 2), "
                             f"got {self.brightness_gradient}")


def undistort_plumb_bob(x_d: np.ndarray, y_d: np.ndarray, coeffs: tuple[float, ...],
                        iterations: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """
    Undistorted normalised coordinates: the plumb_bob model (k1, k2, p1, p2, k3) inverted.

    Fixed-point iteration; it converges for the mild distortion of real lenses.
    """
    k1, k2, p1, p2, k3 = (tuple(coeffs) + (0.0,) * 5)[:5]
    x, y = x_d.copy(), y_d.copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        x = (x_d - dx) / radial
        y = (y_d - dy) / radial
    return x, y


def pixel_rays(intrinsics: CameraIntrinsics, subsample: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """
    Undistorted normalised optical coordinates (x_n, y_n) of every pixel centre.

    Two H x W float64 arrays; with ``subsample`` = k, of the centres of k x k pixel blocks.
    """
    w, h = int(intrinsics.width) // subsample, int(intrinsics.height) // subsample
    offset = (subsample - 1) / 2.0  # centre of a k x k block in full-resolution pixels
    u, v = np.meshgrid(np.arange(w, dtype=np.float64) * subsample + offset,
                       np.arange(h, dtype=np.float64) * subsample + offset)
    x_n = (u - intrinsics.cx) / intrinsics.fx
    y_n = (v - intrinsics.cy) / intrinsics.fy
    if any(c != 0.0 for c in intrinsics.distortion):
        x_n, y_n = undistort_plumb_bob(x_n, y_n, tuple(intrinsics.distortion))
    return x_n, y_n


def floor_points_in_mount_frame(intrinsics: CameraIntrinsics, height: float,
                                subsample: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """
    Floor point [m] under the centre of every pixel, in the camera mounting frame.

    Two H x W float64 arrays (X_m forward, Y_m left). With ``subsample`` = k, the points
    under the centres of k x k pixel blocks (H/k x W/k arrays).
    """
    x_im, y_im = optical_to_image_plane(*pixel_rays(intrinsics, subsample))
    return height * x_im, height * y_im


def floor_points_in_body_frame(intrinsics: CameraIntrinsics, extrinsics: CameraExtrinsics,
                               subsample: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Floor point [m] under every pixel centre of a camera on any rigid mount, in base_link.

    X, Y (H x W float64) and the sky mask (True above the horizon, where X = Y = 0). Floor
    points farther than ``FAR_FLOOR`` from the optical centre are pulled in to that distance
    along their ray: the tape is sub-pixel there and texture coordinates stay small.
    """
    x_n, y_n = pixel_rays(intrinsics, subsample)
    proj = GroundProjection(extrinsics, intrinsics)
    x, y, floor = proj.normalized_grid_to_ground(x_n, y_n)
    dx, dy = x - extrinsics.x, y - extrinsics.y
    with np.errstate(invalid="ignore"):
        shrink = np.minimum(1.0, FAR_FLOOR / np.maximum(np.hypot(dx, dy), 1e-12))
    x = np.where(floor, extrinsics.x + dx * shrink, 0.0)
    y = np.where(floor, extrinsics.y + dy * shrink, 0.0)
    return x, y, ~floor


def periodic_texture(size: int, texel: float, scale: float, contrast: float, mean: float,
                     tile_size: float, seed: int) -> np.ndarray:
    """
    Make a seamless (periodic) smooth noise floor texture, float32.

    size x size texels of ``texel`` metres, mean ``mean`` and standard deviation
    ``contrast``; optional tile joints.
    """
    rng = np.random.default_rng(seed)
    white = rng.standard_normal((size, size), dtype=np.float32)
    fy = np.fft.fftfreq(size, d=texel).astype(np.float32)[:, None]  # [1/m]
    fx = np.fft.rfftfreq(size, d=texel).astype(np.float32)[None, :]
    # Gaussian low-pass at 1/scale plus a weaker finer octave: blotches of ~scale metres.
    # Filtering in the Fourier domain makes the texture seamless across its wrap-around.
    radius2 = fx ** 2 + fy ** 2
    spectrum = np.exp(-radius2 * np.float32(2.0 * scale ** 2)) \
        + np.float32(0.35) * np.exp(-radius2 * np.float32(2.0 * (0.3 * scale) ** 2))
    noise = np.fft.irfft2(np.fft.rfft2(white) * spectrum, s=white.shape)
    noise -= noise.mean()
    std = noise.std()
    tex = mean + (contrast / std if std > 0 else 0.0) * noise
    if tile_size > 0.0:
        coords = (np.arange(size) + 0.5) * texel
        joint = 0.01  # [m] joint width
        near = np.minimum(coords % tile_size, tile_size - coords % tile_size) < joint / 2
        tex[near, :] *= 0.6
        tex[:, near] *= 0.6
    return tex.astype(np.float32)


# Per-process caches of what depends only on a renderer's configuration (read-only arrays):
# a sweep builds a renderer per run, and every law of a seed shares the floor of that seed.
_GEOMETRY: OrderedDict = OrderedDict()  # camera, mount -> per-pixel floor points, footprint
_TEXTURES: OrderedDict = OrderedDict()  # texture parameters, seed -> texture
_NOISE: OrderedDict = OrderedDict()     # seed, size, sigma -> noise bank, generator state after
_WORLD_LAYERS: OrderedDict = OrderedDict()  # a world's baked floor, tape fields, wear pattern
CACHED_WORLD_LAYERS = 8
CACHED_GEOMETRIES = 4
CACHED_TEXTURES = 2  # 16 MB each


def _cached(cache: OrderedDict, size: int, key: Hashable, make: Callable[[], Any],
            disk: bool = False) -> Any:
    """
    Return ``make()`` for ``key``, kept for the ``size`` most recently used keys.

    ``disk``: also kept on disk (``world_render.stored``; ``repr(key)`` names it exactly).
    """
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    value = stored(repr(key), make) if disk else make()
    for array in value if isinstance(value, tuple) else (value,):
        if isinstance(array, np.ndarray):
            array.flags.writeable = False
    cache[key] = value
    while len(cache) > size:
        cache.popitem(last=False)
    return value


def _floor_geometry(intrinsics: CameraIntrinsics, mount: CameraMount,
                    extrinsics: CameraExtrinsics | None, subsample: int) -> tuple:
    """
    Per-pixel floor points of a camera (see FloorRenderer.__init__).

    x_m, y_m (float64), the subsampled x_floor, y_floor, the sky mask (None without sky), the
    pixel footprint, x_m and y_m in float32 and the inverse footprint.
    """
    if extrinsics is None:  # the paper's downward camera
        x_m, y_m = floor_points_in_mount_frame(intrinsics, mount.height)
        xs, ys = floor_points_in_mount_frame(intrinsics, mount.height, subsample)
        sky = None
    else:  # per-pixel floor points in base_link: the "mount" frame is the body's
        x_m, y_m, sky = floor_points_in_body_frame(intrinsics, extrinsics)
        xs, ys, _ = floor_points_in_body_frame(intrinsics, extrinsics, subsample)
        sky = sky if sky.any() else None
    # Ground footprint of each pixel [m] for anti-aliasing the tape edges.
    footprint = np.sqrt(np.abs(np.gradient(x_m, axis=0) * np.gradient(y_m, axis=1)
                               - np.gradient(x_m, axis=1) * np.gradient(y_m, axis=0)))
    return (x_m, y_m, xs.astype(np.float32), ys.astype(np.float32), sky, footprint,
            x_m.astype(np.float32), y_m.astype(np.float32),
            (1.0 / np.maximum(footprint, 1e-9)).astype(np.float32))


def _wear_layer(seed: int, grid: Grid) -> np.ndarray:
    """Return the tapes' wear pattern (periodic smooth noise) sampled on ``grid``."""
    pattern = periodic_texture(512, WEAR_TEXEL, 0.01, 1.0, 0.0, 0.0, seed + 7)
    gx, gy = grid.coordinates()
    return cv2.remap(pattern, (gx / WEAR_TEXEL).astype(np.float32),
                     (gy / WEAR_TEXEL).astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_WRAP)


def _channels_of(rgb: np.ndarray, order: tuple[int, ...] | None) -> np.ndarray:
    """Return an RGB float32 image as the encoding's channels: luma (mono8) or reordered."""
    if order is None:
        return np.ascontiguousarray(rgb @ np.float32([0.299, 0.587, 0.114]))
    return np.ascontiguousarray(rgb[..., list(order)])


def _noise_bank(seed: int, n_pix: int, sigma: float) -> tuple[np.ndarray, dict]:
    """Draw the noise bank of ``seed``; return it and its generator's state after."""
    rng = np.random.default_rng(seed)
    bank = rng.standard_normal(2 * n_pix, dtype=np.float32) * np.float32(sigma) \
        + np.float32(0.5)
    return bank, rng.bit_generator.state


class FloorRenderer:
    """
    Renders the camera image for a robot pose.

    ``render(x, y, yaw)`` returns an H x W uint8 (mono8) or H x W x 3 uint8 (bgr8 / rgb8)
    array. With ``extrinsics`` of a camera that is not the paper's downward one (any rigid
    mount, ``visionpf_ros.core.geometry.mount``), the perspective view: floor up to the horizon,
    the constant ``sky_color_rgb`` above it; ``mount`` is then unused.
    """

    TEXTURE_SIZE = 2048  # texels per side of the periodic floor texture

    def __init__(self, intrinsics: CameraIntrinsics, mount: CameraMount, line: GroundLine,
                 appearance: FloorAppearance = FloorAppearance(), encoding: str = "mono8",
                 path: Path | None = None,
                 extrinsics: CameraExtrinsics | None = None, world: World | None = None) -> None:
        """
        Render ``line``, or ``path`` when given (a curved tape; the line is then unused).

        With a ``world`` that is more than one plain tape on the uniform floor
        (``World.is_single_tape_world``), its tapes, floor, light and camera effects
        instead (``appearance`` then gives the uniform floor's texture and the image noise).
        """
        if encoding not in ENCODINGS:
            raise ValueError(f"encoding must be one of {ENCODINGS}, got {encoding!r}")
        self.intrinsics = intrinsics
        self.mount = mount
        self.line = line
        self.path = path
        self.appearance = appearance
        self.encoding = encoding
        a = appearance
        self.shape = (int(intrinsics.height), int(intrinsics.width))
        # The floor texture is band-limited (blotches >= 0.3 texture_scale), so it is
        # sampled on 2 x 2 pixel blocks and upscaled; the tape edges stay per pixel.
        self._floor_subsample = 2 if self.shape[0] % 2 == 0 and self.shape[1] % 2 == 0 else 1
        self.extrinsics = None if extrinsics is None or extrinsics.is_downward else extrinsics
        # the paper's downward camera: the mounting frame; any other: the body's (base_link)
        self._frame = mount if self.extrinsics is None else CameraMount(height=self.extrinsics.z)
        geometry_key = (intrinsics, mount.height if self.extrinsics is None else self.extrinsics,
                        self._floor_subsample)
        (x_m, y_m, self._x_floor, self._y_floor, self._sky, footprint, self._x_m, self._y_m,
         self._inv_footprint) = _cached(
            _GEOMETRY, CACHED_GEOMETRIES, geometry_key,
            lambda: _floor_geometry(intrinsics, mount, self.extrinsics, self._floor_subsample))
        self._view_radius = float(np.max(np.hypot(x_m, y_m)))  # floor seen around the camera
        self.world = None if world is None or world.is_single_tape_world else world
        if path is not None:
            self._init_path_blocks(x_m, y_m)
        # Texel no coarser than the finest pixel footprint (6.25 mm for the paper's camera,
        # so the 2048-texel texture repeats every 12.8 m, beyond the 4 m x 3 m view).
        self.texel = float(min(0.01, np.min(footprint)))
        if self.extrinsics is not None:  # sub-mm footprints near a low camera
            self.texel = max(self.texel, TILTED_MIN_TEXEL)
        # Stored relative to the floor level (mean 1) and scaled per channel when rendering.
        relative_contrast = a.floor_contrast / a.floor_intensity if a.floor_intensity > 0 else 0.0
        texture = (self.TEXTURE_SIZE, self.texel, a.texture_scale, relative_contrast, 1.0,
                   a.tile_size, a.seed)
        self._texture = _cached(_TEXTURES, CACHED_TEXTURES, ("periodic_texture",) + texture,
                                lambda: periodic_texture(*texture), disk=True)
        cols = np.arange(self.shape[1], dtype=np.float32)
        gain_row = 1.0 + a.brightness_gradient * ((cols - intrinsics.cx) / intrinsics.width)
        self._gain = None if a.brightness_gradient == 0.0 else np.broadcast_to(
            gain_row, self.shape).astype(np.float32)
        self._rng = np.random.default_rng(a.seed + 1)
        n_pix = self.shape[0] * self.shape[1] * (1 if encoding == "mono8" else 3)
        # A bank of Gaussian noise read at a random offset per frame: fresh normal
        # samples for 0.3 M pixels would cost several ms per frame.
        self._noise_bank = None
        if a.noise_sigma > 0:
            noise = (a.seed + 1, n_pix, a.noise_sigma)
            self._noise_bank, state = _cached(_NOISE, CACHED_TEXTURES, noise,
                                              lambda: _noise_bank(*noise))
            self._rng.bit_generator.state = state  # as if the bank had been drawn here
        self._n_pix = n_pix
        self._channel_order = None if encoding == "mono8" else \
            ((0, 1, 2) if encoding == "rgb8" else (2, 1, 0))
        if encoding == "mono8":
            self._floor_levels = (a.floor_intensity,)
            self._tape_levels = (a.tape_intensity,)
        else:
            floor_rgb = tuple(a.floor_color_rgb) or (a.floor_intensity,) * 3
            tape_rgb = tuple(a.tape_color_rgb) or (a.tape_intensity,) * 3
            order = (0, 1, 2) if encoding == "rgb8" else (2, 1, 0)
            self._floor_levels = tuple(float(floor_rgb[i]) for i in order)
            self._tape_levels = tuple(float(tape_rgb[i]) for i in order)
        sky_rgb = tuple(a.sky_color_rgb)
        self._sky_levels = ((0.299 * sky_rgb[0] + 0.587 * sky_rgb[1] + 0.114 * sky_rgb[2],)
                            if encoding == "mono8" else
                            tuple(float(sky_rgb[i]) for i in
                                  ((0, 1, 2) if encoding == "rgb8" else (2, 1, 0))))
        # per-frame work arrays (the returned image is always a new array)
        self._floor_small = np.empty(self._x_floor.shape, np.float32)
        self._floor_buf = np.empty(self.shape, np.float32)
        self._tmp = np.empty(self.shape, np.float32)
        self._cov = np.empty(self.shape, np.float32)
        self._map_x = np.empty(self._x_floor.shape, np.float32)
        self._map_y = np.empty(self._x_floor.shape, np.float32)
        if self.world is not None:
            self._init_world(self.world)

    def _init_world(self, world: World) -> None:
        """Bake the world's floor, light and tape distance fields; the camera's effects."""
        a, order = self.appearance, self._channel_order
        extent = world_extent(world, self._view_radius)
        # the smooth layers (baked floor, the tapes' wear pattern, light gain, specular light),
        # baked on one grid and sampled together, up to four channels per remap
        grid = self._smooth_grid = grid_over(extent, self.texel)
        layers: list[tuple[str, np.ndarray]] = []
        if world.floor.type != "uniform":
            rgb = _cached(_WORLD_LAYERS, CACHED_WORLD_LAYERS,
                          ("floor", floor_key(world.floor), grid),
                          lambda: baked_floor(world, grid), disk=True)
            floor = _channels_of(rgb, order)
            layers += [(f"floor{i}", floor if floor.ndim == 2 else floor[..., i])
                       for i in range(1 if floor.ndim == 2 else floor.shape[2])]
        if any(t.wear > 0.0 for t in world.tapes):
            layers.append(("wear", _cached(_WORLD_LAYERS, CACHED_WORLD_LAYERS,
                                           ("wear", 512, a.seed, grid),
                                           lambda: _wear_layer(a.seed, grid), disk=True)))
        if not world.lighting.is_uniform:
            gain, spec = _cached(_WORLD_LAYERS, CACHED_WORLD_LAYERS,
                                 ("light", world.lighting, grid),
                                 lambda: baked_light(world.lighting, grid), disk=True)
            layers.append(("gain", gain))
            if spec is not None:
                layers.append(("spec", spec))
        self._smooth = []  # (names, texture of up to 4 channels)
        for i in range(0, len(layers), 4):
            group = layers[i:i + 4]
            texture = group[0][1] if len(group) == 1 else cv2.merge([g[1] for g in group])
            self._smooth.append((tuple(g[0] for g in group), np.ascontiguousarray(texture)))
        self._tapes = []
        for tape in world.tapes:
            rgb = tape.colour
            levels = ((0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2],) if order is None
                      else tuple(float(rgb[i]) for i in order))
            grid = field = None
            if tape.path is not None:  # its own grid: the tape's extent, TAPE_TEXEL texels
                grid = grid_over(tape_extent(tape), max(min(self.texel, 0.005), TAPE_TEXEL))
                field = _cached(_WORLD_LAYERS, CACHED_WORLD_LAYERS,
                                ("tape", path_key(tape.path), tape.width, tape.gaps, grid),
                                lambda: baked_tape_distance(tape, grid), disk=True)
            self._tapes.append((tape, levels, grid, field))
        if self._tapes and any(t.path is not None for t in world.tapes):
            self._init_path_blocks(self._x_m.astype(np.float64), self._y_m.astype(np.float64))
        e = world.camera_effects
        h, w = self.shape
        if e.vignetting > 0.0:
            u = (np.arange(w, dtype=np.float32) - np.float32(self.intrinsics.cx)) / np.float32(w)
            v = (np.arange(h, dtype=np.float32) - np.float32(self.intrinsics.cy)) / np.float32(w)
            r2 = u[None, :] ** 2 + v[:, None] ** 2
            vignette = 1.0 - np.float32(e.vignetting) * r2 / np.float32(r2.max())
            self._gain = vignette if self._gain is None else self._gain * vignette
        self._shot_noise = e.shot_noise
        self._unit_noise = None
        self._exposure = e.motion_blur
        # the pixel shift per metre of floor motion, for the number of blur samples
        self._px_per_m = float(np.median(self._inv_footprint))

    # ---- geometry ---------------------------------------------------------------------
    def camera_pose(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """
        World position and yaw of the frame the pixel floor points are stored in.

        The downward camera's mounting frame, or base_link for any other mount.
        """
        m = self._frame
        return (x + m.d * math.cos(yaw + m.phi), y + m.d * math.sin(yaw + m.phi), yaw + m.beta)

    def tape_signed_distance(self, x: float, y: float, yaw: float,
                             out: np.ndarray | None = None,
                             line: GroundLine | None = None) -> np.ndarray:
        """
        Signed distance [m] of every pixel's floor point to the tape centre line.

        Positive on the line's left; H x W float32 (into ``out`` when given). ``line``: another
        straight tape than the renderer's.
        """
        line = self.line if line is None else line
        cx, cy, psi = self.camera_pose(x, y, yaw)
        c, s = math.cos(psi), math.sin(psi)
        nx, ny = -math.sin(line.heading), math.cos(line.heading)
        # n . (cam + R(psi) [X_m, Y_m] - q)
        coef_x = nx * c + ny * s
        coef_y = -nx * s + ny * c
        offset = nx * (cx - line.x0) + ny * (cy - line.y0)
        return cv2.addWeighted(self._x_m, coef_x, self._y_m, coef_y, offset, dst=out,
                               dtype=cv2.CV_32F)

    PATH_BLOCK = 8  # px: the curved tape's distance is first evaluated per 8 x 8 block

    def _init_path_blocks(self, x_m: np.ndarray, y_m: np.ndarray) -> None:
        """Pixel blocks for the curved path: centres, radii and the pixels of each block."""
        k = self.PATH_BLOCK
        h, w = self.shape
        if h % k or w % k:
            k = 1
        self._block = k
        bx = x_m.reshape(h // k, k, w // k, k).transpose(0, 2, 1, 3).reshape(-1, k * k)
        by = y_m.reshape(h // k, k, w // k, k).transpose(0, 2, 1, 3).reshape(-1, k * k)
        self._block_px, self._block_py = bx, by
        self._block_cx, self._block_cy = bx.mean(axis=1), by.mean(axis=1)
        self._block_r = np.max(np.hypot(bx - self._block_cx[:, None],
                                        by - self._block_cy[:, None]), axis=1)
        self._block_margin = float(1.0 / np.min(self._inv_footprint))  # one pixel footprint

    def tape_distance_to_path(self, x: float, y: float, yaw: float, path: Path | None = None,
                              width: float | None = None,
                              gaps: tuple[tuple[float, float], ...] = ()) -> np.ndarray:
        """
        Distance [m] of every pixel's floor point to the curved path's centre line.

        Unsigned, with square tape ends (``Path.distance_field``), exact where the tape can
        cover a pixel and a large value elsewhere; H x W float32. Blocks whose centre is
        farther from the tape than their radius plus the tape's half width are skipped.
        ``path``, ``width`` and ``gaps``: another tape than the renderer's.
        """
        path = self.path if path is None else path
        cx, cy, psi = self.camera_pose(x, y, yaw)
        half = 0.5 * (self.appearance.tape_width if width is None else width)
        # exact where a pixel can be covered (under half a width plus a pixel footprint)
        blocks = path.block_distance_field(
            self._block_px, self._block_py, (self._block_cx, self._block_cy, self._block_r),
            (cx, cy, psi), half, half + 2.0 * self._block_margin, gaps, far=1e3,
            dtype=np.float32)
        k, (h, w) = self._block, self.shape
        return np.ascontiguousarray(
            blocks.reshape(h // k, w // k, k, k).transpose(0, 2, 1, 3).reshape(h, w))

    def tape_coverage(self, x: float, y: float, yaw: float,
                      out: np.ndarray | None = None) -> np.ndarray:
        """
        Fraction of each pixel covered by the tape, H x W float32 in [0, 1].

        A linear ramp over one pixel footprint at the edges (anti-aliasing); into ``out``
        (straight line) when given.
        """
        if self.path is not None:
            dist = self.tape_distance_to_path(x, y, yaw)
        else:
            dist = self.tape_signed_distance(x, y, yaw, out)
            np.abs(dist, out=dist)
        # 0.5 + (w/2 - |dist|) / footprint, clipped to [0, 1]
        np.subtract(np.float32(0.5 * self.appearance.tape_width), dist, out=dist)
        np.multiply(dist, self._inv_footprint, out=dist)
        np.add(dist, np.float32(0.5), out=dist)
        np.clip(dist, 0.0, 1.0, out=dist)
        return dist

    # ---- image ----------------------------------------------------------------------
    def render(self, x: float, y: float, yaw: float, v: float = 0.0,
               w: float = 0.0) -> np.ndarray:
        """
        Return the image at the pose (x, y, yaw).

        ``v`` [m/s] and ``w`` [rad/s]: the robot's motion, which blurs a world's image when its
        camera has an exposure (``camera_effects.motion_blur``).
        """
        require_finite(x=x, y=y, yaw=yaw)
        if self.world is not None:
            return self._render_world(x, y, yaw, v, w)
        a = self.appearance
        cx, cy, psi = self.camera_pose(x, y, yaw)
        c, s = math.cos(psi), math.sin(psi)
        inv_texel = 1.0 / self.texel
        # World floor coordinates in texels (the texture wraps around).
        map_x = cv2.addWeighted(self._x_floor, c * inv_texel, self._y_floor, -s * inv_texel,
                                cx * inv_texel, dst=self._map_x, dtype=cv2.CV_32F)
        map_y = cv2.addWeighted(self._x_floor, s * inv_texel, self._y_floor, c * inv_texel,
                                cy * inv_texel, dst=self._map_y, dtype=cv2.CV_32F)
        if self._floor_subsample > 1:
            floor = cv2.remap(self._texture, map_x, map_y, cv2.INTER_LINEAR,
                              dst=self._floor_small, borderMode=cv2.BORDER_WRAP)
            floor = cv2.resize(floor, (self.shape[1], self.shape[0]), dst=self._floor_buf,
                               interpolation=cv2.INTER_LINEAR)
        else:
            floor = cv2.remap(self._texture, map_x, map_y, cv2.INTER_LINEAR,
                              dst=self._floor_buf, borderMode=cv2.BORDER_WRAP)
        cov = self.tape_coverage(x, y, yaw, self._cov)
        channels = []
        tmp = self._tmp
        for floor_level, tape_level in zip(self._floor_levels, self._tape_levels):
            # floor_level * tex * (1 - cov) + tape_level * cov
            img = floor * np.float32(floor_level) if len(self._floor_levels) > 1 else \
                np.multiply(floor, np.float32(floor_level), out=floor)
            np.subtract(np.float32(tape_level), img, out=tmp)
            np.multiply(cov, tmp, out=tmp)
            img += tmp
            channels.append(img)
        if self._sky is not None:
            for img, level in zip(channels, self._sky_levels):
                img[self._sky] = level
        img = channels[0] if len(channels) == 1 else cv2.merge(channels)
        if a.blur_sigma > 0.0:
            img = cv2.GaussianBlur(img, (0, 0), a.blur_sigma)
        if self._gain is not None:
            if img.ndim == 3:
                img *= self._gain[..., None]
            else:
                img *= self._gain
        if self._noise_bank is not None:
            start = int(self._rng.integers(0, self._n_pix))
            img += self._noise_bank[start:start + self._n_pix].reshape(img.shape)
        else:
            img += np.float32(0.5)  # round to nearest on conversion
        np.clip(img, 0.0, 255.0, out=img)
        return img.astype(np.uint8)

    # ---- worlds (sim_node.world) -----------------------------------------------------
    MAX_BLUR_SAMPLES = 8

    def _world_map(self, grid: Grid, x: float, y: float, yaw: float,
                   sub: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Texel coordinates on ``grid`` of every pixel's floor point (or of 2 x 2 blocks)."""
        cx, cy, psi = self.camera_pose(x, y, yaw)
        c, s = math.cos(psi), math.sin(psi)
        inv = 1.0 / grid.texel
        fx, fy = (self._x_floor, self._y_floor) if sub else (self._x_m, self._y_m)
        map_x = cv2.addWeighted(fx, c * inv, fy, -s * inv, (cx - grid.x0) * inv - 0.5,
                                dtype=cv2.CV_32F)
        map_y = cv2.addWeighted(fx, s * inv, fy, c * inv, (cy - grid.y0) * inv - 0.5,
                                dtype=cv2.CV_32F)
        return map_x, map_y

    def _smooth_layer(self, texture: np.ndarray, grid: Grid, x: float, y: float, yaw: float,
                      border: int) -> list[np.ndarray]:
        """Sample a smooth layer (floor, light, wear) on 2 x 2 pixel blocks, then upscale."""
        map_x, map_y = self._world_map(grid, x, y, yaw, sub=True)
        out = cv2.remap(texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=border)
        if self._floor_subsample > 1:
            out = cv2.resize(out, (self.shape[1], self.shape[0]), interpolation=cv2.INTER_LINEAR)
        return [out] if out.ndim == 2 else list(cv2.split(out))

    def _world_tape_distance(self, grid: Grid, field: np.ndarray, width: float, x: float,
                             y: float, yaw: float) -> np.ndarray:
        """
        Distance [m] of every pixel to a tape, from its baked field (H x W float32).

        Sampled at the 8 x 8 pixel blocks' centres first; per pixel only in the blocks the
        tape can reach.
        """
        cx, cy, psi = self.camera_pose(x, y, yaw)
        c, s = math.cos(psi), math.sin(psi)
        inv = 1.0 / grid.texel
        ox, oy = (cx - grid.x0) * inv - 0.5, (cy - grid.y0) * inv - 0.5

        def sample(px: np.ndarray, py: np.ndarray) -> np.ndarray:
            # remap wants maps under 32767 rows and columns: the points in rows of 1024
            n = px.size
            pad = (-n) % 1024
            mx = np.pad(((c * inv) * px - (s * inv) * py + ox).ravel(), (0, pad))
            my = np.pad(((s * inv) * px + (c * inv) * py + oy).ravel(), (0, pad))
            out = cv2.remap(field, mx.astype(np.float32).reshape(-1, 1024),
                            my.astype(np.float32).reshape(-1, 1024), cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=FAR)
            return out.ravel()[:n].reshape(px.shape)

        coarse = sample(self._block_cx, self._block_cy)
        near = coarse <= self._block_r + 0.5 * width + 2.0 * self._block_margin + grid.texel
        k, (h, w) = self._block, self.shape
        blocks = np.full((h // k * (w // k), k * k), FAR, dtype=np.float32)
        if np.any(near):
            blocks[near] = sample(self._block_px[near], self._block_py[near])
        return np.ascontiguousarray(
            blocks.reshape(h // k, w // k, k, k).transpose(0, 2, 1, 3).reshape(h, w))

    def _world_scene(self, x: float, y: float, yaw: float) -> list[np.ndarray]:
        """Return the noise-free channels of a world at one pose (floor, tapes, light, sky)."""
        smooth: dict[str, np.ndarray] = {}
        for names, texture in self._smooth:
            smooth.update(zip(names, self._smooth_layer(texture, self._smooth_grid, x, y, yaw,
                                                        cv2.BORDER_REFLECT)))
        if "floor0" in smooth:
            channels = [smooth[f"floor{i}"] for i in range(len(self._floor_levels))]
        else:  # the uniform floor: today's periodic texture
            periodic = Grid(-0.5 * self.texel, -0.5 * self.texel, self.texel, (0, 0))
            floor = self._smooth_layer(self._texture, periodic, x, y, yaw, cv2.BORDER_WRAP)[0]
            channels = [floor * np.float32(level) for level in self._floor_levels]
        wear = smooth.get("wear")
        for tape, levels, grid, field in self._tapes:
            if field is not None:
                dist = self._world_tape_distance(grid, field, tape.width, x, y, yaw)
            else:
                dist = np.abs(self.tape_signed_distance(x, y, yaw, line=tape.line))
            cov = np.clip((np.float32(0.5 * tape.width) - dist) * self._inv_footprint
                          + np.float32(0.5), 0.0, 1.0)
            if tape.wear > 0.0 and wear is not None:
                # worn-through patches where the smooth noise exceeds a threshold that drops
                # with the wear
                threshold = np.float32(1.5 - 2.5 * tape.wear)
                cov *= 1.0 - np.float32(0.85) * np.clip((wear - threshold) * 2.0, 0.0, 1.0)
            for img, level in zip(channels, levels):
                img += cov * (np.float32(level) - img)
        if "gain" in smooth:
            for img in channels:
                img *= smooth["gain"]
                if "spec" in smooth:
                    img += smooth["spec"]
        if self._sky is not None:
            for img, level in zip(channels, self._sky_levels):
                img[self._sky] = level
        return channels

    def _render_world(self, x: float, y: float, yaw: float, v: float, w: float) -> np.ndarray:
        """Render a world: the scene averaged over the exposure, then the camera's effects."""
        samples = 1
        if self._exposure > 0.0 and (v or w):
            shift = (abs(v) + abs(w) * 0.5 * self._view_radius) * self._exposure * self._px_per_m
            samples = int(min(self.MAX_BLUR_SAMPLES, max(1, math.ceil(shift))))
        if samples == 1:
            channels = self._world_scene(x, y, yaw)
        else:  # constant (v, w) over an exposure centred on the frame's time
            channels = None
            for k in range(samples):
                tau = self._exposure * ((k + 0.5) / samples - 0.5)
                yaw_k = yaw + w * tau
                if abs(w) > 1e-9:
                    x_k = x + v / w * (math.sin(yaw_k) - math.sin(yaw))
                    y_k = y - v / w * (math.cos(yaw_k) - math.cos(yaw))
                else:
                    x_k, y_k = x + v * tau * math.cos(yaw), y + v * tau * math.sin(yaw)
                scene = self._world_scene(x_k, y_k, yaw_k)
                channels = scene if channels is None else \
                    [total + one for total, one in zip(channels, scene)]
            channels = [c * np.float32(1.0 / samples) for c in channels]
        a = self.appearance
        img = channels[0] if len(channels) == 1 else cv2.merge(channels)
        if a.blur_sigma > 0.0:
            img = cv2.GaussianBlur(img, (0, 0), a.blur_sigma)
        if self._gain is not None:
            img *= self._gain[..., None] if img.ndim == 3 else self._gain
        if self._shot_noise > 0.0:  # signal-dependent: variance sigma^2 + shot x signal
            if self._unit_noise is None:
                key = (a.seed + 2, self._n_pix, 1.0)
                self._unit_noise, _ = _cached(_NOISE, CACHED_TEXTURES, key,
                                              lambda: _noise_bank(*key))
            start = int(self._rng.integers(0, self._n_pix))
            unit = self._unit_noise[start:start + self._n_pix].reshape(img.shape) - 0.5
            sigma = np.sqrt(np.float32(a.noise_sigma ** 2)
                            + np.float32(self._shot_noise) * np.clip(img, 0.0, 255.0))
            img += unit * sigma + np.float32(0.5)
        elif self._noise_bank is not None:
            start = int(self._rng.integers(0, self._n_pix))
            img += self._noise_bank[start:start + self._n_pix].reshape(img.shape)
        else:
            img += np.float32(0.5)
        np.clip(img, 0.0, 255.0, out=img)
        return img.astype(np.uint8)
