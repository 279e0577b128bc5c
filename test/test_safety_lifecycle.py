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
A lifecycle request the controller's state cannot take is refused; the controller goes on.

The controller runs as its own process (``main()``, both executors); a real rclpy client
sends ``ChangeState`` on ``/controller/change_state`` with every transition id that
lifecycle_msgs defines (and two it does not), then with every label of the transition graph
(and one unknown), from each primary state in turn. Each request not valid from the state
must answer success false, leave the state as it was (``get_state``) and the process alive;
the valid ones, by id and by label, move it through unconfigured, inactive, active and
finalized. Before the fix a bare invalid id ended the process (RCLError "Transition is not
registered").
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState

from conftest import make_executor, spin_until

REPO = Path(__file__).resolve().parent.parent
MAIN = "import sys; from visionpf_ros.nodes.controller import main; sys.exit(main())"
NODE = "/lifecycle_probe_controller"
# every id lifecycle_msgs defines, and two it does not
IDS = sorted({getattr(Transition, k) for k in dir(Transition) if k.startswith("TRANSITION_")}
             | {9, 255})


class Probe:
    """A client of the controller process's lifecycle services."""

    def __init__(self, context, proc: subprocess.Popen) -> None:
        from rclpy.node import Node

        self.proc = proc
        self.node = Node("lifecycle_probe", context=context)
        self.executor = make_executor(context)
        self.executor.add_node(self.node)
        self.change = self.node.create_client(ChangeState, f"{NODE}/change_state")
        self.get = self.node.create_client(GetState, f"{NODE}/get_state")
        self.available = self.node.create_client(GetAvailableTransitions,
                                                 f"{NODE}/get_available_transitions")
        self.graph = self.node.create_client(GetAvailableTransitions,
                                             f"{NODE}/get_transition_graph")

    def call(self, client, request):
        assert spin_until(self.executor, client.service_is_ready, 30.0), "no lifecycle service"
        future = client.call_async(request)
        assert spin_until(self.executor, lambda: future.done() or self.proc.poll() is not None,
                          10.0) and future.done(), (
            f"no answer to {request} (controller exit code {self.proc.poll()})")
        return future.result()

    def state(self) -> int:
        return self.call(self.get, GetState.Request()).current_state.id

    def valid(self) -> dict[int, str]:
        answer = self.call(self.available, GetAvailableTransitions.Request())
        return {t.transition.id: t.transition.label for t in answer.available_transitions}

    def labels(self) -> set[str]:
        answer = self.call(self.graph, GetAvailableTransitions.Request())
        return {t.transition.label for t in answer.available_transitions}

    def request(self, transition_id: int = 0, label: str = "") -> bool:
        return self.call(self.change, ChangeState.Request(
            transition=Transition(id=transition_id, label=label))).success

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


def refuse_everything_invalid(probe: Probe, state: int, labels: set[str]) -> int:
    """Send every id and label not valid from ``state``: each refused, the state kept."""
    assert probe.state() == state
    valid = probe.valid()
    refused = 0
    for transition_id in IDS:
        if transition_id not in valid:
            assert not probe.request(transition_id=transition_id), (state, transition_id)
            assert probe.state() == state, (state, transition_id)
            refused += 1
    for label in sorted(labels | {"warp"}):
        if label not in valid.values():
            assert not probe.request(label=label), (state, label)
            assert probe.state() == state, (state, label)
            refused += 1
    assert probe.proc.poll() is None, "the controller died"
    return refused


@pytest.mark.parametrize("executor", ["single", "events"])
def test_every_invalid_transition_is_refused_from_every_state(ros_context, tmp_path,
                                                              executor) -> None:
    log = tmp_path / "controller.log"
    proc = subprocess.Popen(
        [sys.executable, "-c", MAIN, "--executor", executor, "--ros-args",
         "-r", f"__node:={NODE.lstrip('/')}", "-p", "use_sim_time:=false"],
        cwd=REPO, stdout=log.open("w"), stderr=subprocess.STDOUT, start_new_session=True)
    probe = Probe(ros_context, proc)
    try:
        labels = probe.labels()
        assert {"configure", "activate", "deactivate", "cleanup", "shutdown"} <= labels
        refused = refuse_everything_invalid(probe, State.PRIMARY_STATE_UNCONFIGURED, labels)
        assert probe.request(transition_id=Transition.TRANSITION_CONFIGURE)
        refused += refuse_everything_invalid(probe, State.PRIMARY_STATE_INACTIVE, labels)
        assert probe.request(label="cleanup")
        assert probe.state() == State.PRIMARY_STATE_UNCONFIGURED
        assert probe.request(label="configure")
        assert probe.request(transition_id=Transition.TRANSITION_ACTIVATE)
        refused += refuse_everything_invalid(probe, State.PRIMARY_STATE_ACTIVE, labels)
        assert probe.request(label="deactivate")
        assert probe.state() == State.PRIMARY_STATE_INACTIVE
        assert probe.request(label="activate")
        assert probe.request(transition_id=Transition.TRANSITION_ACTIVE_SHUTDOWN)
        refused += refuse_everything_invalid(probe, State.PRIMARY_STATE_FINALIZED, labels)
    finally:
        probe.close()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        try:
            code = proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            raise
    text = log.read_text()
    assert code == 0, text[-3000:]
    assert "Traceback" not in text and "RCLError" not in text, text[-3000:]
    # one warning per refused request, naming what was asked and the state
    assert text.count("change_state refused") == refused, text[-3000:]
    assert "transition id 3 is not valid from state unconfigured" in text


def test_a_refused_request_leaves_an_active_controller_publishing(ros_context) -> None:
    """In-process, on wall time: refused ids leave the controller active, ticking, answering."""
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray

    from visionpf_ros.nodes.controller import ControllerNode

    node = ControllerNode(context=ros_context, autostart=True,
                          parameter_overrides=[Parameter("use_sim_time", value=False)])
    alive = type("InProcess", (), {"poll": staticmethod(lambda: None)})()
    probe = Probe(ros_context, alive)
    probe.change = probe.node.create_client(ChangeState, "/controller/change_state")
    probe.get = probe.node.create_client(GetState, "/controller/get_state")
    torques: list[tuple[float, ...]] = []
    probe.node.create_subscription(Float64MultiArray, "/wheel_torques",
                                   lambda m: torques.append(tuple(m.data)), 100)
    probe.executor.add_node(node)
    try:
        for transition_id in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_CLEANUP,
                              Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
                              Transition.TRANSITION_ON_ACTIVATE_SUCCESS, 0, 255):
            assert not probe.request(transition_id=transition_id), transition_id
            assert probe.state() == State.PRIMARY_STATE_ACTIVE
        n = len(torques)
        assert spin_until(probe.executor, lambda: len(torques) >= n + 10, 10.0)
        assert node.lifecycle_state == "active"
    finally:
        probe.close()
        node.destroy_node()
