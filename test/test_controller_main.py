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
The controller executable (``main()``) in its own process.

Both executors publish one torque per tick on wall time and stop cleanly on SIGINT; bad
parameters exit 1 with the reason and no traceback.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from std_msgs.msg import Float64MultiArray

from _polling import exited, wait_until
from conftest import make_executor, spin_until

pytestmark = pytest.mark.slow  # the controller as a child process, started and stopped

REPO = Path(__file__).resolve().parent.parent
MAIN = "import sys; from visionpf_ros.nodes.controller import main; sys.exit(main())"


def start(*args: str, log: Path) -> subprocess.Popen:
    # ROS_DOMAIN_ID and the discovery range are inherited from this environment
    return subprocess.Popen([sys.executable, "-c", MAIN, *args], cwd=REPO,
                            stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def stop(proc: subprocess.Popen) -> int:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        return proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise


@pytest.mark.parametrize("executor", ["single", "events"])
def test_main_publishes_on_wall_time_and_stops_on_sigint(ros_context, tmp_path, executor) -> None:
    from rclpy.node import Node

    observer = Node("controller_main_observer", context=ros_context)
    torques: list[tuple[float, ...]] = []
    observer.create_subscription(Float64MultiArray, "/wheel_torques",
                                 lambda m: torques.append(tuple(m.data)), 100)
    spinner = make_executor(ros_context)
    spinner.add_node(observer)
    log = tmp_path / "controller.log"
    proc = start("--executor", executor, "--autostart", "--ros-args", "-p", "use_sim_time:=false",
                 log=log)
    try:
        wait_until(lambda: len(torques) >= 20, 30.0, spin=spinner, period=0.05,
                   abort=exited(proc), what="20 /wheel_torques",
                   detail=lambda: log.read_text()[-2000:])
        assert set(torques) == {(0.0, 0.0)}  # no data: zero torque, every tick
    finally:
        code = stop(proc)
        spinner.shutdown(timeout_sec=1.0)
        observer.destroy_node()
    text = log.read_text()
    assert code in (0, -signal.SIGINT), text[-2000:]
    assert "Traceback" not in text and "holding zero torque" in text


@pytest.mark.parametrize("override, reason", [
    ("mode:=pid", "bad parameters: mode: must be one of"),
    ("estimate_min_ratio:=1.0", "bad parameters: estimate bounds must satisfy"),
    ("k_theta:=1000.0", "bad parameters:"),
])
def test_bad_parameters_exit_1_with_the_reason(tmp_path, override, reason) -> None:
    log = tmp_path / "controller.log"
    proc = start("--ros-args", "-p", override, log=log)
    code = proc.wait(timeout=60)
    text = log.read_text()
    assert code == 1, text[-2000:]
    assert reason in text and "Traceback" not in text


def run_and_receive(ros_context, log: Path, topics: dict[str, type], wanted: str, count: int,
                    *args: str) -> tuple[dict[str, list], dict[str, int]]:
    """
    Start the controller with ``args``; stop it once ``count`` messages came on ``wanted``.

    Returns the messages of each topic and its publishers while the controller ran.
    """
    from rclpy.node import Node

    observer = Node("controller_main_receiver", context=ros_context)
    received: dict[str, list] = {topic: [] for topic in topics}
    for topic, msg_type in topics.items():
        observer.create_subscription(msg_type, topic, received[topic].append, 100)
    spinner = make_executor(ros_context)
    spinner.add_node(observer)
    proc = start(*args, log=log)
    try:
        assert spin_until(spinner, lambda: len(received[wanted]) >= count
                          or proc.poll() is not None, 30.0)
        assert len(received[wanted]) >= count, log.read_text()[-2000:]
        publishers = {t: observer.count_publishers(t) for t in topics}
    finally:
        code = stop(proc)
        spinner.shutdown(timeout_sec=1.0)
        observer.destroy_node()
    assert code in (0, -signal.SIGINT), log.read_text()[-2000:]
    return received, publishers


def test_state_follows_a_node_rename(ros_context, tmp_path) -> None:
    """``~/state``: under ``-r __node:=left_controller`` it is /left_controller/state."""
    from sensor_msgs.msg import JointState

    topics = {"/left_controller/state": JointState, "/controller/state": JointState}
    received, publishers = run_and_receive(
        ros_context, tmp_path / "controller.log", topics, "/left_controller/state", 10,
        "--autostart", "--ros-args", "-p", "use_sim_time:=false", "-r", "__node:=left_controller")
    assert publishers == {"/left_controller/state": 1, "/controller/state": 0}
    assert received["/controller/state"] == []


def test_log_level_debug_is_the_nodes_not_the_middlewares(ros_context, tmp_path) -> None:
    """``--log-level debug`` (launch ``log_level:=debug``): no rcl / rmw debug flood."""
    log = tmp_path / "controller.log"
    run_and_receive(ros_context, log, {"/wheel_torques": Float64MultiArray}, "/wheel_torques",
                    50, "--autostart", "--ros-args", "-p", "use_sim_time:=false",
                    "--log-level", "debug")
    text = log.read_text()
    middleware = [line for line in text.splitlines()
                  if line.startswith("[DEBUG]") and ("[rcl" in line or "[rmw" in line)]
    assert not middleware, f"{len(middleware)} middleware debug lines, e.g. {middleware[:3]}"
    assert "[INFO]" in text and "controller active" in text
