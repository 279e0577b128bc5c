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
A second publisher on /wheel_torques is an ERROR of the simulator and the controller.

Real nodes in an executor: the simulator, an active controller and a second node that also
publishes torques. Each of the two says so once in its log and as ERROR on /diagnostics
(naming both publishers) until the second one goes away.
"""
from __future__ import annotations

from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from conftest import make_executor, spin_until
from visionpf_ros import topics
from visionpf_ros.core.monitoring.health import SinglePublisherWatch

PAPER_YAML = str(Path(__file__).resolve().parent.parent / "config" / "paper.yaml")
ERROR, OK = DiagnosticStatus.ERROR, DiagnosticStatus.OK
NAMES = ("sim_node: publishers of /wheel_torques", "controller: publishers of /wheel_torques")
TWO = ("2 publishers on /wheel_torques (/controller, /second_commander): their commands "
       "interleave; stop all but one")


def test_a_second_torque_publisher_is_an_error_of_simulator_and_controller(ros_context,
                                                                           capfd) -> None:
    from sim_node.node import SimNode
    from visionpf_ros.nodes.controller import ControllerNode

    sim = SimNode(context=ros_context, cli_args=["--ros-args", "--params-file", PAPER_YAML],
                  parameter_overrides=[Parameter("timing_mode", value="realtime"),
                                       Parameter("duration", value=600.0)])
    controller = ControllerNode(context=ros_context, autostart=True)
    second = Node("second_commander", context=ros_context)
    second_pub = second.create_publisher(Float64MultiArray, topics.WHEEL_TORQUES, 10)
    monitor = Node("publishers_monitor", context=ros_context)
    latest: dict[str, DiagnosticStatus] = {}
    monitor.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, lambda m: latest.update(
        {s.name: s for s in m.status}), 50)
    nodes = (sim, controller, second, monitor)
    executor = make_executor(ros_context)
    for node in nodes:
        executor.add_node(node)

    def all_at(level: int, message: str) -> bool:
        return all(n in latest and latest[n].level == level and latest[n].message == message
                   for n in NAMES)

    try:
        assert spin_until(executor, lambda: all_at(ERROR, TWO), 20.0), \
            {n: (s.level, s.message) for n, s in latest.items()}
        values = {kv.key: kv.value for kv in latest[NAMES[0]].values}
        assert values["publishers"] == "2" and values["topic"] == "/wheel_torques"
        second.destroy_publisher(second_pub)
        assert spin_until(executor, lambda: all_at(OK, "one publisher"), 20.0), \
            {n: (s.level, s.message) for n, s in latest.items()}
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()
    err = capfd.readouterr().err
    lines = [line for line in err.splitlines() if "publishers on /wheel_torques" in line]
    assert len(lines) == 2, lines  # one each, when the second publisher appeared
    assert any("[sim_node]" in line for line in lines)
    assert any("[controller]" in line for line in lines)
    assert all(line.endswith(TWO) for line in lines)


def test_the_watch_says_it_once_per_episode() -> None:
    watch = SinglePublisherWatch()
    assert watch.update("/t", ["/a"]) is None
    assert watch.update("/t", ["/a", "/b"]).startswith("2 publishers on /t (/a, /b)")
    assert watch.update("/t", ["/a", "/b", "/c"]) is None  # still several: said already
    assert watch.update("/t", ["/a"]) is None
    assert watch.update("/t", ["/a", "/c"]) is not None  # a new episode
