"""Interaction matrix L_C (eq. 3-4) and the offset-camera form; virtual centred camera.

With the conventions of ``camera.py``: for a camera at the robot's centre,
``d/dt [rho, theta] = L_C [v, w]`` with ``L_C = [[gamma sin theta, 0], [0, -1]]``.

For a camera at (d cos phi, d sin phi) in the body frame, yawed by beta (derived in
docs/conventions.md; the paper's h(theta) entry is wrong in sign and trigonometry):

    rho_c   = rho_0 + h(theta_c),  h(theta_c) = gamma d sin(theta_c + beta - phi)
    theta_c = theta_0 - beta
    L_C     = [[gamma sin(theta_c + beta), -gamma d cos(theta_c + beta - phi)], [0, -1]]

where (rho_0, theta_0) are the features of a virtual camera at the centre, aligned
with the body: the laws are written for those.
"""
from __future__ import annotations

import math

import numpy as np

from .camera import CameraMount, wrap_angle


def h_offset(theta_c: float, gamma: float, mount: CameraMount) -> float:
    """h(theta_c) = gamma d sin(theta_c + beta - phi): rho offset of the mounted camera."""
    return gamma * mount.d * math.sin(theta_c + mount.beta - mount.phi)


def interaction_matrix(theta: float, gamma: float, mount: CameraMount | None = None) -> np.ndarray:
    """L_C at features (., theta) of the camera on ``mount`` (centred when None)."""
    if mount is None or mount.is_centred:
        return np.array([[gamma * math.sin(theta), 0.0], [0.0, -1.0]])
    psi = theta + mount.beta
    return np.array([[gamma * math.sin(psi), -gamma * mount.d * math.cos(psi - mount.phi)],
                     [0.0, -1.0]])


def to_virtual_centred(rho_c: float, theta_c: float, gamma: float,
                       mount: CameraMount) -> tuple[float, float]:
    """Features of the mounted camera -> features of the virtual centred, body-aligned camera."""
    return rho_c - h_offset(theta_c, gamma, mount), wrap_angle(theta_c + mount.beta)


def from_virtual_centred(rho_0: float, theta_0: float, gamma: float,
                         mount: CameraMount) -> tuple[float, float]:
    """Inverse of :func:`to_virtual_centred`."""
    theta_c = wrap_angle(theta_0 - mount.beta)
    return rho_0 + h_offset(theta_c, gamma, mount), theta_c
