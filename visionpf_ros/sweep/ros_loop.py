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
The ``ros`` fidelity: the real nodes in one process, in lockstep, as the experiment runs them.

The closed loop's nodes of ``SYSTEM`` (sim_node, line_detector, controller) are built by the
bring-up (the simulator from its plug-in) on their own rclpy Context in their own DDS domain,
with a small collector node that subscribes to what the metrics need. No recorder and no bag:
that is the experiment's job (``sweep replay`` records one run).

Isolation: each run takes a ROS domain id (1..100) that no other run on this machine holds,
claimed as test sessions and the experiment claim theirs (``visionpf_ros.bringup.domains``),
and discovery stays on localhost, so concurrent runs never see each other's topics.
"""
from __future__ import annotations

import math
import os
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Mapping

from visionpf_ros import topics
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.core.control.controller import ESTIMATE_NAMES
from visionpf_ros.core.run_metrics import RunTrace

# what the collector subscribes to (absolute: the nodes run in the root namespace)
COLLECTED = tuple(topics.absolute(t, "/") for t in (
    topics.GROUND_TRUTH_FEATURES, topics.LINE_FEATURES, topics.WHEEL_TORQUES))
NS_PER_S = 1_000_000_000


@contextmanager
def exclusive_domain() -> Iterator[int]:
    """Hold a ROS domain id that no other run on this machine holds while the block runs."""
    from visionpf_ros.bringup.domains import DOMAINS, claim_ros_domain

    domain, handle = claim_ros_domain()
    if handle is None:
        raise RuntimeError(f"no free ROS domain id in {DOMAINS.start}..{DOMAINS.stop - 1}")
    try:
        yield domain
    finally:
        handle.close()  # releases the lock


def _collector(context: Any, trace: RunTrace, end_ns: int, curve_input: bool = False,
               started: list[float] | None = None) -> Any:
    """
    Subscribe a node to what a trace needs.

    The frames "with a line" are those of the features the controller reads
    (curve_features when its ``feature_input`` is curve). ``started`` gets the wall time
    (``time.monotonic()``) of the first wheel torque: the closed loop's first period.
    """
    from geometry_msgs.msg import PointStamped
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    node = Node("sweep_collector", context=context)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

    def stamp_ns(msg: Any) -> int:
        return msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec

    def on_truth(msg: Any) -> None:
        trace.true_t_ns.append(stamp_ns(msg))
        trace.true_rho.append(msg.point.x)
        trace.true_theta.append(msg.point.y)

    def on_features(msg: Any) -> None:
        if stamp_ns(msg) < end_ns:  # the final frame at t = duration is not acted on
            trace.frames += 1
            trace.frames_with_line += int(msg.point.z > 0.0 and math.isfinite(msg.point.x))

    def on_torque(msg: Any) -> None:
        if started is not None and not started:
            started.append(time.monotonic())
        if len(msg.data) >= 2:
            trace.torque_left.append(float(msg.data[0]))
            trace.torque_right.append(float(msg.data[1]))

    node.create_subscription(PointStamped, COLLECTED[0], on_truth, qos)
    if curve_input:
        from visionpf_ros.nodes.messages import FEATURE_INPUTS

        kind, topic, read = FEATURE_INPUTS["curve"]

        def on_curve(msg: Any) -> None:
            if stamp_ns(msg) < end_ns:
                features = read(msg)
                trace.frames += 1
                trace.frames_with_line += int(features.confidence > 0.0
                                              and math.isfinite(features.rho))

        node.create_subscription(kind, topics.absolute(topic, "/"), on_curve, qos)
    else:
        node.create_subscription(PointStamped, COLLECTED[1], on_features, qos)
    node.create_subscription(Float64MultiArray, COLLECTED[2], on_torque, qos)
    return node


def run(tree: Mapping[str, Mapping[str, Any]], wall_timeout: float | None = None,
        domain_id: int | None = None, log_level: str = "error") -> RunTrace:
    """
    One run of the nodes in lockstep until the simulator's ``duration``.

    Raises TimeoutError past ``wall_timeout`` wall seconds.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is None:
        with exclusive_domain() as domain:
            return run(tree, wall_timeout, domain, log_level)
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from visionpf_ros.bringup import params as paramfile
    from visionpf_ros.bringup.system import InProcessSystem

    sim_values = paramfile.node_parameters(tree, "sim_node")
    end_ns = int(round(float(sim_values["duration"]) * NS_PER_S))
    trace = RunTrace()
    context = Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        # The collector subscribes before the simulator exists, so it misses nothing.
        feature_input = paramfile.node_parameters(tree, "controller").get("feature_input")
        first: list[float] = []  # from the first period (the simulator waits for its peers)
        collector = _collector(context, trace, end_ns, feature_input == "curve", first)
        try:
            # the nodes read their parameters from a file, as with --params-file
            with tempfile.TemporaryDirectory(prefix="visionpf_sweep_") as folder:
                params_file = paramfile.write_parameter_file(Path(folder) / "params.yaml", tree)
                system = InProcessSystem([params_file], SYSTEM.closed_loop,
                                         context=context, log_level=log_level)
        except BaseException:
            collector.destroy_node()
            raise
        with system:  # closing it destroys every node of its executor, the collector too
            system.add_node(collector)
            sim = system.nodes["sim_node"]
            # as the experiment gates on its recorder: start once the collector hears all
            sim.hold_start_until(lambda: all(collector.count_publishers(topic) > 0
                                             for topic in COLLECTED), what="sweep collector")
            # to the last period; the executor runs its own loop between looks at `finished`
            done = system.spin_until(lambda: sim.finished, timeout=wall_timeout,
                                     wake=getattr(sim, "finished_future", None))
            finished_at = time.monotonic()
            if not done:
                raise TimeoutError(f"run exceeded the wall timeout of {wall_timeout:g} s at "
                                   f"sim t = {sim.sim_time_ns / NS_PER_S:.2f} s")
            # The final ground truth (stamped t = duration) is published as the run ends.
            system.spin_until(lambda: bool(trace.true_t_ns) and trace.true_t_ns[-1] >= end_ns,
                              timeout=5.0)
            estimates = system.nodes["controller"].supervisor.controller.estimates
            trace.estimates = {n: float(getattr(estimates, n)) for n in ESTIMATE_NAMES}
            trace.sim_time = sim.sim_time_ns / NS_PER_S
            trace.completed = True
            trace.loop_wall_time = finished_at - (first[0] if first else finished_at)
    finally:
        rclpy.try_shutdown(context=context)
    return trace
