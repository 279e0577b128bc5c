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
The paper's closed loop: simulator + line detector + controller.

Checked with the simulator's ground-truth features (/sim/ground_truth/line_features).

Set-up (config/paper.yaml): m = 10 kg, I = 1 kg m^2, l = 0.5 m, r = 0.25 m, line y = x,
gamma = 1, T_im / T_s / T_control = 0.1 / 0.02 / 0.01 s, K = 1, lambda = 10, every
estimate 50 % off, image noise on, start (0, -2) yaw 0 at rest, v_d = 0.5 m/s.
Converged: |rho| and |theta| below 0.05 and staying there within 20 s of sim time.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from _polling import poll, spin_for
from conftest import make_executor
from visionpf_ros.core.control.controller import ESTIMATE_NAMES

pytestmark = pytest.mark.slow  # closed loops of the three nodes, in one executor and over DDS

REPO = Path(__file__).resolve().parent.parent
PAPER_YAML = REPO / "config" / "paper.yaml"
DURATION = 20.0  # [s] sim
TOL = 0.05


class GroundTruth(Node):
    def __init__(self, context) -> None:
        super().__init__("closed_loop_observer", context=context)
        self.samples: list[tuple[float, float, float]] = []  # (t, rho, theta)
        self.state: dict[str, float] = {}
        self.active_since: float | None = None  # sim time of the controller's first active tick
        self.create_subscription(PointStamped, "/sim/ground_truth/line_features",
                                 self._on_truth, 50)
        self.create_subscription(JointState, "/controller/state", self._on_state, 50)

    def _on_truth(self, msg: PointStamped) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.samples.append((t, msg.point.x, msg.point.y))

    def _on_state(self, msg: JointState) -> None:
        self.state = dict(zip(msg.name, msg.position))
        if self.active_since is None and self.state.get("active") == 1.0:
            self.active_since = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

    @property
    def last_time(self) -> float:
        return self.samples[-1][0] if self.samples else -1.0


def settled_time(samples) -> float:
    """First time after which |rho| and |theta| stay below TOL (inf if never)."""
    a = np.array(samples)
    bad = np.flatnonzero((np.abs(a[:, 1]) >= TOL) | (np.abs(a[:, 2]) >= TOL))
    if bad.size == 0:
        return float(a[0, 0])
    return float(a[bad[-1] + 1, 0]) if bad[-1] + 1 < len(a) else float("inf")


def check_converged(samples, duration: float = DURATION, full: bool = True) -> float:
    """
    Check convergence and return the settling time.

    ``full``: every image's sample is there; otherwise (an observer in another process may
    match late) the record must at least start before 10 s and inside the transient.
    """
    a = np.array(samples)
    assert a[-1, 0] >= duration - 0.1 - 1e-9, f"the run stopped at {a[-1, 0]:.2f} s"
    if full:
        assert len(a) >= int(duration / 0.1) - 1  # one true sample per image
    else:
        assert a[0, 0] < 10.0 and (abs(a[0, 1]) >= TOL or abs(a[0, 2]) >= TOL), a[0]
        assert np.all(np.diff(a[:, 0]) < 0.1 + 1e-6)  # nothing missed after that
    t_settle = settled_time(a)
    assert t_settle < duration - 1.0, (
        f"not converged within {duration} s: final |rho| {abs(a[-1, 1]):.3f}, "
        f"|theta| {abs(a[-1, 2]):.3f}")
    return t_settle


def sim_truth() -> tuple[float, float, float]:
    """(m, I, gamma) of the simulated robot in config/paper.yaml."""
    from visionpf_ros.bringup.params import load_parameter_file, node_parameters

    sim = node_parameters(load_parameter_file(PAPER_YAML), "sim_node")
    return sim["mass"], sim["inertia"], 1.0 / sim["camera_height"]


def sim_overrides(**extra) -> list[Parameter]:
    values = {"timing_mode": "lockstep", "duration": DURATION, "lockstep_timeout": 2.0, **extra}
    return [Parameter(k, value=v) for k, v in values.items()]


@pytest.mark.parametrize("mode", ["adaptive", "dynamic"])
def test_sim_detector_controller_converge_in_one_executor(ros_context, mode) -> None:
    from sim_node.node import SimNode
    from visionpf_ros.nodes.controller import ControllerNode
    from visionpf_ros.nodes.line_detector import LineDetectorNode

    cli = ["--ros-args", "--params-file", str(PAPER_YAML)]
    executor = make_executor(ros_context)
    nodes = []
    try:
        observer = GroundTruth(ros_context)
        nodes.append(observer)
        nodes.append(LineDetectorNode(context=ros_context, cli_args=cli))
        controller = ControllerNode(context=ros_context, cli_args=cli, autostart=True,
                                    parameter_overrides=[Parameter("mode", value=mode)])
        nodes.append(controller)
        sim = SimNode(context=ros_context, cli_args=cli, parameter_overrides=sim_overrides())
        nodes.append(sim)
        for node in nodes:
            executor.add_node(node)
        cfg = controller.supervisor.config.controller
        truth = sim_truth()
        assert (cfg.robot.mass, cfg.robot.inertia, cfg.gamma) == tuple(0.5 * x for x in truth)
        poll(lambda: sim.finished, 90.0, spin=executor, period=0.05)
        for _ in range(20):  # deliver the last messages
            executor.spin_once(timeout_sec=0.01)
        assert sim.finished, f"sim reached only {sim.sim_time_ns * 1e-9:.2f} s in 90 s wall"
        t_settle = check_converged(observer.samples)
        print(f"{mode}: settled at {t_settle:.2f} s; estimates "
              f"{ {k: round(observer.state.get(k, float('nan')), 3) for k in ESTIMATE_NAMES} }")
        # one torque per tick in lockstep: the sim never had to time out and hold
        assert sim.torque_messages >= int(DURATION / 0.01) - 1
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()


def _spawn(module: str, params: Path, log: Path) -> subprocess.Popen:
    # ROS_DOMAIN_ID and the discovery range are inherited from this environment. main()
    # directly (= python -m module): sim_node.node has no __main__ guard.
    code = f"import sys; from {module} import main; sys.exit(main())"
    extra = ["--autostart"] if module.endswith(".controller") else []  # a managed node
    return subprocess.Popen([sys.executable, "-c", code, *extra,
                             "--ros-args", "--params-file", str(params)],
                            cwd=REPO, stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def test_three_processes_converge_over_dds(ros_context, tmp_path) -> None:
    import yaml

    # Across processes, discovery can take a few wall seconds one way (seen: the sim already
    # advanced while the controller had not matched /odom yet, so it held zero torque with
    # the robot at rest). The loop is judged over DURATION from the controller's first
    # active tick; the sim runs long enough for that.
    startup_slack = 15.0
    tree = yaml.safe_load(PAPER_YAML.read_text())
    tree["/**/sim_node"]["ros__parameters"].update(timing_mode="lockstep",
                                                   duration=DURATION + startup_slack,
                                                   lockstep_timeout=2.0)
    tree["/**/controller"]["ros__parameters"]["mode"] = "adaptive"
    params = tmp_path / "closed_loop.yaml"
    params.write_text(yaml.safe_dump(tree))
    executor = make_executor(ros_context)
    observer = GroundTruth(ros_context)
    executor.add_node(observer)
    procs = {m: _spawn(m, params, tmp_path / f"{m}.log") for m in
             ("visionpf_ros.nodes.line_detector", "sim_node.node")}
    try:
        # the sim starts once it sees the controller: start that after the observer sees the sim
        poll(lambda: (observer.count_publishers("/sim/ground_truth/line_features")
                      and observer.count_publishers("/line_features")), 30.0, spin=executor,
             period=0.05)
        spin_for(executor, 0.5, period=0.05)  # let the endpoints match
        ctrl = "visionpf_ros.nodes.controller"
        procs[ctrl] = _spawn(ctrl, params, tmp_path / f"{ctrl}.log")

        def judged_until() -> float:
            return (observer.active_since if observer.active_since is not None
                    else startup_slack) + DURATION

        def dead() -> list[str]:
            return [m for m, p in procs.items() if p.poll() is not None]

        judged = poll(lambda: observer.last_time >= judged_until() - 0.1 - 1e-9, 120.0,
                      spin=executor, period=0.05, abort=dead)
        assert judged or not dead(), f"{dead()} exited: " + "".join(
            (tmp_path / f"{m}.log").read_text()[-2000:] for m in dead())
        t0 = observer.active_since
        assert t0 is not None and t0 < startup_slack, f"controller active only at {t0} s"
        samples = [(t - t0, rho, theta) for t, rho, theta in observer.samples if t >= t0]
        t_settle = check_converged(samples, full=False)
        print(f"3 processes: controller active at {t0:.2f} s, settled {t_settle:.2f} s later")
    finally:
        for p in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        executor.shutdown(timeout_sec=1.0)
        observer.destroy_node()
    for m, p in procs.items():  # SIGINT is a clean stop
        log = (tmp_path / f"{m}.log").read_text()[-2000:]
        if m == "visionpf_ros.nodes.controller":
            assert p.returncode in (0, -signal.SIGINT), (m, p.returncode, log)
        elif p.returncode not in (0, -signal.SIGINT):  # not this test's node: report, don't fail
            warnings.warn(f"{m} exited with {p.returncode} on SIGINT: {log}")
