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
Feature dynamics (eq. 3-4, the interaction matrix L_C) and the virtual centred camera.

With the conventions of ``camera.py``: for a camera at the robot's centre,
``d/dt [rho, theta] = L_C [v, w]`` with ``L_C = [[gamma sin theta, 0], [0, -1]]``.

For a camera at (d cos phi, d sin phi) in the body frame, yawed by beta (derived in
docs/conventions.md; the paper's h(theta) entry is wrong in sign and trigonometry):

    rho_c   = rho_0 + h(theta_c),  h(theta_c) = gamma d sin(theta_c + beta - phi)
    theta_c = theta_0 - beta
    L_C     = [[gamma sin(theta_c + beta), -gamma d cos(theta_c + beta - phi)], [0, -1]]

where (rho_0, theta_0) are the features of a virtual camera at the centre, aligned
with the body: the laws are written for those. :func:`feature_rates` is the one
implementation of eq. 3-4 (the laws, and the tests against finite differences, use it).

Curved paths (docs/curved_paths.md): (rho, theta) are the features of the path's tangent at
the point nearest the image-plane origin and kappa the image-plane curvature (kappa_im =
kappa_ground / gamma, positive when the path turns left). The Frenet form gives

    rho_dot   = gamma v sin(theta)
    theta_dot = -w + gamma v kappa cos(theta) / (1 + kappa rho)      (:func:`path_turn_rate`)

singular at 1 + kappa rho = 0 (the robot at the path's centre of curvature). With kappa = 0
every function here takes exactly the straight-line code path.
"""
from __future__ import annotations

import math

from ..geometry.camera import CameraMount, wrap_angle


# 1 + kappa rho below this: the nearest path point is (nearly) undefined
SINGULARITY_MARGIN = 1e-3


def frenet_factor(rho: float, kappa: float) -> float:
    """
    1 + kappa rho (= 1 + kappa_ground d): the Frenet denominator; ValueError near 0.

    It vanishes when the robot is at the path's centre of curvature (every path point is then
    equally near); negative beyond it.
    """
    factor = 1.0 + kappa * rho
    if not factor > SINGULARITY_MARGIN:
        raise ValueError(f"1 + kappa rho = {factor:.3g} <= {SINGULARITY_MARGIN}: the robot is at "
                         "or beyond the path's centre of curvature (kappa = "
                         f"{kappa:.3g}, rho = {rho:.3g})")
    return factor


def curvature_ratio(rho: float, theta: float, kappa: float) -> float:
    """
    Compute c = kappa cos(theta) / (1 + kappa rho): the path's turn per image-plane unit of travel.

    theta_dot = -w + gamma v c.
    """
    return kappa * math.cos(theta) / frenet_factor(rho, kappa)


def curvature_ratio_partials(rho: float, theta: float, kappa: float) -> tuple[float, float]:
    """(dc/drho, dc/dtheta) of :func:`curvature_ratio` at constant kappa."""
    factor = frenet_factor(rho, kappa)
    c = kappa * math.cos(theta) / factor
    return -kappa * c / factor, -kappa * math.sin(theta) / factor


def path_turn_rate(rho: float, theta: float, v: float, gamma: float, kappa: float) -> float:
    """
    Compute gamma v kappa cos(theta) / (1 + kappa rho): the turn rate of the path's tangent.

    The rate at which the tangent at the nearest point turns as the robot moves (kappa_ground
    times s_dot); 0 for a straight path.
    """
    return gamma * v * curvature_ratio(rho, theta, kappa)


def feature_rates(theta: float, v: float, w: float, gamma: float,
                  mount: CameraMount | None = None, rho: float = 0.0,
                  kappa: float = 0.0) -> tuple[float, float]:
    """
    Feature rates (rho_dot, theta_dot) = L_C [v, w] of the camera on ``mount``.

    At features (rho, theta) of a path of image-plane curvature kappa at the nearest point
    (rho matters only when kappa != 0); the virtual centred camera when ``mount`` is None.

    Linear in gamma: a law that needs c rho_dot may pass c gamma (the laws do, for
    delta_dot = delta' rho_dot, which keeps their floating-point order).
    """
    if mount is None or mount.is_centred:
        if kappa == 0.0:
            return gamma * v * math.sin(theta), -w
        return gamma * v * math.sin(theta), -w + path_turn_rate(rho, theta, v, gamma, kappa)
    if kappa != 0.0:
        raise ValueError("curved-path feature rates are implemented for the virtual centred "
                         "camera only (convert with to_virtual_centred first)")
    # rho_c = rho_0 + h(theta_c), theta_0 = theta_c + beta: differentiate along the motion
    rho_dot_0, theta_dot = feature_rates(theta + mount.beta, v, w, gamma)
    slope = gamma * mount.d * math.cos(theta + mount.beta - mount.phi)  # dh / dtheta_c
    return rho_dot_0 + slope * theta_dot, theta_dot


def rho_acceleration(theta: float, v: float, v_dot: float, theta_dot: float,
                     gamma: float) -> float:
    """
    Acceleration rho_ddot = gamma (v_dot sin(theta) + v cos(theta) theta_dot).

    The time derivative of eq. 3 at constant gamma (centred camera); linear in gamma like
    :func:`feature_rates`.
    """
    return gamma * (v_dot * math.sin(theta) + v * math.cos(theta) * theta_dot)


def h_offset(theta_c: float, gamma: float, mount: CameraMount) -> float:
    """h(theta_c) = gamma d sin(theta_c + beta - phi): rho offset of the mounted camera."""
    return gamma * mount.d * math.sin(theta_c + mount.beta - mount.phi)


def to_virtual_centred(rho_c: float, theta_c: float, gamma: float, mount: CameraMount,
                       kappa: float = 0.0) -> tuple[float, float]:
    """
    Features of the mounted camera -> features of the virtual centred, body-aligned camera.

    For a curved path (kappa != 0) the nearest point moves along the osculating circle
    (exact on arcs); the curvature itself is the same for both cameras.
    """
    if kappa == 0.0:
        return rho_c - h_offset(theta_c, gamma, mount), wrap_angle(theta_c + mount.beta)
    # the robot's centre in the camera's image frame: -gamma R(-beta) c_B
    cb, sb = math.cos(mount.beta), math.sin(mount.beta)
    cx, cy = mount.d * math.cos(mount.phi), mount.d * math.sin(mount.phi)
    qx, qy = -gamma * (cb * cx + sb * cy), -gamma * (-sb * cx + cb * cy)
    rho0, theta0 = features_seen_from(rho_c, theta_c, kappa, qx, qy)
    return rho0, wrap_angle(theta0 + mount.beta)


def features_seen_from(rho: float, theta: float, kappa: float, qx: float,
                       qy: float) -> tuple[float, float]:
    """
    Features of the osculating circle (rho, theta, kappa) seen from the point (qx, qy).

    Same image-plane axes, so only the origin moves. theta changes continuously by the angle
    the nearest point sweeps on the circle (no wrap). kappa != 0.
    """
    radius = 1.0 / abs(kappa)
    sign = 1.0 if kappa > 0.0 else -1.0
    s, c = math.sin(theta), math.cos(theta)
    # centre of curvature: nearest point rho n plus n / kappa, n = (-sin, cos) the left normal
    centre_x, centre_y = -s * (rho + 1.0 / kappa), c * (rho + 1.0 / kappa)
    rx, ry = qx - centre_x, qy - centre_y
    dist = math.hypot(rx, ry)
    if dist == 0.0:
        raise ValueError("the point is the centre of curvature: the nearest point is undefined")
    # unit vector from the centre to the old nearest point is -sign n
    ux0, uy0 = sign * s, -sign * c
    swept = math.atan2(ux0 * ry - uy0 * rx, ux0 * rx + uy0 * ry)
    return sign * (dist - radius), theta + swept
