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
/tape_path over real messages (issue 30): the detector publishes it, the controller slows for it.

The line_detector node (floor pipeline) spun with a drawn bend: a nav_msgs/Path in base_link
with the image's stamp whose poses lie on the drawn centre line, and no poses without a line.
The controller node on sim time, fed odometry, line features and a /tape_path: v_d stays at
the profile's with a straight path in view and falls to the speed a bend allows when the
path shows one.
"""
from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np
import pytest
from nav_msgs.msg import Path
from rclpy.parameter import Parameter
from std_msgs.msg import Header

from _controller_helpers import controller_rig, tick, time_msg, wait_for
from test_detector_node import Rig, image_msg
from test_tape_path import ON, draw_tape, speed_for, straight_then_arc
from visionpf_ros import topics
from visionpf_ros.core.control.speed_regulation import bend_preview
from visionpf_ros.nodes import messages


def test_a_path_message_carries_the_poses_and_their_yaw() -> None:
    poses = straight_then_arc(0.2, 0.3, turn=3.0 * np.pi / 2, step=0.05)  # yaw past pi
    msg = messages.tape_path_msg(Header(stamp=time_msg(1_500_000_000)), poses)
    assert msg.header.frame_id == "base_link" and msg.header.stamp.nanosec == 500_000_000
    back = messages.tape_path_of(msg)
    np.testing.assert_allclose(back[:, :2], poses[:, :2], atol=1e-12)
    np.testing.assert_allclose(np.unwrap(back[:, 2]), poses[:, 2], atol=1e-12)
    assert bend_preview(back, ON) == pytest.approx(bend_preview(poses, ON))
    assert messages.tape_path_of(messages.tape_path_msg(msg.header, np.zeros((0, 3)))).shape \
        == (0, 3)


def test_the_detector_publishes_the_tape_in_view_as_a_path(ros_module_context) -> None:
    r = Rig(ros_module_context, overrides=[Parameter("detector_pipeline", value="floor")])
    paths: list[Path] = []
    r.driver.create_subscription(Path, "/tape_path", paths.append, 10)
    truth = straight_then_arc(1.5, 0.5, step=0.005, start=(-1.2, 0.1))
    try:
        assert r.spin_until(lambda: r.node.count_subscribers("/tape_path") >= 1, 2.0)
        r.send(image_msg(draw_tape(truth), stamp=5))
        assert r.spin_until(lambda: len(paths) == 1, 2.0)
        msg = paths[0]
        assert msg.header.stamp.sec == 5 and msg.header.frame_id == "base_link"
        assert all(p.header.frame_id == "base_link" for p in msg.poses)
        poses = messages.tape_path_of(msg)
        assert len(poses) >= 5
        gap = np.hypot(poses[:, None, 0] - truth[None, :, 0],
                       poses[:, None, 1] - truth[None, :, 1])
        nearest = np.argmin(gap, axis=1)
        assert gap[np.arange(len(poses)), nearest].max() < 0.03   # on the 5 cm tape
        assert np.median(np.abs(poses[:, 2] - truth[nearest, 2])) < 0.1
        assert poses[0, :2] == pytest.approx([0.0, 0.1], abs=0.03)  # from under the camera
        assert np.all(np.diff(poses[:, 0]) > 0.0)                # along travel, to the bend
        # a frame without tape: a path with no poses, with that frame's stamp
        r.send(image_msg(np.full((480, 640), 170, np.uint8), stamp=6))
        assert r.spin_until(lambda: len(paths) == 2, 2.0)
        assert paths[1].header.stamp.sec == 6 and len(paths[1].poses) == 0
    finally:
        r.close()


@pytest.fixture
def rig(ros_module_context):
    yield from controller_rig(ros_module_context, driver_name="tape_path_driver")


def test_the_controller_slows_before_a_bend_it_sees(rig) -> None:
    executor, driver, make = rig
    node = make(v_d=0.8, regulate_curvature=True, mass=10.0, inertia=1.0, gamma=1.0)
    path_pub = driver.create_publisher(Path, topics.TAPE_PATH, 10)
    assert wait_for(executor, lambda: path_pub.get_subscription_count() >= 1, 5.0)
    supervisor = node.supervisor
    straight = np.column_stack((np.linspace(0.0, 1.0, 20), np.zeros(20), np.zeros(20)))
    bend = straight_then_arc(0.2, 0.3)  # 0.2 m ahead, radius 0.3 m

    def run(path: np.ndarray, first: int, ticks: int) -> list[float]:
        v_d = []
        for k in range(first, first + ticks):
            ns = k * 10_000_000
            if k % 2 == 0:  # the robot follows v_d
                driver.publish_odom(ns, driver.states[-1]["v_d"] if driver.states else 0.8, 0.0)
            if k % 10 == 0:
                header = Header(stamp=time_msg(ns))
                path_pub.publish(messages.tape_path_msg(header, path))
                driver.publish_features(ns, 0.0, 0.0)
                assert wait_for(executor, lambda: supervisor.preview is not None
                                and supervisor.preview[0] >= ns * 1e-9 - 1e-12
                                and supervisor.frame_stamp >= ns * 1e-9 - 1e-12)
            if k == 0:
                driver.publish_clock(0)
                continue
            tick(executor, driver, node, ns)
            v_d.append(driver.states[-1]["v_d"])
        return v_d

    ahead = run(straight, 0, 100)
    assert min(ahead[10:]) == pytest.approx(0.8)        # a straight in view: full speed
    slowed = run(bend, 100, 150)
    kappa, distance = bend_preview(bend, ON)
    allowed = speed_for(kappa, distance)
    assert allowed < 0.7
    # the bend comes nearer between frames by what the robot travels (0.1 s at most)
    assert max(slowed[-50:]) <= allowed + 1e-9
    assert min(slowed[-50:]) >= speed_for(kappa, distance - 0.1 * allowed) - 1e-9


@pytest.mark.slow  # one core and one ROS run of a sweep job
def test_the_core_loop_feeds_the_preview_as_the_nodes_do(tmp_path) -> None:
    import dataclasses

    import yaml

    from _sweep_helpers import write_spec
    from visionpf_ros.sweep import cli
    from visionpf_ros.sweep.spec import load_spec
    from visionpf_ros.sweep.worker import execute

    config = FilePath(__file__).resolve().parent.parent / "config"
    # the S-curve on a calm floor (the floor pipeline finds the tape there), at 1 m/s: the
    # first bend's preview slows the robot from the start
    world = yaml.safe_load((config / "worlds" / "scurve.yaml").read_text())
    world["params_file"] = str(config / "track.yaml")
    world["floor"] = {"type": "uniform", "contrast": 6.0}
    (tmp_path / "scurve_calm.yaml").write_text(yaml.safe_dump(world))
    spec = write_spec(tmp_path, name="preview", runs=1, laws=["adaptive"], duration=3.0,
                      params_file=str(config / "track.yaml"), factors={
                          "world": {"value": "scurve_calm.yaml"}, "v_d": {"value": 1.0},
                          "line_detector.detector_pipeline": {"value": "floor"}})
    (job,) = cli.build_jobs(load_spec(spec))[1]
    (core,) = execute(dataclasses.replace(job, fidelity="core"))
    (ros,) = execute(dataclasses.replace(job, fidelity="ros"))
    assert core["error"] == ros["error"] == ""
    assert core["frames"] == ros["frames"] == 30 and core["line_frames"] == ros["line_frames"] > 0
    for column in ("iae_rho_s", "peak_torque_nm", "rms_torque_nm", "final_gamma", "final_q1"):
        assert core[column] == pytest.approx(ros[column], rel=1e-9), column
