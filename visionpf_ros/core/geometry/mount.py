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
Any rigid camera mount: extrinsics, the ground-plane homography and the virtual camera.

Frames (docs/camera_mount.md has the derivation and the figures' conventions):

* ``base_link`` (REP-103): origin at the robot's centre on the floor, x forward, y left,
  z up. The floor is z = 0.
* Camera body frame (REP-103): origin at the optical centre, x along the optical axis,
  y left, z up. Its orientation in ``base_link`` is R = Rz(yaw) Ry(pitch) Rx(roll);
  pitch > 0 looks down (pitch = 90 deg looks straight down).
* Optical frame (REP-103 ``*_optical``): x right in the image, y down, z along the optical
  axis: x_opt = -y_cam, y_opt = -z_cam, z_opt = x_cam. Normalised coordinates
  (x_n, y_n) = (x_opt / z_opt, y_opt / z_opt); pixels through ``CameraIntrinsics``.

The paper's downward camera (``camera.CameraMount``: height h, optical centre at
(d cos phi, d sin phi), yawed by beta) is the mount (d cos phi, d sin phi, h, roll 0,
pitch 90 deg, yaw beta): :meth:`CameraExtrinsics.from_mount`. With it the optical frame's
(x_n, y_n) are ``camera.optical_to_image_plane``'s, so nothing changes for that camera.

The *virtual camera* (:class:`VirtualCamera`) is the one the laws are written for: a
downward camera over the robot's centre, aligned with the body, at height h_v, so
gamma = 1 / h_v and a ground point (X, Y) of ``base_link`` is at gamma (X, Y) in its image
plane {Im}. Its features do not depend on the real mount.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from .camera import CameraIntrinsics, CameraMount, GroundLine, features_from_points
from ..parameters import ParameterSet, ParamSpec
from ..validation import require_finite, require_positive

# Optical frame axes in the camera body frame (columns: x_opt, y_opt, z_opt).
_CAM_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
DOWNWARD_PITCH = math.pi / 2
# A ray is taken to meet the floor when it points down by at least this much (unit ray).
_MIN_DOWN = 1e-6


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (REP-103 fixed-axis roll, pitch, yaw)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class CameraExtrinsics:
    """Pose of the optical centre in ``base_link``: position [m] and roll, pitch, yaw [rad]."""

    x: float = 0.0
    y: float = 0.0
    z: float = 1.0
    roll: float = 0.0
    pitch: float = DOWNWARD_PITCH
    yaw: float = 0.0

    def __post_init__(self) -> None:
        require_finite(x=self.x, y=self.y, roll=self.roll, pitch=self.pitch, yaw=self.yaw)
        require_positive(z=self.z)

    @classmethod
    def from_mount(cls, mount: CameraMount, roll: float = 0.0,
                   pitch: float = DOWNWARD_PITCH) -> "CameraExtrinsics":
        """Build the paper's mount (h, d, phi, beta), tilted by ``roll`` and ``pitch``."""
        return cls(mount.d * math.cos(mount.phi), mount.d * math.sin(mount.phi), mount.height,
                   roll, pitch, mount.beta)

    @property
    def is_downward(self) -> bool:
        """Tell whether this is the paper's downward camera (pitch exactly 90 deg, no roll)."""
        return self.pitch == DOWNWARD_PITCH and self.roll == 0.0

    @property
    def position(self) -> np.ndarray:
        """Return the optical centre (x, y, z) in base_link [m]."""
        return np.array([self.x, self.y, self.z])

    @property
    def body_from_optical(self) -> np.ndarray:
        """Rotation taking optical-frame vectors to ``base_link``."""
        return rotation_rpy(self.roll, self.pitch, self.yaw) @ _CAM_FROM_OPTICAL

    @property
    def optical_axis(self) -> np.ndarray:
        """Return the unit optical axis in ``base_link``."""
        return self.body_from_optical[:, 2]


class GroundProjection:
    """
    The floor seen through one mount and one camera: ground <-> image, horizon, footprint.

    The ground plane z = 0 of ``base_link`` and the normalised image are related by the
    homography ``H`` (:attr:`ground_to_normalized`): [x_n, y_n, 1] ~ H [X, Y, 1] with
    H = R^T [e1, e2, -c] (R = ``body_from_optical``, c the optical centre). Pixels add K and
    the plumb_bob distortion of ``intrinsics``.
    """

    def __init__(self, extrinsics: CameraExtrinsics, intrinsics: CameraIntrinsics) -> None:
        self.extrinsics = extrinsics
        self.intrinsics = intrinsics
        r = extrinsics.body_from_optical
        self._r = r
        self._c = extrinsics.position
        opt_from_body = r.T
        self.ground_to_normalized = opt_from_body @ np.column_stack(
            (np.eye(3)[:, 0], np.eye(3)[:, 1], -self._c))
        self.normalized_to_ground = np.linalg.inv(self.ground_to_normalized)

    # ---- rays and points ----------------------------------------------------------------
    def ray_down(self, xy_n: np.ndarray) -> np.ndarray:
        """Downward component (-z in ``base_link``) of the rays (x_n, y_n, 1), N values."""
        xy_n = np.asarray(xy_n, dtype=float).reshape(-1, 2)
        return -(self._r[2, 0] * xy_n[:, 0] + self._r[2, 1] * xy_n[:, 1] + self._r[2, 2])

    def normalized_to_ground_points(self, xy_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Floor points (N x 2, ``base_link``) of normalised points, and which rays hit it."""
        xy_n = np.asarray(xy_n, dtype=float).reshape(-1, 2)
        rays = self._r @ np.vstack((xy_n.T, np.ones(len(xy_n))))  # 3 x N in base_link
        hits = -rays[2] > _MIN_DOWN * np.linalg.norm(rays, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(hits, -self._c[2] / rays[2], np.nan)
        return np.column_stack((self._c[0] + t * rays[0], self._c[1] + t * rays[1])), hits

    def ground_to_normalized_points(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised image points of floor points (N x 2), and which are in front of it."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        p = self.ground_to_normalized @ np.vstack((xy.T, np.ones(len(xy))))
        front = p[2] > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.column_stack((p[0] / p[2], p[1] / p[2])), front

    def ground_to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """(Distorted) pixels of floor points in front of the camera (N x 2)."""
        n, front = self.ground_to_normalized_points(xy)
        if not np.all(front):
            raise ValueError("a ground point is behind the camera")
        return self.intrinsics.normalized_to_pixels(n)

    def pixels_to_ground(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Floor points of (distorted) pixels (undistorted first), and which rays hit it."""
        return self.normalized_to_ground_points(self.intrinsics.pixels_to_normalized(uv))

    # ---- horizon and visible ground -----------------------------------------------------
    def horizon(self) -> tuple[float, float, float]:
        """
        Return the horizon in normalised coordinates: a x_n + b y_n + c = 0.

        Rays with a x_n + b y_n + c > 0 point below it (at the floor).
        """
        return -float(self._r[2, 0]), -float(self._r[2, 1]), -float(self._r[2, 2])

    def border_pixels(self, samples: int = 64) -> np.ndarray:
        """Pixels along the image border, clockwise from the top-left corner."""
        w, h = self.intrinsics.width - 1.0, self.intrinsics.height - 1.0
        t = np.linspace(0.0, 1.0, samples, endpoint=False)
        return np.vstack((np.column_stack((t * w, 0 * t)), np.column_stack((w + 0 * t, t * h)),
                          np.column_stack(((1 - t) * w, h + 0 * t)),
                          np.column_stack((0 * t, (1 - t) * h))))

    def visible_ground_range(self) -> tuple[float, float]:
        """
        Nearest and farthest forward distance X [m] of the floor in view.

        Inf for the farthest when the horizon is in the image. Raises ValueError when the
        camera looks up or no floor is in view.
        """
        axis = self.extrinsics.optical_axis
        if axis[2] >= 0.0:
            e = self.extrinsics
            raise ValueError(f"camera mount looks up or level (pitch {e.pitch:.3f} rad, roll "
                             f"{e.roll:.3f} rad): the optical axis must point at the floor "
                             "(pitch > 0 looks down)")
        ground, hits = self.pixels_to_ground(self.border_pixels())
        if not np.any(hits):
            raise ValueError("camera mount sees no floor below the horizon")
        far = math.inf if not np.all(hits) else float(np.max(ground[:, 0]))
        # The nearest floor point is on the border too (X is linear along floor lines).
        return float(np.min(ground[hits, 0])), far

    def check_lookahead(self, max_lookahead: float) -> tuple[float, float]:
        """
        (nearest, max_lookahead) after checking that the look-ahead is in view.

        ValueError unless nearest < max_lookahead <= farthest visible floor.
        """
        near, far = self.visible_ground_range()
        require_positive(max_lookahead=max_lookahead)
        if max_lookahead > far:
            raise ValueError(f"max_lookahead {max_lookahead:.3f} m is beyond the visible floor "
                             f"(it ends {far:.3f} m ahead of base_link)")
        if max_lookahead <= near:
            raise ValueError(f"max_lookahead {max_lookahead:.3f} m is nearer than the visible "
                             f"floor (it starts {near:.3f} m ahead of base_link)")
        return near, max_lookahead

    def pixel_ground_points(
            self, subsample: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Floor point under every pixel centre (H x W arrays X, Y) and the floor mask.

        With ``subsample`` = k, under the centres of k x k pixel blocks.
        """
        intr = self.intrinsics
        w, h = int(intr.width) // subsample, int(intr.height) // subsample
        offset = (subsample - 1) / 2.0
        u, v = np.meshgrid(np.arange(w, dtype=np.float64) * subsample + offset,
                           np.arange(h, dtype=np.float64) * subsample + offset)
        n = intr.pixels_to_normalized(np.column_stack((u.ravel(), v.ravel())))
        return self.normalized_grid_to_ground(n[:, 0].reshape(h, w), n[:, 1].reshape(h, w))

    def normalized_grid_to_ground(self, x_n: np.ndarray, y_n: np.ndarray
                                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Floor points (X, Y arrays like x_n) of normalised coordinates and the floor mask."""
        pts, hits = self.normalized_to_ground_points(np.column_stack((x_n.ravel(),
                                                                      y_n.ravel())))
        shape = np.shape(x_n)
        return pts[:, 0].reshape(shape), pts[:, 1].reshape(shape), hits.reshape(shape)


@dataclass(frozen=True)
class VirtualCamera:
    """
    The paper's camera the laws are written for: downward over the robot's centre.

    Aligned with the body, at height ``height`` [m]: gamma = 1 / height, and a floor point
    (X, Y) of ``base_link`` is at gamma (X, Y) in its image plane {Im}.
    """

    height: float = 1.0

    def __post_init__(self) -> None:
        require_positive(height=self.height)

    @property
    def gamma(self) -> float:
        """Return gamma = 1 / h_v [1/m]."""
        return 1.0 / self.height

    @property
    def mount(self) -> CameraMount:
        """Return the paper's camera model of the virtual camera (centred, aligned)."""
        return CameraMount(height=self.height)

    def features_from_ground_points(self, p_start: Sequence[float],
                                    p_end: Sequence[float]) -> tuple[float, float]:
        """(rho, theta) of the floor line through two ``base_link`` points, start to end."""
        g = self.gamma
        return features_from_points(g * np.asarray(p_start, float), g * np.asarray(p_end, float))

    def line_in_body(self, rho: float, theta: float) -> GroundLine:
        """Return the floor line in ``base_link`` of the features (rho, theta)."""
        s = rho * self.height  # signed distance [m]
        return GroundLine(-s * math.sin(theta), s * math.cos(theta), theta)


def rotate_line_about(rho: float, theta: float, angle: float, pivot_x: float,
                      pivot_y: float) -> tuple[float, float]:
    """
    Features (rho, theta) of the line turned by ``angle`` about an image-plane point.

    A yaw error of the believed mount turns the floor seen by -(beta_true - beta_believed)
    about the optical centre (docs/camera_mount.md, section 5); turning it back by the
    estimate is this map. The pivot is in the features' image-plane units (gamma times
    base_link metres: for the virtual camera the optical centre's (x, y) / h_v, which a
    height error leaves unchanged): theta' = theta + angle and
    rho' = rho + (n(theta') - n(theta)) . pivot, with n(theta) the left normal.
    """
    theta_new = theta + angle
    d_rho = ((-math.sin(theta_new) + math.sin(theta)) * pivot_x
             + (math.cos(theta_new) - math.cos(theta)) * pivot_y)
    return rho + d_rho, theta_new


@dataclass(frozen=True)
class MountConfig:
    """What :data:`MOUNT_PARAMETERS` describe: the mount, its tilt and the virtual camera."""

    mount: CameraMount = CameraMount()
    extrinsics: CameraExtrinsics = CameraExtrinsics()
    virtual: VirtualCamera = VirtualCamera()

    @property
    def features_mount(self) -> CameraMount:
        """
        Return the camera whose features the laws see.

        The mount itself for the paper's downward camera, else the virtual downward camera
        over the robot's centre (docs/camera_mount.md).
        """
        return self.mount if self.extrinsics.is_downward else self.virtual.mount


def _build_mount(values: Mapping[str, Any]) -> MountConfig:
    mount = CameraMount(values["camera_height"], values["camera_d"], values["camera_phi"],
                        values["camera_beta"])
    return MountConfig(mount,
                       CameraExtrinsics.from_mount(mount, values["camera_roll"],
                                                   values["camera_pitch"]),
                       VirtualCamera(values["virtual_camera_height"]))


# The one declaration of the camera mount's parameters. The nodes declare the ones they use
# (``mount_specs``): the simulator's is the true mount, the detector's the believed one, the
# controller's and the visualizer's the camera of the features (the virtual camera's for a
# tilted mount). A parameter file writes them once, in a section for every node (``/**/*``).
MOUNT_PARAMETERS: ParameterSet[MountConfig] = ParameterSet((
    ParamSpec("camera_height", 1.0, "h: height of the optical centre above the floor "
              "(gamma = 1/h for a downward camera)", "m", 0.01, 100.0),
    ParamSpec("camera_d", 0.0, "d: distance of the optical centre from the robot's centre "
              "(base_link's origin)", "m", 0.0, 100.0),
    ParamSpec("camera_phi", 0.0, "phi: bearing of the optical centre in the body frame", "rad",
              -math.pi, math.pi),
    ParamSpec("camera_beta", 0.0, "beta: yaw of the camera frame from the body frame", "rad",
              -math.pi, math.pi),
    ParamSpec("camera_pitch", DOWNWARD_PITCH, "pitch of the camera (REP-103, x along the "
              "optical axis): pi/2 = straight down (the paper), less = tilted forward", "rad",
              -math.pi, math.pi),
    ParamSpec("camera_roll", 0.0, "roll of the camera about its optical axis", "rad",
              -math.pi, math.pi),
    ParamSpec("virtual_camera_height", 1.0, "h_v of the virtual downward camera over the "
              "robot's centre whose features a tilted mount publishes (gamma = 1/h_v)", "m",
              0.01, 100.0),
), _build_mount)


def mount_specs(*names: str, read_only: bool) -> tuple[ParamSpec, ...]:
    """Return the specs of :data:`MOUNT_PARAMETERS` a node declares, live or read-only."""
    return MOUNT_PARAMETERS.select(*names, read_only=read_only)
