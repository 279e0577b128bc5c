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
Several robots in one world (config/worlds/two_robots.yaml): one simulator, one /clock.

The real nodes in one executor on a private context: the simulator simulates both robots of
the world, each robot's detector and controller run in its namespace, and both follow the
oval in lockstep on the one clock.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.robots import RobotsError, world_robots
from visionpf_ros.bringup.system import InProcessSystem, node_plan

REPO = Path(__file__).resolve().parents[1]
WORLD = REPO / "config" / "worlds" / "two_robots.yaml"
ROBOTS = ("robot1", "robot2")


def test_a_world_with_several_robots_starts_each_robots_nodes_in_its_namespace(tmp_path):
    assert world_robots(WORLD) == ROBOTS
    assert world_robots(REPO / "config" / "worlds" / "oval.yaml") == ()  # one robot: as today
    plan = node_plan(("sim_node", "line_detector", "controller", "recorder"), ROBOTS, "out")
    assert [key for key, _, _ in plan] == ["sim_node", "robot1/line_detector",
                                           "robot1/controller", "robot1/recorder",
                                           "robot2/line_detector", "robot2/controller",
                                           "robot2/recorder"]
    assert plan[3][2] == ["-r", "__ns:=/robot1", "-p", "bag_dir:=out/robot1"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: [{name: robot1}, {name: robot1}]\n", encoding="utf-8")
    with pytest.raises(RobotsError, match=r"robots\[1\].name: 'robot1' is used twice"):
        world_robots(bad)


@pytest.mark.slow
def test_two_robots_follow_the_oval_on_one_clock(tmp_path) -> None:
    import rclpy
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    overrides = {"sim_node": {"world_file": str(WORLD), "timing_mode": "lockstep",
                              "duration": 12.0}}
    errors = {robot: [] for robot in ROBOTS}
    with paramfile.overlay_file(overrides) as overlay:
        with InProcessSystem([REPO / "config" / "track.yaml", overlay],
                             ("sim_node", "line_detector", "controller")) as system:
            assert system.robots == ROBOTS
            assert set(system.nodes) == {"sim_node", "robot1/line_detector", "robot1/controller",
                                         "robot2/line_detector", "robot2/controller"}
            probe = rclpy.create_node("fleet_probe", context=system.context)
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            for robot in ROBOTS:
                probe.create_subscription(
                    PointStamped, f"/{robot}/sim/ground_truth/path_error",
                    lambda msg, r=robot: errors[r].append((msg.header.stamp.sec
                                                           + 1e-9 * msg.header.stamp.nanosec,
                                                           msg.point.x, msg.point.z)), qos)
            system.add_node(probe)
            sim = system.nodes["sim_node"]
            sim.hold_start_until(lambda: all(probe.count_publishers(
                f"/{r}/sim/ground_truth/path_error") > 0 for r in ROBOTS), what="probe")
            assert system.spin_until(lambda: sim.finished, timeout=600.0), \
                f"the run did not finish (sim t = {sim.sim_time_ns * 1e-9:.2f} s)"
            clocks = probe.get_publishers_info_by_topic("/clock")
            assert [c.node_name for c in clocks] == ["sim_node"]  # one clock
    for robot in ROBOTS:
        samples = errors[robot]
        assert samples and samples[-1][0] == pytest.approx(12.0, abs=0.05), robot
        late = [abs(d) for t, d, _ in samples if t > 8.0]
        assert max(late) < 0.05, (robot, max(late))  # on the tape (it started 0.25 m off)
        assert all(math.isfinite(d) for _, d, _ in samples)
        s = np.unwrap([sample[2] for sample in samples], period=6.0 + 2.0 * math.pi)
        travelled = s[-1] - s[0]
        assert travelled > 2.0, (robot, travelled)  # and went along it


def test_one_process_per_node_of_each_robot(monkeypatch, tmp_path):
    from visionpf_ros.bringup import system as bringup

    started = []

    class Child:
        pid = 1

        def __init__(self, command, **kwargs):
            started.append(command)

        def poll(self):
            return 0

    monkeypatch.setattr(bringup.subprocess, "Popen", Child)
    with paramfile.overlay_file({"sim_node": {"world_file": str(WORLD)},
                                 "recorder": {"bag_dir": str(tmp_path / "bags")}}) as overlay:
        processes = bringup.ProcessSystem([REPO / "config" / "track.yaml", overlay],
                                          ("sim_node", "controller", "recorder"), tmp_path)
    assert [p.name for p in processes.processes] == [
        "sim_node", "robot1/controller", "robot1/recorder", "robot2/controller",
        "robot2/recorder"]
    assert "__ns:=/robot1" not in started[0] and started[1][-2:] == ["-r", "__ns:=/robot1"]
    assert started[4][-1] == f"bag_dir:={tmp_path / 'bags' / 'robot2'}"
    assert (tmp_path / "robot2_recorder.log").is_file()
    processes.stop()
