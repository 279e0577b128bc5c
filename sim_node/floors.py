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
Realistic, seeded floor and tape frames with exact ground truth (a line detector dataset).

Each frame is drawn from its own generator ``np.random.default_rng((seed, index))``, so a frame
does not depend on which other frames are generated. A frame is a camera (size 320x240 to
1280x720, focal length from a 60-115 deg field of view, plumb_bob distortion or none, height
above the floor, tilt) looking at a floor (wood planks, tiles with grout, carpet, concrete,
terrazzo, vinyl; textures defined in floor coordinates, so seams and grout are straight floor
lines seen in perspective) with a tape (dark on light, light on dark, coloured; worn edges,
ends inside the frame, occluded, crossed by a distractor tape) or with no tape, under
illumination gradients, hard shadows, specular spots and vignetting, through defocus or motion
blur, signal-dependent noise and JPEG, delivered as mono8, bgr8 or rgb8.

Ground truth: the tape's centre line (a straight floor line, hence a straight line in the
undistorted image) as two undistorted pixel points and as the features (rho, theta) of
``visionpf_ros.core.geometry.camera`` for the ideal (undistorted) intrinsics, direction of
travel towards the top of the image. No rclpy and none of the renderer's code (``render.py``):
geometry written from the camera model. The detector's tests and benchmark read these frames.

    from sim_node.floors import FloorFrames
    for frame in FloorFrames(seed=1).frames(300): ...

``FloorFrames(seed, **NARROW)`` draws only narrow tapes (4.5-8 px) on 640x480 and 1280x720
images (cameras up to 4 m high): the case where the detector's automatic pyramid level would
otherwise process the full resolution.

Scene frames, ``FloorFrames(seed, scenes=REALISTIC)`` (or ``NODE_SET``, or any ``Scenes``), are
another set drawn from their own generators ``(seed, index, 28)``: tapes 1-6 cm wide (12, 19,
24 and 50 mm common), downward cameras 0.3-1.5 m up and forward-tilted mounts (0.10-0.40 m up,
20-60 deg down, up to 0.15 m ahead of base_link; a wall beyond the floor near the horizon),
straight tapes, arcs of 0.3-3 m radius and S-bends (pieces of constant curvature,
``TapePath``), tapes ending in view, on the same floors and through the same lighting, optics
and sensor. Each frame tells the mount a user would set (``Frame.mount``: the parameters of
``visionpf_ros.core.geometry.mount``; ``NODE_SET`` draws half its frames with the true camera
1-2 deg and 0.5-1.5 cm off it) and its ``Truth``: the features (rho, theta) of the tape's
tangent at the reference point and the curvature there, in the camera the docs define (the
physical camera for a downward mount, the virtual downward camera for a tilted one; computed
from the geometry), the width, whether and how far ahead the tape ends, its centre points.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

FLOORS = ("wood", "tiles", "carpet", "concrete", "terrazzo", "vinyl")
SIZES = ((320, 240), (640, 480), (1280, 720))
TAPE_WIDTH_PX = (4.5, 40.0)   # at the image centre, drawn log-uniformly
MAX_CAMERA_HEIGHT = 1.5       # [m]
NARROW = dict(sizes=((640, 480), (1280, 720)), tape_width_px=(4.5, 8.0), max_camera_height=4.0)
ENCODINGS = ("mono8", "bgr8", "rgb8")
TAPES = ("dark", "light", "colour")
# nuisances a frame may have (several at once); "clean" frames have none
NUISANCES = ("gradient", "shadow", "specular", "vignetting", "defocus", "motion", "noise", "jpeg",
             "distortion", "tilt", "wear", "occlusion", "end", "distractor")
_TAPE_ONLY = ("wear", "occlusion", "end", "distractor")
DEV_SEED = 1            # tune on this one
FINAL_SEED = 20261213   # report on this one; never tune on it
LUMA = np.array([0.299, 0.587, 0.114])
TEXEL = 0.001           # [m] finest texture sample
TEX_SIZE = 2048         # texels per side (the textures repeat every 2.048 m)


@dataclass
class Frame:
    """One benchmark frame and its ground truth."""

    index: int
    image: np.ndarray                   # H x W (mono8) or H x W x 3 (bgr8 / rgb8) uint8
    encoding: str
    width: int
    height: int
    k: tuple[float, ...]                # CameraInfo K, row major
    d: tuple[float, ...]                # CameraInfo D (plumb_bob) or ()
    camera_height: float                # [m] above the floor (along the vertical)
    tape_width_m: float
    tape_width_px: float                # at the tape point nearest the image centre [px]
    # undistorted px, travel order
    truth_px: tuple[tuple[float, float], tuple[float, float]] | None
    groups: tuple[str, ...]
    info: dict = field(default_factory=dict)
    # scene frames (``FloorFrames(seed, scenes=...)``): the features' truth and the told mount
    truth: Truth | None = None
    mount: dict = field(default_factory=dict)   # MOUNT_PARAMETERS values a user would set

    @property
    def has_tape(self) -> bool:
        return self.truth_px is not None or self.truth is not None

    @property
    def tilted(self) -> bool:
        """Tell whether the camera is a forward-tilted mount (features of the virtual camera)."""
        return self.truth is not None and self.truth.camera == "virtual" or \
            self.mount.get("camera_pitch", math.pi / 2) != math.pi / 2

    @property
    def step(self) -> int:
        return self.width * (1 if self.image.ndim == 2 else 3)


# ---------------------------------------------------------------------------- scene frames
COMMON_TAPE_WIDTHS = (0.012, 0.019, 0.024, 0.05)   # [m] 12 mm, electrical, masking, marking
SHAPES = ("straight", "arc", "s-bend")
SHIPPED_TAPE_WIDTH = 0.05   # config/paper.yaml's tape_width_m: the width-ratio groups' unit
PATH_STEP = 0.002           # [m] between the path samples the truth is computed on
LEAD = 8.0                  # [m] of straight tape before and after the curved part


@dataclass(frozen=True)
class Scenes:
    """
    What scene frames draw: any tape width, downward and forward-tilted mounts, curves, ends.

    ``FloorFrames(seed, scenes=REALISTIC)`` (the floors benchmark) or ``NODE_SET`` (the node
    benchmark: groups of ``group_size`` frames share one mount, 4 of 5 groups tilted) or
    ``DOWNWARD`` (downward cameras only, like issue 28's held-out set 1).
    """

    tilted_fraction: float = 0.5
    shape_weights: tuple[float, float, float] = (0.4, 0.35, 0.25)   # SHAPES
    end_fraction: float = 0.2             # the tape ends ahead, in view
    tape_width_m: tuple[float, float] = (0.01, 0.06)   # log-uniform, or a COMMON_TAPE_WIDTHS
    common_width_fraction: float = 0.6
    downward_height: tuple[float, float] = (0.3, 1.5)  # [m], log-uniform
    tilted_height: tuple[float, float] = (0.10, 0.40)  # [m]
    tilted_pitch_deg: tuple[float, float] = (20.0, 60.0)   # below the horizontal
    tilted_offset: tuple[float, float] = (0.0, 0.15)   # [m] optical centre ahead of base_link
    radius_m: tuple[float, float] = (0.3, 3.0)          # arcs, log-uniform
    virtual_camera_height: float = 1.0   # h_v of the told mount (the tilted frames' features)
    group_size: int = 1                  # > 1: frames in groups sharing one mount
    mount_off_fraction: float = 0.0      # frames whose true mount is not the told one
    min_width_px: float = 3.0            # a downward tape at least this wide at the centre


REALISTIC = Scenes()
NODE_SET = Scenes(tape_width_m=(0.01, 0.05), shape_weights=(0.3, 0.4, 0.3), group_size=5,
                  mount_off_fraction=0.5)
# like issue 28's held-out set 1: downward cameras 0.4-1.2 m up, tapes 1-5 cm, mostly straight
DOWNWARD = Scenes(tilted_fraction=0.0, shape_weights=(0.85, 0.15, 0.0), end_fraction=0.1,
                  tape_width_m=(0.01, 0.05), downward_height=(0.4, 1.2), radius_m=(1.5, 4.0))


@dataclass(frozen=True)
class Truth:
    """
    A scene frame's ground truth, in the features' camera of docs/camera_mount.md.

    Downward mount: the physical camera ({Im} of ``geometry.camera``: the undistorted image
    plane at unit focal length, x = image up, y = image left; ``floor`` metres have their
    origin under the optical centre). Tilted mount: the virtual downward camera over
    base_link's origin at h_v (``mount.VirtualCamera``; floor metres are base_link's).
    (rho, theta, kappa) are the tangent's features at the reference point, the tape's point
    nearest the optical axis (docs/curved_paths.md), kappa the image-plane curvature.
    """

    camera: str                       # "physical" | "virtual"
    gamma: float                      # [1/m] image-plane units per floor metre
    rho: float
    theta: float                      # direction of travel [rad]
    kappa: float                      # image-plane curvature (kappa_g / gamma), > 0: left
    kappa_g: float                    # [1/m] the floor path's curvature there
    reference_m: tuple[float, float]  # the reference point on the floor [m]
    width_m: float
    shape: str                        # SHAPES
    ends_in_view: bool
    end_distance_m: float             # along the tape from the reference point; inf: no end
    visible_length_m: float           # tape seen in the image (before its end)
    path_m: np.ndarray                # (N, 2) centre points along travel [m], PATH_STEP apart


@dataclass(frozen=True)
class TapePath:
    """A tape's centre line: pieces of constant curvature from a start pose (x, y, heading)."""

    start: tuple[float, float, float]
    pieces: tuple[tuple[float, float], ...]   # (curvature [1/m], length [m])

    @property
    def length(self) -> float:
        return float(sum(length for _, length in self.pieces))

    def _piece_starts(self) -> list[tuple[float, float, float, float]]:
        """Start (x, y, heading, s) of every piece."""
        x, y, psi = self.start
        out, s = [], 0.0
        for kappa, length in self.pieces:
            out.append((x, y, psi, s))
            x, y, psi = _advance(x, y, psi, kappa, length)
            s += length
        return out

    def poses(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading, curvature) at arc lengths ``s`` (clipped to the path)."""
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        x, y, psi, kap = (np.zeros_like(s) for _ in range(4))
        for (x0, y0, p0, s0), (kappa, length) in zip(self._piece_starts(), self.pieces):
            sel = (s >= s0) & (s <= s0 + length)
            xs, ys, ps = _advance(x0, y0, p0, kappa, s[sel] - s0)
            x[sel], y[sel], psi[sel], kap[sel] = xs, ys, ps, kappa
        return x, y, psi, kap

    def coordinates(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arc length and signed offset (> 0 left of travel) of floor points (float32 arrays)."""
        best = np.full(x.shape, np.inf, np.float32)
        s_out = np.zeros(x.shape, np.float32)
        d_out = np.zeros(x.shape, np.float32)
        for (x0, y0, p0, s0), (kappa, length) in zip(self._piece_starts(), self.pieces):
            c, sn = np.float32(math.cos(p0)), np.float32(math.sin(p0))
            dx, dy = x - np.float32(x0), y - np.float32(y0)
            if kappa == 0.0:
                along = dx * c + dy * sn
                lateral = -dx * sn + dy * c
                inside = (along >= -1e-4) & (along <= length + 1e-4)
            else:
                r = 1.0 / abs(kappa)
                sign = np.float32(math.copysign(1.0, kappa))
                # the centre is on the left for a left turn; the start radius points back at it
                vx, vy = dx + sn * sign * np.float32(r), dy - c * sign * np.float32(r)
                rx, ry = sn * sign, -c * sign          # centre -> start point, unit
                ang = np.arctan2(sign * (rx * vy - ry * vx), rx * vx + ry * vy)
                along = ang * np.float32(r)     # in (-pi r, pi r]: the arc is < 180 deg
                lateral = sign * (np.float32(r) - np.hypot(vx, vy))
                inside = (along >= -1e-4) & (along <= length + 1e-4)
            dist = np.where(inside, np.abs(lateral), np.inf)
            take = dist < best
            best = np.where(take, dist, best)
            s_out = np.where(take, along + np.float32(s0), s_out)
            d_out = np.where(take, lateral, d_out)
        return s_out, d_out


def _advance(x, y, psi, kappa: float, ds):
    """Pose after ``ds`` [m] of constant curvature ``kappa`` from (x, y, psi)."""
    if kappa == 0.0:
        return x + ds * np.cos(psi), y + ds * np.sin(psi), psi + 0.0 * ds
    p1 = psi + kappa * ds
    return x + (np.sin(p1) - np.sin(psi)) / kappa, y - (np.cos(p1) - np.cos(psi)) / kappa, p1


def _path_through(rng: np.random.Generator, shape: str, q: np.ndarray, heading: float,
                  radius: tuple[float, float]) -> tuple[TapePath, float]:
    """Draw a ``shape`` path through the floor point ``q`` at ``heading``; q's arc length."""
    def draw_radius() -> float:
        return math.exp(rng.uniform(math.log(radius[0]), math.log(radius[1])))
    if shape == "straight":
        curved: list[tuple[float, float]] = []
    elif shape == "arc":
        r = draw_radius()
        curved = [(rng.choice([-1.0, 1.0]) / r, r * math.radians(rng.uniform(45.0, 160.0)))]
    else:
        sign = rng.choice([-1.0, 1.0])
        r1, r2 = draw_radius(), draw_radius()
        curved = [(sign / r1, r1 * math.radians(rng.uniform(30.0, 120.0))),
                  (-sign / r2, r2 * math.radians(rng.uniform(30.0, 120.0)))]
    pieces = [(0.0, LEAD)] + [(float(k), float(length)) for k, length in curved] + [(0.0, LEAD)]
    total_curved = sum(length for _, length in curved)
    s_q = LEAD + rng.uniform(0.2, 0.8) * total_curved if curved else LEAD
    # the start pose: from q back to the start of its piece, then back along the earlier ones
    x, y, psi = float(q[0]), float(q[1]), heading
    s0 = 0.0
    for index, (kappa, length) in enumerate(pieces):
        if s0 + length >= s_q:
            x, y, psi = _advance(x, y, psi, kappa, -(s_q - s0))
            break
        s0 += length
    for kappa, length in reversed(pieces[:index]):
        x, y, psi = _advance(x, y, psi, kappa, -length)
    return TapePath((float(x), float(y), float(psi)), tuple(pieces)), s_q


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _periodic_noise(rng: np.random.Generator, sx: float, sy: float) -> np.ndarray:
    """Seamless Gaussian-filtered noise (zero mean, unit std) with blob sizes sx, sy [m]."""
    white = rng.standard_normal((TEX_SIZE, TEX_SIZE)).astype(np.float32)
    fy = np.fft.fftfreq(TEX_SIZE, d=TEXEL).astype(np.float32)[:, None]
    fx = np.fft.rfftfreq(TEX_SIZE, d=TEXEL).astype(np.float32)[None, :]
    spec = np.exp(-2.0 * math.pi ** 2 * ((sx * fx) ** 2 + (sy * fy) ** 2)).astype(np.float32)
    out = np.fft.irfft2(np.fft.rfft2(white) * spec, s=white.shape).astype(np.float32)
    out -= out.mean()
    return out / max(float(out.std()), 1e-9)


def _chips(rng: np.random.Generator) -> np.ndarray:
    """Terrazzo chips: random discs of random shade on 0 (periodic, 3 channels)."""
    img = np.zeros((TEX_SIZE, TEX_SIZE, 3), np.float32)
    n = 9000
    cx = rng.integers(0, TEX_SIZE, n)
    cy = rng.integers(0, TEX_SIZE, n)
    r = (rng.gamma(2.0, 1.6, n) + 1.5).astype(int)   # texels = mm
    shade = rng.uniform(-0.45, 0.45, (n, 3)) * rng.uniform(0.3, 1.0, (n, 1))
    shade += rng.uniform(-0.35, 0.35, (n, 1))
    for i in range(n):
        col = tuple(float(c) for c in shade[i])
        for ox in (-TEX_SIZE, 0, TEX_SIZE):       # wrap around the period
            for oy in (-TEX_SIZE, 0, TEX_SIZE):
                x, y = int(cx[i]) + ox, int(cy[i]) + oy
                if -r[i] <= x < TEX_SIZE + r[i] and -r[i] <= y < TEX_SIZE + r[i]:
                    cv2.ellipse(img, (x, y),
                                (int(r[i]), max(1, int(r[i] * rng.uniform(0.5, 1.0)))),
                                float(rng.uniform(0, 180)), 0, 360, col, -1, cv2.LINE_AA)
    return img


def _lens(rng: np.random.Generator, size: tuple[int, int], nuisances: set[str], clean: bool,
          hfov_deg: tuple[float, float]) -> tuple[float, float, float, tuple[float, ...]]:
    """Draw a lens: focal length [px], principal point and plumb_bob distortion (or none)."""
    w, h = size
    hfov = (math.radians(rng.uniform(*hfov_deg)) if not clean
            else math.radians(rng.uniform(70.0, 100.0)))
    f = (w / 2.0) / math.tan(hfov / 2.0)
    cx = (w - 1) / 2.0 + (0.0 if clean else rng.uniform(-0.02, 0.02) * w)
    cy = (h - 1) / 2.0 + (0.0 if clean else rng.uniform(-0.02, 0.02) * h)
    d: tuple[float, ...] = ()
    if "distortion" in nuisances:
        k1 = rng.uniform(-0.35, 0.05)
        k2 = rng.uniform(0.0, 0.12) if k1 < 0 else rng.uniform(-0.02, 0.0)
        d = (k1, k2, rng.uniform(-0.002, 0.002), rng.uniform(-0.002, 0.002), 0.0)
        r_max = math.hypot(w, h) / 2.0 / f
        # keep the radial map monotonic inside the image (a real calibration is)
        while 1 + 3 * d[0] * r_max ** 2 + 5 * d[1] * r_max ** 4 <= 0.2:
            d = (d[0] * 0.7,) + d[1:]
    return f, cx, cy, d


class _Textures:
    """Periodic texture bank with pyramids (one per generator)."""

    def __init__(self, seed: int) -> None:
        rng = np.random.default_rng((seed, 999_999))
        self.maps = {
            "fine": _periodic_noise(rng, 0.0007, 0.0007),
            "small": _periodic_noise(rng, 0.004, 0.004),
            "medium": _periodic_noise(rng, 0.02, 0.02),
            "large": _periodic_noise(rng, 0.12, 0.12),
            "grain": _periodic_noise(rng, 0.05, 0.0008),
            "chips": _chips(rng),
        }
        self.pyramids = {}
        for name, img in self.maps.items():
            levels = [img]
            for _ in range(5):
                levels.append(cv2.pyrDown(levels[-1]))
            self.pyramids[name] = levels

    def sample(self, name: str, x: np.ndarray, y: np.ndarray, footprint: float) -> np.ndarray:
        """Texture at floor coordinates x, y [m] (float32 arrays), low-passed to ``footprint``."""
        level = int(np.clip(math.floor(math.log2(max(footprint, 1e-9) / TEXEL)), 0, 5))
        tex = self.pyramids[name][level]
        inv = np.float32(1.0 / (TEXEL * 2 ** level))
        return cv2.remap(tex, x * inv, y * inv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)


def floor_albedo(textures: _Textures, rng: np.random.Generator, floor: str, fx_: np.ndarray,
                 fy_: np.ndarray, footprint: np.ndarray, fp_med: float, floor_rgb: np.ndarray,
                 clean: bool = False) -> np.ndarray:
    """
    Floor albedo of kind ``floor`` at floor coordinates (fx_, fy_) [m], H x W x 3 float32.

    In grey levels (``floor_rgb`` times the pattern); ``footprint`` [m] per point low-passes
    seams and grout; the pattern's own parameters are drawn from ``rng``.
    """
    tex = textures
    rel = np.ones(fx_.shape, np.float32)
    rgb_var = None
    seam_w = lambda w_m: np.maximum(footprint, np.float32(w_m))  # noqa: E731
    if clean:
        rel += np.float32(rng.uniform(0.01, 0.03)) * tex.sample("medium", fx_, fy_, fp_med)
    elif floor == "wood":
        pw = rng.uniform(0.08, 0.2)
        q = fy_ / np.float32(pw)
        plank = np.floor(q)
        shade = (np.sin(plank * 12.9898 + rng.uniform(0, 100)) * 43758.5453) % 1.0
        rel += np.float32(rng.uniform(0.08, 0.2)) * (shade.astype(np.float32) - 0.5)
        rel += np.float32(rng.uniform(0.04, 0.1)) \
            * tex.sample("grain", fx_, fy_ + plank * 0.37, fp_med)
        rel += np.float32(0.03) * tex.sample("medium", fx_, fy_, fp_med)
        # seams along the planks and staggered end joints
        seam = rng.uniform(0.001, 0.003)
        dq = np.abs(q - np.round(q)) * np.float32(pw)
        depth = np.float32(rng.uniform(0.3, 0.6))
        rel *= 1 - depth * np.clip(0.5 + (seam / 2 - dq) / seam_w(seam), 0, 1) * \
            np.clip(np.float32(seam) / footprint, 0, 1)
        length = rng.uniform(0.6, 1.5)
        stagger = (((np.sin(plank * 78.233) * 12345.678) % 1.0).astype(np.float32)
                   * np.float32(length))
        p = (fx_ + stagger) / np.float32(length)
        dp = np.abs(p - np.round(p)) * np.float32(length)
        rel *= 1 - depth * np.clip(0.5 + (seam / 2 - dp) / seam_w(seam), 0, 1) * \
            np.clip(np.float32(seam) / footprint, 0, 1)
    elif floor == "tiles":
        ts = rng.uniform(0.15, 0.6)
        grout = rng.uniform(0.003, 0.01)
        gx = np.abs(fx_ / np.float32(ts) - np.round(fx_ / np.float32(ts))) * np.float32(ts)
        gy = np.abs(fy_ / np.float32(ts) - np.round(fy_ / np.float32(ts))) * np.float32(ts)
        dg = np.minimum(gx, gy)
        cell = np.floor(fx_ / np.float32(ts)) * 31 + np.floor(fy_ / np.float32(ts))
        shade = ((np.sin(cell * 12.9898) * 43758.5453) % 1.0).astype(np.float32) - 0.5
        rel += np.float32(rng.uniform(0.02, 0.08)) * shade
        rel += np.float32(rng.uniform(0.01, 0.04)) * tex.sample("small", fx_, fy_, fp_med)
        g = (np.clip(0.5 + (grout / 2 - dg) / seam_w(grout), 0, 1)
             * np.clip(np.float32(grout) / footprint, 0, 1))
        grout_level = np.float32(rng.choice([rng.uniform(0.35, 0.75), rng.uniform(1.3, 2.2)]))
        rel = rel * (1 - g) + grout_level * g
    elif floor == "carpet":
        rel += np.float32(rng.uniform(0.1, 0.22)) * tex.sample("fine", fx_, fy_, fp_med)
        rel += np.float32(rng.uniform(0.03, 0.08)) * tex.sample("medium", fx_, fy_, fp_med)
        rel += np.float32(rng.uniform(0.0, 0.05)) * tex.sample("large", fx_, fy_, fp_med)
    elif floor == "concrete":
        rel += np.float32(rng.uniform(0.05, 0.12)) * tex.sample("medium", fx_, fy_, fp_med)
        rel += np.float32(rng.uniform(0.04, 0.1)) * tex.sample("large", fx_, fy_, fp_med)
        rel += np.float32(rng.uniform(0.03, 0.08)) * tex.sample("fine", fx_, fy_, fp_med)
        if rng.uniform() < 0.6:   # saw-cut expansion joints
            js = rng.uniform(0.6, 2.5)
            jw = rng.uniform(0.003, 0.008)
            dj = np.abs(fx_ / np.float32(js) - np.round(fx_ / np.float32(js))) * np.float32(js)
            rel *= 1 - np.float32(rng.uniform(0.3, 0.6)) \
                * np.clip(0.5 + (jw / 2 - dj) / seam_w(jw), 0, 1) \
                * np.clip(np.float32(jw) / footprint, 0, 1)
    elif floor == "terrazzo":
        chips = tex.sample("chips", fx_, fy_, fp_med)
        rgb_var = np.float32(rng.uniform(0.5, 1.0)) * chips
        rel += np.float32(0.02) * tex.sample("fine", fx_, fy_, fp_med)
    elif floor == "vinyl":
        rel += np.float32(rng.uniform(0.01, 0.04)) * tex.sample("medium", fx_, fy_, fp_med)
        rel += np.float32(rng.uniform(0.0, 0.03)) * tex.sample("small", fx_, fy_, fp_med)
        if rng.uniform() < 0.5:    # welded sheet seams
            ss = rng.uniform(1.0, 2.0)
            ds = np.abs(fy_ / np.float32(ss) - np.round(fy_ / np.float32(ss))) * np.float32(ss)
            rel *= 1 - np.float32(rng.uniform(0.1, 0.3)) \
                * np.clip(0.5 + (0.001 - ds) / seam_w(0.002), 0, 1)
    albedo = rel[..., None] * floor_rgb.astype(np.float32)[None, None, :]
    if rgb_var is not None:
        albedo *= 1 + rgb_var
    return albedo


@dataclass(frozen=True)
class Camera:
    """
    Pin-hole camera with plumb_bob distortion, ``height`` above the floor.

    Pitched by ``tilt`` and rolled by ``roll`` from looking straight down (image up = world +y).
    """

    width: int
    height_px: int
    f: float
    cx: float
    cy: float
    d: tuple[float, ...]
    height: float
    tilt: float
    roll: float

    @property
    def k(self) -> tuple[float, ...]:
        return (self.f, 0.0, self.cx, 0.0, self.f, self.cy, 0.0, 0.0, 1.0)

    @property
    def rotation(self) -> np.ndarray:
        """Return the rotation world-from-optical (columns: optical x, y, z in world)."""
        base = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
        ct, st = math.cos(self.tilt), math.sin(self.tilt)
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        rx = np.array([[1.0, 0.0, 0.0], [0.0, ct, -st], [0.0, st, ct]])
        ry = np.array([[cr, 0.0, sr], [0.0, 1.0, 0.0], [-sr, 0.0, cr]])
        return base @ rx @ ry

    def undistort_px(self, uv: np.ndarray) -> np.ndarray:
        """Distorted pixels (N x 2) -> undistorted normalised coordinates."""
        uv = np.asarray(uv, np.float64).reshape(-1, 1, 2)
        if not any(self.d):
            return ((uv.reshape(-1, 2) - [self.cx, self.cy]) / self.f)
        k = np.array(self.k).reshape(3, 3)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
        return cv2.undistortPoints(uv, k, np.array(self.d), None, None, None, crit).reshape(-1, 2)

    def distort_normalized(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        x, y = xy[:, 0], xy[:, 1]
        k1, k2, p1, p2, k3 = (tuple(self.d) + (0.0,) * 5)[:5]
        r2 = x * x + y * y
        rad = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.column_stack((self.f * xd + self.cx, self.f * yd + self.cy))

    def ray_to_floor(self, xn: np.ndarray,
                     yn: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Floor points (X, Y) [m] of normalised coordinates and the ray's downward component."""
        r = self.rotation.tolist()   # Python floats keep float32 arrays float32
        dx = r[0][0] * xn + r[0][1] * yn + r[0][2]
        dy = r[1][0] * xn + r[1][1] * yn + r[1][2]
        dz = r[2][0] * xn + r[2][1] * yn + r[2][2]
        s = self.height / np.maximum(-dz, 1e-6)
        return dx * s, dy * s, -dz

    def floor_to_undistorted_px(self, pts: np.ndarray) -> np.ndarray:
        """Floor points (N x 2) [m] -> undistorted pixels (N x 2); camera at (0, 0, height)."""
        pts = np.asarray(pts, np.float64).reshape(-1, 2)
        p = np.column_stack((pts, np.zeros(len(pts)))) - [0.0, 0.0, self.height]
        c = p @ self.rotation           # optical coordinates (R^T p)
        return np.column_stack((self.f * c[:, 0] / c[:, 2] + self.cx,
                                self.f * c[:, 1] / c[:, 2] + self.cy))


class FloorFrames:
    """Seeded generator of benchmark frames (see the module docstring)."""

    def __init__(self, seed: int = DEV_SEED, no_tape_fraction: float = 0.1,
                 clean_fraction: float = 0.1, sizes: tuple = SIZES,
                 tape_width_px: tuple[float, float] = TAPE_WIDTH_PX,
                 max_camera_height: float = MAX_CAMERA_HEIGHT,
                 scenes: Scenes | None = None) -> None:
        self.seed = seed
        self.scenes = scenes    # None: the straight-tape frames below; else scene frames
        self.no_tape_fraction = no_tape_fraction
        self.clean_fraction = clean_fraction
        self.sizes = tuple(sizes)
        self.tape_width_px = tape_width_px
        self.max_camera_height = max_camera_height
        self._tex = _Textures(seed)
        self._grids: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._noise = np.random.default_rng((seed, 999_998)).standard_normal(
            2 * 1280 * 720 * 3 + 1, dtype=np.float32)

    def frames(self, n: int, start: int = 0):
        """Frames ``start`` .. ``start + n - 1``; the kind of frame i depends only on (seed, i)."""
        for i in range(start, start + n):
            yield self.frame(i)

    # ------------------------------------------------------------------ sampling
    def frame(self, index: int) -> Frame:
        """Draw and render frame ``index``."""
        if self.scenes is not None:
            return self._scene_frame(self._draw_scene(index))
        rng, cam, floor, tape, encoding, nuisances, clean = self._draw(index)
        return self._render(index, rng, cam, floor, tape, encoding, nuisances, clean)

    def camera(self, index: int) -> Camera:
        """Return the camera of frame ``index`` without rendering the frame."""
        if self.scenes is not None:
            return self._draw_scene(index)["cam"]
        return self._draw(index)[1]

    def _draw(self, index: int) -> tuple:
        """Draw what frame ``index`` shows, its camera included (the generator ``rng`` goes on)."""
        rng = np.random.default_rng((self.seed, index))
        kind = rng.uniform()
        has_tape = kind >= self.no_tape_fraction
        clean = has_tape and kind < self.no_tape_fraction + self.clean_fraction
        if clean:
            floor = str(rng.choice(["vinyl", "concrete"]))
            size = (640, 480)
            encoding = str(rng.choice(ENCODINGS))
            nuisances: set[str] = set()
        else:
            floor = str(rng.choice(FLOORS))
            size = self.sizes[rng.integers(len(self.sizes))]
            encoding = str(rng.choice(ENCODINGS))
            pool = [n for n in NUISANCES if has_tape or n not in _TAPE_ONLY]
            nuisances = {n for n in pool if rng.uniform() < 0.22}
        tape = str(rng.choice(TAPES, p=[0.4, 0.3, 0.3])) if has_tape else "none"
        if tape == "colour" and encoding == "mono8" and rng.uniform() < 0.7:
            encoding = str(rng.choice(["bgr8", "rgb8"]))
        cam = self._camera(rng, size, nuisances, clean)
        return rng, cam, floor, tape, encoding, nuisances, clean

    def _camera(self, rng: np.random.Generator, size: tuple[int, int], nuisances: set[str],
                clean: bool) -> Camera:
        w, h = size
        f, cx, cy, d = _lens(rng, size, nuisances, clean, (60.0, 115.0))
        # the tape is 4.5-40 px wide at the image centre; the height follows from f
        lo, hi = self.tape_width_px
        width_px = math.exp(rng.uniform(math.log(lo), math.log(hi)))

        def height_for(f: float) -> float:
            return float(np.clip(f * 0.05 / width_px, 0.12, self.max_camera_height))
        height = height_for(f)
        tilt = roll = 0.0
        if "tilt" in nuisances:
            tilt = math.radians(rng.uniform(8.0, 25.0)) * rng.choice([-1.0, 1.0])
            roll = math.radians(rng.uniform(-5.0, 5.0))
        elif not clean:
            tilt, roll = (math.radians(v) for v in rng.uniform(-2.0, 2.0, 2))
        cam = Camera(w, h, float(f), float(cx), float(cy), d, height, float(tilt), float(roll))
        pixels = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1]], float)
        corners = cam.undistort_px(pixels)
        while True:  # every ray at least 15 deg below the horizon
            _, _, down = cam.ray_to_floor(corners[:, 0], corners[:, 1])
            if np.all(down / np.sqrt(1 + (corners ** 2).sum(axis=1)) >= 0.26):
                return cam
            if abs(cam.tilt) > 1e-6:
                cam = Camera(w, h, float(f), float(cx), float(cy), d, height, 0.8 * cam.tilt,
                             cam.roll)
                continue
            # level, and the lens still sees the horizon in its corners (a wide field of view
            # with barrel distortion): a narrower lens, the tape as wide as drawn
            f *= 1.05
            height = height_for(f)
            cam = Camera(w, h, float(f), float(cx), float(cy), d, height, 0.0, cam.roll)
            corners = cam.undistort_px(pixels)

    def _normalized_grid(self, cam: Camera) -> tuple[np.ndarray, np.ndarray]:
        """Undistorted normalised coordinates of every pixel centre (cached per camera)."""
        key = (cam.width, cam.height_px, cam.f, cam.cx, cam.cy, cam.d)
        if key not in self._grids:
            w, h = cam.width, cam.height_px
            if any(cam.d):
                step = 4
                gu = np.arange(0, w + step, step, dtype=np.float64)
                gv = np.arange(0, h + step, step, dtype=np.float64)
                uu, vv = np.meshgrid(gu, gv)
                n = cam.undistort_px(np.column_stack((uu.ravel(), vv.ravel())))
                n = n.reshape(len(gv), len(gu), 2)
                mx, my = np.meshgrid(np.arange(w, dtype=np.float32) / step,
                                     np.arange(h, dtype=np.float32) / step)
                xn = cv2.remap(n[..., 0].astype(np.float32), mx, my, cv2.INTER_CUBIC)
                yn = cv2.remap(n[..., 1].astype(np.float32), mx, my, cv2.INTER_CUBIC)
            else:
                xn, yn = np.meshgrid(
                    (np.arange(w, dtype=np.float32) - np.float32(cam.cx)) / np.float32(cam.f),
                    (np.arange(h, dtype=np.float32) - np.float32(cam.cy)) / np.float32(cam.f))
            if len(self._grids) > 16:
                self._grids.clear()
            self._grids[key] = (xn, yn)
        return self._grids[key]

    # ------------------------------------------------------------------ scene frames
    def _draw_scene(self, index: int) -> dict:
        """Draw what scene frame ``index`` shows: camera, mount, floor, tape and its path."""
        sc = self.scenes
        rng = np.random.default_rng((self.seed, index, 28))
        kind = rng.uniform()
        has_tape = kind >= self.no_tape_fraction
        grouped = sc.group_size > 1
        clean = has_tape and not grouped and kind < self.no_tape_fraction + self.clean_fraction
        # the camera and its mount: per group of frames (one robot) or per frame
        mrng = np.random.default_rng((self.seed, index // sc.group_size, 2800)) if grouped \
            else rng
        tilted = (index // sc.group_size) % 5 != 4 if grouped \
            else mrng.uniform() < sc.tilted_fraction
        size = (640, 480) if clean else SIZES[mrng.integers(len(SIZES))]
        lens_nuisances = {"distortion"} if not clean and mrng.uniform() < 0.22 else set()
        f, cx, cy, d = _lens(mrng, size, lens_nuisances, clean,
                             (55.0, 100.0) if tilted else (60.0, 115.0))
        if tilted:
            height = mrng.uniform(*sc.tilted_height)
            pitch = math.radians(mrng.uniform(*sc.tilted_pitch_deg))
            offset = mrng.uniform(*sc.tilted_offset)
        else:
            height, pitch, offset = 0.0, math.pi / 2, 0.0   # height: below, from the tape
        if clean:
            floor, encoding, nuisances = str(rng.choice(["vinyl", "concrete"])), \
                str(rng.choice(ENCODINGS)), set()
        else:
            floor = str(rng.choice(FLOORS))
            encoding = str(rng.choice(ENCODINGS))
            pool = [n for n in NUISANCES if n not in ("tilt", "end", "distortion")
                    and (has_tape or n not in _TAPE_ONLY)]
            nuisances = {n for n in pool if rng.uniform() < 0.22} | lens_nuisances
        tape = str(rng.choice(TAPES, p=[0.4, 0.3, 0.3])) if has_tape else "none"
        if tape == "colour" and encoding == "mono8" and rng.uniform() < 0.7:
            encoding = str(rng.choice(["bgr8", "rgb8"]))
        lo, hi = sc.tape_width_m
        common = rng.uniform() < sc.common_width_fraction
        width_m = (float(rng.choice(COMMON_TAPE_WIDTHS)) if common
                   else math.exp(rng.uniform(math.log(lo), math.log(hi))))
        width_m = float(np.clip(width_m, lo, hi))
        if not tilted and grouped:   # one robot's camera: the height is the group's
            height = math.exp(mrng.uniform(*np.log(sc.downward_height)))
        elif not tilted:   # log-uniform, redrawn until the tape is visible and not huge
            w_px_max = 0.25 * min(size)
            for _ in range(30):
                height = math.exp(rng.uniform(*np.log(sc.downward_height)))
                if sc.min_width_px <= f * width_m / height <= w_px_max:
                    break
            else:
                height = float(np.clip(f * width_m / sc.min_width_px, *sc.downward_height))
        told = dict(camera_height=float(height), camera_d=float(offset), camera_phi=0.0,
                    camera_beta=0.0, camera_pitch=float(pitch), camera_roll=0.0,
                    virtual_camera_height=float(sc.virtual_camera_height))
        mount_off = rng.uniform() < sc.mount_off_fraction
        true_height, true_pitch, roll = height, pitch, 0.0
        if mount_off:   # the robot's camera is not quite where the user says
            true_height += rng.uniform(0.005, 0.015) * rng.choice([-1.0, 1.0])
            true_pitch += math.radians(rng.uniform(0.5, 2.0)) * rng.choice([-1.0, 1.0])
        tilt = math.pi / 2 - true_pitch
        if not tilted and not clean:   # a downward camera is never exactly downward
            tilt, roll = (math.radians(v) for v in rng.uniform(-2.0, 2.0, 2))
        cam = Camera(size[0], size[1], float(f), float(cx), float(cy), d, float(true_height),
                     float(tilt), float(roll))
        out = dict(index=index, rng=rng, cam=cam, floor=floor, tape=tape, encoding=encoding,
                   nuisances=nuisances, clean=clean, tilted=tilted, width_m=width_m, told=told,
                   offset=float(offset), mount_off=mount_off,
                   mount_checked=sc.mount_off_fraction > 0, path=None)
        if has_tape:
            shape = "straight" if clean else str(rng.choice(SHAPES, p=sc.shape_weights))
            end = not clean and rng.uniform() < sc.end_fraction
            out.update(self._scene_path(rng, cam, tilted, float(offset), shape, end))
        return out

    def _to_features_floor(self, X, Y, offset: float):
        """Camera world floor (x right, y image up) -> the features' floor frame (fwd, left)."""
        return Y + offset, -X

    def _from_features_floor(self, x, y, offset: float):
        return -y, x - offset

    def _path_samples(self, cam: Camera, path: TapePath, offset: float) -> dict:
        """Path samples every PATH_STEP: floor points, visibility and image-plane points."""
        s = np.arange(0.0, path.length, PATH_STEP)
        x, y, psi, kap = path.poses(s)
        wx, wy = self._from_features_floor(x, y, offset)
        p = np.column_stack((wx, wy, np.full(len(s), -cam.height)))
        c = p @ cam.rotation
        front = c[:, 2] > 1e-6
        xy = np.where(front[:, None], c[:, :2] / np.maximum(c[:, 2:3], 1e-6), 1e3)
        uv = cam.distort_normalized(xy) if any(cam.d) else xy * cam.f + [cam.cx, cam.cy]
        depression = cam.height / np.linalg.norm(p, axis=1)
        # beyond the image's corners a distortion polynomial folds rays back into the image
        corners = cam.undistort_px(np.array([[0, 0], [cam.width - 1, 0], [0, cam.height_px - 1],
                                             [cam.width - 1, cam.height_px - 1]], float))
        r_max = 1.02 * float(np.max(np.hypot(corners[:, 0], corners[:, 1])))
        visible = front & (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1) & (uv[:, 1] >= 0) \
            & (uv[:, 1] <= cam.height_px - 1) & (np.hypot(xy[:, 0], xy[:, 1]) < r_max) \
            & (depression > math.sin(math.radians(4.0)))
        return dict(s=s, x=x, y=y, psi=psi, kappa=kap, visible=visible, xy_n=xy, uv=uv)

    def _scene_path(self, rng, cam: Camera, tilted: bool, offset: float, shape: str,
                    end: bool) -> dict:
        """Draw a path seen by ``cam`` whose reference point is on a visible piece."""
        sc = self.scenes
        w, h = cam.width, cam.height_px
        for attempt in range(40):
            kind = shape if attempt < 30 else "straight"
            u = rng.uniform(0.3, 0.7) * w
            v = rng.uniform(0.45, 0.85) * h if tilted else rng.uniform(0.3, 0.7) * h
            n = cam.undistort_px(np.array([[u, v]]))[0]
            qx, qy, down = cam.ray_to_floor(np.array(n[0]), np.array(n[1]))
            if float(down) / math.sqrt(1 + n @ n) < math.sin(math.radians(8.0)):
                continue
            q = np.array(self._to_features_floor(float(qx), float(qy), offset))
            heading = math.radians(rng.uniform(-35.0, 35.0) if tilted else rng.uniform(-80, 80))
            path, s_q = _path_through(rng, kind, q, heading, sc.radius_m)
            smp = self._path_samples(cam, path, offset)
            ref = self._reference(cam, path, smp, tilted, offset)
            if ref is None:
                continue
            vis = smp["visible"]
            i_q = int(round(s_q / PATH_STEP))
            if not vis[min(i_q, len(vis) - 1)]:
                continue
            lo = hi = i_q   # the visible run through q
            while lo > 0 and vis[lo - 1]:
                lo -= 1
            while hi < len(vis) - 1 and vis[hi + 1]:
                hi += 1
            run_px = float(np.linalg.norm(np.diff(smp["uv"][lo:hi + 1], axis=0), axis=1).sum())
            if run_px < 0.3 * min(w, h):
                continue
            # the reference point's piece must be seen (a detector cannot know the rest)
            starts = np.cumsum([0.0] + [length for _, length in path.pieces])
            piece = int(np.searchsorted(starts, ref["s"], side="right") - 1)
            seen = vis & (smp["s"] >= starts[piece]) & (smp["s"] <= starts[piece + 1])
            if not seen.any():
                continue
            s_a, s_b = float(smp["s"][lo]), float(smp["s"][hi])
            s_end = math.inf
            if end:
                e_lo = max(s_a + 0.3 * (s_b - s_a), ref["s"] + 0.05)
                e_hi = s_a + 0.75 * (s_b - s_a)
                if e_lo < e_hi:
                    s_end = float(rng.uniform(e_lo, e_hi))
            return dict(path=path, shape=kind, s_q=s_q, q=q, ref=ref, samples=smp,
                        visible_run=(s_a, min(s_b, s_end)), s_end=s_end)
        raise RuntimeError("no visible tape path")   # a straight line through q always is

    def _reference(self, cam: Camera, path: TapePath, smp: dict, tilted: bool,
                   offset: float) -> dict | None:
        """Tangent features and curvature at the path's point nearest the optical axis."""
        def image_plane(s: np.ndarray) -> np.ndarray:
            """Features' image-plane points of arc lengths ``s``."""
            x, y, _, _ = path.poses(s)
            if tilted:
                return np.column_stack((x, y)) / self.scenes.virtual_camera_height
            wx, wy = self._from_features_floor(x, y, offset)
            c = np.column_stack((wx, wy, np.full(len(x), -cam.height))) @ cam.rotation
            return np.column_stack((-c[:, 1] / c[:, 2], -c[:, 0] / c[:, 2]))   # {Im}
        s = smp["s"]
        if tilted:
            dist = np.hypot(smp["x"], smp["y"])
        else:
            front = smp["xy_n"][:, 0] < 1e2
            dist = np.where(front, np.hypot(smp["xy_n"][:, 0], smp["xy_n"][:, 1]), np.inf)
        i = int(np.argmin(dist))
        if i == 0 or i == len(s) - 1 or not np.isfinite(dist[i]):
            return None
        fine = np.linspace(s[i - 1], s[i + 1], 401)
        s_ref = float(fine[np.argmin(np.hypot(*image_plane(fine).T))])
        step = 1e-4
        p_m, p_0, p_p = image_plane(np.array([s_ref - step, s_ref, s_ref + step]))
        d1 = (p_p - p_m) / (2 * step)
        d2 = (p_p - 2 * p_0 + p_m) / step ** 2
        theta = math.atan2(d1[1], d1[0])
        rho = -math.sin(theta) * p_0[0] + math.cos(theta) * p_0[1]
        kappa = float((d1[0] * d2[1] - d1[1] * d2[0]) / np.hypot(*d1) ** 3)
        x, y, _, kappa_g = path.poses(np.array([s_ref]))
        gamma = 1.0 / (self.scenes.virtual_camera_height if tilted else cam.height)
        return dict(s=s_ref, rho=float(rho), theta=float(theta), kappa=kappa,
                    kappa_g=float(kappa_g[0]), point=(float(x[0]), float(y[0])), gamma=gamma,
                    p_im=p_0, t_im=d1 / np.hypot(*d1))

    def _scene_frame(self, draw: dict) -> Frame:
        """Render a drawn scene frame and its truth."""
        rng, cam = draw["rng"], draw["cam"]
        w, h = cam.width, cam.height_px
        xn, yn = self._normalized_grid(cam)
        X, Y, down = cam.ray_to_floor(xn, yn)
        down_unit = down / np.sqrt(1 + xn * xn + yn * yn)
        X = np.clip(X, -50.0, 50.0).astype(np.float32)   # rays at or above the horizon
        Y = np.clip(Y, -50.0, 50.0).astype(np.float32)
        footprint = np.minimum(cam.height / (cam.f * np.power(np.maximum(down, 1e-3), 1.5)),
                               0.5).astype(np.float32)
        floor_px = down_unit > math.sin(math.radians(4.0))
        fp_med = float(np.median(footprint[floor_px][::8])) if floor_px.any() else 0.01
        ang = rng.uniform(0, 2 * math.pi)
        ca, sa = math.cos(ang), math.sin(ang)
        ox, oy = rng.uniform(0, 2.048, 2)
        fx_ = (ca * X + sa * Y + np.float32(ox)).astype(np.float32)
        fy_ = (-sa * X + ca * Y + np.float32(oy)).astype(np.float32)
        tape, floor, nuisances = draw["tape"], draw["floor"], draw["nuisances"]
        tape_rgb, floor_rgb = self._colours(rng, tape)
        albedo = self._floor(rng, floor, fx_, fy_, footprint, fp_med, floor_rgb, draw["clean"])
        info: dict = dict(floor=floor, tape=tape, tilt_deg=math.degrees(cam.tilt), f=cam.f,
                          camera_height=cam.height,
                          luma_polarity="dark" if tape_rgb @ LUMA < floor_rgb @ LUMA else "light",
                          luma_contrast=float(tape_rgb @ LUMA - floor_rgb @ LUMA))
        truth = truth_px = None
        width_px = 0.0
        width_m = draw["width_m"]
        if tape != "none":
            albedo, truth, truth_px, width_px = self._scene_tape(rng, draw, X, Y, footprint,
                                                                 albedo, tape_rgb, info)
        if "occlusion" in nuisances and tape == "none":
            albedo = self._box(rng, cam, X, Y, albedo, None)
        if draw["tilted"]:   # a wall beyond the floor near the horizon
            wall = np.float32(rng.uniform(0.5, 1.1)) * floor_rgb.astype(np.float32)
            keep = _smoothstep((down_unit - np.float32(math.sin(math.radians(1.5))))
                               / np.float32(math.sin(math.radians(3.0))))[..., None]
            albedo = albedo * keep + wall[None, None, :] * (1 - keep)
        img = self._camera_image(rng, cam, albedo, floor, draw["encoding"], nuisances,
                                 draw["clean"], info)
        groups = ["all", f"floor:{floor}", f"size:{w}x{h}", f"enc:{draw['encoding']}"]
        groups.append("no tape" if tape == "none" else f"tape:{tape}")
        if draw["clean"]:
            groups.append("clean")
        groups.extend(sorted(nuisances))
        groups += _scene_groups(draw, truth)
        info.update(shape=draw.get("shape", ""), mount_off=draw["mount_off"])
        return Frame(draw["index"], img, draw["encoding"], w, h, cam.k, cam.d, cam.height,
                     width_m, width_px, truth_px, tuple(groups), info, truth, draw["told"])

    def _scene_tape(self, rng, draw: dict, X, Y, footprint, albedo, tape_rgb, info):
        """Draw the tape along its path; its truth."""
        cam, path, offset = draw["cam"], draw["path"], draw["offset"]
        width_m, ref, smp = draw["width_m"], draw["ref"], draw["samples"]
        fx, fy = self._to_features_floor(X, Y, np.float32(offset))
        along, lateral = path.coordinates(fx.astype(np.float32), fy.astype(np.float32))
        half_l = half_r = np.float32(width_m / 2)
        fp = float(np.median(footprint))
        if "wear" in draw["nuisances"]:
            amp = np.float32(rng.uniform(0.05, 0.15) * width_m)
            half_l = half_l + amp * self._tex.sample("small", along * 3.0, lateral * 0 + 0.3, fp)
            half_r = half_r + amp * self._tex.sample("small", along * 3.0, lateral * 0 + 1.1, fp)
        cover = np.minimum(np.clip(0.5 + (half_l + lateral) / footprint, 0, 1),
                           np.clip(0.5 + (half_r - lateral) / footprint, 0, 1))
        if "wear" in draw["nuisances"]:
            worn = self._tex.sample("medium", X * 0.7 + 0.5, Y * 0.7, fp)
            thr = np.float32(rng.uniform(0.6, 1.3))
            cover = cover * (1 - np.float32(rng.uniform(0.4, 0.8))
                             * _smoothstep((worn - thr) * 2.0))
        s_end = draw["s_end"]
        if math.isfinite(s_end):
            cover = cover * np.clip(0.5 + (np.float32(s_end) - along) / footprint, 0, 1)
        cover = cover.astype(np.float32)
        tape_tex = 1 + np.float32(0.03) * self._tex.sample("small", X, Y, fp)
        tape_alb = tape_tex[..., None] * tape_rgb.astype(np.float32)
        albedo = albedo + cover[..., None] * (tape_alb - albedo)
        # a straight distractor and a box, placed along the tape's visible run
        s_a, s_b = draw["visible_run"]
        s_q = draw["s_q"]
        x_q, y_q, psi_q, _ = path.poses(np.array([s_q]))
        q_w = np.array(self._from_features_floor(x_q[0], y_q[0], offset))
        t_w = np.array([-math.sin(psi_q[0]), math.cos(psi_q[0])])   # (fwd, left) -> (X, Y)
        if "distractor" in draw["nuisances"]:
            albedo = self._distractor(rng, cam, X, Y, footprint, albedo, q_w, t_w, s_a - s_q,
                                      s_b - s_q, width_m, tape_rgb, info)
        if "occlusion" in draw["nuisances"]:
            s_c = rng.uniform(s_a + 0.2 * (s_b - s_a), s_b - 0.2 * (s_b - s_a))
            xc, yc, psi_c, _ = path.poses(np.array([s_c]))
            centre = np.array(self._from_features_floor(xc[0], yc[0], offset))
            t_c = np.array([-math.sin(psi_c[0]), math.cos(psi_c[0])])
            albedo = self._box(rng, cam, X, Y, albedo, (centre, t_c, s_b - s_a, width_m))
        keep = smp["s"] <= s_end
        truth = Truth("virtual" if draw["tilted"] else "physical", ref["gamma"], ref["rho"],
                      ref["theta"], ref["kappa"], ref["kappa_g"], ref["point"], width_m,
                      draw["shape"], math.isfinite(s_end), s_end - ref["s"], s_b - s_a,
                      np.column_stack((smp["x"], smp["y"]))[keep][::int(0.005 / PATH_STEP)])
        # the tape's width in pixels where it is measured: the reference point (downward) or q
        s_w = ref["s"] if not draw["tilted"] else s_q
        xw, yw, psi_w, _ = path.poses(np.array([s_w]))
        nrm = np.array([-math.sin(psi_w[0]), math.cos(psi_w[0])]) * width_m / 2
        edges = np.array([[xw[0], yw[0]] - nrm, [xw[0], yw[0]] + nrm])
        e = cam.floor_to_undistorted_px(np.column_stack(self._from_features_floor(
            edges[:, 0], edges[:, 1], offset)))
        width_px = float(np.linalg.norm(e[1] - e[0]))
        truth_px = None
        if not draw["tilted"]:   # the tangent at the reference point in undistorted pixels
            pts = np.array([ref["p_im"] - 0.05 * ref["t_im"], ref["p_im"] + 0.05 * ref["t_im"]])
            truth_px = tuple((float(cam.f * -p[1] + cam.cx), float(cam.f * -p[0] + cam.cy))
                             for p in pts)
        info.update(reference_s=ref["s"], curvature_g=ref["kappa_g"])
        return albedo, truth, truth_px, width_px

    # ------------------------------------------------------------------ rendering
    def _render(self, index: int, rng: np.random.Generator, cam: Camera, floor: str, tape: str,
                encoding: str, nuisances: set[str], clean: bool) -> Frame:
        w, h = cam.width, cam.height_px
        xn, yn = self._normalized_grid(cam)
        X, Y, down = cam.ray_to_floor(xn, yn)
        X = X.astype(np.float32)
        Y = Y.astype(np.float32)
        # ground footprint of a pixel [m]: h / (f d_z^1.5) for the ray (x_n, y_n, 1) rotated
        footprint = (cam.height / (cam.f * np.power(down, 1.5))).astype(np.float32)
        fp_med = float(np.median(footprint[::8, ::8]))
        # random floor placement: offset and orientation of the pattern
        ang = rng.uniform(0, 2 * math.pi)
        ca, sa = math.cos(ang), math.sin(ang)
        ox, oy = rng.uniform(0, 2.048, 2)
        fx_ = (ca * X + sa * Y + np.float32(ox)).astype(np.float32)
        fy_ = (-sa * X + ca * Y + np.float32(oy)).astype(np.float32)

        tape_rgb, floor_rgb = self._colours(rng, tape)
        # H x W x 3
        albedo = self._floor(rng, floor, fx_, fy_, footprint, fp_med, floor_rgb, clean)
        info: dict = dict(floor=floor, tape=tape, tilt_deg=math.degrees(cam.tilt), f=cam.f,
                          camera_height=cam.height,
                          luma_polarity="dark" if tape_rgb @ LUMA < floor_rgb @ LUMA else "light",
                          luma_contrast=float(tape_rgb @ LUMA - floor_rgb @ LUMA))

        truth_px = None
        width_px = 0.0
        tape_width_m = 0.05
        if tape != "none":
            truth_px, width_px, albedo = self._tape(rng, cam, X, Y, footprint, albedo, tape_rgb,
                                                    tape_width_m, nuisances, info)
        if "occlusion" in nuisances and tape == "none":
            albedo = self._box(rng, cam, X, Y, albedo, None)
        img = self._camera_image(rng, cam, albedo, floor, encoding, nuisances, clean, info)
        groups = ["all", f"floor:{floor}", f"size:{w}x{h}", f"enc:{encoding}"]
        groups.append("no tape" if tape == "none" else f"tape:{tape}")
        if clean:
            groups.append("clean")
        groups.extend(sorted(nuisances))
        return Frame(index, img, encoding, w, h, cam.k, cam.d, cam.height, tape_width_m, width_px,
                     truth_px, tuple(groups), info)

    def _camera_image(self, rng, cam: Camera, albedo, floor: str, encoding: str,
                      nuisances: set[str], clean: bool, info: dict) -> np.ndarray:
        """Light, optics, sensor and codec: the albedo seen by the camera (uint8 image)."""
        w, h = cam.width, cam.height_px
        light = self._lighting(rng, w, h, nuisances, floor, cam)
        img = albedo * light[..., None]
        if "specular" in nuisances:
            img = self._specular(rng, img, w, h)
        img = self._optics(rng, img, nuisances, w)
        if encoding == "mono8":
            img = img @ LUMA.astype(np.float32)
        img = self._sensor(rng, img, nuisances, clean)
        if encoding == "bgr8":
            img = np.ascontiguousarray(img[..., ::-1])
        if "jpeg" in nuisances:
            q = int(rng.integers(25, 75))
            ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])
            img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED if img.ndim == 2 else cv2.IMREAD_COLOR)
            info["jpeg_quality"] = q   # (rgb8: the codec treats the channels alike)
        return img

    def _colours(self, rng: np.random.Generator, tape: str) -> tuple[np.ndarray, np.ndarray]:
        """(tape RGB, floor RGB) in [0, 255] of a well exposed frame."""
        hue = rng.dirichlet([4, 4, 4]) * 3.0          # floor tint around grey
        hue = 1.0 + 0.35 * (hue - 1.0)
        if tape == "dark":
            floor_l = rng.uniform(120, 215)
            tape_rgb = np.full(3, rng.uniform(18, 70)) * (1 + rng.uniform(-0.1, 0.1, 3))
        elif tape == "light":
            floor_l = rng.uniform(30, 115)
            tape_rgb = np.array(rng.choice([[235, 235, 230], [245, 240, 215], [240, 215, 70],
                                            [210, 215, 220]])) * rng.uniform(0.88, 1.0)
        else:
            floor_l = rng.uniform(60, 200)
            tape_rgb = np.array(rng.choice([[210, 40, 40], [40, 150, 70], [40, 80, 190],
                                            [235, 195, 40],
                                            [240, 120, 30], [150, 60, 170]]), dtype=float)
            tape_rgb *= rng.uniform(0.75, 1.05)
        floor_rgb = hue * floor_l / float(hue @ LUMA)
        return np.clip(tape_rgb, 0, 255), np.clip(floor_rgb, 0, 255)

    def _floor(self, rng, floor, fx_, fy_, footprint, fp_med, floor_rgb, clean) -> np.ndarray:
        """Floor albedo, H x W x 3 float32 in grey levels."""
        return floor_albedo(self._tex, rng, floor, fx_, fy_, footprint, fp_med, floor_rgb, clean)

    def _tape(self, rng, cam: Camera, X, Y, footprint, albedo, tape_rgb, width_m, nuisances, info):
        w, h = cam.width, cam.height_px
        # the centre line through a random pixel of the central region, random image direction
        u0, v0 = rng.uniform(0.25, 0.75) * w, rng.uniform(0.25, 0.75) * h
        alpha = rng.uniform(0, math.pi)
        p0n = cam.undistort_px(np.array([[u0, v0]]))[0]
        p0 = np.array([cam.f * p0n[0] + cam.cx, cam.f * p0n[1] + cam.cy])
        p1 = p0 + 20.0 * np.array([math.cos(alpha), math.sin(alpha)])
        q0 = np.array(cam.ray_to_floor(np.array(p0n[0]), np.array(p0n[1]))[:2], float)
        q1n = (p1 - [cam.cx, cam.cy]) / cam.f
        q1 = np.array(cam.ray_to_floor(np.array(q1n[0]), np.array(q1n[1]))[:2], float)
        t = (q1 - q0) / np.linalg.norm(q1 - q0)
        s_lo, s_hi = self._visible_range(cam, q0, t)
        cover, width_px = self._strip(rng, cam, X, Y, footprint, q0, t, width_m,
                                      "wear" in nuisances)
        if "end" in nuisances:
            frac = rng.uniform(0.25, 0.65)
            if rng.uniform() < 0.5:
                s_end = s_lo + frac * (s_hi - s_lo)
                along = (X - q0[0]) * t[0] + (Y - q0[1]) * t[1] - np.float32(s_end)
            else:
                s_end = s_hi - frac * (s_hi - s_lo)
                along = np.float32(s_end) - ((X - q0[0]) * t[0] + (Y - q0[1]) * t[1])
            cover *= np.clip(0.5 - along / footprint, 0, 1)
            info["visible_fraction"] = frac
            info["visible_range"] = (s_lo, s_end) if s_end < s_hi - frac * (s_hi - s_lo) + 1e-9 \
                and abs(s_end - (s_lo + frac * (s_hi - s_lo))) < 1e-9 else (s_end, s_hi)
        tape_tex = 1 + np.float32(0.03) * self._tex.sample("small", X, Y,
                                                           float(np.median(footprint)))
        tape_alb = tape_tex[..., None] * tape_rgb.astype(np.float32)
        albedo = albedo + cover[..., None] * (tape_alb - albedo)
        if "distractor" in nuisances:
            # the tape the robot follows stays the longer one: the distractor's length is
            # bounded by the main tape's visible part (which an end shortens)
            v_lo, v_hi = info.get("visible_range", (s_lo, s_hi))
            albedo = self._distractor(rng, cam, X, Y, footprint, albedo, q0, t, v_lo, v_hi,
                                      width_m, tape_rgb, info)
        if "occlusion" in nuisances:
            s_c = rng.uniform(s_lo + 0.2 * (s_hi - s_lo), s_hi - 0.2 * (s_hi - s_lo))
            albedo = self._box(rng, cam, X, Y, albedo, (q0 + s_c * t, t, (s_hi - s_lo), width_m))
        # truth: the centre line in undistorted pixels, travel towards the image top
        a, b = cam.floor_to_undistorted_px(np.array([q0 - 0.2 * cam.height * t,
                                                     q0 + 0.2 * cam.height * t]))
        if b[1] > a[1]:
            a, b = b, a
        return (tuple(a), tuple(b)), width_px, albedo

    def _visible_range(self, cam: Camera, q0, t) -> tuple[float, float]:
        """Along-line floor coordinates [m] of the centre line's visible chord around q0."""
        s = np.linspace(-6.0, 6.0, 4801) * cam.height
        pts = q0[None, :] + s[:, None] * t[None, :]
        p = np.column_stack((pts, np.zeros(len(s)))) - [0.0, 0.0, cam.height]
        c = p @ cam.rotation
        front = c[:, 2] > 1e-6
        xy = np.where(front[:, None], c[:, :2] / np.maximum(c[:, 2:3], 1e-6), 1e3)
        uv = cam.distort_normalized(xy) if any(cam.d) else xy * cam.f + [cam.cx, cam.cy]
        r2 = (xy ** 2).sum(axis=1)
        inside = front & (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1) & (uv[:, 1] >= 0) \
            & (uv[:, 1] <= cam.height_px - 1) & (r2 < 4.0)
        i0 = int(np.argmin(np.abs(s)))
        lo = hi = i0
        while lo > 0 and inside[lo - 1]:
            lo -= 1
        while hi < len(s) - 1 and inside[hi + 1]:
            hi += 1
        return float(s[lo]), float(s[hi])

    def _strip(self, rng, cam, X, Y, footprint, q0, t, width_m, wear) -> tuple[np.ndarray, float]:
        """Tape coverage in [0, 1] of every pixel (box-filtered edges) and its width in px."""
        n = np.array([-t[1], t[0]])
        dist = ((X - np.float32(q0[0])) * np.float32(n[0])
                + (Y - np.float32(q0[1])) * np.float32(n[1]))
        half_l = half_r = np.float32(width_m / 2)
        if wear:
            along = ((X - np.float32(q0[0])) * np.float32(t[0])
                     + (Y - np.float32(q0[1])) * np.float32(t[1]))
            fp = float(np.median(footprint))
            amp = np.float32(rng.uniform(0.05, 0.15) * width_m)
            half_l = half_l + amp * self._tex.sample("small", along * 3.0, dist * 0.0 + 0.3, fp)
            half_r = half_r + amp * self._tex.sample("small", along * 3.0, dist * 0.0 + 1.1, fp)
        cover = np.minimum(np.clip(0.5 + (half_l + dist) / footprint, 0, 1),
                           np.clip(0.5 + (half_r - dist) / footprint, 0, 1))
        if wear:
            worn = self._tex.sample("medium", X * 0.7 + 0.5, Y * 0.7, float(np.median(footprint)))
            thr = np.float32(rng.uniform(0.6, 1.3))
            cover = cover * (1 - np.float32(rng.uniform(0.4, 0.8))
                             * _smoothstep((worn - thr) * 2.0))
        # width at the point of the centre line nearest the image centre
        c = cam.undistort_px(np.array([[(cam.width - 1) / 2, (cam.height_px - 1) / 2]]))[0]
        qc = np.array(cam.ray_to_floor(np.array(c[0]), np.array(c[1]))[:2], float)
        qn = q0 + ((qc - q0) @ t) * t
        e = cam.floor_to_undistorted_px(np.array([qn - n * width_m / 2, qn + n * width_m / 2]))
        return cover.astype(np.float32), float(np.linalg.norm(e[1] - e[0]))

    def _distractor(self, rng, cam, X, Y, footprint, albedo, q0, t, s_lo, s_hi, width_m, tape_rgb,
                    info):
        """Add a second tape crossing (or branching off) the first, with a shorter visible part."""
        ang = math.radians(rng.uniform(25, 90)) * rng.choice([-1, 1])
        t2 = np.array([t[0] * math.cos(ang) - t[1] * math.sin(ang),
                       t[0] * math.sin(ang) + t[1] * math.cos(ang)])
        qx = q0 + rng.uniform(s_lo + 0.25 * (s_hi - s_lo), s_hi - 0.25 * (s_hi - s_lo)) * t
        cover, _ = self._strip(rng, cam, X, Y, footprint, qx, t2, width_m, False)
        if rng.uniform() < 0.5:
            t2 = -t2
        chord = s_hi - s_lo
        # visible length at most 60 % of the main tape's chord: it branches off or crosses at qx
        back = 0.0 if rng.uniform() < 0.5 else rng.uniform(0.1, 0.3) * chord
        ahead = rng.uniform(0.15, 0.3) * chord
        along = ((X - np.float32(qx[0])) * np.float32(t2[0])
                 + (Y - np.float32(qx[1])) * np.float32(t2[1]))
        cover *= np.clip(0.5 + (along + np.float32(back)) / footprint, 0, 1) \
            * np.clip(0.5 + (np.float32(ahead) - along) / footprint, 0, 1)
        rgb = tape_rgb if rng.uniform() < 0.5 else np.clip(tape_rgb[::-1] * rng.uniform(0.6, 1.2),
                                                           0, 255)
        info["distractor_deg"] = math.degrees(ang)
        return albedo + cover[..., None] * (rgb.astype(np.float32) - albedo)

    def _box(self, rng, cam, X, Y, albedo, on_tape) -> np.ndarray:
        """Add an object on the floor (a box seen from above), over the tape when ``on_tape``."""
        if on_tape is not None:
            centre, t, chord, width_m = on_tape
            length = rng.uniform(0.12, 0.35) * chord
            depth = max(rng.uniform(3.0, 8.0) * width_m, 0.1 * chord)
            ang = math.atan2(t[1], t[0]) + rng.uniform(-0.5, 0.5)
        else:
            c = cam.undistort_px(np.array([[rng.uniform(0.2, 0.8) * cam.width,
                                            rng.uniform(0.2, 0.8) * cam.height_px]]))[0]
            centre = np.array(cam.ray_to_floor(np.array(c[0]), np.array(c[1]))[:2], float)
            length = depth = rng.uniform(0.15, 0.4) * cam.height
            ang = rng.uniform(0, math.pi)
        ca, sa = math.cos(ang), math.sin(ang)
        a = ((X - np.float32(centre[0])) * np.float32(ca)
             + (Y - np.float32(centre[1])) * np.float32(sa))
        b = (-(X - np.float32(centre[0])) * np.float32(sa)
             + (Y - np.float32(centre[1])) * np.float32(ca))
        inside = ((np.abs(a) <= length / 2) & (np.abs(b) <= depth / 2)).astype(np.float32)
        inside = cv2.GaussianBlur(inside, (0, 0), 0.7)
        colour = rng.uniform(20, 230, 3).astype(np.float32)
        shade = 1 + np.float32(0.15) * (a / np.float32(max(length, 1e-3)))
        obj = shade[..., None] * colour
        return albedo + inside[..., None] * (obj - albedo)

    def _lighting(self, rng, w, h, nuisances, floor, cam) -> np.ndarray:
        u = (np.arange(w, dtype=np.float32) - np.float32(w / 2)) / np.float32(w)
        v = (np.arange(h, dtype=np.float32) - np.float32(h / 2)) / np.float32(w)
        uu, vv = np.meshgrid(u, v)
        light = np.full((h, w), np.float32(rng.uniform(0.85, 1.1)), np.float32)
        if "gradient" in nuisances:
            b = rng.uniform(0, 2 * math.pi)
            g = np.float32(rng.uniform(0.5, 1.1))
            light *= np.clip(1 + g * (np.float32(math.cos(b)) * uu + np.float32(math.sin(b)) * vv),
                             0.25, 2.0)
        if "vignetting" in nuisances:
            r2 = (uu ** 2 + vv ** 2) / np.float32(0.25 + 0.25 * (h / w) ** 2)
            light *= 1 - np.float32(rng.uniform(0.3, 0.6)) * r2
        if "shadow" in nuisances:
            mask = np.zeros((h, w), np.float32)
            n = int(rng.integers(3, 6))
            c = np.array([rng.uniform(0, w), rng.uniform(0, h)])
            angles = np.sort(rng.uniform(0, 2 * math.pi, n))
            radii = rng.uniform(0.3, 0.9, n) * w
            unit = np.column_stack((np.cos(angles), np.sin(angles)))
            poly = (c + unit * radii[:, None]).astype(np.int32)
            cv2.fillPoly(mask, [poly], 1.0)
            pen = rng.uniform(0.5, 3.0) * w / 640
            mask = cv2.GaussianBlur(mask, (0, 0), pen)
            light *= 1 - np.float32(rng.uniform(0.3, 0.65)) * mask
        return light

    def _specular(self, rng, img, w, h) -> np.ndarray:
        uu, vv = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
        spot = np.zeros((h, w), np.float32)
        for _ in range(int(rng.integers(1, 4))):
            cx, cy = rng.uniform(0, w), rng.uniform(0, h)
            s = rng.uniform(0.03, 0.12) * w
            spot += np.float32(rng.uniform(60, 260)) \
                * np.exp(-((uu - cx) ** 2 + (vv - cy) ** 2) / np.float32(2 * s * s))
        return img + spot[..., None]

    def _optics(self, rng, img, nuisances, w) -> np.ndarray:
        scale = w / 640
        if "defocus" in nuisances:
            r = rng.uniform(1.0, 3.0) * scale
            k = int(math.ceil(r)) * 2 + 1
            disk = np.zeros((k, k), np.float32)
            cv2.circle(disk, (k // 2, k // 2), int(round(r)), 1.0, -1, cv2.LINE_AA)
            img = cv2.filter2D(img, -1, disk / disk.sum())
        if "motion" in nuisances:
            length = rng.uniform(4.0, 14.0) * scale
            k = int(math.ceil(length)) | 1
            ker = np.zeros((k, k), np.float32)
            a = rng.uniform(0, math.pi)
            d = np.array([math.cos(a), math.sin(a)]) * (length / 2)
            c = np.array([k // 2, k // 2])
            cv2.line(ker, tuple(int(round(v)) for v in c - d), tuple(int(round(v)) for v in c + d),
                     1.0, 1, cv2.LINE_AA)
            img = cv2.filter2D(img, -1, ker / ker.sum())
        if not ("defocus" in nuisances or "motion" in nuisances):
            img = cv2.GaussianBlur(img, (0, 0), 0.5)    # optics are never perfectly sharp
        return img

    def _sensor(self, rng, img, nuisances, clean) -> np.ndarray:
        read = rng.uniform(6.0, 14.0) if "noise" in nuisances else rng.uniform(1.0, 3.0)
        shot = rng.uniform(0.1, 0.5) if "noise" in nuisances else rng.uniform(0.02, 0.1)
        if clean:
            read, shot = 2.0, 0.05
        sigma = np.sqrt(np.float32(read * read) + np.float32(shot) * np.clip(img, 0, 255))
        # unit normal samples from a bank at a random offset (fresh ones would cost 20 ms)
        n = img.size
        start = int(rng.integers(0, self._noise.size - n))
        img = img + sigma * self._noise[start:start + n].reshape(img.shape)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def _bin(value: float, edges: tuple[float, ...], fmt: str = "{:g}") -> str:
    """Label of the bin of ``value`` between consecutive ``edges`` (open at both ends)."""
    for lo, hi in zip(edges[:-1], edges[1:]):
        if value < hi:
            return f"{fmt.format(lo)}-{fmt.format(hi)}"
    return f">{fmt.format(edges[-1])}"


def _scene_groups(draw: dict, truth: Truth | None) -> list[str]:
    """List a scene frame's groups: mount, path shape, end, width ratio, height, pitch."""
    told = draw["told"]
    groups = ["mount:tilted" if draw["tilted"] else "mount:downward"]
    if draw["tilted"]:
        groups.append("height:" + _bin(told["camera_height"], (0.1, 0.2, 0.3, 0.4), "{:.2f}"))
        groups.append("pitch:" + _bin(math.degrees(told["camera_pitch"]), (20, 35, 50, 60)))
    else:
        groups.append("height:" + _bin(draw["cam"].height, (0.3, 0.5, 0.8, 1.2, 1.5)))
    if draw["mount_checked"]:
        groups.append("mount:off" if draw["mount_off"] else "mount:as told")
    if truth is not None:
        groups.append(f"path:{truth.shape}")
        groups.append("width:x" + _bin(truth.width_m / SHIPPED_TAPE_WIDTH,
                                       (0.0, 0.25, 0.33, 0.5, 0.7, 1.2)))
        if truth.ends_in_view:
            groups.append("end")
    return groups


def truth_features(frame: Frame) -> tuple[float, float] | None:
    """Ground-truth (rho, theta) of the ideal camera; None for a frame without tape."""
    if frame.truth_px is None:
        return None
    from visionpf_ros.core.geometry.camera import CameraIntrinsics, features_from_points

    k = frame.k
    ideal = CameraIntrinsics(frame.width, frame.height, k[0], k[4], k[2], k[5])
    p = ideal.pixels_to_image_plane(np.array(frame.truth_px))
    return features_from_points(p[0], p[1])


_BAKED_TEXTURES: dict[int, _Textures] = {}


def bake_floor(floor: str, seed: int, floor_rgb, x0: float, y0: float, texel: float,
               shape: tuple[int, int]) -> np.ndarray:
    """
    Bake a procedural floor into a texture: H x W x 3 float32 RGB grey levels.

    Texel (i, j) is the floor point (x0 + (j + 0.5) texel, y0 + (i + 0.5) texel) [m] of world
    coordinates, its seams anti-aliased for a footprint of one texel. The pattern (plank width,
    tile size, ...) is drawn from ``(seed, floor)``, so a world's floor is always the same.
    """
    if floor not in FLOORS:
        raise ValueError(f"floor must be one of {FLOORS}, got {floor!r}")
    if seed not in _BAKED_TEXTURES:
        _BAKED_TEXTURES.clear()  # one texture bank (about 100 MB) at a time
        _BAKED_TEXTURES[seed] = _Textures(seed)
    rng = np.random.default_rng((seed, FLOORS.index(floor)))
    h, w = shape
    fx_, fy_ = np.meshgrid(np.float32(x0) + (np.arange(w, dtype=np.float32) + 0.5)
                           * np.float32(texel),
                           np.float32(y0) + (np.arange(h, dtype=np.float32) + 0.5)
                           * np.float32(texel))
    footprint = np.full((h, w), np.float32(texel), np.float32)
    return floor_albedo(_BAKED_TEXTURES[seed], rng, floor, fx_, fy_, footprint, float(texel),
                        np.asarray(floor_rgb, dtype=float))
