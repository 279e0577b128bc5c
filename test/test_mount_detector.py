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

"""The tape through a tilted mount: the floor view, the virtual camera's features (core, node)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.logging import LoggingSeverity

from sim_node.render import FloorAppearance, FloorRenderer
from test_detector_node import Rig, assert_no_line, camera_info, image_msg
from visionpf_ros.core.geometry.camera import (CameraIntrinsics, CameraMount, GroundLine,
                                               line_features)
from visionpf_ros.core.line_detection import DetectorConfig, FloorMount, LineDetector
from visionpf_ros.core.vision.feature_pipeline import FeaturePipeline
from visionpf_ros.core.vision.settings import MOUNT_PARAMETERS, NODE_PARAMETERS
from visionpf_ros.core.geometry.mount import CameraExtrinsics

REPO = Path(__file__).resolve().parent.parent
TURTLE = CameraIntrinsics.from_fov(640, 480, math.radians(62.0))
TILTED = CameraExtrinsics(0.1, 0.0, 0.15, 0.0, math.radians(40.0), 0.0)
LINE = GroundLine.from_slope_intercept(1.0, 0.0, 1)
VIRTUAL_H = 0.5


def pose_seeing(offset: float, angle: float, x_ref: float = 0.3) -> tuple[float, float, float]:
    """Robot pose that sees LINE at lateral ``offset`` at X = x_ref, heading ``angle``."""
    yaw = LINE.heading - angle
    c, s = math.cos(yaw), math.sin(yaw)
    return LINE.x0 - (c * x_ref - s * offset), LINE.y0 - (s * x_ref + c * offset), yaw


def detector(lookahead: float = 0.4, extrinsics: CameraExtrinsics = TILTED) -> LineDetector:
    return LineDetector(DetectorConfig(camera_height=extrinsics.z),
                        FloorMount(extrinsics, VIRTUAL_H, lookahead))


def finding(reason: str):
    """Mark a check the floor pipeline fails today (issue 28): it must start to pass."""
    return pytest.mark.xfail(strict=True, reason=f"floor pipeline finding (issue 28): {reason}")


@pytest.mark.parametrize("distortion", [(), (-0.05, 0.01, 0.0, 0.0, 0.0)])
@finding("no line on some default-sim frames of the tilted.yaml mount (confidence 0.12-0.14; "
         "bench_mount: 24/40 found, p90 48 mm)")
def test_virtual_features_within_3_mm_and_0_3_deg(distortion) -> None:
    intr = CameraIntrinsics(640, 480, TURTLE.fx, TURTLE.fy, TURTLE.cx, TURTLE.cy, distortion)
    renderer = FloorRenderer(intr, CameraMount(0.15), LINE, FloorAppearance(), "mono8",
                             extrinsics=TILTED)
    det = detector()
    rho_err, theta_err = [], []
    for offset, angle in [(0.0, 0.0), (0.03, 0.3), (-0.04, -0.4), (0.02, -0.2), (-0.01, 0.5)]:
        pose = pose_seeing(offset, angle)
        det.reset()
        res = det.process(renderer.render(*pose), intr, 0.0)
        assert res.found, res.reason
        rho, theta = line_features(*pose, LINE, CameraMount(VIRTUAL_H))
        rho_err.append(abs(res.rho - rho) * VIRTUAL_H)  # [m] at the robot's centre
        theta_err.append(abs(math.degrees(res.theta - theta)))
        assert 0.3 < res.confidence <= 1.0
    # rho is the distance at the robot's centre, 0.17-0.4 m behind the floor seen
    assert np.median(rho_err) < 3e-3 and np.median(theta_err) < 0.3, (rho_err, theta_err)


def test_the_floor_view_is_a_metric_top_down_view() -> None:
    clean = FloorAppearance(noise_sigma=0.0, floor_contrast=0.0)
    pose = pose_seeing(0.0, 0.0)  # the tape straight ahead: a vertical band in the middle
    img = FloorRenderer(TURTLE, CameraMount(0.15), LINE, clean, "mono8",
                        extrinsics=TILTED).render(*pose)
    det = detector()
    assert det.prepare(TURTLE) == ""
    view = det.plan.view(img)
    dark = (view.image < 100) & view.valid
    cols = np.nonzero(dark.sum(axis=0) > 0.5 * view.valid.sum(axis=0).max())[0]
    centre = view.to_floor(np.array([[0.5 * (cols.min() + cols.max()), 0.0]]))[0, 1]
    assert abs(centre) < 2 * view.metres_per_px                  # on base_link's x axis
    assert abs((cols.max() - cols.min() + 1) * view.metres_per_px - 0.05) < 0.006   # 5 cm wide


def test_a_believed_mount_that_does_not_fit_the_camera_is_explained() -> None:
    small = FeaturePipeline(NODE_PARAMETERS.build(dict(TILTED_OVERRIDES, mount_image_width=320,
                                                       mount_image_height=240)))
    assert "for 320x240 images, CameraInfo says 640x480" in small.prepare(TURTLE)
    assert FeaturePipeline(NODE_PARAMETERS.build(TILTED_OVERRIDES)).prepare(TURTLE) == ""
    looking_up = CameraExtrinsics(0.0, 0.0, 0.3, 0.0, -0.1, 0.0)
    res = detector(extrinsics=looking_up).process(np.zeros((480, 640), np.uint8), TURTLE)
    assert not res.found and "looks up or level" in res.reason


def test_a_believed_mount_looking_up_is_rejected_at_start() -> None:
    with pytest.raises(ValueError, match="looks up or level"):
        NODE_PARAMETERS.validate({"ground_projection": True, "camera_pitch": -0.1})
    # the default is the paper's downward camera, ground projection off
    assert not NODE_PARAMETERS.build().mount.enabled
    assert NODE_PARAMETERS.build().mount.extrinsics.is_downward


def test_the_docs_table_is_generated() -> None:
    text = (REPO / "docs" / "camera_mount.md").read_text(encoding="utf-8")
    assert MOUNT_PARAMETERS.markdown_table() in text, \
        "docs/camera_mount.md: paste settings.MOUNT_PARAMETERS.markdown_table()"


TILTED_OVERRIDES = dict(ground_projection=True, camera_height=0.15, camera_d=0.1,
                        camera_pitch=math.radians(40.0), virtual_camera_height=VIRTUAL_H,
                        max_lookahead=0.4)


def turtle_info(width: int = 640, height: int = 480):
    scale = width / 640
    return camera_info(width, height, (TURTLE.fx * scale, 0.0, (width - 1) / 2, 0.0,
                                       TURTLE.fy * scale, (height - 1) / 2, 0.0, 0.0, 1.0))


def test_node_publishes_the_virtual_cameras_features(ros_module_context) -> None:
    from rclpy.parameter import Parameter
    rig = Rig(ros_module_context, [Parameter(k, value=v) for k, v in TILTED_OVERRIDES.items()])
    try:
        pose = pose_seeing(0.02, 0.2)
        img = FloorRenderer(TURTLE, CameraMount(0.15), LINE, FloorAppearance(), "mono8",
                            extrinsics=TILTED).render(*pose)
        out = rig.send(image_msg(img, stamp=3), turtle_info())
        rho, theta = line_features(*pose, LINE, CameraMount(VIRTUAL_H))
        assert abs(out.point.x - rho) * VIRTUAL_H < 3e-3
        assert abs(math.degrees(out.point.y - theta)) < 0.3 and out.point.z > 0.3
    finally:
        rig.close()


def test_node_reports_a_mount_camera_mismatch_once(ros_module_context) -> None:
    from rclpy.parameter import Parameter
    overrides = dict(TILTED_OVERRIDES, mount_image_width=640, mount_image_height=480)
    rig = Rig(ros_module_context, [Parameter(k, value=v) for k, v in overrides.items()])
    errors: list[str] = []
    logger = rig.node.get_logger()
    real_error = logger.error
    logger.error = lambda message, **kw: (errors.append(message), real_error(message, **kw))
    try:
        img = np.full((240, 320), 170, np.uint8)
        for stamp in (1, 2, 3):
            info = turtle_info(320, 240) if stamp == 1 else None
            assert_no_line(rig.send(image_msg(img, stamp=stamp), info))
        assert len(errors) == 1 and "320x240" in errors[0] and "640x480" in errors[0]
        assert logger.get_effective_level() <= LoggingSeverity.ERROR
    finally:
        rig.close()
