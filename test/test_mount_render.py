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

"""The simulator's perspective view of any rigid mount, and its parameters."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim_node.config import PARAMETERS
from sim_node.render import FloorAppearance, FloorRenderer
from sim_node.simulation import Simulation
from visionpf_ros.core.geometry.camera import (CameraIntrinsics, CameraMount, GroundLine,
                                               line_features)
from visionpf_ros.core.geometry.mount import CameraExtrinsics, GroundProjection
from visionpf_ros.core.parameters import ParameterError

PAPER = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
TURTLE = CameraIntrinsics.from_fov(640, 480, math.radians(62.0))
TILTED = CameraExtrinsics(0.1, 0.0, 0.15, 0.0, math.radians(40.0), 0.0)
LINE = GroundLine.from_slope_intercept(1.0, 0.0, 1)
FLOOR, TAPE, SKY = 250.0, 10.0, 120.0
CLEAN = FloorAppearance(tape_intensity=TAPE, floor_intensity=FLOOR, floor_contrast=0.0,
                        noise_sigma=0.0, sky_color_rgb=(SKY, SKY, SKY))
# 0.2 m to the right of y = x, heading 20 deg towards it
START = (0.2 * math.sin(math.pi / 4), -0.2 * math.cos(math.pi / 4), math.radians(65.0))


def body_line(x: float, y: float, yaw: float, line: GroundLine) -> tuple[np.ndarray, float]:
    """Return the line in base_link: a point and its heading."""
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.array([line.x0 - x, line.y0 - y])
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]]), line.heading - yaw


def test_the_downward_mount_keeps_the_papers_render_bit_for_bit() -> None:
    mount = CameraMount(1.0, 0.1, 0.3, 0.05)
    look = FloorAppearance()
    old = FloorRenderer(PAPER, mount, LINE, look, "mono8").render(0.3, -1.2, 0.4)
    new = FloorRenderer(PAPER, mount, LINE, look, "mono8",
                        extrinsics=CameraExtrinsics.from_mount(mount)).render(0.3, -1.2, 0.4)
    assert np.array_equal(old, new)


@pytest.mark.parametrize("extrinsics", [TILTED, CameraExtrinsics(-0.05, 0.03, 0.3, 0.0,
                                                                 math.radians(25.0), 0.1)])
def test_tilted_view_draws_the_tape_where_the_homography_puts_it(extrinsics) -> None:
    """Per-row tape centres mapped to the floor lie on the true line (within 1 mm)."""
    img = FloorRenderer(TURTLE, CameraMount(extrinsics.z), LINE, CLEAN, "mono8",
                        extrinsics=extrinsics).render(*START).astype(float)
    cov = np.clip((FLOOR - img) / (FLOOR - TAPE), 0.0, 1.0)
    cov[cov < 0.02] = 0.0
    centres = []
    for v, row in enumerate(cov):
        idx = np.nonzero(row)[0]
        if idx.size >= 3 and idx[0] > 0 and idx[-1] < row.size - 1:
            centres.append((float(np.sum(idx * row[idx]) / np.sum(row[idx])), v))
    assert len(centres) > 100
    ground, hits = GroundProjection(extrinsics, TURTLE).pixels_to_ground(np.array(centres))
    assert hits.all()
    point, heading = body_line(*START, LINE)
    normal = np.array([-math.sin(heading), math.cos(heading)])
    off = (ground - point) @ normal
    assert np.max(np.abs(off)) < 1e-3


def test_sky_above_the_horizon_is_constant() -> None:
    ext = CameraExtrinsics(0.0, 0.0, 0.3, 0.0, math.radians(10.0), 0.0)
    img = FloorRenderer(TURTLE, CameraMount(0.3), LINE, CLEAN, "mono8",
                        extrinsics=ext).render(*START)
    a, b, c = GroundProjection(ext, TURTLE).horizon()
    u, v = np.meshgrid(np.arange(640.0), np.arange(480.0))
    s = a * (u - TURTLE.cx) / TURTLE.fx + b * (v - TURTLE.cy) / TURTLE.fy + c
    assert np.all(img[s < -1e-3] == round(SKY)) and np.all(img[s > 0.05] >= 9)
    assert np.count_nonzero(img[s > 1e-3] == round(SKY)) < 50  # the floor is not the sky


def sim_values(**overrides):
    values = PARAMETERS.defaults()
    values.update(image_width=640, image_height=480, fx=TURTLE.fx, fy=TURTLE.fy, cx=TURTLE.cx,
                  cy=TURTLE.cy, camera_height=0.15, camera_d=0.1, camera_pitch=math.radians(40),
                  virtual_camera_height=0.5, start_x=START[0], start_y=START[1],
                  start_yaw=START[2])
    values.update(overrides)
    return values


@pytest.mark.slow
def test_ground_truth_features_are_the_virtual_cameras() -> None:
    _, cfg = PARAMETERS.validate(sim_values())
    sim = Simulation(cfg)
    sensors = sim.sensors()
    assert sensors.image is not None and sensors.image.shape == (480, 640)
    assert sensors.features == pytest.approx(line_features(*START, LINE, CameraMount(0.5)))


@pytest.mark.parametrize("pitch", [-0.1, 0.0])
def test_a_mount_looking_up_is_rejected_at_start(pitch: float) -> None:
    with pytest.raises(ParameterError, match="camera_pitch.*looks up"):
        PARAMETERS.validate(sim_values(camera_pitch=pitch))
