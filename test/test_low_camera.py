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
A low, steep camera (issue 28): config/low_camera.yaml, 0.10 m up and 55 deg down.

It follows a 19 mm tape round the oval's first bend (core fidelity), and its floor view
warns about a 5 cm tape: exactly when the tape finder cannot find it, once at start in the
node's log and on its "floor view" diagnostic; a 19 mm tape gives no warning.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from conftest import make_executor, spin_until
from visionpf_ros import plugins
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.core.run_metrics import trace_metrics
from visionpf_ros.experiment.track import tape_path
from visionpf_ros.sweep.spec import node_values

LOW_CAMERA = Path(__file__).resolve().parents[1] / "config" / "low_camera.yaml"


def tree(overrides: dict) -> dict:
    return paramfile.merge_trees(paramfile.load_parameter_file(LOW_CAMERA), overrides)


@pytest.mark.slow  # about 10 s of closed loop, more on a loaded machine
def test_the_low_camera_follows_a_19_mm_tape_round_the_ovals_first_bend():
    # 25 s at 0.5 m/s: 2 cm off onto the tape, the bottom straight, the first bend and on
    values = tree({"sim_node": {"duration": 25.0, "timing_mode": "lockstep"}})
    trace = plugins.closed_loop().run(*(node_values(values, n) for n in SYSTEM.closed_loop))
    metrics = trace_metrics(trace, "low camera", tape_path(node_values(values, "sim_node")))
    assert metrics.cross_track_rms_cm <= 1.5
    assert metrics.cross_track_max_cm <= 4.0
    assert metrics.line_lost_events == 0 and metrics.false_line_events == 0


def first_frames(tape_width: float, texture_scale: float | None = None):
    """Return the detector (told the tape's width) and three frames of the robot's start."""
    from sim_node import closed_loop
    from sim_node.simulation import Simulation
    from visionpf_ros.core.vision.feature_pipeline import FeaturePipeline

    floor = {} if texture_scale is None else {"texture_scale": texture_scale}
    values = tree({"sim_node": {"tape_width": tape_width, "duration": 1.0, **floor},
                   "line_detector": {"tape_width_m": tape_width}})
    cfg = closed_loop.sim_config(node_values(values, "sim_node"))
    pipeline = FeaturePipeline(closed_loop.detector_config(node_values(values, "line_detector")))
    intrinsics = closed_loop.detector_intrinsics(cfg.intrinsics)
    pipeline.prepare(intrinsics)
    simulation = Simulation(cfg)
    frames = []
    for _ in range(3):  # 0.1 s apart: new noise, the robot at rest
        frames.append(np.asarray(simulation.sensors().image))
        for _ in range(100):
            simulation.step()
    return pipeline, intrinsics, frames


@pytest.mark.parametrize("tape_width, texture_scale", [
    (0.019, None),   # the parameter file's floor and tape: fits
    (0.035, 0.02),   # 4.2 widths of floor along: fits (on a floor without tape-sized blobs)
    (0.05, 0.02),    # 3.0 widths along: warned
    (0.05, None),
])
def test_the_floor_view_warns_exactly_when_the_tape_cannot_be_found(tape_width, texture_scale):
    pipeline, intrinsics, frames = first_frames(tape_width, texture_scale)
    problem = pipeline.view_problem()
    found = []
    for k, frame in enumerate(frames):
        pipeline.reset()  # each frame searched afresh: no track carried over
        found.append(pipeline.line(frame, intrinsics, 0.1 * k).found)
    assert (all(found), not any(found)) == ((not problem), bool(problem))
    if problem:  # one line: what is seen, what the tape needs, what to do
        assert "\n" not in problem
        assert problem.startswith(f"the floor view holds too little floor for a {tape_width:.3f}"
                                  " m tape: the camera sees ")
        assert "at most 0.039 m wide" in problem and "as high" in problem


# ------------------------------------------------------------------------------ the node
def camera_info() -> CameraInfo:
    """Return the low camera's CameraInfo (640 x 480, 62 deg horizontal field of view)."""
    from sim_node import closed_loop
    from sim_node.messages import camera_info as sim_camera_info

    return sim_camera_info(closed_loop.sim_config(node_values(tree({}), "sim_node")).intrinsics)


def run_node(context, tape_width_m: float):
    """Start the detector on the low camera, send CameraInfo twice and a frame; return logs."""
    from visionpf_ros.nodes.line_detector import LineDetectorNode

    node = LineDetectorNode(context=context, cli_args=["--ros-args", "--params-file",
                                                       str(LOW_CAMERA)],
                            parameter_overrides=[Parameter("tape_width_m", value=tape_width_m)])
    warnings: list[str] = []
    real_warning = node.get_logger().warning

    def record(message: str, **kw):
        warnings.append(message)
        return real_warning(message, **kw)

    node.get_logger().warning = record
    driver = Node("low_camera_test_driver", context=context)
    qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
    pub_info = driver.create_publisher(CameraInfo, "/camera/camera_info", qos)
    pub_image = driver.create_publisher(Image, "/camera/image_raw", qos)
    statuses: list[DiagnosticStatus] = []
    driver.create_subscription(DiagnosticArray, "/diagnostics",
                               lambda m: statuses.extend(m.status), 10)
    executor = make_executor(context)
    executor.add_node(node)
    executor.add_node(driver)
    try:
        assert spin_until(executor, lambda: pub_info.get_subscription_count() > 0
                          and pub_image.get_subscription_count() > 0, 5.0)
        info = camera_info()
        for stamp in (1, 2):  # the camera driver repeats its CameraInfo with every frame
            info.header.stamp.sec = stamp
            pub_info.publish(info)
            assert spin_until(executor, lambda: node.intrinsics is not None, 3.0)
        image = Image(width=640, height=480, encoding="mono8", step=640,
                      data=bytes(np.full((480, 640), 170, np.uint8)))
        image.header.stamp.sec = 2
        pub_image.publish(image)
        assert spin_until(executor, lambda: any(s.name.endswith("floor view")
                                                for s in statuses), 5.0)
        view = [s for s in statuses if s.name.endswith("floor view")][-1]
        return [w for w in warnings if "of floor across" in w], view
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        driver.destroy_node()


def test_the_node_warns_once_about_a_5_cm_tape_and_not_about_19_mm(ros_context):
    told, view = run_node(ros_context, 0.05)
    assert len(told) == 1 and "too little floor for a 0.050 m tape" in told[0]
    assert "camera/camera_info 640x480" in told[0]
    assert view.level == DiagnosticStatus.WARN and "for a 0.050 m tape" in view.message
    told, view = run_node(ros_context, 0.019)
    assert told == [] and view.level == DiagnosticStatus.OK
